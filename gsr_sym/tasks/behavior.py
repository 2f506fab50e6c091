"""BEHAVIOR-1K activities as bench tasks, read from the installed ``bddl`` package (a task source; the
bench runs them, :mod:`gsr_sym.bench.behavior`).

``load_tasks()`` imports each activity instance (``activity_definitions/<activity>/problemN.bddl``)
over the household domain with :mod:`gsr_sym.bddl`, categories from BEHAVIOR's knowledge base
(:mod:`gsr_sym.bddl.knowledge`).  A task whose goal the domain cannot say as written is not a task:
it is returned among the refusals with the reason (no weakened goal is ever benchmarked unless
``allow_weakened``).  Each instance has its own seed (``seed``: CRC-32 of ``<activity>/problemN``), so
an episode's randomness (noise, a policy's sampling) is tied to the instance, not to its position.
"""

from __future__ import annotations

import zlib
from dataclasses import dataclass
from pathlib import Path

from gsr_sym.bddl import BddlError, Imported, WeakenedGoal, import_task, read_bddl
from gsr_sym.bddl.knowledge import activity_files
from gsr_sym.scene_graph import SceneGraph
from gsr_sym.tasks.libero import ImportedTask


@dataclass(frozen=True, eq=False)
class BehaviorTask(ImportedTask):
    """One imported activity instance: ``id`` is ``behavior-<activity>-<n>``; the cell is ``behavior``."""

    id: str
    cell: str
    name: str  # the activity
    instance: int
    seed: int
    graph: SceneGraph
    goal: str
    instruction: str
    weakened: bool
    imported: Imported

    @property
    def suite(self) -> str:
        return "behavior"

    @property
    def level(self) -> str:
        return "behavior"


@dataclass(frozen=True, slots=True)
class Refused:
    """An activity instance that is not a task, and why (``kind``: weakened | empty | error)."""

    file: str
    kind: str
    why: str


def instance_seed(path: str | Path) -> int:
    """The seed of an activity instance: CRC-32 of ``<activity>/<file stem>`` (stable across runs)."""
    p = Path(path)
    return zlib.crc32(f"{p.parent.name}/{p.stem}".encode())


def import_file(path: str | Path, *, domain: str = "household", allow_weakened: bool = False
                ) -> BehaviorTask | Refused:
    """One activity instance as a task, or the reason it is not one."""
    p = Path(path)
    try:
        im = import_task(read_bddl(p), domain, allow_weakened=allow_weakened)
    except WeakenedGoal as exc:
        return Refused(str(p), "empty" if exc.empty else "weakened", str(exc))
    except BddlError as exc:
        return Refused(str(p), "error", str(exc))
    n = int(p.stem.removeprefix("problem")) if p.stem.removeprefix("problem").isdigit() else 0
    graph = im.graph
    assert graph is not None
    tid = f"behavior-{p.parent.name}-{n}"
    return BehaviorTask(tid, "behavior", p.parent.name, n, instance_seed(p), graph, im.goal,
                        im.instruction or p.parent.name.replace("_", " "), im.weakened, im)


def load_tasks(files: list[str | Path] | None = None, *, problems: str = "problem0.bddl", domain: str = "household",
               allow_weakened: bool = False) -> tuple[list[BehaviorTask], list[Refused]]:
    """(tasks, refusals) for ``files`` (default: every activity's ``problems`` file of the installed
    ``bddl`` package, sorted by activity)."""
    paths = [Path(f) for f in files] if files is not None else activity_files(problems)
    tasks: list[BehaviorTask] = []
    refused: list[Refused] = []
    for path in paths:
        got = import_file(path, domain=domain, allow_weakened=allow_weakened)
        (tasks if isinstance(got, BehaviorTask) else refused).append(got)  # type: ignore[arg-type]
    return tasks, refused


__all__ = ["BehaviorTask", "Refused", "import_file", "instance_seed", "load_tasks"]
