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
from collections.abc import Mapping
from dataclasses import dataclass
from itertools import product

from gsr_sym.compile import Problem
from gsr_sym.errors import GsrError
from gsr_sym.pddl.domain import Atom, Predicate, Schema
from gsr_sym.pddl.format import domain_to_pddl
from gsr_sym.pddl.formula import All, Any_, Const, Ground, Lit, is_conjunctive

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
#: Fast Downward configurations for a goal its translator compiles (:func:`native_task`).
#: A disjunctive goal becomes an axiom, which ``lmcut`` refuses: the optimal planner then
#: runs A* with the blind heuristic (still optimal, slower); a conjunction of literals keeps lmcut.
_NATIVE_SEARCH = {"fast-downward": ("--alias", "lama-first"),
                  "fast-downward-opt": ("--search", "astar(lmcut())")}
_NATIVE_SEARCH_AXIOMS = {"fast-downward": ("--alias", "lama-first"),
                         "fast-downward-opt": ("--search", "astar(blind())")}


class PlanningError(GsrError):
    """No planner of that name, or a goal that cannot be made STRIPS."""


class OutOfMemory(PlanningError):
    """The planning child (reading, grounding, a planner process) passed its memory cap."""


#: The cap on the address space of each process of a planning child (``resource.RLIMIT_AS``), in MB
#: beyond what the child maps when it starts (its parent's libraries and data; unified-planning once
#: imported): ``GSR_SYM_PLAN_MEMORY`` or a command's ``--max-memory MB`` changes it.
DEFAULT_MEMORY_MB = 4096
#: The least and the most a cap may be (MB): below 256 MB Python and the planner cannot start.
MEMORY_RANGE_MB = (256, 1 << 24)


def memory_limit(mb: int | None = None) -> int:
    """The memory cap in force, in MB: ``mb`` when given, else ``GSR_SYM_PLAN_MEMORY`` when set, else
    :data:`DEFAULT_MEMORY_MB`.

    Raises:
        PlanningError: ``GSR_SYM_PLAN_MEMORY`` (or ``mb``) is not a whole number of megabytes in
            :data:`MEMORY_RANGE_MB`.
    """
    lo, hi = MEMORY_RANGE_MB
    if mb is None:
        env = os.environ.get("GSR_SYM_PLAN_MEMORY")
        if env is None or not env.strip():
            return DEFAULT_MEMORY_MB
        from gsr_sym.errors import shown

        text = env.strip()
        if not (text.isascii() and text.isdigit()) or len(text) > 9 or not lo <= int(text) <= hi:
            raise PlanningError(f"expected a whole number of megabytes from {lo} to {hi}, got {shown(repr(env), 80)}",
                                where="GSR_SYM_PLAN_MEMORY")
        return int(text)
    if isinstance(mb, bool) or not isinstance(mb, int) or not lo <= mb <= hi:
        raise PlanningError(f"the memory cap is a whole number of megabytes from {lo} to {hi}, got {mb!r}")
    return mb


def memory_words(mb: int, who: str = "the planner") -> str:
    """What a planner that ran out of memory says: the cap, and how to raise it."""
    return (f"{who} ran out of memory (the cap is {mb} MB a process beyond what the planning process started "
            "with; raise it with --max-memory MB or GSR_SYM_PLAN_MEMORY)")


@dataclass(frozen=True, slots=True)
class PlanResult:
    """A planner's answer: ``status`` is ``solved``, ``unsolvable`` or ``error``/``timeout``.

    ``goal_route`` says how the goal reached the planner: ``strips`` (as it is, or compiled
    to ``reach-goal-k`` actions) or ``native`` (Fast Downward's translator read it).
    """

    planner: str
    status: str
    actions: tuple[str, ...]  # ground PDDL actions, e.g. "(pick red_cube_1 table_obj)"
    commands: tuple[str, ...]  # the same plan in the action language, e.g. "pick red_cube_1"
    seconds: float
    message: str = ""
    goal_route: str = "strips"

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


def _positive(lit: Lit, names: Mapping[str, str]) -> Atom:
    """``lit`` as a positive atom (a negated state as its complement); an error names the scene's
    ids (``floor``), never the PDDL names the compiler gave them (``floor_obj``)."""
    if lit.positive:
        return lit.atom
    comp = COMPLEMENT.get(lit.atom[0])
    if comp is None:
        words = " ".join([lit.atom[0], *(names.get(a, a) for a in lit.atom[1:])])
        raise PlanningError(f"the goal needs (not ({words})), which has no complementary fluent; "
                            "STRIPS planners cannot read it")
    return (comp, *lit.atom[1:])


#: the static fact without which a thing never has the state (a negated state it lacks holds always)
_ENABLER = {"opened": "openable", "closed": "openable", "turned-on": "switchable", "turned-off": "switchable"}


def _always(problem: Problem, lit: Lit) -> bool:
    """``(not (opened x))`` of an x that cannot open holds whatever happens (as verify says): no
    complementary fluent is needed for it."""
    need = _ENABLER.get(lit.atom[0])
    return (not lit.positive and need is not None and (need, *lit.atom[1:]) not in problem.static
            and lit.atom not in problem.init)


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
        pre = frozenset(_positive(lit, problem.names) for lit in lits if not _always(problem, lit))
        if pre in seen:
            continue
        seen.add(pre)
        schemas.append(Schema(f"reach-goal-{len(schemas)}", (), tuple(sorted(pre)), ((_GOAL_PRED,),), ()))
    dom = domain_to_pddl(domain, extra_predicates=[Predicate(_GOAL_PRED, ())], extra_schemas=schemas,
                         extra_constants=problem.objects)
    text = problem.to_pddl(objects=False)
    head, _, _ = text.rpartition("(:goal ")
    return dom, f"{head}(:goal (and ({_GOAL_PRED}))))\n"


def native_task(problem: Problem) -> tuple[str, str]:
    """(domain text, problem text) with the ground goal as the compiler left it, ``or``/``not`` included.

    For Fast Downward, whose translator compiles such goals itself.  Static atoms,
    quantifiers and ``imply`` are already gone (the goal is ground), so the goal is a
    formula over fluent atoms.  A goal with an ``or`` is written as derived predicates,
    one per ``and``/``or`` node (``(:derived (goal-k) (or ...))``), and the goal is
    ``(goal-0)``: the translator would otherwise put the whole goal in disjunctive
    normal form, exponential in the number of ``or`` nodes, where this is linear.

    Raises:
        PlanningError: the problem has no goal, or its goal grounds to false.
    """
    if problem.goal is None:
        raise PlanningError("the problem has no goal")
    if problem.goal == Const(False):
        raise PlanningError("the goal is unsatisfiable (it grounds to false)")
    dom = domain_to_pddl(problem.domain)
    reqs = [":negative-preconditions", ":disjunctive-preconditions"]
    text = problem.to_pddl()
    if _has_or(problem.goal):
        reqs.append(":derived-predicates")
        derived: list[str] = []
        top = _derive(problem.goal, derived)
        # the axioms name the problem's objects, so they become the domain's constants
        dom = domain_to_pddl(problem.domain, extra_predicates=[Predicate(f"{_GOAL_PRED}-{k}", ())
                                                               for k in range(len(derived))],
                             extra_constants=problem.objects)
        head, _, _ = dom.rstrip().rpartition(")")
        dom = head + "".join(derived) + ")\n"
        text = problem.to_pddl(objects=False)
        goal_at = text.rindex("(:goal ")
        text = text[:goal_at] + f"(:goal {top}))\n"
    for req in reqs:
        dom = dom.replace("(:requirements", f"(:requirements {req}", 1)
    return dom, text


def _derive(g: Ground, out: list[str]) -> str:
    """``g`` as a condition: a literal as it is, an and/or node as a derived atom (appended to ``out``)."""
    if isinstance(g, Lit):
        a = f"({' '.join(g.atom)})"
        return a if g.positive else f"(not {a})"
    if isinstance(g, Const):
        return "(and)" if g.value else "(or)"
    k = len(out)
    out.append("")
    body = " ".join(_derive(c, out) for c in g.children)  # type: ignore[union-attr]
    op = "or" if isinstance(g, Any_) else "and"
    out[k] = f"\n  (:derived ({_GOAL_PRED}-{k}) ({op} {body}))"
    return f"({_GOAL_PRED}-{k})"


def _has_or(g: Ground) -> bool:
    if isinstance(g, Any_):
        return True
    return isinstance(g, All) and any(_has_or(c) for c in g.children)


def _task_for(problem: Problem, planner: str) -> tuple[str, str, bool]:
    """(domain, problem, native): the STRIPS compilation, or for Fast Downward the native goal."""
    try:
        return (*strips_task(problem), False)
    except PlanningError as exc:
        if problem.goal is None or not planner.startswith("fast-downward"):
            if planner.startswith("pyperplan"):
                raise PlanningError(f"{exc}; pyperplan reads only STRIPS goals: "
                                    "plan with fast-downward, whose translator reads this goal") from None
            raise
        return (*native_task(problem), True)


def to_command(problem: Problem, action: str) -> str:
    """A ground PDDL action as an action-language command (``(open d2 d1)`` -> ``open d2``)."""
    name, *args = action.strip("()").split()
    ids = [problem.names.get(a, a) for a in args]
    if name in ("pick", "pick-out", "pick-counted", "pick-last", "pick-beside", "pick-beside-counted",
                "pick-out-counted"):
        return f"pick {ids[0]}"
    if name in ("place-on-surface", "place-on-surface-counted", "place-on", "place-on-box", "place-on-counted"):
        return f"place on {ids[1]}"
    if name in ("place-inside", "place-inside-counted"):
        return f"place inside {ids[1]}"
    if name in ("open", "close"):
        return f"{name} {ids[0]}"
    if name in ("turn-on", "turn-off"):
        return f"{name.replace('-', ' ')} {ids[0]}"
    if name in ("place-next-to", "place-next-to-counted") and "place_next_to" in _verb_text():  # once the action language reads it
        return f"place next to {ids[1]}"
    if name in ("fold", "unfold", "detach"):
        return f"{name} {ids[0]}"
    if name in ("attach", "drape", "overlay"):
        return f"{name} {ids[0]} {dict(attach='to', drape='over', overlay='on')[name]} {ids[1]}"
    if name.startswith(("cook-filled-", "cook-contents-")):  # what the container holds, named
        return f"cook {ids[2]} in {ids[0]}"
    if name.startswith(("cook-", "freeze-")):  # household: every schema of cook X (freeze X) has X first
        return f"{name.split('-')[0]} {ids[0]}"
    if name in ("clean", "clean-soaked"):  # household substance skills: the substance named, as planned
        return f"clean {ids[2]} off {ids[0]}"
    written = _SUBSTANCE_COMMANDS.get(name)
    if written is not None:
        return written.format(s=ids[2], x=ids[1])
    return action  # the verifier reads a ground PDDL action as it is


#: the household substance schemas other than clean, as commands ((held, X, substance) parameters)
_SUBSTANCE_COMMANDS = {"soak": "soak {s} in {x}", "soak-switched": "soak {s} in {x}", "soak-in": "soak {s} in {x}",
                       "fill": "fill {s} from {x}", "fill-switched": "fill {s} from {x}", "pour": "pour {s} into {x}",
                       "pour-full": "pour {s} into {x}",
                       "apply": "apply {s} to {x}", "apply-poured": "apply {s} to {x}"}


def _verb_text() -> dict[str, str]:
    from gsr_sym.actions import VERB_TEXT

    return VERB_TEXT


def _environment():
    from unified_planning.shortcuts import get_environment

    env = get_environment()
    env.credits_stream = None
    return env


def warm() -> None:
    """Import unified-planning and its planners here, once: a :func:`run_within` child forked
    afterwards inherits them instead of spending seconds of its deadline importing them
    (``baselines`` warms each worker once for its many jobs)."""
    _environment()
    from unified_planning.engines import PlanGenerationResultStatus  # noqa: F401
    from unified_planning.io import PDDLReader  # noqa: F401
    from unified_planning.shortcuts import OneshotPlanner  # noqa: F401

    import importlib

    for engine in ("up_fast_downward", "up_pyperplan"):
        try:
            importlib.import_module(engine)
        except ImportError:  # the planner is missing: solve says so
            pass


def solve(problem: Problem, planner: str = "fast-downward", *, timeout: float | None = 60.0) -> PlanResult:
    """Plan for ``problem`` with a classical planner (through unified-planning).

    A goal that cannot be made STRIPS goes to Fast Downward's driver with the goal as it
    is (:func:`native_task`); ``goal_route`` of the result is then ``native``.

    Raises:
        PlanningError: unknown planner name, a goal that grounds to false, or (pyperplan)
            a goal that cannot be made STRIPS.
    """
    engine = PLANNERS.get(planner)
    if engine is None:
        from gsr_sym._suggest import did_you_mean

        raise PlanningError(f"unknown planner '{planner}'{did_you_mean(planner, PLANNERS)}; "
                            f"known: {', '.join(PLANNERS)}")
    dom, prob, native = _task_for(problem, engine)
    if native:
        table = _NATIVE_SEARCH_AXIOMS if _has_or(problem.goal) else _NATIVE_SEARCH  # type: ignore[arg-type]
        return _drive(problem, dom, prob, table[engine], timeout, planner, native=True)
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
              S.TIMEOUT: "timeout", S.MEMOUT: "memory"}.get(res.status, "error")
    return PlanResult(planner, status, (), (), seconds, str(res.status.name))


def solve_within(problem: Problem, planner: str = "fast-downward", *, timeout: float = 60.0,
                 memory: int | None = None) -> PlanResult:
    """:func:`solve` with ``timeout`` bounding the whole call, unified-planning's grounding
    included, and ``memory`` (MB, :func:`memory_limit`) capping each of its processes
    (:func:`run_within`: a child process stopped at the deadline); a ``timeout`` or ``memory``
    result when one is passed."""
    t0 = time.monotonic()
    try:
        answer = run_within(lambda: solve(problem, planner, timeout=timeout), timeout, memory=memory, setup=warm)
    except OutOfMemory as exc:
        return PlanResult(planner, "memory", (), (), time.monotonic() - t0, exc.message)
    if answer is None:
        return PlanResult(planner, "timeout", (), (), time.monotonic() - t0,
                          f"no answer within {timeout:g} s (grounding and search)")
    if answer.status == "memory":
        return PlanResult(planner, "memory", (), (), answer.seconds, memory_words(memory_limit(memory)),
                          answer.goal_route)
    return answer


def solve_with_driver(problem: Problem, *, alias: str = "lama-first", timeout: float | None = 60.0) -> PlanResult:
    """Fast Downward through its own driver, without unified-planning's PDDL round trip.

    The same planner and configuration as ``solve(problem, "fast-downward")`` (the
    ``lama-first`` alias, the driver and binaries that ``up-fast-downward`` installs), for
    the data engine, where unified-planning's parsing and writing would double the cost of
    every plan.  The plan is read back into ground actions and commands as :func:`solve` does.
    A goal that cannot be made STRIPS is given to the translator as it is (:func:`native_task`).
    """
    dom, prob, native = _task_for(problem, "fast-downward")
    args: tuple[str, ...] = ("--alias", alias)
    if native and alias.startswith("seq-opt") and _has_or(problem.goal):  # type: ignore[arg-type]
        args = _NATIVE_SEARCH_AXIOMS["fast-downward-opt"]
    return _drive(problem, dom, prob, args, timeout, "fast-downward", native=native)


def _drive(problem: Problem, dom: str, prob: str, args: tuple[str, ...], timeout: float | None, planner: str,
           *, native: bool) -> PlanResult:
    import importlib.resources
    import subprocess
    import sys

    route = "native" if native else "strips"
    t0 = time.perf_counter()
    driver = importlib.resources.files("up_fast_downward").joinpath("downward/fast-downward.py")
    with tempfile.TemporaryDirectory(prefix="gsr-sym-fd-") as scratch:
        d, p, plan = (os.path.join(scratch, n) for n in ("domain.pddl", "problem.pddl", "plan"))
        with open(d, "w", encoding="utf-8") as fh:
            fh.write(dom)
        with open(p, "w", encoding="utf-8") as fh:
            fh.write(prob)
        cmd = [sys.executable, str(driver), "--plan-file", plan]
        if args[0] == "--search":
            cmd += [d, p, *args]
        else:
            cmd += [*args, d, p]
        try:
            proc = _run_group(cmd, scratch, timeout)
        except subprocess.TimeoutExpired:
            return PlanResult(planner, "timeout", (), (), time.perf_counter() - t0, goal_route=route)
        seconds = time.perf_counter() - t0
        if proc.returncode != 0 or not os.path.exists(plan):
            # the driver's exit codes: 10-12 unsolvable, 20/22/24 out of memory, 21/23 out of time
            status = ("unsolvable" if proc.returncode in (10, 11, 12) else "memory" if proc.returncode in (20, 22, 24)
                      else "timeout" if proc.returncode in (21, 23) else "error")
            why = _DRIVER_WORDS.get(proc.returncode, "Fast Downward stopped without a plan")
            if status == "error":
                tail = [ln for ln in (proc.stderr + proc.stdout).splitlines() if ln.strip()][-1:]
                why += f": {tail[0][:200]}" if tail else ""
            return PlanResult(planner, status, (), (), seconds, why,
                              goal_route=route)
        with open(plan, encoding="utf-8") as fh:
            acts = [line.strip() for line in fh if line.startswith("(")]
    acts = [a for a in acts if not a[1:].startswith("reach-goal-")]
    return PlanResult(planner, "solved", tuple(acts), tuple(to_command(problem, a) for a in acts), seconds,
                      goal_route=route)


#: Fast Downward's exit codes, said in words (never a raw code)
_DRIVER_WORDS = {10: "the translator proved the goal unreachable", 11: "the search proved the goal unreachable",
                 12: "the search stopped without a plan (incomplete search)", 20: "Fast Downward ran out of memory",
                 21: "Fast Downward ran out of time", 22: "the search ran out of memory",
                 23: "the search ran out of time", 24: "the search ran out of time and memory"}


def _run_group(cmd: list[str], cwd: str, timeout: float | None):
    """``subprocess.run`` in a session of its own: on a time-out the whole group is killed, since the
    driver's search process (``downward``) would otherwise outlive the driver and keep a core busy."""
    import signal
    import subprocess

    proc = subprocess.Popen(cmd, cwd=cwd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=not _IN_BOUNDED_CHILD)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        proc.communicate()
        raise
    except BaseException:  # interrupted: take the search down with it
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        raise
    return subprocess.CompletedProcess(cmd, proc.returncode, out, err)


def _memory_failure(exc: BaseException) -> bool:
    """Whether ``exc`` is what running into the memory cap looks like when it is not a
    :class:`MemoryError`: a library that cannot be mapped, a process or thread that cannot start."""
    import errno

    if isinstance(exc, MemoryError):
        return True
    if isinstance(exc, OSError) and exc.errno in (errno.ENOMEM, errno.EAGAIN):
        return True
    text = str(exc).lower()
    return isinstance(exc, (ImportError, OSError, RuntimeError)) and any(
        w in text for w in ("failed to map segment", "cannot allocate memory", "can't start new thread",
                            "out of memory"))


def _mapped_bytes() -> int:
    """This process's address space now (``VmSize``); 0 where /proc does not say."""
    try:
        with open("/proc/self/status", "rb") as fh:
            for line in fh:
                if line.startswith(b"VmSize:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return 0


def _cap_memory(mb: int) -> None:
    """Cap this process's address space (``RLIMIT_AS``) at what it maps now plus ``mb`` MB, never
    above a cap already in force; the processes it starts inherit the cap.  Relative to what is
    mapped: a parent that holds torch (gigabytes of address space reserved) leaves its child the
    same room as a bare ``gsr-sym plan`` does."""
    import resource

    want = _mapped_bytes() + (mb << 20)
    try:
        soft, hard = resource.getrlimit(resource.RLIMIT_AS)
        if soft != resource.RLIM_INFINITY and soft < want:
            return
        if hard != resource.RLIM_INFINITY:
            want = min(want, hard)
        resource.setrlimit(resource.RLIMIT_AS, (want, hard))
    except (ValueError, OSError):  # no such limit here: the deadline still holds
        pass


#: True in the child of :func:`run_within`: the planner's processes stay in its process group, so
#: that stopping the group at the deadline stops them all.
_IN_BOUNDED_CHILD = False


def run_within(work, seconds: float, *, memory: int | None = None, setup=None):
    """``work()`` in a forked child process that is stopped (with every process it started) when
    ``seconds`` have passed, wherever it is: reading the problem, unified-planning's grounding,
    Fast Downward's translator or its search.  Each process of the child may map at most
    ``memory`` MB beyond what the child maps once ``setup`` has run (``RLIMIT_AS``; default
    :func:`memory_limit`: 4096 MB, or ``GSR_SYM_PLAN_MEMORY``).

    ``setup()``, when given, runs in the child before the cap (within the deadline): what it
    imports (:func:`warm`: unified-planning) is mapped before the cap is in force, so that no
    library has to be mapped under it.

    Returns ``work()``'s value (it must pickle), or ``None`` at the deadline.  A
    :class:`~gsr_sym.errors.GsrError` raised by ``work`` is raised here again; running out of
    memory in the child is :class:`OutOfMemory` (naming the cap); any other exception becomes a
    :class:`RuntimeError` naming it (a bug, not bad input).
    """
    import shutil

    cap = memory_limit(memory)
    deadline = time.monotonic() + seconds
    # the child's temporary files (Fast Downward's scratch folders, unified-planning's) go in a folder
    # of the parent's, removed here whatever becomes of the child: a child stopped at the deadline
    # leaves nothing behind
    scratch = tempfile.mkdtemp(prefix="gsr-sym-child-")
    try:
        return _run_child(work, deadline, cap, scratch, setup)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def _run_child(work, deadline: float, cap: int, scratch: str, setup):
    import pickle
    import select
    import signal

    r, w = os.pipe()
    pid = os.fork()
    if pid == 0:  # the child: never returns
        code = 0
        try:
            os.close(r)
            try:
                os.setpgid(0, 0)
            except OSError:
                pass
            global _IN_BOUNDED_CHILD
            _IN_BOUNDED_CHILD = True
            os.environ["TMPDIR"] = scratch  # the planner processes it starts inherit it
            tempfile.tempdir = scratch
            out_of_memory = False
            try:
                if setup is not None:
                    setup()
                _cap_memory(cap)
                payload: tuple = ("ok", work())
            except MemoryError:
                out_of_memory = True  # said after the except block, once its frames (and their data) are freed
            except GsrError as exc:
                payload = ("gsr", type(exc), exc.message, exc.where)
            except BaseException as exc:  # noqa: BLE001 - reported to the parent as a bug
                out_of_memory = _memory_failure(exc)
                payload = ("bug", f"{type(exc).__name__}: {exc}")
            if out_of_memory:
                payload = ("memory",)
            try:
                data = pickle.dumps(payload)
            except MemoryError:
                data = pickle.dumps(("memory",))
            except Exception as exc:  # noqa: BLE001
                data = pickle.dumps(("bug", f"unpicklable result: {exc}"))
            with os.fdopen(w, "wb") as fh:
                fh.write(data)
        except BaseException:  # noqa: BLE001
            code = 1
        finally:
            os._exit(code)
    os.close(w)
    try:
        os.setpgid(pid, pid)  # also here: the group exists whichever of the two runs first
    except OSError:
        pass

    ended: list[int] = []  # the child's wait status, once reaped

    def stop() -> None:
        for kill in (lambda: os.killpg(pid, signal.SIGKILL), lambda: os.kill(pid, signal.SIGKILL)):
            try:
                kill()
            except (ProcessLookupError, PermissionError, OSError):
                pass
        try:
            ended.append(os.waitpid(pid, 0)[1])
        except ChildProcessError:
            pass

    chunks: list[bytes] = []
    try:
        with os.fdopen(r, "rb", buffering=0) as fh:
            while True:
                left = deadline - time.monotonic()
                if left <= 0:
                    stop()
                    return None
                ready, _, _ = select.select([fh], [], [], left)
                if ready:
                    b = fh.read(1 << 16)
                    if not b:
                        break
                    chunks.append(b)
    except BaseException:  # interrupted: take the child and its planner down with it
        stop()
        raise
    # it has written everything (or died): reap it, and anything it left running
    for _ in range(100):  # its exit follows the end of its answer at once (how it ended, if it wrote none)
        try:
            done, status = os.waitpid(pid, os.WNOHANG)
        except ChildProcessError:
            break
        if done:
            ended.append(status)
            break
        time.sleep(0.01)
    stop()
    if not chunks:
        how = ""
        if ended and os.WIFSIGNALED(ended[0]):
            how = f" (ended by {signal.Signals(os.WTERMSIG(ended[0])).name})"
        raise OutOfMemory(f"the planning process ended without an answer{how}; {memory_words(cap, 'most likely it')}")
    try:
        payload = pickle.loads(b"".join(chunks))
    except MemoryError:
        raise OutOfMemory(memory_words(cap)) from None
    if payload[0] == "ok":
        return payload[1]
    if payload[0] == "memory":
        raise OutOfMemory(memory_words(cap))
    if payload[0] == "gsr":
        raise payload[1](payload[2], where=payload[3])
    raise RuntimeError(payload[1])


__all__ = ["DEFAULT_MEMORY_MB", "PLANNERS", "OutOfMemory", "PlanResult", "PlanningError", "memory_limit", "native_task",
           "run_within", "solve", "solve_with_driver", "solve_within", "strips_task", "to_command"]
