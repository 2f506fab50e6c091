"""Prompts of a language-model policy, from template files (``gsr_sym/policy/templates/*.toml``).

A template has ``system``, ``user``, ``feedback`` and ``history_empty`` strings.  ``user`` may
use ``{scene}`` (the rendered scene graph), ``{instruction}``, ``{history}`` (the actions so far,
``; ``-separated) and ``{objects}`` (the ids); ``feedback`` uses ``{action}`` and ``{message}``
(the verifier's explanation of a rejected action) and is appended to the user turn.

Built in: ``gsr`` (the paper's prompt, for zero-shot models) and ``engine`` (the data engine's
planning prompt, for models trained on its samples).  A path to a ``.toml`` file works too.
"""

from __future__ import annotations

import string
import tomllib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from gsr_sym._suggest import did_you_mean
from gsr_sym.policy.errors import LMError

TEMPLATES = Path(__file__).parent / "templates"
_KEYS = ("system", "user", "feedback", "history_empty")
_FIELDS = {"user": {"scene", "instruction", "history", "objects"}, "feedback": {"action", "message"},
           "system": set(), "history_empty": set()}


@dataclass(frozen=True, slots=True)
class Template:
    name: str
    system: str
    user: str
    feedback: str
    history_empty: str = "none"

    def messages(self, *, scene: str, instruction: str, history: Sequence[str] = (),
                 objects: Sequence[str] = (), feedback: Sequence[tuple[str, str]] = ()) -> list[dict[str, str]]:
        """The chat messages (system, user) of one decision; ``feedback`` lists (action, message)
        pairs of rejected attempts at this step."""
        user = self.user.format(scene=scene, instruction=instruction,
                                history="; ".join(history) if history else self.history_empty,
                                objects=", ".join(objects))
        for action, message in feedback:
            user += "\n" + self.feedback.format(action=action, message=message)
        return [{"role": "system", "content": self.system}, {"role": "user", "content": user}]


def names() -> list[str]:
    return sorted(p.stem for p in TEMPLATES.glob("*.toml"))


def load_template(name_or_path: str) -> Template:
    """A built-in template by name, or a template file."""
    path = Path(name_or_path)
    if path.suffix != ".toml":
        path = TEMPLATES / f"{name_or_path}.toml"
        if not path.is_file():
            raise LMError(f"unknown template '{name_or_path}'{did_you_mean(name_or_path, names())}; "
                          f"known: {', '.join(names())} or a .toml file", where="template")
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise LMError(f"cannot read the template: {exc}", where=str(path)) from None
    unknown = set(data) - set(_KEYS)
    if unknown:
        key = sorted(unknown)[0]
        raise LMError(f"unknown key '{key}'{did_you_mean(key, _KEYS)}", where=str(path))
    for key in ("system", "user", "feedback"):
        if not isinstance(data.get(key), str):
            raise LMError(f"'{key}' must be a string", where=str(path))
    for key, allowed in _FIELDS.items():
        used = {f for _, f, _, _ in string.Formatter().parse(data.get(key, "")) if f is not None}
        bad = used - allowed
        if bad:
            raise LMError(f"'{key}' uses unknown placeholder {{{sorted(bad)[0]}}}; allowed: "
                          f"{', '.join(sorted(allowed)) or 'none'}", where=str(path))
    return Template(path.stem, data["system"], data["user"], data["feedback"], data.get("history_empty", "none"))
