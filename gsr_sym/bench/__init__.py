"""GSR-Bench: the asset catalogue, the 180-task generator, task families, environment and runner.

>>> from gsr_sym import bench
>>> env = bench.make("sod-easy-00")
>>> obs, info = env.reset(seed=0)
>>> obs["instruction"]
'Pick up all cubes that have the same color as the box and put them inside the box.'

Gymnasium is imported only when an environment is made.
"""

from __future__ import annotations

import functools
import json
from typing import TYPE_CHECKING

from gsr_sym.bench.generate import CELLS, LEVELS, SEEDS_PER_CELL, SUITES, Task, UnknownCell, generate, task_id

if TYPE_CHECKING:
    from gsr_sym.bench.env import GSREnv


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
    """Optimal plan lengths per task id, from ``problems/gsr-bench/baselines.json`` (empty if absent);
    where Fast Downward's optimal search timed out, the shortest verified plan any planner found."""
    from gsr_sym.bench.freeze import benchmark_dir

    path = benchmark_dir() / "baselines.json"
    if not path.is_file():
        return {}
    data = json.loads(path.read_text(encoding="utf-8"))
    best: dict[str, int] = {}
    for r in data.get("runs", []):  # the shortest verified plan, where the optimal search timed out
        if r.get("status") == "solved" and r.get("verified") and r.get("length") is not None:
            best[r["task"]] = min(best.get(r["task"], r["length"]), r["length"])
    best.update({k: v for k, v in data.get("optimal_length", {}).items() if v is not None})
    return best


def make(task: str, *, noise: float = 0.0, max_steps: int | None = None, render_mode: str | None = None,
         physics: bool = False) -> "GSREnv":
    """The environment of one frozen task, e.g. ``make("sod-easy-00")``; ``physics=True`` executes
    each step in pybullet (the sim extra, docs/physics.md)."""
    from gsr_sym.bench.env import GSREnv
    from gsr_sym.bench.freeze import load_task

    t = load_task(task)
    extra = {"physics": True} if physics else {}
    return GSREnv(t, noise=noise, max_steps=max_steps, optimal_length=optimal_lengths().get(t.id),
                  render_mode=render_mode, **extra)


def make_all(suite: str | None = None, level: str | None = None, **kwargs) -> list["GSREnv"]:
    """One environment per frozen task of a suite and/or level."""
    return [make(t, **kwargs) for t in task_ids(suite, level)]


__all__ = ["CELLS", "LEVELS", "SEEDS_PER_CELL", "SUITES", "Task", "generate", "make", "make_all", "optimal_lengths",
           "select_cells", "task_ids"]
