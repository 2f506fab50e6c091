"""A language model as a GSR-Bench policy, with four decoding modes.

=========  ================================================================================
mode       what the policy does at each step
=========  ================================================================================
free       generate a reply; the environment's verifier reads the action from it
grammar    generate under the action grammar over the scene's ids (xgrammar), so the reply
           is always one well-formed command or END (in the template's reply form: for
           ``grounded``, any one line of text, then ``Action:`` and the command)
rank       score every action the verifier can execute from the observed scene, and END,
           by the model's log-likelihood (after SayCan), each in the template's reply form
           (``answer``: for ``grounded``, the object's scene line, then the action); take the best
feedback   generate; if the verifier rejects the action, put its explanation into the prompt
           and generate again, up to ``k`` retries; the last reply is sent
=========  ================================================================================

Greedy decoding unless ``temperature > 0``, then sampled with a seed drawn from the policy's
seed, the task and the step, so a rerun gives the same episode.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from gsr_sym.actions import extract
from gsr_sym.policy.actionspace import action_space, grammar, grounded_goal
from gsr_sym.errors import LMError
from gsr_sym.prompt import Template

MODES = ("free", "grammar", "rank", "feedback")


@dataclass(frozen=True, slots=True)
class Decoding:
    """Generation settings (written to the run folder beside the results)."""

    mode: str = "free"
    #: feedback retries
    k: int = 3
    temperature: float = 0.0
    max_new_tokens: int = 24
    #: how many past actions the prompt shows (templates with {history})
    history: int = 20
    #: rank by the summed log-likelihood ("sum") or by its mean per token ("mean", which does not
    #: favour short actions such as END; for zero-shot models)
    score: str = "sum"
    seed: int = 0

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            from gsr_sym._suggest import did_you_mean

            raise LMError(f"unknown mode '{self.mode}'{did_you_mean(self.mode, MODES)}; known: {', '.join(MODES)}",
                          where="mode")
        if self.score not in ("sum", "mean"):
            raise LMError(f"score must be 'sum' or 'mean', got '{self.score}'", where="score")
        import math

        for name in ("k", "max_new_tokens", "history", "seed"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int):
                raise LMError(f"{name} must be a whole number, got {v!r}"[:200], where=name)
        t = self.temperature
        if isinstance(t, bool) or not isinstance(t, (int, float)) or not math.isfinite(t) or not 0 <= t <= 100:
            raise LMError(f"temperature must be a finite number from 0 to 100, got {t!r}"[:200], where="temperature")
        if self.k < 0 or self.max_new_tokens < 1 or self.history < 0:
            raise LMError("k and history must be >= 0 and max_new_tokens >= 1", where="decoding")
        if self.k > 100 or self.max_new_tokens > 1_000_000 or self.history > 1_000_000:
            raise LMError("k is at most 100, max_new_tokens and history at most 1000000", where="decoding")


@dataclass(eq=False)
class LMPolicy:
    """``reset(task, observation, info)`` / ``act(observation, info) -> str`` over a backend
    (an object with ``generate(messages, …)`` and, for rank, ``score(messages, continuations)``)."""

    model: Any
    template: Template
    decoding: Decoding = field(default_factory=Decoding)
    spec: str = ""
    #: model calls and rejected attempts so far (feedback mode)
    calls: int = 0
    retries: int = 0
    _task: Any = None
    _goal: str | None = None
    _history: list[str] = field(default_factory=list)
    _step: int = 0

    def reset(self, task: Any, observation: dict[str, Any], info: dict[str, Any]) -> None:
        self._task = task
        self._goal = grounded_goal(task, info) if self.decoding.mode in ("rank", "feedback") else None
        self._history = []
        self._step = 0

    def messages(self, observation: dict[str, Any], feedback: list[tuple[str, str]] = (),
                 info: dict[str, Any] | None = None) -> list[dict[str, str]]:
        hist = self._history[-self.decoding.history:] if self.decoding.history else []
        return self.template.messages(scene=self.template.scene_text(observation, info),
                                      instruction=observation["instruction"],
                                      history=hist, objects=observation["objects"], feedback=feedback)

    def _seed(self) -> int:
        import zlib

        tid = getattr(self._task, "id", "")
        return zlib.crc32(f"{self.decoding.seed}/{tid}/{self._step}".encode())

    def _generate(self, messages: list[dict[str, str]], *, constrained: str | None = None) -> str:
        self.calls += 1
        d = self.decoding
        return self.model.generate(messages, max_new_tokens=d.max_new_tokens, temperature=d.temperature,
                                   seed=self._seed() + self.calls, grammar=constrained)

    def act(self, observation: dict[str, Any], info: dict[str, Any]) -> str:
        mode = self.decoding.mode
        if mode == "rank":
            space = action_space(self._task, info, self._goal)
            cands = space.executable()
            self.calls += 1
            scores = self.model.score(self.messages(observation, info=info), self._answers(cands, info),
                                      mean=self.decoding.score == "mean")
            reply = cands[max(range(len(cands)), key=lambda i: (scores[i], -i))]
        elif mode == "grammar":
            reply = self._generate(self.messages(observation, info=info),
                                   constrained=grammar(observation["objects"], self.template.answer, self.template.answer_end))
        elif mode == "free":
            reply = self._generate(self.messages(observation, info=info))
        else:  # feedback
            space = action_space(self._task, info, self._goal)
            feedback: list[tuple[str, str]] = []
            while True:
                reply = self._generate(self.messages(observation, feedback, info))
                verdict = space.check(reply)
                if verdict.valid or len(feedback) >= self.decoding.k:
                    break
                self.retries += 1
                feedback.append((extract(reply) or reply, verdict.message))
        self._step += 1
        self._history.append(extract(reply) or reply)
        return reply

    def _answers(self, commands: list[str], info: dict[str, Any]) -> list[str]:
        """Each command as the template's model would reply it (the bare command, or the named
        object's scene line and then ``Action: <command>``)."""
        t = self.template
        if t.answer == "{action}":
            return commands
        from gsr_sym.prompt import object_lines

        lines = object_lines(t.lines(info["graph"]))
        return [t.answer_text(c, lines) for c in commands]

    def settings(self) -> dict[str, Any]:
        from dataclasses import asdict

        return {"spec": self.spec, "template": self.template.name, **asdict(self.decoding)}
