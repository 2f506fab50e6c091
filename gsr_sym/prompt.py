"""Prompts of a language-model policy, from template files (``gsr_sym/templates/*.toml``).

A template has ``system``, ``user``, ``feedback`` and ``history_empty`` strings.  ``user`` may
use ``{scene}`` (the rendered scene graph), ``{instruction}``, ``{history}`` (the actions so far,
``; ``-separated) and ``{objects}`` (the ids); ``feedback`` uses ``{action}`` and ``{message}``
(the verifier's explanation of a rejected action) and is appended to the user turn.

An optional ``scene`` key picks the scene's text form: ``text`` (the default: the observation's
three lines, gsr_sym/render.py) or ``compact`` (one short line per object with its category,
colour, states and relations, then the robot line: :func:`compact_scene`, rendered from the
observed scene-graph dict).

An optional ``answer`` key is the form of the model's reply (the default is the bare command):
``{action}`` is the command and ``{line}`` the compact scene line of the object it names (the
picked object, the place's destination, what is opened), so a reply first says where that object
is, "on table: red_cube_2", then "Action: pick red_cube_2".  END has no line: its reply is
``answer_end`` (default ``Action: END``).  The verifier reads the command after the last
``Action:``.

Built in: ``gsr`` (the paper's prompt, for zero-shot models), ``engine`` (the data engine's
planning prompt, for models trained on its samples) and ``compact`` (the compact planning prompt
of the CPU recipe).  A path to a ``.toml`` file works too.
"""

from __future__ import annotations

import string
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from gsr_sym._suggest import did_you_mean
from gsr_sym.errors import LMError

TEMPLATES = Path(__file__).parent / "templates"
_KEYS = ("system", "user", "feedback", "history_empty", "scene", "answer", "answer_end")
SCENE_FORMATS = ("text", "compact", "fused")
#: relation words of the compact form (the rest appear as they are)
_REL = {"ontop": "on", "inside": "in"}
_FIELDS = {"user": {"scene", "instruction", "history", "objects"}, "feedback": {"action", "message"},
           "system": set(), "history_empty": set(), "scene": set(), "answer": {"action", "line"},
           "answer_end": set()}


@dataclass(frozen=True, slots=True)
class Template:
    name: str
    system: str
    user: str
    feedback: str
    history_empty: str = "none"
    #: the scene's text form: "text" (the observation's) or "compact" (:func:`compact_scene`)
    scene: str = "text"
    #: the reply's form ("{action}": the bare command; "{line}": the named object's compact line)
    answer: str = "{action}"
    answer_end: str = "Action: END"

    def answer_text(self, action: str, lines: dict[str, str]) -> str:
        """The reply this template's model gives for ``action`` (a command), with ``lines`` the
        compact line of each object by id (:func:`object_lines`)."""
        if self.answer == "{action}":
            return action
        obj = command_object(action)
        if obj is None:
            return self.answer_end if action.strip().upper() == "END" else self.answer.format(action=action, line="")
        return self.answer.format(action=action, line=lines.get(obj, obj))

    def scene_text(self, observation: dict, info: dict | None = None) -> str:
        """The scene as this template shows it: the observation's text, or the compact form of
        ``info["graph"]`` (the observed scene graph as a dict)."""
        if self.scene in ("compact", "fused"):
            if not info or "graph" not in info:
                raise LMError(f"the {self.scene} scene form needs the observed scene graph (info['graph'])",
                              where=f"template {self.name}")
            return "\n".join(line for _, line in self.lines(info["graph"]))
        return observation["scene"]

    def lines(self, graph: dict, *, seed: int | None = None) -> list[tuple[str | None, str]]:
        """The scene's lines in this template's form (:func:`compact_lines`, fused or not), each
        with its node id; the robot's line last, with None."""
        return compact_lines(graph, seed=seed, fused=self.scene == "fused")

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
    from gsr_sym._io import read_toml

    data = read_toml(path, cap=1 << 20, error=LMError)  # bounded: a FIFO or a device is refused unread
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
    scene = data.get("scene", "text")
    if scene not in SCENE_FORMATS:
        raise LMError(f"'scene' must be one of {', '.join(SCENE_FORMATS)}, got {scene!r}", where=str(path))
    for key in ("answer", "answer_end"):
        if key in data and not isinstance(data[key], str):
            raise LMError(f"'{key}' must be a string", where=str(path))
    answer = data.get("answer", "{action}")
    if answer != "{action}" and scene not in ("compact", "fused"):
        raise LMError("an 'answer' with {line} needs the compact or fused scene form (scene = \"compact\")",
                      where=str(path))
    return Template(path.stem, data["system"], data["user"], data["feedback"], data.get("history_empty", "none"),
                    scene, answer, data.get("answer_end", "Action: END"))


def command_object(action: str) -> str | None:
    """The object a command names (``pick X``, ``place inside X``, ``open X`` … -> X); None for
    END or a reply that is no command."""
    from gsr_sym.actions import Command, parse_command

    p = parse_command(action)
    cmd = p.command
    return cmd.args[0] if isinstance(cmd, Command) and cmd.args else None


def compact_scene(graph: dict, *, seed: int | None = None) -> str:
    """:func:`compact_lines` joined: the scene's text in the compact form."""
    return "\n".join(line for _, line in compact_lines(graph, seed=seed))


def object_lines(lines: list[tuple[str | None, str]]) -> dict[str, str]:
    """Each object's line of :func:`compact_lines`, by node id (the robot's line left out)."""
    return {k: v for k, v in lines if k is not None}


def compact_lines(graph: dict, *, seed: int | None = None, fused: bool = False) -> list[tuple[str | None, str]]:
    """A scene-graph dict (``SceneGraph.to_dict()``, or an observation's ``info["graph"]``) as one
    line per object, what is known about it first and its id last, then the robot, each with
    its node id (None for the robot's)::

        brown: table
        open, on table: blue_box
        in blue_box: red_cube_1
        brown, on table: bbq_sauce_1
        held: green_cube_1
        robot: holding green_cube_1

    The description holds the category and the colour unless the id already names them
    (``red_cube_1`` is a red cube; ``bbq_sauce_1`` gets ``brown``; a renamed ``red_brick_1`` gets
    ``cube``), the states and the object's relations (``on X``, ``in X``; ``part of X`` unless the
    id starts with X's).  It comes before the id because a causal model reads left to right: the
    id's tokens then carry the object's state, which is what choosing among ids needs (with the id
    first, the trained model kept picking the cube it had just placed).  Objects in the graph's
    order, or shuffled with ``random.Random(seed)``; an object's relations in the graph's edge
    order.  Read loosely (an observation under noise need not be consistent).

    ``fused=True`` writes each relation and its target as one word and drops the punctuation::

        brown table
        open on_table blue_box
        in_blue_box red_cube_1
        held green_cube_1

    so that, with the ``idtail`` pre-tokenizer (`` in`` + ``_blue_box`` + `` red`` + ``_cube_1``), the
    token two before an id's last token names where the object is: a model that writes a line and
    must copy the id's rest from the scene matches two tokens (``_table``, `` blue``) instead of the
    four or five of ``on table: blue`` (where ``in blue_box: blue`` shares the last two).
    """
    nodes = list(graph.get("nodes") or ())
    if seed is not None:
        import random

        random.Random(seed).shuffle(nodes)
    rel: dict[str, list[str]] = {}
    for e in graph.get("edges") or ():
        word = _REL.get(e.get("relation"), e.get("relation"))
        rel.setdefault(e.get("source"), []).append(f"{word}_{e.get('target')}" if fused else f"{word} {e.get('target')}")
    parent = {p: n.get("id") for n in nodes for p in n.get("parts") or ()}
    holding = (graph.get("robot") or {}).get("holding")
    lines: list[tuple[str | None, str]] = []
    for n in nodes:
        nid = str(n.get("id"))
        words = set(nid.split("_"))
        bits = []
        cat = str(n.get("category"))
        if cat not in words and cat != nid.rstrip("_0123456789"):
            bits.append(cat)
        color = (n.get("attributes") or {}).get("color")
        if isinstance(color, str) and color not in words:
            bits.append(color)
        bits += sorted(n.get("states") or ())
        extra = list(rel.get(nid, ()))
        if nid in parent and not nid.startswith(parent[nid] + "_"):
            extra.append(f"partof_{parent[nid]}" if fused else f"part of {parent[nid]}")
        if nid == holding:
            extra.append("held")
        if fused:
            desc = " ".join([*bits, *extra])
            lines.append((nid, f"{desc} {nid}" if desc else nid))
            continue
        desc = " ".join(bits)
        if extra:
            desc = f"{desc}, {', '.join(extra)}" if desc else ", ".join(extra)
        lines.append((nid, f"{desc}: {nid}" if desc else nid))
    lines.append((None, f"robot: holding {holding}" if holding else "robot: empty"))
    return lines
