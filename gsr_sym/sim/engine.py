"""The Action Execution Engine (the paper's Algorithm 2) and its structured log.

For a grounded action: look up its meta-skill, ground the waypoints in the current poses, and
for each waypoint plan and execute the segment (a straight line when collision-free, else RRT*),
then check the waypoint's predicate ψ_a (reached, attached, released, joint at target).  The
first failing waypoint ends the action with its cause (``CAUSES``).  Every motion is executed by
joint position control stepping the simulation; the base moves along a checked 2D path; grasps
hold by two-finger contact; articulated joints are passive and move only because the hand pulls
their handle.  The world then settles; the caller re-extracts.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

from gsr_sym.sim import motion, skills
from gsr_sym.sim.errors import SimError, SkillError
from gsr_sym.sim.world import FINGER_FORCE, PINCH_FORCE, SLIP_DIST, World

CARRY = (0.0, -1.6, 0.0, -2.6, 0.0, 1.0, 0.785)  # tucked: the hand 5 cm ahead of the base, 47 cm up
FRONT_REST = (0.0, 0.2, 0.0, -2.5, -2.85, 1.9, 0.75)  # the wrist flipped: the hand points forward, level
CARRY_FRONT = (0.0, -0.2, 0.0, -2.0, 0.0, 1.8, 0.785)  # the hand ahead and up: room below it for a box
CARRIES = (CARRY, CARRY_FRONT)
VIA = (FRONT_REST, CARRY, (0.0, -0.6, 0.0, -2.6, -2.85, 1.6, 0.75))  # tried between two straight lines


def _rest_for(world: World, orn) -> tuple[float, ...]:
    """The IK rest pose for a grasp orientation: tucked for top-down, wrist-flipped for a level hand."""
    m = world.p.getMatrixFromQuaternion(orn)
    return FRONT_REST if abs(m[8]) < 0.5 else CARRY
CARTESIAN_STEPS = 8
CARTESIAN_TOL = (2e-3, 0.02)   # m, rad: IK tolerance along an approach or retreat
FOLLOW_IK_TOL = (6e-3, 0.05)  # m, rad: IK along a handle's path (the grasp bears the rest)
FOLLOW_SPEED = 0.2     # share of the joint velocity limits while the hand pulls a handle
COLLISION_DEPTH = 0.005  # m: a real contact this deep with a body the motion may not touch stops it

#: every cause an action can fail with (docs/physics.md)
CAUSES = {
    "no_skill": "the action has no meta-skill or an argument has no body",
    "no_room": "no free place on the surface or slot in the container",
    "not_holding": "place with an empty hand",
    "no_ik": "a waypoint (or a point of a handle's path) has no IK solution",
    "no_path": "no collision-free path (arm: line, via or RRT*; base: 2D path)",
    "collision": "the executed motion hit something it may not touch",
    "no_grasp": "the closed fingers do not both touch the object or handle",
    "slip": "the held object or handle moved in the hand past the pads' friction",
    "drop": "the held object lost contact with the fingers",
    "joint_stuck": "the hand's motion did not bring the joint to its target",
    "misplaced": "the released object did not come to rest on or in its target",
}


@dataclass(frozen=True, slots=True)
class WaypointLog:
    index: int
    kind: str
    name: str
    planner: str
    seconds: float
    length: float
    ok: bool
    detail: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {"index": self.index, "kind": self.kind, "name": self.name, "planner": self.planner,
                "seconds": round(self.seconds, 4), "length": round(self.length, 4), "psi": self.ok,
                "detail": self.detail}


@dataclass(frozen=True, slots=True)
class ActionLog:
    """One action's execution: success or the cause, per-waypoint entries, sim steps and time."""

    command: str
    skill: str
    success: bool
    cause: str | None
    waypoints: tuple[WaypointLog, ...]
    sim_steps: int
    seconds: float
    collision_checks: int = 0
    ik_calls: int = 0

    def to_dict(self) -> dict[str, Any]:
        return {"command": self.command, "skill": self.skill, "success": self.success, "cause": self.cause,
                "sim_steps": self.sim_steps, "seconds": round(self.seconds, 4),
                "collision_checks": self.collision_checks, "ik_calls": self.ik_calls,
                "waypoints": [w.to_dict() for w in self.waypoints]}


class _Fail(Exception):
    def __init__(self, cause: str, detail: str) -> None:
        super().__init__(detail)
        self.cause = cause
        self.detail = detail


#: PDDL action -> (skill, how its arguments map)
SKILLS = {"pick": "pick", "pick-out": "pick", "pick-counted": "pick", "pick-last": "pick", "pick-beside": "pick",
          "pick-beside-counted": "pick", "place-on-surface": "place_on", "place-on-surface-counted": "place_on",
          "place-on": "place_on", "place-on-counted": "place_on",
          "place-on-box": "place_on", "place-inside": "place_inside",
          "pick-out-counted": "pick", "place-inside-counted": "place_inside", "open": "open", "close": "close",
          "turn-on": "turn_on", "turn-off": "turn_off"}


@dataclass
class Engine:
    """Executes grounded actions in a :class:`World`."""

    world: World
    seed: int = 0
    settle_steps: int = 60
    stats: dict[str, float] = field(default_factory=lambda: {"ik_calls": 0, "ik_solves": 0, "ik_seconds": 0.0,
                                                             "checks": 0, "check_seconds": 0.0})

    def waypoints(self, schema: str, args: tuple[str, ...]) -> list[skills.Waypoint]:
        """RetrieveWaypoints + FilterByAction: the skill's waypoints grounded in the current poses."""
        w = self.world
        skill = SKILLS.get(schema)
        if skill is None:
            raise SimError(f"no meta-skill for action '{schema}'")
        for a in args:
            if a not in w.bodies:
                raise SimError(f"'{a}' has no body in the physics")
        if skill == "pick":
            return skills.pick(w, args[0], args[1] if len(args) > 1 else None)
        if skill in ("place_on", "place_inside"):
            return skills.place(w, args[1], "ontop" if skill == "place_on" else "inside")
        if skill in ("open", "close"):
            art = w.joints.get(args[0])
            if art is None:
                raise SimError(f"'{args[0]}' has no lid, drawer or door in the physics")
            return skills.articulate(w, args[0], knob=False, target=art.open_value if skill == "open" else 0.0)
        art = w.knobs.get(args[0])
        if art is None:
            raise SimError(f"'{args[0]}' has no switch in the physics")
        return skills.articulate(w, args[0], knob=True, target=art.open_value if skill == "turn_on" else 0.0)

    def execute(self, schema: str, args: tuple[str, ...], command: str = "") -> ActionLog:
        """Run one grounded action (PDDL schema name and node-id arguments); never raises for a
        failed motion: the log says why."""
        w = self.world
        t0 = time.perf_counter()
        steps0 = w.sim_steps
        checker = motion.Checker(w)
        logs: list[WaypointLog] = []
        cause = None
        ik0 = self.stats["ik_calls"]
        w.grasp_lost = None
        try:
            with w.thinking():
                wps = self.waypoints(schema, args)
        except SimError as exc:
            c = exc.cause if isinstance(exc, SkillError) else "no_skill"
            return ActionLog(command, SKILLS.get(schema, schema), False, c,
                             (WaypointLog(0, "ground", "waypoints", "-", 0.0, 0.0, False, exc.message),), 0, 0.0)
        for i, wp in enumerate(wps):
            ts = time.perf_counter()
            try:
                planner, length, detail = self._run(wp, checker)
                self._grasp_check(wp)
                logs.append(WaypointLog(i, wp.kind, wp.name, planner, time.perf_counter() - ts, length, True, detail))
            except _Fail as f:
                if wp.optional and f.cause in ("no_ik", "no_path"):
                    recovered = self._recover(wp, checker, f, i, ts, logs)
                    if recovered:
                        continue
                logs.append(WaypointLog(i, wp.kind, wp.name, "-", time.perf_counter() - ts, 0.0, False, f.detail))
                cause = f.cause
                break
        if w.grasp is not None and w.grasp.link >= 0:  # a failed open/close lets go of the handle
            w.detach()
            w.set_fingers(0.08, steps=60)
        w.settle(self.settle_steps)
        self.stats["checks"] += checker.checks
        self.stats["check_seconds"] += checker.seconds
        if cause is None and w.grasp_lost is not None:
            cause = w.grasp_lost[0]
            logs.append(WaypointLog(len(logs), "settle", "settle", "-", 0.0, 0.0, False, w.grasp_lost[1]))
        if cause is None and SKILLS.get(schema) in ("place_on", "place_inside") and len(args) > 1:
            where = self._rests_on(args[0], args[1], "inside" if SKILLS[schema] == "place_inside" else "ontop")
            if where:
                cause = "misplaced"
                logs.append(WaypointLog(len(logs), "settle", "settle", "-", 0.0, 0.0, False, where))
        return ActionLog(command, SKILLS[schema], cause is None, cause, tuple(logs), w.sim_steps - steps0,
                         time.perf_counter() - t0, checker.checks, int(self.stats["ik_calls"] - ik0))

    def _rests_on(self, obj: str, target: str, relation: str) -> str:
        """Why the released ``obj`` is not ``relation`` ``target`` as Algorithm 1 reads the physics
        (``gsr_sym.sim.extract``), or "" when it is."""
        from gsr_sym.sim.extract import extract

        w = self.world
        if obj not in w.bodies or target not in w.bodies:
            return ""
        sup = extract(w).support_of(obj)
        if sup is not None and sup.relation == relation and sup.target == target:
            return ""
        lo, hi = w.aabb(obj)
        return (f"{obj} came to rest at ({(lo[0] + hi[0]) / 2:.2f}, {(lo[1] + hi[1]) / 2:.2f}, {lo[2]:.2f}): "
                f"{sup or 'on nothing'}, not {relation} {target}")

    def _recover(self, wp, checker, f, i, ts, logs) -> bool:
        """An optional retreat that cannot be done: half the distance, else a planned tuck."""
        w = self.world
        if wp.offset is not None:
            try:
                half = replace(wp, offset=tuple(v / 2 for v in wp.offset))
                planner, length, detail = self._run(half, checker)
                logs.append(WaypointLog(i, wp.kind, wp.name, planner, time.perf_counter() - ts, length, True,
                                        f"{f.detail}; half the distance instead"))
                return True
            except _Fail:
                pass
        checker.allowed = self._touch_bodies(wp.touch)
        checker.start_contacts, checker.start = checker.touching() - checker.allowed, w.arm()
        m = motion.plan_free(w, w.arm(), CARRY, checker, seed=self.seed, via=VIA)
        if m.ok:
            self._track(m.path, checker)
            logs.append(WaypointLog(i, wp.kind, wp.name, m.planner, time.perf_counter() - ts, m.length,
                                    True, f"{f.detail}; tucked instead"))
            return True
        return False

    def _grasp_check(self, wp: skills.Waypoint) -> None:
        g = self.world.grasp_lost
        if g is not None:
            self.world.grasp_lost = None
            raise _Fail(g[0], f"{wp.name}: {g[1]}")

    # -- one waypoint ------------------------------------------------------------------------
    def _ik(self, pos, orn, rest=None, **tol: float) -> motion.IKResult:
        r = motion.solve_ik(self.world, pos, orn, rest=rest, **tol)
        self.stats["ik_calls"] += r.calls
        self.stats["ik_solves"] += 1
        self.stats["ik_seconds"] += r.seconds
        return r

    def _touch_bodies(self, nodes: frozenset[str]) -> frozenset[int]:
        w = self.world
        out = {w.bodies[n] for n in nodes if n in w.bodies}
        return frozenset(out)

    def _collision_watch(self, checker: motion.Checker):
        """A watch for :meth:`World.track`: a lost grasp, or a real contact of the robot (or the
        held object) deeper than ``COLLISION_DEPTH`` with a body the motion may not touch."""
        w = self.world
        allowed = set(checker.allowed) | {w.robot}
        hit: list[str] = []

        def watch() -> bool:
            if w.grasp_lost is not None:
                return True
            held = w.grasp.body if w.grasp is not None else None
            for body in (w.robot, held):
                if body is None:
                    continue
                for c in w.p.getContactPoints(bodyA=body):
                    if c[2] in checker.hand_only and body == w.robot and c[3] not in motion.HAND_LINKS \
                            and c[8] < -COLLISION_DEPTH:
                        hit.append(f"arm link {c[3]} on {w.node_of(c[2], c[4]) or c[2]} ({c[8] * 1000:.0f} mm)")
                        return True
                    if c[8] < -COLLISION_DEPTH and c[2] not in allowed and c[2] != held:
                        hit.append(f"{w.node_of(c[2], c[4]) or c[2]} ({c[8] * 1000:.0f} mm)")
                        return True
            return False

        return watch, hit

    def _track(self, path, checker: motion.Checker, *, speed: float | None = None) -> float:
        watch, hit = self._collision_watch(checker)
        err = motion.execute(self.world, path, speed=speed, watch=watch)
        if hit:
            raise _Fail("collision", "hit " + hit[0])
        return err

    def _run(self, wp: skills.Waypoint, checker: motion.Checker) -> tuple[str, float, str]:
        w = self.world
        checker.allowed = self._touch_bodies(wp.touch)
        checker.start_contacts, checker.start, checker.hand_only = frozenset(), None, frozenset()
        if wp.kind in ("base", "free"):  # a motion may leave what it starts touching, not go through it
            checker.start_contacts, checker.start = checker.touching() - checker.allowed, w.arm()
        if wp.kind == "base":
            return self._base(wp, checker)
        if wp.kind == "gripper":
            return self._gripper(wp)
        if wp.kind == "free":
            assert wp.pose is not None
            pos, orn = wp.pose
            options = [orn] if not wp.yaws else [skills.down(w.p, y) for y in wp.yaws]
            start = w.arm()
            goal = None
            fallback = None
            why = "no IK"
            with w.thinking():
                for o in options:
                    r = self._ik(pos, o, rest=_rest_for(w, o))
                    if r.q is None:
                        continue
                    if not checker.valid(r.q):
                        why = "goal in collision: " + "; ".join(checker.last)
                        continue
                    if wp.probe is not None and not self._probe(wp, pos, o, r.q, checker):
                        fallback = fallback or r.q
                        continue
                    goal = r.q
                    break
                goal = goal or fallback
                if goal is None:
                    raise _Fail("no_ik", f"{wp.name}: {why}")
                m = motion.plan_free(w, start, goal, checker, seed=self.seed, via=VIA)
            if not m.ok:
                raise _Fail("no_path", f"{wp.name}: no collision-free path")
            err = self._track(m.path, checker)
            return m.planner, m.length, f"tracking error {err:.3f} rad"
        if wp.kind == "cartesian":
            ep, eo = w.ee()
            if wp.offset is not None:
                target = (tuple(a + b for a, b in zip(ep, wp.offset)), eo)
            else:
                assert wp.pose is not None
                target = (wp.pose[0], wp.pose[1] if wp.pose[1] is not None else eo)
            path = [w.arm()]
            with w.thinking():
                for k in range(1, CARTESIAN_STEPS + 1):
                    f = k / CARTESIAN_STEPS
                    pos = tuple(a + (b - a) * f for a, b in zip(ep, target[0]))
                    orn = w.p.getQuaternionSlerp(eo, target[1], f)
                    w.set_arm(path[-1])
                    r = self._ik(pos, orn, rest=path[-1], pos_tol=CARTESIAN_TOL[0], rot_tol=CARTESIAN_TOL[1])
                    if r.q is None:
                        raise _Fail("no_ik", f"{wp.name}: no IK at step {k} ({r.pos_err * 1000:.1f} mm)")
                    if max(abs(a - b) for a, b in zip(r.q, path[-1])) > 0.6:
                        raise _Fail("no_ik", f"{wp.name}: IK jumps at step {k}")
                    path.append(r.q)
                for a, b in zip(path, path[1:]):
                    if not checker.segment(a, b):
                        raise _Fail("no_path", f"{wp.name}: collision: " + "; ".join(checker.last))
            err = self._track(path[1:], checker)
            return "cartesian", motion.path_length(path), f"tracking error {err:.3f} rad"
        if wp.kind == "follow_joint":
            return self._follow(wp, checker)
        raise SimError(f"unknown waypoint kind '{wp.kind}'")

    def _base(self, wp: skills.Waypoint, checker: motion.Checker) -> tuple[str, float, str]:
        """Tuck the arm (a planned, checked motion), then drive the base along a 2D path around the
        furniture, collision-checked every 3 cm with the whole robot and watched while it moves."""
        w = self.world
        m = motion.Motion((), "none", 0.0, 0.0)
        for carry in CARRIES:  # a wide held thing (a box) is carried out in front
            m = motion.plan_free(w, w.arm(), carry, checker, seed=self.seed, via=VIA)
            if m.ok:
                break
        if not m.ok:
            raise _Fail("no_path", "base: the arm cannot tuck without a collision")
        self._track(m.path, checker)
        self._grasp_check(wp)
        pos, yaw = wp.base  # type: ignore[misc]
        (x0, y0, z0), yaw0 = w.base_pose
        start = (x0, y0, z0, yaw0)
        goal = (pos[0], pos[1], pos[2], yaw)
        path, how = motion.plan_base(w, start, goal, checker)
        if not path:
            raise _Fail("no_path", f"base: {how}")
        if not motion.check_base_path(w, path, checker):
            raise _Fail("no_path", f"base ({how}): robot in collision on the way: " + "; ".join(checker.last))
        watch, hit = self._collision_watch(checker)
        length = sum(math.dist(a[:2], b[:2]) for a, b in zip(path, path[1:]))
        for q in motion.base_profile(path):
            w.set_base(q[:3], q[3])  # the platform's kinematic move along the checked path
            w.step(1)
            if watch():
                break
        if hit:
            raise _Fail("collision", "base: hit " + hit[0])
        return how, length, f"base at {tuple(round(v, 3) for v in pos)}"

    def _gripper(self, wp: skills.Waypoint) -> tuple[str, float, str]:
        w = self.world
        if wp.detach:
            w.detach()
            w.set_fingers(wp.width or 0.0, steps=80)
            w.step(60)  # let it fall clear of the fingers before the hand moves
            return "-", 0.0, "released"
        if wp.attach or wp.handle:
            pinch = bool(wp.handle and wp.handle[2])
            force = PINCH_FORCE if pinch else FINGER_FORCE
            w.set_fingers(0.0, steps=90, force=force)  # squeeze: position control, the force limit stops the pads
            node = wp.attach or wp.handle[0]  # type: ignore[index]
            link = None if wp.attach else wp.handle[1]  # type: ignore[index]
            ok, why = w.grasp_node(node, link=link, point=pinch, force=force)
            if not ok:
                w.set_fingers(0.08, steps=60)
                raise _Fail("no_grasp", f"{wp.name}: {why}")
            w.step(10)
            return "-", 0.0, f"{why}; fingers at {w.fingers() * 1000:.1f} mm"
        w.set_fingers(wp.width or 0.0, steps=80)
        return "-", 0.0, f"fingers {w.fingers() * 1000:.1f} mm"

    def _probe(self, wp: skills.Waypoint, pos, orn, q, checker: motion.Checker) -> bool:
        """Whether the grasp (or place) below a candidate pre-pose is reachable and free of collisions."""
        target = tuple(a + b for a, b in zip(pos, wp.probe))  # type: ignore[arg-type]
        r = self._ik(target, orn, rest=q, pos_tol=CARTESIAN_TOL[0], rot_tol=CARTESIAN_TOL[1])
        if r.q is None:
            return False
        saved = checker.allowed
        checker.allowed = saved | self._touch_bodies(wp.probe_touch)
        try:
            return checker.valid(r.q)
        finally:
            checker.allowed = saved

    def _follow(self, wp: skills.Waypoint, checker: motion.Checker) -> tuple[str, float, str]:
        """Move the hand along the handle's path to the joint's target: the joint is passive (a
        friction motor, no drive), held by the grasp, so it moves only because the hand pulls it.
        The path is planned (IK at every point of the handle's path, each collision-checked with
        the joint posed there), then tracked by the arm's position control; the step succeeds when
        the joint is within tolerance of its target."""
        w = self.world
        p = w.p
        node, knob, target = wp.joint  # type: ignore[misc]
        art = (w.knobs if knob else w.joints)[node]
        g = w.grasp
        if g is None or g.body != art.body:
            raise _Fail("no_grasp", f"{wp.name}: the hand does not hold {node}'s handle")
        ep, eo = w.ee()
        ls = p.getLinkState(art.body, art.link, computeForwardKinematics=True)
        ip, io = p.invertTransform(ls[4], ls[5])
        rel = p.multiplyTransforms(ip, io, ep, eo)
        q0 = w.joint_value(node, knob=knob)
        res = 0.01 if art.role == "drawer" else 0.04
        n = max(2, math.ceil(abs(target - q0) / res))
        values = [q0 + (target - q0) * k / n for k in range(1, n + 1)]
        path = []
        hand_path = []
        # the hand holds the handle; no other link of the arm may touch the articulated body
        checker.hand_only = frozenset({art.body})
        checker.allowed = checker.allowed - {art.body}
        with w.thinking():
            prev = w.arm()
            for k, v in enumerate(values):
                p.resetJointState(art.body, art.joint, v)
                ls = p.getLinkState(art.body, art.link, computeForwardKinematics=True)
                tp, to = p.multiplyTransforms(ls[4], ls[5], *rel)
                if art.role == "lid":  # the pinch turns about the tab: the hand stays level
                    to = eo
                w.set_arm(prev)
                r = self._ik(tp, to, rest=prev, pos_tol=FOLLOW_IK_TOL[0], rot_tol=FOLLOW_IK_TOL[1])
                if r.q is None:
                    raise _Fail("no_ik", f"{wp.name}: no IK for the handle at {v:.3f} ({r.pos_err * 1000:.0f} mm)")
                if max(abs(a - b) for a, b in zip(r.q, prev)) > 0.5:
                    raise _Fail("no_ik", f"{wp.name}: IK jumps at {v:.3f}")
                if not checker.valid(r.q):
                    raise _Fail("no_path", f"{wp.name}: collision at {v:.3f}: " + "; ".join(checker.last))
                path.append(r.q)
                hand_path.append(tp)
                prev = r.q
        worst = [0.0]
        watch, hit = self._collision_watch(checker)

        def follow_watch() -> bool:
            gg = w.grasp
            if gg is not None:  # how far the hand is from its hold on the handle
                hp, ho = w.ee()
                s = p.getLinkState(art.body, art.link, computeForwardKinematics=True)
                want, _ = p.multiplyTransforms(s[4], s[5], *rel)
                worst[0] = max(worst[0], math.dist(hp, want))
            return watch()

        err = motion.execute(w, path, speed=FOLLOW_SPEED, watch=follow_watch)
        value = w.joint_value(node, knob=knob)
        tol = 0.01 if art.role == "drawer" else 0.03
        detail = (f"{node} at {value:.3f} (target {target:.3f}, passive joint), hand-handle tracking error "
                  f"{worst[0] * 1000:.1f} mm (bound {SLIP_DIST * 1000:.0f} mm), arm tracking {err:.3f} rad")
        if hit:
            raise _Fail("collision", f"{wp.name}: hit {hit[0]}; {detail}")
        if w.grasp_lost is not None:
            c, why = w.grasp_lost
            w.grasp_lost = None
            raise _Fail(c, f"{wp.name}: {why}; {detail}")
        if abs(value - target) > tol:
            raise _Fail("joint_stuck", detail)
        return "follow_joint", abs(target - q0), detail
