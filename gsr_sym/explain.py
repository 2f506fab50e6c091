"""Unmet preconditions as sentences in scene-graph words: what the verifier says and why.

Each sentence names the node ids the user sees (never the PDDL names) and, where it helps, what
the action needs ("red_box is closed; place inside needs it open").
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

from gsr_sym.compile import PREDICATE_STATES
from gsr_sym.errors import a_noun  # noqa: F401  (re-exported: the messages of verify and explain use it)
from gsr_sym.pddl.domain import Atom


def _held(state: Iterable[Atom]) -> str | None:
    for a in state:
        if a[0] == "holding":
            return a[1]
    return None


def _location(state: Iterable[Atom], x: str) -> Atom | None:
    for a in state:
        if (a[0] == "ontop" or a[0] == "inside") and a[1] == x:
            return a
    return None


def blocked_by(upper: str, lower: str, *, names: Mapping[str, str]) -> str:
    """The drawer-blocking sentence: the open drawer ``upper`` stands above ``lower``."""
    u, d = names.get(upper, upper), names.get(lower, lower)
    return f"{u} is open and blocks {d} below it; close {u} first"


#: Fluent preconditions whose sentence only names the object: "<id> <sentence>".
_STATE_SENTENCES = {"opened": "is closed; {verb} needs it open", "closed": "is open; {verb} needs it closed",
                    "turned-off": "is already on", "turned-on": "is off; {verb} needs it on"}
#: Static preconditions: the kind of object is wrong ("<id> is a <category>; <sentence>").
_AFFORDANCE_SENTENCES = {"support": "nothing can be placed on top of it",
                         "container": "nothing can be placed inside it",
                         "packable": "it does not fit inside a container",
                         "openable": "it cannot be opened or closed",
                         "switchable": "it cannot be turned on or off",
                         "foldable": "it is no cloth: it cannot be folded or unfolded",
                         "cookable": "it cannot be cooked", "freezable": "it cannot be frozen",
                         "heats-on": "it heats nothing on it", "heats-in": "it heats nothing inside it",
                         "heats-shut": "it heats nothing inside it", "cools-in": "it cools nothing inside it",
                         "cools-shut": "it cools nothing inside it",
                         "attachable": "nothing attaches to it, and it attaches to nothing",
                         "drapeable": "it cannot be draped over things"}


def explain(atom: Atom, state: Iterable[Atom], verb: str, *, names: Mapping[str, str],
            types: Mapping[str, str]) -> str:
    """An unmet precondition as a sentence in scene-graph words.

    Args:
        atom: the unmet ground atom (PDDL names; ``?o`` marks an argument the state could not supply).
        state: the state the action was proposed in.
        verb: the action as the sentence names it ("pick", "place inside" …).
        names: PDDL name -> node id.
        types: PDDL name -> PDDL type (the category).
    """
    def w(x: str) -> str:
        return names.get(x, x)

    p, args = atom[0], atom[1:]
    x = args[0] if args else ""
    if p == "handempty":
        held = _held(state)
        return f"the gripper holds {w(held) if held else 'something'}; {verb} needs an empty gripper"
    if p == "holding":
        held = _held(state)
        if x == "?o" or held is None:
            return f"the gripper is empty; {verb} needs {_HELD_FOR.get(verb, 'the object to place')} in the gripper"
        return f"the gripper holds {w(held)}, not {w(x)}"
    if p == "clear":
        if _held(state) == x:
            return f"{w(x)} is in the gripper"
        above = sorted(w(a[1]) for a in state if a[0] == "ontop" and a[2] == x)
        if above:
            return f"{', '.join(above)} {'is' if len(above) == 1 else 'are'} on top of {w(x)}; {verb} needs nothing on it"
        return f"{w(x)} is not clear"
    if p == "bears":  # household: a one-thing support takes nothing bigger than itself
        return (f"{w(args[1])} is {a_noun(types.get(args[1], '?'))}, too big to stand on {w(x)} "
                f"({a_noun(types.get(x, '?'))})")
    if p == "fits":  # household: what goes into what, by size
        return f"{w(x)} is {a_noun(types.get(x, '?'))}; it does not fit inside {w(args[1])} ({a_noun(types.get(args[1], '?'))})"
    room = _ROOM.get(p)
    if room is not None:  # household: counted room on a support (a tray holds 3) or in a container (a bowl 3)
        rel, within, where_, what, kind = room
        n = sum(1 for a in state if a[0] == rel and a[2] == x)
        cap = sum(1 for a in state if a[0] == within and a[1] == x)
        if p in _UNCOUNTED:
            return (f"{w(x)} is {a_noun(types.get(x, '?'))}, which counts {what} (it holds {cap}); "
                    f"{verb} is for {a_noun(kind)} that does not count")
        if p == within:
            return f"{w(x)} is {a_noun(types.get(x, '?'))}; it holds no {args[1].removeprefix('count')} things {where_}"
        if n >= cap and not verb.startswith("pick"):
            return (f"{w(x)} already holds {n} thing{'' if n == 1 else 's'} (its capacity); {verb} needs room "
                    f"{'on' if rel == 'ontop' else 'in'} it")
        return f"{w(x)} holds {n} thing{'' if n == 1 else 's'} {where_}, not {args[1].removeprefix('count')}"
    if p in ("succ", "zero", "positive"):
        return f"({' '.join((p, *args))}) does not hold: the counts do not follow"
    if p == "apart":  # household: placed next to one other thing at a time
        partner = next((a[2] for a in state if a[0] == "beside" and a[1] == x), None)
        if partner is None:
            return f"{w(x)} is placed next to something"
        return f"{w(x)} is already beside {w(partner)} (placed next to each other); {verb} needs {w(x)} beside nothing else"
    if p == "beside":
        return f"{w(x)} is not beside {w(args[1])}"
    if p == "ontop" and verb in ("place next to", "place-next-to"):
        if args[1].startswith("?"):
            return f"{w(x)} is not standing on anything; place next to needs it on a support"
        return f"{w(x)} is not on {w(args[1])}; place next to puts things on the support of {w(x)}"
    if p in ("ontop", "inside") and verb in ("cook", "freeze") and len(args) == 2:
        where = "on" if p == "ontop" else "inside"
        return (f"{w(x)} is not {where} {w(args[1])}; {verb} needs it on or in a "
                f"{'heat' if verb == 'cook' else 'cold'} source (or in or on a vessel there)")
    if p == "ontop" and args[1] == "?s":
        if _held(state) == x:
            return f"{w(x)} is already in the gripper"
        return f"{w(x)} is not on or inside anything"
    if p == "closed" and len(args) == 1 and verb == "open":
        return f"{w(x)} is already open"
    if p in _STATE_SENTENCES:
        return f"{w(x)} {_STATE_SENTENCES[p].format(verb=verb)}"
    if p == "uncontained":
        loc = _location(state, x)
        where = f" {w(loc[2])}" if loc else " a container"
        return f"{w(x)} is inside{where}; nothing can be stacked on things inside a container"
    if p in _AFFORDANCE_SENTENCES:
        return f"{w(x)} is {a_noun(types.get(x, '?'))}; {_AFFORDANCE_SENTENCES[p]}"
    if p == "guard":
        return f"{w(x)} does not block {w(args[1])}"
    if p in ("attached", "draped", "overlaid"):
        return f"{w(x)} is not {p} to {w(args[1])}" if p == "attached" else f"{w(x)} is not {p} on {w(args[1])}"
    if p in _SUBSTANCE_SENTENCES:  # household: substances (BEHAVIOR's particle systems)
        s_ = w(args[-1]) if not args[-1].startswith("?") else "that substance"
        text = _SUBSTANCE_SENTENCES[p].format(x=w(x), s=s_, verb=verb, kind=a_noun(types.get(x, "?")),
                                              s1=w(args[1]) if len(args) > 1 else "")
        return text
    word = PREDICATE_STATES.get(p)
    if word:
        return f"{w(x)} is not {word}"
    return f"({' '.join((p, *(w(a) for a in args)))}) does not hold"


#: what each substance verb needs in the gripper (household)
_HELD_FOR = {"attach to": "the thing to attach", "drape over": "the cloth to drape",
             "overlay on": "the cloth to overlay", "clean": "a cleaning tool", "soak in": "a tool to soak", "fill from": "an open container",
             "pour into": "a container of something", "apply to": "a shaker, an atomizer or a container of something"}
#: substance preconditions (household): fluent ones say what the state lacks, static ones what the thing is
_SUBSTANCE_SENTENCES = {
    "covered": "{x} is not covered with {s}",
    "saturated": "{x} is not soaked with {s}; soak it in a source of {s} first",
    "contains": "{x} holds no {s}",
    "filled": "{x} is not full of {s}",
    "removes": "{x} is {kind}, which does not clean {s1} off things",
    "removes-soaked": "{x} is {kind}, which does not clean {s1} off things when soaked with {s}",
    "absorbs": "{x} is {kind}, which soaks nothing up",
    "insource": "{x} is {kind}, which gives no {s}",
    "flows": "{x} gives nothing unless it is turned on",
    "cooks-into": "{x} does not cook into {s}",
    "real": "{x} does not exist yet",
}
#: counted room (household): predicate -> (the relation counted, its within predicate, where the things
#: are, what is counted, the kind of object)
_SUPPORT_ROOM = ("ontop", "room-for", "on top", "what stands on it", "support")
_CONTAINER_ROOM = ("inside", "inner-within", "inside", "what is inside it", "container")
_ROOM = {"level": _SUPPORT_ROOM, "uncounted": _SUPPORT_ROOM, "room-for": _SUPPORT_ROOM,
         "inner-level": _CONTAINER_ROOM, "inner-uncounted": _CONTAINER_ROOM, "inner-within": _CONTAINER_ROOM}
_UNCOUNTED = ("uncounted", "inner-uncounted")
