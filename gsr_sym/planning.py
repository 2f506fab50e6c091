"""Classical planners through unified-planning: Fast Downward (satisficing and optimal) and pyperplan.

The planners get the domain and the compiled problem as PDDL.  A goal that is
not a conjunction of atoms (an assignment goal such as "different drawer
layers") is made STRIPS the standard way: it is put in disjunctive normal
form, each disjunct becomes a zero-parameter action ``reach-goal-k`` whose
precondition is the disjunct and whose effect is ``(goal-reached)``, and the
goal becomes ``(goal-reached)``.  Negative literals are replaced by their
complementary fluent (``not opened`` -> ``closed``).  The extra action is
dropped from the returned plan, so plan lengths are those of the real task.

unified-planning is imported here, lazily, never on the verifier's path.
"""

from __future__ import annotations

import os
import tempfile
import time
from dataclasses import dataclass
from itertools import product

from gsr_sym.compile import Problem
from gsr_sym.errors import GsrError
from gsr_sym.pddl.domain import Atom, Predicate, Schema
from gsr_sym.pddl.format import domain_to_pddl
from gsr_sym.pddl.formula import Any_, Const, Ground, Lit, is_conjunctive

#: Planner names of the CLI -> unified-planning engine names.
PLANNERS = {
    "fast-downward": "fast-downward",
    "fast-downward-opt": "fast-downward-opt",
    "pyperplan": "pyperplan",
    "pyperplan-opt": "pyperplan-opt",
}
COMPLEMENT = {"opened": "closed", "closed": "opened", "turned-on": "turned-off", "turned-off": "turned-on"}
MAX_DISJUNCTS = 4096
_GOAL_PRED = "goal-reached"


class PlanningError(GsrError):
    """No planner of that name, or a goal that cannot be made STRIPS."""


@dataclass(frozen=True, slots=True)
class PlanResult:
    """A planner's answer: ``status`` is ``solved``, ``unsolvable`` or ``error``/``timeout``."""

    planner: str
    status: str
    actions: tuple[str, ...]  # ground PDDL actions, e.g. "(pick red_cube_1 table_obj)"
    commands: tuple[str, ...]  # the same plan in the action language, e.g. "pick red_cube_1"
    seconds: float
    message: str = ""

    @property
    def solved(self) -> bool:
        return self.status == "solved"

    @property
    def length(self) -> int:
        return len(self.actions)


def _dnf(g: Ground) -> list[list[Lit]]:
    if isinstance(g, Lit):
        return [[g]]
    if isinstance(g, Const):
        return [[]] if g.value else []
    if isinstance(g, Any_):
        out = [c for child in g.children for c in _dnf(child)]
    else:
        out = [[]]
        for child in g.children:  # type: ignore[union-attr]
            alts = _dnf(child)
            out = [a + b for a, b in product(out, alts)]
            if len(out) > MAX_DISJUNCTS:
                raise PlanningError(f"the goal has more than {MAX_DISJUNCTS} alternatives; it cannot be made STRIPS")
    if len(out) > MAX_DISJUNCTS:
        raise PlanningError(f"the goal has more than {MAX_DISJUNCTS} alternatives; it cannot be made STRIPS")
    return out


def _positive(lit: Lit) -> Atom:
    if lit.positive:
        return lit.atom
    comp = COMPLEMENT.get(lit.atom[0])
    if comp is None:
        raise PlanningError(f"the goal needs (not ({' '.join(lit.atom)})), which has no complementary fluent; "
                            "STRIPS planners cannot read it")
    return (comp, *lit.atom[1:])


def strips_task(problem: Problem) -> tuple[str, str]:
    """(domain text, problem text) that STRIPS planners read, with the goal compiled as described above."""
    if problem.goal is None:
        raise PlanningError("the problem has no goal")
    domain = problem.domain
    if is_conjunctive(problem.goal):
        return domain_to_pddl(domain), problem.to_pddl()
    disjuncts = _dnf(problem.goal)
    if not disjuncts:
        raise PlanningError("the goal is unsatisfiable (it grounds to false)")
    schemas = []
    seen: set[frozenset[Atom]] = set()
    for lits in disjuncts:
        pre = frozenset(_positive(lit) for lit in lits)
        if pre in seen:
            continue
        seen.add(pre)
        schemas.append(Schema(f"reach-goal-{len(schemas)}", (), tuple(sorted(pre)), ((_GOAL_PRED,),), ()))
    dom = domain_to_pddl(domain, extra_predicates=[Predicate(_GOAL_PRED, ())], extra_schemas=schemas,
                         extra_constants=problem.objects)
    text = problem.to_pddl(objects=False)
    head, _, _ = text.rpartition("(:goal ")
    return dom, f"{head}(:goal (and ({_GOAL_PRED}))))\n"


def to_command(problem: Problem, action: str) -> str:
    """A ground PDDL action as an action-language command (``(open d2 d1)`` -> ``open d2``)."""
    name, *args = action.strip("()").split()
    ids = [problem.names.get(a, a) for a in args]
    if name in ("pick", "pick-out"):
        return f"pick {ids[0]}"
    if name in ("place-on-surface", "place-on", "place-on-box"):
        return f"place on {ids[1]}"
    if name == "place-inside":
        return f"place inside {ids[1]}"
    if name in ("open", "close"):
        return f"{name} {ids[0]}"
    if name in ("turn-on", "turn-off"):
        return f"{name.replace('-', ' ')} {ids[0]}"
    return action


def _environment():
    from unified_planning.shortcuts import get_environment

    env = get_environment()
    env.credits_stream = None
    return env


def solve(problem: Problem, planner: str = "fast-downward", *, timeout: float | None = 60.0) -> PlanResult:
    """Plan for ``problem`` with a classical planner (through unified-planning).

    Raises:
        PlanningError: unknown planner name, or a goal that cannot be made STRIPS.
    """
    engine = PLANNERS.get(planner)
    if engine is None:
        from gsr_sym._suggest import did_you_mean

        raise PlanningError(f"unknown planner '{planner}'{did_you_mean(planner, PLANNERS)}; "
                            f"known: {', '.join(PLANNERS)}")
    dom, prob = strips_task(problem)
    _environment()
    from unified_planning.engines import PlanGenerationResultStatus as S
    from unified_planning.io import PDDLReader
    from unified_planning.shortcuts import OneshotPlanner

    t0 = time.perf_counter()
    up_problem = PDDLReader().parse_problem_string(dom, prob)
    # Fast Downward leaves its plan and translator output in the working directory:
    # run it in a private one so that parallel workers never read each other's plans.
    here = os.getcwd()
    with tempfile.TemporaryDirectory(prefix="gsr-sym-plan-") as scratch:
        os.chdir(scratch)
        try:
            with OneshotPlanner(name=engine) as p:
                res = p.solve(up_problem, timeout=None if engine.startswith("pyperplan") else timeout)
        finally:
            os.chdir(here)
    seconds = time.perf_counter() - t0
    if res.status in (S.SOLVED_SATISFICING, S.SOLVED_OPTIMALLY) and res.plan is not None:
        acts = []
        for ai in res.plan.actions:
            name = ai.action.name
            if name.startswith("reach-goal-"):
                continue
            acts.append("(" + " ".join([name, *(str(p) for p in ai.actual_parameters)]) + ")")
        return PlanResult(planner, "solved", tuple(acts), tuple(to_command(problem, a) for a in acts), seconds)
    status = {S.UNSOLVABLE_PROVEN: "unsolvable", S.UNSOLVABLE_INCOMPLETELY: "unsolvable",
              S.TIMEOUT: "timeout"}.get(res.status, "error")
    return PlanResult(planner, status, (), (), seconds, str(res.status.name))


def solve_with_driver(problem: Problem, *, alias: str = "lama-first", timeout: float | None = 60.0) -> PlanResult:
    """Fast Downward through its own driver, without unified-planning's PDDL round trip.

    The same planner and configuration as ``solve(problem, "fast-downward")`` (the
    ``lama-first`` alias, the driver and binaries that ``up-fast-downward`` installs), for
    the data engine, where unified-planning's parsing and writing would double the cost of
    every plan.  The plan is read back into ground actions and commands as :func:`solve` does.
    """
    import importlib.resources
    import subprocess
    import sys

    dom, prob = strips_task(problem)
    t0 = time.perf_counter()
    driver = importlib.resources.files("up_fast_downward").joinpath("downward/fast-downward.py")
    with tempfile.TemporaryDirectory(prefix="gsr-sym-fd-") as scratch:
        d, p, plan = (os.path.join(scratch, n) for n in ("domain.pddl", "problem.pddl", "plan"))
        with open(d, "w", encoding="utf-8") as fh:
            fh.write(dom)
        with open(p, "w", encoding="utf-8") as fh:
            fh.write(prob)
        cmd = [sys.executable, str(driver), "--plan-file", plan, "--alias", alias, d, p]
        try:
            proc = subprocess.run(cmd, cwd=scratch, capture_output=True, text=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            return PlanResult("fast-downward", "timeout", (), (), time.perf_counter() - t0)
        seconds = time.perf_counter() - t0
        if proc.returncode != 0 or not os.path.exists(plan):
            # the driver's exit codes: 10-12 unsolvable, 23 search time out
            status = "unsolvable" if proc.returncode in (10, 11, 12) else "error"
            return PlanResult("fast-downward", status, (), (), seconds, f"driver exit code {proc.returncode}")
        with open(plan, encoding="utf-8") as fh:
            acts = [line.strip() for line in fh if line.startswith("(")]
    acts = [a for a in acts if not a[1:].startswith("reach-goal-")]
    return PlanResult("fast-downward", "solved", tuple(acts), tuple(to_command(problem, a) for a in acts), seconds)


__all__ = ["PLANNERS", "PlanResult", "PlanningError", "solve", "solve_with_driver", "strips_task", "to_command"]
