#!/usr/bin/env python
"""Speed of gsr-sym's verifier against unified-planning's plan validator and simulator
(and VAL's ``validate`` when it is on PATH).  ``make bench`` runs this script.

On a random 60-object scene (gsr_sym.random_scenes, fixed seed) with a 50-step
plan, mostly valid, it times:

* ours, in process: compile_graph, building the Verifier, and
  ``Verifier.verify`` (best of many runs, the Verifier built once, as UP's
  simulator and validator objects are);
* unified-planning, in process: ``sequential_plan_validator`` validating the
  plan's valid steps (a failed step changes nothing, so they are themselves an
  executable plan; VAL and UP stop at the first failure, we do not), and
  stepping its ``SequentialSimulator`` over every step UP can express
  (``is_applicable``, then ``apply`` when applicable);
* whole processes: ``gsr-sym verify plan.json`` and, if found, ``validate
  domain problem plan``.

Bars (a PASS/FAIL line each): UP validator / ours >= 50, UP simulator / ours
>= 20, median ``gsr-sym verify`` process <= 0.5 s.  Exit status 1 when a bar fails.
"""

from __future__ import annotations

import argparse
import json
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

from gsr_sym.compile import compile_graph
from gsr_sym.random_scenes import random_goal, random_plan, random_scene
from gsr_sym.verify import Verifier

BAR_VALIDATOR = 50.0
BAR_SIMULATOR = 20.0
BAR_CLI_S = 0.5


def median_time(fn: Callable[[], object], repeat: int) -> float:
    """Best wall time of ``fn()`` over ``repeat`` runs, in seconds (after one warm-up run).

    The minimum, as ``timeit`` recommends: on a shared 2-core machine the other runs
    measure the neighbours, not the code.  Both sides are timed the same way.
    """
    fn()
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def median_process(cmd: list[str], repeat: int, ok: tuple[int, ...] = (0, 1)) -> float:
    """Median wall time of running ``cmd`` as a whole process (no warm-up run)."""
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        proc = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        times.append(time.perf_counter() - t)
        if proc.returncode not in ok:
            raise SystemExit(f"{' '.join(cmd)} exited with {proc.returncode}: {proc.stderr.strip()}")
    return statistics.median(times)


def fmt(seconds: float) -> str:
    if seconds < 1e-3:
        return f"{seconds * 1e6:8.1f} µs"
    if seconds < 1:
        return f"{seconds * 1e3:8.2f} ms"
    return f"{seconds:8.3f} s "


def gsr_sym_command() -> list[str]:
    exe = Path(sys.executable).with_name("gsr-sym")
    if exe.is_file():
        return [str(exe)]
    found = shutil.which("gsr-sym")
    return [found] if found else [sys.executable, "-m", "gsr_sym"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seed", type=int, default=2024)
    ap.add_argument("--objects", type=int, default=60)
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--p-valid", type=float, default=0.9, help="share of steps drawn applicable")
    ap.add_argument("--repeat", type=int, default=200, help="runs of our verify (UP gets fewer)")
    ap.add_argument("--up-repeat", type=int, default=7, help="runs of each unified-planning measurement")
    ap.add_argument("--cli-repeat", type=int, default=10, help="runs of each whole process")
    args = ap.parse_args(argv)

    # -- the workload ---------------------------------------------------------------
    graph = random_scene(args.seed, args.objects)
    goal = random_goal(graph, args.seed)
    problem = compile_graph(graph, "gsr", goal=goal)
    plan = random_plan(problem, args.seed, args.steps, p_valid=args.p_valid)
    verifier = Verifier(problem)
    report = verifier.verify(plan)
    valid_cmds = [s.text for s in report.steps if s.valid]
    valid_actions = [s.action for s in report.steps if s.valid]
    print(f"scene: seed {args.seed}, {len(graph.nodes)} objects, {len(graph.edges)} edges; goal {goal}")
    print(f"plan: {len(plan)} steps, {len(valid_cmds)} valid, {len(plan) - len(valid_cmds)} invalid; "
          f"goal satisfied: {report.goal_satisfied}")

    rows: list[tuple[str, float, str]] = []
    t_compile = median_time(lambda: compile_graph(graph, "gsr", goal=goal), max(10, args.repeat // 4))
    t_build = median_time(lambda: Verifier(problem), args.repeat)
    t_verify = median_time(lambda: verifier.verify(plan), args.repeat)
    t_verify_valid = median_time(lambda: verifier.verify(valid_cmds), args.repeat)
    t_cold = median_time(lambda: Verifier(compile_graph(graph, "gsr", goal=goal)).verify(plan),
                         max(10, args.repeat // 4))
    rows += [("ours: compile_graph (60 objects + goal)", t_compile, ""),
             ("ours: Verifier(problem)", t_build, ""),
             (f"ours: verify, {len(plan)}-step plan", t_verify, "continue mode, every step checked"),
             (f"ours: verify, the {len(valid_cmds)} valid steps", t_verify_valid, "the UP validator's input"),
             ("ours: compile + Verifier + verify", t_cold, "from the scene graph")]

    # -- unified-planning -------------------------------------------------------------
    t = time.perf_counter()
    import unified_planning.shortcuts as ups
    from unified_planning.engines import ValidationResultStatus
    from unified_planning.exceptions import UPTypeError
    from unified_planning.io import PDDLReader
    from unified_planning.plans import ActionInstance, SequentialPlan

    ups.get_environment().credits_stream = None
    t_import = time.perf_counter() - t

    tmp = Path(tempfile.mkdtemp(prefix="gsr-bench-"))
    domain_path = problem.bundle.path
    problem_path = tmp / "problem.pddl"
    problem_path.write_text(problem.to_pddl(), encoding="utf-8")
    reader = PDDLReader()
    t_parse = median_time(lambda: reader.parse_problem(str(domain_path), str(problem_path)), 3)
    up_problem = reader.parse_problem(str(domain_path), str(problem_path))
    objects = {o.name: o for o in up_problem.all_objects}

    def instance(action: str | None) -> ActionInstance | None:
        if action is None or "?" in action:
            return None
        name, *a = action.strip("()").split()
        try:
            return ActionInstance(up_problem.action(name), [objects[x] for x in a])
        except UPTypeError:
            return None

    valid_plan = SequentialPlan([instance(a) for a in valid_actions])
    stepped = [ai for ai in (instance(s.action) for s in report.steps) if ai is not None]
    with ups.PlanValidator(name="sequential_plan_validator") as validator:
        result = validator.validate(up_problem, valid_plan)
        up_valid = result.status == ValidationResultStatus.VALID
        if up_valid != bool(report.goal_satisfied):
            print(f"warning: UP validator says {result.status.name}, ours goal_satisfied={report.goal_satisfied}")
        t_validate = median_time(lambda: validator.validate(up_problem, valid_plan), args.up_repeat)

    sim = ups.SequentialSimulator(up_problem, name="sequential_simulator")

    def step_simulator() -> bool:
        state = sim.get_initial_state()
        for ai in stepped:
            if sim.is_applicable(state, ai):
                state = sim.apply(state, ai)
        return sim.is_goal(state)

    assert step_simulator() == bool(report.goal_satisfied), "UP simulator and ours disagree on the goal"
    t_simulate = median_time(step_simulator, args.up_repeat)
    t_sim_build = median_time(lambda: ups.SequentialSimulator(up_problem, name="sequential_simulator"),
                              args.up_repeat)
    rows += [("UP: import unified_planning", t_import, "once"),
             ("UP: PDDLReader domain + problem", t_parse, ""),
             (f"UP: sequential_plan_validator, {len(valid_cmds)} steps", t_validate, result.status.name),
             (f"UP: SequentialSimulator, {len(stepped)} steps", t_simulate,
              f"{len(plan) - len(stepped)} steps UP cannot express skipped"),
             ("UP: SequentialSimulator(problem)", t_sim_build, "construction")]

    # -- whole processes ----------------------------------------------------------------
    graph.save(tmp / "scene.json")
    (tmp / "plan.json").write_text(json.dumps({"name": "bench", "scene": "scene.json", "goal": goal,
                                               "plan": plan}), encoding="utf-8")
    t_cli = median_process([*gsr_sym_command(), "verify", "-q", str(tmp / "plan.json")], args.cli_repeat)
    rows.append(("process: gsr-sym verify plan.json", t_cli, f"median of {args.cli_repeat}"))
    val = shutil.which("validate") or shutil.which("Validate")
    if val:
        (tmp / "plan.soln").write_text("\n".join(valid_actions) + "\n", encoding="utf-8")
        t_val = median_process([val, str(domain_path), str(problem_path), str(tmp / "plan.soln")], args.cli_repeat,
                               ok=tuple(range(256)))
        rows.append((f"process: VAL validate ({Path(val).name})", t_val, f"median of {args.cli_repeat}"))
    else:
        t_val = None
    shutil.rmtree(tmp, ignore_errors=True)

    # -- report -------------------------------------------------------------------------
    print()
    print(f"{'measurement':<48} {'time':>11}  note (in-process: best of N runs; processes: median)")
    print("-" * 100)
    for name, secs, note in rows:
        print(f"{name:<48} {fmt(secs):>11}  {note}")
    print("-" * 100)
    r_val = t_validate / t_verify_valid
    r_sim = t_simulate / t_verify
    ratios = [(f"UP validator / ours (the same {len(valid_cmds)} steps)", f"{r_val:.1f}x"),
              (f"UP simulator ({len(stepped)} steps) / ours ({len(plan)} steps)", f"{r_sim:.1f}x"),
              ("UP validator / ours incl. compile + Verifier", f"{t_validate / t_cold:.1f}x")]
    if t_val is not None:
        ratios.append(("VAL process / gsr-sym process", f"{t_val / t_cli:.2f}x"))
    for name, value in ratios:
        print(f"{name:<48} {value:>11}")
    if t_val is None:
        print("VAL: no 'validate' (or 'Validate') binary on PATH; not timed")
    print()
    bars = [(f"UP validator / ours >= {BAR_VALIDATOR:g}x", r_val >= BAR_VALIDATOR, f"{r_val:.1f}x"),
            (f"UP simulator / ours >= {BAR_SIMULATOR:g}x", r_sim >= BAR_SIMULATOR, f"{r_sim:.1f}x"),
            (f"gsr-sym verify process median <= {BAR_CLI_S:g} s", t_cli <= BAR_CLI_S, f"{t_cli:.3f} s")]
    for name, ok, value in bars:
        print(f"{'PASS' if ok else 'FAIL'}  {name}  ({value})")
    return 0 if all(ok for _, ok, _ in bars) else 1


if __name__ == "__main__":
    sys.exit(main())
