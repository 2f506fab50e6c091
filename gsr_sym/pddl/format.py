"""Write a :class:`Domain` back as PDDL text (sorted where order carries no meaning)."""

from __future__ import annotations

from collections.abc import Iterable

from gsr_sym.pddl.domain import Domain, Predicate, Schema


def _typed(params) -> str:
    return " ".join(f"{v} - {t}" for v, t in params)


def _atom(a) -> str:
    return f"({' '.join(a)})"


def schema_to_pddl(s: Schema) -> str:
    pre = " ".join(_atom(a) for a in s.pre)
    eff = " ".join([*(_atom(a) for a in s.add), *(f"(not {_atom(a)})" for a in s.delete)])
    return (f"  (:action {s.name}\n    :parameters ({_typed(s.params)})\n"
            f"    :precondition (and {pre})\n    :effect (and {eff}))")


def domain_to_pddl(domain: Domain, *, extra_predicates: Iterable[Predicate] = (),
                   extra_schemas: Iterable[Schema] = (), extra_constants: dict[str, str] | None = None) -> str:
    """The domain as PDDL; ``extra_*`` are appended (the planner adds goal-reaching actions,
    whose preconditions name the problem's objects, so those become constants)."""
    children: dict[str, list[str]] = {}
    for t, parent in domain.types.items():
        if parent is not None:
            children.setdefault(parent, []).append(t)
    types = "\n".join(f"    {' '.join(sorted(kids))} - {parent}" for parent, kids in sorted(children.items()))
    preds = [*domain.predicates.values(), *extra_predicates]
    pred_text = "\n".join(f"    ({p.name}{' ' + _typed(p.params) if p.params else ''})" for p in preds)
    consts = ""
    constants = {**domain.constants, **(extra_constants or {})}
    if constants:
        consts = "  (:constants " + " ".join(f"{c} - {t}" for c, t in sorted(constants.items())) + ")\n"
    actions = "\n".join(schema_to_pddl(s) for s in [*domain.schemas.values(), *extra_schemas])
    return (f"(define (domain {domain.name})\n  (:requirements :strips :typing)\n  (:types\n{types})\n{consts}"
            f"  (:predicates\n{pred_text})\n{actions})\n")
