"""The frozen benchmark under ``problems/gsr-bench/``: 180 tasks as scene-graph JSON and PDDL.

Layout::

    problems/gsr-bench/index.json                 one entry per task (id, cell, seed, family, instruction, goal, files)
    problems/gsr-bench/<cell>/<task>.scene.json   the initial scene graph (with meta.roles)
    problems/gsr-bench/<cell>/<task>.pddl         the compiled PDDL problem

``write_benchmark`` regenerates it from the seeds; a test checks the result is
byte-identical to the committed files.
"""

from __future__ import annotations

import json
from collections.abc import Iterator
from pathlib import Path

from gsr_sym._io import write_atomic
from gsr_sym.tasks.generate import CELLS, SEEDS_PER_CELL, Task, generate, parse_task_id
from gsr_sym.resources import problems_dir
from gsr_sym.scene_graph import load


def benchmark_dir() -> Path:
    return problems_dir() / "gsr-bench"


def all_task_ids(cells: tuple[str, ...] = CELLS, seeds: int = SEEDS_PER_CELL) -> list[str]:
    return [f"{c}-{s:02d}" for c in cells for s in range(seeds)]


def iter_tasks(cells: tuple[str, ...] = CELLS, seeds: int = SEEDS_PER_CELL) -> Iterator[Task]:
    for c in cells:
        for s in range(seeds):
            yield generate(c, s)


def write_benchmark(root: str | Path | None = None, *, cells: tuple[str, ...] = CELLS,
                    seeds: int = SEEDS_PER_CELL) -> list[Path]:
    """Write every task's scene and PDDL problem plus ``index.json``; returns the files written."""
    root = Path(root) if root else benchmark_dir()
    written: list[Path] = []
    index = []
    for task in iter_tasks(cells, seeds):
        scene = root / task.cell / f"{task.id}.scene.json"
        pddl = root / task.cell / f"{task.id}.pddl"
        write_atomic(scene, task.graph.to_json() + "\n")
        write_atomic(pddl, task.problem().to_pddl())
        written += [scene, pddl]
        index.append({"id": task.id, "cell": task.cell, "seed": task.seed, "family": task.family.family,
                      "instruction": task.instruction, "goal": task.goal,
                      "scene": f"{task.cell}/{task.id}.scene.json", "problem": f"{task.cell}/{task.id}.pddl"})
    write_atomic(root / "index.json", json.dumps({"tasks": index}, indent=1) + "\n")
    written.append(root / "index.json")
    return written


def load_task(tid: str) -> Task:
    """A frozen task by id: its scene comes from the committed file (a task id beyond the
    frozen seeds is generated)."""
    from gsr_sym.tasks.families import family_for_cell

    cell, seed = parse_task_id(tid)
    path = benchmark_dir() / cell / f"{tid}.scene.json"
    if not path.is_file():
        return generate(cell, seed)
    graph = load(path)
    return Task(tid, cell, seed, graph, family_for_cell(cell), dict(graph.meta.get("roles", {})))
