"""Classical-planner baselines on the frozen tasks: solve rate, planning time, plan length.

Every (task, planner) job runs in a worker process; pyperplan, which cannot be
interrupted through unified-planning, is stopped by an interval timer inside
the worker.  Every returned plan is verified (goal satisfied) by gsr-sym.
The result (``problems/gsr-bench/baselines.json``) also records each task's
optimal plan length (from ``fast-downward-opt``), which the environment uses
for its step budget.
"""

from __future__ import annotations

import json
import signal
import statistics
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

from gsr_sym._io import write_atomic
from gsr_sym.tasks.generate import CELLS

PLANNERS = ("fast-downward", "fast-downward-opt", "pyperplan")


class _Timeout(Exception):
    pass


def _alarm(signum, frame):  # pragma: no cover - runs in workers
    raise _Timeout()


def solve_task(task: str, planner: str, timeout: float = 60.0) -> dict[str, Any]:
    """Plan for one frozen task and verify the plan; a JSON-able record."""
    from gsr_sym.tasks.freeze import load_task
    from gsr_sym.planning import solve
    from gsr_sym.verify import Verifier

    problem = load_task(task).problem()
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.setitimer(signal.ITIMER_REAL, timeout + 5.0)
    try:
        res = solve(problem, planner, timeout=timeout)
    except _Timeout:
        return {"task": task, "planner": planner, "status": "timeout", "seconds": timeout, "length": None,
                "verified": False, "plan": []}
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, old)
    verified = False
    if res.solved:
        report = Verifier(problem).verify([*res.commands, "END"])
        verified = bool(report.success)
    return {"task": task, "planner": planner, "status": res.status, "seconds": round(res.seconds, 4),
            "length": res.length if res.solved else None, "verified": verified, "plan": list(res.commands)}


def _job(args: tuple) -> dict[str, Any]:
    return solve_task(*args)


def run_baselines(tasks: Sequence[str], planners: Sequence[str] = PLANNERS, *, workers: int = 2,
                  timeout: float = 60.0, out: str | Path | None = None, progress: bool = True) -> dict[str, Any]:
    """Run every planner on every task; write ``out`` (JSON) when given; returns the result."""
    from gsr_sym.bench.runner import _Progress

    jobs = [(t, p, timeout) for p in planners for t in tasks]
    bar = _Progress(len(jobs), 0, enabled=progress, label="baselines")
    records: list[dict[str, Any]] = []
    with ProcessPoolExecutor(max_workers=workers) as pool:
        for f in as_completed([pool.submit(_job, j) for j in jobs]):
            records.append(f.result())
            bar.advance()
    bar.close()
    records.sort(key=lambda r: (planners.index(r["planner"]), r["task"]))
    result = {"planners": list(planners), "timeout": timeout, "summary": summarize(records, planners),
              "optimal_length": {r["task"]: r["length"] for r in records
                                 if r["planner"] == "fast-downward-opt" and r["status"] == "solved"},
              "runs": records}
    if out is not None:
        write_atomic(out, json.dumps(result, indent=1) + "\n")
    return result


def summarize(records: Sequence[dict[str, Any]], planners: Sequence[str]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for p in planners:
        rows = [r for r in records if r["planner"] == p]
        per_cell = {}
        for cell in CELLS:
            cr = [r for r in rows if r["task"].startswith(cell + "-")]
            if cr:
                per_cell[cell] = _stats(cr)
        out[p] = {**_stats(rows), "cells": per_cell}
    return out


def _stats(rows: Sequence[dict[str, Any]]) -> dict[str, Any]:
    solved = [r for r in rows if r["status"] == "solved" and r["verified"]]
    times = [r["seconds"] for r in rows]
    return {"tasks": len(rows), "solved": len(solved), "solve_rate": round(len(solved) / len(rows), 4) if rows else 0.0,
            "median_seconds": round(statistics.median(times), 4) if times else None,
            "mean_length": round(statistics.fmean(r["length"] for r in solved), 3) if solved else None}


def markdown(result: dict[str, Any]) -> str:
    """A table per planner and cell: solve rate, median planning time, mean plan length."""
    planners = result["planners"]
    head = "| cell | " + " | ".join(f"{p} solved | {p} median s | {p} mean len" for p in planners) + " |"
    lines = [head, "|---|" + "---:|" * (3 * len(planners))]
    for cell in CELLS + ("all",):
        cells = []
        for p in planners:
            s = result["summary"][p] if cell == "all" else result["summary"][p]["cells"].get(cell)
            if s is None:
                cells += ["–"] * 3
            else:
                cells += [f"{s['solved']}/{s['tasks']}", f"{s['median_seconds']:.3f}",
                          "–" if s["mean_length"] is None else f"{s['mean_length']:.1f}"]
        lines.append(f"| {cell} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"
