"""A LIBERO suite for the bench: the imported tasks (:mod:`gsr_sym.tasks.libero`) run by any bench policy.

:func:`run_libero` writes the paper's LIBERO columns (Object, Spatial, Goal, Long) and LIBERO-90.
"""

from __future__ import annotations

import json
import statistics
from pathlib import Path
from typing import Any, Sequence

from gsr_sym.env import make_libero as make
from gsr_sym.tasks.libero import LEVELS, ORDER, LiberoTask, load_tasks

def run_episode(task: LiberoTask, trial: int, noise: float, policy: str, base_seed: int = 0,
                max_steps: int | None = None, physics: bool = False):
    """One episode of a bench policy on a LIBERO task, as the bench runner's :class:`Episode`;
    ``physics=True`` executes every valid step in pybullet (the sim extra, docs/physics.md)."""
    if physics:
        from gsr_sym.bench.runner import run_physics_task

        return run_physics_task(task, policy, trial=trial, noise=noise, base_seed=base_seed, max_steps=max_steps)
    from gsr_sym.bench.episode import run_task

    return run_task(task, policy, trial=trial, noise=noise, base_seed=base_seed, max_steps=max_steps)


def summarize(episodes: Sequence[Any], settings: dict[str, Any]) -> dict[str, Any]:
    """Per (level, noise): TP, success rate, mean steps; the same keys as the bench runner's summary."""
    cells: dict[str, dict[str, Any]] = {}
    levels = sorted({e.cell for e in episodes}, key=lambda c: (ORDER.index(c[7:]) if c[7:] in ORDER else 9, c))
    for noise in sorted({e.noise for e in episodes}):
        for cell in levels:
            eps = [e for e in episodes if e.cell == cell and e.noise == noise]
            if eps:
                cells[f"{cell}@{noise:g}"] = {
                    "cell": cell, "noise": noise, "episodes": len(eps),
                    "tp": round(statistics.fmean(e.progress for e in eps), 6),
                    "success_rate": round(statistics.fmean(1.0 if e.success else 0.0 for e in eps), 6),
                    "mean_steps": round(statistics.fmean(e.steps for e in eps), 6)}
    out = {"settings": settings, "cells": cells}
    if settings.get("physics"):
        from gsr_sym.bench.runner import physics_summary

        out["physics"] = physics_summary(episodes)
    return out


def markdown_table(summary: dict[str, Any]) -> str:
    s = summary["settings"]
    mode = "physics: pybullet" if s.get("physics") else "symbolic"
    lines = [f"# LIBERO ({mode}, {s.get('domain', 'household')} domain): {s['policy']}", "",
             f"{s['tasks']} tasks × {s['trials']} trial(s), base seed {s['base_seed']}; "
             f"{s.get('weakened', 0)} task(s) with a goal weakened (see the import reports).", "",
             "| level | noise | TP | success | mean steps | episodes |", "|---|---:|---:|---:|---:|---:|"]
    for c in summary["cells"].values():
        lines.append(f"| {c['cell'][7:].upper() if c['cell'][7:] != '90' else '90'} | {c['noise']:g} | {c['tp']:.3f} "
                     f"| {c['success_rate']:.3f} | {c['mean_steps']:.1f} | {c['episodes']} |")
    if summary.get("physics"):
        from gsr_sym.bench.runner import _physics_tables

        lines += [""] + _physics_tables(summary["physics"])
    return "\n".join(lines) + "\n"


def run_libero(policy: str, folder: str | Path, *, trials: int = 1, noise: Sequence[float] = (0.0,),
               out: str | Path = "results/libero", base_seed: int = 0, max_steps: int | None = None,
               tasks: Sequence[LiberoTask] | None = None, physics: bool = False) -> dict[str, Any]:
    """Run ``policy`` on every task of ``folder``; writes episodes.jsonl, summary.json and table.md.

    ``physics=True`` runs each episode in pybullet and appends it to ``episodes.partial.jsonl`` as
    it ends (a physics run is long); the summary gains the per-cell and per-cause physics tables."""
    todo = list(tasks) if tasks is not None else load_tasks(folder)
    settings = {"policy": policy, "suite": "libero", "folder": str(folder), "trials": trials, "noise": list(noise),
                "base_seed": base_seed, "tasks": len(todo), "max_steps": max_steps,
                "weakened": sum(t.weakened for t in todo),
                "domain": ", ".join(sorted({t.imported.domain for t in todo})) or "household"}
    if physics:
        settings["physics"] = True
    episodes = []
    partial = None
    if physics:
        Path(out).mkdir(parents=True, exist_ok=True)
        partial = open(Path(out) / "episodes.partial.jsonl", "w", encoding="utf-8")
    try:
        for r in noise:
            for t in todo:
                for k in range(trials):
                    e = run_episode(t, k, r, policy, base_seed, max_steps, physics=physics)
                    episodes.append(e)
                    if partial is not None:
                        partial.write(json.dumps(e.to_dict()) + "\n")
                        partial.flush()
    finally:
        if partial is not None:
            partial.close()
    summary = write_run(out, episodes, summarize(episodes, settings), markdown_table)
    if partial is not None:
        (Path(out) / "episodes.partial.jsonl").unlink(missing_ok=True)
    return summary


def write_run(out: str | Path, episodes: Sequence[Any], summary: dict[str, Any], table) -> dict[str, Any]:
    """A suite's run folder: episodes.jsonl, summary.json and ``table(summary)`` as table.md."""
    from gsr_sym._io import write_atomic

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / "episodes.jsonl", "".join(json.dumps(e.to_dict()) + "\n" for e in episodes))
    write_atomic(out / "summary.json", json.dumps(summary, indent=1) + "\n")
    write_atomic(out / "table.md", table(summary))
    return summary


__all__ = ["LEVELS", "LiberoTask", "load_tasks", "make", "markdown_table", "run_episode", "run_libero", "summarize",
           "write_run"]
