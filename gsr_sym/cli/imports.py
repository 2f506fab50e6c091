"""``gsr-sym import FILE.bddl … [-o DIR] [--plan]``: BDDL tasks as scene graphs and plan files.

Exit codes: 0 every file imported (and, with ``--plan``, planned); 1 some task has no plan; 2 bad input.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Sequence

from gsr_sym.cli._args import seconds
from gsr_sym.errors import GsrError

EXIT_OK, EXIT_FAIL, EXIT_INPUT = 0, 1, 2


def _parser() -> argparse.ArgumentParser:
    from gsr_sym.cli import Parser  # one error line for a bad command line, exit 2

    p = Parser(prog="gsr-sym import", description="Import BDDL tasks (LIBERO or BEHAVIOR) as a "
                                "scene graph (NAME.scene.json), a plan file (NAME.plan.json) and an import report "
                                "(NAME.import.json) over the household domain (--domain gsr for GSR-Bench's).")
    p.add_argument("files", nargs="+", metavar="FILE.bddl")
    p.add_argument("-o", "--out", metavar="DIR", help="folder to write into (default: print the report only)")
    p.add_argument("--domain", default="household",
                   help="a domain name or path (default household); its mapping table is <stem>.bddl.json")
    p.add_argument("--plan", action="store_true", help="fill the plan file with a Fast Downward plan")
    p.add_argument("--planner", default="fast-downward", help="planner for --plan (default fast-downward)")
    p.add_argument("--timeout", type=seconds, default=60.0, help="seconds per plan, grounding included (default 60)")
    p.add_argument("--json", action="store_true", help="print the import reports as JSON lines")
    p.add_argument("--allow-weakened", action="store_true",
                   help="import a task whose goal the domain cannot say as written (the report and the plan file "
                        "say 'weakened'); without it such a task is refused with exit 2, naming each literal")
    return p


def _one(path: str, args: argparse.Namespace, bundle) -> tuple[int, dict]:
    from gsr_sym.bddl.importer import import_task
    from gsr_sym.bddl.reader import read_bddl

    im = import_task(read_bddl(path), bundle, allow_weakened=args.allow_weakened)
    report = im.report_dict()
    plan: list[str] = []
    code = EXIT_OK
    if args.plan:
        from gsr_sym.compile import compile_graph
        from gsr_sym.planning import PlanningError, PlanResult, solve_within
        from gsr_sym.scene_graph import from_dict

        problem = compile_graph(im.graph or from_dict(im.scene, source=f"{path}: scene"), bundle, goal=im.goal,
                                instruction=im.instruction or None)
        from gsr_sym.diagnose import diagnose

        found = diagnose(problem)
        if found.unreachable:  # the goal cannot be reached: said in scene-graph words, no planner run
            res = PlanResult(args.planner, "unsolvable", (), (), 0.0, found.message)
        else:
            try:
                res = solve_within(problem, args.planner, timeout=args.timeout)  # grounding included
            except PlanningError as exc:
                if str(exc).startswith("unknown planner"):
                    raise
                res = PlanResult(args.planner, "unsolvable", (), (), 0.0, str(exc))
            if not res.solved and res.status != "timeout" and found.findings:
                res = PlanResult(res.planner, res.status, (), (), res.seconds, found.message)
        report["plan"] = {"status": res.status, "length": res.length if res.solved else None,
                          "goal_route": res.goal_route, "message": res.message}
        if not res.solved and found.findings:
            report["plan"]["diagnosis"] = [f.to_dict() for f in found.findings]
        if res.solved:
            plan = [*res.commands, "END"]
        else:
            code = EXIT_FAIL
    if args.out:
        from gsr_sym._io import write_atomic

        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)  # checked before any work (main)
        stem = Path(path).stem
        write_atomic(out / f"{stem}.scene.json", json.dumps(im.scene, indent=2) + "\n")
        write_atomic(out / f"{stem}.plan.json", json.dumps(im.plan_dict(f"{stem}.scene.json", plan), indent=2) + "\n")
        write_atomic(out / f"{stem}.import.json", json.dumps(report, indent=2) + "\n")
    return code, report


def _summary(path: str, report: dict) -> str:
    lines = [f"{path}: {len(report['mapped'])} mapped, {len(report['dropped'])} dropped"
             f"{', goal weakened' if report['weakened'] else ''}",
             f"  goal: {report['goal']}"]
    for m in report["mapped"]:
        if m["how"] != "same name" or m["bddl"] != m["category"]:
            node = f" as {m['id']}" if m["id"] != m["name"] else ""
            lines.append(f"  mapped  {m['name']}{node}: {m['bddl']} -> {m['category']} (by {m['how']})")
    for m in report.get("made", ()):
        if m["category"] in ("region", "compartment"):
            lines.append(f"  {m['category']:<7} {m['id']}: {m['what']}")
    for d in report["dropped"]:
        lines.append(f"  dropped {d['what']}: {d['why']} ({d['where']})")
    if "plan" in report:
        pl = report["plan"]
        lines.append(f"  plan: {pl['status']}" + (f", {pl['length']} steps" if pl["length"] is not None else "")
                     + (f" ({pl['message']})" if pl["message"] else ""))
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Import each file; one ``error:`` line on stderr and exit 2 for a file that cannot be read."""
    args = _parser().parse_args(argv)
    from gsr_sym.resources import resolve_domain

    worst = EXIT_OK
    try:
        if args.out:
            from gsr_sym._io import check_output
            from gsr_sym.errors import InputError

            check_output(args.out, folder=True, error=InputError, what="--out")
        bundle = resolve_domain(args.domain)
        for path in args.files:
            code, report = _one(path, args, bundle)
            worst = max(worst, code)
            print(json.dumps(report) if args.json else _summary(path, report))
    except GsrError as exc:
        from gsr_sym.errors import shown

        print(f"error: {shown(str(exc), 2000)}", file=sys.stderr)
        return exc.exit_code
    return worst
