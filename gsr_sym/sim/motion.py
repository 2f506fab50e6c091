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

from gsr_sym.sim.world import ALWAYS_TOUCHING, ARM_JOINTS, EE_LINK, World

Config = tuple[float, ...]
PENETRATION = 0.001   # m: deeper contact is a collision
HAND_LINKS = frozenset({7, 8, 9, 10, 11})  # link 7's flange, the hand, the fingers, the grasp frame
NEAR_START = 0.15     # rad: how far from its start a motion may still touch what it started touching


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
    if not world._thinking:
        with world.thinking():
            return solve_ik(world, pos, orn, rest=rest, refine=refine, pos_tol=pos_tol, rot_tol=rot_tol)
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
    start_contacts: frozenset[int] = frozenset()  # bodies touched at the start: allowed near ``start`` only
    start: Config | None = None
    hand_only: frozenset[int] = frozenset()    # bodies only the hand and fingers may touch (a held handle's)
    checks: int = 0
    seconds: float = 0.0
    last: list[str] = field(default_factory=list)

    def valid(self, q: Config) -> bool:
        if not self.world._thinking:
            with self.world.thinking():
                return self.valid(q)
        t0 = time.perf_counter()
        w = self.world
        p = w.p
        w.set_arm(q)
        p.performCollisionDetection()
        held = w.grasp.body if w.grasp is not None else None
        ok = True
        self.last = []
        allowed = self.allowed
        if self.start_contacts and self.start is not None and max(abs(a - b) for a, b in zip(q, self.start)) < NEAR_START:
            allowed = allowed | self.start_contacts
        for c in p.getContactPoints(bodyA=w.robot):
            if c[8] > -PENETRATION:
                continue
            other = c[2]
            if other == w.robot:
                pair = (min(c[3], c[4]), max(c[3], c[4]))
                if pair in ALWAYS_TOUCHING or abs(c[3] - c[4]) <= 1:
                    continue
            elif other in self.hand_only:
                if c[3] in HAND_LINKS:
                    continue
            elif other == held or other in allowed:
                continue
            ok = False
            self.last.append(f"robot link {c[3]} - body {other} link {c[4]} ({c[8] * 1000:.1f} mm)")
            break
        if ok and held is not None:
            for c in p.getContactPoints(bodyA=held):
                if c[8] > -PENETRATION or c[2] == held or c[2] in allowed:
                    continue
                if c[2] == w.robot and c[4] in HAND_LINKS:  # the held thing touches the hand that holds it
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
    if not world._thinking:
        with world.thinking():
            return plan_free(world, start, goal, checker, seed=seed, max_iterations=max_iterations,
                             cost_slack=cost_slack, after_first=after_first, time_cap=time_cap, via=via)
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


def execute(world: World, path: Sequence[Config], *, speed: float | None = None, watch=None) -> float:
    """Drive the arm along ``path`` by joint position control, stepping the simulation (see
    :meth:`World.track`); returns the largest joint tracking error (rad)."""
    kw = {"speed": speed} if speed is not None else {}
    return world.track(path, watch=watch, **kw)


# -- the mobile base ---------------------------------------------------------------------------

BASE_RADIUS = 0.14    # m: the base's footprint (a column under the Panda's link 0) plus a margin
BASE_CELL = 0.05      # m: grid of the 2D planner
BASE_STEP = 0.03      # m: the path is collision-checked this often (the whole robot, arm tucked)

BasePose = tuple[float, float, float, float]  # x, y, z (the lift), yaw


def _yaw_diff(a: float, b: float) -> float:
    return (b - a + math.pi) % (2 * math.pi) - math.pi


def base_obstacles(world: World, z_top: float) -> list[tuple[float, float, float, float]]:
    """Footprints (x0, y0, x1, y1) of the bodies the base's column (floor to ``z_top``) can hit."""
    out = []
    held = world.grasp.body if world.grasp is not None else None
    ground = world.bodies.get(next((n for n, k in world.kinds.items() if k == "floor"), ""), None)
    seen = set()
    for nid, b in world.bodies.items():
        if b in seen or b == held or b == ground or world.kinds.get(nid) == "floor":
            continue
        seen.add(b)
        from gsr_sym.sim.world import body_aabb

        lo, hi = body_aabb(world.p, b)
        if lo[2] < z_top:
            out.append((lo[0], lo[1], hi[0], hi[1]))
    return out


def _free_xy(x: float, y: float, obstacles, r: float = BASE_RADIUS) -> bool:
    for x0, y0, x1, y1 in obstacles:
        dx = max(x0 - x, 0.0, x - x1)
        dy = max(y0 - y, 0.0, y - y1)
        if dx * dx + dy * dy < r * r:
            return False
    return True


def _line_free(a, b, obstacles) -> bool:
    n = max(1, math.ceil(math.dist(a[:2], b[:2]) / (BASE_CELL / 2)))
    return all(_free_xy(a[0] + (b[0] - a[0]) * k / n, a[1] + (b[1] - a[1]) * k / n, obstacles) for k in range(n + 1))


def plan_base(world: World, start: BasePose, goal: BasePose,
              checker: "Checker | None" = None) -> tuple[list[BasePose], str]:
    """A 2D path of the base (x, y; the lift and the yaw interpolated along it) around the
    furniture footprints: the straight line when clear, else A* on a 5 cm grid, shortcut.
    Returns ([], why) when there is none."""
    import heapq

    obstacles = base_obstacles(world, max(start[2], goal[2]) + 0.02)
    for name, q in (("start", start), ("goal", goal)):
        if not _free_xy(q[0], q[1], obstacles, BASE_RADIUS - 0.03):
            return [], f"the base's {name} ({q[0]:.2f}, {q[1]:.2f}) is inside a footprint"
    if _line_free(start, goal, obstacles):
        xy = [start[:2], goal[:2]]
    else:
        xs = [v for o in obstacles for v in (o[0], o[2])] + [start[0], goal[0]]
        ys = [v for o in obstacles for v in (o[1], o[3])] + [start[1], goal[1]]
        x0, y0 = min(xs) - 0.6, min(ys) - 0.6
        nx, ny = int((max(xs) + 0.6 - x0) / BASE_CELL) + 1, int((max(ys) + 0.6 - y0) / BASE_CELL) + 1
        cell = lambda i, j: (x0 + i * BASE_CELL, y0 + j * BASE_CELL)  # noqa: E731
        s = (round((start[0] - x0) / BASE_CELL), round((start[1] - y0) / BASE_CELL))
        g = (round((goal[0] - x0) / BASE_CELL), round((goal[1] - y0) / BASE_CELL))
        free: dict[tuple[int, int], bool] = {}

        def ok(c):
            if c in (s, g):
                return True
            if c not in free:
                free[c] = 0 <= c[0] < nx and 0 <= c[1] < ny and _free_xy(*cell(*c), obstacles)
            return free[c]

        dist = {s: 0.0}
        prev: dict = {}
        heap = [(math.dist(s, g), s)]
        found = False
        while heap:
            _, c = heapq.heappop(heap)
            if c == g:
                found = True
                break
            for di in (-1, 0, 1):
                for dj in (-1, 0, 1):
                    if di == dj == 0:
                        continue
                    n = (c[0] + di, c[1] + dj)
                    if not ok(n):
                        continue
                    d = dist[c] + math.hypot(di, dj)
                    if d < dist.get(n, 1e18):
                        dist[n] = d
                        prev[n] = c
                        heapq.heappush(heap, (d + math.dist(n, g), n))
        if not found:
            return [], "no 2D path around the furniture"
        cells = [g]
        while cells[-1] != s:
            cells.append(prev[cells[-1]])
        pts = [start[:2]] + [cell(*c) for c in reversed(cells[1:-1])] + [goal[:2]]
        xy = [pts[0]]
        k = 0
        while k < len(pts) - 1:  # shortcut: the farthest point in sight
            j = len(pts) - 1
            while j > k + 1 and not _line_free(pts[k], pts[j], obstacles):
                j -= 1
            xy.append(pts[j])
            k = j
    return _drive(world, start, goal, xy, checker), "line" if len(xy) == 2 else f"a* ({len(xy) - 2} turns)"


def _drive(world: World, start: BasePose, goal: BasePose, xy, checker: "Checker | None") -> list[BasePose]:
    """Poses along the 2D path ``xy``: the base turns in place to face each segment (the tucked
    arm's elbow trails behind it, the hand leads), drives it, and turns to the goal's yaw at the
    end; each turn goes the way that is collision-free (both are tried when a checker is given).
    The lift moves with the distance driven."""
    total = sum(math.dist(a, b) for a, b in zip(xy, xy[1:]))
    out: list[BasePose] = [start]
    run = 0.0
    yaw = start[3]

    def z_at(d: float) -> float:
        return start[2] + (goal[2] - start[2]) * (d / total if total > 1e-9 else 1.0)

    def turn(to: float) -> None:
        nonlocal yaw
        x, y, z, _ = out[-1]
        d = _yaw_diff(yaw, to)
        options = [d, d - math.copysign(2 * math.pi, d)] if abs(d) > 1e-6 else [0.0]
        chosen = options[0]
        for opt in options:
            n = max(1, math.ceil(abs(opt) / 0.1))
            poses = [(x, y, z, yaw + opt * k / n) for k in range(1, n + 1)]
            if checker is None or check_base_path(world, poses, checker):
                chosen = opt
                break
        n = max(1, math.ceil(abs(chosen) / 0.1))
        out.extend((x, y, z, yaw + chosen * k / n) for k in range(1, n + 1))
        yaw = yaw + chosen

    for a, b in zip(xy, xy[1:]):
        seg = math.dist(a, b)
        if seg < 1e-6:
            continue
        if seg > 0.05:
            turn(math.atan2(b[1] - a[1], b[0] - a[0]))
        n = max(1, math.ceil(seg / BASE_STEP))
        out.extend((a[0] + (b[0] - a[0]) * k / n, a[1] + (b[1] - a[1]) * k / n, z_at(run + seg * k / n), yaw)
                   for k in range(1, n + 1))
        run += seg
    if abs(goal[2] - out[-1][2]) > 1e-6:  # a lift in place
        x, y, z, _ = out[-1]
        n = max(1, math.ceil(abs(goal[2] - z) / BASE_STEP))
        out.extend((x, y, z + (goal[2] - z) * k / n, yaw) for k in range(1, n + 1))
    turn(goal[3])
    out[-1] = goal[:3] + (yaw,)
    return out


def check_base_path(world: World, path: Sequence[BasePose], checker: Checker) -> bool:
    """The whole robot (its arm as it is, the held object) collision-free at every pose of ``path``."""
    with world.thinking():
        q = world.arm()
        for x, y, z, yaw in path:
            world.set_base((x, y, z), yaw)
            if not checker.valid(q):
                return False
    return True


BASE_SPEED = 0.5      # m/s (and rad/s for turning, per 0.3 m of reach)
BASE_ACCEL = 1.0      # m/s^2


def base_profile(path: Sequence[BasePose], dt: float = 1.0 / 240.0) -> list[BasePose]:
    """The base's pose at every simulation step along ``path``: a trapezoidal speed profile
    (``BASE_SPEED``, ``BASE_ACCEL``), so that a held object is carried without a jolt."""
    def metric(a, b):
        return max(math.dist(a[:2], b[:2]), abs(a[2] - b[2]), 0.3 * abs(b[3] - a[3]))

    cum = [0.0]
    for a, b in zip(path, path[1:]):
        cum.append(cum[-1] + metric(a, b))
    total = cum[-1]
    if total <= 1e-9:
        return [tuple(path[-1])]  # type: ignore[list-item]
    v_peak = min(BASE_SPEED, math.sqrt(total * BASE_ACCEL))
    t_acc = v_peak / BASE_ACCEL
    d_acc = 0.5 * BASE_ACCEL * t_acc ** 2
    t_total = 2 * t_acc + (total - 2 * d_acc) / v_peak
    out: list[BasePose] = []
    n = max(1, math.ceil(t_total / dt))
    j = 0
    for k in range(1, n + 1):
        t = min(t_total, k * dt)
        if t < t_acc:
            s = 0.5 * BASE_ACCEL * t * t
        elif t > t_total - t_acc:
            r = t_total - t
            s = total - 0.5 * BASE_ACCEL * r * r
        else:
            s = d_acc + v_peak * (t - t_acc)
        while j < len(cum) - 2 and cum[j + 1] < s:
            j += 1
        seg = cum[j + 1] - cum[j]
        f = 0.0 if seg <= 0 else min(1.0, max(0.0, (s - cum[j]) / seg))
        a, b = path[j], path[j + 1]
        out.append(tuple(x + (y - x) * f for x, y in zip(a, b)))  # type: ignore[arg-type]
    return out
