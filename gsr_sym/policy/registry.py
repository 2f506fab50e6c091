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

import random
from pathlib import Path
from collections.abc import Callable
from typing import Any, Protocol

from gsr_sym.actions import VERBS, VERB_TEXT
from gsr_sym.tasks.generate import Task
from gsr_sym.env.noise import observed_graph
from gsr_sym.errors import GsrError
from gsr_sym.scene_graph import Edge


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
        from gsr_sym.planning import solve_within, warm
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
            warm()  # unified-planning imported once here, so each bounded child below starts at once
            result = solve_within(problem, self.engine, timeout=self.timeout)  # grounding bounded too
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
        from gsr_sym._io import read_json

        p = Path(path)
        data = read_json(p, error=PolicyError)  # bounded, strict: a FIFO or /dev/zero is refused unread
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


def _planner(arg: str, seed: int) -> Policy:
    return PlannerPolicy(arg or "fast-downward")


def _random(arg: str, seed: int) -> Policy:
    return RandomPolicy(seed)


def _replay(arg: str, seed: int) -> Policy:
    if not arg:
        raise PolicyError("replay needs a file: replay:<path>")
    return ReplayPolicy(arg)


def _random_rank(arg: str, seed: int) -> Policy:
    from gsr_sym.policy.floors import random_rank

    return random_rank(arg, seed)


def _lookahead(arg: str, seed: int) -> Policy:
    from gsr_sym.policy.floors import lookahead

    return lookahead(arg, seed)


def _language_model(spec: str, seed: int) -> Policy:
    from gsr_sym.policy.spec import make_lm_policy

    return make_lm_policy(spec, seed=seed)


#: The policy registry: a spec's kind (before the first ':') -> factory(argument, seed).  The
#: language-model backends take the whole spec (their options follow a '?').  The bench, the
#: runner and the trainers only look policies up here (:func:`make_policy`); a new backend is one
#: entry (:func:`register_policy`, docs/architecture.md).
POLICIES: dict[str, Callable[[str, int], Policy]] = {
    "planner": _planner, "random": _random, "replay": _replay, "random-rank": _random_rank, "lookahead": _lookahead,
    "hf": _language_model, "smollm2": _language_model, "openai": _language_model,
}
#: the kinds whose factory gets the whole spec rather than what follows the ':'
_WHOLE_SPEC = {"hf", "smollm2", "openai"}
_USAGE = {"planner": "planner:<engine>", "random": "random", "replay": "replay:<file>", "random-rank": "random-rank",
          "lookahead": "lookahead:1|2", "hf": "hf:<dir>",
          "smollm2": "smollm2", "openai": "openai:<base_url>#<model>"}


def register_policy(kind: str, factory: Callable[[str, int], Policy], *, usage: str | None = None,
                    whole_spec: bool = False) -> None:
    """Add a policy backend: ``make_policy("<kind>:<argument>", seed=s)`` then returns
    ``factory(argument, s)`` (with ``whole_spec``, ``factory(spec, s)``).

    Raises:
        PolicyError: ``kind`` is taken or not a plain name.
    """
    if not kind or not all(c.isalnum() or c in "_-" for c in kind) or not kind[0].isalpha():
        raise PolicyError(f"a policy kind is a plain name, got {kind!r}")
    if kind in POLICIES:
        raise PolicyError(f"policy kind '{kind}' is taken")
    POLICIES[kind] = factory
    _USAGE[kind] = usage or f"{kind}:<argument>"
    if whole_spec:
        _WHOLE_SPEC.add(kind)


def make_policy(spec: str, *, seed: int = 0) -> Policy:
    """A policy from its spec: ``planner:<engine>``, ``random``, ``replay:<file>``, a language
    model (``hf:<dir>``, ``smollm2``, ``openai:<base_url>#<model>``, with ``?mode=…``), or a kind
    added with :func:`register_policy`."""
    kind, _, arg = spec.partition("?")[0].partition(":")
    factory = POLICIES.get(kind)
    if factory is None:
        from gsr_sym._suggest import did_you_mean

        raise PolicyError(f"unknown policy '{spec}'{did_you_mean(kind, POLICIES)}; known: "
                          + ", ".join(_USAGE[k] for k in POLICIES))
    if kind in _WHOLE_SPEC:
        return factory(spec, seed)
    return factory(spec.partition(":")[2], seed)


__all__ = ["POLICIES", "PlannerPolicy", "Policy", "PolicyError", "RandomPolicy", "ReplayPolicy", "make_policy",
           "register_policy"]
