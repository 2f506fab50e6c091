"""Task sources: the GSR-Bench generator and its frozen 180 tasks, the asset catalogue, the task
families' goal verifiers, and LIBERO/BEHAVIOR tasks imported from BDDL (:mod:`gsr_sym.tasks.libero`).

A task source answers one question: *what is the scene and what is the goal?*  Nothing here runs a
policy or steps an environment (those are :mod:`gsr_sym.env` and :mod:`gsr_sym.bench`).

>>> from gsr_sym.tasks import load_task, task_ids
>>> len(task_ids()), load_task("sod-easy-00").instruction[:18]
(180, 'Pick up all cubes ')
"""

from __future__ import annotations

import functools
import json

from gsr_sym.tasks.freeze import load_task
from gsr_sym.tasks.scene_task import SceneTask, load_scene_task
from gsr_sym.tasks.generate import CELLS, LEVELS, SEEDS_PER_CELL, SUITES, Task, UnknownCell, generate, task_id


def task_ids(suite: str | None = None, level: str | None = None, *, seeds: int = SEEDS_PER_CELL) -> list[str]:
    """The frozen task ids, optionally of one suite and/or level (``suite="all"`` = every suite)."""
    cells = select_cells(suite, level)
    return [task_id(c, s) for c in cells for s in range(seeds)]


def select_cells(suite: str | None = None, level: str | None = None) -> tuple[str, ...]:
    from gsr_sym._suggest import did_you_mean

    suites = SUITES if suite in (None, "all") else (suite,)
    for s in suites:
        if s not in SUITES:
            raise UnknownCell(f"unknown suite '{s}'{did_you_mean(s, SUITES)}; suites: {', '.join(SUITES)}")
    cells = tuple(c for c in CELLS if c.split("-")[0] in suites and (level in (None, "all") or c.endswith(f"-{level}")))
    if not cells:
        known = sorted({lvl for s in suites for lvl in LEVELS[s]})
        raise UnknownCell(f"no cell has level '{level}'{did_you_mean(level or '', known)}; levels: {', '.join(known)}")
    return cells


@functools.lru_cache(maxsize=1)
def optimal_lengths() -> dict[str, int]:
    """Optimal plan lengths per task id, from ``problems/gsr-bench/baselines.json`` (empty if absent)
    and the generated evaluation sets' ``problems/splits/{dev,test2}.json``;
    where Fast Downward's optimal search timed out, the shortest verified plan any planner found."""
    from gsr_sym.tasks.freeze import benchmark_dir

    path = benchmark_dir() / "baselines.json"
    if not path.is_file():
        return {}
    data = json.loads(path.read_text(encoding="utf-8"))
    best: dict[str, int] = {}
    for r in data.get("runs", []):  # the shortest verified plan, where the optimal search timed out
        if r.get("status") == "solved" and r.get("verified") and r.get("length") is not None:
            best[r["task"]] = min(best.get(r["task"], r["length"]), r["length"])
    best.update({k: v for k, v in data.get("optimal_length", {}).items() if v is not None})
    # the generated evaluation sets (gsr_sym/train/splits.py): the same budget rule for their tasks
    for name in ("dev", "test2"):
        split = benchmark_dir().parent / "splits" / f"{name}.json"
        if split.is_file():
            for row in json.loads(split.read_text(encoding="utf-8")).get("tasks", []):
                if row.get("optimal_length") is not None:
                    best.setdefault(row["id"], row["optimal_length"])
    return best


__all__ = ["CELLS", "LEVELS", "SEEDS_PER_CELL", "SUITES", "SceneTask", "Task", "UnknownCell", "generate", "load_scene_task",
           "load_task", "optimal_lengths", "select_cells", "task_id", "task_ids"]
