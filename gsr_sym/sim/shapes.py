"""The shapes of graspable things and open containers: compound primitives at the catalogue's sizes.

Every shape is a list of primitives (boxes, cylinders, spheres) in the body frame, whose origin is
the centre of the shape's axis-aligned box at yaw 0 (so ``size`` is its AABB), and a grasp:

- ``top``: a top-down pinch across the whole thing (a cube, a carton, a can; a bottle or a vase
  at its neck: ``width`` is what the fingers close on, ``depth`` how far below the top they do);
- ``rim``: a top-down pinch across a wall of a concave thing (a bowl, a mug, a pot, a plate's or a
  tray's rim, a basket's side): ``pinches`` are the candidate points in the body frame with the
  direction the fingers close along;
- ``handle``: the same at a handle (a frying pan's);
- ``none``: nothing the Panda's 8 cm opening can take from above (a cutting board, a book lying
  flat, a chair, a potted plant): a pick fails ``no_grasp``.

A bowl is a bottom and a ring of wall segments, so it is concave and things go in it; a mug is
such a cup with a handle; a bottle a body with a neck; a plate a disc with a rim.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

RING = 12          # wall segments of a round wall (pybullet's visual arrays take at most 16 shapes)
WALL_T = 0.008     # m: the wall of a bowl, mug, pot or basket
RIM_T = 0.008      # m: a plate's or tray's rim
BOTTOM_T = 0.008   # m


@dataclass(frozen=True, slots=True)
class Part:
    geom: str                        # box, cylinder or sphere
    dims: tuple[float, ...]          # box: half extents; cylinder: (radius, length); sphere: (radius,)
    pos: tuple[float, float, float]
    yaw: float = 0.0


@dataclass(frozen=True, slots=True)
class Pinch:
    """A place the fingers pinch: its point (body frame) and the direction they close along (rad)."""

    point: tuple[float, float, float]
    across: float
    width: float                     # what the fingers close on (m)


@dataclass(frozen=True, slots=True)
class Shape:
    name: str
    parts: tuple[Part, ...]
    size: tuple[float, float, float]
    grasp: str                       # top, rim, handle or none
    pinches: tuple[Pinch, ...] = ()
    width: float | None = None       # top grasp: the width closed on (None: the AABB's narrow side)
    depth: float = 0.015             # top grasp: below the top
    concave: bool = False            # things go inside it
    why: str = ""                    # grasp none: why


BOXES = {"cube", "butter", "cream_cheese", "popcorn", "cookies", "milk", "orange_juice", "book", "chair",
         "cutting_board", "box_item"}
CANS = {"yogurt", "tomato_sauce", "corn", "tuna", "can"}
BOTTLES = {"ketchup", "mustard", "mayo", "bbq_sauce", "bottle", "vase", "wine_bottle"}
CUPS = {"mug", "cup"}
BOWLS = {"bowl", "pot", "colander"}
PLATES = {"plate"}
TRAYS = {"tray"}
BASKETS = {"basket", "caddy"}
PANS = {"pan"}
PLANTS = {"plant"}


def shape_for(category: str, size: tuple[float, float, float], *, max_opening: float = 0.08) -> Shape:
    """The shape of a ``category`` thing whose AABB is ``size`` (x, y, z)."""
    sx, sy, sz = size
    if category in CANS:
        d = min(sx, sy)
        return _top("cylinder", (Part("cylinder", (d / 2, sz), (0, 0, 0)),), (d, d, sz), max_opening)
    if category in BOTTLES:
        return _bottle(size, max_opening)
    if category in CUPS:
        return _mug(size)
    if category in BOWLS:
        return _bowl(category, size)
    if category in PLATES:
        return _plate(size)
    if category in TRAYS:
        return _tray(size)
    if category in BASKETS:
        return _basket(size)
    if category in PANS:
        return _pan(size)
    if category in PLANTS:
        return Shape("plant", (Part("cylinder", (0.35 * sx, 0.45 * sz), (0, 0, -0.275 * sz)),
                               Part("sphere", (sx / 2,), (0, 0, sz / 2 - sx / 2))), size, "none",
                     why="a potted plant: its foliage is over the pot's rim")
    return _top("box", (Part("box", (sx / 2, sy / 2, sz / 2), (0, 0, 0)),), size, max_opening)


def _top(name: str, parts: tuple[Part, ...], size: tuple[float, float, float], max_opening: float,
         width: float | None = None, depth: float = 0.015) -> Shape:
    w = min(size[0], size[1]) if width is None else width
    if w > max_opening - 0.008:  # 4 mm either side of the open fingers
        return Shape(name, parts, size, "none", why=f"{w * 100:.0f} cm across, wider than the fingers can take")
    return Shape(name, parts, size, "top", width=width, depth=depth)


def _bottle(size: tuple[float, float, float], max_opening: float) -> Shape:
    sx, sy, sz = size
    body_h, neck_h = 0.7 * sz, 0.3 * sz
    r = max(0.011, 0.3 * min(sx, sy))
    z_body = -sz / 2 + body_h / 2
    if abs(sx - sy) < 1e-6:
        body = Part("cylinder", (sx / 2, body_h), (0, 0, z_body))
    else:
        body = Part("box", (sx / 2, sy / 2, body_h / 2), (0, 0, z_body))
    neck = Part("cylinder", (r, neck_h), (0, 0, sz / 2 - neck_h / 2))
    return _top("bottle", (body, neck), size, max_opening, width=2 * r, depth=min(0.02, neck_h / 2))


def _ring(cx: float, cy: float, radius: float, t: float, z0: float, h: float, n: int = RING,
          skip: frozenset[int] = frozenset()) -> list[Part]:
    chord = 2 * radius * math.tan(math.pi / n) + 0.002
    out = []
    for i in range(n):
        if i in skip:
            continue
        a = 2 * math.pi * i / n
        r = radius - t / 2
        out.append(Part("box", (t / 2, chord / 2, h / 2), (cx + r * math.cos(a), cy + r * math.sin(a), z0 + h / 2), a))
    return out


def _ring_pinches(radius: float, t: float, z_top: float, n: int = RING, skip=()) -> tuple[Pinch, ...]:
    out = []
    for i in range(n):
        if i in skip:
            continue
        a = 2 * math.pi * i / n
        r = radius - t / 2
        out.append(Pinch((r * math.cos(a), r * math.sin(a), z_top), a, t))
    return tuple(out)


def _bowl(name: str, size: tuple[float, float, float]) -> Shape:
    sx, sy, sz = size
    radius = min(sx, sy) / 2
    z0 = -sz / 2
    parts = [Part("cylinder", (radius - WALL_T / 2, BOTTOM_T), (0, 0, z0 + BOTTOM_T / 2))]
    parts += _ring(0, 0, radius, WALL_T, z0, sz)
    return Shape(name if name != "colander" else "bowl", tuple(parts), (2 * radius, 2 * radius, sz), "rim",
                 _ring_pinches(radius, WALL_T, sz / 2), concave=True)


def _mug(size: tuple[float, float, float]) -> Shape:
    sx, sy, sz = size
    handle = 0.018
    d = min(sx - handle, sy)
    radius = d / 2
    cx = -handle / 2     # the cup's centre, the handle on +x
    z0 = -sz / 2
    parts = [Part("cylinder", (radius - WALL_T / 2, BOTTOM_T), (cx, 0, z0 + BOTTOM_T / 2))]
    parts += _ring(cx, 0, radius, WALL_T, z0, sz)
    hx = cx + radius + handle / 2
    parts += [Part("box", (0.004, 0.006, 0.3 * sz), (hx + handle / 2 - 0.004 - 0.001, 0, 0)),
              Part("box", (handle / 2, 0.006, 0.004), (hx - 0.001, 0, 0.3 * sz)),
              Part("box", (handle / 2, 0.006, 0.004), (hx - 0.001, 0, -0.3 * sz))]
    # the rim away from the handle (segments 0, 1 and 15 face it)
    skip = (0, 1, RING - 1)
    pinches = tuple(Pinch((cx + p.point[0], p.point[1], p.point[2]), p.across, p.width)
                    for p in _ring_pinches(radius, WALL_T, sz / 2, skip=skip))
    return Shape("mug", tuple(parts), (d + handle, d, sz), "rim", pinches, concave=True)


def _plate(size: tuple[float, float, float]) -> Shape:
    sx, sy, sz = size
    radius = min(sx, sy) / 2
    z0 = -sz / 2
    base = min(0.01, sz / 3)
    parts = [Part("cylinder", (radius - RIM_T / 2, base), (0, 0, z0 + base / 2))]
    parts += _ring(0, 0, radius, RIM_T, z0, sz)
    return Shape("plate", tuple(parts), (2 * radius, 2 * radius, sz), "rim",
                 _ring_pinches(radius, RIM_T, sz / 2), concave=True)


def _rect_walls(sx: float, sy: float, z0: float, h: float, t: float) -> list[Part]:
    return [Part("box", (t / 2, sy / 2, h / 2), (sx / 2 - t / 2, 0, z0 + h / 2)),
            Part("box", (t / 2, sy / 2, h / 2), (-sx / 2 + t / 2, 0, z0 + h / 2)),
            Part("box", (sx / 2 - t, t / 2, h / 2), (0, sy / 2 - t / 2, z0 + h / 2)),
            Part("box", (sx / 2 - t, t / 2, h / 2), (0, -sy / 2 + t / 2, z0 + h / 2))]


def _rect_pinches(sx: float, sy: float, t: float, z_top: float) -> tuple[Pinch, ...]:
    out = []
    for f in (-0.25, 0.0, 0.25):
        out.append(Pinch((f * sx, sy / 2 - t / 2, z_top), math.pi / 2, t))
        out.append(Pinch((f * sx, -sy / 2 + t / 2, z_top), -math.pi / 2, t))
        out.append(Pinch((sx / 2 - t / 2, f * sy, z_top), 0.0, t))
        out.append(Pinch((-sx / 2 + t / 2, f * sy, z_top), math.pi, t))
    return tuple(out)


def _tray(size: tuple[float, float, float]) -> Shape:
    sx, sy, sz = size
    z0 = -sz / 2
    base = min(0.01, sz / 3)
    parts = [Part("box", (sx / 2 - RIM_T, sy / 2 - RIM_T, base / 2), (0, 0, z0 + base / 2))]
    parts += _rect_walls(sx, sy, z0, sz, RIM_T)
    return Shape("tray", tuple(parts), size, "rim", _rect_pinches(sx, sy, RIM_T, sz / 2), concave=True)


def _basket(size: tuple[float, float, float]) -> Shape:
    sx, sy, sz = size
    z0 = -sz / 2
    parts = [Part("box", (sx / 2 - WALL_T, sy / 2 - WALL_T, BOTTOM_T / 2), (0, 0, z0 + BOTTOM_T / 2))]
    parts += _rect_walls(sx, sy, z0, sz, WALL_T)
    return Shape("basket", tuple(parts), size, "rim", _rect_pinches(sx, sy, WALL_T, sz / 2), concave=True)


def _pan(size: tuple[float, float, float]) -> Shape:
    """A frying pan: a disc with a low rim and a straight handle along +x (the catalogue's size
    is the pan's; the handle adds 12 cm)."""
    sx, sy, sz = size
    radius = min(sx, sy) / 2
    z0 = -sz / 2
    handle_l, handle_w = 0.12, 0.02
    parts = [Part("cylinder", (radius - RIM_T / 2, 0.008), (-handle_l / 2, 0, z0 + 0.004))]
    parts += _ring(-handle_l / 2, 0, radius, RIM_T, z0, sz)
    hx = -handle_l / 2 + radius + handle_l / 2
    parts.append(Part("box", (handle_l / 2, handle_w / 2, 0.008), (hx, 0, sz / 2 - 0.008)))
    pinch = Pinch((hx + handle_l / 4, 0, sz / 2), math.pi / 2, handle_w)
    return Shape("pan", tuple(parts), (2 * radius + handle_l, 2 * radius, sz), "handle", (pinch,))


def make_body(p, shape: Shape, rgba: tuple, pos: list[float], orn, *, mass: float) -> int:
    """One pybullet body of ``shape`` (a compound of its primitives) at ``pos``/``orn``."""
    geoms = {"box": p.GEOM_BOX, "cylinder": p.GEOM_CYLINDER, "sphere": p.GEOM_SPHERE}
    kw_col: dict = {"shapeTypes": [], "halfExtents": [], "radii": [], "lengths": [], "collisionFramePositions": [],
                    "collisionFrameOrientations": []}
    for part in shape.parts:
        kw_col["shapeTypes"].append(geoms[part.geom])
        kw_col["halfExtents"].append(list(part.dims) if part.geom == "box" else [0, 0, 0])
        kw_col["radii"].append(part.dims[0] if part.geom != "box" else 0.0)
        kw_col["lengths"].append(part.dims[1] if part.geom == "cylinder" else 0.0)
        kw_col["collisionFramePositions"].append(list(part.pos))
        kw_col["collisionFrameOrientations"].append(list(p.getQuaternionFromEuler((0, 0, part.yaw))))
    col = p.createCollisionShapeArray(**kw_col)
    kw_vis = {"shapeTypes": kw_col["shapeTypes"], "halfExtents": kw_col["halfExtents"], "radii": kw_col["radii"],
              "lengths": kw_col["lengths"], "visualFramePositions": kw_col["collisionFramePositions"],
              "visualFrameOrientations": kw_col["collisionFrameOrientations"],
              "rgbaColors": [list(rgba)] * len(shape.parts)}
    if len(shape.parts) > 16:  # pybullet's createVisualShapeArray crashes past 16 shapes
        raise ValueError(f"a {shape.name} of {len(shape.parts)} parts: at most 16")
    vis = p.createVisualShapeArray(**kw_vis)
    return p.createMultiBody(mass, col, vis, basePosition=pos, baseOrientation=orn)


#: open containers built as their shape (not as a lidless box)
SHAPED_CONTAINERS = BOWLS | BASKETS | CUPS

#: sizes (x, y, z in m) of categories with no catalogue asset (LIBERO's imports give no AABBs)
DEFAULT_SIZES: dict[str, tuple[float, float, float]] = {
    "bottle": (0.07, 0.07, 0.25), "wine_bottle": (0.07, 0.07, 0.28), "can": (0.065, 0.065, 0.10),
    "cup": (0.09, 0.08, 0.09), "caddy": (0.30, 0.18, 0.10),
    # furniture of LIBERO's scenes
    "dresser": (0.5, 0.45, 0.9), "stove": (0.5, 0.4, 0.08), "shelf": (0.5, 0.3, 0.45), "region": (0.3, 0.3, 0.01),
}
