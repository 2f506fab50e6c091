"""The Action Execution Engine (the paper's Algorithm 2) and its structured log.

For a grounded action: look up its meta-skill, ground the waypoints in the current poses, and
for each waypoint plan and execute the segment (a straight line when collision-free, else RRT*),
then check the waypoint's predicate ψ_a (reached, attached, released, joint at target).  The
first failing waypoint ends the action with its cause: ``no_ik``, ``no_path``, ``grasp_lost``,
``predicate_failed`` or ``base_collision``.  The world then settles; the caller re-extracts.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace
from typing import Any

from gsr_sym.sim import motion, skills
from gsr_sym.sim.errors import SimError
from gsr_sym.sim.world import World, hold_joint

CARRY = (0.0, -1.6, 0.0, -2.6, 0.0, 1.0, 0.785)  # tucked: the hand 5 cm ahead of the base, 47 cm up
FRONT_REST = (0.0, 0.2, 0.0, -2.5, -2.85, 1.9, 0.75)  # the wrist flipped: the hand points forward, level
VIA = (FRONT_REST, CARRY, (0.0, -0.6, 0.0, -2.6, -2.85, 1.6, 0.75))  # tried between two straight lines


def _rest_for(world: World, orn) -> tuple[float, ...]:
    """The IK rest pose for a grasp orientation: tucked for top-down, wrist-flipped for a level hand."""
    m = world.p.getMatrixFromQuaternion(orn)
    return FRONT_REST if abs(m[8]) < 0.5 else CARRY
CARTESIAN_STEPS = 8
CARTESIAN_TOL = (2e-3, 0.02)   # m, rad: IK tolerance along an approach or retreat
FOLLOW_IK_EVERY = 4
FOLLOW_MAX_STEPS = 900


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
        try:
            wps = self.waypoints(schema, args)
        except SimError as exc:
            return ActionLog(command, SKILLS.get(schema, schema), False, "no_skill",
                             (WaypointLog(0, "ground", "waypoints", "-", 0.0, 0.0, False, exc.message),), 0, 0.0)
        for i, wp in enumerate(wps):
            ts = time.perf_counter()
            try:
                planner, length, detail = self._run(wp, checker)
                logs.append(WaypointLog(i, wp.kind, wp.name, planner, time.perf_counter() - ts, length, True, detail))
            except _Fail as f:
                if wp.optional and wp.offset is not None:  # a shorter retreat
                    try:
                        half = replace(wp, offset=tuple(v / 2 for v in wp.offset))
                        planner, length, detail = self._run(half, checker)
                        logs.append(WaypointLog(i, wp.kind, wp.name, planner, time.perf_counter() - ts, length, True,
                                                f"{f.detail}; half the distance instead"))
                        continue
                    except _Fail:
                        pass
                if wp.optional:
                    m = motion.plan_free(w, w.arm(), CARRY, checker, seed=self.seed, via=VIA)
                    if m.ok:
                        motion.execute(w, m.path)
                        logs.append(WaypointLog(i, wp.kind, wp.name, m.planner, time.perf_counter() - ts, m.length,
                                                True, f"{f.detail}; tucked instead"))
                        continue
                logs.append(WaypointLog(i, wp.kind, wp.name, "-", time.perf_counter() - ts, 0.0, False, f.detail))
                cause = f.cause
                break
        w.settle(self.settle_steps)
        self.stats["checks"] += checker.checks
        self.stats["check_seconds"] += checker.seconds
        if cause is None and w.grasp is not None and not self._held_ok():
            cause = "grasp_lost"
        return ActionLog(command, SKILLS[schema], cause is None, cause, tuple(logs), w.sim_steps - steps0,
                         time.perf_counter() - t0, checker.checks, int(self.stats["ik_calls"] - ik0))

    # -- one waypoint ------------------------------------------------------------------------
    def _ik(self, pos, orn, rest=None, **tol: float) -> motion.IKResult:
        r = motion.solve_ik(self.world, pos, orn, rest=rest, **tol)
        self.stats["ik_calls"] += r.calls
        self.stats["ik_solves"] += 1
        self.stats["ik_seconds"] += r.seconds
        return r

    def _held_ok(self) -> bool:
        w = self.world
        g = w.grasp
        if g is None:
            return True
        ep, eo = w.ee()
        want, _ = w.p.multiplyTransforms(ep, eo, g.rel_pos, g.rel_orn)
        got, _ = w.p.getBasePositionAndOrientation(g.body)
        return math.dist(want, got) < 0.02

    def _touch_bodies(self, nodes: frozenset[str]) -> frozenset[int]:
        w = self.world
        out = {w.bodies[n] for n in nodes if n in w.bodies}
        return frozenset(out)

    def _run(self, wp: skills.Waypoint, checker: motion.Checker) -> tuple[str, float, str]:
        w = self.world
        checker.allowed = self._touch_bodies(wp.touch)
        if wp.kind in ("base", "free"):
            checker.allowed |= checker.touching()
        if wp.kind == "base":
            m = motion.plan_free(w, w.arm(), CARRY, checker, seed=self.seed, via=VIA)
            if not m.ok:  # the arm cannot tuck in collision-free: tuck anyway (logged)
                m = motion.Motion((w.arm(), CARRY), "forced", 0.0, math.dist(w.arm(), CARRY))
            motion.execute(w, m.path)
            pos, yaw = wp.base  # type: ignore[misc]
            w.set_base(pos, yaw)
            if not checker.valid(w.arm()):
                raise _Fail("base_collision", "; ".join(checker.last))
            return m.planner, m.length, f"base at {tuple(round(v, 3) for v in pos)}"
        if wp.kind == "gripper":
            w.set_fingers(wp.width or 0.0)
            if wp.detach:
                w.detach()
                w.step(30)
                return "-", 0.0, "released"
            w.step(10)
            if wp.attach:
                lo, hi = w.aabb(wp.attach)
                ep, _ = w.ee()
                d = math.dist(ep, [min(max(c, l), h) for c, l, h in zip(ep, lo, hi)])
                if d > 0.03:
                    raise _Fail("predicate_failed", f"hand {d:.3f} m from {wp.attach}")
                w.attach(wp.attach)
                return "-", 0.0, f"attached {wp.attach}"
            return "-", 0.0, f"fingers {wp.width}"
        if wp.kind == "free":
            assert wp.pose is not None
            pos, orn = wp.pose
            options = [orn] if not wp.yaws else [skills.down(w.p, y) for y in wp.yaws]
            start = w.arm()
            goal = None
            fallback = None
            why = "no IK"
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
            w.set_arm(start)  # the collision checks above moved the arm
            if goal is None:
                raise _Fail("no_ik", f"{wp.name}: {why}")
            m = motion.plan_free(w, start, goal, checker, seed=self.seed, via=VIA)
            if not m.ok:
                raise _Fail("no_path", f"{wp.name}: no collision-free path")
            motion.execute(w, m.path)
            return m.planner, m.length, ""
        if wp.kind == "cartesian":
            ep, eo = w.ee()
            if wp.offset is not None:
                target = (tuple(a + b for a, b in zip(ep, wp.offset)), eo)
            else:
                assert wp.pose is not None
                target = (wp.pose[0], wp.pose[1] if wp.pose[1] is not None else eo)
            path = [w.arm()]
            for k in range(1, CARTESIAN_STEPS + 1):
                f = k / CARTESIAN_STEPS
                pos = tuple(a + (b - a) * f for a, b in zip(ep, target[0]))
                orn = w.p.getQuaternionSlerp(eo, target[1], f)
                saved = w.arm()
                w.set_arm(path[-1])
                r = self._ik(pos, orn, rest=path[-1], pos_tol=CARTESIAN_TOL[0], rot_tol=CARTESIAN_TOL[1])
                w.set_arm(saved)
                if r.q is None:
                    raise _Fail("no_ik", f"{wp.name}: no IK at step {k} ({r.pos_err * 1000:.1f} mm)")
                if max(abs(a - b) for a, b in zip(r.q, path[-1])) > 0.6:
                    raise _Fail("no_ik", f"{wp.name}: IK jumps at step {k}")
                path.append(r.q)
            start = path[0]
            for a, b in zip(path, path[1:]):
                if not checker.segment(a, b):
                    w.set_arm(start)
                    raise _Fail("no_path", f"{wp.name}: collision: " + "; ".join(checker.last))
            w.set_arm(start)
            motion.execute(w, path)
            if w.grasp is not None and not self._held_ok():
                raise _Fail("grasp_lost", f"{wp.name}: the held object slipped")
            return "cartesian", motion.path_length(path), ""
        if wp.kind == "follow_joint":
            return self._follow(wp)
        raise SimError(f"unknown waypoint kind '{wp.kind}'")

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

    def _follow(self, wp: skills.Waypoint) -> tuple[str, float, str]:
        """Drive the joint to its target with its motor while the hand keeps hold of the handle."""
        w = self.world
        p = w.p
        node, knob, target = wp.joint  # type: ignore[misc]
        art = (w.knobs if knob else w.joints)[node]
        ls = p.getLinkState(art.body, art.link, computeForwardKinematics=True)
        ep, eo = w.ee()
        ip, io = p.invertTransform(ls[4], ls[5])
        rel = p.multiplyTransforms(ip, io, ep, eo)
        n_links = p.getNumJoints(w.robot)
        for a in range(-1, n_links):
            for b in range(-1, p.getNumJoints(art.body)):
                p.setCollisionFilterPair(w.robot, art.body, a, b, 0)
        p.setJointMotorControl2(art.body, art.joint, p.POSITION_CONTROL, targetPosition=target, force=60,
                                maxVelocity=0.6 if art.role != "drawer" else 0.35)
        worst = 0.0
        steps = 0
        tol = 0.01 if art.role == "drawer" else 0.03
        for steps in range(1, FOLLOW_MAX_STEPS + 1):
            w.step(1)
            if steps % FOLLOW_IK_EVERY == 0:
                ls = p.getLinkState(art.body, art.link, computeForwardKinematics=True)
                tp, to = p.multiplyTransforms(ls[4], ls[5], *rel)
                if art.role == "lid":  # the pinch turns about the tab: keep the hand level, follow the tab
                    to = eo
                r = motion.solve_ik(w, tp, to, rest=w.arm(), refine=1, pos_tol=0.01, rot_tol=0.1)
                self.stats["ik_calls"] += r.calls
                if r.q is not None:
                    w.set_arm(r.q)
                worst = max(worst, math.dist(w.ee()[0], tp))  # logged: how closely the hand kept the handle
                if abs(w.joint_value(node, knob=knob) - target) < tol * 0.5:
                    break
        value = w.joint_value(node, knob=knob)
        hold_joint(p, art)
        for a in range(-1, n_links):
            for b in range(-1, p.getNumJoints(art.body)):
                p.setCollisionFilterPair(w.robot, art.body, a, b, 1)
        detail = f"{node} at {value:.3f} (target {target:.3f}), hand tracking error {worst * 1000:.1f} mm"
        if abs(value - target) > tol:
            raise _Fail("predicate_failed", detail)
        return "follow_joint", abs(target), detail
