"""The sample kinds and their labels, computed by the verifier from a sample's own scene.

=====================  ==========================================  ==============================
kind                   input                                       label
=====================  ==========================================  ==============================
``grounding``          a text description of SG                    SG (its text form)
``world_model``        (SG_t, A_t)                                 ΔSG of the step
``forward``            (SG_t, SG_t+n), n >= 1                      the actions between them
``planning``           (SG_t, instruction)                         the next action A_t (or END)
``goal``               (SG_t, instruction)                         SG_goal (one of 4 end-state forms)
``precondition``       (SG_t, an inapplicable action)              the unmet preconditions, why
=====================  ==========================================  ==============================

:func:`compute` is the one place a label is made.  Generation calls it on the scene JSON it
writes into the sample, and ``gsr-sym datagen --check`` calls it again on the sample read back,
so a sample on disk is exactly what the verifier says about its own scene, goal and actions.
"""

from __future__ import annotations

import functools
import hashlib
import json
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from gsr_sym.compile import Problem, compile_graph
from gsr_sym.data.augment import END_STATES, describe, edge_sentence
from gsr_sym.delta import diff
from gsr_sym.errors import GsrError
from gsr_sym.pddl.formula import holds
from gsr_sym.render import render
from gsr_sym.scene_graph import SceneGraph, from_dict
from gsr_sym.verify import Verifier

KINDS = ("grounding", "world_model", "forward", "planning", "goal", "precondition")

SYSTEM = {
    "grounding": "You turn a description of a robot's scene into its scene graph: objects, relations, robot.",
    "world_model": "You are a robot's world model. Given the scene graph and an action, predict how the scene "
                   "graph changes (ΔSG: added and removed edges, state and gripper changes).",
    "forward": "Given the scene graph before and after, name the robot actions that lead from one to the other, "
               "one per line.",
    "planning": "You control a robot arm by reasoning over a scene graph. Reply with the next action only: "
                "pick X, place on X, place inside X, open X, close X, turn on X, turn off X, or END when the "
                "task is done.",
    "goal": "Given the scene graph and an instruction, describe the scene graph once the task is done.",
    "precondition": "Given the scene graph and an action, say whether the robot can execute it and, if not, "
                    "which preconditions fail and why.",
}
_END_ASK = {"graph": "Give the whole goal scene graph.",
            "delta": "Give the change from the current scene graph to the goal (ΔSG).",
            "edges": "List the relations of the goal scene graph, one per line.",
            "sentences": "Describe the goal scene in sentences."}


class LabelError(GsrError):
    """A sample whose label the verifier does not confirm."""


@dataclass(frozen=True, eq=False)
class Compiled:
    graph: SceneGraph
    problem: Problem
    verifier: Verifier
    #: final states of action sequences already run on this scene (the variants of a base share them)
    runs: dict = field(default_factory=dict)


@functools.lru_cache(maxsize=512)
def compiled(scene_json: str, goal: str | None) -> Compiled:
    """The scene of a sample (its JSON text) compiled with its goal; cached."""
    from gsr_sym._io import loads_json
    from gsr_sym.errors import SceneGraphError

    graph = from_dict(loads_json(scene_json, where="sample scene", error=SceneGraphError), source="sample scene")
    problem = compile_graph(graph, goal=goal)
    return Compiled(graph, problem, Verifier(problem))


def scene_json(graph: SceneGraph) -> str:
    return json.dumps(graph.to_dict(), separators=(",", ":"))


def _sg(graph: SceneGraph, seed: int) -> str:
    return render(graph, seed=seed)


def _task(instruction: str | None) -> str:
    return f"Task: {instruction}\n" if instruction else ""


def _run(c: Compiled, actions: Sequence[str]) -> frozenset:
    """Execute ``actions`` from the scene; every step must execute without any error."""
    key = tuple(actions)
    hit = c.runs.get(key)
    if hit is None:
        hit = c.runs[key] = _execute(c, key)
    return hit


def _execute(c: Compiled, actions: Sequence[str]) -> frozenset:
    state = c.problem.init
    for i, a in enumerate(actions):
        r = c.verifier.step(state, a, index=i)
        if not r.report.valid or r.report.error is not None:
            raise LabelError(f"step {i} '{a}' does not execute: {r.report.message}")
        state = r.state
    return state


def _end_state(variant: str, before: SceneGraph, after: SceneGraph, seed: int) -> str:
    if variant == "graph":
        return _sg(after, seed)
    if variant == "delta":
        return str(diff(before, after))
    robot = f"robot holding {after.holding}" if after.holding else "robot hand empty"
    if variant == "edges":
        return "\n".join([*(str(e) for e in sorted(after.edges)), robot])
    import random

    sentences = [edge_sentence(e) for e in after.edges]
    random.Random(seed).shuffle(sentences)
    sentences.append(f"the robot holds {after.holding}" if after.holding else "the robot's hand is empty")
    return " ".join(s + "." for s in sentences)


def compute(kind: str, scene: str, goal: str | None, instruction: str | None, actions: Sequence[str],
            params: dict[str, Any]) -> tuple[str, str]:
    """(user text, assistant text) of a sample, from its own scene JSON, goal, actions and
    augmentation parameters, with every claim checked by the verifier.

    Raises:
        LabelError: the label does not hold (an action does not execute, the goal is not
            reached, a 'failing' action executes …).
    """
    c = compiled(scene, goal)
    g = c.graph
    seed = int(params.get("seed", 0))
    if kind == "grounding":
        if actions:
            raise LabelError("a scene-grounding sample has no actions")
        return (f"Scene description: {describe(g, int(params['template']), seed)}\nGive the scene graph.",
                _sg(g, seed))
    if kind == "planning" and "prompt" in params:
        sg = ""
    else:
        sg = f"Scene graph:\n{_sg(g, seed)}\n"
    if kind == "world_model":
        (a,) = actions
        r = c.verifier.step(c.problem.init, a).report
        if not r.valid or r.error is not None:
            raise LabelError(f"'{a}' does not execute: {r.message}")
        return f"{sg}{_task(instruction)}Action: {a}\nPredict ΔSG.", str(r.delta)
    if kind == "forward":
        if not actions:
            raise LabelError("a forward-reasoning sample needs at least one action")
        after = c.problem.to_graph(_run(c, actions), check=False)
        return (f"Scene graph before:\n{_sg(g, seed)}\nScene graph after:\n{_sg(after, int(params['seed2']))}\n"
                f"{_task(instruction)}Which actions lead from before to after?", "\n".join(actions))
    if kind == "planning":
        state = _run(c, actions)
        if c.problem.goal is None or not holds(c.problem.goal, state):
            raise LabelError("the actions do not reach the goal")
        answer = actions[0] if actions else "END"
        if "prompt" in params:
            from gsr_sym.prompt import object_lines

            t = prompt_template(str(params["prompt"]))
            lines = t.lines(g.to_dict(), seed=seed if params.get("shuffle") else None)
            text = "\n".join(line for _, line in lines)
            # the reply in the template's form ("on table: red_cube_2\nAction: pick red_cube_2")
            return t.messages(scene=text, instruction=instruction or "")[1]["content"], \
                t.answer_text(answer, object_lines(lines))
        return f"{sg}{_task(instruction)}Next action?", answer
    if kind == "goal":
        state = _run(c, actions)
        if c.problem.goal is None or not holds(c.problem.goal, state):
            raise LabelError("the actions do not reach the goal")
        variant = END_STATES[int(params["end"])]
        return (f"{sg}{_task(instruction)}{_END_ASK[variant]}",
                _end_state(variant, g, c.problem.to_graph(state, check=False), seed))
    if kind == "precondition":
        (a,) = actions
        r = c.verifier.step(c.problem.init, a).report
        if r.valid or not r.unmet:
            raise LabelError(f"'{a}' has no unmet precondition")
        lines = [f"No: {a} cannot be executed ({r.error.value if r.error else 'invalid'})."]
        lines += [f"- {u.sentence} [unmet {u.atom}]" for u in r.unmet]
        return f"{sg}{_task(instruction)}Action: {a}\nCan the robot execute it?", "\n".join(lines)
    raise LabelError(f"unknown sample kind '{kind}'")


@functools.lru_cache(maxsize=8)
def prompt_template(name: str):
    """A policy prompt template (gsr_sym/templates) for planning samples written in its form;
    only templates whose scene form the engine can render (``compact``, ``fused``)."""
    from gsr_sym.errors import LMError
    from gsr_sym.prompt import load_template

    try:
        t = load_template(name)
    except LMError as exc:
        raise LabelError(str(exc)) from None
    if t.scene not in ("compact", "fused"):
        raise LabelError(f"template '{name}' does not use the compact or fused scene form; the engine writes only those")
    return t


def make_row(kind: str, scene: str, goal: str | None, instruction: str | None, actions: Sequence[str],
             params: dict[str, Any], meta: dict[str, Any]) -> dict[str, Any]:
    """One JSONL row: chat ``messages`` plus the columns the check and the rewards read."""
    user, assistant = compute(kind, scene, goal, instruction, actions, params)
    system = prompt_template(str(params["prompt"])).system if kind == "planning" and "prompt" in params else SYSTEM[kind]
    messages = [{"role": "system", "content": system}, {"role": "user", "content": user},
                {"role": "assistant", "content": assistant}]
    sid = hashlib.sha256(json.dumps(messages, ensure_ascii=False, separators=(",", ":")).encode()).hexdigest()[:20]
    return {"id": sid, "kind": kind, **meta, "scene": scene, "goal": goal, "instruction": instruction,
            "actions": list(actions), "params": json.dumps(params, sort_keys=True), "messages": messages}


def recheck(row: dict[str, Any]) -> str | None:
    """None when ``row`` re-verifies (same messages recomputed from its own columns), else why not."""
    try:
        from gsr_sym._io import loads_json

        params = loads_json(row["params"], where="params")
        user, assistant = compute(row["kind"], row["scene"], row.get("goal"), row.get("instruction"),
                                  row["actions"], params)
    except (GsrError, KeyError, ValueError, TypeError) as exc:
        return f"{type(exc).__name__}: {exc}"
    msgs = row.get("messages") or []
    if len(msgs) != 3 or msgs[1].get("content") != user or msgs[2].get("content") != assistant:
        return "the messages differ from the labels recomputed by the verifier"
    if row["kind"] == "planning" and not row.get("goal"):
        return "a planning sample needs its goal column"
    return None
