"""The plan loop's fast structures (private to :mod:`gsr_sym.verify`).

The reference path of a step (:meth:`gsr_sym.verify.Verifier.step`) needs none of these; each is
here because a benchmark showed that it pays, said in its first line:

- :class:`_Where` — grounding reads what the gripper holds and where an object stands from an
  index kept up to date by each step, not from a scan of the state (every step of every plan);
- :class:`_Layered`, :class:`_LayeredState` — on a large scene a plan layers its changes over the
  start state and index instead of copying them (``benchmarks/bench_growth.py``: a 100k-node
  scene verifies in 0.65 s, with copies the growth from 10k to 100k nodes fails its bar);
- :class:`_Seen` — the atoms that held so far, without a copy of the start state (the same);
- :class:`_Fast`, :class:`_Applied` — a command read before, grounded once per place it is
  applied from, with its sets and ΔSG precomputed: the plan loop's fast path
  (``benchmarks/bench_fast_path.py``: several times the reference path's steps per second;
  ``bench_batch.py``'s 1,000 plans/s bar needs it).
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
from typing import Any

from gsr_sym.compile import PREDICATE_RELATIONS, PREDICATE_STATES, SG_RELATIONS
from gsr_sym.delta import Delta
from gsr_sym.pddl.domain import Atom

#: the empty ΔSG (shared: a step that changes nothing reports it)
EMPTY = Delta()
_MISSING: Any = object()


class _Where:
    """Where things are in a state: what the gripper holds and each object's ontop/inside atom.

    Built once from a state (one scan) and kept up to date from each step's
    add and delete sets, so that grounding never scans the state.
    """

    __slots__ = ("held", "loc")

    def __init__(self, held: str | None, loc: "dict[str, Atom] | _Layered") -> None:
        self.held = held
        self.loc = loc

    @classmethod
    def of(cls, state: Iterable[Atom]) -> "_Where":
        held, loc = None, {}
        for a in state:
            p = a[0]
            if p == "ontop" or p == "inside":
                loc[a[1]] = a
            elif p == "holding":
                held = a[1]
        return cls(held, loc)

    def after(self, add: Iterable[Atom], removed: Iterable[Atom], *, in_place: bool = False) -> "_Where":
        """The index after a step (a new object unless ``in_place``)."""
        held, loc = self.held, (self.loc if in_place else self.loc.copy())
        for a in removed:
            p = a[0]
            if p == "holding":
                held = None
            elif (p == "ontop" or p == "inside") and loc.get(a[1]) == a:
                del loc[a[1]]
        for a in add:
            p = a[0]
            if p == "holding":
                held = a[1]
            elif p == "ontop" or p == "inside":
                loc[a[1]] = a
        if in_place:
            self.held = held
            return self
        return _Where(held, loc)


class _Layered:
    """The where-index of a plan on a large scene: the plan's changes over the initial index
    (shared, never written), so a plan does not copy an entry per object.  ``None`` above marks
    an entry removed.  The mapping methods the plan loop and :class:`_Where` use."""

    __slots__ = ("base", "top")

    def __init__(self, base: Mapping[str, Atom], top: dict[str, Atom | None] | None = None) -> None:
        self.base = base
        self.top: dict[str, Atom | None] = {} if top is None else top

    def get(self, key: str, default: Any = None) -> Any:
        top = self.top
        if key in top:
            v = top[key]
            return default if v is None else v
        return self.base.get(key, default)

    def __contains__(self, key: object) -> bool:
        return self.get(key, _MISSING) is not _MISSING  # type: ignore[arg-type]

    def __getitem__(self, key: str) -> Atom:
        v = self.get(key, _MISSING)
        if v is _MISSING:
            raise KeyError(key)
        return v

    def __setitem__(self, key: str, value: Atom) -> None:
        self.top[key] = value

    def __delitem__(self, key: str) -> None:
        self[key]  # KeyError when absent, as a dict's
        self.top[key] = None

    def pop(self, key: str, default: Any = None) -> Any:
        v = self.get(key, _MISSING)
        if v is _MISSING:
            return default
        self.top[key] = None
        return v

    def copy(self) -> "_Layered":
        return _Layered(self.base, dict(self.top))


class _LayeredState:
    """The state of a plan on a large scene: the start state (shared, never written) and the atoms
    the plan toggled, those added that were not in it and those deleted that were, so a plan does
    not copy 600k atoms to change a dozen.  The set operations the plan loop uses; the final state
    is ``start ^ toggled`` (:meth:`frozen`), made only when a caller reads it."""

    __slots__ = ("start", "toggled")

    def __init__(self, start: frozenset[Atom]) -> None:
        self.start = start
        self.toggled: set[Atom] = set()

    def __contains__(self, atom: object) -> bool:
        return (atom in self.toggled) is not (atom in self.start)

    def __ge__(self, other: Iterable[Atom]) -> bool:  # other <= self
        return all(a in self for a in other)

    def __rsub__(self, other: Iterable[Atom]) -> frozenset[Atom]:  # other - self
        return frozenset(a for a in other if a not in self)

    def __rand__(self, other: Iterable[Atom]) -> frozenset[Atom]:  # other & self
        return frozenset(a for a in other if a in self)

    def isdisjoint(self, other: Iterable[Atom]) -> bool:
        return not any(a in self for a in other)

    def _toggle(self, atom: Atom) -> None:
        t = self.toggled
        if atom in t:
            t.remove(atom)
        else:
            t.add(atom)

    def difference_update(self, atoms: Iterable[Atom]) -> None:
        for a in atoms:
            if a in self:
                self._toggle(a)

    def update(self, atoms: Iterable[Atom]) -> None:
        for a in atoms:
            if a not in self:
                self._toggle(a)

    def frozen(self) -> frozenset[Atom]:
        s = set(self.start)  # (start ^ toggled would walk all of start into a copy of toggled)
        s ^= self.toggled
        return frozenset(s)

    def __iter__(self) -> Iterator[Atom]:
        return iter(self.frozen())

    def __len__(self) -> int:
        return len(self.start) + sum(-1 if a in self.start else 1 for a in self.toggled)


#: a plan from a state of more atoms than this works on a :class:`_LayeredState` over it instead
#: of a copy (about 8k nodes; below, a set copy costs less than the layer's Python-level checks)
LAYER_ATOMS = 50_000

#: a plan on a where-index of more objects than this layers its changes over it (:class:`_Layered`)
#: instead of copying it: a dict copy of 100k entries costs more than the plan's steps
LAYER_AT = 20_000

_PICK, _PLACE, _FIXED = 0, 1, 2
_MISSING: Any = object()


class _Fast:
    """A command the plan loop has read before: how to ground it, and its groundings so far
    (keyed by what the grounding depends on: see :meth:`Verifier._record`)."""

    __slots__ = ("kind", "x", "name", "held", "command", "by", "fixed")

    def __init__(self, kind: int, x: str, name: str, held: str | None, command: str) -> None:
        self.kind, self.x, self.name, self.held, self.command = kind, x, name, held, command
        self.by: dict[Any, _Applied] = {}
        self.fixed: Any = None  # a Grounded (gsr_sym.verify)


#: predicates whose atoms the scene graph, the ΔSG or the gripper show
_VISIBLE = frozenset((*SG_RELATIONS, *PREDICATE_STATES, *PREDICATE_RELATIONS, "holding", "handempty", "beside"))


class _Seen:
    """Every atom that held so far in a plan: the start state and what the steps added (a set of
    the additions only, so a plan on a 100k-atom state does not copy it)."""

    __slots__ = ("start", "new")

    def __init__(self, start: frozenset[Atom]) -> None:
        self.start = start
        self.new: set[Atom] = set()

    def __contains__(self, atom: object) -> bool:
        return atom in self.new or atom in self.start


class _Applied:
    """A ground action applied in full: its sets, ΔSG, the change to the goal count and to
    the where-index, precomputed for the plan loop.  The ΔSG's holding change assumes the
    gripper held ``held_before``, which is why the held object is part of a record's key."""

    __slots__ = ("ok", "pre", "add", "fresh", "delete", "text", "delta", "moved", "net_sat", "loc_set", "loc_del",
                 "held_after")

    def __init__(self, g: Any, held_before: str | None, v: Any) -> None:
        self.pre, self.add, self.delete, self.text = g.pre, g.add, g.delete, g.text
        #: the adds that must be new for the record to describe the step: those the scene graph,
        #: the gripper or the goal count can see (re-adding a true ``clear`` changes nothing of
        #: them: a pick from a table that stays clear keeps the fast path)
        sign = v._goal_sign
        self.fresh = frozenset(a for a in g.add if a[0] in _VISIBLE or a in sign)
        self.ok = g.type_error is None and not g.placeholders and bool(g.add or g.delete)
        held_after = held_before
        for a in g.delete:
            if a[0] == "holding":
                held_after = None
        for a in g.add:
            if a[0] == "holding":
                held_after = a[1]
        self.held_after = held_after
        new_loc = {a[1]: a for a in g.add if a[0] in ("ontop", "inside")}
        self.loc_set = tuple(new_loc.items())
        self.loc_del = tuple(a[1] for a in g.delete if a[0] in ("ontop", "inside") and a[1] not in new_loc)
        #: the objects whose ontop/inside atom the action changes
        #: (only those with beside edges in the scene matter for ΔSG: an edge changes through its ends)
        self.moved = tuple(o for o in {a[1]: None for a in (*g.add, *g.delete) if a[0] in ("ontop", "inside")}
                           if o in v._beside)
        self.net_sat = sum(sign.get(a, 0) for a in g.add) - sum(sign.get(a, 0) for a in g.delete)
        if self.ok:
            added_edges, removed_edges, states = v._edges_and_states(g.add, g.delete)
            self.delta = Delta(added_edges, removed_edges, states, v._holding_change(held_before, held_after))
        else:
            self.delta = EMPTY


__all__: list[str] = []
