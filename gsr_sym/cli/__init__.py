"""The ``gsr-sym`` command line.  ``main(argv) -> int`` is separate from the parser,
and one function maps library errors to a single ``error: …`` line.

Exit codes: 0 success; 1 a documented "no": the plan is invalid or misses the goal
(``verify``), the scene graph is not clean (``check``), no plan was found within the
deadline and the memory cap (``plan``), a sample fails its re-check (``datagen --check``);
2 bad input (the message names the field, node, edge or line); 3 an internal error;
130 interrupted.  docs/untrusted-input.md lists each command's boundary.

Heavy libraries (unified-planning, torch, pybullet) are imported only inside
the commands that need them, so ``gsr-sym verify`` starts fast.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence

from gsr_sym.cli._args import megabytes as _megabytes
from gsr_sym.cli._args import seconds as _seconds
from gsr_sym.errors import GsrError

EXIT_OK, EXIT_FAIL, EXIT_INPUT, EXIT_INTERNAL, EXIT_INTERRUPT = 0, 1, 2, 3, 130


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


class Parser(argparse.ArgumentParser):
    """argparse with one escaped ``error:`` line for a bad command line (exit 2), not the usage text."""

    def error(self, message: str):  # type: ignore[override]
        self.exit(EXIT_INPUT, f"error: {_safe(self.prog, width=80)}: {_safe(message, lines=1, width=400)} "
                              f"(see {_safe(self.prog, width=80)} --help)\n")


def _parser() -> argparse.ArgumentParser:
    p = Parser(prog="gsr-sym", description="Symbolic verification of scene-graph plans.")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    v = sub.add_parser("verify", help="check plan.json files step by step (or a JSON Lines stream of plans)")
    v.add_argument("plan", nargs="*", help="plan.json files (see docs/plan-file.md)")
    v.add_argument("--jsonl", metavar="FILE", help="verify one plan object per line of FILE ('-': standard input); "
                   "prints one JSON report per line as each is done")
    v.add_argument("--json", action="store_true", help="print the machine-readable report (one line each "
                   "when several files are given)")
    v.add_argument("--mode", choices=("continue", "stop"), help="override the file's mode")
    v.add_argument("--max-steps", type=_positive, default=100_000, help="refuse longer plans (default 100000)")
    v.add_argument("--max-bytes", type=_positive, help="refuse larger files or lines (default 64 MB, or "
                   "GSR_SYM_MAX_BYTES)")
    v.add_argument("-q", "--quiet", action="store_true", help="print only the result line")

    c = sub.add_parser("compile", help="print the PDDL problem of a scene graph")
    c.add_argument("scene", help="a scene-graph JSON file")
    c.add_argument("--goal", help="a PDDL goal formula over the graph's ids")
    c.add_argument("--goal-file", metavar="FILE", help="read the goal formula from FILE (for long goals)")
    c.add_argument("--instruction", help="the goal in words (a comment in the output)")
    c.add_argument("--domain", default="gsr", help="a name in domains/ or a path (default gsr)")
    c.add_argument("--name", default="task", help="the problem's name")
    c.add_argument("-o", "--out", help="write to this file instead of standard output")

    r = sub.add_parser("render", help="print the prompt text of a scene graph")
    r.add_argument("scene")
    r.add_argument("--seed", type=int, help="shuffle node and edge order with this seed")

    k = sub.add_parser("check", help="validate a scene graph and report what cleaning changes")
    k.add_argument("scene")
    k.add_argument("--domain", default="gsr", help="also compile it against this domain (default gsr)")

    pl = sub.add_parser("plan", help="plan with a classical planner; prints a plan.json that verify accepts")
    pl.add_argument("scene", help="a scene-graph JSON file")
    pl.add_argument("--goal", help="a PDDL goal formula over the graph's ids (or --goal-file)")
    pl.add_argument("--goal-file", metavar="FILE", help="read the goal formula from FILE (for long goals)")
    pl.add_argument("--instruction", help="the goal in words")
    pl.add_argument("--planner", default="fast-downward",
                    help="fast-downward (default), fast-downward-opt, pyperplan or pyperplan-opt")
    pl.add_argument("--domain", default=None,
                    help="a name in domains/ or a path (default: inferred from the scene's categories, gsr first)")
    pl.add_argument("--timeout", type=_seconds, default=60.0,
                    help="seconds for the whole call: reading, grounding and search, any planner (default 60)")
    pl.add_argument("--max-memory", type=_megabytes, metavar="MB",
                    help="cap each planning process's memory at MB megabytes (default 4096, or GSR_SYM_PLAN_MEMORY)")
    pl.add_argument("--commands", action="store_true", help="print only the commands, one per line")
    pl.add_argument("-o", "--out", help="write the plan.json here")

    b = sub.add_parser("bench", help="run a policy on GSR-Bench and write a results folder")
    b.add_argument("--policy", default="planner:fast-downward",
                   help="planner:<engine>, random, replay:<file>, hf:<dir>, smollm2 or openai:<base_url>#<model>, "
                   "with ?mode=free|grammar|rank|feedback (default planner:fast-downward)")
    b.add_argument("--suite", default="all", help="sod, sas, gcg, all (default), libero (with --tasks) or behavior "
                   "(BEHAVIOR-1K's activities of the bddl package, or --tasks DIR)")
    b.add_argument("--tasks", metavar="DIR", help="with --suite libero: a folder of BDDL files (docs/import.md)")
    b.add_argument("--level", default="all", help="a level of the suite(s) or all (default)")
    b.add_argument("--task", action="append", help="only this task id (repeatable)")
    b.add_argument("--seeds", type=_positive, default=20, help="the first N frozen seeds of each cell (default 20)")
    b.add_argument("--trials", type=_positive, default=1)
    b.add_argument("--noise", default="0", help="observation noise rate(s), comma-separated, e.g. 0,0.05,0.1")
    b.add_argument("--workers", type=_positive, help="worker processes (default: the CPU count)")
    b.add_argument("--seed", type=int, default=0, help="base seed: trial k resets with seed+k")
    b.add_argument("--max-steps", type=_positive, help="override the step budget")
    b.add_argument("--out", default="results/bench", help="results folder (default results/bench)")
    b.add_argument("--no-resume", action="store_true", help="start over instead of resuming")
    b.add_argument("--physics", action="store_true", help="execute each step in pybullet (needs the sim extra)")

    bl = sub.add_parser("baselines", help="run the classical planners on every frozen task")
    bl.add_argument("--planners", default="fast-downward,fast-downward-opt,pyperplan")
    bl.add_argument("--suite", default="all")
    bl.add_argument("--level", default="all")
    bl.add_argument("--workers", type=_positive, default=2)
    bl.add_argument("--timeout", type=_seconds, default=30.0,
                    help="seconds per task and planner, reading and grounding included (default 30)")
    bl.add_argument("--max-memory", type=_megabytes, metavar="MB",
                    help="cap each planning process's memory at MB megabytes (default 4096, or GSR_SYM_PLAN_MEMORY)")
    bl.add_argument("--out", default="results/baselines.json")

    g = sub.add_parser("generate", help="print a GSR-Bench task's scene graph, or regenerate the frozen benchmark")
    g.add_argument("--cell", help="e.g. sod-easy")
    g.add_argument("--seed", type=int, default=0)
    g.add_argument("--freeze", metavar="DIR", help="write all 180 tasks (scenes, PDDL, index) under DIR")

    dg = sub.add_parser("datagen", help="generate (or --check) a verifier-labelled training set (sharded JSONL)")
    dg.add_argument("--samples", type=_positive, help="how many samples the set has (default 20000)")
    dg.add_argument("--out", help="the output folder (resumes a run that was interrupted)")
    dg.add_argument("--workers", type=_positive, default=1, help="processes (default 1)")
    dg.add_argument("--seed", type=int, default=0, help="the dataset seed (default 0)")
    dg.add_argument("--shard", help="i/n: make only the shards whose index is i modulo n")
    dg.add_argument("--no-intermediate", action="store_true", help="no plans from intermediate states")
    dg.add_argument("--per-scene", type=_positive, help="samples drawn from each scene (default 1200)")
    dg.add_argument("--kinds", help="only these sample kinds, comma-separated (e.g. planning)")
    dg.add_argument("--variants", type=int, help="augmented copies of each sample (default 0: all of the paper's factors)")
    dg.add_argument("--prompt", help="planning samples in a policy template's form (compact, grounded)")
    dg.add_argument("--cells", help="scenes of these GSR-Bench cells only, comma-separated (e.g. sod-easy,sas-simple)")
    dg.add_argument("--orders", choices=("swaps", "shuffled"), help="how a plan's other orders are found (default swaps)")
    dg.add_argument("--reorders", type=int, help="at most this many other orders of each plan (default 3)")
    dg.add_argument("--check", metavar="DIR", help="re-verify every sample of a generated folder")
    dg.add_argument("--quiet", action="store_true", help="no progress bar")
    # Commands whose parsers live with their (heavy, optional) subsystems; each gets the rest of argv.
    for name, text in _DELEGATED_HELP.items():
        d = sub.add_parser(name, help=text, add_help=False)
        d.add_argument("rest", nargs=argparse.REMAINDER)
    sub.add_parser("schema", help="print the JSON Schema of 'verify --json'")
    sub.add_parser("demo", help="verify the worked examples of problems/examples and print their reports")
    return p


def _verify(args: argparse.Namespace) -> int:
    """Exit 0 when every plan is valid and meets its goal, 1 when some plan does not, 2 when
    some input is bad.  With ``--json`` a bad input is also a JSON error object on stdout."""
    from gsr_sym.batch import BatchVerifier, ReportWriter, outcome_dict, worse

    if bool(args.plan) == bool(args.jsonl):
        raise GsrError("give plan files, or --jsonl FILE (or --jsonl - for standard input)")
    batch = BatchVerifier(mode=args.mode, max_steps=args.max_steps, max_bytes=args.max_bytes)
    out = sys.stdout
    writer = ReportWriter()
    status = EXIT_OK
    if args.jsonl:
        if args.jsonl == "-":
            stream, name, base = sys.stdin.buffer, "<stdin>", None
        else:
            from gsr_sym._io import open_regular
            from gsr_sym.errors import InputError, shown

            stream = open_regular(args.jsonl, error=InputError)
            name, base = shown(args.jsonl), None
        for o in batch.jsonl(stream, name=name, base=base):
            out.write(writer.line(o, key="line", value=o.line))
            out.flush()  # a harness reads each report as soon as its line is done
            if o.error is not None:
                print(f"error: {_safe(str(o.error))}", file=sys.stderr)
            status = worse(status, o.exit_code)
        return status
    from gsr_sym.report import format_report, use_color

    several = len(args.plan) > 1
    color = use_color()
    for i, path in enumerate(args.plan):
        o = batch.file(path)
        status = worse(status, o.exit_code)
        if args.json:
            out.write(writer.line(o, key="file", value=o.source) if several
                      else json.dumps(outcome_dict(o), indent=2) + "\n")
        if o.error is not None:
            print(f"error: {_safe(str(o.error))}", file=sys.stderr)
            continue
        if not args.json:
            text = format_report(o.report, name=o.plan.name, color=color)
            if args.quiet:
                text = text.splitlines()[-1]
                if several:
                    text = f"{o.source}: {text}"
            out.write(("\n" if several and i and not args.quiet else "") + text + "\n")
    return status



def _emit(text: str, out: str | None) -> None:
    """``text`` to the file ``out`` (written whole or not at all), else to standard output."""
    if not out:
        sys.stdout.write(text)
        return
    from gsr_sym._io import write_atomic

    try:
        write_atomic(out, text)
    except OSError as exc:
        raise GsrError(f"cannot write: {exc.strerror or exc}", where=out) from None


def _compile(args: argparse.Namespace) -> int:
    from gsr_sym.compile import compile_graph
    from gsr_sym.scene_graph import load

    goal = _goal_arg(args, required=False)
    if args.out:
        from gsr_sym._io import check_output

        check_output(args.out, folder=False, what="--out")
    graph = load(args.scene)
    with _naming(args.scene):
        problem = compile_graph(graph, args.domain, goal=goal, instruction=args.instruction, name=args.name)
    text = problem.to_pddl()
    _emit(text, args.out)
    return EXIT_OK


def _goal_arg(args: argparse.Namespace, *, required: bool) -> str | None:
    """The goal of ``--goal`` or of ``--goal-file`` (read through the bounded reader; one of the two)."""
    from gsr_sym.errors import GoalError, InputError

    if args.goal is not None and args.goal_file is not None:
        raise GoalError("give --goal or --goal-file, not both")
    if args.goal_file is not None:
        from gsr_sym._io import read_text

        text = read_text(args.goal_file, error=InputError)
        if not text.strip():
            raise GoalError("the goal file is empty", where=args.goal_file)
        return text
    if required and args.goal is None:
        raise GoalError("give the goal: --goal FORMULA or --goal-file FILE")
    return args.goal


class _naming:
    """Add the scene file to a compile error that names only a node or a field (or nothing).  The
    message itself is in the user's words where it is made (node ids, never the PDDL names the
    compiler gave them; ``an`` before a vowel: :func:`gsr_sym.errors.a_noun`)."""

    def __init__(self, path: str) -> None:
        from gsr_sym.errors import shown

        self.path = shown(path)

    def __enter__(self) -> None:
        return None

    def __exit__(self, kind, exc, tb) -> bool:
        if isinstance(exc, GsrError):
            where = exc.where or ""
            if not where.startswith(self.path):
                where = where if not where.startswith("goal") else "--goal"
                where = self.path + (f": {where}" if where else "")
            if where != (exc.where or ""):
                raise type(exc)(exc.message, where=where) from None
        return False


def _render(args: argparse.Namespace) -> int:
    from gsr_sym.render import render
    from gsr_sym.scene_graph import load

    sys.stdout.write(render(load(args.scene), seed=args.seed) + "\n")
    return EXIT_OK


def _check(args: argparse.Namespace) -> int:
    from gsr_sym.compile import compile_graph
    from gsr_sym.scene_graph import clean, read_json

    graph, rep = clean(read_json(args.scene), source=args.scene)
    with _naming(args.scene):
        problem = compile_graph(graph, args.domain)
    floating = unsupported_movables(graph, problem)
    for label, items in (("flipped to the canonical direction", rep.flipped), ("duplicate edges", rep.duplicates),
                         ("edges naming undeclared nodes (dropped)", rep.dangling),
                         ("isolated nodes (no edge)", rep.isolated),
                         ("movable objects standing on nothing (no ontop or inside edge: pick cannot take them)",
                          floating)):
        for item in items:
            print(f"{label}: {_safe(str(item), width=300)}")
    verdict = ("cleaning changed the graph" if rep.changed else
               f"not clean: {len(floating)} movable object(s) on nothing" if floating else "clean")
    print(f"{len(graph.nodes)} nodes, {len(graph.edges)} edges: {verdict}")
    return EXIT_FAIL if rep.changed or floating else EXIT_OK


def unsupported_movables(graph, problem) -> list[str]:
    """The ids of movable objects that are on nothing: no ``ontop``/``inside`` edge, not held, not
    a part of another node (a drawer of a cabinet).  The verifier cannot pick them up; the
    physics has nowhere to put them."""
    placed = {e.source for e in graph.edges if e.relation in ("ontop", "inside")}
    parts = {p for n in graph.nodes for p in (n.parts or ())}
    d = problem.domain
    out = []
    for n in graph.nodes:
        if n.id in placed or n.id in parts or n.id == graph.holding:
            continue
        typ = problem.objects.get(problem.ids.get(n.id, n.id))
        if typ is not None and d.is_subtype(typ, "movable"):
            out.append(n.id)
    return out


def _schema(args: argparse.Namespace) -> int:
    from gsr_sym.resources import home

    sys.stdout.write((home() / "docs" / "verify-report.schema.json").read_text(encoding="utf-8"))
    return EXIT_OK


def _demo(args: argparse.Namespace) -> int:
    from gsr_sym.examples import example_names, load_example
    from gsr_sym.report import format_report, use_color
    from gsr_sym.verify import Verifier

    color = use_color()
    names = example_names()
    summary = []
    for name in names:
        pf = load_example(name)
        report = Verifier(pf.problem).verify(pf.plan, mode=pf.mode)
        print(format_report(report, name=name, color=color))
        print()
        summary.append((name, report))
    print(f"{'example':<24} {'valid':<6} {'goal':<6} {'progress':>8}  first failure")
    for name, r in summary:
        ff = "-" if r.first_failure is None else f"step {r.first_failure}: {r.steps[r.first_failure].error.value}"
        print(f"{name:<24} {str(r.valid).lower():<6} {str(r.goal_satisfied).lower():<6} {r.progress:>8.2f}  {ff}")
    return EXIT_OK


def _plan(args: argparse.Namespace) -> int:
    """Read, compile, ground and search in a child process stopped at ``--timeout`` (the whole call)."""
    import time

    from gsr_sym.compile import compile_graph
    from gsr_sym.planning import (PLANNERS, OutOfMemory, PlanningError, PlanResult, memory_limit, memory_words,
                                  run_within, solve, warm)
    from gsr_sym.scene_graph import load

    t0 = time.monotonic()
    if args.planner not in PLANNERS:
        from gsr_sym._suggest import did_you_mean

        raise PlanningError(f"unknown planner '{_safe(args.planner, width=80)}'{did_you_mean(args.planner, PLANNERS)}; "
                            f"known: {', '.join(PLANNERS)}")
    goal = _goal_arg(args, required=True)
    if args.out:
        from gsr_sym._io import check_output

        check_output(args.out, folder=False, what="--out")
    from gsr_sym.diagnose import diagnose, infer_domain

    def work() -> tuple:  # in the child: reading a large scene is within the deadline too
        graph = load(args.scene)
        if args.domain is None:
            args.domain = infer_domain(graph, where=args.scene)
        return _search(graph), graph.to_dict(), args.domain

    def _search(graph) -> PlanResult:
        with _naming(args.scene):
            problem = compile_graph(graph, args.domain, goal=goal, instruction=args.instruction)
            found = diagnose(problem)  # why not, in scene-graph words (docs/planners.md)
            if found.unreachable:
                return PlanResult(args.planner, "unsolvable", (), (), time.monotonic() - t0, found.message)
            left = max(0.5, args.timeout - (time.monotonic() - t0))
            res = solve(problem, args.planner, timeout=left)
            if not res.solved and res.status != "timeout" and found.findings:
                res = PlanResult(res.planner, res.status, (), (), res.seconds, found.message)
            return res

    memory = memory_limit(args.max_memory)
    try:  # unified-planning is imported in the child before its memory cap (warm), within the deadline
        answer = run_within(work, max(0.1, args.timeout - (time.monotonic() - t0)), memory=memory, setup=warm)
    except OutOfMemory as exc:
        answer = (PlanResult(args.planner, "memory", (), (), time.monotonic() - t0, exc.message), None, args.domain)
    if answer is None:
        result = PlanResult(args.planner, "timeout", (), (), time.monotonic() - t0,
                            f"no answer within --timeout {args.timeout:g} s (reading, grounding and search)")
    else:
        result, scene_dict, args.domain = answer
        if result.status == "memory" and "--max-memory" not in result.message:  # a planner process's own
            result = PlanResult(args.planner, "memory", (), (), result.seconds, memory_words(memory))
    if not result.solved:
        print("error: " + _safe(f"{args.planner}: no plan ({result.status}"
                                f"{': ' + result.message if result.message else ''})").replace("\n", " "),
              file=sys.stderr)
        return EXIT_FAIL
    if args.commands:
        text = "".join(c + "\n" for c in (*result.commands, "END"))
    else:
        doc = {"name": "plan", "description": f"{args.planner}: {result.length} steps in {result.seconds:.2f} s",
               "domain": args.domain, "scene": scene_dict,
               "goal": {"instruction": args.instruction, "pddl": goal} if args.instruction else goal,
               "plan": [*result.commands, "END"]}
        text = json.dumps(doc, indent=2) + "\n"
    _emit(text, args.out)
    return EXIT_OK


def _noise_rates(text: str) -> list[float]:
    from gsr_sym.errors import GsrError

    try:
        rates = [float(x) for x in text.split(",") if x.strip()]
    except ValueError:
        raise GsrError(f"--noise takes rates like 0,0.05,0.1; got {text!r}") from None
    if not rates or len(rates) > 100 or any(not 0.0 <= r <= 1.0 for r in rates):
        raise GsrError(f"--noise takes 1 to 100 rates, each in [0, 1]; got {text!r}")
    return rates


def _bench(args: argparse.Namespace) -> int:
    from gsr_sym.bench import task_ids
    from gsr_sym.tasks.generate import parse_task_id
    from gsr_sym.policy.registry import make_policy
    from gsr_sym.bench.runner import run_bench

    from gsr_sym._io import check_output

    noise = _noise_rates(args.noise)
    if args.trials > 10_000 or (args.workers or 1) > 256 or (args.max_steps or 1) > 100_000:
        raise GsrError("--trials is at most 10000, --workers at most 256 and --max-steps at most 100000; "
                       f"got {args.trials}, {args.workers} and {args.max_steps}")
    check_output(args.out, folder=True, what="--out")
    make_policy(args.policy)  # check the name before starting workers
    if args.suite == "behavior":  # BEHAVIOR-1K's activities of the bddl package (docs/import.md)
        from pathlib import Path

        from gsr_sym.bench.behavior import run_behavior

        files = sorted(Path(args.tasks).rglob("*.bddl")) if args.tasks else None
        run_behavior(args.policy, trials=args.trials, noise=noise, out=args.out, max_steps=args.max_steps, files=files)
        sys.stdout.write((Path(args.out) / "table.md").read_text(encoding="utf-8"))
        print(f"results: {args.out}/ (episodes.jsonl, summary.json, table.md, refused.json)")
        return EXIT_OK
    if args.suite == "libero" or args.tasks:
        if args.suite != "libero" or not args.tasks:
            raise GsrError("a folder of BDDL tasks runs as --suite libero --tasks DIR")
        from pathlib import Path

        from gsr_sym.bench.libero import run_libero

        run_libero(args.policy, args.tasks, trials=args.trials, noise=noise, out=args.out, base_seed=args.seed,
                   max_steps=args.max_steps, physics=args.physics)
        sys.stdout.write((Path(args.out) / "table.md").read_text(encoding="utf-8"))
        print(f"results: {args.out}/ (episodes.jsonl, summary.json, table.md)")
        return EXIT_OK
    if args.task:
        for t in args.task:
            parse_task_id(t)
        tasks = list(args.task)
    else:
        tasks = task_ids(args.suite, args.level, seeds=min(args.seeds, 20))
    extra = {"physics": True} if args.physics else {}
    run_bench(args.policy, tasks, trials=args.trials, noise=noise, out=args.out, workers=args.workers,
              base_seed=args.seed, resume=not args.no_resume, progress=sys.stderr.isatty(),
              max_steps=args.max_steps, **extra)
    from pathlib import Path

    sys.stdout.write((Path(args.out) / "table.md").read_text(encoding="utf-8"))
    print(f"results: {args.out}/ (episodes.jsonl, summary.json, table.md, tp.png)")
    return EXIT_OK


def _baselines(args: argparse.Namespace) -> int:
    from gsr_sym.bench import task_ids
    from gsr_sym.bench.baselines import markdown, run_baselines
    from gsr_sym.planning import PLANNERS, PlanningError

    from gsr_sym._io import check_output

    from gsr_sym.planning import memory_limit

    check_output(args.out, folder=False, what="--out")
    planners = tuple(dict.fromkeys(p.strip() for p in args.planners.split(",") if p.strip()))
    if not planners:
        raise PlanningError(f"--planners names no planner; known: {', '.join(PLANNERS)}")
    for p in planners:
        if p not in PLANNERS:
            from gsr_sym._suggest import did_you_mean

            raise PlanningError(f"unknown planner '{_safe(p, width=80)}'{did_you_mean(p, PLANNERS)}; "
                                f"known: {', '.join(PLANNERS)}")
    if args.workers > 256:
        raise GsrError(f"--workers is at most 256, got {args.workers}")
    memory = memory_limit(args.max_memory)  # a bad GSR_SYM_PLAN_MEMORY is refused before work starts
    result = run_baselines(task_ids(args.suite, args.level), planners, workers=args.workers, timeout=args.timeout,
                           out=args.out, progress=sys.stderr.isatty(), memory=memory)
    sys.stdout.write(markdown(result))
    print(f"written: {args.out}")
    return EXIT_OK


def _generate(args: argparse.Namespace) -> int:
    if args.freeze:
        from gsr_sym._io import check_output
        from gsr_sym.tasks.freeze import write_benchmark

        check_output(args.freeze, folder=True, what="--freeze")
        files = write_benchmark(args.freeze)
        print(f"wrote {len(files)} files under {args.freeze}")
        return EXIT_OK
    from gsr_sym.tasks.generate import generate
    from gsr_sym.errors import GsrError

    if not args.cell:
        raise GsrError("give --cell (e.g. sod-easy) or --freeze DIR")
    task = generate(args.cell, args.seed)
    sys.stdout.write(json.dumps({"id": task.id, "instruction": task.instruction, "goal": task.goal,
                                 "scene": task.graph.to_dict()}, indent=2) + "\n")
    return EXIT_OK


def _set_options(args: argparse.Namespace) -> dict:
    """The SetPlan fields given on the command line (the rest keep their defaults)."""
    def words(text: str) -> tuple[str, ...]:
        return tuple(w.strip() for w in text.split(",") if w.strip())

    out: dict = {}
    for key in ("per_scene", "variants", "prompt", "orders", "reorders"):
        if getattr(args, key) is not None:
            out[key] = getattr(args, key)
    for key in ("kinds", "cells"):
        if getattr(args, key) is not None:
            out[key] = words(getattr(args, key))
    return out


def _datagen(args: argparse.Namespace) -> int:
    from gsr_sym.errors import GsrError

    if args.workers > 256:
        raise GsrError(f"--workers is at most 256, got {args.workers}")

    if args.check:
        from gsr_sym.data.check import check_folder

        rep = check_folder(args.check, workers=args.workers)
        for f in rep.failures:
            print(f"FAIL {f}")
        kinds = ", ".join(f"{k} {v}" for k, v in sorted(rep.kinds.items()))
        print(f"checked {rep.samples} samples ({kinds}): {'OK' if rep.ok else 'FAILED'}")
        return EXIT_OK if rep.ok else EXIT_FAIL
    if not args.out:
        raise GsrError("give --out DIR (or --check DIR)")
    from gsr_sym._io import check_output

    check_output(args.out, folder=True, what="--out")
    from gsr_sym.data.shards import DataError, SetPlan, load_plan, run

    shard = None
    if args.shard:
        try:
            i, n = (int(x) for x in args.shard.split("/"))
            if not 0 <= i < n:
                raise ValueError
        except ValueError:
            raise DataError(f"--shard takes i/n with 0 <= i < n, got {args.shard!r}") from None
        shard = (i, n)
    from pathlib import Path

    if args.samples is None and (Path(args.out) / "config.json").is_file():
        plan = load_plan(args.out)
    else:
        plan = SetPlan(samples=args.samples or 20_000, seed=args.seed, intermediate=not args.no_intermediate,
                       **_set_options(args))
    import time

    t0 = time.perf_counter()
    manifest = run(args.out, plan, workers=args.workers, shard=shard, progress=not args.quiet)
    dt = time.perf_counter() - t0
    if manifest is None:
        print(f"shards {args.shard or 'all'} done in {dt:.1f} s; the manifest is written once every shard is")
        return EXIT_OK
    kinds = ", ".join(f"{k} {v}" for k, v in manifest["kinds"].items())
    print(f"{manifest['samples']} samples in {manifest['shards']} shards ({kinds}) in {dt:.1f} s; "
          f"content hash {manifest['content_hash'][:16]}")
    return EXIT_OK


#: command -> (module, help); the module's ``main(argv) -> int`` parses its own arguments.
_DELEGATED = {
    "sim": ("gsr_sym.cli.sim", "execute a plan in pybullet with IK and OMPL (needs the sim extra)"),
    "train": ("gsr_sym.cli.train", "SFT or GRPO training of a language-model policy (needs the llm extra)"),
    "prompt": ("gsr_sym.cli.prompt", "print the policy prompt of a GSR-Bench task"),
    "import": ("gsr_sym.cli.imports", "import a BDDL task (LIBERO or BEHAVIOR) as a scene graph and a plan file"),
}
_DELEGATED_HELP = {k: v[1] for k, v in _DELEGATED.items()}


def _delegated(args: argparse.Namespace) -> int:
    import importlib

    module = importlib.import_module(_DELEGATED[args.command][0])
    return module.main(list(args.rest))


_COMMANDS = {**{k: _delegated for k in _DELEGATED}, "plan": _plan, "bench": _bench, "baselines": _baselines, "generate": _generate, "datagen": _datagen, "verify": _verify, "compile": _compile, "render": _render, "check": _check, "schema": _schema,
             "demo": _demo}


def _safe(message: str, *, lines: int = 40, width: int = 1000) -> str:
    """A message fit for a terminal: every line escaped and cut (see :func:`gsr_sym.errors.shown`)."""
    from gsr_sym.errors import shown

    rows = message.split("\n")
    more = [f"  … ({len(rows) - lines} more lines)"] if len(rows) > lines else []
    return "\n".join([shown(r, width) for r in rows[:lines]] + more)


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; return its exit code (errors become one ``error:`` line on stderr)."""
    raw = list(sys.argv[1:] if argv is None else argv)
    if raw and raw[0] in _DELEGATED:  # their own parsers read every option, --help included
        args = argparse.Namespace(command=raw[0], rest=raw[1:])
    else:
        args = _parser().parse_args(raw)
    try:
        return _COMMANDS[args.command](args)
    except GsrError as exc:
        print(f"error: {_safe(str(exc))}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPT
    except BrokenPipeError:
        return EXIT_OK
    except Exception as exc:  # noqa: BLE001 - the one place that turns surprises into a line, not a traceback
        if os.environ.get("GSR_SYM_DEBUG"):
            raise
        print(f"internal error (a bug in gsr-sym, not in your input): {type(exc).__name__}: {_safe(str(exc))}; "
              "rerun with GSR_SYM_DEBUG=1 for the traceback and report it", file=sys.stderr)
        return EXIT_INTERNAL


def entry() -> None:
    sys.exit(main())
