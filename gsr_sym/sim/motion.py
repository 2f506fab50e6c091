"""Motion for the Panda: IK, collision checks, straight-line and OMPL RRT* free motions.

- IK: pybullet's null-space call, then up to ``refine`` plain calls seeded with the last answer,
  then a forward-kinematics check (``pos_tol`` 1 mm, ``rot_tol`` 0.01 rad) and the joint limits.
- Validity: ``performCollisionDetection`` + ``getContactPoints`` for the robot and the held object
  (``getClosestPoints`` would ignore collision filters); the Panda's always-touching link pairs are
  filtered, and the bodies an action may touch (its target, the held object's support) are passed in.
- Free motion: the straight joint-space line when it is collision-free, else OMPL RRT* stopped by a
  condition on ``planner.bestCost()`` (within ``cost_slack`` of the straight line, or ``after_first``
  seconds after the first solution) capped at ``time_cap``; then RRTConnect; then simplification.
  OMPL objects live only inside :func:`plan_free` (module-level ones print "leaked instance").
"""

from __future__ import annotations

import math
import time
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

from gsr_sym.sim.world import ARM_JOINTS, EE_LINK, World

Config = tuple[float, ...]
#: Panda link pairs that touch in every configuration (hand and fingers, link 7 and the hand).
ALWAYS_TOUCHING = frozenset({(6, 8), (7, 9), (7, 10), (8, 9), (8, 10), (9, 10), (7, 8), (6, 9), (6, 10), (5, 7)})
PENETRATION = 0.001   # m: deeper contact is a collision


@dataclass(frozen=True, slots=True)
class IKResult:
    q: Config | None
    pos_err: float
    rot_err: float
    calls: int
    seconds: float


@dataclass(frozen=True, slots=True)
class Motion:
    """A planned joint-space path and how it was found."""

    path: tuple[Config, ...]
    planner: str           # line, rrtstar, rrtconnect or none
    seconds: float
    length: float
    checks: int = 0

    @property
    def ok(self) -> bool:
        return bool(self.path)


def quat_angle(a: Sequence[float], b: Sequence[float]) -> float:
    d = abs(sum(x * y for x, y in zip(a, b)))
    return 2 * math.acos(min(1.0, d))


def solve_ik(world: World, pos: Sequence[float], orn: Sequence[float], *, rest: Config | None = None,
             refine: int = 3, pos_tol: float = 1e-3, rot_tol: float = 0.01) -> IKResult:
    """Joint angles putting the grasp frame at (pos, orn), or ``q=None``; the arm is left as it was."""
    p = world.p
    t0 = time.perf_counter()
    saved = world.arm()
    lo, hi = world.lower, world.upper
    ranges = [h - l for l, h in zip(lo, hi)]
    rest = rest or saved
    _set(world, rest)  # pybullet's IK starts from the current joints: seed it with the rest pose
    calls = 1
    sol = p.calculateInverseKinematics(world.robot, EE_LINK, pos, orn, lowerLimits=list(lo) + [0, 0],
                                       upperLimits=list(hi) + [0.04, 0.04], jointRanges=ranges + [0.04, 0.04],
                                       restPoses=list(rest) + [0.02, 0.02], maxNumIterations=200,
                                       residualThreshold=1e-5)
    q = _clip(sol[:7], lo, hi)
    best: tuple[float, float, Config] | None = None
    for k in range(refine + 1):
        _set(world, q)
        ep, eo = _ee(world)
        pe = math.dist(ep, pos)
        re = quat_angle(eo, orn)
        if best is None or pe + re * 0.1 < best[0] + best[1] * 0.1:
            best = (pe, re, q)
        if pe <= pos_tol and re <= rot_tol:
            break
        if k == refine:
            break
        calls += 1
        sol = p.calculateInverseKinematics(world.robot, EE_LINK, pos, orn, maxNumIterations=100, residualThreshold=1e-6)
        q = _clip(sol[:7], lo, hi)  # a plain call ignores the limits: clip, and let FK judge
    _set(world, saved)
    pe, re, q = best  # type: ignore[misc]
    within = all(l - 1e-6 <= v <= h + 1e-6 for v, l, h in zip(q, lo, hi))
    ok = pe <= pos_tol and re <= rot_tol and within
    return IKResult(q if ok else None, pe, re, calls, time.perf_counter() - t0)


def _clip(q: Sequence[float], lo: Sequence[float], hi: Sequence[float]) -> Config:
    return tuple(min(max(v, l), h) for v, l, h in zip(q, lo, hi))


def _set(world: World, q: Config) -> None:
    for j, v in zip(ARM_JOINTS, q):
        world.p.resetJointState(world.robot, j, v)


def _ee(world: World):
    s = world.p.getLinkState(world.robot, EE_LINK, computeForwardKinematics=True)
    return s[4], s[5]


@dataclass
class Checker:
    """Collision checks of arm configurations against the world."""

    world: World
    allowed: frozenset[int] = frozenset()      # bodies the robot and the held object may touch
    checks: int = 0
    seconds: float = 0.0
    last: list[str] = field(default_factory=list)

    def valid(self, q: Config) -> bool:
        t0 = time.perf_counter()
        w = self.world
        p = w.p
        w.set_arm(q)
        p.performCollisionDetection()
        held = w.grasp.body if w.grasp is not None else None
        ok = True
        self.last = []
        for c in p.getContactPoints(bodyA=w.robot):
            if c[8] > -PENETRATION:
                continue
            other = c[2]
            if other == w.robot:
                pair = (min(c[3], c[4]), max(c[3], c[4]))
                if pair in ALWAYS_TOUCHING or abs(c[3] - c[4]) <= 1:
                    continue
            elif other == held or other in self.allowed:
                continue
            ok = False
            self.last.append(f"robot link {c[3]} - body {other} link {c[4]} ({c[8] * 1000:.1f} mm)")
            break
        if ok and held is not None:
            for c in p.getContactPoints(bodyA=held):
                if c[8] > -PENETRATION or c[2] in (w.robot, held) or c[2] in self.allowed:
                    continue
                ok = False
                self.last.append(f"held - body {c[2]}")
                break
        self.checks += 1
        self.seconds += time.perf_counter() - t0
        return ok

    def touching(self) -> frozenset[int]:
        """Bodies the robot or the held object touches now (a motion may start in contact)."""
        w = self.world
        w.p.performCollisionDetection()
        out = {c[2] for c in w.p.getContactPoints(bodyA=w.robot) if c[8] < PENETRATION}
        if w.grasp is not None:
            out |= {c[2] for c in w.p.getContactPoints(bodyA=w.grasp.body) if c[8] < PENETRATION}
        return frozenset(out - {w.robot} - ({w.grasp.body} if w.grasp else set()))

    def segment(self, a: Config, b: Config, step: float = 0.04) -> bool:
        n = max(1, math.ceil(max(abs(x - y) for x, y in zip(a, b)) / step))
        return all(self.valid(tuple(x + (y - x) * k / n for x, y in zip(a, b))) for k in range(1, n + 1))


def path_length(path: Iterable[Config]) -> float:
    pts = list(path)
    return sum(math.dist(a, b) for a, b in zip(pts, pts[1:]))


def plan_free(world: World, start: Config, goal: Config, checker: Checker, *, seed: int = 0,
              max_iterations: int = 800, cost_slack: float = 1.3, after_first: int = 100,
              time_cap: float = 3.0, via: Sequence[Config] = ()) -> Motion:
    """A collision-free joint-space path from ``start`` to ``goal`` (``path=()`` when none is found).

    RRT* stops when its best cost is within ``cost_slack`` of the straight line's, ``after_first``
    iterations after its first solution, or after ``max_iterations`` (counted, not timed, so that a
    seeded run plans the same path on a busy machine; ``time_cap`` seconds is only a safety net).
    Before RRT*, two straight lines through one of the ``via`` configurations are tried (a wrist
    flip between a top-down and a level hand goes through its rest pose)."""
    t0 = time.perf_counter()
    checks0 = checker.checks
    if checker.segment(start, goal):
        return Motion((start, goal), "line", time.perf_counter() - t0, math.dist(start, goal), checker.checks - checks0)
    if not checker.valid(goal):
        return Motion((), "none", time.perf_counter() - t0, 0.0, checker.checks - checks0)
    for mid in via:
        if checker.valid(mid) and checker.segment(start, mid) and checker.segment(mid, goal):
            path2 = (start, tuple(mid), goal)
            return Motion(path2, "line+via", time.perf_counter() - t0, path_length(path2), checker.checks - checks0)
    from ompl import base as ob
    from ompl import geometric as og
    from ompl import util as ou

    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(seed + 1)
    space = ob.RealVectorStateSpace(7)
    bounds = ob.RealVectorBounds(7)
    for i, (l, h) in enumerate(zip(world.lower, world.upper)):
        bounds.setLow(i, l)
        bounds.setHigh(i, h)
    space.setBounds(bounds)
    ss = og.SimpleSetup(space)
    ss.setStateValidityChecker(lambda s: checker.valid(tuple(s[i] for i in range(7))))
    si = ss.getSpaceInformation()
    si.setStateValidityCheckingResolution(0.04 / space.getMaximumExtent())  # a check every 0.04 rad, as the line
    s0, s1 = space.allocState(), space.allocState()
    for i in range(7):
        s0[i], s1[i] = start[i], goal[i]
    ss.setStartAndGoalStates(s0, s1)
    ss.setOptimizationObjective(ob.PathLengthOptimizationObjective(si))
    straight = math.dist(start, goal)
    path: tuple[Config, ...] = ()
    name = "none"
    for planner_name in ("rrtstar", "rrtconnect"):
        planner = og.RRTstar(si) if planner_name == "rrtstar" else og.RRTConnect(si)
        ss.setPlanner(planner)
        ss.setup()
        begin = time.perf_counter()
        count = [0, -1]  # iterations, iteration of the first solution

        def stop() -> bool:
            count[0] += 1
            if count[0] > max_iterations or time.perf_counter() - begin > time_cap:
                return True
            if planner_name != "rrtstar":
                return False
            cost = planner.bestCost().value()
            if math.isfinite(cost):
                if count[1] < 0:
                    count[1] = count[0]
                return cost <= cost_slack * straight or count[0] - count[1] > after_first
            return False

        solved = ss.solve(ob.PlannerTerminationCondition(stop))
        if solved and ss.haveExactSolutionPath():
            ss.simplifySolution()
            sol = ss.getSolutionPath()
            cand = tuple(tuple(sol.getState(k)[i] for i in range(7)) for k in range(sol.getStateCount()))
            if all(checker.segment(a, b) for a, b in zip(cand, cand[1:])):  # as the line: 0.04 rad in every joint
                path = cand
                name = planner_name
                break
        ss.clear()
    world.set_arm(start)
    return Motion(path, name, time.perf_counter() - t0, path_length(path), checker.checks - checks0)


def densify(path: Sequence[Config], step: float = 0.03) -> list[Config]:
    """The path with waypoints at most ``step`` rad apart in every joint."""
    out: list[Config] = [path[0]] if path else []
    for a, b in zip(path, path[1:]):
        n = max(1, math.ceil(max(abs(x - y) for x, y in zip(a, b)) / step))
        out += [tuple(x + (y - x) * k / n for x, y in zip(a, b)) for k in range(1, n + 1)]
    return out


def execute(world: World, path: Sequence[Config], *, step: float = 0.03, sim_per_point: int = 1) -> None:
    """Drive the arm along ``path`` (kinematically: the joints are set, the world steps, the held
    object follows its constraint)."""
    for q in densify(path, step):
        world.set_arm(q)
        world.step(sim_per_point)
