"""One task's physics for the GSR-Bench environment: build, execute verified steps, observe.

The environment (``GSREnv(physics=True)``) keeps a :class:`Session`; for each valid step the
session executes the verifier's grounded action, settles, re-extracts the scene graph and returns
the verifier's step result with the *observed* state (and the progress scored on it) in place of
the predicted one, plus a ``physics`` record for the report.
"""

from __future__ import annotations

from typing import Any

from gsr_sym.compile import Problem
from gsr_sym.delta import diff
from gsr_sym.sim.engine import Engine
from gsr_sym.sim.extract import extract
from gsr_sym.sim.run import delta_difference, grounded_action, state_of
from gsr_sym.sim.world import build
from gsr_sym.verify import StepResult, Verifier


class Session:
    def __init__(self, problem: Problem, *, seed: int = 0) -> None:
        self.problem = problem
        self.world = build(problem.graph, seed=seed)
        self.engine = Engine(self.world, seed=seed)
        self.graph = extract(self.world)
        self.state = state_of(problem, self.graph)

    def execute(self, verifier: Verifier, res: StepResult) -> tuple[StepResult, dict[str, Any]]:
        """Execute a valid step's action; the result carries the observed state."""
        rep = res.report
        schema, args = grounded_action(self.problem, rep.action or "")
        log = self.engine.execute(schema, args, rep.command or rep.text)
        after = extract(self.world)
        observed = diff(self.graph, after)
        differences = delta_difference(rep.delta, observed)
        self.graph = after
        self.state = state_of(self.problem, after)
        progress, satisfied = verifier.score(self.state)
        new = res._replace(state=self.state, report=rep._replace(progress=progress, satisfied=satisfied))
        return new, {"observed": observed.to_dict(), "agree": not differences, "differences": differences,
                     "execution": log.to_dict()}

    def close(self) -> None:
        self.world.close()
