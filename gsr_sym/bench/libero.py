"""A LIBERO suite for the bench: tasks from a folder of BDDL files, run by any bench policy.

``load_tasks(folder)`` imports every ``*.bddl`` under ``folder`` (:mod:`gsr_sym.bddl`) as a
:class:`LiberoTask`, which has what :class:`gsr_sym.bench.env.GSREnv` and the policies read from a
GSR-Bench task (``id``, ``cell``, ``instruction``, ``goal``, ``graph``, ``problem()``). The cell is
``libero-<level>``, the level read from LIBERO's folder names (``libero_object`` → ``object``,
``libero_spatial`` → ``spatial``, ``libero_goal`` → ``goal``, ``libero_10`` → ``long``,
``libero_90`` → ``90``), so the paper's LIBERO columns come out of :func:`run_libero`.
"""

from __future__ import annotations

import json
import statistics
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

from gsr_sym.bddl import Imported, import_task, read_bddl
from gsr_sym.compile import Problem, compile_graph
from gsr_sym.scene_graph import SceneGraph, from_dict

LEVELS = {"libero_object": "object", "libero_spatial": "spatial", "libero_goal": "goal", "libero_10": "long",
          "libero_90": "90"}
#: Column order of the tables (the paper's LIBERO columns first).
ORDER = ("object", "spatial", "goal", "long", "90")


@dataclass(frozen=True, eq=False)
class LiberoTask:
    """One imported BDDL task: ``id`` is ``libero-<level>-<nn>`` (files sorted by name), ``name`` the file stem."""

    id: str
    cell: str
    name: str
    graph: SceneGraph
    goal: str
    instruction: str
    weakened: bool
    imported: Imported

    @property
    def suite(self) -> str:
        return "libero"

    @property
    def domain(self) -> str:
        """The domain the task was imported onto (the bench's policies plan and act over it)."""
        return self.imported.domain

    @property
    def level(self) -> str:
        return self.cell.split("-", 1)[1]

    def problem(self, domain: str | None = None) -> Problem:
        """The task compiled over ``domain`` (default: the one it was imported onto)."""
        return compile_graph(self.graph, domain or self.imported.domain, goal=self.goal,
                             instruction=self.instruction or None, name=self.id)


def level_of(folder: Path) -> str:
    """A LIBERO folder name as a level (``libero_goal`` → ``goal``); other names are kept, lowercased."""
    return LEVELS.get(folder.name, folder.name.lower().replace("_", "-") or "tasks")


def load_tasks(folder: str | Path, *, domain: str = "household") -> list[LiberoTask]:
    """Every BDDL file under ``folder`` as a task (sorted by level, then file name).

    Raises:
        BddlError: naming the file, line and column of the first file that cannot be imported.
    """
    root = Path(folder)
    by_level: dict[str, list[Path]] = {}
    for path in sorted(root.rglob("*.bddl")):
        by_level.setdefault(level_of(path.parent), []).append(path)
    tasks = []
    for level in sorted(by_level, key=lambda lv: (ORDER.index(lv) if lv in ORDER else len(ORDER), lv)):
        for i, path in enumerate(by_level[level]):
            im = import_task(read_bddl(path), domain)
            tid = f"libero-{level}-{i:02d}"
            tasks.append(LiberoTask(tid, f"libero-{level}", path.stem, from_dict(im.scene, source=str(path)),
                                    im.goal, im.instruction, im.weakened, im))
    return tasks


def make(task: LiberoTask, *, noise: float = 0.0, max_steps: int | None = None, physics: bool = False):
    """The text environment of one LIBERO task (the GSR-Bench environment, unchanged)."""
    from gsr_sym.bench.env import GSREnv

    return GSREnv(task, noise=noise, max_steps=max_steps, physics=physics)  # type: ignore[arg-type]


def run_episode(task: LiberoTask, trial: int, noise: float, policy: str, base_seed: int = 0,
                max_steps: int | None = None):
    """One episode of a bench policy on a LIBERO task, as the bench runner's :class:`Episode`."""
    from gsr_sym.bench.policies import make_policy
    from gsr_sym.bench.runner import Episode

    env = make(task, noise=noise, max_steps=max_steps)
    pol = make_policy(policy, seed=base_seed + trial)
    obs, info = env.reset(seed=base_seed + trial)
    pol.reset(env.task, obs, info)
    reports, ended = [], False
    while True:
        obs, _, terminated, truncated, info = env.step(pol.act(obs, info))
        reports.append(info["report"])
        if terminated or truncated:
            ended = terminated
            break
    return Episode(task.id, task.cell, trial, noise, policy, info["progress"], info["success"], info["steps"],
                   ended, getattr(pol, "replans", None), tuple(reports))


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
    return {"settings": settings, "cells": cells}


def markdown_table(summary: dict[str, Any]) -> str:
    s = summary["settings"]
    lines = [f"# LIBERO (symbolic, {s.get('domain', 'household')} domain): {s['policy']}", "",
             f"{s['tasks']} tasks × {s['trials']} trial(s), base seed {s['base_seed']}; "
             f"{s.get('weakened', 0)} task(s) with a goal weakened (see the import reports).", "",
             "| level | noise | TP | success | mean steps | episodes |", "|---|---:|---:|---:|---:|---:|"]
    for c in summary["cells"].values():
        lines.append(f"| {c['cell'][7:].upper() if c['cell'][7:] != '90' else '90'} | {c['noise']:g} | {c['tp']:.3f} "
                     f"| {c['success_rate']:.3f} | {c['mean_steps']:.1f} | {c['episodes']} |")
    return "\n".join(lines) + "\n"


def run_libero(policy: str, folder: str | Path, *, trials: int = 1, noise: Sequence[float] = (0.0,),
               out: str | Path = "results/libero", base_seed: int = 0, max_steps: int | None = None,
               tasks: Sequence[LiberoTask] | None = None) -> dict[str, Any]:
    """Run ``policy`` on every task of ``folder``; writes episodes.jsonl, summary.json and table.md."""
    from gsr_sym._io import write_atomic

    todo = list(tasks) if tasks is not None else load_tasks(folder)
    settings = {"policy": policy, "suite": "libero", "folder": str(folder), "trials": trials, "noise": list(noise),
                "base_seed": base_seed, "tasks": len(todo), "max_steps": max_steps,
                "weakened": sum(t.weakened for t in todo),
                "domain": ", ".join(sorted({t.imported.domain for t in todo})) or "household"}
    episodes = [run_episode(t, k, r, policy, base_seed, max_steps) for r in noise for t in todo for k in range(trials)]
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / "episodes.jsonl", "".join(json.dumps(e.to_dict()) + "\n" for e in episodes))
    summary = summarize(episodes, settings)
    write_atomic(out / "summary.json", json.dumps(summary, indent=1) + "\n")
    write_atomic(out / "table.md", markdown_table(summary))
    return summary


__all__ = ["LEVELS", "LiberoTask", "load_tasks", "make", "markdown_table", "run_episode", "run_libero", "summarize"]
