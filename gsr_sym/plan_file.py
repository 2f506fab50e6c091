"""``plan.json``: a domain, an initial scene graph, a goal and a plan, in one file.

::

    {
      "name": "stack_chairs",                       # optional
      "description": "…",                           # optional
      "domain": "gsr",                              # a name in domains/ or a path (default gsr)
      "scene": "stack_chairs.scene.json",           # a path (relative to this file) or an inline graph
      "goal": {"instruction": "Stack the chairs.",  # text, optional
               "pddl": "(and (ontop yellow_chair purple_chair) …)"},   # the formal goal
      "plan": ["pick yellow_chair", {"action": "place_on", "args": ["purple_chair"]}, "END"],
      "mode": "continue"                            # or "stop"; optional
    }

``goal`` may also be a bare PDDL string.  Unknown fields are errors.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gsr_sym._suggest import did_you_mean
from gsr_sym.compile import Problem, compile_graph
from gsr_sym.errors import GsrError, PlanFormatError
from gsr_sym.resources import resolve_domain
from gsr_sym.scene_graph import SceneGraph, from_dict, load

_KEYS = {"name", "description", "domain", "scene", "goal", "plan", "mode"}
MAX_BYTES = 64 * 1024 * 1024
MAX_STEPS = 100_000


@dataclass(frozen=True, eq=False)
class PlanFile:
    name: str
    description: str
    problem: Problem
    plan: tuple[str | dict, ...]
    mode: str
    path: Path | None

    @property
    def graph(self) -> SceneGraph:
        return self.problem.graph


def _where(source: str, field: str) -> str:
    return f"{source}: {field}"


def plan_from_dict(data: Any, *, base: Path | None = None, source: str = "plan",
                   max_steps: int = MAX_STEPS) -> PlanFile:
    """Read a plan object (see the module doc).

    Raises:
        PlanFormatError: naming the field at fault; scene-graph, domain and goal
            errors pass through with their own location.
    """
    if not isinstance(data, dict):
        raise PlanFormatError("a plan file is a JSON object with 'scene', 'goal' and 'plan'", where=source)
    for k in data:
        if k not in _KEYS:
            raise PlanFormatError(f"unknown field '{k}'{did_you_mean(k, _KEYS)}", where=source)
    for k in ("scene", "plan"):
        if k not in data:
            raise PlanFormatError(f"missing field '{k}'", where=source)
    domain = data.get("domain", "gsr")
    if not isinstance(domain, str):
        raise PlanFormatError("'domain' must be a domain name or a path", where=_where(source, "domain"))
    try:
        bundle = resolve_domain(domain, base=base)
    except GsrError as exc:
        raise type(exc)(exc.message, where=_where(source, "domain") + (f" ({exc.where})" if exc.where else "")) from None
    scene = data["scene"]
    if isinstance(scene, str):
        path = Path(scene)
        if not path.is_absolute() and base is not None:
            path = base / path
        graph = load(path)
    elif isinstance(scene, dict):
        graph = from_dict(scene, source=_where(source, "scene"))
    else:
        raise PlanFormatError("'scene' must be a path or an inline scene graph", where=_where(source, "scene"))
    goal = data.get("goal")
    instruction = pddl = None
    if isinstance(goal, str):
        pddl = goal
    elif isinstance(goal, dict):
        for k in goal:
            if k not in ("instruction", "pddl"):
                raise PlanFormatError(f"unknown field '{k}'{did_you_mean(k, ['instruction', 'pddl'])}",
                                      where=_where(source, "goal"))
        instruction, pddl = goal.get("instruction"), goal.get("pddl")
        if instruction is not None and not isinstance(instruction, str):
            raise PlanFormatError("'instruction' must be text", where=_where(source, "goal.instruction"))
        if pddl is not None and not isinstance(pddl, str):
            raise PlanFormatError("'pddl' must be a PDDL formula as text", where=_where(source, "goal.pddl"))
    elif goal is not None:
        raise PlanFormatError("'goal' must be a PDDL string or {'instruction', 'pddl'}", where=_where(source, "goal"))
    plan = data["plan"]
    if not isinstance(plan, list):
        raise PlanFormatError("'plan' must be a list of commands", where=_where(source, "plan"))
    if len(plan) > max_steps:
        raise PlanFormatError(f"the plan has {len(plan)} steps; the limit is {max_steps}", where=_where(source, "plan"))
    for i, step in enumerate(plan):
        if not isinstance(step, (str, dict)):
            raise PlanFormatError(f"a step is a command string or {{'action', 'args'}}, got {json.dumps(step)[:40]}",
                                  where=_where(source, f"plan[{i}]"))
    mode = data.get("mode", "continue")
    if mode not in ("continue", "stop"):
        raise PlanFormatError(f"'mode' must be 'continue' or 'stop', got {mode!r}", where=_where(source, "mode"))
    name = data.get("name", "plan")
    if not isinstance(name, str):
        raise PlanFormatError("'name' must be text", where=_where(source, "name"))
    try:
        problem = compile_graph(graph, bundle, goal=pddl, instruction=instruction, name=name or "task")
    except GsrError as exc:
        if exc.where and exc.where.startswith("goal"):
            raise type(exc)(exc.message, where=_where(source, "goal.pddl")) from None
        raise
    return PlanFile(name, str(data.get("description", "")), problem, tuple(plan), mode, None)


def load_plan(path: str | Path, *, max_steps: int = MAX_STEPS) -> PlanFile:
    """Read and compile a ``plan.json`` file.

    Raises:
        PlanFormatError: unreadable, too large, not JSON (with line and column) or malformed.
    """
    p = Path(path)
    try:
        size = p.stat().st_size
        if size > MAX_BYTES:
            raise PlanFormatError(f"the file is {size / 1e6:.1f} MB; the limit is {MAX_BYTES / 1e6:.0f} MB",
                                  where=str(p))
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise PlanFormatError(f"cannot read: {exc.strerror}", where=str(p)) from None
    except UnicodeDecodeError:
        raise PlanFormatError("not UTF-8 text", where=str(p)) from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        raise PlanFormatError(f"invalid JSON: {exc.msg} (line {exc.lineno}, column {exc.colno})", where=str(p)) from None
    except RecursionError:
        raise PlanFormatError("invalid JSON: nested too deeply", where=str(p)) from None
    pf = plan_from_dict(data, base=p.parent, source=str(p), max_steps=max_steps)
    from dataclasses import replace

    return replace(pf, path=p)
