"""The generated grounder of an action schema (private to :mod:`gsr_sym.verify`): each ground
action's precondition, add and delete sets as one generated function of the argument tuple —
several times faster than substituting through a binding per call, and the same sets
(``tests/test_verify.py`` checks them against :meth:`Schema.ground`)."""

from __future__ import annotations

from typing import Any

from gsr_sym.pddl.domain import Atom, Schema

_GROUNDERS: dict[Schema, Any] = {}


def grounder_of(schema: Schema) -> Any:
    """The generated grounder of ``schema``, built once per process (generating one costs more
    than grounding many times; the schemas of a domain are shared by all its problems)."""
    hit = _GROUNDERS.get(schema)
    if hit is None:
        if len(_GROUNDERS) >= 4096:
            _GROUNDERS.pop(next(iter(_GROUNDERS)))
        hit = _GROUNDERS[schema] = _grounder(schema)
    return hit


def _grounder(schema: Schema) -> Any:
    """``schema.ground`` as one generated function of the argument tuple: each atom is a tuple
    display with the arguments at their positions (predicate names and constants are inserted
    with ``repr``, so the source is only tuple and string literals).  Several times faster
    than substituting through a binding per call, and the same sets."""
    index = {var: i for i, (var, _) in enumerate(schema.params)}

    def atom(a: Atom) -> str:
        return "(" + "".join(f"a[{index[x]}], " if x in index else f"{x!r}, " for x in a[1:]).join(
            (f"{a[0]!r}, ", "")) + ")"

    def atoms(xs: tuple[Atom, ...]) -> str:
        return "frozenset((" + "".join(atom(x) + ", " for x in xs) + "))"

    source = f"lambda a: ({atoms(schema.pre)}, {atoms(schema.add)}, {atoms(schema.delete)})"
    return eval(source, {"__builtins__": {}, "frozenset": frozenset})  # noqa: S307 (literals only)
