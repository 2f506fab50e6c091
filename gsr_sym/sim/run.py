"""A plan in the physics, closed loop: verify each step, execute the valid ones, observe, compare.

For every step: the verifier checks the command on the current (observed) state and predicts
ΔSG; a valid step is executed by the :class:`~gsr_sym.sim.engine.Engine`; the world settles and
the scene graph is re-extracted (Algorithm 1); the observed ΔSG is compared with the prediction.
The next step is checked on the observed graph, so a disagreement is what the plan sees.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

from gsr_sym.compile import Problem, compile_graph
from gsr_sym.delta import Delta, diff
from gsr_sym.scene_graph import SceneGraph
from gsr_sym.sim.engine import ActionLog, Engine
from gsr_sym.sim.extract import DEFAULT, Thresholds, extract
from gsr_sym.sim.world import World, build
from gsr_sym.verify import Verifier


@dataclass(frozen=True, slots=True)
class StepRecord:
    index: int
    command: str
    valid: bool
    executed: bool
    predicted: Delta | None
    observed: Delta | None
    agree: bool | None
    differences: tuple[str, ...]
    action: ActionLog | None
    message: str = ""

    def to_dict(self) -> dict[str, Any]:
        return {"index": self.index, "command": self.command, "valid": self.valid, "executed": self.executed,
                "predicted": self.predicted.to_dict() if self.predicted is not None else None,
                "observed": self.observed.to_dict() if self.observed is not None else None,
                "agree": self.agree, "differences": list(self.differences), "message": self.message,
                "execution": self.action.to_dict() if self.action is not None else None}


@dataclass(frozen=True, slots=True)
class RunResult:
    steps: tuple[StepRecord, ...]
    initial_differences: tuple[str, ...]
    final_graph: SceneGraph
    goal_satisfied: bool | None
    seconds: float
    scene_notes: tuple[str, ...] = ()  # where the physics departs from the scene file's sizes (a widened box)

    @property
    def agreement(self) -> float | None:
        """Share of executed steps whose observed ΔSG is the predicted one; None (undefined) when
        no step was executed."""
        done = [s for s in self.steps if s.executed]
        return sum(1 for s in done if s.agree) / len(done) if done else None

    @property
    def failed_actions(self) -> tuple["StepRecord", ...]:
        """Executed steps whose action failed (whether or not the ΔSG happened to agree)."""
        return tuple(s for s in self.steps if s.executed and s.action is not None and not s.action.success)

    def to_dict(self) -> dict[str, Any]:
        return {"steps": [s.to_dict() for s in self.steps], "initial_differences": list(self.initial_differences),
                "scene_notes": list(self.scene_notes),
                "agreement": self.agreement, "failed_actions": len(self.failed_actions),
                "goal_satisfied": self.goal_satisfied,
                "seconds": round(self.seconds, 3)}


def delta_difference(predicted: Delta, observed: Delta) -> list[str]:
    """The edges, states and gripper changes on which two ΔSGs differ (empty when they agree)."""
    out = []
    for name in ("added_edges", "removed_edges"):
        a, b = set(getattr(predicted, name)), set(getattr(observed, name))
        sign = "+" if name == "added_edges" else "-"
        out += [f"predicted {sign}{e}, not observed" for e in sorted(a - b)]
        out += [f"observed {sign}{e}, not predicted" for e in sorted(b - a)]
    ps = {(s.node, s.removed, s.added) for s in predicted.states}
    os_ = {(s.node, s.removed, s.added) for s in observed.states}
    out += [f"predicted {n}: {','.join(r) or '-'} -> {','.join(a) or '-'}, not observed" for n, r, a in sorted(ps - os_)]
    out += [f"observed {n}: {','.join(r) or '-'} -> {','.join(a) or '-'}, not predicted" for n, r, a in sorted(os_ - ps)]
    if predicted.holding != observed.holding:
        out.append(f"holding: predicted {predicted.holding}, observed {observed.holding}")
    return out


def state_of(problem: Problem, graph: SceneGraph) -> frozenset:
    """The PDDL state of an observed graph of ``problem``'s objects."""
    return compile_graph(graph, problem.bundle, name=problem.name).init


def grounded_action(problem: Problem, action_text: str) -> tuple[str, tuple[str, ...]]:
    """The verifier's ground PDDL action, e.g. ``(pick-out x box)``, as (schema, node ids); count
    objects (household: ``(place-inside-counted cup bowl count0 count1)``) have no body and are left out."""
    parts = action_text.strip("()").split()
    return parts[0], tuple(problem.names.get(a, a) for a in parts[1:] if problem.objects.get(a) != "count")


def run_plan(problem: Problem, plan: Sequence[str | dict], *, seed: int = 0, world: World | None = None,
             thresholds: Thresholds = DEFAULT, on_step: Callable[[int, World], None] | None = None) -> RunResult:
    """Verify and execute ``plan`` in the physics of ``problem``'s scene (see the module doc)."""
    from gsr_sym.sim.extract import symbolic_difference

    t0 = time.perf_counter()
    own = world is None
    w = world or build(problem.graph, seed=seed)
    try:
        engine = Engine(w, seed=seed)
        verifier = Verifier(problem)
        observed = extract(w, thresholds)
        initial_diff = tuple(symbolic_difference(problem.graph, observed))
        state = state_of(problem, observed)
        records: list[StepRecord] = []
        if on_step is not None:
            on_step(-1, w)
        for i, cmd in enumerate(plan):
            text = cmd if isinstance(cmd, str) else json.dumps(cmd)
            res = verifier.step(state, cmd, index=i)
            rep = res.report
            if rep.command == "END" or not rep.valid or rep.action is None:
                records.append(StepRecord(i, text, rep.valid, False, rep.delta if rep.valid else None, None, None, (),
                                          None, rep.message))
                if rep.command == "END":
                    break
                continue
            schema, args = grounded_action(problem, rep.action)
            log = engine.execute(schema, args, rep.command or text)
            after = extract(w, thresholds)
            obs = diff(observed, after)
            differences = tuple(delta_difference(rep.delta, obs))
            records.append(StepRecord(i, text, True, True, rep.delta, obs, not differences, differences, log,
                                      rep.message))
            observed = after
            state = state_of(problem, observed)
            if on_step is not None:
                on_step(i, w)
        sat = verifier.score(state)[1] if problem.goal is not None else None
        return RunResult(tuple(records), initial_diff, observed, sat, time.perf_counter() - t0, tuple(w.notes))
    finally:
        if own:
            w.close()
