"""Goal formulas: and / or / not / imply / forall / exists over the domain's predicates.

A goal is parsed once against a domain and a set of typed objects, then
*grounded*: quantifiers expand over the objects of their type and static
atoms (facts no action changes, such as ``has-color``) are replaced by their
truth value from the initial state.  What remains is a :class:`Ground`
formula over fluent atoms, which evaluates on a state in a few set lookups.

Task progress (see docs/verifier.md) is defined on the ground formula in
negation normal form: a literal counts 1 of 1 when true, 0 of 1 otherwise;
``and`` adds its children's counts; ``or`` (so also ``exists`` and ``imply``)
takes the child with the highest satisfied fraction, ties going to the child
with more literals, then to the first.  Progress is satisfied/total, and 1.0
for a goal that grounds to ``true``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from itertools import product

from gsr_sym._suggest import did_you_mean
from gsr_sym.errors import GoalError, PDDLError, a_noun, shown
from gsr_sym.pddl.domain import Atom, Domain, parse_typed_list
from gsr_sym.pddl.sexpr import SExpr, parse_sexprs

# -- ground formulas (what the verifier evaluates) ---------------------------------


@dataclass(frozen=True, slots=True)
class Lit:
    atom: Atom
    positive: bool = True


@dataclass(frozen=True, slots=True)
class All:
    children: tuple["Ground", ...]


@dataclass(frozen=True, slots=True)
class Any_:
    children: tuple["Ground", ...]


@dataclass(frozen=True, slots=True)
class Const:
    value: bool


Ground = Lit | All | Any_ | Const
TRUE, FALSE = Const(True), Const(False)


def holds(g: Ground, state: frozenset[Atom] | set[Atom]) -> bool:
    """Truth of a ground formula in ``state``."""
    if isinstance(g, Lit):
        return (g.atom in state) is g.positive
    if isinstance(g, All):
        return all(holds(c, state) for c in g.children)
    if isinstance(g, Any_):
        return any(holds(c, state) for c in g.children)
    return g.value


def counts(g: Ground, state: frozenset[Atom] | set[Atom]) -> tuple[int, int]:
    """(satisfied literals, total literals) under the best choice at each ``or``."""
    if isinstance(g, Lit):
        return (1 if (g.atom in state) is g.positive else 0), 1
    if isinstance(g, All):
        s = t = 0
        for c in g.children:
            cs, ct = counts(c, state)
            s += cs
            t += ct
        return s, t
    if isinstance(g, Any_):
        best: tuple[int, int] | None = None
        for c in g.children:
            cs, ct = counts(c, state)
            if best is None or cs * best[1] > best[0] * ct or (cs * best[1] == best[0] * ct and ct > best[1]):
                best = (cs, ct)
        return best if best is not None else (0, 1)
    return (1, 1) if g.value else (0, 1)


def progress(g: Ground, state: frozenset[Atom] | set[Atom]) -> float:
    """Task progress in [0, 1]: satisfied ground goal literals / all ground goal literals."""
    s, t = counts(g, state)
    return s / t if t else 1.0


def literals(g: Ground) -> list[Lit]:
    """Every literal of a ground formula (for conjunctive goals: the goal atoms)."""
    if isinstance(g, Lit):
        return [g]
    if isinstance(g, (All, Any_)):
        return [x for c in g.children for x in literals(c)]
    return []


def is_conjunctive(g: Ground) -> bool:
    """True when ``g`` is a conjunction of positive atoms (a STRIPS goal)."""
    if isinstance(g, Lit):
        return g.positive
    if isinstance(g, All):
        return all(isinstance(c, Lit) and c.positive for c in g.children)
    return isinstance(g, Const) and g.value


def to_pddl(g: Ground) -> str:
    if isinstance(g, Lit):
        a = f"({' '.join(g.atom)})"
        return a if g.positive else f"(not {a})"
    if isinstance(g, All):
        return "(and " + " ".join(to_pddl(c) for c in g.children) + ")" if g.children else "(and)"
    if isinstance(g, Any_):
        return "(or " + " ".join(to_pddl(c) for c in g.children) + ")"
    return "(and)" if g.value else "(or)"


def _and(children: list[Ground]) -> Ground:
    flat: list[Ground] = []
    for c in children:
        if c == FALSE:
            return FALSE
        if c == TRUE:
            continue
        flat.extend(c.children if isinstance(c, All) else (c,))
    flat = list(dict.fromkeys(flat))
    return TRUE if not flat else flat[0] if len(flat) == 1 else All(tuple(flat))


def _or(children: list[Ground]) -> Ground:
    flat: list[Ground] = []
    for c in children:
        if c == TRUE:
            return TRUE
        if c == FALSE:
            continue
        flat.extend(c.children if isinstance(c, Any_) else (c,))
    flat = list(dict.fromkeys(flat))
    return FALSE if not flat else flat[0] if len(flat) == 1 else Any_(tuple(flat))


# -- lifted formulas (what a goal file says) ----------------------------------------


@dataclass(frozen=True, slots=True)
class Formula:
    """A parsed, checked goal formula; ``expr`` is its s-expression."""

    expr: SExpr
    text: str

    def __str__(self) -> str:
        return self.text


_CONNECTIVES = {"and", "or", "not", "imply", "forall", "exists", "=", "initially"}


def parse_formula(text: str | SExpr, domain: Domain, objects: Mapping[str, str], *,
                  source: str = "goal") -> Formula:
    """Parse and check a goal against ``domain`` and the problem's ``objects`` (name -> type).

    Raises:
        GoalError: for a malformed formula, an unknown predicate, object or
            type, a wrong arity or an unbound variable; the message names it.
    """
    if isinstance(text, SExpr):
        expr, raw = text, _sexpr_text(text)
    else:
        try:
            parsed = parse_sexprs(text, source=source)
        except PDDLError as exc:
            raise GoalError(exc.message, where=exc.where) from None
        if len(parsed) != 1 or not isinstance(parsed[0], SExpr):
            raise GoalError("a goal is one formula in parentheses, e.g. (and (inside a b) …)", where=source)
        expr, raw = parsed[0], " ".join(text.split())
    _check(expr, domain, objects, {}, source)
    return Formula(expr, raw)


def _sexpr_text(e: SExpr | str) -> str:
    return e if isinstance(e, str) else "(" + " ".join(_sexpr_text(x) for x in e.items) + ")"


def _check(e: SExpr | str, domain: Domain, objects: Mapping[str, str], bound: dict[str, str], source: str) -> None:
    if not isinstance(e, SExpr) or not e.items or not isinstance(e.items[0], str):
        raise GoalError(f"expected a formula in parentheses, got {shown(repr(_sexpr_text(e)), 80)}", where=f"{source}")
    head, args = e.items[0], e.items[1:]
    if head in ("and", "or"):
        for a in args:
            _check(a, domain, objects, bound, source)
    elif head == "not":
        if len(args) != 1:
            raise GoalError("(not …) takes exactly one formula", where=source)
        _check(args[0], domain, objects, bound, source)
    elif head == "=":
        if len(args) != 2 or not all(isinstance(a, str) for a in args):
            raise GoalError("(= A B) compares two names or variables", where=source)
        for a in args:
            if a.startswith("?") and a not in bound:  # type: ignore[union-attr]
                raise GoalError(f"variable {shown(a)} is not bound by forall/exists", where=source)
            if not a.startswith("?") and a not in objects:  # type: ignore[union-attr]
                raise GoalError(f"unknown object '{shown(a)}' in (= …){did_you_mean(a, objects)}", where=source)  # type: ignore[arg-type]
    elif head == "initially":
        if len(args) != 1:
            raise GoalError("(initially FORMULA) takes exactly one formula", where=source)
        _check(args[0], domain, objects, bound, source)
    elif head == "imply":
        if len(args) != 2:
            raise GoalError("(imply A B) takes exactly two formulas", where=source)
        for a in args:
            _check(a, domain, objects, bound, source)
    elif head in ("forall", "exists"):
        if len(args) != 2 or not isinstance(args[0], SExpr):
            raise GoalError(f"({head} (?x - type) FORMULA) expected", where=source)
        variables = parse_typed_list(args[0].items, source, args[0])
        for v, t in variables:
            if not v.startswith("?"):
                raise GoalError(f"quantified variable '{shown(v)}' must start with '?'", where=source)
            if t not in domain.types:
                raise GoalError(f"unknown type '{shown(t)}'{did_you_mean(t, domain.types)}", where=source)
        _check(args[1], domain, objects, {**bound, **dict(variables)}, source)
    else:
        pred = domain.predicates.get(head)
        if pred is None:
            raise GoalError(f"unknown predicate '{shown(head)}'{did_you_mean(head, domain.predicates)}", where=source)
        if len(args) != pred.arity:
            raise GoalError(f"predicate '{shown(head)}' takes {pred.arity} argument(s), got {len(args)}", where=source)
        for a, (_, ptype) in zip(args, pred.params):
            if not isinstance(a, str):
                raise GoalError(f"arguments of '{shown(head)}' must be names", where=source)
            if a.startswith("?"):
                if a not in bound:
                    raise GoalError(f"variable {shown(a)} is not bound by forall/exists", where=source)
            elif a not in objects:
                raise GoalError(f"unknown object '{shown(a)}' in ({shown(head)} …){did_you_mean(a, objects)}", where=source)
            elif not domain.is_subtype(objects[a], ptype):
                raise GoalError(f"'{shown(a)}' is {a_noun(objects[a])}, but ({shown(head)} …) needs {a_noun(ptype)} there", where=source)


#: The most ground formulas a goal may expand to (the bindings of its quantifiers, summed over
#: its atoms); ``GSR_SYM_MAX_GROUNDING`` overrides it.  GSR-Bench's largest goal expands to a few
#: hundred.
MAX_GROUNDING = 1_000_000


def max_grounding() -> int:
    import os

    env = os.environ.get("GSR_SYM_MAX_GROUNDING", "").strip()
    ok = env.isascii() and env.isdigit() and len(env) <= 18  # not "²", not 5,000 digits
    return int(env) if ok and int(env) > 0 else MAX_GROUNDING


def expansion_size(formula: Formula | SExpr, domain: Domain, objects: Mapping[str, str]) -> int:
    """How many ground atoms, comparisons and constants grounding would produce, computed
    without expanding anything (exact, as a Python int, however large)."""
    expr = formula.expr if isinstance(formula, Formula) else formula
    count: dict[str, int] = {}
    counted = [False]  # objects per type, counted at the first quantifier (a ground goal needs none)

    def of_type(t: str) -> int:
        if not counted[0]:
            for name in objects:
                for a in domain.ancestors(objects[name]):
                    count[a] = count.get(a, 0) + 1
            counted[0] = True
        return count.get(t, 0)

    def size(e: SExpr) -> int:
        head, args = e.items[0], e.items[1:]
        if head in ("not", "initially"):
            return size(args[0])  # type: ignore[arg-type]
        if head in ("and", "or", "imply"):
            return sum(size(a) for a in args) or 1  # type: ignore[arg-type]
        if head in ("forall", "exists"):
            n = 1
            for _, t in parse_typed_list(args[0].items, "goal", args[0]):  # type: ignore[union-attr]
                n *= of_type(t)
            return n * size(args[1])  # type: ignore[arg-type]
        return 1

    return size(expr)


def ground(formula: Formula, domain: Domain, objects: Mapping[str, str], static: frozenset[Atom],
           init: frozenset[Atom] | None = None, *, budget: int | None = None) -> Ground:
    """Expand quantifiers over ``objects``, fold static atoms using ``static`` (the static facts),
    ``(= a b)`` by name, and ``(initially φ)`` by evaluating φ on ``init`` (the initial state).

    ``initially`` lets a goal pick its objects by where they start ("all items
    from the yellow box"): it is not PDDL, and it is gone after grounding.

    Raises:
        GoalError: the goal would expand to more than ``budget`` ground formulas
            (default :func:`max_grounding`); the size is computed before expanding.
    """
    limit = max_grounding() if budget is None else budget
    n = expansion_size(formula, domain, objects)
    if n > limit:
        shown_n = f"{n:,}" if n < 10**15 else f"about 10^{len(str(n)) - 1}"
        raise GoalError(f"the goal would expand to {shown_n} ground formulas over the scene's objects; "
                        f"the limit is {limit:,} (GSR_SYM_MAX_GROUNDING raises it)", where="goal")
    by_type: dict[str, list[str]] = {}
    indexed = [False]  # objects by type, sorted, built at the first quantifier

    def pool(t: str) -> list[str]:
        if not indexed[0]:
            for name in sorted(objects):
                for a in domain.ancestors(objects[name]):
                    by_type.setdefault(a, []).append(name)
            indexed[0] = True
        return by_type.get(t, [])

    statics = domain.static_predicates

    def go(e: SExpr, env: dict[str, str], positive: bool) -> Ground:
        head, args = e.items[0], e.items[1:]
        if head == "not":
            return go(args[0], env, not positive)  # type: ignore[arg-type]
        if head == "imply":
            a, b = args
            parts = [go(a, env, not positive), go(b, env, positive)]  # type: ignore[arg-type]
            return _or(parts) if positive else _and(parts)
        if head in ("and", "or"):
            parts = [go(a, env, positive) for a in args]  # type: ignore[arg-type]
            return _and(parts) if (head == "and") == positive else _or(parts)
        if head == "=":
            a, b = (env.get(x, x) for x in args)  # type: ignore[arg-type]
            return Const((a == b) is positive)
        if head == "initially":
            if init is None:
                raise GoalError("(initially …) needs the initial state", where="goal")
            return Const(holds(go(args[0], env, True), init) is positive)  # type: ignore[arg-type]
        if head in ("forall", "exists"):
            variables = parse_typed_list(args[0].items, "goal", args[0])  # type: ignore[union-attr]
            pools = [pool(t) for _, t in variables]
            parts = [go(args[1], {**env, **{v: o for (v, _), o in zip(variables, combo)}}, positive)  # type: ignore[arg-type]
                     for combo in product(*pools)]
            return _and(parts) if (head == "forall") == positive else _or(parts)
        atom = (head, *(env.get(a, a) for a in args))  # type: ignore[misc]
        if head in statics:
            return Const((atom in static) is positive)
        return Lit(atom, positive)  # type: ignore[arg-type]

    return go(formula.expr, {}, True)
