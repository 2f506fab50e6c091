"""LIBERO tasks from a folder of BDDL files (a task source; the bench runs them, :mod:`gsr_sym.bench.libero`).

``load_tasks(folder)`` imports every ``*.bddl`` under ``folder`` (:mod:`gsr_sym.bddl`) as a
:class:`LiberoTask`, which has what :class:`gsr_sym.env.gym_env.GSREnv` and the policies read from a
GSR-Bench task (``id``, ``cell``, ``instruction``, ``goal``, ``graph``, ``problem()``). The cell is
``libero-<level>``, the level read from LIBERO's folder names (``libero_object`` → ``object``,
``libero_spatial`` → ``spatial``, ``libero_goal`` → ``goal``, ``libero_10`` → ``long``,
``libero_90`` → ``90``), so the paper's LIBERO columns come out of :func:`gsr_sym.bench.libero.run_libero`.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from gsr_sym.bddl import Imported, import_task, read_bddl
from gsr_sym.compile import Problem, compile_graph
from gsr_sym.scene_graph import SceneGraph, from_dict

LEVELS = {"libero_object": "object", "libero_spatial": "spatial", "libero_goal": "goal", "libero_10": "long",
          "libero_90": "90"}
#: Column order of the tables (the paper's LIBERO columns first).
ORDER = ("object", "spatial", "goal", "long", "90")


class ImportedTask:
    """What a task imported from BDDL (LIBERO, BEHAVIOR) adds to its fields ``graph``, ``goal``,
    ``instruction``, ``id`` and ``imported``: its domain and its problem."""

    __slots__ = ()

    @property
    def domain(self) -> str:
        """The domain the task was imported onto (the bench's policies plan and act over it)."""
        return self.imported.domain  # type: ignore[attr-defined]

    def problem(self, domain: str | None = None) -> Problem:
        """The task compiled over ``domain`` (default: the one it was imported onto)."""
        return compile_graph(self.graph, domain or self.domain, goal=self.goal,  # type: ignore[attr-defined]
                             instruction=self.instruction or None, name=self.id)  # type: ignore[attr-defined]


@dataclass(frozen=True, eq=False)
class LiberoTask(ImportedTask):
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
    def level(self) -> str:
        return self.cell.split("-", 1)[1]


def level_of(folder: Path) -> str:
    """A LIBERO folder name as a level (``libero_goal`` → ``goal``); other names are kept, lowercased."""
    return LEVELS.get(folder.name, folder.name.lower().replace("_", "-") or "tasks")


def load_tasks(folder: str | Path, *, domain: str = "household", allow_weakened: bool | None = None) -> list[LiberoTask]:
    """Every BDDL file under ``folder`` as a task (sorted by level, then file name).

    A weakened goal is refused over the household domain and kept (``LiberoTask.weakened``, counted in
    the tables) over another (``gsr``, which has no regions), unless ``allow_weakened`` says otherwise.

    Raises:
        BddlError: naming the file, line and column of the first file that cannot be imported.
    """
    if allow_weakened is None:
        allow_weakened = domain != "household"
    root = Path(folder)
    by_level: dict[str, list[Path]] = {}
    for path in sorted(root.rglob("*.bddl")):
        by_level.setdefault(level_of(path.parent), []).append(path)
    tasks = []
    for level in sorted(by_level, key=lambda lv: (ORDER.index(lv) if lv in ORDER else len(ORDER), lv)):
        for i, path in enumerate(by_level[level]):
            im = import_task(read_bddl(path), domain, allow_weakened=allow_weakened)
            tid = f"libero-{level}-{i:02d}"
            tasks.append(LiberoTask(tid, f"libero-{level}", path.stem, from_dict(im.scene, source=str(path)),
                                    im.goal, im.instruction, im.weakened, im))
    return tasks



__all__ = ["LEVELS", "ORDER", "ImportedTask", "LiberoTask", "load_tasks"]
