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
import marshal
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gsr_sym._suggest import did_you_mean
from gsr_sym.compile import Problem, compile_graph
from gsr_sym.errors import GsrError, PlanFormatError, shown
from gsr_sym.resources import resolve_domain
from gsr_sym.scene_graph import SceneGraph, from_dict, load

_KEYS = {"name", "description", "domain", "scene", "goal", "plan", "mode"}
MAX_STEPS = 100_000
#: Compiled problems kept by a plan cache (oldest dropped first).
CACHE_SIZE = 256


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
                   max_steps: int = MAX_STEPS, max_bytes: int | None = None,
                   cache: dict | None = None, scene_key: Any = None) -> PlanFile:
    """Read a plan object (see the module doc).

    With ``cache`` (a dict the caller keeps), compiled problems are reused for plans on the
    same domain, scene and goal: a harness verifying many plans compiles each task once.
    ``scene_key`` is the inline scene's :func:`inline_key` when the caller already has it.

    Raises:
        PlanFormatError: naming the field at fault; scene-graph, domain and goal
            errors pass through with their own location.
    """
    if not isinstance(data, dict):
        raise PlanFormatError("a plan file is a JSON object with 'scene', 'goal' and 'plan' "
                              "(see docs/plan-file.md)", where=source)
    if "nodes" in data and "scene" not in data and "plan" not in data:
        raise PlanFormatError("this is a scene graph, not a plan file: a plan file names a scene (a path or an "
                              "inline graph), a goal and a plan (see docs/plan-file.md)", where=source)
    for k in data:
        if k not in _KEYS:
            raise PlanFormatError(f"unknown field '{shown(k)}'{did_you_mean(k, _KEYS)}", where=source)
    for k in ("scene", "plan"):
        if k not in data:
            raise PlanFormatError(f"missing field '{k}'", where=source)
    domain = data.get("domain", "gsr")
    if not isinstance(domain, str):
        raise PlanFormatError("'domain' must be a domain name or a path", where=_where(source, "domain"))
    scene = data["scene"]
    if not isinstance(scene, (str, dict)):
        raise PlanFormatError("'scene' must be a path or an inline scene graph", where=_where(source, "scene"))
    goal = data.get("goal")
    instruction = pddl = None
    if isinstance(goal, str):
        pddl = goal
    elif isinstance(goal, dict):
        for k in goal:
            if k not in ("instruction", "pddl"):
                raise PlanFormatError(f"unknown field '{shown(k)}'{did_you_mean(k, ['instruction', 'pddl'])}",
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
            raise PlanFormatError(f"a step is a command string or {{'action', 'args'}}, got {_kind(step)}",
                                  where=_where(source, f"plan[{i}]"))
    mode = data.get("mode", "continue")
    if not isinstance(mode, str) or mode not in ("continue", "stop"):
        raise PlanFormatError(f"'mode' must be 'continue' or 'stop', got {_kind(mode)}", where=_where(source, "mode"))
    name = data.get("name", "plan")
    if not isinstance(name, str):
        raise PlanFormatError("'name' must be text", where=_where(source, "name"))
    description = data.get("description", "")
    if not isinstance(description, str):
        raise PlanFormatError("'description' must be text", where=_where(source, "description"))
    key = None
    if cache is not None:
        # the name is left out: it only names the PDDL problem, and plans on one task differ in it
        key = (domain, str(base) if base is not None else None,
               scene_key if scene_key is not None and isinstance(scene, dict) else _scene_key(scene, base),
               pddl, instruction)
        problem = cache.get(key)
        if problem is not None:
            return PlanFile(name, description, problem, tuple(plan), mode, None)
    problem = _compile(domain, scene, pddl, instruction, name, base=base, source=source, max_bytes=max_bytes)
    if cache is not None:
        if len(cache) >= CACHE_SIZE:
            cache.pop(next(iter(cache)))
        cache[key] = problem
    return PlanFile(name, description, problem, tuple(plan), mode, None)


def _kind(value: Any) -> str:
    if isinstance(value, str):
        return repr(shown(value, 60))
    if isinstance(value, (list, dict)):
        return f"a {'list' if isinstance(value, list) else 'JSON object'}"
    return shown(json.dumps(value), 60)


def inline_key(scene: dict) -> Any:
    """The cache key of an inline scene graph (what :func:`plan_from_dict` keys compiled problems by)."""
    return _scene_key(scene, None)


def _scene_key(scene: str | dict, base: Path | None) -> Any:
    """What identifies a scene: the file and its version, or the inline graph's canonical JSON."""
    if isinstance(scene, str):
        path = Path(scene) if base is None or Path(scene).is_absolute() else base / scene
        try:
            st = os.stat(path)
        except (OSError, ValueError):
            return ("path", scene, None)  # compiling will report why
        return ("path", str(path), st.st_mtime_ns, st.st_size)
    # marshal (format 2: no back-references, so equal values give equal bytes) keeps JSON's types
    # apart (1, 1.0 and true differ) and is ~3x cheaper than repr; unequal values never share bytes
    try:
        return ("inline", marshal.dumps(scene, 2))
    except ValueError:  # not plain JSON values (an API caller's objects) or nested past marshal's limit
        return ("inline-repr", repr(scene))


def _compile(domain: str, scene: str | dict, pddl: str | None, instruction: str | None, name: str, *,
             base: Path | None, source: str, max_bytes: int | None) -> Problem:
    try:
        bundle = resolve_domain(domain, base=base)
    except GsrError as exc:
        raise type(exc)(exc.message, where=_where(source, "domain") + (f" ({exc.where})" if exc.where else "")) from None
    if isinstance(scene, str):
        path = Path(scene)
        if not path.is_absolute() and base is not None:
            path = base / path
        graph = load(path, max_bytes=max_bytes)
        scene_source = shown(str(path))
    else:
        scene_source = _where(source, "scene")
        graph = from_dict(scene, source=scene_source)
    try:
        return compile_graph(graph, bundle, goal=pddl, instruction=instruction, name=name or "task")
    except GsrError as exc:
        if exc.where and exc.where.startswith("goal"):
            raise type(exc)(exc.message, where=_where(source, "goal.pddl")) from None
        if exc.where is None or not exc.where.startswith(scene_source):  # a compile error names a node: add the file
            raise type(exc)(exc.message, where=scene_source + (f": {exc.where}" if exc.where else "")) from None
        raise


def load_plan(path: str | Path, *, max_steps: int = MAX_STEPS, max_bytes: int | None = None) -> PlanFile:
    """Read and compile a ``plan.json`` file (a bounded read of a regular file, strict JSON).

    Raises:
        PlanFormatError: unreadable, not a regular file, too large, not JSON (with line and
            column), a duplicate key (with its path) or malformed.
    """
    from gsr_sym._io import read_json

    p = Path(path)
    data = read_json(p, cap=max_bytes, error=PlanFormatError)
    pf = plan_from_dict(data, base=p.parent, source=shown(str(p)), max_steps=max_steps, max_bytes=max_bytes)
    from dataclasses import replace

    return replace(pf, path=p)
