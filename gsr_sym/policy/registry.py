"""The policy registry: a spec string -> a policy (observation -> action text).

A policy is anything with ``reset(task, observation, info)`` and
``act(observation, info) -> str``.  Built in (``make_policy(spec)``):

- ``planner:<engine>`` — plans from the current observation with a classical
  planner (``fast-downward``, ``fast-downward-opt``, ``pyperplan``), follows
  the plan while each new observation equals what its own model predicted, and
  re-plans from the observation when it does not (as under observation noise).
  The goal is the task family's formal goal, grounded once on the first
  observation.  With no plan it says END.
- ``random`` — uniform over all grounded commands (every verb on every object,
  and END); the floor every learned policy must beat.
- ``replay:<file>`` — a fixed plan per task from a JSON file
  ``{"<task id>": ["pick …", …]}`` (or a plan.json with one ``plan``), then END.
- language models (gsr_sym.policy, docs/policies.md): ``hf:<dir>``, ``smollm2`` and
  ``openai:<base_url>#<model>``, each with ``?mode=free|grammar|rank|feedback`` and options.
"""

from __future__ import annotations

import json
import random
from pathlib import Path
from typing import Any, Protocol

from gsr_sym.actions import VERBS, VERB_TEXT
from gsr_sym.tasks.generate import Task
from gsr_sym.env.noise import observed_graph
from gsr_sym.errors import GsrError
from gsr_sym.scene_graph import Edge, from_dict


class Policy(Protocol):
    def reset(self, task: Task, observation: dict[str, Any], info: dict[str, Any]) -> None: ...

    def act(self, observation: dict[str, Any], info: dict[str, Any]) -> str: ...


class PolicyError(GsrError):
    pass


class PlannerPolicy:
    def __init__(self, engine: str = "fast-downward", *, timeout: float = 60.0) -> None:
        from gsr_sym.planning import PLANNERS

        if engine not in PLANNERS:
            from gsr_sym._suggest import did_you_mean

            raise PolicyError(f"unknown planner '{engine}'{did_you_mean(engine, PLANNERS)}")
        self.engine = engine
        self.timeout = timeout
        self.replans = 0
        self._queue: list[str] = []
        self._predicted: list[tuple] = []
        self._goal: str | None = None
        self._task: Task | None = None

    def reset(self, task: Task, observation: dict[str, Any], info: dict[str, Any]) -> None:
        self._task = task
        self._goal = None
        self._predicted_last = None
        self.replans = -1
        self._plan(info)

    def _plan(self, info: dict[str, Any]) -> None:
        from gsr_sym.compile import compile_graph
        from gsr_sym.pddl.formula import to_pddl
        from gsr_sym.planning import solve
        from gsr_sym.verify import Verifier

        assert self._task is not None
        from gsr_sym.resources import resolve_domain

        self.replans += 1
        try:
            domain = getattr(self._task, "domain", "gsr")  # GSR-Bench tasks have none: gsr
            graph = observed_graph(info, resolve_domain(domain).taxonomy)
            if self._goal is None:
                p0 = compile_graph(graph, domain, goal=self._task.goal, name=self._task.id)
                self._goal = to_pddl(p0.goal) if p0.goal is not None else "(and)"
            problem = compile_graph(graph, domain, goal=self._goal, name=self._task.id)
            result = solve(problem, self.engine, timeout=self.timeout)
        except GsrError:
            return  # keep what is left of the previous plan
        if not result.solved:
            return
        verifier = Verifier(problem)
        state = verifier.initial
        predicted = []
        for cmd in result.commands:
            state = verifier.step(state, cmd).state
            predicted.append(_signature(problem.to_graph(state)))
        self._queue, self._predicted = list(result.commands), predicted

    def act(self, observation: dict[str, Any], info: dict[str, Any]) -> str:
        if "report" in info and self._predicted_last is not None:
            if _signature_of_info(info) != self._predicted_last:
                self._plan(info)
        if not self._queue:
            self._predicted_last = None
            return "END"
        self._predicted_last = self._predicted.pop(0)
        return self._queue.pop(0)

    _predicted_last: tuple | None = None


def _signature(graph) -> tuple:
    return (frozenset(e for e in graph.edges if e.relation != "beside"), graph.holding,
            frozenset((n.id, s) for n in graph.nodes for s in n.states))


def _signature_of_info(info: dict[str, Any]) -> tuple:
    g = info["graph"]
    edges = frozenset(Edge(e["source"], e["relation"], e["target"]) for e in g["edges"] if e["relation"] != "beside")
    states = frozenset((n["id"], s) for n in g["nodes"] for s in n.get("states", ()))
    return (edges, g["robot"]["holding"], states)


class RandomPolicy:
    def __init__(self, seed: int = 0) -> None:
        self.seed = seed
        self._rng = random.Random(seed)
        self._commands: list[str] = []

    def reset(self, task: Task, observation: dict[str, Any], info: dict[str, Any]) -> None:
        self._rng = random.Random(f"random-policy/{self.seed}/{task.id}")
        ids = list(observation["objects"])
        self._commands = [f"{VERB_TEXT[v]} {i}" for v in VERBS if v != "end" for i in ids] + ["END"]

    def act(self, observation: dict[str, Any], info: dict[str, Any]) -> str:
        return self._rng.choice(self._commands)


class ReplayPolicy:
    def __init__(self, path: str | Path) -> None:
        p = Path(path)
        try:
            data = json.loads(p.read_text(encoding="utf-8"))
        except (OSError, json.JSONDecodeError) as exc:
            raise PolicyError(f"cannot read the replay file: {exc}", where=str(p)) from None
        if isinstance(data, dict) and "plan" in data and isinstance(data["plan"], list):
            self._plans: dict[str, list] | None = None
            self._single: list = data["plan"]
        elif isinstance(data, dict) and all(isinstance(v, list) for v in data.values()):
            self._plans, self._single = data, []
        else:
            raise PolicyError("a replay file is {task id: [commands]} or a plan.json", where=str(p))
        self._queue: list = []

    def reset(self, task: Task, observation: dict[str, Any], info: dict[str, Any]) -> None:
        plan = self._single if self._plans is None else self._plans.get(task.id, [])
        self._queue = list(plan)

    def act(self, observation: dict[str, Any], info: dict[str, Any]) -> str:
        return self._queue.pop(0) if self._queue else "END"


def make_policy(spec: str, *, seed: int = 0) -> Policy:
    """A policy from its name: ``planner:<engine>``, ``random``, ``replay:<file>``, or a language
    model (``hf:<dir>``, ``smollm2``, ``openai:<base_url>#<model>``, with ``?mode=…``)."""
    from gsr_sym.policy.spec import is_lm_spec

    if is_lm_spec(spec):
        from gsr_sym.policy.spec import make_lm_policy

        return make_lm_policy(spec, seed=seed)
    kind, _, arg = spec.partition(":")
    if kind == "planner":
        return PlannerPolicy(arg or "fast-downward")
    if kind == "random":
        return RandomPolicy(seed)
    if kind == "replay":
        if not arg:
            raise PolicyError("replay needs a file: replay:<path>")
        return ReplayPolicy(arg)
    from gsr_sym._suggest import did_you_mean

    known = ["planner", "random", "replay", "hf", "smollm2", "openai"]
    raise PolicyError(f"unknown policy '{spec}'{did_you_mean(kind, known)}; known: planner:<engine>, random, "
                      "replay:<file>, hf:<dir>, smollm2, openai:<base_url>#<model>")


__all__ = ["PlannerPolicy", "Policy", "PolicyError", "RandomPolicy", "ReplayPolicy", "make_policy"]
