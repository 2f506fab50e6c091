"""Classical-planner baselines on the frozen tasks: solve rate, planning time, plan length.

Every (task, planner) job runs in a worker process, and there in a child process that is
stopped at the job's timeout (reading and grounding included, any planner: pyperplan too,
which unified-planning cannot interrupt) and whose memory is capped
(:func:`gsr_sym.planning.run_within`).  Every returned plan is verified (goal satisfied) by gsr-sym.
The result (``problems/gsr-bench/baselines.json``) also records each task's
optimal plan length (from ``fast-downward-opt``), which the environment uses
for its step budget.
"""

from __future__ import annotations

import json
import statistics
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import Any

from gsr_sym._io import write_atomic
from gsr_sym.tasks.generate import CELLS

PLANNERS = ("fast-downward", "fast-downward-opt", "pyperplan")


def solve_task(task: str, planner: str, timeout: float = 60.0, memory: int | None = None) -> dict[str, Any]:
    """Plan for one frozen task and verify the plan; a JSON-able record.

    The task is read, grounded, searched and its plan verified in a child process
    (:func:`gsr_sym.planning.run_within`) that is stopped when ``timeout`` seconds have passed
    and whose processes may each map ``memory`` MB (:func:`gsr_sym.planning.memory_limit`):
    the status is then ``timeout`` or ``memory``, whatever the planner was doing."""
    import time

    from gsr_sym.planning import OutOfMemory, run_within, solve, warm
    from gsr_sym.tasks.freeze import load_task
    from gsr_sym.verify import Verifier

    warm()  # imported once per worker, not in every job's child (it would spend the job's deadline)

    def work() -> tuple:
        problem = load_task(task).problem()
        res = solve(problem, planner, timeout=timeout)
        verified = bool(Verifier(problem).verify([*res.commands, "END"]).success) if res.solved else False
        return res.status, round(res.seconds, 4), res.length if res.solved else None, verified, list(res.commands)

    t0 = time.monotonic()
    try:
        answer = run_within(work, timeout, memory=memory, setup=warm)
    except OutOfMemory:
        answer = ("memory", round(time.monotonic() - t0, 4), None, False, [])
    if answer is None:
        answer = ("timeout", round(time.monotonic() - t0, 4), None, False, [])
    status, seconds, length, verified, plan = answer
    return {"task": task, "planner": planner, "status": status, "seconds": seconds, "length": length,
            "verified": verified, "plan": plan if status == "solved" else []}


def _job(args: tuple) -> dict[str, Any]:
    return solve_task(*args)


def run_baselines(tasks: Sequence[str], planners: Sequence[str] = PLANNERS, *, workers: int = 2,
                  timeout: float = 60.0, out: str | Path | None = None, progress: bool = True,
                  memory: int | None = None) -> dict[str, Any]:
    """Run every planner on every task; write ``out`` (JSON) when given; returns the result.
    ``timeout`` (seconds) and ``memory`` (MB) bound each job (:func:`solve_task`)."""
    from gsr_sym.bench.runner import _Progress

    jobs = [(t, p, timeout, memory) for p in planners for t in tasks]
    workers = max(1, min(workers, len(jobs)))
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
