"""A Gymnasium text environment over GSR-Bench tasks.

``reset(seed=None, options=None) -> (observation, info)`` and
``step(action_text) -> (observation, reward, terminated, truncated, info)``,
following Gymnasium's contract to the letter.

- **observation**: ``{"scene": text, "instruction": text, "objects": ids}``;
  ``scene`` is the rendered scene graph as the policy sees it (after
  observation noise, when ``noise > 0``).  ``info["graph"]`` holds the same
  observation as a scene-graph dict (not necessarily consistent under noise).
- **reward**: the change in Task Progress caused by the step (so an episode's
  rewards add up to its final progress minus the initial one).
- **terminated**: the policy said END (correct or premature).
- **truncated**: the step budget ran out.  The budget is
  ``2 * optimal_length + 10`` where the task's optimal plan length is known
  (``problems/gsr-bench/baselines.json``), else ``max_steps`` or 100.
- **info**: ``report`` (the verifier's step report as a dict: validity, unmet
  preconditions, ΔSG, progress), ``progress``, ``success`` (goal holds),
  ``valid`` and ``steps``.

An invalid action leaves the true state unchanged and counts as a step.  Once an episode has
ended (terminated or truncated), ``step`` is refused with :class:`EpisodeOver` (a
``gymnasium.error.ResetNeeded`` and a :class:`~gsr_sym.errors.GsrError`) and the state stays as it
was: call ``reset`` first.

With ``physics=True`` (needs the ``sim`` extra) the scene is built in pybullet at ``reset``; a
valid action is executed there (:mod:`gsr_sym.sim`), and the state is the one re-extracted from the
physics, so when execution and prediction disagree the policy sees the observed graph.  The
report then also carries ``physics``: the observed ΔSG, whether it agrees with the prediction,
and the execution log.  Call :meth:`close` to free the physics client.
"""

from __future__ import annotations

import random
import string
from typing import Any

import gymnasium as gym
from gymnasium import spaces

from gsr_sym.errors import GsrError
from gsr_sym.tasks.generate import Task
from gsr_sym.env.noise import Observation, observe
from gsr_sym.pddl.formula import holds
from gsr_sym.verify import Verifier

_CHARSET = frozenset(string.printable)
MAX_TEXT = 1 << 16


class EpisodeOver(GsrError, gym.error.ResetNeeded):
    """A step after the episode ended (END was said, or the step budget ran out): reset first."""


def step_budget(optimal_length: int | None, default: int = 100) -> int:
    """The step budget of a task: twice its optimal plan length plus 10."""
    return default if optimal_length is None else 2 * optimal_length + 10


class GSREnv(gym.Env):
    """One GSR-Bench task as a text environment."""

    metadata = {"render_modes": ["ansi"]}

    def __init__(self, task: Task, *, noise: float = 0.0, max_steps: int | None = None,
                 optimal_length: int | None = None, render_mode: str | None = None, physics: bool = False) -> None:
        if render_mode not in (None, "ansi"):
            raise ValueError(f"render_mode must be None or 'ansi', got {render_mode!r}")
        if not 0.0 <= noise <= 1.0:
            raise ValueError(f"noise must be in [0, 1], got {noise}")
        if max_steps is not None and (isinstance(max_steps, bool) or not isinstance(max_steps, int) or max_steps < 1):
            raise ValueError(f"max_steps must be a whole number of at least 1 (or None), got {max_steps!r}")
        self.task = task
        self.noise = noise
        self.render_mode = render_mode
        self.problem = task.problem()
        self.verifier = Verifier(self.problem)
        self.optimal_length = optimal_length
        self.max_steps = max_steps if max_steps is not None else step_budget(optimal_length)
        text = spaces.Text(max_length=MAX_TEXT, charset=_CHARSET)
        self.observation_space = spaces.Dict({
            "scene": text,
            "instruction": spaces.Text(max_length=4096, charset=_CHARSET),
            "objects": spaces.Sequence(spaces.Text(min_length=1, max_length=256, charset=_CHARSET), stack=False),
        })
        self.action_space = spaces.Text(max_length=4096, charset=_CHARSET)
        self._state = self.verifier.initial
        self._seen: set = set(self._state)
        self._steps = 0
        self._progress = 0.0
        self._over = False
        self._noise_rng = random.Random(0)
        self._last: Observation | None = None
        self.physics = physics
        self._sim: Any = None  # the physics session (gsr_sym.sim.session.Session) when physics=True
        if physics:
            from gsr_sym.sim.errors import require_sim

            require_sim()

    # -- helpers ------------------------------------------------------------------
    def _observe(self) -> tuple[dict[str, Any], Observation]:
        graph = self.problem.to_graph(self._state)
        obs = observe(graph, self.noise, self._noise_rng)
        return {"scene": obs.text(), "instruction": self.task.instruction,
                "objects": tuple(n.id for n in graph.nodes)}, obs

    @property
    def state(self):
        """The true PDDL state (never noisy)."""
        return self._state

    # -- the Gymnasium contract ------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self._noise_rng = random.Random(int(self.np_random.integers(0, 2**63 - 1)))
        self._state = self.verifier.initial
        if self.physics:
            from gsr_sym.sim.session import Session

            if self._sim is not None:
                self._sim.close()
            self._sim = Session(self.problem, seed=0 if seed is None else seed)
            self._state = self._sim.state
        self._seen = set(self._state)
        self._steps = 0
        self._over = False
        self._progress = self.verifier.score(self._state)[0]
        obs, view = self._observe()
        self._last = view
        info = {"task": self.task.id, "cell": self.task.cell, "progress": self._progress,
                "success": self._success(), "steps": 0, "max_steps": self.max_steps, "graph": view.to_dict(),
                "optimal_length": self.optimal_length}
        return obs, info

    def _success(self) -> bool:
        goal = self.problem.goal
        return goal is not None and holds(goal, self._state)

    def step(self, action: str | dict):
        if self._over:
            raise EpisodeOver(f"the episode ended after {self._steps} step(s); call reset() before step()",
                              where=f"task {self.task.id}")
        res = self.verifier.step(self._state, action, index=self._steps, seen=self._seen)
        physics = None
        if self._sim is not None and res.report.valid and res.report.action is not None:
            res, physics = self._sim.execute(self.verifier, res)
        if res.state is not self._state:
            self._seen |= res.state
        self._state = res.state
        self._steps += 1
        progress = res.report.progress
        reward = progress - self._progress
        self._progress = progress
        terminated = res.report.command == "END"  # a correct or a premature END
        truncated = not terminated and self._steps >= self.max_steps
        self._over = terminated or truncated
        obs, view = self._observe()
        self._last = view
        info = {"report": res.report.to_dict(), "valid": res.report.valid, "progress": progress,
                "success": self._success(), "steps": self._steps, "max_steps": self.max_steps,
                "graph": view.to_dict()}
        if physics is not None:
            info["report"]["physics"] = physics
        return obs, float(reward), bool(terminated), bool(truncated), info

    def close(self) -> None:
        if self._sim is not None:
            self._sim.close()
            self._sim = None
        super().close()

    def render(self):
        if self.render_mode == "ansi":
            return self._last.text() if self._last else ""
        return None
