"""A task from any source: a scene graph, a goal over its ids, the words of the instruction.

What the environment (:class:`gsr_sym.env.gym_env.GSREnv`) and the policies read of a task is
``id``, ``cell``, ``instruction``, ``goal``, ``domain`` and ``problem()``; a GSR-Bench
:class:`~gsr_sym.tasks.generate.Task` and a LIBERO task have them, and so does a
:class:`SceneTask`.  A new task source is a function that returns such tasks
(docs/architecture.md).

>>> from gsr_sym.tasks.scene_task import load_scene_task
>>> t = load_scene_task("problems/examples/closed_box.scene.json",
...                     "(forall (?x - cube) (imply (has-color ?x red) (inside ?x red_box)))")
>>> t.id, t.problem().goal is not None
('closed_box', True)
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from gsr_sym.compile import Problem, compile_graph
from gsr_sym.scene_graph import SceneGraph, load


@dataclass(frozen=True, eq=False)
class SceneTask:
    """One task: ``graph`` with ``goal`` (a PDDL formula over its ids) on ``domain``."""

    id: str
    graph: SceneGraph
    goal: str
    instruction: str = ""
    cell: str = "custom"
    domain: str = "gsr"

    def problem(self, domain: str | None = None) -> Problem:
        """The task compiled over ``domain`` (default: its own)."""
        return compile_graph(self.graph, domain or self.domain, goal=self.goal, instruction=self.instruction,
                             name=self.id)


def load_scene_task(scene: str | Path, goal: str, *, instruction: str = "", task_id: str | None = None,
                    cell: str = "custom", domain: str = "gsr") -> SceneTask:
    """A :class:`SceneTask` from a scene-graph file (read and checked as ``gsr-sym check`` does);
    its id defaults to the file's name without ``.scene.json``."""
    path = Path(scene)
    tid = task_id or path.name.removesuffix(".json").removesuffix(".scene")
    return SceneTask(tid, load(path), goal, instruction, cell, domain)


__all__ = ["SceneTask", "load_scene_task"]
