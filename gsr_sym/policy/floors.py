"""Model-free floors over the rank candidates: what the verifier alone achieves.

Rank decoding lets a model choose only among the commands the verifier can execute from the
observed scene (END only once the goal holds: :meth:`ActionSpace.executable`).  These policies
choose among the same candidates with no model, so a verifier-gated row has its floor beside it
(docs/training.md):

- ``random-rank`` — uniform among the rank candidates (seeded per task and trial);
- ``lookahead:1`` — the candidate whose step raises the verifier's task progress most;
- ``lookahead:2`` — the candidate that begins the best two-step sequence of candidates (the
  progress after two steps, then after one);

both prefer, among equals, a step to a state the episode has not been in, then choose at random
(seeded per task and trial).

>>> from gsr_sym.bench.episode import run_task
>>> from gsr_sym.tasks import load_task
>>> run_task(load_task("sod-easy-00"), "lookahead:2").success
True
"""

from __future__ import annotations

import random
from typing import Any

from gsr_sym.errors import GsrError
from gsr_sym.policy.actionspace import ActionSpace, action_space, grounded_goal


class RandomRank:
    """Uniform among the rank candidates."""

    def __init__(self, seed: int = 0) -> None:
        self.seed = seed
        self._rng = random.Random(seed)

    def reset(self, task: Any, observation: dict[str, Any], info: dict[str, Any]) -> None:
        self._task = task
        self._goal = grounded_goal(task, info)
        self._rng = random.Random(f"random-rank/{self.seed}/{task.id}")

    def act(self, observation: dict[str, Any], info: dict[str, Any]) -> str:
        return self._rng.choice(action_space(self._task, info, self._goal).executable())


class Lookahead:
    """The candidate with the best verifier progress ``depth`` steps ahead (1 or 2): the progress
    after ``depth`` steps, then after one, then a state not visited before in the episode (so a
    plateau is searched, not paced back and forth); equals broken at random (seeded)."""

    def __init__(self, depth: int, seed: int = 0) -> None:
        self.depth = depth
        self.seed = seed
        self._rng = random.Random(seed)
        self._visited: set[frozenset] = set()

    def reset(self, task: Any, observation: dict[str, Any], info: dict[str, Any]) -> None:
        self._task = task
        self._goal = grounded_goal(task, info)
        self._rng = random.Random(f"lookahead/{self.depth}/{self.seed}/{task.id}")
        self._visited = set()

    def act(self, observation: dict[str, Any], info: dict[str, Any]) -> str:
        space = action_space(self._task, info, self._goal)
        options = space.executable()
        if "END" in options or space._verifier is None:
            return "END" if "END" in options else options[0]
        self._visited.add(space._state)
        values = {c: self._value(space, c) for c in options}
        top = max(values.values())
        return self._rng.choice([c for c in options if values[c] == top])

    def _value(self, space: ActionSpace, command: str) -> tuple[float, float, bool]:
        v = space._verifier
        r = v.step(space._state, command)
        one = r.report.progress
        fresh = r.state not in self._visited
        if self.depth == 1 or r.report.satisfied:
            return (one, one, fresh)
        nexts = v.executable(r.state, space.commands)
        two = max((v.step(r.state, c).report.progress for c in nexts), default=one)
        return (two, one, fresh)


def random_rank(arg: str, seed: int) -> RandomRank:
    return RandomRank(seed)


def lookahead(arg: str, seed: int) -> Lookahead:
    if arg not in ("1", "2"):
        raise GsrError(f"lookahead takes a depth of 1 or 2: lookahead:1 or lookahead:2, got {arg!r}")
    return Lookahead(int(arg), seed)


__all__ = ["Lookahead", "RandomRank", "lookahead", "random_rank"]
