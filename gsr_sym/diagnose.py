"""Why a goal cannot be reached, in scene-graph words, before (or instead of) a planner's verdict.

:func:`diagnose` runs three checks on a compiled :class:`~gsr_sym.compile.Problem`:

- **relaxed reachability per goal literal**: the domain's actions are applied with their delete
  effects ignored until nothing new is reached (a fixpoint over the typed STRIPS schemas, grounded by
  joining preconditions against the reached facts).  A literal outside that set is unreachable by
  any plan; a negated literal is reachable when its atom is false at the start or some reachable
  action deletes it.  For an unreachable literal the achieving actions are bound to it and the
  static precondition that fails is said in words (``bowl_1 is a bowl; nothing goes inside it that
  is bigger``), or, failing that, the first precondition never reached;
- **capacity conflicts**: more goal literals put things on (or into) one thing than it holds;
- **affordance conflicts**: a goal that asks for a state and its opposite (``opened`` and
  ``closed``), or a thing on two supports.

``Diagnosis.unreachable`` is true when some conjunct (every alternative, for a disjunctive goal) is
proven unreachable, so no planner needs to run; ``findings`` name the literals, ``message`` is one
line.  Deterministic, no planner, no network.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass
from typing import Any

from gsr_sym.compile import Problem
from gsr_sym.errors import a_noun as _a
from gsr_sym.pddl.domain import Atom, Schema
from gsr_sym.pddl.formula import All, Any_, Const, Ground, Lit

#: joined bindings per schema and round before the check gives up (and says nothing)
MAX_BINDINGS = 2_000_000
_COMPLEMENT = {"opened": "closed", "closed": "opened", "turned-on": "turned-off", "turned-off": "turned-on"}


@dataclass(frozen=True, slots=True)
class Finding:
    """One reason: ``literal`` (PDDL, node ids), ``kind`` (unreachable | capacity | conflict), ``why``."""

    literal: str
    kind: str
    why: str

    def to_dict(self) -> dict[str, str]:
        return {"literal": self.literal, "kind": self.kind, "why": self.why}

    def __str__(self) -> str:
        return f"{self.literal}: {self.why}"


@dataclass(frozen=True, slots=True)
class Diagnosis:
    findings: tuple[Finding, ...]
    unreachable: bool  # proven: no plan reaches the goal
    complete: bool = True  # False when the reachability check gave up (too large)

    @property
    def message(self) -> str:
        if not self.findings:
            return ""
        head = "the goal cannot be reached" if self.unreachable else "the goal may not be reachable"
        shown = "; ".join(str(f) for f in self.findings[:6])
        more = f"; … and {len(self.findings) - 6} more" if len(self.findings) > 6 else ""
        return f"{head}: {shown}{more}"


class _TooLarge(Exception):
    pass


# -- relaxed reachability -----------------------------------------------------------------------


class _Facts:
    """Reached atoms, indexed by predicate and by (predicate, position, value)."""

    def __init__(self) -> None:
        self.all: set[Atom] = set()
        self.by_pred: dict[str, list[Atom]] = {}
        self.by_arg: dict[tuple[str, int, str], list[Atom]] = {}

    def add(self, a: Atom) -> bool:
        if a in self.all:
            return False
        self.all.add(a)
        self.by_pred.setdefault(a[0], []).append(a)
        for i, v in enumerate(a[1:]):
            self.by_arg.setdefault((a[0], i, v), []).append(a)
        return True


def _bindings(schema: Schema, facts: _Facts, typed: dict[str, list[str]], budget: list[int]):
    """Every binding of ``schema``'s parameters under which all its preconditions are reached."""
    ptype = dict(schema.params)
    pres = list(schema.pre)

    def rec(i: int, env: dict[str, str], left: list[Atom]):
        if not left:
            free = [v for v, _ in schema.params if v not in env]
            if not free:
                yield dict(env)
                return
            v = free[0]
            for o in typed.get(ptype[v], ()):
                env[v] = o
                yield from rec(i, env, left)
                del env[v]
            return
        # the precondition with the fewest candidates next
        best, cands = None, None
        for a in left:
            bound = [(k, env[x] if x.startswith("?") else x) for k, x in enumerate(a[1:])
                     if not x.startswith("?") or x in env]
            if bound:
                k, val = min(bound, key=lambda kv: len(facts.by_arg.get((a[0], kv[0], kv[1]), ())))
                c = facts.by_arg.get((a[0], k, val), [])
            else:
                c = facts.by_pred.get(a[0], [])
            if cands is None or len(c) < len(cands):
                best, cands = a, c
                if not c:
                    break
        assert best is not None
        rest = [a for a in left if a is not best]
        for fact in list(cands or ()):
            budget[0] -= 1
            if budget[0] < 0:
                raise _TooLarge
            new: dict[str, str] = {}
            ok = True
            for x, val in zip(best[1:], fact[1:]):
                if x.startswith("?"):
                    have = env.get(x, new.get(x))
                    if have is None:
                        if val not in typed_set.get(ptype.get(x, "object"), ()):
                            ok = False
                            break
                        new[x] = val
                    elif have != val:
                        ok = False
                        break
                elif x != val:
                    ok = False
                    break
            if ok:
                env.update(new)
                yield from rec(i + 1, env, rest)
                for x in new:
                    del env[x]

    typed_set = {t: set(v) for t, v in typed.items()}
    yield from rec(0, {}, pres)


def reachable(problem: Problem) -> tuple[set[Atom], set[Atom]]:
    """(atoms some plan can make true, atoms some plan can make false), with deletes ignored.

    Raises:
        _TooLarge: past ``MAX_BINDINGS`` joined bindings (the caller says nothing then).
    """
    dom = problem.domain
    objects = dict(problem.objects)
    typed: dict[str, list[str]] = {}
    for o, t in sorted(objects.items()):
        for anc in dom.ancestors(t):
            typed.setdefault(anc, []).append(o)
    facts = _Facts()
    for a in sorted(problem.init):
        facts.add(a)
    deleted: set[Atom] = set()
    changed = True
    budget = [MAX_BINDINGS]
    while changed:
        changed = False
        for schema in dom.schemas.values():
            found = list(_bindings(schema, facts, typed, budget))
            for env in found:
                for a in schema.add:
                    changed |= facts.add(tuple([a[0], *(env.get(x, x) for x in a[1:])]))
                for a in schema.delete:
                    deleted.add(tuple([a[0], *(env.get(x, x) for x in a[1:])]))
    return facts.all, deleted


# -- words --------------------------------------------------------------------------------------


class _Words:
    def __init__(self, problem: Problem) -> None:
        self.p = problem
        self.node = {k: v for k, v in problem.names.items()}

    def name(self, pddl: str) -> str:
        return self.node.get(pddl, pddl)

    def cat(self, pddl: str):
        try:
            return self.p.category(pddl)
        except KeyError:
            return None

    def a(self, pddl: str) -> str:
        c = self.cat(pddl)
        return f"{self.name(pddl)} ({_a(c.name)})" if c is not None else self.name(pddl)

    def lit(self, atom: Atom, positive: bool = True) -> str:
        text = f"({' '.join([atom[0], *(self.name(x) for x in atom[1:])])})"
        return text if positive else f"(not {text})"

    def static(self, atom: Atom) -> str:
        """A static precondition that does not hold, as a sentence."""
        pred, args = atom[0], atom[1:]
        n = [self.name(x) for x in args]
        c = [self.cat(x) for x in args]
        cn = [x.name if x is not None else "thing" for x in c]
        if pred == "support":
            return f"{n[0]} is {_a(cn[0])}; nothing can be put on it"
        if pred == "container":
            return f"{n[0]} is {_a(cn[0])}; nothing can be put inside it"
        if pred == "openable":
            return f"{n[0]} is {_a(cn[0])}, which has no lid, door or drawer to open or close"
        if pred == "switchable":
            return f"{n[0]} is {_a(cn[0])}, which cannot be turned on or off"
        if pred == "fits":
            if c[0] is not None and c[1] is not None and c[1].holds:
                return (f"{n[0]} ({_a(cn[0])}, size {c[0].size}) does not fit inside {n[1]} ({_a(cn[1])}, which holds "
                        f"things up to size {c[1].holds})")
            return f"{n[0]} ({_a(cn[0])}) does not fit inside {n[1]} ({_a(cn[1])})"
        if pred == "bears":
            return (f"{n[1]} ({_a(cn[1])}) is bigger than {n[0]} ({_a(cn[0])}), which bears only things no bigger "
                    "than itself")
        if pred in ("uncounted", "inner-uncounted"):
            return f"{n[0]} ({_a(cn[0])}) counts what it holds"
        if pred in _STATIC_WORDS:  # household: what BEHAVIOR's knowledge base says a thing does
            return _STATIC_WORDS[pred].format(*n, a=f"{n[0]} is {_a(cn[0])}")
        return f"{self.lit(atom)} is false and no action changes it"


#: household statics (substances, heat, cloth, fixing) that do not hold, as sentences
_STATIC_WORDS = {"foldable": "{a}, which is no cloth: nothing folds or unfolds it",
                 "removes": "{a}, which does not clean {1} off things",
                 "removes-soaked": "{a}, which does not clean {1} off things when soaked with {2}",
                 "absorbs": "{a}, which soaks nothing up", "insource": "{a}, which gives no {1}",
                 "flows": "{0} gives nothing unless it is turned on",
                 "cookable": "{a}, which cannot be cooked", "freezable": "{a}, which cannot be frozen",
                 "heats-on": "{a}, which heats nothing on it", "heats-in": "{a}, which heats nothing inside it",
                 "heats-shut": "{a}, which heats nothing inside it", "cools-in": "{a}, which cools nothing inside it",
                 "cools-shut": "{a}, which cools nothing inside it",
                 "attachable": "{a}, which attaches to nothing", "drapeable": "{a}, which cannot be draped",
                 "cooks-into": "{0} does not cook into {1}"}


def _bind(schema: Schema, eff: Atom, goal: Atom) -> dict[str, str] | None:
    if eff[0] != goal[0] or len(eff) != len(goal):
        return None
    env: dict[str, str] = {}
    for x, v in zip(eff[1:], goal[1:]):
        if x.startswith("?"):
            if env.setdefault(x, v) != v:
                return None
        elif x != v:
            return None
    return env


def _why_unreached(problem: Problem, atom: Atom, reached: set[Atom], w: _Words) -> str:
    """What blocks ``atom``: a failing static precondition of each action that would add it, a type
    that does not fit, or the first precondition never reached."""
    dom = problem.domain
    static = dom.static_predicates
    reasons: list[str] = []
    adders = [s for s in dom.schemas.values() if any(a[0] == atom[0] for a in s.add)]
    if not adders:
        return f"no action makes {atom[0]} true, and it is false at the start"
    ptypes_ok = []
    for s in adders:
        for eff in s.add:
            env = _bind(s, eff, atom)
            if env is None:
                continue
            ptype = dict(s.params)
            bad = [(x, v) for x, v in env.items() if not dom.is_subtype(problem.objects.get(v, "object"), ptype[x])]
            if bad:
                x, v = bad[0]
                t = ptype[x]
                c = w.cat(v)
                reasons.append(f"{w.name(v)} is {_a(str(c.name if c is not None else problem.objects.get(v)))}, which "
                               + ("is fixed: it cannot be picked up" if t == "movable" else f"is no {t}"))
                continue
            ptypes_ok.append((s, env))
            blocked = False
            for pre in s.pre:
                if pre[0] in static and all(not x.startswith("?") or x in env for x in pre[1:]):
                    g = tuple([pre[0], *(env.get(x, x) for x in pre[1:])])
                    if g not in problem.init:
                        reasons.append(w.static(g))
                        blocked = True
                        break
            if not blocked:
                for pre in s.pre:
                    if all(not x.startswith("?") or x in env for x in pre[1:]):
                        g = tuple([pre[0], *(env.get(x, x) for x in pre[1:])])
                        if g not in reached:
                            reasons.append(f"{s.name} needs {w.lit(g)}, which no plan reaches"
                                           + (f" ({_why_unreached(problem, g, reached, w)})"
                                              if g[0] == "holding" else ""))
                            break
    if not reasons:
        return "no sequence of actions reaches it"
    seen = list(dict.fromkeys(r for r in reasons if "counts what it holds" not in r)) or list(dict.fromkeys(reasons))
    return "; ".join(seen[:3])


# -- the goal -----------------------------------------------------------------------------------


def _conjuncts(g: Ground) -> list[Ground]:
    if isinstance(g, All):
        out: list[Ground] = []
        for c in g.children:
            out += _conjuncts(c)
        return out
    return [g]


def _lits(g: Ground) -> list[Lit]:
    if isinstance(g, Lit):
        return [g]
    if isinstance(g, (All, Any_)):
        return [x for c in g.children for x in _lits(c)]
    return []


def _ok(g: Ground, reached: set[Atom], deleted: set[Atom], init: frozenset[Atom]) -> bool:
    if isinstance(g, Const):
        return g.value
    if isinstance(g, Lit):
        if g.positive:
            return g.atom in reached
        # false at the start, or undone by a reachable action (a negated state a thing lacks holds
        # whatever happens, as verify says)
        return g.atom not in init or g.atom in deleted
    if isinstance(g, All):
        return all(_ok(c, reached, deleted, init) for c in g.children)
    return any(_ok(c, reached, deleted, init) for c in g.children)  # type: ignore[union-attr]


def _explain(problem: Problem, g: Ground, reached: set[Atom], deleted: set[Atom], w: _Words) -> list[Finding]:
    if isinstance(g, Const):
        if g.value:
            return []
        import re

        static = problem.domain.static_predicates
        found = []
        for m in re.finditer(r"\(([^\s()]+)((?:\s+[^\s()?]+)*)\)", str(problem.goal_formula or "")):
            atom = (m.group(1), *m.group(2).split())
            if atom[0] in static and atom not in problem.init and atom[0] in problem.domain.predicates:
                found.append(Finding(w.lit(atom), "unreachable", f"{w.lit(atom)} is false at the start and no action "
                                     "changes it"))
        return found or [Finding("(or)", "unreachable", "the goal is false whatever happens")]
    if isinstance(g, Lit):
        if g.positive:
            return [Finding(w.lit(g.atom), "unreachable", _why_unreached(problem, g.atom, reached, w))]
        comp = _COMPLEMENT.get(g.atom[0])
        if comp is not None:
            why = _why_unreached(problem, (comp, *g.atom[1:]), reached, w)
            return [Finding(w.lit(g.atom, False), "unreachable", f"{w.lit(g.atom)} holds at the start and {why}")]
        return [Finding(w.lit(g.atom, False), "unreachable", f"{w.lit(g.atom)} holds at the start and no action "
                        "that could undo it is reachable")]
    if isinstance(g, All):
        return [f for c in g.children if not _ok(c, reached, deleted, problem.init)
                for f in _explain(problem, c, reached, deleted, w)]
    alts = list(g.children)  # type: ignore[union-attr]
    first = _explain(problem, alts[0], reached, deleted, w) if alts else []
    if len(alts) > 1 and first:
        f = first[0]
        return [Finding(f.literal, f.kind, f"{f.why} (and none of the other {len(alts) - 1} alternatives is "
                                            "reachable either)")]
    return first


def _capacity(problem: Problem, g: Ground, w: _Words, ok=lambda x: True) -> list[Finding]:
    """Goal conjuncts that put more things on (or into) one thing than it holds, or one thing in two places."""
    out: list[Finding] = []
    on: dict[str, list[str]] = {}
    inn: dict[str, list[str]] = {}
    states: dict[Atom, bool] = {}
    for c in _conjuncts(g):
        if not isinstance(c, Lit):
            continue
        a = c.atom
        if c.positive and a[0] == "ontop":
            on.setdefault(a[2], []).append(a[1])
        elif c.positive and a[0] == "inside":
            inn.setdefault(a[2], []).append(a[1])
        if a[0] in _COMPLEMENT:
            key = ("opened" if a[0] in ("opened", "closed") else "turned-on", *a[1:])
            want = (a[0] in ("opened", "turned-on")) == c.positive
            if key in states and states[key] != want:
                out.append(Finding(w.lit(a, c.positive), "conflict",
                                   f"the goal also asks for the opposite state of {w.name(a[1])}"))
            states[key] = want
    for s, things in sorted(on.items()):
        cat = w.cat(s)
        cap = cat.capacity if cat is not None else None
        if cap and len(things) > cap:
            out.append(Finding(f"(ontop … {w.name(s)})", "capacity",
                               f"the goal puts {len(things)} things on {w.name(s)} ({', '.join(w.name(t) for t in things)}), "
                               f"and {_a(cat.name)} holds {cap}"))
    for ctr, things in sorted(inn.items()):
        cat = w.cat(ctr)
        cap = cat.inside_capacity if cat is not None else None
        if cap and len(things) > cap:
            out.append(Finding(f"(inside … {w.name(ctr)})", "capacity",
                               f"the goal puts {len(things)} things inside {w.name(ctr)}, and {_a(cat.name)} holds {cap}"))
    # one place at a time: what each conjunct forces of a thing's place (a set of (relation, target)),
    # intersected over the conjuncts
    forced: dict[str, tuple[set[tuple[str, str]], Ground]] = {}
    for c in _conjuncts(g):
        for thing in sorted({lit.atom[1] for lit in _lits(c) if lit.positive and lit.atom[0] in ("ontop", "inside")}):
            places = _places(c, thing, ok)
            if places is None:
                continue
            if thing in forced:
                before, first = forced[thing]
                both = before & places
                if not both:
                    out.append(Finding(_text(c, w, ok), "conflict",
                                       f"the goal also asks for {_text(first, w)}; {w.name(thing)} is in one place "
                                       "at a time"))
                    continue
                forced[thing] = (both, first)
            else:
                forced[thing] = (places, c)
    return out


def _places(g: Ground, thing: str, ok=lambda x: True) -> set[tuple[str, str]] | None:
    """The places (relation, target) ``g`` allows ``thing`` to be in, or None when it says nothing;
    alternatives that ``ok`` says no plan reaches are left out."""
    if isinstance(g, Lit):
        if g.positive and g.atom[0] in ("ontop", "inside") and g.atom[1] == thing:
            return {(g.atom[0], g.atom[2])}
        return None
    if isinstance(g, All):
        got = [p for p in (_places(c, thing, ok) for c in g.children) if p is not None]
        if not got:
            return None
        out = set(got[0])
        for p in got[1:]:
            out &= p
        return out
    if isinstance(g, Any_):
        out: set[tuple[str, str]] = set()
        for c in g.children:
            if not ok(c):
                continue
            p = _places(c, thing, ok)
            if p is None:
                return None
            out |= p
        return out
    return None


def _text(g: Ground, w: "_Words", ok=lambda x: True, limit: int = 160) -> str:
    """A ground formula in node ids; of an ``or``, only the alternatives ``ok`` keeps."""
    def rec(x: Ground) -> str:
        if isinstance(x, Lit):
            return w.lit(x.atom, x.positive)
        if isinstance(x, Const):
            return "(and)" if x.value else "(or)"
        kids = [c for c in x.children if isinstance(x, All) or ok(c)] or list(x.children)  # type: ignore[union-attr]
        if len(kids) == 1:
            return rec(kids[0])
        return f"({'and' if isinstance(x, All) else 'or'} {' '.join(rec(c) for c in kids)})"

    t = rec(g)
    return t if len(t) <= limit else t[: limit - 1] + "…"


def diagnose(problem: Problem) -> Diagnosis:
    """The reasons ``problem``'s goal cannot (or may not) be reached; no findings when none is found."""
    if problem.goal is None:
        return Diagnosis((), False)
    w = _Words(problem)
    try:
        reached, deleted = reachable(problem)
    except _TooLarge:
        findings = _capacity(problem, problem.goal, w)
        return Diagnosis(tuple(findings), any(f.kind in ("capacity", "conflict") for f in findings), complete=False)
    findings = _capacity(problem, problem.goal, w, lambda x: _ok(x, reached, deleted, problem.init))
    hard = any(f.kind in ("capacity", "conflict") for f in findings)
    if _ok(problem.goal, reached, deleted, problem.init):
        return Diagnosis(tuple(findings), hard)
    return Diagnosis(tuple(_explain(problem, problem.goal, reached, deleted, w)) + tuple(findings), True)


def _debug(problem: Problem) -> dict[str, Any]:  # pragma: no cover - a helper for the REPL
    reached, deleted = reachable(problem)
    return {"reached": len(reached), "deleted": len(deleted), "by_pred": Counter(a[0] for a in reached)}


__all__ = ["Diagnosis", "Finding", "MAX_BINDINGS", "diagnose", "infer_domain", "reachable"]


def infer_domain(graph, *, where: str = "scene") -> str:
    """The domain a scene graph is written over: ``gsr`` when its taxonomy has every category of the
    scene (GSR-Bench's scenes), else ``household`` when that one has them; otherwise refused.

    Raises:
        InputError: no domain of the project has every category, naming those that are missing.
    """
    from gsr_sym.errors import InputError
    from gsr_sym.resources import resolve_domain

    cats = sorted({n.category for n in graph.nodes.values()} if isinstance(graph.nodes, dict)
                  else {n.category for n in graph.nodes})
    missing = {}
    for name in ("gsr", "household"):
        tax = resolve_domain(name).taxonomy.categories
        gone = [c for c in cats if c not in tax]
        if not gone:
            return name
        missing[name] = gone
    raise InputError("no domain has every category of the scene, so none is guessed (give --domain): "
                     + "; ".join(f"{d} lacks {', '.join(g[:5])}{' …' if len(g) > 5 else ''}"
                                 for d, g in missing.items()), where=where)
