"""Evaluation sets beside the frozen 180: a **dev** set for every choice of the recipe, and a second
**test** set (``test2``) to check that the frozen numbers are not an accident of its 20 seeds.

=========  ======================================================================================
set        what it is
=========  ======================================================================================
frozen     the 180 GSR-Bench tasks (seeds 0-19 of every cell): run once, for the final table
dev        20 generated tasks per cell from seed 100 up: every recipe choice is made on these
test2      20 generated tasks per cell from seed 200 up: reported beside the frozen 180
=========  ======================================================================================

A generated task's id is ``<cell>-<seed>`` (``sod-easy-104``), which :func:`gsr_sym.tasks.load_task`
generates.  A seed is skipped when its scene has the content of a frozen scene, of a scene of the
recipe's training sets (:data:`TRAINING`, the data engine's :func:`~gsr_sym.data.trajectories.scene_task`)
or of a scene already taken, so the three sets and the training scenes are disjoint by content, not
only by seed.

Each set's file (``problems/splits/<set>.json``, written by ``python -m gsr_sym.train.splits``)
keeps per task its content hash, the length of its plan (Fast Downward's ``lama-first``; in GCG the
optimal search, 10 s, where it finds a shorter one: the step budget is ``2 x length + 10``, the frozen tasks' rule) and its **distance
to the nearest training scene** of the same cell: how many objects' scene lines differ (the compact
lines of :func:`gsr_sym.prompt.compact_lines`, as multisets; an object moved or recoloured is one
line out and one in, distance 1).  ``frozen.json`` has the distances of the 180.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

#: the first seed of each generated set
FIRST = {"dev": 100, "test2": 200}
PER_CELL = 20
#: the training sets of the CPU recipe (train/experiment.py's DATA_FOLDERS): (dataset seed, scenes, cells)
TRAINING: tuple[tuple[int, int, tuple[str, ...]], ...] = ((0, 1000, ()), (1, 400, ("sod-easy", "sas-simple")))
OPT_TIMEOUT = 10.0


def folder() -> Path:
    from gsr_sym.tasks.freeze import benchmark_dir

    return benchmark_dir().parent / "splits"


@dataclass(frozen=True, slots=True)
class Scene:
    """A scene's identity for the splits: its content hash and its compact lines (a multiset)."""

    cell: str
    hash: str
    lines: Counter

    def distance(self, other: "Scene") -> int:
        """Objects whose line differs: half the multiset symmetric difference, rounded up."""
        d = sum(((self.lines - other.lines) + (other.lines - self.lines)).values())
        return (d + 1) // 2


def scene_of(task: Any) -> Scene:
    from gsr_sym.data.trajectories import content_hash
    from gsr_sym.prompt import compact_lines

    lines = Counter(text for nid, text in compact_lines(task.graph.to_dict()) if nid is not None)
    return Scene(task.cell, content_hash(task.graph), lines)


def training_scenes(training: Sequence[tuple[int, int, tuple[str, ...]]] = TRAINING) -> list[Scene]:
    from gsr_sym.data.trajectories import scene_task

    return [scene_of(scene_task(seed, i, cells)) for seed, n, cells in training for i in range(n)]


def frozen_scenes() -> list[tuple[str, Scene]]:
    from gsr_sym.tasks import load_task, task_ids

    return [(t, scene_of(load_task(t))) for t in task_ids()]


def nearest(scene: Scene, pool: Iterable[Scene]) -> int | None:
    ds = [scene.distance(s) for s in pool if s.cell == scene.cell]
    return min(ds) if ds else None


def choose(name: str, taken: set[str], cells: Sequence[str] | None = None, per_cell: int = PER_CELL) -> list[tuple[str, Scene]]:
    """The task ids of set ``name``: per cell the first ``per_cell`` seeds from :data:`FIRST` up whose
    content is in none of ``taken`` (hashes of the frozen, training and already chosen scenes);
    the chosen hashes are added to ``taken``."""
    from gsr_sym.tasks import CELLS, generate, task_id

    out = []
    for cell in cells or CELLS:
        seed, got = FIRST[name], 0
        while got < per_cell:
            s = scene_of(generate(cell, seed))
            if s.hash not in taken:
                taken.add(s.hash)
                out.append((task_id(cell, seed), s))
                got += 1
            seed += 1
    return out


def plan_length(task_id: str) -> tuple[int | None, str]:
    """(length, planner) of the task's plan: Fast Downward's ``lama-first``, and for GCG (where its plans
    can be longer than optimal on the frozen tasks) the optimal search within OPT_TIMEOUT when it is shorter."""
    from gsr_sym.planning import solve_with_driver
    from gsr_sym.tasks import load_task

    problem = load_task(task_id).problem()
    r = solve_with_driver(problem, timeout=60.0)
    best = (r.length, "fast-downward") if r.solved else (None, r.status)
    if task_id.startswith("gcg-"):
        o = solve_with_driver(problem, alias="seq-opt-lmcut", timeout=OPT_TIMEOUT)
        if o.solved and (best[0] is None or o.length <= best[0]):
            best = (o.length, "fast-downward-opt")
    return best


def build(progress: bool = True) -> dict[str, dict[str, Any]]:
    """Every set's file content (deterministic: the same code gives the same bytes)."""
    train = training_scenes()
    frozen = frozen_scenes()
    taken = {s.hash for s in train} | {s.hash for _, s in frozen}
    files: dict[str, dict[str, Any]] = {
        "frozen": {"set": "frozen", "training": [list(t) for t in TRAINING],
                   "tasks": [{"id": t, "hash": s.hash, "nearest_training": nearest(s, train)} for t, s in frozen]}}
    for name in FIRST:
        chosen = choose(name, taken)
        rows = []
        for i, (tid, s) in enumerate(chosen):
            length, planner = plan_length(tid)
            rows.append({"id": tid, "hash": s.hash, "optimal_length": length, "planner": planner,
                         "nearest_training": nearest(s, train)})
            if progress:
                print(f"\r{name}: {i + 1}/{len(chosen)} {tid} {length}", end="", file=sys.stderr, flush=True)
        if progress:
            print(file=sys.stderr)
        files[name] = {"set": name, "first_seed": FIRST[name], "per_cell": PER_CELL, "opt_timeout": OPT_TIMEOUT,
                       "training": [list(t) for t in TRAINING], "tasks": rows}
    return files


def load_split(name: str) -> list[dict[str, Any]]:
    """The rows of ``problems/splits/<name>.json`` (``frozen``, ``dev`` or ``test2``)."""
    from gsr_sym.errors import GsrError

    path = folder() / f"{name}.json"
    if name not in ("frozen", *FIRST) or not path.is_file():
        raise GsrError(f"no evaluation set '{name}'; sets: frozen, {', '.join(FIRST)}", where=str(path))
    return json.loads(path.read_text(encoding="utf-8"))["tasks"]


def split_ids(name: str) -> list[str]:
    """The task ids of a set, frozen included."""
    if name == "frozen":
        from gsr_sym.tasks import task_ids

        return list(task_ids())
    return [r["id"] for r in load_split(name)]


def distance_table(names: Sequence[str] = ("frozen", "dev", "test2")) -> str:
    """Per cell and set: the nearest-training-scene distances (min / median / max, and how many are
    0 or 1 object away), as a markdown table."""
    import statistics

    from gsr_sym.tasks import CELLS

    lines = ["| cell | " + " | ".join(f"{n}: min / median / max (≤ 1 object away)" for n in names) + " |",
             "|---|" + "---|" * len(names)]
    data = {n: load_split(n) for n in names}
    for cell in CELLS:
        row = []
        for n in names:
            ds = [r["nearest_training"] for r in data[n] if r["id"].rsplit("-", 1)[0] == cell]
            ds = [d for d in ds if d is not None]
            row.append(f"{min(ds)} / {statistics.median(ds):g} / {max(ds)} ({sum(d <= 1 for d in ds)})" if ds else "–")
        lines.append(f"| {cell} | " + " | ".join(row) + " |")
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m gsr_sym.train.splits", description=__doc__.splitlines()[0])
    p.add_argument("--out", default=None, help="folder of the set files (default: problems/splits)")
    p.add_argument("--table", action="store_true", help="print the distance table of the written files")
    args = p.parse_args(argv)
    if args.table:
        print(distance_table(), end="")
        return 0
    from gsr_sym._io import write_atomic

    out = Path(args.out) if args.out else folder()
    out.mkdir(parents=True, exist_ok=True)
    for name, content in build().items():
        write_atomic(out / f"{name}.json", json.dumps(content, indent=1) + "\n")
    print(f"wrote {', '.join(f'{n}.json' for n in ('frozen', *FIRST))} under {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
