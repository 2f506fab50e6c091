"""Meta-skills: one per domain action, each a sequence of typed waypoints grounded in the current poses.

Waypoint kinds:

- ``base``: move the mobile base (the Panda's stand) to the action's base pose;
- ``free``: a joint-space motion to a grasp-frame pose (straight line, else RRT*);
- ``cartesian``: a short straight approach or retreat of the grasp frame;
- ``gripper``: set the finger opening, and attach (fixed constraint) or detach an object;
- ``follow_joint``: drive an articulated joint (lid, drawer, door, knob) to a value along its own
  axis while the hand keeps its grasp on the handle.

Grasps: top-down for things on surfaces and in boxes (symmetric yaws, the one with a valid IK and
the least wrist rotation wins; a bottle at its neck), from the front (-y) for drawers and appliance
doors.  Things wider than the Panda's 8 cm opening are pinched at a wall: a box at one of its carry
tabs, a bowl, mug, plate, tray or basket at its rim, a pan at its handle (gsr_sym.sim.shapes); what
has none (a cutting board) fails ``no_grasp``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from gsr_sym.sim.errors import SimError, SkillError
from gsr_sym.sim.urdf import EAR_H, PANEL, TRAY_WALL, drawer_handle, ear_centre, lid_tab
from gsr_sym.sim.world import World, container_slots, footprint

Pose3 = tuple[tuple[float, float, float], tuple[float, float, float, float] | None]  # None: keep the hand's
APPROACH = 0.12      # m above (or in front of) a grasp
FRONT_APPROACH = 0.08  # m in front of a handle
FRONT_BASE_ABOVE = 0.15  # m: for a level hand the base stands this much above the target (reach 0.35-0.75 m)
LIFT = 0.14          # m lifted after a pick
BASE_REACH = 0.5     # m from the base to a top-down target
BASE_CLEAR = 0.15    # m from a furniture edge to the base
TORSO_BELOW = 0.25   # m: a top-down target at most this far above the base
LID_REACH = 0.40     # m: the highest point of a lid tab's arc at most this far above the base
TOP_CONTACT = 0.008  # m: grasp frame above the top in a top contact grasp
EAR_OPENING = 0.04   # m: the fingers' opening around a box's carry tab
EAR_PINCH = 0.012    # m: the grasp frame below the carry tab's top
MAX_OPENING = 0.08
GRASP_DEPTH = 0.015  # m: the grasp frame below an item's top
FINGER_ROOM = 0.016  # m: the fingers open this much wider than the thing they close on
APPLIANCE_STRIP = 0.08  # m: an appliance's control strip beside its door (urdf.appliance_urdf)
DOOR_SIDE = 0.30     # m: the base stands this far right of a door's handle
FINGERTIP = 0.032    # m: the finger pads reach this far below the grasp frame (they must not touch the floor under)


@dataclass(frozen=True, slots=True)
class Waypoint:
    kind: str                                  # base, free, cartesian, gripper, follow_joint
    name: str
    pose: Pose3 | None = None                  # grasp-frame target (free, cartesian)
    base: tuple[tuple[float, float, float], float] | None = None
    width: float | None = None                 # gripper opening
    attach: str | None = None
    detach: bool = False
    joint: tuple[str, bool, float] | None = None  # (node, is_knob, target value)
    handle: tuple[str, int, bool] | None = None   # grip a handle: (node, link, point-to-point pinch?)
    touch: frozenset[str] = frozenset()        # nodes the motion may touch
    yaws: tuple[float, ...] = ()               # alternative grasp yaws (free to a top-down pose)
    offset: tuple[float, float, float] | None = None  # a cartesian move relative to where the hand is
    optional: bool = False                     # a failed retreat falls back to a planned tuck
    probe: tuple[float, float, float] | None = None  # a yaw must also reach pose + probe (the grasp below)
    probe_touch: frozenset[str] = frozenset()  # ... where it may touch these

    def to_dict(self) -> dict:
        d: dict = {"kind": self.kind, "name": self.name}
        if self.pose is not None:
            d["pose"] = [round(v, 4) for v in self.pose[0]]
        if self.base is not None:
            d["base"] = [round(v, 3) for v in self.base[0]] + [round(self.base[1], 3)]
        if self.width is not None:
            d["width"] = self.width
        if self.attach:
            d["attach"] = self.attach
        if self.detach:
            d["detach"] = True
        if self.joint is not None:
            d["joint"] = {"node": self.joint[0], "knob": self.joint[1], "target": self.joint[2]}
        return d


def down(p, yaw: float) -> tuple[float, float, float, float]:
    return tuple(p.getQuaternionFromEuler((math.pi, 0.0, yaw)))  # type: ignore[return-value]


def front(p, roll: float = 0.0) -> tuple[float, float, float, float]:
    """The grasp frame pointing +y (into a cabinet); fingers close along world z, or x with roll=pi/2."""
    q = p.getQuaternionFromEuler((-math.pi / 2, 0.0, 0.0))
    _, r = p.multiplyTransforms((0, 0, 0), q, (0, 0, 0), p.getQuaternionFromEuler((0, 0, roll)))
    return tuple(r)  # type: ignore[return-value]


# -- where the base stands -------------------------------------------------------------

def _furniture_of(world: World, node: str) -> str | None:
    g = world.graph
    cur: str | None = node
    seen = set()
    while cur is not None and cur not in seen:
        seen.add(cur)
        if world.kinds.get(cur) in ("furniture", "cabinet", "appliance"):
            return cur
        if world.kinds.get(cur) == "drawer":
            return g.parent_of(cur)
        sup = g.support_of(cur)
        cur = sup.target if sup is not None else None
    return None


def base_for_top(world: World, target: tuple[float, float, float], furniture: str | None) -> tuple[tuple, float]:
    """The base pose for a top-down target: beside the furniture's nearer long edge."""
    tx, ty, tz = target
    if furniture is not None and furniture in world.bodies:
        lo, hi = world.aabb(furniture)
    else:
        lo, hi = (tx - 0.1, ty - 0.1, 0.0), (tx + 0.1, ty + 0.1, tz)
    cy = (lo[1] + hi[1]) / 2
    if ty <= cy:
        y = min(ty - BASE_REACH, lo[1] - BASE_CLEAR)
        yaw = math.pi / 2
    else:
        y = max(ty + BASE_REACH, hi[1] + BASE_CLEAR)
        yaw = -math.pi / 2
    # the torso: at the furniture's top, raised for a high target (an upright lid's handle)
    z = max(0.0, hi[2] - 0.05, tz - TORSO_BELOW) if furniture is not None else max(0.0, tz - 0.1)
    return (tx, y, z), yaw


def base_for_front(world: World, target: tuple[float, float, float], front_y: float,
                   offset: float = 0.62) -> tuple[tuple, float]:
    tx, ty, tz = target
    return (tx, front_y - offset, max(0.0, tz + FRONT_BASE_ABOVE)), math.pi / 2


# -- grasps ------------------------------------------------------------------------------

def _top_grasp(world: World, node: str) -> tuple[tuple[float, float, float], float, float, bool]:
    """(grasp point, finger opening, closed width, top-contact?) of a top-down grasp of ``node``."""
    lo, hi = world.aabb(node) if world.kinds[node] == "item" else world.shell(node)
    if world.kinds[node] != "item":
        lo, hi = world.aabb(node)
    cx, cy = (lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2
    w = min(hi[0] - lo[0], hi[1] - lo[1])
    h = hi[2] - lo[2]
    shape = world.shapes.get(node)
    depth = GRASP_DEPTH
    if shape is not None and shape.width is not None:  # a bottle's or a vase's neck
        w, depth = shape.width, shape.depth
    elif shape is not None:  # its own narrow side, not the turned AABB's
        w = min(shape.size[0], shape.size[1])
    if w > MAX_OPENING - 0.008:
        raise SkillError("no_grasp", f"{node} is {w * 100:.0f} cm across, wider than the fingers can take")
    z = max(hi[2] - depth, lo[2] + FINGERTIP)
    return (cx, cy, z), min(MAX_OPENING, w + FINGER_ROOM), max(0.0, w - 0.004), False


def _ear_grasp(world: World, node: str) -> tuple[tuple[float, float, float], tuple[float, ...]]:
    """A box is too wide for the fingers: it is picked by one of its two carry handles (the one
    nearer the robot's base), pinched from above across the bar."""
    p = world.p
    pos, orn = p.getBasePositionAndOrientation(world.bodies[node])
    inertial = p.getDynamicsInfo(world.bodies[node], -1)[3]  # the base frame is its centre of mass
    ip, io = p.invertTransform(inertial, (0, 0, 0, 1))
    pos, orn = p.multiplyTransforms(pos, orn, ip, io)  # the URDF frame
    bx, by = world.base_pose[0][:2]
    best = None
    for side in (1, -1):
        c, _ = p.multiplyTransforms(pos, orn, ear_centre(world.sizes[node], side), (0, 0, 0, 1))
        d = math.dist(c[:2], (bx, by))
        if best is None or d < best[0]:
            best = (d, c)
    c = best[1]  # type: ignore[index]
    yaw = p.getEulerFromQuaternion(orn)[2]
    grasp = (c[0], c[1], c[2] + EAR_H / 2 - EAR_PINCH)
    return grasp, (yaw + math.pi / 2, yaw - math.pi / 2)  # the fingers close along the box's x, across the tab


def _pinch_grasp(world: World, node: str, shape) -> tuple[tuple[float, float, float], tuple[float, ...]]:
    """A rim or handle pinch (gsr_sym.sim.shapes): the candidate nearest the robot's base, the
    fingers closing across the wall; the grasp frame 1 cm below the rim, its fingertips clear of
    what the thing stands on."""
    p = world.p
    pos, orn = p.getBasePositionAndOrientation(world.bodies[node])
    yaw = p.getEulerFromQuaternion(orn)[2]
    lo, _ = world.aabb(node)
    bx, by = world.base_pose[0][:2]
    sup = world.graph.support_of(node)
    inner = None
    if sup is not None and sup.relation == "inside" and sup.target in world.bodies:
        # in a box or a drawer: the side facing its middle, where the fingers have room
        clo, chi = world.shell(sup.target)
        bx, by = (clo[0] + chi[0]) / 2, (clo[1] + chi[1]) / 2
        inner = (clo[0] + 0.012, clo[1] + 0.012, chi[0] - 0.012, chi[1] - 0.012, chi[2])
    cands = []
    for pinch in shape.pinches:
        c, _ = p.multiplyTransforms(pos, orn, pinch.point, (0, 0, 0, 1))
        cands.append((math.dist(c[:2], (bx, by)), c, pinch))
    cands.sort(key=lambda t: t[0])
    # the hand (21 cm along the fingers' closing line, 8 cm across) must come down clear of the
    # things around that stand higher than the rim: the nearest candidate with room wins
    tall = []
    for n in world.bodies:
        if n == node or world.kinds.get(n) not in ("item", "box", "container") or (sup and n == sup.target):
            continue
        olo, ohi = world.aabb(n)
        tall.append((olo, ohi))
    _, c, pinch = cands[0]
    for _, cc, pc in cands:
        a = yaw + pc.across
        ux, uy = math.cos(a), math.sin(a)
        corners = [(cc[0] + sa * 0.105 * ux - sb * 0.04 * uy, cc[1] + sa * 0.105 * uy + sb * 0.04 * ux)
                   for sa in (-1, 1) for sb in (-1, 1)]
        hx0, hx1 = min(q[0] for q in corners), max(q[0] for q in corners)
        hy0, hy1 = min(q[1] for q in corners), max(q[1] for q in corners)
        walls_ok = inner is None or cc[2] + 0.02 > inner[4] or (
            hx0 > inner[0] and hy0 > inner[1] and hx1 < inner[2] and hy1 < inner[3])
        if walls_ok and not any(ohi[2] > cc[2] + 0.02 and olo[0] < hx1 and ohi[0] > hx0 and olo[1] < hy1
                                and ohi[1] > hy0 for olo, ohi in tall):
            c, pinch = cc, pc
            break
    z = max(c[2] - 0.01, lo[2] + 0.02)
    across = yaw + pinch.across
    return (c[0], c[1], z), (across + math.pi / 2, across - math.pi / 2)


def _yaws(world: World, node: str) -> tuple[float, ...]:
    """Symmetric top-down yaws of a box-shaped object, least wrist rotation first."""
    _, orn = world.pose(node)
    yaw = world.p.getEulerFromQuaternion(orn)[2]
    base_yaw = world.base_pose[1]
    cands = [yaw + k * math.pi / 2 for k in range(4)]
    # the wrist's neutral yaw for a top-down grasp is the base's yaw
    def cost(a: float) -> float:
        d = (a - base_yaw + math.pi) % (2 * math.pi) - math.pi
        return abs(d)
    return tuple(sorted(cands, key=cost))


def _raise(pose: Pose3, dz: float) -> Pose3:
    (x, y, z), o = pose
    return (x, y, z + dz), o


def _shift_y(pose: Pose3, dy: float) -> Pose3:
    (x, y, z), o = pose
    return (x, y + dy, z), o


# -- the skills ------------------------------------------------------------------------------

def pick(world: World, obj: str, source: str | None) -> list[Waypoint]:
    p = world.p
    in_drawer = source is not None and world.kinds.get(source) == "drawer"
    touch = frozenset({obj} | ({source} if source else set()))
    if in_drawer:
        lo, hi = world.aabb(obj)
        slo, _ = world.shell(source)  # type: ignore[arg-type]
        c = ((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, (lo[2] + hi[2]) / 2)
        w = hi[0] - lo[0]
        o = front(p, math.pi / 2)
        z_enter = slo[2] + TRAY_WALL + 0.03 + (hi[2] - lo[2]) / 2
        out_y = slo[1] - 0.04
        front_y = world.shell(world.graph.parent_of(source) or source)[0][1]  # type: ignore[arg-type]
        base = base_for_front(world, (c[0], c[1], z_enter), front_y, offset=0.75)
        return [Waypoint("base", "base", base=base),
                Waypoint("gripper", "open", width=min(MAX_OPENING, w + 0.03)),
                Waypoint("free", "pregrasp", pose=((c[0], out_y, z_enter), o)),
                Waypoint("cartesian", "over", pose=((c[0], c[1], z_enter), o), touch=touch),
                Waypoint("cartesian", "grasp", pose=(c, o), touch=touch),
                Waypoint("gripper", "close", width=max(0.0, w - 0.004), attach=obj, touch=touch),
                Waypoint("cartesian", "lift", pose=((c[0], c[1], z_enter), o), touch=touch),
                Waypoint("cartesian", "retreat", pose=((c[0], out_y, z_enter), o), touch=touch)]
    shape = world.shapes.get(obj)
    if shape is not None and shape.grasp == "none":
        raise SkillError("no_grasp", f"{obj} ({shape.name}): {shape.why}")
    if shape is not None and shape.grasp in ("rim", "handle"):
        point, yaws = _pinch_grasp(world, obj, shape)
        opening, closed, contact = EAR_OPENING, 0.0, False
    elif world.kinds[obj] in ("box", "container"):
        point, yaws = _ear_grasp(world, obj)
        opening, closed, contact = EAR_OPENING, 0.0, False
    else:
        point, opening, closed, contact = _top_grasp(world, obj)
        yaws = _yaws(world, obj)
        sx, sy, _ = world.sizes[obj]
        if shape is not None and shape.width is None and abs(sx - sy) > 0.005:
            # the fingers close across the narrow side (along the body's y when it is the narrower)
            body_yaw = p.getEulerFromQuaternion(world.pose(obj)[1])[2]
            want = body_yaw if sy < sx else body_yaw + math.pi / 2
            yaws = tuple(a for a in yaws if abs(math.sin(a - want)) < 0.1)
    # reaching into a box the hand must not touch its walls; lifting out, the object leaves its bottom
    down_touch = frozenset({obj}) if source is not None and world.kinds.get(source) in ("box", "container") else touch
    base = base_for_top(world, point, _furniture_of(world, obj))
    pose = (point, down(p, yaws[0]))
    return [Waypoint("base", "base", base=base),
            Waypoint("gripper", "open", width=opening if not contact else 0.0),
            Waypoint("free", "pregrasp", pose=_raise(pose, APPROACH), yaws=yaws, probe=(0.0, 0.0, -APPROACH),
                     probe_touch=down_touch),
            Waypoint("cartesian", "grasp", pose=(point, None), touch=down_touch),
            Waypoint("gripper", "close", width=closed, attach=obj, touch=touch),
            Waypoint("cartesian", "lift", pose=(_raise(pose, LIFT)[0], None), touch=touch)]


def _held_extent(world: World) -> tuple[float, float, float, float]:
    """(bottom below the grasp frame, half x, half y, height) of the held object as it hangs now."""
    g = world.grasp
    assert g is not None
    lo, hi = world.aabb(g.node)
    ep, _ = world.ee()
    return ep[2] - lo[2], (hi[0] - lo[0]) / 2, (hi[1] - lo[1]) / 2, hi[2] - lo[2]


def free_spot(world: World, surface: str, obj: str, near: tuple[float, float]) -> tuple[float, float]:
    """A free place on a furniture top for ``obj``, nearest ``near``."""
    lo, hi = world.aabb(surface)
    fx, fy = footprint(obj, world.sizes, world.kinds)
    others = []
    for n, b in world.bodies.items():
        if n in (obj, surface) or world.kinds[n] in ("floor",) or b in world.fixed and world.kinds[n] != "drawer":
            continue
        olo, ohi = world.aabb(n)
        if olo[2] > hi[2] + 0.3 or ohi[2] < hi[2] - 0.01:
            continue
        others.append((olo, ohi))
    best = None
    step = 0.02
    nx = int((hi[0] - lo[0]) / step)
    ny = int((hi[1] - lo[1]) / step)
    for i in range(nx + 1):
        x = lo[0] + i * step
        if x - fx / 2 < lo[0] + 0.02 or x + fx / 2 > hi[0] - 0.02:
            continue
        for j in range(ny + 1):
            y = lo[1] + j * step
            if y - fy / 2 < lo[1] + 0.02 or y + fy / 2 > hi[1] - 0.02:
                continue
            if any(x + fx / 2 > olo[0] - 0.0 and x - fx / 2 < ohi[0] and y + fy / 2 > olo[1] and y - fy / 2 < ohi[1]
                   for olo, ohi in others):
                continue
            d = math.dist((x, y), near)
            if best is None or d < best[0]:
                best = (d, x, y)
    if best is None:
        raise SkillError("no_room", f"no free place on {surface} for {obj}")
    return best[1], best[2]


def place(world: World, target: str, relation: str) -> list[Waypoint]:
    """place on ``target`` (relation ``ontop``) or inside it (``inside``)."""
    p = world.p
    g = world.grasp
    if g is None:
        raise SkillError("not_holding", "place: the hand is empty")
    obj = g.node
    below, hx, hy, height = _held_extent(world)
    _, eo = world.ee()
    touch = frozenset({obj, target})
    kind = world.kinds[target]
    # going down into a box the hand must not touch its walls (a kinematic hand would shove it)
    down_touch = frozenset({obj}) if relation == "inside" else touch
    held_w = min(world.sizes[obj][:2])
    if relation == "inside" and kind == "drawer":
        # into an open drawer from the front, at the first free slot of its exposed part
        cab = world.graph.parent_of(target) or target
        lo, hi = world.shell(target)
        front_y = world.shell(cab)[0][1]
        x, y = _slot(world, target, exposed=True)
        # in over the tray's front wall, under the drawer above, and let go there: the hand never
        # goes down among the things already in the drawer (a drop of about 7 cm)
        o = front(p, math.pi / 2)
        z_enter = lo[2] + TRAY_WALL + 0.02 + _below_in(world, o)
        out_y = lo[1] - 0.04
        base = base_for_front(world, (x, y, z_enter), front_y, offset=0.75)
        return [Waypoint("base", "base", base=base),
                Waypoint("free", "preplace", pose=((x, out_y, z_enter), o)),
                Waypoint("cartesian", "over", pose=((x, y, z_enter), o), touch=touch),
                Waypoint("gripper", "release", width=MAX_OPENING, detach=True, touch=touch),
                Waypoint("cartesian", "retreat", pose=((x, out_y, z_enter), o), touch=touch, optional=True)]
    if relation == "inside":
        lo, hi = world.shell(target)
        x, y = _slot(world, target)
        z = lo[2] + 0.01 + below + 0.008
        top = hi[2]
    elif kind in ("furniture", "cabinet"):
        lo, hi = world.aabb(target)
        ep, _ = world.ee()
        x, y = free_spot(world, target, obj, (ep[0], ep[1]))
        z = hi[2] + below + 0.006
        top = hi[2]
    else:
        lo, hi = world.aabb(target)
        x, y = (lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2
        z = hi[2] + below + 0.006
        top = hi[2]
    level = _level(p, eo)
    r = p.getMatrixFromQuaternion(eo)
    yaw = math.atan2(r[3], r[0])
    yaws = tuple(sorted((yaw + k * math.pi / 2 for k in range(4)), key=lambda a: abs(a - yaw)))
    # a thing held off-centre (a box by its handle): the hand goes where it puts the thing's centre
    hlo, hhi = world.aabb(obj)
    ep, _ = world.ee()
    off = (ep[0] - (hlo[0] + hhi[0]) / 2, ep[1] - (hlo[1] + hhi[1]) / 2)
    if math.hypot(*off) > 0.02:
        x, y = x + off[0], y + off[1]
        yaws = (yaw,)  # turning the hand would swing the thing round
    base = base_for_top(world, (x, y, z), _furniture_of(world, target))
    above = max(z + APPROACH, top + below + 0.06)
    return [Waypoint("base", "base", base=base),
            Waypoint("free", "preplace", pose=((x, y, above), level), yaws=yaws, probe=(0.0, 0.0, z - above),
                     probe_touch=down_touch),
            Waypoint("cartesian", "place", pose=((x, y, z), None), touch=down_touch),
            Waypoint("gripper", "release", width=min(MAX_OPENING, held_w + FINGER_ROOM) if held_w < MAX_OPENING else MAX_OPENING,
                     detach=True, touch=touch),
            Waypoint("cartesian", "retreat", pose=((x, y, above), None), touch=touch)]


def _below_in(world: World, orn) -> float:
    """How far the held object's bottom hangs below the grasp frame when the hand has ``orn``."""
    g = world.grasp
    assert g is not None
    p = world.p
    pos, o = p.multiplyTransforms((0, 0, 0), orn, g.rel_pos, g.rel_orn)
    sx, sy, sz = world.sizes[g.node]
    m = p.getMatrixFromQuaternion(o)
    half_z = abs(m[6]) * sx / 2 + abs(m[7]) * sy / 2 + abs(m[8]) * sz / 2
    return half_z - pos[2]


def _level(p, orn) -> tuple[float, float, float, float]:
    """The top-down orientation with the same yaw as ``orn`` (a held object goes down upright)."""
    r = p.getMatrixFromQuaternion(orn)
    # the grasp frame's x axis projected on the floor gives its yaw
    yaw = math.atan2(r[3], r[0])
    return tuple(p.getQuaternionFromEuler((math.pi, 0.0, yaw)))  # type: ignore[return-value]


def _slot(world: World, container: str, *, exposed: bool = False) -> tuple[float, float]:
    """The first container slot whose cell no content occupies (world x, y)."""
    lo, hi = world.shell(container)
    cx, cy = (lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2
    slots = container_slots(container, world.kinds, world.sizes, world.pitch.get(container, (0.085, 0.085)))
    contents = []
    for n in world.bodies:
        if n == container or world.kinds[n] != "item" or (world.grasp and world.grasp.node == n):
            continue
        olo, ohi = world.aabb(n)
        if olo[0] < hi[0] and ohi[0] > lo[0] and olo[1] < hi[1] and ohi[1] > lo[1] and olo[2] < hi[2] and ohi[2] > lo[2]:
            contents.append(((olo[0] + ohi[0]) / 2, (olo[1] + ohi[1]) / 2))
    order = sorted(slots, key=lambda s: (s[1], s[0])) if exposed else slots
    y_max = hi[1]
    if exposed:
        cab = world.graph.parent_of(container) or container
        y_max = world.shell(cab)[0][1] - 0.06
    hx = hy = 0.025
    if world.grasp is not None:  # the held thing's half footprint: a slot must hold it inside the walls
        olo, ohi = world.aabb(world.grasp.node)
        hx, hy = (ohi[0] - olo[0]) / 2, (ohi[1] - olo[1]) / 2
    for sx, sy in order:
        x, y = cx + sx, cy + sy
        if y > y_max:
            continue
        if x - hx < lo[0] + 0.012 or x + hx > hi[0] - 0.012 or y - hy < lo[1] + 0.012 or y + hy > hi[1] - 0.012:
            continue
        if all(abs(x - ox) > 0.06 or abs(y - oy) > 0.06 for ox, oy in contents):
            return x, y
    # the grid is taken (things dropped into a drawer come to rest off it): any free spot of the
    # floor, judged on the contents' own footprints
    spot = _free_floor(world, container, y_max)
    if spot is not None:
        return spot
    raise SkillError("no_room", f"no free slot in {container}")


def _free_floor(world: World, container: str, y_max: float) -> tuple[float, float] | None:
    """A free spot of a container's floor for the held object (front rows first), clear by 1 cm of
    every content's AABB; None when there is none."""
    g = world.grasp
    lo, hi = world.shell(container)
    hx = hy = 0.03
    if g is not None:
        olo, ohi = world.aabb(g.node)
        hx, hy = (ohi[0] - olo[0]) / 2 + 0.01, (ohi[1] - olo[1]) / 2 + 0.01
    boxes = []
    for n in world.bodies:
        if n == container or world.kinds[n] != "item" or (g is not None and g.node == n):
            continue
        olo, ohi = world.aabb(n)
        if olo[0] < hi[0] and ohi[0] > lo[0] and olo[1] < hi[1] and ohi[1] > lo[1] and olo[2] < hi[2] and ohi[2] > lo[2]:
            boxes.append((olo, ohi))
    wall = 0.012
    step = 0.01
    y = lo[1] + wall + hy
    while y <= min(hi[1] - wall - hy, y_max) + 1e-9:
        x = lo[0] + wall + hx
        best = None
        while x <= hi[0] - wall - hx + 1e-9:
            if all(x + hx <= b[0][0] or x - hx >= b[1][0] or y + hy <= b[0][1] or y - hy >= b[1][1] for b in boxes):
                d = abs(x - (lo[0] + hi[0]) / 2)
                if best is None or d < best[0]:
                    best = (d, x)
            x += step
        if best is not None:
            return best[1], y
        y += step
    return None


def _handle_pose(world: World, node: str, knob: bool) -> tuple[Pose3, str]:
    """The grasp of an articulated joint's handle and the approach ('top' or 'front')."""
    p = world.p
    art = (world.knobs if knob else world.joints)[node]
    lo, hi = p.getAABB(art.body, art.link)
    if art.role == "lid":
        # the handle tab at the lid's free edge: on the box's -y side when closed, on top when open
        ls = p.getLinkState(art.body, art.link, computeForwardKinematics=True)
        tab, _ = p.multiplyTransforms(ls[4], ls[5], lid_tab(world.sizes[node]), (0, 0, 0, 1))
        _, body_orn = p.getBasePositionAndOrientation(art.body)
        yaw = p.getEulerFromQuaternion(body_orn)[2]
        return ((tab[0], tab[1], tab[2] + 0.004), down(p, yaw)), "top"
    if art.role == "drawer":
        cab = world.graph.parent_of(node) or node
        parts = world.graph.node(cab).parts
        ls = p.getLinkState(art.body, art.link, computeForwardKinematics=True)
        pos, _ = p.multiplyTransforms(ls[4], ls[5], drawer_handle(world.sizes[cab], len(parts), parts.index(node)),
                                      (0, 0, 0, 1))
        return (tuple(pos), front(p, math.pi / 2)), "front"  # a vertical bar: the fingers close along x
    if art.role == "door":  # the handle on the door's free edge, turned with the door
        ls = p.getLinkState(art.body, art.link, computeForwardKinematics=True)
        wd = world.sizes[node][0] - APPLIANCE_STRIP
        pos, _ = p.multiplyTransforms(ls[4], ls[5], (wd - 0.03, -PANEL - 0.02, 0.0), (0, 0, 0, 1))
        return (tuple(pos), front(p, math.pi / 2)), "front"  # the hand level, facing +y (a bar at 46° still fits)
    return (((lo[0] + hi[0]) / 2, lo[1] + 0.015, (lo[2] + hi[2]) / 2), front(p, math.pi / 2)), "front"


def articulate(world: World, node: str, *, knob: bool, target: float) -> list[Waypoint]:
    """open / close (lid, drawer, door) or turn on / off (knob): grasp the handle, follow the joint."""
    p = world.p
    pose, approach = _handle_pose(world, node, knob)
    art = (world.knobs if knob else world.joints)[node]
    owner = world.graph.parent_of(node) or node
    touch = frozenset({node, owner})
    yaws: tuple[float, ...] = ()
    if approach == "top":
        # stand on the side of the box's centre (the handle's side when closed)
        blo, bhi = world.shell(node)
        centre = ((blo[0] + bhi[0]) / 2, (blo[1] + bhi[1]) / 2, pose[0][2])
        base = base_for_top(world, (pose[0][0], centre[1], pose[0][2]), _furniture_of(world, node))
        # the lift high enough for the top of the tab's arc (a large lid's tab rises its length)
        arc_top = bhi[2] + world.sizes[node][0] + 0.02
        (bx, by, bz), byaw = base
        base = ((bx, by, max(bz, arc_top - LID_REACH)), byaw)
        r = p.getMatrixFromQuaternion(pose[1])
        yaw = math.atan2(r[3], r[0])
        yaws = (yaw, yaw + math.pi)  # the tab is symmetric: either wrist turn
        pre = _raise(pose, APPROACH)
        pose = (pose[0], None)
        back = (0.0, 0.0, APPROACH)
    else:
        front_y = world.shell(owner)[0][1]
        lo, hi = p.getAABB(art.body, art.link)
        # the base stands so that the handle's whole travel stays 0.3-0.75 m ahead of it
        travel = art.open_value if art.role == "drawer" else 0.0
        closed_y = pose[0][1] + (travel if world.joint_value(node, knob=knob) > travel / 2 else 0.0)
        offset = (0.70 if target > 0 else 0.74) if art.role == "drawer" else 0.55
        stand = pose[0]
        if art.role == "door":  # the stand is the closed door's: the same for opening and closing
            q = world.joint_value(node)
            p.resetJointState(art.body, art.joint, 0.0)
            stand = _handle_pose(world, node, knob)[0][0]
            p.resetJointState(art.body, art.joint, q)
            closed_y = stand[1]
        base = base_for_front(world, stand, closed_y, offset=offset)
        if art.role == "door":  # stand beside the door's sweep (it swings towards the robot, hinged on the left)
            (bx, by, bz), byaw = base
            base = ((bx + DOOR_SIDE, by, bz), byaw)
        pre = _shift_y(pose, -FRONT_APPROACH)
        back = (0.0, -0.05, 0.0)
    width = 0.028 if art.role in ("knob", "lid") else 0.019
    return [Waypoint("base", "base", base=base),
            Waypoint("gripper", "open", width=MAX_OPENING),
            Waypoint("free", "prehandle", pose=pre, yaws=yaws,
                     probe=tuple(a - b for a, b in zip(pose[0], pre[0])) if yaws else None, probe_touch=touch),
            Waypoint("cartesian", "handle", pose=pose, touch=touch),
            Waypoint("gripper", "grip", width=width, handle=(node, art.link, art.role == "lid"), touch=touch),
            Waypoint("follow_joint", "follow", joint=(node, knob, target), touch=touch),
            Waypoint("gripper", "ungrip", width=MAX_OPENING, detach=True, touch=touch),
            Waypoint("cartesian", "retreat", offset=back, touch=touch, optional=True)]
