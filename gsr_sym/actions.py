"""The action language: the paper's "action type + target object" commands.

Accepted forms (verbs are case-insensitive; object ids are matched exactly):

=======================  =========================================================
command                  also written as
=======================  =========================================================
``pick X``               ``pick up X``, ``grasp X``
``place on X``           ``put on X``, ``place onto X``, ``place on top of X``
``place inside X``       ``put in X``, ``place in X``, ``put inside X``, ``… into X``
``open X``               
``close X``              
``turn on X``            ``switch on X``
``turn off X``           ``switch off X``
``END``                  ``Task End``, ``done``
=======================  =========================================================

The household domain adds ``place next to X`` and the substance skills (BEHAVIOR's particle
systems; ``S`` names the substance, implied when left out):

=========================  ========================================================
command                    what it does
=========================  ========================================================
``clean X``                the held tool wipes a substance off X (``clean S off X``;
                           also ``wipe``, ``scrub``)
``soak in X``              the held tool soaks up what source or container X gives
                           (``soak S in X``)
``fill from X``            the held container fills at source X (``fill S from X``)
``pour into X``            some of what the held container holds into X
                           (``pour S into X``)
``apply to X``             the held shaker, atomizer or container puts its substance
                           on X (``apply S to X``; also ``spray``, ``sprinkle``,
                           ``pour … on``)
``fold X``, ``unfold X``   cloth, with an empty gripper
``cook X``                 X is cooked and hot where a heat source that is on heats
                           it (on a stove, in a closed oven, in or on a pan there);
                           a container X: what it holds is cooked (``cook S in X``)
``freeze X``               X is frozen inside a cold source (a closed fridge)
``attach to Y``            the held X hangs on Y (``attach X to Y``); ``detach X``
                           takes it back into the empty gripper
``drape over Y``           the held cloth is draped over Y (``drape X over Y``)
``overlay on Y``           the held cloth is spread on Y (``overlay X on Y``)
=========================  ========================================================

The held object is implied for place; ``place X on Y`` is also read, and X
must then be the held object.  A structured action is ``{"action": "pick",
"args": ["X"]}`` (action names ``pick``, ``place_on``, ``place_inside``,
``open``, ``close``, ``turn_on``, ``turn_off``, ``end``; ``-`` or a space may
stand for ``_``).  A ground PDDL action ``(pick x table)`` is read too.

**Where the action is taken from in a whole LLM reply** (:func:`extract`): the
text after the last ``Action:`` (or ``Next action:``, ``Answer:``) marker when
there is one, else the last non-empty line.  Markdown backticks, bold, quotes,
a leading ``LLM:``, list bullets and a trailing full stop are stripped.  If that
text holds several commands (split at new lines, ``;``, ``,``, ``then`` and
``and``), the outcome is :attr:`ParseStatus.MULTI_ACTION`.
"""

from __future__ import annotations

import enum
import re
from collections.abc import Collection, Mapping
from dataclasses import dataclass
from typing import Any

from gsr_sym._suggest import closest
from gsr_sym.errors import shown

VERBS = ("pick", "place_on", "place_inside", "open", "close", "turn_on", "turn_off", "end")
#: How each verb reads in sentences.
VERB_TEXT = {"pick": "pick", "place_on": "place on", "place_inside": "place inside", "open": "open",
             "close": "close", "turn_on": "turn on", "turn_off": "turn off", "end": "END"}
ARITY = {"pick": 1, "place_on": 1, "place_inside": 1, "open": 1, "close": 1, "turn_on": 1, "turn_off": 1, "end": 0}
#: Verbs only some domains have (the household domain's ``place next to X``): not in VERBS, so
#: the GSR-Bench action space (VERBS × ids) is unchanged; a domain without the action answers
#: ``unknown_action``.
EXTRA_VERBS = ("place_next_to", "clean", "soak", "fill", "pour", "apply", "fold", "unfold", "cook", "freeze", "attach",
               "detach", "drape", "overlay")
VERB_TEXT.update({"place_next_to": "place next to", "clean": "clean", "soak": "soak in", "fill": "fill from",
                  "pour": "pour into", "apply": "apply to", "fold": "fold", "unfold": "unfold", "cook": "cook",
                  "freeze": "freeze", "attach": "attach to", "detach": "detach", "drape": "drape over",
                  "overlay": "overlay on"})
ARITY.update({v: 1 for v in EXTRA_VERBS})
#: The substance verbs: the written form with the substance named (``clean S off X``).
SUBSTANCE_VERBS = {"clean": "clean {s} off {x}", "soak": "soak {s} in {x}", "fill": "fill {s} from {x}",
                   "pour": "pour {s} into {x}", "apply": "apply {s} to {x}"}
#: every verb that may name a substance, written with it (``cook water_1 in kettle_1``: what X holds)
_SUBSTANCE_FORMS = {**SUBSTANCE_VERBS, "cook": "cook {s} in {x}"}
_SUB = r"(?:(?P<sub>\S+)\s+)?"

_OBJ = r"(?P<obj>\S+)"
_PATTERNS: tuple[tuple[str, re.Pattern[str]], ...] = tuple(
    (verb, re.compile(rf"^(?:{pat})$", re.IGNORECASE)) for verb, pat in (
        ("end", r"end|task\s+end|task\s+ended|done|finish(?:ed)?|stop"),
        ("pick", rf"(?:pick(?:\s+up)?|grasp|grab)\s+{_OBJ}"),
        ("place_inside", rf"(?:place|put)\s+(?:(?P<held>\S+)\s+)?(?:inside|in|into)\s+{_OBJ}"),
        ("place_next_to", rf"(?:place|put)\s+(?:(?P<held>\S+)\s+)?(?:next\s+to|beside)\s+{_OBJ}"),
        ("place_on", rf"(?:place|put)\s+(?:(?P<held>\S+)\s+)?(?:on\s+top\s+of|onto|on)\s+{_OBJ}"),
        ("clean", rf"(?:clean|wipe|scrub)\s+(?:(?P<sub>\S+)\s+(?:off(?:\s+of)?|from)\s+)?{_OBJ}"),
        ("soak", rf"soak\s+{_SUB}(?:in|at|from)\s+{_OBJ}"),
        ("fill", rf"fill\s+{_SUB}(?:from|at)\s+{_OBJ}"),
        ("pour", rf"pour\s+{_SUB}(?:into|inside|in)\s+{_OBJ}"),
        ("apply", rf"(?:apply|spray|sprinkle|pour)\s+{_SUB}(?:to|onto|on)\s+{_OBJ}"),
        ("apply", rf"(?:spray|sprinkle)\s+{_OBJ}"),
        ("attach", rf"(?:attach|hang)\s+(?:(?P<held>\S+)\s+)?(?:to|on|onto)\s+{_OBJ}"),
        ("detach", rf"(?:detach|unhang|unhook)\s+{_OBJ}"),
        ("drape", rf"drape\s+(?:(?P<held>\S+)\s+)?(?:over|on|onto)\s+{_OBJ}"),
        ("overlay", rf"(?:overlay|spread)\s+(?:(?P<held>\S+)\s+)?(?:on|onto|over)\s+{_OBJ}"),
        ("cook", rf"cook\s+(?:(?P<sub>\S+)\s+in\s+)?{_OBJ}"),
        ("freeze", rf"freeze\s+{_OBJ}"),
        ("fold", rf"fold\s+{_OBJ}"),
        ("unfold", rf"unfold\s+{_OBJ}"),
        ("open", rf"open\s+{_OBJ}"),
        ("close", rf"close\s+{_OBJ}"),
        ("turn_on", rf"(?:turn|switch)\s+on\s+{_OBJ}"),
        ("turn_off", rf"(?:turn|switch)\s+off\s+{_OBJ}"),
    ))
#: The same verbs with a several-word object (the paper's "pick yellow chair"), to diagnose it.
_LOOSE: tuple[tuple[str, re.Pattern[str]], ...] = tuple(
    (verb, re.compile(p.pattern.replace(r"(?P<obj>\S+)", r"(?P<obj>\S+(?:\s+\S+)+)"), re.IGNORECASE))
    for verb, p in _PATTERNS if verb != "end")
_VERB_WORDS = re.compile(r"^(?:pick|grasp|grab|place|put|open|close|turn|switch|end|task|done|move|push|pull|"
                         r"pour|wipe|clean|scrub|soak|fill|apply|spray|sprinkle|fold|unfold|cook|freeze|attach|hang|detach|drape|overlay|press|stack|lift|drop|release|insert|remove|take)\b", re.IGNORECASE)
_MARKER = re.compile(r"\b(?:next\s+action|final\s+action|action|answer)[ \t*_]*:[ \t]*", re.IGNORECASE)
# no \s* around the separators: a long run of spaces would make the split quadratic (pieces are stripped)
_SPLIT = re.compile(r"\n|;|,|\band then\b|\bthen\b|\band\b", re.IGNORECASE)
_STRUCT_NAMES = {v.replace("_", ""): v for v in VERBS} | {"placeon": "place_on", "putin": "place_inside",
                                                           "placein": "place_inside", "putinside": "place_inside",
                                                           "puton": "place_on", "taskend": "end",
                                                           "placenextto": "place_next_to", "putnextto": "place_next_to",
                                                           "placebeside": "place_next_to", "clean": "clean",
                                                           "soak": "soak", "soakin": "soak", "fill": "fill",
                                                           "fillfrom": "fill", "pour": "pour", "pourinto": "pour",
                                                           "apply": "apply", "applyto": "apply", "fold": "fold",
                                                           "unfold": "unfold", "cook": "cook", "freeze": "freeze",
                                                           "attach": "attach", "attachto": "attach", "detach": "detach",
                                                           "drape": "drape", "overlay": "overlay"}


class ParseStatus(str, enum.Enum):
    OK = "ok"
    UNPARSEABLE = "unparseable"
    UNKNOWN_ACTION = "unknown_action"
    HALLUCINATION = "hallucination"
    ARITY = "arity"
    MULTI_ACTION = "multi_action"


@dataclass(frozen=True, slots=True)
class Command:
    """A parsed command: a verb and its object ids (``held`` names the object a
    ``place X on Y`` form says is held; None when implied)."""

    verb: str
    args: tuple[str, ...] = ()
    held: str | None = None
    #: the substance a substance verb names (``clean dust_1 off plate_1``); None when implied
    substance: str | None = None

    def __str__(self) -> str:
        if self.verb == "end":
            return "END"
        if self.substance is not None:
            return _SUBSTANCE_FORMS[self.verb].format(s=self.substance, x=" ".join(self.args))
        if self.held is not None:  # place X on Y / place X inside Y / attach X to Y …
            verb, word = {"place_on": ("place", "on"), "place_inside": ("place", "inside"),
                          "place_next_to": ("place", "next to"), "attach": ("attach", "to"),
                          "drape": ("drape", "over"), "overlay": ("overlay", "on")}[self.verb]
            return f"{verb} {self.held} {word} {' '.join(self.args)}"
        return f"{VERB_TEXT[self.verb]} {' '.join(self.args)}"

    def to_dict(self) -> dict[str, Any]:
        return {"action": self.verb, "args": list(self.args)}


@dataclass(frozen=True, slots=True)
class PDDLCall:
    """A ground PDDL action written in a plan, ``(open d2 d1)``."""

    name: str
    args: tuple[str, ...]

    def __str__(self) -> str:
        return f"({' '.join((self.name, *self.args))})"


@dataclass(frozen=True, slots=True)
class Parsed:
    """The outcome of reading one proposed action."""

    status: ParseStatus
    text: str
    command: Command | PDDLCall | None = None
    message: str = ""
    suggestion: str | None = None
    count: int = 1  # executable commands found (for the step-wise reward)

    @property
    def ok(self) -> bool:
        return self.status is ParseStatus.OK


_BULLET = re.compile(r"^(?:[-*+•]|\d+[.)])\s+")
_SPEAKER = re.compile(r"^(?:llm|robot|assistant)\s*:\s*", re.IGNORECASE)
_BRACKETED = re.compile(r"\[([^\s\[\]]+)\]")      # place on [red_box]
_THE = re.compile(r" the ", re.IGNORECASE)          # pick up the red_cube_1


def _inside(m: re.Match[str]) -> str:
    return m.group(1)


def _clean(text: str) -> str:
    """Strip a reply's decoration from one command.  Every pattern here is linear in the
    text's length: whitespace is collapsed first, and no pattern can rescan a run of it."""
    t = " ".join(text.split())
    t = _BULLET.sub("", t)
    t = _SPEAKER.sub("", t)
    t = t.replace("**", "").replace("`", "").strip()
    t = t.strip("\"'“”‘’ ")
    t = t.rstrip(".!").strip()
    if "[" in t:  # (a template substitution costs tens of µs even when nothing matches)
        t = _BRACKETED.sub(_inside, t)
    t = _THE.sub(" ", f" {t} ")
    return " ".join(t.split())


def extract(reply: str) -> str:
    """The part of a whole reply that holds the action (see the module doc)."""
    matches = list(_MARKER.finditer(reply))
    if matches:
        return reply[matches[-1].end():].strip()
    lines = [ln for ln in reply.splitlines() if ln.strip()]
    return lines[-1].strip() if lines else ""


def _match(text: str) -> Command | None:
    for verb, pat in _PATTERNS:
        m = pat.match(text)
        if m:
            if verb == "end":
                return Command("end")
            obj = m.group("obj")
            held = m.groupdict().get("held")
            if held is not None and held.lower() in ("the", "it", "object"):
                held = None
            sub = m.groupdict().get("sub")
            if sub is not None and sub.lower() in ("the", "it", "some"):
                sub = None
            return Command(verb, (obj.strip(",;"),), held, sub)
    return None


def parse_command(text: str, ids: Collection[str] | None = None) -> Parsed:
    """Read one command (no reply extraction).  With ``ids``, object ids are checked."""
    raw = text
    text = _clean(text)
    if not text:
        return Parsed(ParseStatus.UNPARSEABLE, raw, message="no action given", count=0)
    if text.startswith("("):
        return _parse_pddl(raw, text, ids)
    cmd = _match(text)
    if cmd is None:
        loose = _loose(raw, text, ids)
        if loose is not None:
            return loose
        words = text.split()
        if _VERB_WORDS.match(text) and len(words) == 1:
            verb = _match(words[0] + " x")
            if verb is not None:
                need = ARITY[verb.verb]
                return Parsed(ParseStatus.ARITY, raw, message=f"'{shown(words[0])}' needs {need} object", count=0)
        if _VERB_WORDS.match(text) and not any(p.match(text) for _, p in _PATTERNS):
            first = words[0].lower()
            known = ("pick", "place", "put", "open", "close", "turn", "switch", "grasp", "grab", "end", "task", "done")
            if first not in known:
                return Parsed(ParseStatus.UNKNOWN_ACTION, raw, message=f"unknown action '{shown(first)}'; known: "
                              + ", ".join(VERB_TEXT[v] for v in VERBS), count=0)
            extra = text.split()
            return Parsed(ParseStatus.ARITY, raw, message=f"'{shown(text)}' does not fit '{shown(first)} …': it takes one "
                          "object "
                          f"id ({len(extra) - 1} words given)" if first not in ("end", "task", "done")
                          else "END takes no object", count=0)
        return Parsed(ParseStatus.UNPARSEABLE, raw, message=f"cannot read an action in {shown(repr(text), 80)}",
                      count=0)
    return _check_ids(raw, cmd, ids)


def _loose(raw: str, text: str, ids: Collection[str] | None) -> Parsed | None:
    """A command whose object is several words: an id written with spaces is a hallucination
    (with the id as suggestion); several real ids are a wrong arity."""
    for verb, pat in _LOOSE:
        m = pat.match(text)
        if m is None:
            continue
        words = m.group("obj").split()
        if ids is None or all(w in ids for w in words):
            return Parsed(ParseStatus.ARITY, raw, message=f"'{VERB_TEXT[verb]}' takes one object id, "
                          f"got {len(words)} words ({shown(' '.join(words))})", count=1)
        joined = "_".join(words)
        hint = joined if joined in ids else closest(joined, ids)
        msg = f"'{shown(' '.join(words))}' is not an object of the scene graph" + (f" (did you mean '{hint}'?)"
                                                                                  if hint else "")
        return Parsed(ParseStatus.HALLUCINATION, raw, Command(verb, (joined,)), msg, hint)
    return None


def _check_ids(raw: str, cmd: Command | PDDLCall, ids: Collection[str] | None) -> Parsed:
    if ids is not None:
        names = list(cmd.args) + ([cmd.held] if isinstance(cmd, Command) and cmd.held else []) \
            + ([cmd.substance] if isinstance(cmd, Command) and cmd.substance else [])
        for a in names:
            if a not in ids:
                hint = closest(a, ids)
                msg = f"'{shown(a)}' is not an object of the scene graph"
                return Parsed(ParseStatus.HALLUCINATION, raw, cmd, msg + (f" (did you mean '{hint}'?)" if hint else ""),
                              hint)
    return Parsed(ParseStatus.OK, raw, cmd)


def _parse_pddl(raw: str, text: str, ids: Collection[str] | None) -> Parsed:
    m = _GROUND.fullmatch(text)
    if not m:
        return Parsed(ParseStatus.UNPARSEABLE, raw, message=f"cannot read a ground PDDL action in "
                      f"{shown(repr(text), 80)}", count=0)
    # PDDL is case-insensitive: (PICK BLUE_CUBE_1 TABLE_OBJ) is (pick blue_cube_1 table_obj); a
    # mixed-case id is kept as the id (its PDDL name may carry the _obj suffix: Table -> table_obj)
    words = m.group(2).split()
    if ids is not None and any(a not in ids for a in words):
        folded: dict[str, str | None] = {}
        for i in ids:
            k = i.lower()
            folded[k] = i if k not in folded else None  # None: two ids differ only by case
        words = [a if a in ids else (folded.get(a.lower()) or a.lower()) for a in words]
    else:
        words = [a if ids is not None and a in ids else a.lower() for a in words]
    return _check_ids(raw, PDDLCall(m.group(1).lower(), tuple(words)), ids)


_GROUND = re.compile(r"\(\s*([^\s()]+)((?:\s+[^\s()]+)*)\s*\)")


def parse_structured(obj: Mapping[str, Any], ids: Collection[str] | None = None) -> Parsed:
    """Read ``{"action": "pick", "args": ["X"]}``."""
    raw = str(dict(obj))
    unknown = set(obj) - {"action", "args"}
    if unknown or not isinstance(obj.get("action"), str):
        msg = (f"unknown field(s) {sorted(unknown)}" if unknown else "missing or non-string 'action'")
        return Parsed(ParseStatus.UNPARSEABLE, raw, message=f"structured action: {msg}", count=0)
    name = re.sub(r"[\s_\-]+", "", obj["action"].lower())
    verb = _STRUCT_NAMES.get(name)
    args = obj.get("args", [])
    if not isinstance(args, list) or not all(isinstance(a, str) for a in args):
        return Parsed(ParseStatus.UNPARSEABLE, raw, message="structured action: 'args' must be a list of ids", count=0)
    if verb is None:
        hint = closest(obj["action"], VERBS)
        return Parsed(ParseStatus.UNKNOWN_ACTION, raw, message=f"unknown action '{shown(obj['action'])}'"
                      + (f" (did you mean '{hint}'?)" if hint else ""), suggestion=hint, count=0)
    if len(args) != ARITY[verb]:
        return Parsed(ParseStatus.ARITY, raw, message=f"'{verb}' takes {ARITY[verb]} argument(s), got {len(args)}",
                      count=0)
    return _check_ids(raw, Command(verb, tuple(args)), ids)


def parse_reply(reply: str | Mapping[str, Any], ids: Collection[str] | None = None) -> Parsed:
    """Read the action of a whole reply (see the module doc for where it is taken from).

    Returns a :class:`Parsed` whose ``count`` is the number of commands found;
    more than one gives :attr:`ParseStatus.MULTI_ACTION`.
    """
    if isinstance(reply, Mapping):
        return parse_structured(reply, ids)
    fast = _fast(reply)
    if fast is not None:
        return _check_ids(reply, fast, ids)
    markers = list(_MARKER.finditer(reply))
    if len(markers) > 1:  # several "Action:" lines: each one is an action
        segments = [reply[a.end():b.start()] for a, b in zip(markers, markers[1:])] + [reply[markers[-1].end():]]
        attempts = [p for p in (parse_command(x.strip().splitlines()[0] if x.strip() else "", ids) for x in segments)
                    if p.command is not None or p.status in (ParseStatus.ARITY, ParseStatus.HALLUCINATION)]
        if len(attempts) > 1:
            return _multi(reply, attempts)
    part = extract(reply)
    pieces = [p for p in _SPLIT.split(part) if p and p.strip()]
    if len(pieces) > 1:
        parsed = [(piece, parse_command(piece, ids)) for piece in pieces]
        # every piece that starts like an action counts, executable or not ("Pick A, then Place B")
        attempts = [p for piece, p in parsed if p.command is not None or _VERB_WORDS.match(_clean(piece))]
        if len(attempts) > 1:
            return _multi(reply, attempts)
        found = [p for _, p in parsed if p.command is not None]
        if len(found) == 1 and all(p.status is ParseStatus.UNPARSEABLE for _, p in parsed if p is not found[0]):
            return found[0]
    return parse_command(part, ids)


_FAST_ONE = {"pick": "pick", "open": "open", "close": "close"}
_FAST_TWO = {("place", "on"): "place_on", ("put", "on"): "place_on", ("place", "onto"): "place_on",
             ("put", "onto"): "place_on", ("place", "inside"): "place_inside", ("put", "inside"): "place_inside",
             ("place", "in"): "place_inside", ("put", "in"): "place_inside", ("place", "into"): "place_inside",
             ("put", "into"): "place_inside", ("turn", "on"): "turn_on", ("turn", "off"): "turn_off",
             ("switch", "on"): "turn_on", ("switch", "off"): "turn_off"}
_PLAIN_ID = re.compile(r"^[A-Za-z][A-Za-z0-9_\-]*$")


def _fast(text: str) -> Command | None:
    """The canonical forms (what planners and most plans write) without the general machinery;
    None sends the text down the full path, which gives the same answer."""
    words = text.split()
    n = len(words)
    if n == 2:
        verb = _FAST_ONE.get(words[0])
        if verb is not None and _PLAIN_ID.match(words[1]) and words[1].lower() != "the":
            return Command(verb, (words[1],))
    elif n == 3:
        verb = _FAST_TWO.get((words[0], words[1]))
        if verb is not None and _PLAIN_ID.match(words[2]) and words[2].lower() != "the":
            return Command(verb, (words[2],))
    elif n == 1 and words[0] in ("END", "end", "End"):
        return Command("end")
    return None


def _multi(reply: str, attempts: list[Parsed]) -> Parsed:
    first = next((p.command for p in attempts if p.command is not None), None)
    listed = "; ".join(shown(str(p.command) if p.command is not None else _clean(p.text), 60) for p in attempts[:5])
    more = f"; … {len(attempts) - 5} more" if len(attempts) > 5 else ""
    return Parsed(ParseStatus.MULTI_ACTION, reply, first,
                  f"{len(attempts)} actions in one reply ({listed}{more}); give exactly one", count=len(attempts))


def render(cmd: Command) -> str:
    """The canonical text of a command (what the planner prints and the verifier reads)."""
    return str(cmd)
