"""Training scenes and verified trajectories.

Scenes come from the GSR-Bench generators with seeds >= :data:`FIRST_SEED`; a scene whose
symbolic content equals one of the 180 frozen evaluation scenes is never used.  Each
scene gets one Fast Downward plan (cached on disk by problem text), cheap reorderings of
its independent pick/place pairs, and optionally a plan from an intermediate state (a few
random valid actions first).  Every trajectory is a command list from the scene's initial
state that the verifier accepts step by step and that reaches the goal.
"""

from __future__ import annotations

import functools
import hashlib
import json
import random
from dataclasses import dataclass
from pathlib import Path

from gsr_sym._io import write_atomic
from gsr_sym.tasks.generate import CELLS, SEEDS_PER_CELL, Task, generate
from gsr_sym.compile import Problem, compile_graph
from gsr_sym.data.augment import strip
from gsr_sym.pddl.formula import is_conjunctive, literals
from gsr_sym.render import render_parts
from gsr_sym.scene_graph import SceneGraph
from gsr_sym.verify import Verifier

FIRST_SEED = 1000
#: seeds a dataset seed S may use: FIRST_SEED + S * SEED_STRIDE + k
SEED_STRIDE = 1_000_000


def content_text(graph: SceneGraph) -> str:
    """The canonical symbolic content of a scene: sorted nodes and edges, no poses or asset names."""
    g = strip(graph)
    return render_parts(sorted(g.nodes, key=lambda n: n.id), sorted(g.edges), g.holding)


def content_hash(graph: SceneGraph) -> str:
    return hashlib.sha256(content_text(graph).encode()).hexdigest()[:16]


@functools.lru_cache(maxsize=1)
def eval_hashes() -> frozenset[str]:
    """Content hashes of the 180 frozen evaluation scenes (seeds 0..19 of every cell)."""
    return frozenset(content_hash(generate(c, s).graph) for c in CELLS for s in range(SEEDS_PER_CELL))


def scene_task(seed: int, index: int, cells: tuple[str, ...] = ()) -> Task:
    """Training scene ``index`` of dataset seed ``seed``: cells in turn (``cells``, or all nine),
    seeds from FIRST_SEED up, skipping any scene whose content equals an evaluation scene."""
    cells = cells or CELLS
    cell = cells[index % len(cells)]
    k = FIRST_SEED + seed * SEED_STRIDE + index // len(cells)
    task = generate(cell, k)
    while content_hash(task.graph) in eval_hashes():
        k += SEED_STRIDE // 2
        task = generate(cell, k)
    return task


def ids_goal(problem: Problem) -> str:
    """The goal over node ids, grounded on the initial scene when it is a conjunction (so that
    ``initially`` keeps its meaning from any later state); the lifted text otherwise."""
    g = problem.goal
    assert g is not None and problem.goal_formula is not None
    if not is_conjunctive(g):
        return " ".join(problem.goal_formula.text.split())
    n = problem.names
    parts = []
    for lit in literals(g):
        atom = "(" + " ".join([lit.atom[0], *(n.get(a, a) for a in lit.atom[1:])]) + ")"
        parts.append(atom if lit.positive else f"(not {atom})")
    return "(and " + " ".join(parts) + ")"


class PlanCache:
    """Fast Downward plans keyed by the problem's PDDL text: in memory, and on disk under ``folder``."""

    def __init__(self, folder: str | Path | None = None) -> None:
        self.folder = Path(folder) if folder else None
        self.memory: dict[str, tuple[str, ...] | None] = {}
        self.calls = 0
        self.seconds = 0.0

    def plan(self, problem: Problem) -> tuple[str, ...] | None:
        key = hashlib.sha256(problem.to_pddl().encode()).hexdigest()[:24]
        if key in self.memory:
            return self.memory[key]
        path = self.folder / key[:2] / f"{key}.json" if self.folder else None
        if path is not None and path.is_file():
            data = json.loads(path.read_text(encoding="utf-8"))
            cmds = None if data["commands"] is None else tuple(data["commands"])
        else:
            from gsr_sym.planning import solve_with_driver

            res = solve_with_driver(problem, timeout=60.0)
            self.calls += 1
            self.seconds += res.seconds
            cmds = res.commands if res.solved else None
            if path is not None and res.status in ("solved", "unsolvable"):
                write_atomic(path, json.dumps({"status": res.status, "commands": cmds}) + "\n")
        self.memory[key] = cmds
        return cmds


@dataclass(frozen=True, slots=True)
class Trajectory:
    """Commands from the scene's initial state; ``origin`` is plan, reorder or intermediate."""

    commands: tuple[str, ...]
    origin: str
    start: int = 0  #: the planner's part starts here (after the random valid actions of an intermediate start)


def accepted(verifier: Verifier, commands: tuple[str, ...]) -> bool:
    """Every step executes (no error of any kind) and the goal holds at the end."""
    r = verifier.verify(commands, mode="stop")
    return all(s.valid and s.error is None for s in r.steps) and r.goal_satisfied is True


def _blocks(commands: tuple[str, ...]) -> list[tuple[str, ...]]:
    out, i = [], 0
    while i < len(commands):
        if commands[i].startswith("pick ") and i + 1 < len(commands) and commands[i + 1].startswith("place "):
            out.append(commands[i:i + 2])
            i += 2
        else:
            out.append(commands[i:i + 1])
            i += 1
    return out


def _shuffled_runs(blocks: list[tuple[str, ...]], rng: random.Random) -> list[tuple[str, ...]]:
    """``blocks`` with each maximal run of pick/place pairs in a random order (single actions,
    such as opening a box, stay where they are)."""
    out = list(blocks)
    i = 0
    while i < len(out):
        if len(out[i]) != 2:
            i += 1
            continue
        j = i
        while j < len(out) and len(out[j]) == 2:
            j += 1
        run = out[i:j]
        rng.shuffle(run)
        out[i:j] = run
        i = j
    return out


#: how :func:`reorderings` finds other orders of a plan
ORDERS = ("swaps", "shuffled")


def reorderings(verifier: Verifier, plan: tuple[str, ...], rng: random.Random, *, limit: int,
                tries: int = 24, orders: str = "swaps") -> list[tuple[str, ...]]:
    """Up to ``limit`` other orders of the plan's pick/place pairs (and single actions) that the
    verifier accepts: swaps of two blocks of an accepted order.  With ``orders="shuffled"``, first
    the plan's runs of pairs each in a random order, so that which object comes next is not the
    planner's habit (the lowest number first, one swap away in every reordering), which a model
    learns instead of reading the scene."""
    found = [plan]
    seen = {plan}
    blocks = _blocks(plan)
    pairs = sum(len(b) == 2 for b in blocks)
    for _ in range(tries // 2 if orders == "shuffled" and pairs >= 2 else 0):
        if len(found) > limit:
            break
        cand = tuple(c for b in _shuffled_runs(blocks, rng) for c in b)
        if cand not in seen:
            seen.add(cand)
            if accepted(verifier, cand):
                found.append(cand)
    for _ in range(tries):
        if len(found) > limit:
            break
        base = _blocks(rng.choice(found))
        if len(base) < 2:
            break
        i, j = sorted(rng.sample(range(len(base)), 2))
        base[i], base[j] = base[j], base[i]
        cand = tuple(c for b in base for c in b)
        if cand not in seen:
            seen.add(cand)
            if accepted(verifier, cand):
                found.append(cand)
    return found[1:]


def build_trajectories(task: Task, cache: PlanCache, rng: random.Random, *, reorders: int = 3,
                       intermediate: bool = True, orders: str = "swaps") -> tuple[Problem, list[Trajectory]]:
    """The scene's problem (over its stripped graph) and its verified trajectories (possibly none)."""
    graph = strip(task.graph)
    problem = compile_graph(graph, goal=task.goal, instruction=task.instruction, name=task.id)
    verifier = Verifier(problem)
    plan = cache.plan(problem)
    out: list[Trajectory] = []
    if plan is not None and accepted(verifier, plan):
        out.append(Trajectory(plan, "plan"))
        out += [Trajectory(p, "reorder") for p in reorderings(verifier, plan, rng, limit=reorders, orders=orders)]
    if intermediate:
        space = verifier.commands()
        state = problem.init
        prefix: list[str] = []
        for _ in range(rng.randint(1, 3)):
            acts = verifier.executable(state, space)
            if not acts:
                break
            c = rng.choice(acts)
            prefix.append(c)
            state = verifier.step(state, c).state
        if prefix and not verifier.verify(prefix).goal_satisfied:
            mid = compile_graph(strip(problem.to_graph(state)), goal=ids_goal(problem), name=task.id)
            rest = cache.plan(mid)
            if rest is not None:
                cand = tuple(prefix) + tuple(rest)
                if accepted(verifier, cand) and cand not in {t.commands for t in out}:
                    out.append(Trajectory(cand, "intermediate", len(prefix)))
    return problem, out
