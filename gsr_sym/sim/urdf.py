"""Generated URDFs of the articulated assets: a box with a hinged lid, a cabinet with prismatic
drawers and handles, an appliance with a door and a switch knob.

Every generator returns URDF text and the names of its joints; the frames are documented so
that the skills can find the handles: bodies face -y (their front, drawers and doors open
towards -y) and their origin is the centre of the outer box.
"""

from __future__ import annotations

from dataclasses import dataclass

WALL = 0.01           # box and drawer wall thickness (m)
PANEL = 0.02          # cabinet and appliance panel thickness (m)
LID_OPEN = 1.60       # rad: a lid's angle when the box is open (past upright: it rests on its limit)
LID_MAX = 1.64
DRAWER_OPEN = 0.30    # m: a drawer's travel when open
DRAWER_MAX = 0.33
DOOR_OPEN = 0.80      # rad (46°: wide enough for the hand; the extraction calls a door open past 0.35)
KNOB_ON = 1.20        # rad: a switch knob's angle when the appliance is on
KNOB_MAX = 1.5708


@dataclass(frozen=True, slots=True)
class JointSpec:
    """One articulated joint of a generated URDF and the link it moves."""

    name: str       # URDF joint name
    link: str       # the moving link
    role: str       # lid, drawer, door or knob
    open_value: float
    closed_value: float = 0.0


def _rgba(rgba: tuple[float, float, float, float]) -> str:
    return " ".join(f"{c:.3f}" for c in rgba)


def _box(xyz: tuple[float, float, float], size: tuple[float, float, float], rgba: tuple, name: str) -> str:
    o = " ".join(f"{v:.4f}" for v in xyz)
    s = " ".join(f"{v:.4f}" for v in size)
    return (f'<visual><origin xyz="{o}"/><geometry><box size="{s}"/></geometry>'
            f'<material name="{name}"><color rgba="{_rgba(rgba)}"/></material></visual>'
            f'<collision><origin xyz="{o}"/><geometry><box size="{s}"/></geometry></collision>')


def _link(name: str, mass: float, shapes: list[str], com: tuple[float, float, float] = (0, 0, 0)) -> str:
    c = " ".join(f"{v:.4f}" for v in com)
    return (f'<link name="{name}"><inertial><origin xyz="{c}"/><mass value="{mass}"/>'
            f'<inertia ixx="0.002" ixy="0" ixz="0" iyy="0.002" iyz="0" izz="0.002"/></inertial>'
            + "".join(shapes) + "</link>")


def _joint(name: str, kind: str, parent: str, child: str, xyz: tuple, axis: tuple, lo: float, hi: float,
           damping: float = 0.5) -> str:
    o = " ".join(f"{v:.4f}" for v in xyz)
    a = " ".join(f"{v:g}" for v in axis)
    return (f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
            f'<origin xyz="{o}"/><axis xyz="{a}"/><limit lower="{lo}" upper="{hi}" effort="50" velocity="2"/>'
            f'<dynamics damping="{damping}" friction="0.0"/></joint>')


EAR_OUT = 0.05    # m: how far a box's carry tab sticks out of its wall
EAR_T = 0.012     # m: the tab's thickness (what the fingers pinch)
EAR_H = 0.02      # m: its height (its top is the box's top)


def ear_centre(size: tuple[float, float, float], side: int) -> tuple[float, float, float]:
    """Where a box's carry tab (side +1 or -1, along the box's y) is pinched, in its link frame:
    1.5 cm in from the tab's outer end, at the tab's middle height."""
    sx, sy, sz = size
    return (0.0, side * (sy / 2 + EAR_OUT - 0.015), sz / 2 - EAR_H / 2)


def lid_tab(size: tuple[float, float, float]) -> tuple[float, float, float]:
    """The handle tab's centre in the lid link's frame."""
    return (-size[0] - 0.02, 0.0, WALL / 2)


def box_urdf(size: tuple[float, float, float], rgba: tuple, *, lid: bool = True,
             mass: float = 0.4) -> tuple[str, tuple[JointSpec, ...]]:
    """An open-topped box (bottom and four walls), with a lid hinged at its +x top edge.

    The lid's joint turns about +y; a positive angle lifts the lid's free (-x) edge, where a
    small handle tab sticks out.
    """
    sx, sy, sz = size
    t = WALL
    hw = sz - 2 * t if lid else sz - t
    zc = -sz / 2 + t + hw / 2
    body = [_box((0, 0, -sz / 2 + t / 2), (sx, sy, t), rgba, "b0"),
            _box((sx / 2 - t / 2, 0, zc), (t, sy, hw), rgba, "b1"),
            _box((-sx / 2 + t / 2, 0, zc), (t, sy, hw), rgba, "b2"),
            _box((0, sy / 2 - t / 2, zc), (sx - 2 * t, t, hw), rgba, "b3"),
            _box((0, -sy / 2 + t / 2, zc), (sx - 2 * t, t, hw), rgba, "b4")]
    # two carry tabs ("ears") on the +-y walls, flush with the top: a fin sticking out EAR_OUT,
    # EAR_T thick, which two fingers pinch from above across its thickness (the hand stays above
    # the lid; nothing stands above the top, so boxes still stack)
    for s in (1, -1):
        body.append(_box((0.0, s * (sy / 2 + EAR_OUT / 2), sz / 2 - EAR_H / 2), (EAR_T, EAR_OUT, EAR_H), rgba, f"e{s}"))
    parts = [_link("body", mass, body, (0, 0, -sz / 4))]
    joints: tuple[JointSpec, ...] = ()
    if lid:
        dark = tuple(c * 0.8 for c in rgba[:3]) + (rgba[3],)
        lid_shapes = [_box((-sx / 2, 0, t / 2), (sx, sy, t), dark, "l0"),
                      _box((-sx - 0.02, 0, t / 2), (0.04, 0.03, t), (0.2, 0.2, 0.2, 1), "l1")]
        parts.append(_link("lid", 0.05, lid_shapes, (-sx / 2, 0, t / 2)))
        parts.append(_joint("lid_hinge", "revolute", "body", "lid", (sx / 2, 0, sz / 2 - t), (0, 1, 0), 0.0, LID_MAX,
                            damping=0.02))
        joints = (JointSpec("lid_hinge", "lid", "lid", LID_OPEN),)
    return f'<robot name="box">{"".join(parts)}</robot>', joints


def drawer_geometry(size: tuple[float, float, float], drawers: int) -> list[tuple[float, float]]:
    """(centre z, tier height) of each drawer tier, top to bottom, in the cabinet's frame."""
    sx, sy, sz = size
    inner = sz - 2 * PANEL
    h = (inner - (drawers - 1) * PANEL) / drawers
    out = []
    for k in range(drawers):
        top = sz / 2 - PANEL - k * (h + PANEL)
        out.append((top - h / 2, h))
    return out


TRAY_WALL = 0.09   # m: a drawer is a tray with low walls (things go in over its front, under the drawer above)


def drawer_handle(size: tuple[float, float, float], drawers: int, k: int) -> tuple[float, float, float]:
    """The centre of drawer ``k``'s handle in its link frame (the tier's centre)."""
    _, h = drawer_geometry(size, drawers)[k]
    hd = h - 0.015
    hw = min(TRAY_WALL, hd)
    return (0.0, -size[1] / 2 - 0.02, -hd / 2 + hw / 2)


def cabinet_urdf(size: tuple[float, float, float], drawers: int, rgba: tuple) -> tuple[str, tuple[JointSpec, ...]]:
    """A carcass (back, sides, top, bottom, dividers) and ``drawers`` trays on prismatic joints along -y,
    each with a handle block on its front."""
    sx, sy, sz = size
    t = PANEL
    shapes = [_box((0, sy / 2 - t / 2, 0), (sx, t, sz), rgba, "c0"),
              _box((sx / 2 - t / 2, 0, 0), (t, sy, sz), rgba, "c1"),
              _box((-sx / 2 + t / 2, 0, 0), (t, sy, sz), rgba, "c2"),
              _box((0, 0, sz / 2 - t / 2), (sx - 2 * t, sy, t), rgba, "c3"),
              _box((0, 0, -sz / 2 + t / 2), (sx - 2 * t, sy, t), rgba, "c4")]
    tiers = drawer_geometry(size, drawers)
    for k, (zc, h) in enumerate(tiers[:-1]):
        shapes.append(_box((0, 0, zc - h / 2 - t / 2), (sx - 2 * t, sy - t, t), rgba, f"d{k}"))
    parts = [_link("carcass", 0.0, shapes)]
    specs = []
    w, d = sx - 2 * t - 0.01, sy - t - 0.01
    wt = WALL
    front = tuple(min(1.0, c * 0.85) for c in rgba[:3]) + (1.0,)
    for k, (zc, h) in enumerate(tiers):
        hd = h - 0.015
        hw = min(TRAY_WALL, hd)
        zw = -hd / 2 + hw / 2
        y0 = -sy / 2
        tray = [_box((0, y0 + d / 2, -hd / 2 + wt / 2), (w, d, wt), front, f"t{k}0"),
                _box((0, y0 + wt / 2, zw), (w, wt, hw), front, f"t{k}1"),
                _box((0, y0 + d - wt / 2, zw), (w, wt, hw), front, f"t{k}2"),
                _box((w / 2 - wt / 2, y0 + d / 2, zw), (wt, d, hw), front, f"t{k}3"),
                _box((-w / 2 + wt / 2, y0 + d / 2, zw), (wt, d, hw), front, f"t{k}4"),
                _box(drawer_handle((sx, sy, sz), drawers, k), (0.02, 0.04, 0.10), (0.25, 0.25, 0.25, 1), f"t{k}5")]
        link = f"drawer{k}"
        parts.append(_link(link, 1.0, tray, (0, y0 + d / 2, -hd / 4)))
        parts.append(_joint(f"slide{k}", "prismatic", "carcass", link, (0, 0, zc), (0, -1, 0), 0.0, DRAWER_MAX))
        specs.append(JointSpec(f"slide{k}", link, "drawer", DRAWER_OPEN))
    return f'<robot name="cabinet">{"".join(parts)}</robot>', tuple(specs)


def appliance_urdf(size: tuple[float, float, float], rgba: tuple, *, door: bool,
                   knob: bool = True) -> tuple[str, tuple[JointSpec, ...]]:
    """A hollow body with (optionally) a door hinged at its front-left edge (about -z, opening towards
    -y) and a switch knob on the front's control strip (about -y)."""
    sx, sy, sz = size
    t = PANEL
    strip = 0.08
    shapes = [_box((0, sy / 2 - t / 2, 0), (sx, t, sz), rgba, "a0"),
              _box((sx / 2 - t / 2, 0, 0), (t, sy, sz), rgba, "a1"),
              _box((-sx / 2 + t / 2, 0, 0), (t, sy, sz), rgba, "a2"),
              _box((0, 0, sz / 2 - t / 2), (sx - 2 * t, sy, t), rgba, "a3"),
              _box((0, 0, -sz / 2 + t / 2), (sx - 2 * t, sy, t), rgba, "a4"),
              _box((sx / 2 - strip / 2, -sy / 2 + t / 2, 0), (strip, t, sz), rgba, "a5")]
    if not door:
        shapes.append(_box((-strip / 2, -sy / 2 + t / 2, 0), (sx - strip, t, sz), rgba, "a6"))
    parts = [_link("body", 0.0, shapes)]
    specs = []
    if door:
        wd = sx - strip
        dark = tuple(c * 0.7 for c in rgba[:3]) + (1.0,)
        parts.append(_link("door", 0.3, [_box((wd / 2, -t / 2, 0), (wd, t, sz - 0.01), dark, "d0"),
                                         _box((wd - 0.03, -t - 0.02, 0), (0.02, 0.04, 0.1), (0.2, 0.2, 0.2, 1), "d1")],
                           (wd / 2, -t / 2, 0)))
        parts.append(_joint("door_hinge", "revolute", "body", "door", (-sx / 2, -sy / 2, 0), (0, 0, -1), 0.0, 1.6))
        specs.append(JointSpec("door_hinge", "door", "door", DOOR_OPEN))
    if knob:
        parts.append(_link("knob", 0.02, [_box((0, -0.02, 0), (0.03, 0.04, 0.012), (0.9, 0.1, 0.1, 1), "k0")]))
        parts.append(_joint("knob", "revolute", "body", "knob", (sx / 2 - strip / 2, -sy / 2, 0.0), (0, -1, 0),
                            0.0, KNOB_MAX))
        specs.append(JointSpec("knob", "knob", "knob", KNOB_ON))
    return f'<robot name="appliance">{"".join(parts)}</robot>', tuple(specs)
