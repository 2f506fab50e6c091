"""The ``gsr-sym`` command line.  ``main(argv) -> int`` is separate from the parser,
and one function maps library errors to a single ``error: …`` line.

Exit codes: 0 success; 1 the plan is invalid or misses the goal (``verify``),
or the scene graph is not clean (``check``); 2 bad input (the message names
the field, node, edge or line); 3 an internal error; 130 interrupted.

Heavy libraries (unified-planning, torch, pybullet) are imported only inside
the commands that need them, so ``gsr-sym verify`` starts fast.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from collections.abc import Sequence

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


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="gsr-sym", description="Symbolic verification of scene-graph plans.")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    v = sub.add_parser("verify", help="check a plan.json step by step")
    v.add_argument("plan", help="a plan.json file (see docs/plan-file.md)")
    v.add_argument("--json", action="store_true", help="print the machine-readable report")
    v.add_argument("--mode", choices=("continue", "stop"), help="override the file's mode")
    v.add_argument("--max-steps", type=_positive, default=100_000, help="refuse longer plans (default 100000)")
    v.add_argument("-q", "--quiet", action="store_true", help="print only the result line")

    c = sub.add_parser("compile", help="print the PDDL problem of a scene graph")
    c.add_argument("scene", help="a scene-graph JSON file")
    c.add_argument("--goal", help="a PDDL goal formula over the graph's ids")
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

    sub.add_parser("schema", help="print the JSON Schema of 'verify --json'")
    sub.add_parser("demo", help="verify the worked examples of problems/examples and print their reports")
    return p


def _verify(args: argparse.Namespace) -> int:
    from gsr_sym.plan_file import load_plan
    from gsr_sym.report import format_report, use_color
    from gsr_sym.verify import Verifier

    pf = load_plan(args.plan, max_steps=args.max_steps)
    report = Verifier(pf.problem).verify(pf.plan, mode=args.mode or pf.mode)
    if args.json:
        out = {"name": pf.name, **report.to_dict()}
        sys.stdout.write(json.dumps(out, indent=2) + "\n")
    else:
        text = format_report(report, name=pf.name, color=use_color())
        sys.stdout.write((text.splitlines()[-1] if args.quiet else text) + "\n")
    return EXIT_OK if report.success else EXIT_FAIL


def _compile(args: argparse.Namespace) -> int:
    from gsr_sym.compile import compile_graph
    from gsr_sym.scene_graph import load

    problem = compile_graph(load(args.scene), args.domain, goal=args.goal, instruction=args.instruction,
                            name=args.name)
    text = problem.to_pddl()
    if args.out:
        from gsr_sym._io import write_atomic

        try:
            write_atomic(args.out, text)
        except OSError as exc:
            raise GsrError(f"cannot write: {exc.strerror or exc}", where=args.out) from None
    else:
        sys.stdout.write(text)
    return EXIT_OK


def _render(args: argparse.Namespace) -> int:
    from gsr_sym.render import render
    from gsr_sym.scene_graph import load

    sys.stdout.write(render(load(args.scene), seed=args.seed) + "\n")
    return EXIT_OK


def _check(args: argparse.Namespace) -> int:
    from gsr_sym.compile import compile_graph
    from gsr_sym.scene_graph import clean, read_json

    graph, rep = clean(read_json(args.scene), source=args.scene)
    compile_graph(graph, args.domain)
    for label, items in (("flipped to the canonical direction", rep.flipped), ("duplicate edges", rep.duplicates),
                         ("edges naming undeclared nodes (dropped)", rep.dangling),
                         ("isolated nodes (no edge)", rep.isolated)):
        for item in items:
            print(f"{label}: {item}")
    print(f"{len(graph.nodes)} nodes, {len(graph.edges)} edges: "
          + ("clean" if not rep.changed else "cleaning changed the graph"))
    return EXIT_FAIL if rep.changed else EXIT_OK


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


_COMMANDS = {"verify": _verify, "compile": _compile, "render": _render, "check": _check, "schema": _schema,
             "demo": _demo}


def main(argv: Sequence[str] | None = None) -> int:
    """Run one command; return its exit code (errors become one ``error:`` line on stderr)."""
    args = _parser().parse_args(argv)
    try:
        return _COMMANDS[args.command](args)
    except GsrError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPT
    except BrokenPipeError:
        return EXIT_OK
    except Exception as exc:  # noqa: BLE001 - the one place that turns surprises into a line, not a traceback
        if os.environ.get("GSR_SYM_DEBUG"):
            raise
        print(f"internal error: {type(exc).__name__}: {exc} (set GSR_SYM_DEBUG=1 for the traceback)", file=sys.stderr)
        return EXIT_INTERNAL


def entry() -> None:
    sys.exit(main())
