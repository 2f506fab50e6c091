"""Import every BDDL file of a folder, plan with Fast Downward and verify: the LIBERO import figure.

    python benchmarks/libero_import.py LIBERO/libero/libero/bddl_files [-o OUT] [--json FILE] [--domain gsr]

For each task: does it import, does Fast Downward find a plan, does ``gsr-sym verify`` accept the plan
file (exit 0), and was the goal weakened (a region or relation the domain cannot say).  A task
without a plan is listed with the planner's status and the goal atoms the domain cannot reach.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import sys
import tempfile
import time
from pathlib import Path


def _why_unsolvable(problem) -> str:
    """A one-line reason: the first goal atom that a one-atom goal cannot reach either."""
    from gsr_sym.planning import solve
    from gsr_sym.pddl.formula import literals

    for lit in literals(problem.goal):
        if not lit.positive or lit.atom in problem.init:
            continue
        atom = "(" + " ".join(problem.names.get(a, a) for a in lit.atom) + ")"
        if not solve(problem.with_goal(atom), "fast-downward", timeout=30).solved:
            cats = ", ".join(f"{problem.names.get(a, a)} is a {problem.category(a).name}" for a in lit.atom[1:]
                             if a in problem.objects)
            return f"{atom} is unreachable alone ({cats})"
    return "the goal atoms are reachable one by one, not together"


def measure(folder: Path, out: Path, domain: str = "household") -> list[dict]:
    from gsr_sym.bddl import import_task, read_bddl
    from gsr_sym.cli import main as cli_main
    from gsr_sym.compile import compile_graph
    from gsr_sym.errors import GsrError
    from gsr_sym.planning import solve
    from gsr_sym.resources import resolve_domain
    from gsr_sym.scene_graph import from_dict

    bundle = resolve_domain(domain)
    rows = []
    for path in sorted(folder.rglob("*.bddl")):
        row: dict = {"task": f"{path.parent.name}/{path.stem}", "imported": False, "planned": False,
                     "verified": False, "weakened": None, "reason": ""}
        rows.append(row)
        try:
            im = import_task(read_bddl(path), bundle, allow_weakened=True)  # the row records "weakened"
            problem = compile_graph(from_dict(im.scene), bundle, goal=im.goal)
        except GsrError as exc:
            row["reason"] = f"import: {exc}"
            continue
        row["imported"], row["weakened"] = True, im.weakened
        t0 = time.perf_counter()
        res = solve(problem, "fast-downward", timeout=60)
        row["plan_seconds"] = round(time.perf_counter() - t0, 3)
        if not res.solved:
            row["reason"] = f"plan: {res.status}; {_why_unsolvable(problem)}"
            continue
        row["planned"], row["length"] = True, res.length
        stem = path.stem
        (out / f"{stem}.scene.json").write_text(json.dumps(im.scene), encoding="utf-8")
        plan_path = out / f"{stem}.plan.json"
        plan_path.write_text(json.dumps(im.plan_dict(f"{stem}.scene.json", [*res.commands, "END"])), encoding="utf-8")
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()) as err:
            code = cli_main(["verify", str(plan_path)])
        row["verified"] = code == 0
        if code != 0:
            row["reason"] = f"verify: exit {code} {err.getvalue().strip()[:200]}"
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folder", type=Path)
    ap.add_argument("-o", "--out", type=Path, default=None)
    ap.add_argument("--json", type=Path, default=None)
    ap.add_argument("--domain", default="household", help="the domain to import onto (default household)")
    args = ap.parse_args(argv)
    out = args.out or Path(tempfile.mkdtemp(prefix="libero-import-"))
    out.mkdir(parents=True, exist_ok=True)
    rows = measure(args.folder, out, args.domain)
    n = len(rows)
    imp, ver = sum(r["imported"] for r in rows), sum(r["verified"] for r in rows)
    exact = sum(r["verified"] and not r["weakened"] for r in rows)
    print(f"{n} tasks: {imp} import, {sum(r['planned'] for r in rows)} plan with Fast Downward, {ver} verify "
          f"(exit 0); {exact} of those with the goal as written, {ver - exact} with a goal weakened")
    for r in rows:
        if not r["verified"]:
            print(f"  {r['task']}: {r['reason']}")
    for r in rows:
        if r["verified"] and r["weakened"]:
            print(f"  weakened: {r['task']}")
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
