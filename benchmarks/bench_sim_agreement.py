"""Prediction vs physics: the planner's plans for frozen GSR-Bench tasks, executed in pybullet.

Bars (issue 9, physics execution):
  - predicted ΔSG equals observed ΔSG on >= 95 % of executed steps;
  - the final extracted graph satisfies the goal on >= 90 % of tasks;
  - a table per action type and per cell, and every disagreement listed.

The plans are Fast Downward's verified solutions stored in problems/gsr-bench/baselines.json (the
planner's output, not re-run here).  Tasks: the first ``--per-cell`` seeds of every cell.

Run: .venv/bin/python benchmarks/bench_sim_agreement.py [--per-cell 5] [--workers 2] [--out results/sim-agreement]
Writes <out>/agreement.json and <out>/agreement.md; prints the tables and PASS/FAIL per bar.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path


def _plans() -> dict[str, list[str]]:
    from gsr_sym.tasks.freeze import benchmark_dir

    data = json.loads((benchmark_dir() / "baselines.json").read_text(encoding="utf-8"))
    out: dict[str, list[str]] = {}
    for r in data["runs"]:
        if r["planner"] == "fast-downward" and r.get("verified") and r.get("plan"):
            out.setdefault(r["task"], r["plan"])
    return out


def _one(args: tuple[str, list[str], int]) -> dict:
    tid, plan, seed = args
    from gsr_sym.tasks.freeze import load_task
    from gsr_sym.sim.run import run_plan

    task = load_task(tid)
    t0 = time.perf_counter()
    res = run_plan(task.problem(), plan, seed=seed)
    steps = []
    for s in res.steps:
        if not s.executed:
            continue
        skill = s.action.skill if s.action else "?"
        steps.append({"index": s.index, "command": s.command, "skill": skill, "agree": bool(s.agree),
                      "differences": list(s.differences), "success": s.action.success if s.action else False,
                      "cause": s.action.cause if s.action else None,
                      "seconds": s.action.seconds if s.action else 0.0})
    return {"task": tid, "cell": task.cell, "steps": steps, "goal": bool(res.goal_satisfied),
            "initial_differences": list(res.initial_differences), "seconds": time.perf_counter() - t0}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--per-cell", type=int, default=5)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default="results/sim-agreement")
    args = ap.parse_args()

    from gsr_sym.bench import CELLS, task_ids

    plans = _plans()
    tasks = [t for c in CELLS for t in task_ids(c.split("-")[0], c.split("-", 1)[1])[: args.per_cell]]
    todo = [(t, plans[t], args.seed) for t in tasks if t in plans]
    t0 = time.perf_counter()
    if args.workers > 1:
        with ProcessPoolExecutor(args.workers) as pool:
            runs = list(pool.map(_one, todo))
    else:
        runs = [_one(a) for a in todo]
    wall = time.perf_counter() - t0

    steps = [s for r in runs for s in r["steps"]]
    agree = sum(s["agree"] for s in steps) / len(steps) if steps else 0.0
    goal = sum(r["goal"] for r in runs) / len(runs) if runs else 0.0
    by_skill: dict[str, list[dict]] = {}
    for s in steps:
        by_skill.setdefault(s["skill"], []).append(s)
    by_cell: dict[str, list[dict]] = {}
    for r in runs:
        by_cell.setdefault(r["cell"], []).append(r)
    lines = ["# Prediction vs physics", "",
             f"{len(runs)} tasks ({args.per_cell} per cell), {len(steps)} executed steps, seed {args.seed}, "
             f"{wall:.0f} s on {args.workers} worker(s).", "",
             f"- predicted ΔSG = observed ΔSG: **{agree:.1%}** of steps",
             f"- goal satisfied by the final extracted graph: **{goal:.1%}** of tasks", "",
             "## Per action type", "", "| skill | steps | agree | executed without fault | median s |",
             "|---|---:|---:|---:|---:|"]
    for k in sorted(by_skill):
        v = by_skill[k]
        lines.append(f"| {k} | {len(v)} | {sum(s['agree'] for s in v) / len(v):.1%} | "
                     f"{sum(s['success'] for s in v) / len(v):.1%} | {statistics.median(s['seconds'] for s in v):.2f} |")
    lines += ["", "## Per cell", "", "| cell | tasks | steps | agree | goal |", "|---|---:|---:|---:|---:|"]
    for c in CELLS:
        rs = by_cell.get(c, [])
        if not rs:
            continue
        st = [s for r in rs for s in r["steps"]]
        lines.append(f"| {c} | {len(rs)} | {len(st)} | {sum(s['agree'] for s in st) / max(1, len(st)):.1%} | "
                     f"{sum(r['goal'] for r in rs) / len(rs):.1%} |")
    lines += ["", "## Disagreements", ""]
    dis = [(r["task"], s) for r in runs for s in r["steps"] if not s["agree"]]
    if not dis:
        lines.append("None.")
    for tid, s in dis:
        lines.append(f"- `{tid}` step {s['index']} `{s['command']}` ({s['cause'] or 'executed'}): "
                     + "; ".join(s["differences"]))
    init = [(r["task"], d) for r in runs for d in r["initial_differences"]]
    if init:
        lines += ["", "## Initial extraction differences", ""] + [f"- `{t}`: {d}" for t, d in init]
    text = "\n".join(lines) + "\n"
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "agreement.json").write_text(json.dumps({"agreement": agree, "goal_rate": goal, "wall_s": wall,
                                                    "runs": runs}, indent=1) + "\n", encoding="utf-8")
    (out / "agreement.md").write_text(text, encoding="utf-8")
    print(text)
    ok1, ok2 = agree >= 0.95, goal >= 0.90
    print(f"{'PASS' if ok1 else 'FAIL'} agreement {agree:.1%} >= 95 %")
    print(f"{'PASS' if ok2 else 'FAIL'} goal {goal:.1%} >= 90 %")
    return 0 if ok1 and ok2 else 1


if __name__ == "__main__":
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    sys.exit(main())
