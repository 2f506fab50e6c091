"""Scene graph -> pybullet world: a Franka Panda on a mobile base and one body per node.

Layout (the physics re-places the graph, keeping its structure; docs/physics.md):

- the table stands at the origin (widened where its top-level things need more room); a cabinet
  stands at ``x = table edge + 0.55``, facing -y; other furniture further along +x;
- things on a furniture surface stand at the scene file's places (AABB centres) when all have
  one, on the top and apart at their physics sizes; else they are packed in rows on it, with room
  for the fingers between them (seeded shuffle of their order) and a note says why; stacks go straight up; contents sit in grid slots of their
  container's free volume; drawers and lids start at the graph's open/closed state;
- graspable items and open containers are their shapes at the catalogue's sizes
  (:mod:`gsr_sym.sim.shapes`); boxes are 1.6x their nominal footprint, widened and heightened where
  their contents need it (``World.notes`` says so); furniture keeps its size.

The Panda stands on an invisible mobile base that :meth:`World.set_base` moves between actions.
"""

from __future__ import annotations

import math
import random
import tempfile
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gsr_sym.errors import a_noun
from gsr_sym.scene_graph import SceneGraph
from gsr_sym.sim import shapes as shape_lib
from gsr_sym.sim import urdf
from gsr_sym.sim.errors import SimError, require_sim

RGB = {"red": (0.85, 0.15, 0.15), "yellow": (0.95, 0.85, 0.2), "blue": (0.2, 0.35, 0.9), "green": (0.2, 0.7, 0.25),
       "white": (0.93, 0.93, 0.93), "black": (0.15, 0.15, 0.15), "purple": (0.55, 0.3, 0.75),
       "orange": (0.95, 0.55, 0.15), "pink": (0.95, 0.6, 0.75), "brown": (0.55, 0.38, 0.22),
       "grey": (0.55, 0.55, 0.55), "silver": (0.75, 0.75, 0.78)}
ITEM_MAX_XY = 0.05
ITEM_MAX_Z = 0.06
ITEM_MIN_Z = 0.04
ITEM_MIN = 0.02
BOX_HEIGHT = 0.09
BOX_YAW = math.pi / 2   # a box's lid hinge along its +y edge, the handle tab on the -y side (towards the robot)
BOX_SCALE = 1.6
CLEARANCE = 0.08       # free space between packed things (fingers, open lids)
SLOT = 0.085           # grid pitch of container slots (centred: the outer slots keep 3 cm from the walls)
PANDA_HOME = (0.0, -1.6, 0.0, -2.6, 0.0, 1.0, 0.785)   # tucked: the hand 5 cm ahead of the base
ARM_JOINTS = tuple(range(7))
FINGERS = (9, 10)
EE_LINK = 11
#: Panda link pairs that touch in every configuration (hand and fingers, link 7 and the hand).
ALWAYS_TOUCHING = frozenset({(6, 8), (7, 9), (7, 10), (8, 9), (8, 10), (9, 10), (7, 8), (6, 9), (6, 10), (5, 7)})
TIME_STEP = 1.0 / 240.0
ARM_FORCE = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)    # N m: the Panda's joint torque limits
ARM_VEL = (2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61)  # rad/s: its joint velocity limits
ARM_SPEED = 0.5        # share of the velocity limits a path is timed at
ARM_KP, ARM_KD = 0.5, 1.0
FINGER_FORCE = 20.0    # N per finger (panda.urdf's effort limit)
FINGER_SPEED = 0.2     # m/s (panda.urdf)
MU = 0.9               # friction of items, boxes and finger pads
PINCH_FORCE = 3.0      # N per finger: the light pinch of a lid's tab (it turns in the pads)
SLIP_DIST = 0.015      # m: a held object this far from its grasp pose (at the pads) has slipped
SLIP_TURN = 0.2        # rad: ... or turned this far in the fingers
LOST_STEPS = 12        # steps without two-finger contact before a grasp is lost
GRIP_GAP = 0.002       # m: a held thing within this of a pad is in contact with it


@dataclass(frozen=True, slots=True)
class Articulation:
    """An articulated joint of a node: the body, joint and link it moves, and its open value."""

    body: int
    joint: int
    link: int
    role: str  # lid, drawer, door or knob
    open_value: float
    closed_value: float = 0.0


@dataclass(slots=True)
class Grasp:
    """The held object: its fixed constraint and the object's pose in the hand frame."""

    node: str
    body: int
    constraint: int
    rel_pos: tuple[float, float, float]
    rel_orn: tuple[float, float, float, float]
    link: int = -1          # the held link (-1: the body; a handle's link)
    point: bool = False     # a point-to-point pinch (a lid's tab turns in the fingers)


@dataclass
class World:
    """A built scene: the client, the robot and the node <-> body maps.  Close it when done."""

    client: Any
    graph: SceneGraph
    robot: int
    bodies: dict[str, int]                 # node -> body (a drawer maps to its cabinet)
    links: dict[str, int]                  # node -> link (-1 = the base; a drawer's tray link)
    kinds: dict[str, str]                  # node -> floor/furniture/item/box/container/cabinet/drawer/appliance
    sizes: dict[str, tuple[float, float, float]]
    joints: dict[str, Articulation]        # node -> its lid, drawer slide or door
    knobs: dict[str, Articulation]         # appliance -> its switch knob
    fixed: frozenset[int]
    seed: int
    lower: tuple[float, ...] = ()
    upper: tuple[float, ...] = ()
    grasp: Grasp | None = None
    base_pose: tuple[tuple[float, float, float], float] = ((0.0, -1.0, 0.7), 0.0)
    sim_steps: int = 0
    home: dict[str, tuple[float, float, float]] = field(default_factory=dict)  # positions after building
    grasp_lost: tuple[str, str] | None = None  # (cause, detail) of the last grasp that broke
    shapes: dict[str, Any] = field(default_factory=dict)  # node -> its shape (gsr_sym.sim.shapes.Shape)
    notes: list[str] = field(default_factory=list)        # where the physics departs from the scene file
    pitch: dict[str, tuple[float, float]] = field(default_factory=dict)  # container -> its slot grid's pitch (x, y)
    _no_contact: int = 0
    _thinking: bool = False
    _tmp: Any = field(default=None, repr=False)
    _fast: Any = field(default=None, repr=False)

    # -- basic access ----------------------------------------------------------
    @property
    def p(self) -> Any:
        """The client, with its bound functions cached (``BulletClient`` makes a new partial on
        every attribute access, a large share of the time in the per-step calls)."""
        fast = self._fast
        if fast is None or fast._client is not self.client:
            fast = self._fast = _Cached(self.client)
        return fast

    def node_of(self, body: int, link: int = -1) -> str | None:
        for nid, b in self.bodies.items():
            if b == body and self.links.get(nid, -1) == link:
                return nid
        for nid, b in self.bodies.items():
            if b == body and self.links.get(nid, -1) == -1:
                return nid
        return None

    def aabb(self, node: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The node's AABB: a drawer's tray link, else the union over the body's links."""
        b, link = self.bodies[node], self.links.get(node, -1)
        if link >= 0:
            lo, hi = self.p.getAABB(b, link)
            return tuple(lo), tuple(hi)
        return body_aabb(self.p, b)

    def shell(self, node: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """The volume that holds a container's contents: a box's walls (its base link), a drawer's tray."""
        b, link = self.bodies[node], self.links.get(node, -1)
        lo, hi = self.p.getAABB(b, link)
        return tuple(lo), tuple(hi)

    def joint_value(self, node: str, *, knob: bool = False) -> float:
        a = (self.knobs if knob else self.joints)[node]
        return float(self.p.getJointState(a.body, a.joint)[0])

    def pose(self, node: str) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
        b, link = self.bodies[node], self.links.get(node, -1)
        if link >= 0:
            s = self.p.getLinkState(b, link, computeForwardKinematics=True)
            return tuple(s[4]), tuple(s[5])
        pos, orn = self.p.getBasePositionAndOrientation(b)
        return tuple(pos), tuple(orn)

    # -- robot -------------------------------------------------------------------
    def arm(self) -> tuple[float, ...]:
        return tuple(float(self.p.getJointState(self.robot, j)[0]) for j in ARM_JOINTS)

    def set_arm(self, q: tuple[float, ...] | list[float]) -> None:
        """Put the arm at ``q`` without simulating (the scene's start, and the collision checks'
        and IK's configurations inside :meth:`thinking`); the held object is put where the hand
        would carry it.  Execution never calls this: it goes through :meth:`track`."""
        for j, v in zip(ARM_JOINTS, q):
            self.p.resetJointState(self.robot, j, float(v))
        g = self.grasp
        if g is not None and self._thinking:
            pos, orn = self.ee()
            wp, wo = self.p.multiplyTransforms(pos, orn, g.rel_pos, g.rel_orn)
            if g.link < 0:
                self.p.resetBasePositionAndOrientation(g.body, wp, wo)

    def command_arm(self, q, qd=None) -> None:
        """Position control of the arm's joints with the Panda's torque limits."""
        kw = {"targetVelocities": [float(v) for v in qd]} if qd is not None else {}
        self.p.setJointMotorControlArray(self.robot, list(ARM_JOINTS), self.p.POSITION_CONTROL,
                                         targetPositions=[float(v) for v in q], forces=list(ARM_FORCE),
                                         positionGains=[ARM_KP] * 7, velocityGains=[ARM_KD] * 7, **kw)

    def track(self, path, *, speed: float = ARM_SPEED, settle_tol: float = 0.001,
              watch=None) -> float:
        """Drive the arm along the joint-space ``path`` by position control (the Panda's torque
        limits, at most ``speed`` of each joint's velocity limit), stepping the simulation; returns
        the largest joint tracking error (rad).  ``watch()`` is called every step; a true answer
        stops the motion early (a collision, a lost grasp)."""
        worst = 0.0
        pts = list(path)
        if not pts:
            return 0.0
        cur = self.arm()
        for a, b in zip([cur] + pts[:-1], pts):
            dur = max(abs(y - x) / (v * speed) for x, y, v in zip(a, b, ARM_VEL))
            n = max(1, math.ceil(dur / TIME_STEP))
            qd = [(y - x) / (n * TIME_STEP) for x, y in zip(a, b)]
            for k in range(1, n + 1):
                f = k / n
                target = [x + (y - x) * f for x, y in zip(a, b)]
                self.command_arm(target, qd)
                self.step(1)
                q = self.arm()
                worst = max(worst, max(abs(u - v) for u, v in zip(q, target)))
                if watch is not None and watch():
                    self.command_arm(q)
                    return worst
        final = pts[-1]
        self.command_arm(final)
        for _ in range(240):
            self.step(1)
            if max(abs(u - v) for u, v in zip(self.arm(), final)) < settle_tol:
                break
            if watch is not None and watch():
                break
        return worst

    @contextmanager
    def thinking(self):
        """Planning: IK and collision checks pose the arm (and the held object) without simulating;
        on exit the physics is restored exactly (positions, velocities, contacts)."""
        if self._thinking:
            yield
            return
        sid = self.p.saveState()
        self._thinking = True
        try:
            yield
        finally:
            self._thinking = False
            self.p.restoreState(sid)
            self.p.removeState(sid)

    def fingers(self) -> float:
        return sum(float(self.p.getJointState(self.robot, j)[0]) for j in FINGERS)

    def set_fingers(self, width: float, *, steps: int = 0, force: float = FINGER_FORCE) -> None:
        """Command the fingers to ``width`` (position control, the Panda hand's force and speed
        limits); with ``steps`` the world steps until they stop (or ``steps`` have passed)."""
        w = min(max(width, 0.0), 0.08) / 2
        for j in FINGERS:
            self.p.setJointMotorControl2(self.robot, j, self.p.POSITION_CONTROL, targetPosition=w,
                                         force=force, maxVelocity=FINGER_SPEED)
        still = 0
        last = self.fingers()
        for _ in range(steps):
            self.step(1)
            now = self.fingers()
            still = still + 1 if abs(now - last) < 2e-5 else 0
            last = now
            if still >= 5:
                break

    def finger_contacts(self, body: int, link: int | None = None) -> tuple[bool, bool]:
        """Whether each finger touches ``body`` (``link`` of it); for the held thing, whose contact
        with the pads is the grasp's, whether each pad is within ``GRIP_GAP`` of it."""
        g = self.grasp
        held = g is not None and not g.point and g.link < 0 and body == g.body
        out = []
        for f in FINGERS:
            if held:
                cps = self.p.getClosestPoints(self.robot, body, GRIP_GAP, linkIndexA=f)
            else:
                cps = self.p.getContactPoints(bodyA=self.robot, bodyB=body, linkIndexA=f)
            out.append(any(link is None or c[4] == link for c in cps))
        return out[0], out[1]

    def ee(self) -> tuple[tuple[float, float, float], tuple[float, float, float, float]]:
        s = self.p.getLinkState(self.robot, EE_LINK, computeForwardKinematics=True)
        return tuple(s[4]), tuple(s[5])

    def set_base(self, position: tuple[float, float, float], yaw: float) -> None:
        """Put the mobile base at a pose without simulating (the start, and planning inside
        :meth:`thinking`); execution moves it along a checked path (``Engine``)."""
        self.p.resetBasePositionAndOrientation(self.robot, position, self.p.getQuaternionFromEuler((0, 0, yaw)))
        self.base_pose = (tuple(position), yaw)  # type: ignore[assignment]

    def grasp_node(self, node: str, *, link: int | None = None, point: bool = False,
                   force: float = FINGER_FORCE) -> tuple[bool, str]:
        """Hold ``node`` (or one link of its body) if both fingers touch it: a constraint at its
        current pose in the hand, its force capped at what friction of the two pads can bear.
        Returns (held, why)."""
        if self.grasp is not None:
            raise SimError(f"already holding {self.grasp.node}")
        body = self.bodies[node]
        lk = -1 if link is None else link
        l, r = self.finger_contacts(body, lk if link is not None else None)
        if not (l and r):
            return False, f"finger contact with {node}: left {'yes' if l else 'no'}, right {'yes' if r else 'no'}"
        hp, ho = self.ee()
        if lk >= 0:
            s = self.p.getLinkState(body, lk, computeForwardKinematics=True)
            op, oo = s[0], s[1]  # constraint frames are relative to a link's centre of mass
        else:
            op, oo = self.p.getBasePositionAndOrientation(body)
        ip, io = self.p.invertTransform(hp, ho)
        rp, ro = self.p.multiplyTransforms(ip, io, op, oo)
        if point:
            jp, jo = self.p.invertTransform(op, oo)
            child_pivot, _ = self.p.multiplyTransforms(jp, jo, hp, ho)
            cid = self.p.createConstraint(self.robot, EE_LINK, body, lk, self.p.JOINT_POINT2POINT, [0, 0, 0],
                                          [0, 0, 0], child_pivot)
        else:
            cid = self.p.createConstraint(self.robot, EE_LINK, body, lk, self.p.JOINT_FIXED, [0, 0, 0], rp, [0, 0, 0],
                                          parentFrameOrientation=ro)
        self.p.changeConstraint(cid, maxForce=2 * MU * force, erp=0.8)  # what the two pads' friction can bear
        if not point:
            # the pads stay where the object stopped them (position control at the Panda's force
            # limit): squeezing on past that would push the held thing against its constraint
            for j in FINGERS:
                self.p.setJointMotorControl2(self.robot, j, self.p.POSITION_CONTROL,
                                             targetPosition=float(self.p.getJointState(self.robot, j)[0]),
                                             force=FINGER_FORCE, maxVelocity=FINGER_SPEED)
        if not point and lk < 0:
            # a held thing: the pads' contact is the constraint's (capped) grip, so the pads and the
            # thing no longer collide (their contact impulses fought the constraint as the hand
            # turned, a slip with no load); contact is then judged by distance (GRIP_GAP)
            for f in FINGERS:
                self.p.setCollisionFilterPair(self.robot, body, f, -1, 0)
        self.grasp = Grasp(node, body, cid, tuple(rp), tuple(ro), lk, point)  # type: ignore[arg-type]
        self.grasp_lost = None
        self._no_contact = 0
        return True, f"held {node} (both fingers in contact)"

    def detach(self) -> str | None:
        g = self.grasp
        if g is None:
            return None
        self.p.removeConstraint(g.constraint)
        if not g.point and g.link < 0:
            for f in FINGERS:
                self.p.setCollisionFilterPair(self.robot, g.body, f, -1, 1)
        self.grasp = None
        return g.node

    def _watch_grasp(self) -> None:
        """A held object is lost when neither finger has touched it for ``LOST_STEPS`` steps
        (``drop``) or it has moved ``SLIP_DIST`` in the hand, further than the pads' friction
        allows (``slip``).  (A grasp starts only with both fingers in contact; while it is carried,
        one finger's contact may flicker as the platform moves, which is not a drop.)"""
        g = self.grasp
        if g is None:
            return
        l, r = self.finger_contacts(g.body, g.link if g.link >= 0 else None)
        self._no_contact = 0 if (l or r) else self._no_contact + 1
        hp, ho = self.ee()
        if g.point:
            s = self.p.getLinkState(g.body, g.link, computeForwardKinematics=True)
            info = self.p.getConstraintInfo(g.constraint)
            want, _ = self.p.multiplyTransforms(s[0], s[1], info[7], (0, 0, 0, 1))
            off = math.dist(want, hp)
        else:  # where the hand should be, judged from the object's pose: the slip at the pads
            if g.link >= 0:
                s = self.p.getLinkState(g.body, g.link, computeForwardKinematics=True)
                op, oo = s[0], s[1]
            else:
                op, oo = self.p.getBasePositionAndOrientation(g.body)
            ip, io = self.p.invertTransform(g.rel_pos, g.rel_orn)
            want, wo = self.p.multiplyTransforms(op, oo, ip, io)
            off = math.dist(want, hp)
            d = abs(sum(a * b for a, b in zip(wo, ho)))
            turn = 2 * math.acos(min(1.0, d))
            if turn > SLIP_TURN:
                off = max(off, SLIP_DIST + 1e-6)
        cause = None
        if self._no_contact > LOST_STEPS:
            cause = ("drop", f"{g.node}: no contact with either finger for {self._no_contact} steps")
        elif off > SLIP_DIST:
            cause = ("slip", f"{g.node}: {off * 1000:.0f} mm from its grasp (the pads' friction force exceeded)")
        if cause is not None:
            self.detach()
            self.grasp_lost = cause

    # -- simulation -------------------------------------------------------------
    def step(self, n: int = 1) -> None:
        for _ in range(n):
            self.p.stepSimulation()
            if self.grasp is not None:
                self._watch_grasp()
        self.sim_steps += n

    def settle(self, steps: int = 120) -> None:
        self.step(steps)

    def close(self) -> None:
        try:
            self.p.disconnect()
        except Exception:  # noqa: BLE001 - already closed
            pass
        if self._tmp is not None:
            self._tmp.cleanup()
            self._tmp = None

    def __enter__(self) -> "World":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class _Cached:
    """Attribute access to a pybullet client that remembers what it looked up."""

    def __init__(self, client: Any) -> None:
        self._client = client

    def __getattr__(self, name: str) -> Any:
        value = getattr(self._client, name)
        self.__dict__[name] = value
        return value


def body_aabb(p: Any, body: int) -> tuple[tuple[float, ...], tuple[float, ...]]:
    lo, hi = (list(v) for v in p.getAABB(body, -1))
    for j in range(p.getNumJoints(body)):
        a, b = p.getAABB(body, j)
        lo = [min(x, y) for x, y in zip(lo, a)]
        hi = [max(x, y) for x, y in zip(hi, b)]
    return tuple(lo), tuple(hi)


# -- sizes and kinds -------------------------------------------------------------------

def _asset_of(node: Any) -> Any:
    from gsr_sym.tasks.assets import catalogue

    cat = catalogue()
    name = node.attributes.get("asset")
    if isinstance(name, str) and name in cat:
        return cat[name]
    for a in cat.values():  # a graph from elsewhere: the first asset of the node's category
        if a.category == node.category:
            return a
    return None


def _category(taxes: list, node: Any) -> Any:
    """The node's category in the first taxonomy that has it (GSR-Bench's, then the household
    domain's, which LIBERO's imports use)."""
    for k, tax in enumerate(taxes):
        try:
            return tax.get(node.category, where=f"node '{node.id}'")
        except Exception:  # noqa: BLE001 - unknown here: the next taxonomy
            if k == len(taxes) - 1:
                raise
    raise SimError(f"unknown category {node.category}", where=f"node '{node.id}'")


def _kind(node: Any, category: Any, graph: SceneGraph) -> str:
    if node.category == "floor":
        return "floor"
    if node.category == "drawer":
        return "drawer"
    if graph.parent_of(node.id) is not None:
        return "part"  # a part without a physics model of its own (a lid node)
    if node.parts:
        others = sorted({graph.node(p).category for p in node.parts} - {"drawer"})
        if others:  # a caddy's compartments, a shelf's levels
            raise SimError(f"no physics model for {a_noun(node.category)} with {', '.join(others)} parts",
                           where=f"node '{node.id}'")
        return "cabinet"
    if category.kind == "appliance":
        return "appliance"
    if category.kind == "furniture":
        return "furniture"
    if category.kind == "box":
        return "box"
    if category.container:
        return "container"
    return "item"


def nominal_size(node: Any) -> tuple[float, float, float]:
    """The node's size in the scene: its catalogue asset's, else its AABB's, else a default of its
    category (:data:`gsr_sym.sim.shapes.DEFAULT_SIZES`), else 5 cm."""
    asset = _asset_of(node)
    if asset is not None:
        return tuple(asset.size)  # type: ignore[return-value]
    if node.aabb is not None:
        return tuple(max(0.01, h - l) for l, h in zip(node.aabb.min, node.aabb.max))  # type: ignore[return-value]
    return shape_lib.DEFAULT_SIZES.get(node.category, (0.05, 0.05, 0.05))


def item_shape(node: Any, kind: str) -> Any:
    """The shape of a graspable item or an open container (None for boxes, furniture, ...)."""
    if kind == "item" or (kind == "container" and node.category in shape_lib.SHAPED_CONTAINERS):
        return shape_lib.shape_for(node.category, nominal_size(node))
    return None


def physics_size(node: Any, kind: str) -> tuple[float, float, float]:
    """The size a node gets in the physics (see the module doc): an item's or open container's
    shape at its catalogue size; a lidded box 1.6x its nominal footprint; furniture as it is."""
    sh = item_shape(node, kind)
    if sh is not None:
        return sh.size
    sx, sy, sz = nominal_size(node)
    if kind in ("box", "container"):
        return (max(sx * BOX_SCALE, 0.2), max(sy * BOX_SCALE, 0.2), BOX_HEIGHT)
    return (sx, sy, sz)


def _rgba(node: Any) -> tuple[float, float, float, float]:
    return (*RGB.get((node.color or "").lower(), (0.7, 0.7, 0.7)), 1.0)


# -- building --------------------------------------------------------------------------

def build(graph: SceneGraph, *, seed: int = 0, settle_steps: int = 240, gui: bool = False) -> World:
    """Build ``graph`` in a new pybullet client (DIRECT, or the GUI) and let it settle.

    Raises:
        SimUnavailable: pybullet or OMPL is not installed.
        SimError: the graph has a relation the physics cannot lay out.
    """
    require_sim()
    import pybullet
    import pybullet_data
    from pybullet_utils.bullet_client import BulletClient

    from gsr_sym.resources import resolve_domain

    taxes = [resolve_domain(d).taxonomy for d in ("gsr", "household")]  # GSR-Bench's, then LIBERO's imports'
    client = _connect(BulletClient, pybullet.GUI if gui else pybullet.DIRECT)
    p = client
    p.setAdditionalSearchPath(pybullet_data.getDataPath())
    p.setGravity(0, 0, -9.81)
    p.setTimeStep(TIME_STEP)
    p.setPhysicsEngineParameter(numSolverIterations=60, deterministicOverlappingPairs=1)
    tmp = tempfile.TemporaryDirectory(prefix="gsr-sim-")
    try:
        return _populate(p, tmp, graph, seed, settle_steps, taxes)
    except BaseException:  # a scene the physics cannot build: free the client and the URDF folder
        try:
            p.disconnect()
        finally:
            tmp.cleanup()
        raise


def _populate(p: Any, tmp: Any, graph: SceneGraph, seed: int, settle_steps: int, taxes: list) -> World:
    """Lay ``graph`` out and create its bodies and the robot in the connected client ``p``."""
    rng = random.Random(f"gsr-sim/{seed}")

    kinds: dict[str, str] = {}
    cats = {}
    for n in graph.nodes:
        cats[n.id] = _category(taxes, n)
        kinds[n.id] = _kind(n, cats[n.id], graph)
    sizes = {n.id: physics_size(n, kinds[n.id]) for n in graph.nodes if kinds[n.id] not in ("floor", "drawer", "part")}
    item_shapes = {n.id: item_shape(n, kinds[n.id]) for n in graph.nodes if kinds[n.id] in ("item", "container")}
    support = {e.source: (e.relation, e.target) for e in graph.edges if e.relation in ("ontop", "inside")}
    world = World(p, graph, -1, {}, {}, kinds, sizes, {}, {}, frozenset(), seed, _tmp=tmp)
    world.shapes = {k: v for k, v in item_shapes.items() if v is not None}
    _fit_contents(world, support)

    # the ground: the floor node where there is one
    ground = p.createMultiBody(0, p.createCollisionShape(p.GEOM_BOX, halfExtents=[3, 3, 0.005]),
                               p.createVisualShape(p.GEOM_BOX, halfExtents=[3, 3, 0.005], rgbaColor=[0.85, 0.85, 0.8, 1]),
                               basePosition=[0, 0, -0.005])
    fixed = {ground}
    for n in graph.nodes:
        if kinds[n.id] == "floor":
            world.bodies[n.id] = ground

    # furniture along +x from the table; things standing on the ground after it
    on_surface: dict[str, list[str]] = {}
    for nid, (rel, sup) in support.items():
        if rel == "ontop" and kinds.get(sup) in ("furniture", "cabinet") and kinds[nid] not in ("floor", "drawer"):
            on_surface.setdefault(sup, []).append(nid)
    placed: dict[str, tuple[float, float, float, float]] = {}  # node -> (x, y, z_bottom, yaw)
    furniture = [n.id for n in graph.nodes if kinds[n.id] in ("furniture", "cabinet")]
    furniture.sort(key=lambda f: (graph.node(f).category != "table", f))
    grounded = [n.id for n in graph.nodes if kinds[n.id] not in ("floor", "drawer", "furniture", "cabinet", "part")
                and (n.id not in support or kinds.get(support[n.id][1]) == "floor")]
    x_next = 0.0
    for k, fid in enumerate(furniture + grounded):
        sx, sy, sz = sizes[fid]
        if kinds[fid] == "furniture" and on_surface.get(fid):
            # room for what stands on the top, and for the boxes stacked on those (unstacked later)
            stacked = [n for n in support if kinds[n] == "box" and n not in on_surface[fid]
                       and _rests_on(n, fid, support)]
            sx, sy = _surface_size(on_surface[fid] + stacked, sizes, kinds, sx, sy, rng)
            sizes[fid] = (sx, sy, sz)
        x = 0.0 if k == 0 else x_next + 0.55 + sx / 2
        placed[fid] = (x, 0.0, 0.0, 0.0)
        x_next = x + sx / 2

    # things on furniture surfaces: packed rows
    for fid, things in on_surface.items():
        if fid not in placed:
            continue
        fx, fy, fz, _ = placed[fid]
        fsx, fsy, fsz = sizes[fid]
        spots, note = _scene_spots(things, graph, fid, sizes, kinds, fsx, fsy)
        if note:
            world.notes.append(note)
        if spots is None:
            spots = _pack(things, sizes, kinds, fsx, fsy, rng)
        if spots is None:
            raise SimError(f"the things on {fid} do not fit on it", where=f"node '{fid}'")
        for nid, (x, y) in spots.items():
            placed[nid] = (fx + x, fy + y, fz + fsz, BOX_YAW if kinds[nid] == "box" else 0.0)

    # stacks and contents, breadth first
    pending = [nid for nid in support if nid not in placed and kinds[nid] not in ("floor", "drawer", "part")]
    slots: dict[str, int] = {}
    guard = 0
    while pending and guard < 10_000:
        guard += 1
        nid = pending.pop(0)
        rel, sup = support[nid]
        if sup not in placed and kinds.get(sup) != "drawer":
            pending.append(nid)
            continue
        if kinds.get(sup) == "drawer":
            cab = graph.parent_of(sup)
            if cab not in placed:
                pending.append(nid)
                continue
        if rel == "ontop":
            x, y, z0, _ = placed[sup]
            placed[nid] = (x, y, z0 + sizes[sup][2], BOX_YAW if kinds[nid] == "box" else 0.0)
        else:
            k = slots.get(sup, 0)
            slots[sup] = k + 1
            placed[nid] = _slot_pose(sup, k, placed, sizes, kinds, graph, world.pitch.get(sup, (SLOT, SLOT)))
    if pending:
        raise SimError("cannot lay out: " + ", ".join(pending))

    # create the bodies
    tmpdir = Path(tmp.name)
    order = sorted(placed, key=lambda n: placed[n][2])
    for nid in order:
        node = graph.node(nid)
        x, y, z0, yaw = placed[nid]
        sx, sy, sz = sizes[nid]
        kind = kinds[nid]
        pos = [x, y, z0 + sz / 2]
        orn = p.getQuaternionFromEuler((0, 0, yaw))
        rgba = _rgba(node)
        if kind in ("furniture",):
            body = _solid(p, (sx, sy, sz), rgba, pos, mass=0.0) if node.category != "table" else _table(p, sizes[nid], rgba, pos)
            fixed.add(body)
        elif nid in world.shapes:
            body = shape_lib.make_body(p, world.shapes[nid], rgba, pos, orn, mass=0.1 if kind == "item" else 0.3)
            p.changeDynamics(body, -1, lateralFriction=MU)
        else:
            if kind in ("box", "container"):
                text, specs = urdf.box_urdf((sx, sy, sz), rgba, lid=cats[nid].openable)
                fixed_base = False
            elif kind == "cabinet":
                text, specs = urdf.cabinet_urdf((sx, sy, sz), len(node.parts), rgba)
                fixed_base = True
            elif kind == "appliance":
                text, specs = urdf.appliance_urdf((sx, sy, sz), rgba, door=cats[nid].openable,
                                                  knob=cats[nid].switchable)
                fixed_base = True
            else:
                raise SimError(f"no physics model for {a_noun(node.category)}", where=f"node '{nid}'")
            path = tmpdir / f"{nid}.urdf"
            path.write_text(text.replace("><", ">\n<"), encoding="utf-8")  # pybullet's reader chokes on long lines
            body = p.loadURDF(str(path), pos, orn, useFixedBase=fixed_base)
            if fixed_base:
                fixed.add(body)
            jmap = {p.getJointInfo(body, j)[1].decode(): j for j in range(p.getNumJoints(body))}
            for i, spec in enumerate(specs):
                j = jmap[spec.name]
                owner = nid
                if spec.role == "drawer":  # a drawer is its own node: the cabinet's part i, one link of its body
                    owner = node.parts[i]
                    world.bodies[owner] = body
                    world.links[owner] = j
                art = Articulation(body, j, j, spec.role, spec.open_value)
                if spec.role == "knob":
                    world.knobs[owner] = art
                    on = "on" in node.states
                    p.resetJointState(body, j, spec.open_value if on else 0.0)
                else:
                    world.joints[owner] = art
                    is_open = "open" in graph.node(owner).states
                    p.resetJointState(body, j, spec.open_value if is_open else 0.0)
                hold_joint(p, art)
            if kind in ("box", "container"):
                p.changeDynamics(body, -1, lateralFriction=MU)
        world.bodies[nid] = body
        world.links.setdefault(nid, -1)

    # the robot
    robot = p.loadURDF("franka_panda/panda.urdf", [0, -1.0, 0.7], useFixedBase=True,
                       flags=p.URDF_USE_SELF_COLLISION)
    world.robot = robot
    # the Panda's link pairs that touch in every configuration (hand and fingers, link 7 and the
    # hand, ...) do not collide with each other; every other pair does
    for a, b in ALWAYS_TOUCHING:
        p.setCollisionFilterPair(robot, robot, a, b, 0)
    lower, upper = [], []
    for j in ARM_JOINTS:
        info = p.getJointInfo(robot, j)
        lower.append(float(info[8]))
        upper.append(float(info[9]))
    world.lower, world.upper = tuple(lower), tuple(upper)
    for j, v in zip(ARM_JOINTS, PANDA_HOME):
        p.resetJointState(robot, j, v)
    world.set_arm(PANDA_HOME)
    world.command_arm(PANDA_HOME)
    for j in FINGERS:
        p.resetJointState(robot, j, 0.04)
        p.changeDynamics(robot, j, lateralFriction=MU)
    world.set_fingers(0.08)
    world.fixed = frozenset(fixed)
    world.set_base((0.0, -1.5, 0.7), math.pi / 2)
    world.settle(settle_steps)
    world.home = {n: world.pose(n)[0] for n in world.bodies}
    return world


def _connect(factory: Any, mode: int) -> Any:
    """A new client; pybullet prints ``argv[0]=`` on stdout when it connects, which is kept off it."""
    import os
    import sys

    try:
        fd = sys.stdout.fileno()
    except (AttributeError, OSError, ValueError):  # a captured stream without a descriptor
        return factory(connection_mode=mode)
    sys.stdout.flush()
    saved = os.dup(fd)
    try:
        with open(os.devnull, "w") as null:
            os.dup2(null.fileno(), fd)
            return factory(connection_mode=mode)
    finally:
        os.dup2(saved, fd)
        os.close(saved)


#: joint friction (N or N m) of the passive articulated joints
JOINT_FRICTION = {"drawer": 10.0, "lid": 0.05, "door": 1.0, "knob": 0.3}


def hold_joint(p: Any, art: Articulation, force: float | None = None) -> None:
    """Make the joint passive: pybullet's default velocity motor is replaced by one with a small
    force and zero target velocity, which acts as Coulomb friction (the URDF adds damping); no
    joint of the scene has a drive of its own."""
    f = JOINT_FRICTION.get(art.role, 1.0) if force is None else force
    p.setJointMotorControl2(art.body, art.joint, p.VELOCITY_CONTROL, targetVelocity=0, force=f)


def _solid(p: Any, size: tuple[float, float, float], rgba: tuple, pos: list[float], *, mass: float) -> int:
    he = [s / 2 for s in size]
    return p.createMultiBody(mass, p.createCollisionShape(p.GEOM_BOX, halfExtents=he),
                             p.createVisualShape(p.GEOM_BOX, halfExtents=he, rgbaColor=rgba), basePosition=pos)


def _table(p: Any, size: tuple[float, float, float], rgba: tuple, pos: list[float]) -> int:
    """A table top on four legs (one fixed body)."""
    sx, sy, sz = size
    t = 0.04
    shapes = [((0, 0, sz / 2 - t / 2), (sx / 2, sy / 2, t / 2))]
    for dx in (-1, 1):
        for dy in (-1, 1):
            shapes.append(((dx * (sx / 2 - 0.04), dy * (sy / 2 - 0.04), -t / 2), (0.025, 0.025, (sz - t) / 2)))
    col = p.createCollisionShapeArray([p.GEOM_BOX] * 5, halfExtents=[s[1] for s in shapes],
                                      collisionFramePositions=[s[0] for s in shapes])
    vis = p.createVisualShapeArray([p.GEOM_BOX] * 5, halfExtents=[s[1] for s in shapes],
                                   visualFramePositions=[s[0] for s in shapes], rgbaColors=[rgba] * 5)
    return p.createMultiBody(0, col, vis, basePosition=pos)


def footprint(nid: str, sizes: dict, kinds: dict) -> tuple[float, float]:
    sx, sy, _ = sizes[nid]
    extra = 0.08 if kinds[nid] == "box" else 0.0  # an open lid leans past the +y edge
    ears = 2 * urdf.EAR_OUT if kinds[nid] == "box" else 0.0  # the carry handles
    return sx + CLEARANCE + ears, sy + CLEARANCE + extra + ears


def _pack(things: list[str], sizes: dict, kinds: dict, width: float, depth: float,
          rng: random.Random) -> dict[str, tuple[float, float]] | None:
    """Shelf packing of ``things`` on a width x depth top: rows along x; centres relative to the top's centre."""
    order = list(things)
    rng.shuffle(order)
    order.sort(key=lambda n: -footprint(n, sizes, kinds)[1])  # tall rows first (stable: keeps the shuffle)
    out: dict[str, tuple[float, float]] = {}
    x, y, row_h = 0.0, 0.0, 0.0
    margin = 0.02
    for nid in order:
        fx, fy = footprint(nid, sizes, kinds)
        if x + fx > width - 2 * margin + 1e-9:
            x, y, row_h = 0.0, y + row_h, 0.0
        if y + fy > depth - 2 * margin + 1e-9:
            return None
        out[nid] = (-width / 2 + margin + x + fx / 2,
                    -depth / 2 + margin + y + fy / 2 - (0.04 if kinds[nid] == "box" else 0.0))
        x += fx
        row_h = max(row_h, fy)
    return out


def _scene_spots(things: list[str], graph: SceneGraph, fid: str, sizes: dict, kinds: dict, width: float,
                 depth: float) -> tuple[dict[str, tuple[float, float]] | None, str | None]:
    """The scene file's own places of the things on a furniture top (their AABB centres relative
    to the top's), when every one has an AABB, each lies on the top and none overlaps another at
    its physics size; else None and, when they were given, a note saying why they were not used."""
    top = graph.node(fid).aabb
    boxes = [graph.node(n).aabb for n in things]
    if top is None or any(b is None for b in boxes):
        return None, None
    cx, cy = (top.min[0] + top.max[0]) / 2, (top.min[1] + top.max[1]) / 2
    spots: dict[str, tuple[float, float]] = {}
    half: dict[str, tuple[float, float]] = {}
    for n, b in zip(things, boxes):
        fx, fy = footprint(n, sizes, kinds)
        hx, hy = (fx - CLEARANCE) / 2 + 0.005, (fy - CLEARANCE) / 2 + 0.005
        x, y = (b.min[0] + b.max[0]) / 2 - cx, (b.min[1] + b.max[1]) / 2 - cy  # type: ignore[union-attr]
        if abs(x) + hx > width / 2 - 0.01 or abs(y) + hy > depth / 2 - 0.01:
            return None, f"{fid}: the scene puts {n} over its edge at the physics size; laid out in rows instead"
        spots[n], half[n] = (x, y), (hx, hy)
    names = list(spots)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            ox = half[a][0] + half[b][0] - abs(spots[a][0] - spots[b][0])
            oy = half[a][1] + half[b][1] - abs(spots[a][1] - spots[b][1])
            if ox > 0 and oy > 0:
                return None, (f"{fid}: the scene's poses put {a} and {b} {min(ox, oy) * 1000:.0f} mm into each "
                              "other at their physics sizes; laid out in rows instead")
    return spots, None


def _fit_contents(world: World, support: dict) -> None:
    """Each container's slot pitch from its widest content (at least :data:`SLOT`); a box too
    small for its contents at that pitch is widened, and the difference noted."""
    contents: dict[str, list[str]] = {}
    for nid, (rel, sup) in support.items():
        if rel == "inside" and nid in world.sizes:
            contents.setdefault(sup, []).append(nid)
    for box, items in contents.items():
        px = max(SLOT, max(world.sizes[n][0] for n in items) + 0.015)
        py = max(SLOT, max(world.sizes[n][1] for n in items) + 0.015)
        world.pitch[box] = (px, py)
        if world.kinds.get(box) != "box":
            continue
        sx, sy, sz = world.sizes[box]
        k = len(items)
        # the squarest grid (a box stays square: it stands turned on the table)
        side = min(max(nx * px, math.ceil(k / nx) * py) for nx in range(1, k + 1)) + 2 * urdf.WALL + 0.01
        tall = max(world.sizes[n][2] for n in items) + 2 * urdf.WALL + 0.01
        if tall > sz + 1e-9:  # a closed lid must clear its tallest content
            world.notes.append(f"{box}: {sz * 100:.0f} cm tall in the physics, {tall * 100:.0f} cm to hold its "
                               f"tallest content under the lid")
            sz = tall
            world.sizes[box] = (sx, sy, sz)
        if side > min(sx, sy) + 1e-9:
            nsx, nsy = max(sx, side), max(sy, side)
            world.sizes[box] = (nsx, nsy, sz)
            world.notes.append(f"{box}: widened from {sx * 100:.0f} x {sy * 100:.0f} cm to {nsx * 100:.0f} x "
                               f"{nsy * 100:.0f} cm to hold its {len(items)} contents side by side")


def _rests_on(node: str, furniture: str, support: dict) -> bool:
    seen = set()
    cur = node
    while cur in support and cur not in seen:
        seen.add(cur)
        cur = support[cur][1]
        if cur == furniture:
            return True
    return False


def _surface_size(things: list[str], sizes: dict, kinds: dict, sx: float, sy: float,
                  rng: random.Random) -> tuple[float, float]:
    """The smallest widening of a furniture top (in 10 cm steps along x, then deepened in 10 cm
    steps when a thing is deeper than the top) that holds ``things``."""
    for k in range(5):
        d = sy + 0.1 * k
        w = sx
        for _ in range(20):
            if _pack(things, sizes, kinds, w, d, random.Random(0)) is not None:
                return w, d
            w += 0.1
    return sx + 2.0, sy


def container_slots(container: str, kinds: dict, sizes: dict,
                    pitch: tuple[float, float] = (SLOT, SLOT)) -> list[tuple[float, float]]:
    """Slot centres of a container relative to its centre (x, y), row by row, ``pitch`` (x, y) apart."""
    if kinds[container] == "drawer":
        w = 0.5 - 2 * urdf.PANEL - 0.01 - 2 * urdf.WALL
        d = 0.45 - urdf.PANEL - 0.01 - 2 * urdf.WALL
    else:
        sx, sy, _ = sizes[container]
        w, d = sx - 2 * urdf.WALL, sy - 2 * urdf.WALL
    px, py = pitch
    nx, ny = max(1, int(w // px)), max(1, int(d // py))
    return [((i - (nx - 1) / 2) * px, (j - (ny - 1) / 2) * py) for j in range(ny) for i in range(nx)]


def _slot_pose(container: str, k: int, placed: dict, sizes: dict, kinds: dict,
               graph: SceneGraph, pitch: tuple[float, float] = (SLOT, SLOT)) -> tuple[float, float, float, float]:
    slots = container_slots(container, kinds, sizes, pitch)
    if k >= len(slots):
        raise SimError(f"more than {len(slots)} things inside {container}", where=f"node '{container}'")
    sx_, sy_ = slots[k]
    if kinds[container] == "drawer":
        cab = graph.parent_of(container)
        assert cab is not None
        i = graph.node(cab).parts.index(container)
        cx, cy, cz0, _ = placed[cab]
        size = sizes[cab]
        zc, h = urdf.drawer_geometry(size, len(graph.node(cab).parts))[i]
        d = size[1] - urdf.PANEL - 0.01
        open_dy = -urdf.DRAWER_OPEN if "open" in graph.node(container).states else 0.0
        y_centre = cy - size[1] / 2 + d / 2 + open_dy
        bottom = cz0 + size[2] / 2 + zc - (h - 0.015) / 2 + urdf.WALL
        return (cx + sx_, y_centre + sy_, bottom + 0.002, 0.0)
    x, y, z0, _ = placed[container]
    return (x + sx_, y + sy_, z0 + urdf.WALL + 0.002, 0.0)
