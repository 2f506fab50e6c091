"""A BDDL task onto a domain (household by default, or gsr): a scene graph, a goal in PDDL and the instruction, with a report.

Scene-graph words ↔ BDDL: ``On a b`` / ``ontop a b`` → edge ``a ontop b`` (or ``a inside b`` when b is a
lidless container that is no support: LIBERO's "cream cheese on the bowl"); ``In`` / ``inside`` →
``inside`` (``ontop`` when the target is a support only); ``Open``/``Close``/``open`` → states
``open``/``closed`` (goal ``(opened x)``/``(closed x)``); ``Turnon``/``Turnoff``/``toggled_on`` →
``on``/``off`` (goal ``(turned-on x)``). A region is resolved through the mapping table's site roles
(:mod:`gsr_sym.bddl.mapping`): on the household domain a region the goal names becomes a ``region``
node (anchored to an object when its name says so), a caddy's compartment a ``compartment`` node, and
``nextto``/``under`` the goal relations ``beside``/``under``. What the domain cannot say is dropped and
listed, never guessed.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from itertools import combinations, permutations
from typing import Any

from gsr_sym.bddl.mapping import _SYNSET, BddlMap, Entry, load_map
from gsr_sym.bddl.reader import BddlTask, Declared, Region
from gsr_sym.bddl.sexpr import BddlError, Expr, Sym
from gsr_sym.resources import DomainBundle, resolve_domain
from gsr_sym.errors import a_noun
from gsr_sym.scene_graph import ID_PATTERN, MAX_ID, SceneGraph

#: Ground formulas a quantified goal may expand to (forn and forpairs grow combinatorially).
MAX_EXPANSION = 100_000
_DIGITS = re.compile(r"[0-9]{1,6}")
_ORDER = {"top_region": 0, "middle_region": 1, "bottom_region": 2}
_ON = {"on", "ontop", "onfloor", "ontop_of"}
_IN = {"in", "inside"}
_STATE = {"cooked": ("cooked", "cooked"), "hot": ("hot", "hot"), "frozen": ("frozen", "frozen"),
          "folded": ("folded", "folded"), "unfolded": ("unfolded", "unfolded"), "open": ("open", "opened"), "close": ("closed", "closed"), "closed": ("closed", "closed"),
          "turnon": ("on", "turned-on"), "toggled_on": ("on", "turned-on"), "turnoff": ("off", "turned-off")}
#: BEHAVIOR's substance relations -> the scene graph's (household; BEHAVIOR's contains is ``holds``)
_SUBSTANCE = {"covered": "covered", "filled": "filled", "contains": "holds", "saturated": "saturated",
              "insource": "insource"}
#: the goal predicate of each (``holds`` is the PDDL ``contains``)
#: BEHAVIOR's fixing relations (household): the thing hangs on, is draped over or overlaid on the other
_FIXING = ("attached", "draped", "overlaid")
_SUBSTANCE_GOAL = {"covered": "covered", "filled": "filled", "contains": "contains", "saturated": "saturated"}
_UNSUPPORTED = {"nextto": "the gsr domain has no next-to relation", "under": "the gsr domain has no under relation",
                "touching": "the domain has no touching relation",
                "inroom": "rooms are not part of the scene graph"}


@dataclass(frozen=True, slots=True)
class Mapped:
    """A BDDL object or fixture and the taxonomy category it became (``how``: mapping table, same name, last words, a word)."""

    name: str
    bddl_category: str
    category: str
    how: str
    id: str  # the scene-graph id ("apple.n.01_1" -> "apple_n_01_1")


@dataclass(frozen=True, slots=True)
class Dropped:
    """Something of the BDDL file the scene graph or goal does not keep, with the reason and where it was."""

    what: str
    why: str
    where: str
    goal: bool = False  # a literal of the goal (the import weakens the goal)


@dataclass(frozen=True, eq=False)
class Imported:
    """The import of one task.  ``weakened`` is true when part of the goal was dropped or made coarser."""

    task: BddlTask
    scene: dict[str, Any]
    goal: str
    instruction: str
    mapped: tuple[Mapped, ...]
    dropped: tuple[Dropped, ...]
    weakened: bool
    domain: str = "gsr"
    graph: SceneGraph | None = None  # the scene as a checked graph
    trivial: tuple[Dropped, ...] = ()  # goal literals that hold whatever happens (a negated state x lacks)

    @property
    def made(self) -> tuple[tuple[str, str, str], ...]:
        """Nodes made from sites and relations rather than declared: (id, category, what it is)."""
        declared = {m.id for m in self.mapped}
        out = []
        for n in self.scene["nodes"]:
            if n["id"] in declared:
                continue
            attrs = n.get("attributes", {})
            what = attrs.get("bddl", "")
            where = f"{str(attrs.get('side', '')).replace('_', ' ')} {attrs.get('anchor')}"
            if "anchor" in attrs and where != what:
                what += f"; {where}"
            out.append((n["id"], n["category"], what))
        return tuple(out)

    def plan_dict(self, scene: str | dict, plan: list[str] | None = None) -> dict[str, Any]:
        """A plan file (``plan.json``) for this task; ``scene`` is a path relative to it or the scene itself."""
        return {"name": self.task.name.lower(), "description": f"imported from {self.task.source} "
                f"({self.task.dialect} BDDL){'; goal weakened by the import, see the import report' if self.weakened else ''}",
                "domain": self.domain, "scene": scene,
                "goal": {"instruction": self.instruction or None, "pddl": self.goal} if self.instruction else self.goal,
                "plan": list(plan or [])}

    def report_dict(self) -> dict[str, Any]:
        return {"source": self.task.source, "dialect": self.task.dialect, "instruction": self.instruction,
                "goal": self.goal, "weakened": self.weakened,
                "mapped": [{"name": m.name, "id": m.id, "bddl": m.bddl_category, "category": m.category, "how": m.how}
                           for m in self.mapped],
                "made": [{"id": i, "category": c, "what": w} for i, c, w in self.made],
                "dropped": [{"what": d.what, "why": d.why, "where": d.where, "goal": d.goal} for d in self.dropped],
                "trivial": [{"what": d.what, "why": d.why, "where": d.where} for d in self.trivial]}


class WeakenedGoal(BddlError):
    """The import would drop or weaken goal literals (``lost``: each with why and where).

    ``empty``: nothing of the goal would be left (refused even with ``allow_weakened``)."""

    def __init__(self, source: str, lost: list[Dropped], domain: str, *, empty: bool = False) -> None:
        self.lost = tuple(lost)
        self.empty = empty
        heads = sorted({_head_of(d.what) for d in lost if "is not a relation or state" in d.why})
        shown_ = [f"{d.what} ({d.where}): {d.why}" for d in lost[:8]]
        more = f"; … and {len(lost) - 8} more" if len(lost) > 8 else ""
        if empty:
            lead = (f"the goal keeps nothing the {domain} domain can say"
                    + (f" (unknown predicates: {', '.join(heads)})" if heads else "")
                    + "; refused, since nothing would be left to verify: ")
        else:
            lead = (f"the import would weaken the goal ({len(lost)} literal{'s' if len(lost) != 1 else ''}"
                    + (f"; unknown predicates: {', '.join(heads)}" if heads else "")
                    + "; pass --allow-weakened to import it anyway): ")
        super().__init__(lead + "; ".join(shown_) + more, where=source)


def _head_of(text: str) -> str:
    t = text.lstrip("(").split()
    while t and t[0].lower() == "(not":
        t = t[1:]
    return (t[0] if t else text).strip("()").lower()


@dataclass
class _Ref:
    node: str         # node id
    role: str         # object | self | area | drawer | surface
    region: Region | None = None


@dataclass
class _Build:
    task: BddlTask
    table: BddlMap
    nodes: dict[str, dict] = field(default_factory=dict)
    cats: dict[str, str] = field(default_factory=dict)        # node id -> category
    refs: dict[str, _Ref] = field(default_factory=dict)       # BDDL name -> reference
    fixtures: set[str] = field(default_factory=set)
    edges: dict[str, tuple[str, str]] = field(default_factory=dict)  # source -> (relation, target)
    mapped: list[Mapped] = field(default_factory=list)
    dropped: list[Dropped] = field(default_factory=list)
    weakened: bool = False
    by_category: dict[str, list[str]] = field(default_factory=dict)  # BDDL category -> names with a node
    budget: int = MAX_EXPANSION
    entries: dict[str, Entry] = field(default_factory=dict)  # node id -> its table entry
    declared: set[str] = field(default_factory=set)  # every name the file declares
    _seen: set[Dropped] = field(default_factory=set)
    merged: dict[str, list[str]] = field(default_factory=dict)  # node id -> its regions a wildcard made "self"
    goal_names: set[str] = field(default_factory=set)  # every name the goal mentions (regions get nodes)
    in_goal: bool = False  # reading the goal: a drop weakens it
    resolved: dict[Any, Any] = field(default_factory=dict)  # a BDDL category's mapping (and colour), once
    moved: set[str] = field(default_factory=set)  # BDDL categories the goal places somewhere
    impossible: dict[str, str] = field(default_factory=dict)  # goal atoms of a state the thing lacks -> why
    trivial: list[Dropped] = field(default_factory=list)  # goal literals that hold whatever happens
    substance_edges: list[tuple[str, str, str]] = field(default_factory=list)  # (thing, relation, substance)

    def drop(self, what: str, why: str, node: Expr | Sym | None = None) -> None:
        d = Dropped(what, why, self.task.where(node) if node is not None else self.task.source, self.in_goal)
        if d not in self._seen:  # a quantified goal meets the same literal once per binding
            self._seen.add(d)
            self.dropped.append(d)


def import_task(task: BddlTask, domain: DomainBundle | str = "household", *,
                allow_weakened: bool = False) -> Imported:
    """Map a parsed BDDL task onto ``domain`` (its taxonomy and the mapping table beside it).

    A goal the domain cannot say as written is refused (:class:`WeakenedGoal`, naming each literal and
    why) unless ``allow_weakened``; then ``Imported.weakened`` is true.  A goal of which nothing is left
    is refused even so: nothing would remain to verify.

    Raises:
        BddlError: a name the file never declares, an id the scene graph cannot take, a goal whose
            quantifiers would expand past ``MAX_EXPANSION``, naming file, line and column; a weakened
            goal (:class:`WeakenedGoal`).
    """
    bundle = resolve_domain(domain) if isinstance(domain, str) else domain
    b = _Build(task, load_map(bundle))
    b.declared = {d.name for d in task.objects}
    b.goal_names = _names_in(task.goal) if task.goal is not None else set()
    b.moved = _moved(task)
    for d in task.objects:
        _declare(b, d)
    for r in task.regions:
        _site(b, r)
    relative = "anchored" in bundle.domain.predicates
    later = []
    for lit in task.init:
        if relative and (lit.head or "") in ("under", "nextto", "attached") and \
                not ((lit.head or "") == "attached" and "attached" in bundle.domain.predicates):
            later.append(lit)  # after every On/In: they place only what nothing else places
        else:
            _init(b, lit)
    _rooms(b, movable=False)  # fixed furniture on its room's floor first: "next to it" is on that floor
    for lit in later:
        _init_relative(b, lit)
    _rooms(b, movable=True)   # then what nothing else places
    goal = "(and)"
    if task.goal is not None:
        b.in_goal = True
        g = _goal(b, task.goal, {}, 0)
        b.in_goal = False
        goal = _text(g) if g is not None else "(and)"
        lost = [d for d in b.dropped if d.goal]
        if g is None and lost:
            raise WeakenedGoal(task.source, lost, _dname(b), empty=True)
        if b.weakened and not allow_weakened:
            raise WeakenedGoal(task.source, lost, _dname(b))
    if "covered" in bundle.domain.predicates:
        _tools(b)
    scene = {"nodes": list(b.nodes.values()),
             "edges": [[s, rel, t] for s, (rel, t) in b.edges.items()] + [list(e) for e in b.substance_edges],
             "robot": {"holding": None}}
    for n in scene["nodes"]:
        if not n.get("parts"):
            n.pop("parts", None)
        if not n.get("states"):
            n.pop("states", None)
    from gsr_sym.errors import SceneGraphError
    from gsr_sym.scene_graph import from_dict

    try:
        graph = from_dict(scene, source="scene")
    except SceneGraphError as exc:  # e.g. (On a b) and (On b a) in :init: a cycle
        raise BddlError(f"the initial state is not a consistent scene graph: {exc}", where=task.source) from None
    return Imported(task, scene, goal, task.language, tuple(b.mapped), tuple(b.dropped), b.weakened,
                    bundle.path.stem, graph, tuple(b.trivial))


# -- objects, fixtures and sites ----------------------------------------------------------------


def _node_id(b: _Build, name: str, node: Any) -> str:
    nid = name.replace(".", "_")
    if nid.endswith("_*"):  # BEHAVIOR's wildcard instance: every other instance of the category in the scene
        nid = nid[:-2] + "_others"
    if len(nid) > MAX_ID or not ID_PATTERN.fullmatch(nid):
        raise BddlError(f"'{name}' cannot be a scene-graph id (letters, digits, '_', '-', starting with a letter)",
                        where=f"{b.task.source}:{node.line}:{node.col}")
    if nid in b.nodes:
        raise BddlError(f"'{name}' is the scene-graph id '{nid}' of another name", where=f"{b.task.source}:"
                        f"{node.line}:{node.col}")
    return nid


def _declare(b: _Build, d: Declared) -> None:
    agent = ("agent", d.category)
    if agent not in b.resolved:
        b.resolved[agent] = _SYNSET.sub("", d.category).lower() == "agent"
    if b.resolved[agent]:
        b.dropped.append(Dropped(d.name, "the robot is not a node of the scene graph",
                                 f"{b.task.source}:{d.line}:{d.col}"))
        return
    # quantifiers range over every declared object of the category, dropped ones too: a literal on a
    # dropped object is itself dropped, so (exists …) over it imposes nothing instead of being false
    b.by_category.setdefault(d.category.lower(), []).append(d.name)
    if d.category not in b.resolved:
        b.resolved[d.category] = b.table.resolve(d.category, moved=d.category.lower() in b.moved)
    found = b.resolved[d.category]
    if found is None:
        b.dropped.append(Dropped(d.name, f"no category of the taxonomy fits '{d.category}'; add it to "
                                 f"{b.table.name}", f"{b.task.source}:{d.line}:{d.col}"))
        return
    entry, how = found
    nid = _node_id(b, d.name, d)
    node: dict[str, Any] = {"id": nid, "category": entry.category, "attributes": {"bddl": d.category},
                            "states": [], "parts": []}
    if d.name.endswith("_*"):
        node["attributes"]["wildcard"] = d.name  # BEHAVIOR: the category's other instances in the scene
    key = ("color", d.category)
    if key not in b.resolved:
        words = [w for w in d.category.lower().replace(".", "_").split("_")
                 if w in b.table.bundle.taxonomy.colors and w != entry.category]
        every = list(dict.fromkeys(([entry.color] if entry.color else []) + words))
        b.resolved[key] = every
    every = b.resolved[key]
    if every:
        node["attributes"]["color"] = every[0]
        if len(every) > 1:  # white_yellow_mug: white and yellow (the compiler says has-color of each)
            node["attributes"]["colors"] = " ".join(every)
    b.nodes[nid] = node
    b.cats[nid] = entry.category
    b.refs[d.name] = _Ref(nid, "object")
    if d.fixture:
        b.fixtures.add(nid)
    b.mapped.append(Mapped(d.name, d.category, entry.category, how, nid))
    b.entries[nid] = entry


def _site(b: _Build, r: Region) -> None:
    where = f"{b.task.source}:{r.line}:{r.col}"
    target = b.refs.get(r.target)
    if target is None:
        b.dropped.append(Dropped(r.full_name, f"its target '{r.target}' is not a node", where))
        return
    if target.role != "object" or target.node not in b.entries:
        raise BddlError(f"region '{r.name}': its target '{r.target}' is {a_noun(target.role)} made from another region, "
                        "not an object or fixture of the file", where=where)
    entry = b.entries[target.node]
    role = entry.site(r.name)
    if role is None:
        furniture = b.table.category(entry.category).kind == "furniture"
        role = ("region" if "region" in b.table.bundle.taxonomy.categories else "area") if furniture else "self"
    if role == "region" and r.full_name not in b.goal_names:
        role = "area"  # only a region the goal names needs a node; the others are where things start
    if r.full_name in b.refs:
        raise BddlError(f"region '{r.full_name}' is also the name of an object", where=where)
    if role == "drawer":
        nid = _node_id(b, r.full_name, r)
        b.nodes[nid] = {"id": nid, "category": "drawer", "attributes": {"bddl": f"{r.name} of {r.target}"},
                        "states": [], "parts": []}
        b.cats[nid] = "drawer"
        parts = b.nodes[target.node]["parts"]
        parts.append(nid)
        parts.sort(key=lambda p: _ORDER.get(p[len(target.node) + 1:], 9))
        b.refs[r.full_name] = _Ref(nid, "drawer", r)
    elif role in ("region", "compartment"):
        nid = _node_id(b, r.full_name, r)
        attrs: dict[str, Any] = {"bddl": f"{r.name} of {r.target}"}
        if role == "region":
            attrs.update(_anchor(b, r))
        b.nodes[nid] = {"id": nid, "category": role, "attributes": attrs, "states": [], "parts": []}
        if r.ranges:
            _pose(b, nid, r)
        b.cats[nid] = role
        b.nodes[target.node]["parts"].append(nid)
        b.refs[r.full_name] = _Ref(nid, role, r)
    elif role.startswith("surface:"):
        nid = _node_id(b, r.full_name, r)
        cat = role.split(":", 1)[1]
        b.nodes[nid] = {"id": nid, "category": cat, "attributes": {"bddl": f"{r.name} of {r.target}"},
                        "states": [], "parts": []}
        b.cats[nid] = cat
        b.nodes[target.node]["parts"].append(nid)  # a shelf layer is a part of its shelf
        b.refs[r.full_name] = _Ref(nid, "surface", r)
    else:
        b.refs[r.full_name] = _Ref(target.node, role, r)
        if role == "self" and entry.site(r.name) is not None and (r.name, role) not in entry.sites:
            b.merged.setdefault(target.node, []).append(r.name)


def _ref(b: _Build, s: Expr | Sym) -> _Ref | None:
    if not isinstance(s, Sym):
        raise BddlError(f"expected a name, got '{b.task.echo(s)}'", where=b.task.where(s))
    ref = b.refs.get(s.text)
    if ref is None:
        known = {d.name for d in b.task.objects} | {r.full_name for r in b.task.regions}
        if s.text in known:
            return None  # declared but dropped (reported at its declaration)
        from gsr_sym._suggest import did_you_mean

        raise BddlError(f"'{s.text}' is neither an object, a fixture nor a region of this file"
                        f"{did_you_mean(s.text, known)}", where=b.task.where(s))
    return ref


def _relation(b: _Build, pred: str, a: _Ref, t: _Ref) -> tuple[str, str, bool]:
    """(relation, target node, weakened) for ``pred a t``."""
    cat = b.table.category(b.cats[t.node])
    if t.role == "area":
        return "ontop", t.node, True
    if t.role == "drawer":
        return "inside", t.node, False
    if t.role in ("surface", "region"):
        return "ontop", t.node, False
    if t.role == "compartment":
        return "inside", t.node, False
    if pred in _ON:
        return ("inside" if cat.container and not cat.support else "ontop"), t.node, False
    return ("ontop" if cat.support and not cat.container else "inside"), t.node, False


# -- init ---------------------------------------------------------------------------------------


def _init(b: _Build, lit: Expr) -> None:
    head = lit.head or ""
    args = lit.items[1:]
    substances = "covered" in b.table.bundle.domain.predicates
    if substances and head == "not" and len(args) == 1 and isinstance(args[0], Expr) and \
            args[0].head in (*_SUBSTANCE, "cooked", "hot", "frozen"):
        return  # (not (covered x dust)), (not (cooked x)): what the scene graph says when it has no such edge or state
    if head == "not" and len(args) == 1 and isinstance(args[0], Expr) and args[0].head in _FIXING and \
            "attached" in b.table.bundle.domain.predicates:
        return  # (not (attached x y)): the scene graph has no such edge
    if head == "future" and len(args) == 1 and "real" in b.table.bundle.domain.predicates:
        x = _ref(b, args[0])
        if x is not None and b.cats[x.node] == "substance":
            b.nodes[x.node]["states"].append("future")  # BEHAVIOR: a transition makes it (cooking, here)
        else:
            b.drop(b.task.echo(lit), "only a substance is made by a transition in the "
                   f"{_dname(b)} domain", lit)
        return
    if head in _FIXING and len(args) == 2 and "attached" in b.table.bundle.domain.predicates:
        pair = _fixing_pair(b, lit, args)
        if pair is not None and (pair[0], head, pair[1]) not in b.substance_edges:
            b.substance_edges.append((pair[0], head, pair[1]))
        return
    if substances and head in _SUBSTANCE and len(args) == 2:
        pair = _substance_pair(b, lit, args)
        if pair is not None:
            # a full container also holds some (BEHAVIOR: filled implies contains)
            for rel in (_SUBSTANCE[head], "holds") if head == "filled" else (_SUBSTANCE[head],):
                edge = (pair[0], rel, pair[1])
                if edge not in b.substance_edges:
                    b.substance_edges.append(edge)
        return
    if head == "not" and len(args) == 1 and isinstance(args[0], Expr) and args[0].head not in _STATE:
        inner = args[0].head or ""
        b.drop(b.task.echo(lit), _UNSUPPORTED.get(inner, f"'{inner}' is not a relation or state the {_dname(b)} domain has"),
               lit)
        return
    if head == "not" and len(args) == 1 and isinstance(args[0], Expr) and args[0].head in _STATE:
        inner = args[0]
        neg = {"open": "close", "close": "open", "closed": "open", "turnon": "turnoff", "toggled_on": "turnoff",
               "turnoff": "turnon", "folded": "unfolded", "unfolded": "folded"}[inner.head]  # type: ignore[index]
        lit, head, args = inner, neg, inner.items[1:]
    if head in _ON | _IN and len(args) == 2:
        a, t = _ref(b, args[0]), _ref(b, args[1])
        if a is None or t is None:
            b.drop(b.task.echo(lit), "it names something that was dropped", lit)
            return
        if a.role != "object":
            b.drop(b.task.echo(lit), "only objects are placed", lit)
            return
        if a.node in b.fixtures and not b.table.category(b.cats[a.node]).movable:
            if t.region is not None and t.region.ranges:
                _pose(b, a.node, t.region)
            return  # fixed furniture never moves: its placement is kept as a pose, not an edge
        # a graspable fixture (LIBERO's desk caddy) stands on its support like any object
        rel, tgt, _ = _relation(b, head, a, t)
        if t.region is not None and t.region.ranges:
            _pose(b, a.node, t.region)
        if a.node in b.edges:
            b.drop(b.task.echo(lit), f"{a.node} is already {' '.join(b.edges[a.node])}", lit)
            return
        b.edges[a.node] = (rel, tgt)
        return
    if head in _STATE and len(args) == 1:
        x = _ref(b, args[0])
        if x is None:
            b.drop(b.task.echo(lit), "it names something that was dropped", lit)
            return
        state = _STATE[head][0]
        cat = b.table.category(b.cats[x.node])
        ok = _has_state(b, cat, state)
        if not ok:
            b.drop(b.task.echo(lit), f"{x.node} is {a_noun(cat.name)}, which has no '{state}' state in the {_dname(b)} domain", lit)
            return
        states = b.nodes[x.node]["states"]
        pair = {"open": "closed", "closed": "open", "on": "off", "off": "on", "folded": "unfolded",
                "unfolded": "folded", "cooked": "raw", "hot": "unheated", "frozen": "thawed"}[state]
        if pair in states:
            states.remove(pair)
        if state not in states:
            states.append(state)
        return
    why = _UNSUPPORTED.get(head, f"'{head}' is not a relation or state the {_dname(b)} domain has")
    b.drop(b.task.echo(lit), why, lit)


_SIDES = {"left": "left_of", "right": "right_of", "front": "in_front_of", "back": "behind", "behind": "behind",
          "under": "under", "below": "under", "next": "next_to", "side": "next_to"}


def _anchor(b: _Build, r: Region) -> dict[str, str]:
    """``{"side": "left_of", "anchor": "plate_1"}`` for a region named after one object and a side
    (``plate_left_region``: left of the one plate); nothing when no single object fits the name, or
    when that object starts in the region itself (LIBERO's ``plate_left_region`` of the left plate)."""
    words = r.name.removesuffix("_region").split("_")
    if len(words) < 2 or words[-1] not in _SIDES:
        return {}
    prefix = "_".join(words[:-1])
    found = sorted({n for cat, names in b.by_category.items() if cat == prefix or cat.endswith("_" + prefix)
                    for n in names if n in b.refs})
    if len(found) != 1:
        return {}
    for lit in b.task.init:
        if len(lit.items) == 3 and all(isinstance(x, Sym) for x in lit.items[1:]) \
                and lit.items[1].text == found[0] and lit.items[2].text == r.full_name:  # type: ignore[union-attr]
            return {}
    return {"side": _SIDES[words[-1]], "anchor": b.refs[found[0]].node}


def _rooms(b: _Build, *, movable: bool) -> None:
    """BEHAVIOR's things with a room and no place stand on the ground of their room: ``(inroom x
    kitchen)`` with one floor in the kitchen puts x on it (for fixed furniture an edge no action
    changes, so "next to x" is "on that floor").  The ground is a ``floor``, or else a fixed synset
    under ``location.n.01`` (a lawn, a driveway)."""
    rooms: dict[str, list[str]] = {}
    fixed = {x for x, rel, _ in b.substance_edges if rel in _FIXING}  # hung, draped, overlaid: held there
    for lit in b.task.init:
        if lit.head == "inroom" and len(lit.items) == 3 and all(isinstance(x, Sym) for x in lit.items[1:]):
            ref = b.refs.get(lit.items[1].text)  # type: ignore[union-attr]
            if ref is not None and ref.role == "object":
                rooms.setdefault(lit.items[2].text.lower(), []).append(ref.node)  # type: ignore[union-attr]
    for nodes in rooms.values():
        floors = [n for n in nodes if b.cats[n] == "floor"] or [n for n in nodes if _ground(b, n)]
        if len(floors) != 1:
            continue
        for n in nodes:
            cat = b.table.category(b.cats[n])
            if n == floors[0] or n in b.edges or cat.movable != movable or cat.name in ("floor", "region", "substance") \
                    or n in fixed:
                continue
            if movable or cat.kind == "furniture":
                b.edges[n] = ("ontop", floors[0])


def _ground(b: _Build, node: str) -> bool:
    from gsr_sym.bddl.knowledge import knowledge

    bddl = str(b.nodes[node]["attributes"].get("bddl", ""))
    kb = knowledge() if ".n." in bddl else None
    syn = kb.get(bddl) if kb is not None else None
    return syn is not None and syn.fixed and "location.n.01" in syn.hypernyms


def _moved(task: BddlTask) -> set[str]:
    """The BDDL categories (lower case) of what the goal places: the first argument of its
    ontop/inside/nextto/under literals, an instance or a quantified variable."""
    if task.goal is None:
        return set()
    cat_of = {d.name: d.category.lower() for d in task.objects}
    out: set[str] = set()
    stack: list[tuple[Expr, dict[str, str]]] = [(task.goal, {})]
    while stack:
        e, env = stack.pop()
        head = e.head or ""
        if head in ("forall", "exists", "forn", "forpairs"):
            env = dict(env)
            for spec in e.items[1:]:
                if isinstance(spec, Expr) and len(spec.items) >= 3 and isinstance(spec.items[-1], Sym) \
                        and isinstance(spec.items[-2], Sym) and spec.items[-2].text == "-":
                    for v in spec.items[:-2]:
                        if isinstance(v, Sym):
                            env[v.text] = spec.items[-1].text.lower()
        elif head in _ON | _IN | {"nextto", "under"} and len(e.items) == 3 and isinstance(e.items[1], Sym):
            a = e.items[1].text
            cat = env.get(a) or cat_of.get(a[1:] if a.startswith("?") else a)
            if cat:
                out.add(cat)
        stack.extend((x, env) for x in e.items if isinstance(x, Expr))
    return out


def _names_in(e: Expr | Sym) -> set[str]:
    if isinstance(e, Sym):
        return {e.text}
    out: set[str] = set()
    for x in e.items:
        out |= _names_in(x)
    return out


def _init_relative(b: _Build, lit: Expr) -> None:
    """``under a b`` / ``nextto a b`` in the initial state (household): an object nothing else places
    stands on the region under b, or next to b (on b's support, or a region beside a fixed b)."""
    args = lit.items[1:]
    a = _ref(b, args[0]) if len(args) == 2 else None
    t = _ref(b, args[1]) if len(args) == 2 else None
    if a is None or t is None or a.role != "object" or a.node in b.fixtures:
        b.drop(b.task.echo(lit), "it names something that was dropped or is not an object", lit)
        return
    if a.node in b.edges:
        return  # placed already (BEHAVIOR also says where it stands): the relation adds nothing to say
    if lit.head == "attached":  # a berry on its bush: it stands on what it hangs from, when that bears it
        if not b.table.category(b.cats[t.node]).support:
            b.drop(b.task.echo(lit), f"{t.node} is no support, and the domain has no attached relation", lit)
            return
        b.edges[a.node] = ("ontop", t.node)
        return
    if lit.head == "nextto" and t.node in b.edges and b.edges[t.node][0] == "ontop":
        b.edges[a.node] = ("ontop", b.edges[t.node][1])
        return
    b.edges[a.node] = ("ontop", _relative_region(b, t.node, "under" if lit.head == "under" else "next_to", lit))


def _relative_region(b: _Build, node: str, side: str, where: Expr) -> str:
    """The region ``<node>_<side>_region`` (made on first use): a support beside or under ``node``."""
    rid = f"{node}_{side}_region"
    if rid not in b.nodes:
        if rid in b.refs or len(rid) > MAX_ID:
            raise BddlError(f"cannot name the region {side.replace('_', ' ')} {node}", where=b.task.where(where))
        b.nodes[rid] = {"id": rid, "category": "region", "states": [], "parts": [],
                        "attributes": {"bddl": f"{side.replace('_', ' ')} {node}", "side": side, "anchor": node}}
        b.cats[rid] = "region"
    return rid


def _pose(b: _Build, nid: str, r: Region) -> None:
    x0, y0, x1, y1 = r.ranges[0]
    b.nodes[nid]["pose"] = {"position": [round((x0 + x1) / 2, 6), round((y0 + y1) / 2, 6), 0.0]}


# -- goal ---------------------------------------------------------------------------------------
# A goal node is ("and"|"or", [children]), ("not", child) or an atom string; None is "dropped": it
# imposes nothing, so an and drops it, an or containing it holds always, and a not of it is dropped too.


def _goal(b: _Build, e: Expr | Sym, env: dict[str, str], depth: int) -> Any:
    b.budget -= 1
    if b.budget < 0:
        raise BddlError(f"the goal would expand to more than {MAX_EXPANSION} formulas", where=b.task.where(e))
    if not isinstance(e, Expr) or e.head is None:
        raise BddlError(f"expected a formula, got '{b.task.echo(e)}'", where=b.task.where(e))
    head, args = e.head, e.items[1:]
    if head in ("and", "or"):
        return _combine(head, [_goal(b, a, env, depth + 1) for a in args])
    if head == "not":
        if len(args) != 1:
            raise BddlError("(not …) takes one formula", where=b.task.where(e))
        inner = _goal(b, args[0], env, depth + 1)
        if isinstance(inner, str) and inner in b.impossible:
            # (not (open x)) of an x that never opens holds whatever happens (as verify says); an and
            # keeps nothing of it, and the goal asks no less than the file
            b.trivial.append(Dropped(b.task.echo(e), b.impossible[inner], b.task.where(e), True))
            return None
        return None if inner is None else ("not", inner)
    if head == "imply":
        if len(args) != 2:
            raise BddlError("(imply A B) takes two formulas", where=b.task.where(e))
        a, c = _goal(b, args[0], env, depth + 1), _goal(b, args[1], env, depth + 1)
        return None if a is None or c is None else ("or", [("not", a), c])
    if head in ("forall", "exists", "forn", "forpairs"):
        return _quantified(b, e, env, depth)
    names = []
    for a in args:
        if isinstance(a, Sym) and a.text.startswith("?"):
            if a.text not in env and a.text[1:] in b.declared:
                names.append(Sym(a.text[1:], a.line, a.col))  # BEHAVIOR writes instances as ?apple.n.01_1
                continue
            if a.text not in env:
                raise BddlError(f"variable {a.text} is not bound by a quantifier", where=b.task.where(a))
            names.append(Sym(env[a.text], a.line, a.col))
        else:
            names.append(a)
    if head in _ON | _IN and len(names) == 2:
        a, t = _ref(b, names[0]), _ref(b, names[1])
        if a is None or t is None:
            b.weakened = True
            b.drop(b.task.echo(e), "it names something that was dropped; the goal no longer asks for it", e)
            return None
        rel, tgt, weak = _relation(b, head, a, t)
        if t.role == "self" and t.region is not None and len(b.merged.get(t.node, ())) > 1:
            b.weakened = True
            b.drop(b.task.echo(e), f"'{t.region.name}' is one of {len(b.merged[t.node])} compartments of {t.node}; "
                   f"the {_dname(b)} domain has none, so the goal asks only for ({rel} {a.node} {tgt})", e)
        elif weak:
            b.weakened = True
            b.drop(b.task.echo(e), f"region '{t.region.full_name if t.region else tgt}': the {_dname(b)} domain has no "
                   f"regions, so the goal asks only for ({rel} {a.node} {tgt})", e)
        return f"({rel} {a.node} {tgt})"
    if head in _STATE and len(names) == 1:
        x = _ref(b, names[0])
        if x is None:
            b.weakened = True
            b.drop(b.task.echo(e), "it names something that was dropped", e)
            return None
        atom = f"({_STATE[head][1]} {x.node})"
        cat = b.table.category(b.cats[x.node])
        state = _STATE[head][0]
        if state in ("folded", "unfolded") and "folded" not in b.table.bundle.domain.predicates:
            b.weakened = True
            b.drop(b.task.echo(e), f"the {_dname(b)} domain has no folded state; the goal no longer asks for it", e)
            return None
        if not _has_state(b, cat, state):
            b.impossible[atom] = (f"{x.node} is {a_noun(cat.name)}, which is never {state} in the {_dname(b)} domain; "
                                  "the negation holds whatever happens")
        return atom
    if head == "real" and len(names) == 1 and "real" in b.table.bundle.domain.predicates:
        x = _ref(b, names[0])
        if x is None or b.cats[x.node] != "substance":
            b.weakened = True
            b.drop(b.task.echo(e), (f"{x.node} is {a_noun(b.cats[x.node])}: " if x is not None else "")
                   + f"only a substance (made by cooking what a container holds) is made real in the {_dname(b)} "
                   "domain; the goal no longer asks for it", e)
            return None
        return f"(real {x.node})"
    if head in _FIXING and len(names) == 2 and "attached" in b.table.bundle.domain.predicates:
        pair = _fixing_pair(b, e, names)
        if pair is None:
            b.weakened = True
            return None
        return f"({head} {pair[0]} {pair[1]})"
    if head in _SUBSTANCE_GOAL and len(names) == 2 and "covered" in b.table.bundle.domain.predicates:
        pair = _substance_pair(b, e, names)
        if pair is None:
            b.weakened = True
            return None
        return f"({_SUBSTANCE_GOAL[head]} {pair[0]} {pair[1]})"
    if head in ("nextto", "under") and len(names) == 2 and "anchored" in b.table.bundle.domain.predicates:
        a, t = _ref(b, names[0]), _ref(b, names[1])
        if a is None or t is None:
            b.weakened = True
            b.drop(b.task.echo(e), "it names something that was dropped; the goal no longer asks for it", e)
            return None
        # under: beneath without contact, a region under the target to put things on; next to a fixed
        # thing (a countertop, a sink): a region beside it (next to a movable thing, its own support does)
        side = "under" if head == "under" else "next_to"
        if side == "under" or not b.table.category(b.cats[t.node]).movable:
            _relative_region(b, t.node, side, e)
        return f"({'under' if side == 'under' else 'beside'} {a.node} {t.node})"
    b.weakened = True
    b.drop(b.task.echo(e), _UNSUPPORTED.get(head, f"'{head}' is not a relation or state the {_dname(b)} domain has")
           + "; the goal no longer asks for it", e)
    return None


def _substance_pair(b: _Build, lit: Expr, args: list) -> tuple[str, str] | None:
    """(thing node, substance node) of ``(covered x s)`` and its kin, or None (dropped, with why)."""
    x, sub = _ref(b, args[0]), _ref(b, args[1])
    if x is None or sub is None:
        b.drop(b.task.echo(lit), "it names something that was dropped", lit)
        return None
    if b.cats[sub.node] != "substance":
        b.drop(b.task.echo(lit), f"{sub.node} is {a_noun(b.cats[sub.node])}, not a substance", lit)
        return None
    if x.role != "object" or b.cats[x.node] == "substance":
        b.drop(b.task.echo(lit), f"{x.node} is not a thing a substance can be on or in", lit)
        return None
    if (lit.head or "") in ("filled", "contains") and not b.table.category(b.cats[x.node]).container:
        b.drop(b.task.echo(lit), f"{x.node} is {a_noun(b.cats[x.node])}, which holds nothing inside in the "
               f"{_dname(b)} domain", lit)
        return None
    return x.node, sub.node


def _fixing_pair(b: _Build, lit: Expr, args: list) -> tuple[str, str] | None:
    """(thing, what it is fixed to) of ``(attached x y)``, ``draped``, ``overlaid``; None (dropped, with
    why) when either was dropped or x cannot be moved."""
    x, y = _ref(b, args[0]), _ref(b, args[1])
    if x is None or y is None or x.role != "object":
        b.drop(b.task.echo(lit), "it names something that was dropped or is not an object", lit)
        return None
    if not b.table.category(b.cats[x.node]).movable:
        b.drop(b.task.echo(lit), f"{x.node} is {a_noun(b.cats[x.node])}, which is fixed: nothing moves it to "
               f"{y.node}", lit)
        return None
    return x.node, y.node


def _tools(b: _Build) -> None:
    """What each thing wipes off (BEHAVIOR's ``particleRemover``, read from the ``bddl`` package): node
    attributes ``removes`` (the scene's substances it always removes), ``removes_when`` (substance ->
    the substances it must be soaked with, any one) and ``absorbs`` (a remover can be soaked)."""
    from gsr_sym.bddl.knowledge import knowledge, remover, substance_kind

    kb = knowledge()
    if kb is not None and "foldable" in b.table.bundle.domain.predicates:
        for nid in b.nodes:  # cloth folds (BEHAVIOR's cloth ability)
            syn = kb.get(str(b.nodes[nid]["attributes"].get("bddl", "")))
            if syn is not None and "cloth" in syn.abilities:
                b.nodes[nid]["attributes"]["foldable"] = True
            if syn is not None and "attached" in b.table.bundle.domain.predicates:
                for ability in ("attachable", "drapeable"):
                    if ability in syn.abilities:
                        b.nodes[nid]["attributes"][ability] = True
    if kb is not None and "cookable" in b.table.bundle.domain.predicates:
        _heat(b)
    by_synset: dict[str, list[str]] = {}
    for nid, cat in b.cats.items():
        if cat == "substance":
            by_synset.setdefault(str(b.nodes[nid]["attributes"].get("bddl", "")).lower(), []).append(nid)
    if not by_synset:
        return
    for nid in list(b.nodes):
        syn = str(b.nodes[nid]["attributes"].get("bddl", ""))
        if b.cats.get(nid) == "substance" or ".n." not in syn:
            continue
        key = ("remover", syn)
        if key not in b.resolved:
            b.resolved[key] = remover(syn)
        conds = b.resolved[key]
        if conds is None:
            continue
        attrs = b.nodes[nid]["attributes"]
        attrs["absorbs"] = True
        removes: list[str] = []
        when: dict[str, list[str]] = {}
        for sub_syn, sids in by_synset.items():
            # the substance's own entry, else the remover's default for its kind (BEHAVIOR's
            # default_visual/fluid/non_fluid_conditions); None: it cannot remove it
            need = conds[sub_syn] if sub_syn in conds else conds.get(f"*{substance_kind(sub_syn)}")
            if need is None:
                continue
            for sid in sids:
                if not need:
                    removes.append(sid)
                elif all(c == "saturated" for c, _ in need):
                    soaks = [w for _, ws in need for w in by_synset.get(ws, ())]
                    if soaks:
                        when[sid] = soaks
        if removes:
            attrs["removes"] = sorted(removes)
        if when:
            attrs["removes_when"] = {k: when[k] for k in sorted(when)}


def _heat(b: _Build) -> None:
    """Heat and cold from BEHAVIOR's knowledge base: things that are ``cookable`` / ``freezable``, and
    each ``heatSource`` (a stove heats what is on it, a toaster what is inside, an oven what is inside
    while closed: its requires_inside / requires_closed) or ``coldSource`` (a fridge: inside, closed
    where it requires it) as node attributes.  A heat source that must be toggled on but whose
    category cannot be switched heats nothing here (left without the attribute)."""
    from gsr_sym.bddl.knowledge import params

    subs = {str(n["attributes"].get("bddl", "")).lower(): nid for nid, n in b.nodes.items()
            if b.cats.get(nid) == "substance"}
    for nid, node in b.nodes.items():
        cat_name = b.cats.get(nid)
        syn = str(node["attributes"].get("bddl", ""))
        if cat_name == "substance" and ".n." in syn:  # what it becomes cooked (BEHAVIOR's substance cooking)
            into = (params(syn).get("cookable") or {}).get("substance_cooking_derivative_synset")
            if isinstance(into, str) and into.lower() in subs:
                node["attributes"]["cooks_into"] = subs[into.lower()]
            continue
        if cat_name in (None, "substance", "region", "drawer", "compartment") or ".n." not in syn:
            continue
        key = ("params", syn)
        if key not in b.resolved:
            b.resolved[key] = params(syn)
        ann = b.resolved[key]
        if not ann:
            continue
        cat, attrs = b.table.category(cat_name), node["attributes"]
        if "cookable" in ann and cat.movable:
            attrs["cookable"] = True
        if "freezable" in ann and cat.movable:
            attrs["freezable"] = True
        hs = ann.get("heatSource")
        if isinstance(hs, dict) and cat.switchable:
            inside = bool(hs.get("requires_inside")) and cat.container
            attrs["heat_source"] = ("shut" if hs.get("requires_closed") and cat.openable else "inside") if inside \
                else "on"
        cs = ann.get("coldSource")
        if isinstance(cs, dict) and cat.container and (cs.get("requires_inside", 1.0) or not cs):
            attrs["cold_source"] = "shut" if cs.get("requires_closed") and cat.openable else "inside"


def _has_state(b: _Build, cat: Any, state: str) -> bool:
    """Whether things of ``cat`` have ``state`` in the domain (folded: anything, where the domain has it)."""
    if state in ("folded", "unfolded"):
        return "folded" in b.table.bundle.domain.predicates
    if state in ("cooked", "hot", "frozen"):
        return state in b.table.bundle.domain.predicates
    return cat.switchable if state in ("on", "off") else (cat.openable or cat.kind == "drawer")


def _dname(b: _Build) -> str:
    return b.table.bundle.domain.name


def _combine(op: str, children: list[Any]) -> Any:
    if op == "and":
        kept = [c for c in children if c is not None]
        return None if not kept else kept[0] if len(kept) == 1 else ("and", kept)
    if any(c is None for c in children) or not children:
        return None
    return children[0] if len(children) == 1 else ("or", children)


def _vars(b: _Build, spec: Expr | Sym) -> list[tuple[str, list[str]]]:
    """``(?x ?y - cat)`` -> [(?x, names of cat), (?y, names of cat)]."""
    if not isinstance(spec, Expr) or len(spec.items) < 3 or not isinstance(spec.items[-1], Sym) \
            or not isinstance(spec.items[-2], Sym) or spec.items[-2].text != "-":
        raise BddlError(f"expected (?x - CATEGORY), got '{b.task.echo(spec)}'", where=b.task.where(spec))
    cat = spec.items[-1].text.lower()
    out = []
    for v in spec.items[:-2]:
        if not isinstance(v, Sym) or not v.text.startswith("?"):
            raise BddlError(f"expected a variable such as ?x, got '{b.task.echo(v)}'", where=b.task.where(v))
        out.append((v.text, list(b.by_category.get(cat, []))))
    return out


def _quantified(b: _Build, e: Expr, env: dict[str, str], depth: int) -> Any:
    head, args = e.head, e.items[1:]
    count = None
    if head == "forn":
        if len(args) != 3 or not isinstance(args[0], Expr) or len(args[0].items) != 1 \
                or not isinstance(args[0].items[0], Sym) or not _DIGITS.fullmatch(args[0].items[0].text):
            raise BddlError("expected (forn (N) (?x - CATEGORY) FORMULA)", where=b.task.where(e))
        count = int(args[0].items[0].text[:6])
        args = args[1:]
    if head == "forpairs":
        if len(args) != 3:
            raise BddlError("expected (forpairs (?x - A) (?y - B) FORMULA)", where=b.task.where(e))
        (vx, xs), = _vars(b, args[0])
        (vy, ys), = _vars(b, args[1])
        if _ranges_over_dropped(b, e, xs + ys):
            return None
        n = math.perm(len(ys), len(xs)) if len(xs) <= len(ys) else 0
        if n * max(len(xs), 1) > b.budget:
            raise BddlError(f"forpairs over {len(xs)} and {len(ys)} objects would expand to {n} pairings "
                            f"(the limit is {MAX_EXPANSION} formulas)", where=b.task.where(e))
        alts = [_combine("and", [_goal(b, args[2], {**env, vx: x, vy: y}, depth + 1) for x, y in zip(xs, perm)])
                for perm in permutations(ys, len(xs))]
        return _combine("or", alts) if alts else ("or", [])
    if len(args) != 2:
        raise BddlError(f"expected ({head} (?x - CATEGORY) FORMULA)", where=b.task.where(e))
    bound = _vars(b, args[0])
    if head != "forall" and _ranges_over_dropped(b, e, [x for _, xs in bound for x in xs]):
        return None
    if head == "forn":
        if len(bound) != 1:
            raise BddlError("forn binds one variable", where=b.task.where(args[0]))
        (v, xs), = bound
        n = math.comb(len(xs), count) if count is not None and count <= len(xs) else 0
        if n * max(count or 1, 1) > b.budget:
            raise BddlError(f"forn ({count}) over {len(xs)} objects would expand to {n} choices "
                            f"(the limit is {MAX_EXPANSION} formulas)", where=b.task.where(e))
        if count == 0:
            return None
        alts = [_combine("and", [_goal(b, args[1], {**env, v: x}, depth + 1) for x in chosen])
                for chosen in combinations(xs, count)]  # type: ignore[arg-type]
        return _combine("or", alts) if alts else ("or", [])
    envs = [dict(env)]
    for v, xs in bound:
        envs = [{**en, v: x} for en in envs for x in xs]
        if len(envs) > b.budget:
            raise BddlError(f"the goal would expand to more than {MAX_EXPANSION} formulas", where=b.task.where(e))
    kids = [_goal(b, args[1], en, depth + 1) for en in envs]
    if head == "forall":
        return _combine("and", kids)
    return _combine("or", kids) if kids else ("or", [])


def _ranges_over_dropped(b: _Build, e: Expr, names: list[str]) -> bool:
    """True (and reported) when a counting quantifier ranges over an object without a node: its truth
    would depend on objects the scene graph does not have, so it is dropped rather than made false."""
    gone = [n for n in names if n not in b.refs]
    if gone:
        b.weakened = True
        b.drop(b.task.echo(e), f"it ranges over {gone[0]}, which was dropped; the goal no longer asks for it", e)
    return bool(gone)


def _text(g: Any) -> str:
    if isinstance(g, str):
        return g
    if g[0] == "not":
        return f"(not {_text(g[1])})"
    return f"({g[0]} {' '.join(_text(c) for c in g[1])})" if g[1] else f"({g[0]})"
