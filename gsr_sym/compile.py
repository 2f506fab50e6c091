"""Scene graph -> PDDL problem, and PDDL state -> scene graph.

Names across the stages:

==========================  ==============================================
scene graph                 PDDL (domains/gsr.pddl)
==========================  ==============================================
node ``id`` / ``category``  object of the category's type (``red_box - box``)
``A ontop B`` (B under A)   ``(ontop a b)``
``A inside B`` (B contains) ``(inside a b)``
``A beside B``              not compiled: observational, dropped when A or B moves
                            (household: ``place next to`` adds ``(beside a b)``, shown as the edge)
state open / closed         ``(opened x)`` / ``(closed x)`` (openable objects)
state on / off              ``(turned-on x)`` / ``(turned-off x)`` (appliances)
state full/empty/folded/…   ``(full x)`` … (no meta-skill changes them)
robot holding X / empty     ``(holding x)`` / ``(handempty)``
colour attribute            ``(has-color x red)``, colours are objects of type color
parts (drawers, top first)  ``(part-of d cab)``, ``(guard upper lower)``
``X covered S`` … (household)  ``(covered x s)``, ``(filled c s)``, ``(contains c s)`` (SG ``C holds S``),
                            ``(saturated t s)``, ``(insource x s)`` (static; ``(flows x)`` when x
                            has no switch); a tool's ``removes`` / ``removes_when`` / ``absorbs``
                            attributes: ``(removes t s)``, ``(removes-soaked t s w)``, ``(absorbs t)``
(derived, never in the SG)  ``(clear x)``, ``(uncontained x)``; household: ``(apart x)``, and for a
                            support of capacity N > 1 ``(level s countK)`` over count objects, for
                            a container of capacity N ``(inner-level c countK)`` (things inside)
==========================  ==============================================

Node ids become PDDL names by lowercasing.  An id that would clash with a
type, predicate, action or keyword of the domain (``table``, ``open``…) gets
the suffix ``_obj``; :attr:`Problem.names` maps every PDDL name back, so the
mapping is reversible.  Ids that differ only in case are refused.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass, field

from gsr_sym._views import LARGE, IdMap, NameMap
from gsr_sym.errors import CompileError, GoalError, a_noun, shown
from gsr_sym.pddl.domain import Atom, Domain
from gsr_sym.pddl.formula import Formula, Ground, ground, is_conjunctive, parse_formula, to_pddl
from gsr_sym.pddl.sexpr import SExpr
from gsr_sym.resources import DomainBundle, resolve_domain
from gsr_sym.scene_graph import Edge, SceneGraph, scene_graph
from gsr_sym.taxonomy import Category, Taxonomy

_KEYWORDS = frozenset({"and", "or", "not", "imply", "forall", "exists", "when", "either", "define", "domain",
                       "problem", "object", "robot",
                       # the words of PDDL 2.1-3.1 that tools such as VAL read as keywords wherever they stand
                       "number", "at", "over", "start", "end", "all", "increase", "decrease", "assign", "scale-up",
                       "scale-down", "minimize", "maximize", "total-time", "preference", "is-violated", "always",
                       "sometime", "within", "at-most-once", "sometime-after", "sometime-before", "always-within",
                       "hold-during", "hold-after", "derived", "constraints"})
#: SG state word -> PDDL predicate, for the states the domain tracks as fluents.
STATE_PREDICATES = {"open": "opened", "closed": "closed", "on": "turned-on", "off": "turned-off",
                    "full": "full", "empty": "empty", "folded": "folded", "unfolded": "unfolded",
                    # household (BEHAVIOR's cooked, hot, frozen; raw, unheated and thawed are their absence)
                    "cooked": "cooked", "hot": "hot", "frozen": "frozen", "real": "real"}
PREDICATE_STATES = {v: k for k, v in STATE_PREDICATES.items()}
SG_RELATIONS = ("ontop", "inside")
#: Substance relations of the scene graph -> PDDL predicates (household; ``holds`` is BEHAVIOR's contains).
SUBSTANCE_PREDICATES = {"covered": "covered", "filled": "filled", "holds": "contains", "saturated": "saturated",
                        "insource": "insource"}
#: PDDL predicate -> scene-graph relation, for the fluent ones (what ΔSG and to_graph show as edges).
PREDICATE_RELATIONS = {v: k for k, v in SUBSTANCE_PREDICATES.items() if k != "insource"} | {
    "attached": "attached", "draped": "draped", "overlaid": "overlaid"}  # household: what is fixed to what
#: Where an anchored region lies relative to its anchor (node attribute ``side``, household domain).
REGION_SIDES = ("left_of", "right_of", "in_front_of", "behind", "next_to", "under")
#: Goal relations that are read through regions (domains with the ``anchored`` predicate).
GOAL_RELATIONS = {"beside": "beside", "nextto": "beside", "next-to": "beside", "under": "under"}
#: The count objects of a support with counted room (household: a tray holds 3): count0 … count9.
COUNTS = tuple(f"count{k}" for k in range(10))


@dataclass(frozen=True, eq=False)
class Indexed:
    """What the compiler knows of its initial state that a verifier would otherwise find by a scan
    of every atom (a 100k-node scene has 600k): the held object, each object's ontop/inside atom,
    and each drawer's guard, the drawer above it (every other openable guards itself, so a guard
    is ``guard.get(x, x)``).  Valid for ``init`` and ``static``
    only: a problem whose sets were replaced (``dataclasses.replace``) is scanned instead."""

    init: frozenset[Atom]
    static: frozenset[Atom]
    held: str | None
    loc: Mapping[str, Atom]
    guard: Mapping[str, str]

    def fits(self, problem: "Problem") -> bool:
        return self.init is problem.init and self.static is problem.static



def _comment(text: str) -> str:
    """``text`` as PDDL comment lines: each of its lines after ``;;`` (a line break in an
    instruction cannot end the comment and write PDDL), control characters escaped."""
    from gsr_sym.errors import shown

    return "".join(f";; {shown(line, len(line))}\n" for line in text.splitlines() or [""])


def _pddl_name(name: str) -> str:
    """``name`` as a PDDL name: itself when it is one (a letter, then letters, digits, ``_``, ``-``),
    else with every other character made ``_`` (a problem name cannot end the ``define``)."""
    import re

    if re.fullmatch(r"[A-Za-z][A-Za-z0-9_\-]*", name or ""):
        return name
    fixed = re.sub(r"[^A-Za-z0-9_\-]", "_", name or "")[:256]
    return fixed if fixed[:1].isalpha() else f"p_{fixed}"

@dataclass(frozen=True, eq=False)
class Problem:
    """A compiled task: typed objects, the initial state, and the goal.

    ``init`` is the whole initial state (static facts included); ``static``
    is the part no action changes.  ``names`` maps PDDL names back to node ids.
    """

    name: str
    bundle: DomainBundle
    graph: SceneGraph
    objects: Mapping[str, str]
    init: frozenset[Atom]
    static: frozenset[Atom]
    names: Mapping[str, str]
    ids: Mapping[str, str]
    goal_formula: Formula | None = None
    goal: Ground | None = None
    instruction: str | None = None
    _home: Mapping[str, Atom] = field(default_factory=dict, repr=False)
    _indexed: Indexed | None = field(default=None, repr=False)

    @property
    def domain(self) -> Domain:
        return self.bundle.domain

    def category(self, pddl_name: str) -> Category:
        return self.bundle.taxonomy.categories[self.objects[pddl_name]]

    def with_goal(self, goal: str | SExpr | None, instruction: str | None = None) -> "Problem":
        """The same problem with another goal (parsed and grounded here)."""
        from dataclasses import replace

        if goal is None:
            return replace(self, goal_formula=None, goal=None, instruction=instruction)
        renamed = (_rename(goal, self.ids, self.domain) if isinstance(goal, SExpr)
                   else _rename_text(goal, self.ids, self.domain))
        if "anchored" in self.domain.predicates:
            under = {a[2] for a in self.static if a[0] == "beneath"}
            renamed = _relations(renamed, [0], under, self.names)
        try:
            formula = parse_formula(renamed, self.domain, self.objects)
            grounded = ground(formula, self.domain, self.objects, self.static, self.init)
        except GoalError as exc:
            raise self._in_ids(exc) from None
        return replace(self, goal_formula=formula, goal=grounded,
                       instruction=instruction if instruction is not None else self.instruction)

    def _in_ids(self, exc: GoalError) -> GoalError:
        """``exc`` with each PDDL name the compiler gave a renamed node (``bowl_obj``) put back as
        the node's id in its message: the goal was written in ids, so its errors speak in them."""
        import re

        back = {name: nid for nid, name in self.ids.items() if name != nid} if len(self.ids) < LARGE else \
            {self.ids[n]: n for n in self.graph.ids if self.ids[n] != n}
        if not back:
            return exc

        def swap(text: str) -> str:
            return re.sub(r"(?<![A-Za-z0-9_\-])[A-Za-z][A-Za-z0-9_\-]*", lambda m: back.get(m.group(0), m.group(0)),
                          text)

        message = swap(exc.message)
        return exc if message == exc.message else GoalError(message, where=exc.where)

    # -- output --------------------------------------------------------------
    def to_pddl(self, *, objects: bool = True) -> str:
        """The problem file; deterministic (objects grouped by type, atoms sorted).

        With ``objects=False`` the ``:objects`` section is left out (for a domain
        that declares them as constants).
        """
        by_type: dict[str, list[str]] = {}
        for name, t in self.objects.items():
            by_type.setdefault(t, []).append(name)
        objs = "\n".join(f"    {' '.join(sorted(v))} - {t}" for t, v in sorted(by_type.items()))
        init = "\n".join(f"    ({' '.join(a)})" for a in sorted(self.init))
        goal = to_pddl(self.goal) if self.goal is not None else "(and)"
        note = ""
        if self.goal is not None and not is_conjunctive(self.goal):
            note = ";; the goal is not a conjunction of atoms: STRIPS-only planners cannot read it\n"
        instr = _comment(self.instruction) if self.instruction else ""
        objs = f"  (:objects\n{objs})\n" if objects else ""
        return (f"{instr}{note}(define (problem {_pddl_name(self.name)})\n  (:domain {self.domain.name})\n"
                f"{objs}  (:init\n{init})\n  (:goal {goal}))\n")

    # -- back to the scene graph ------------------------------------------------
    def to_graph(self, state: Iterable[Atom], *, check: bool = True) -> SceneGraph:
        """The scene graph of a PDDL state: the compiled graph's nodes with edges,
        states and gripper read from ``state``.

        ``beside`` edges of the original graph survive while neither end has
        moved from where it started.  ``check=False`` skips the consistency checks, for
        states reached by the domain's actions from this problem's (consistent) scene.
        """
        state = frozenset(state)
        names = self.names
        located: dict[str, Atom] = {}
        holding = None
        for a in state:
            if a[0] in SG_RELATIONS:
                located[a[1]] = a
            elif a[0] == "holding":
                holding = names[a[1]]
        edges: list[Edge] = []
        keep: set[Atom] = set()
        for e in self.graph.edges:
            if e.relation == "beside":
                s, t = self.ids[e.source], self.ids[e.target]
                if located.get(s) == self._home.get(s) and located.get(t) == self._home.get(t):
                    edges.append(e)
            else:
                atom = (e.relation, self.ids[e.source], self.ids[e.target])
                if atom in state:
                    edges.append(e)
                    keep.add(atom)
        edges += sorted(Edge(names[a[1]], a[0], names[a[2]]) for a in located.values() if a not in keep)
        if "covered" in self.domain.predicates:  # substances (household): the fluent ones from the state
            edges += sorted(Edge(names[a[1]], PREDICATE_RELATIONS[a[0]], names[a[2]]) for a in state
                            if a[0] in PREDICATE_RELATIONS and (a[0], a[1], a[2]) not in keep)
        if "beside" in self.domain.predicates:  # placed next to each other (household): one edge per pair
            have = set(edges)
            edges += sorted(e for e in {_beside_edge(names[a[1]], names[a[2]]) for a in state if a[0] == "beside"}
                            if e not in have)
        nodes = []
        fluent_states: dict[str, set[str]] = {}
        for a in state:
            word = PREDICATE_STATES.get(a[0])
            if word is not None:
                fluent_states.setdefault(a[1], set()).add(word)
        from dataclasses import replace

        for n in self.graph.nodes:
            states = frozenset(fluent_states.get(self.ids[n.id], ()))
            if not self.category(self.ids[n.id]).openable:  # a lidless container's (opened x) is implied
                states -= {"open", "closed"}
            nodes.append(n if states == n.states else replace(n, states=states))
        if not check:  # a state the domain's actions reached from a consistent scene is consistent
            return SceneGraph(tuple(nodes), tuple(edges), holding, self.graph.meta)
        return scene_graph(nodes, edges, holding, meta=self.graph.meta)


def _beside_edge(a: str, b: str) -> Edge:
    """The canonical beside edge of two node ids (sorted, as scene graphs store it)."""
    return Edge(a, "beside", b) if a <= b else Edge(b, "beside", a)


class _Lowered:
    """``{id.lower(): name for id, name in ids.items()}``, built only when a lookup needs it: an id
    that is its own lower case is the only one lowering to itself (ids that differ only in case
    are refused), so a goal that writes ids as they are never builds the whole map."""

    __slots__ = ("ids", "_map")

    def __init__(self, ids: Mapping[str, str]) -> None:
        self.ids = ids
        self._map: dict[str, str] | None = None

    def get(self, x: str, default: str) -> str:
        hit = self.ids.get(x)
        if hit is not None and x.lower() == x:
            return hit
        if self._map is None:
            self._map = {k.lower(): v for k, v in self.ids.items()}
        return self._map.get(x, default)


def _rename(e: SExpr | str, ids: Mapping[str, str], domain: Domain | None = None,
            low: Mapping[str, str] | None = None) -> SExpr | str:
    """Map node ids to PDDL names in the argument positions of atoms (not where a colour goes).

    The formula's depth is bounded by the s-expression reader, so the recursion is too."""
    if not isinstance(e, SExpr) or not e.items:
        return e
    if low is None:
        low = _Lowered(ids)  # type: ignore[assignment]
    head = e.items[0]
    if head in ("and", "or", "not", "imply", "initially"):
        return SExpr((head, *(_rename(x, ids, domain, low) for x in e.items[1:])), e.line)
    if head in ("forall", "exists") and len(e.items) == 3:
        return SExpr((head, e.items[1], _rename(e.items[2], ids, domain, low)), e.line)
    pred = domain.predicates.get(head) if domain is not None and isinstance(head, str) else None
    types = [t for _, t in pred.params] if pred is not None else []
    args = []
    for i, x in enumerate(e.items[1:]):
        keep = not isinstance(x, str) or (i < len(types) and types[i] in ("color", "count"))
        args.append(x if keep else low.get(x, x))
    return SExpr((head, *args), e.line)


def _relations(e: SExpr | str, counter: list[int], under: set[str] = frozenset(),  # type: ignore[assignment]
               names: Mapping[str, str] | None = None) -> SExpr | str:
    """``(beside a b)`` / ``(nextto a b)`` and ``(under a b)`` in the domain's own words.

    beside: a stands on a region anchored beside b (or b on one anchored beside a), or both stand
    on one furniture surface (a table, a shelf, one region); under: a stands on a region beneath b.
    Fresh variables keep the expansion valid under the goal's own quantifiers."""
    if not isinstance(e, SExpr) or not e.items:
        return e
    head = e.items[0]
    if head in ("and", "or", "not", "imply", "initially"):
        return SExpr((head, *(_relations(x, counter, under, names) for x in e.items[1:])), e.line)
    if head in ("forall", "exists") and len(e.items) == 3:
        return SExpr((head, e.items[1], _relations(e.items[2], counter, under, names)), e.line)
    rel = GOAL_RELATIONS.get(head) if isinstance(head, str) else None
    if rel is None or len(e.items) != 3:
        return e
    a, b = e.items[1], e.items[2]
    counter[0] += 1
    v = f"?rel{counter[0]}"
    line = e.line

    def x(*items: SExpr | str) -> SExpr:
        return SExpr(tuple(items), line)

    def on_region(o: SExpr | str, pred: str, anchor: SExpr | str) -> SExpr:
        return x("exists", x(v, "-", "region"), x("and", x(pred, v, anchor), x("ontop", o, v)))

    if rel == "under":
        if isinstance(b, str) and not b.startswith("?") and names is not None and b in names and b not in under:
            who = names[b]
            raise GoalError(f"(under … {who}): no region lies under {who}; add a region node with attributes "
                            f"side 'under' and anchor '{who}'", where="goal")
        return on_region(a, "beneath", b)
    return x("or", on_region(a, "anchored", b), on_region(b, "anchored", a),
             x("exists", x(v, "-", "furniture"), x("and", x("ontop", a, v), x("ontop", b, v))))


def _rename_text(text: str, ids: Mapping[str, str], domain: Domain | None = None) -> SExpr | str:
    from gsr_sym.pddl.sexpr import parse_sexprs
    from gsr_sym.errors import PDDLError

    try:
        parsed = parse_sexprs(text, source="goal")
    except PDDLError as exc:
        raise GoalError(exc.message, where=exc.where) from None
    if len(parsed) != 1 or not isinstance(parsed[0], SExpr):
        raise GoalError("a goal is one formula in parentheses, e.g. (and (inside a b) …)", where="goal")
    return _rename(parsed[0], ids, domain)


def _pddl_names(graph: SceneGraph, domain: Domain, colors: Iterable[str]
                ) -> tuple[list[str], list[str], dict[str, str], dict[str, str]]:
    """(the ids and the PDDL names in node order, id -> name for the ids that are not their own
    name, and back).  An id is its own name unless it is not lower case or clashes with the domain's words
    (``table`` -> ``table_obj``).

    Raises:
        CompileError: two ids are one name (the first such pair in node order)."""
    reserved = set(domain.types) | set(domain.predicates) | set(domain.schemas) | set(domain.constants)
    reserved |= _KEYWORDS | set(colors)
    if "level" in domain.predicates:  # the count objects of counted room (household)
        reserved |= set(COUNTS)
    id_list: list[str] = []
    name_list: list[str] = []
    renamed: dict[str, str] = {}
    for n in graph.nodes:
        nid = n.id
        id_list.append(nid)
        name = nid if nid.islower() else nid.lower()  # the id itself when already lower case
        if name in reserved:
            name += "_obj"
        if name is not nid:
            renamed[nid] = name
        name_list.append(name)
    back = {name: nid for nid, name in renamed.items()}
    index = graph._index
    # two ids are one name only where a renamed id's name is another's: a renamed id's, or an id
    # that is its own name
    if len(back) < len(renamed) or any(name in index and name not in renamed for name in back):
        taken: dict[str, str] = {}
        for n, name in zip(graph.nodes, name_list):
            nid = n.id
            if name in taken:
                why = "PDDL ignores case" if taken[name].lower() == nid.lower() else \
                    "a name that clashes with the domain gets the suffix _obj"
                raise CompileError(f"ids '{taken[name]}' and '{nid}' are the same PDDL name '{name}' "
                                   f"({why}); rename one", where=f"node '{nid}'")
            taken[name] = nid
    return id_list, name_list, renamed, back


#: the predicates _compile puts in its `static` set, and those of its `fluent` set other than the
#: fixed state words (full, empty, folded, unfolded)
_STATIC_ADDS = frozenset({"zero", "succ", "positive", "room-for", "inner-within", "support", "container", "openable",
                          "switchable", "packable", "uncounted", "inner-uncounted", "has-color", "part-of", "guard",
                          "fits", "bears", "anchored", "beneath", "insource", "flows", "removes", "removes-soaked",
                          "absorbs", "foldable", "cookable", "freezable", "heats-on", "heats-in", "heats-shut",
                          "cools-in", "cools-shut", "attachable", "drapeable", "cooks-into", "pours-full"})
_FLUENT_ADDS = frozenset({"ontop", "inside", "level", "inner-level", "holding", "handempty", "apart", "uncontained",
                          "clear", "opened", "closed", "turned-on", "turned-off"})


#: the predicates whose compile passes read the category of every node (household)
_EVERY_CATEGORY = frozenset({"fits", "bears", "anchored", "level", "inner-level"})


class _CategoryOf(Mapping[str, Category]):
    """A node's category by id, looked up when asked (for a compile that asks of few nodes)."""

    def __init__(self, graph: SceneGraph, tax: "Taxonomy") -> None:
        self._graph, self._tax = graph, tax

    def __getitem__(self, nid: str) -> Category:
        name = self._graph.node(nid).category
        cat = self._tax.categories.get(name)
        return cat if cat is not None else self._tax.get(name, where=f"node '{nid}'")

    def __iter__(self) -> Iterator[str]:
        return iter(self._graph.ids)

    def __len__(self) -> int:
        return len(self._graph.nodes)


def compile_graph(graph: SceneGraph, bundle: DomainBundle | str = "gsr", *, goal: str | SExpr | None = None,
                  instruction: str | None = None, name: str = "task") -> Problem:
    """Compile a scene graph (and optionally a goal) into a :class:`Problem`.

    Raises:
        TaxonomyError: a node's category is unknown (named, with a suggestion).
        CompileError: a node's states or relations do not fit what its category
            affords (named), or two ids map to one PDDL name.
        GoalError: the goal does not parse or names unknown objects.
    """
    if isinstance(bundle, str):
        bundle = resolve_domain(bundle)
    from gsr_sym._io import paused_gc

    with paused_gc(len(graph.nodes)):
        return _compile(graph, bundle, goal, instruction, name)


def _compile(graph: SceneGraph, bundle: DomainBundle, goal: str | SExpr | None, instruction: str | None,
             name: str) -> Problem:
    """The compile's phases, in order: read the nodes (categories, colours), name the objects,
    then the facts — places, counted room, the gripper, each node's own facts, the household's
    size and region facts — and last the problem.  The phases append to one list of static and
    one of fluent atoms (made sets once, at the end: every atom hashed once)."""
    b = _Build(graph, bundle)
    _read_nodes(b)
    _name_objects(b)
    _place_facts(b)
    _room_facts(b)
    _gripper_facts(b)
    _node_facts(b)
    _household_facts(b)
    if "covered" in b.domain.predicates:
        _substance_facts(b)
    problem = _problem(b, name, instruction)
    return problem.with_goal(goal, instruction) if goal is not None else problem


class _Build:
    """What the phases of one compile share: the graph and domain, per-node lists in the graph's
    order (read side by side: a dict lookup by id per node and per pass costs cache misses on a
    100k-node scene), the name maps, and the atoms so far."""

    __slots__ = ("graph", "bundle", "domain", "tax", "nodes", "cat_list", "cats", "color_list", "colors",
                 "name_list", "renamed", "back", "ids", "names", "objects", "large", "counted", "capped", "top",
                 "static", "fluent", "fixed_states", "contained", "inside_at", "covered", "home", "held", "guard",
                 "drawers_seen")

    def __init__(self, graph: SceneGraph, bundle: DomainBundle) -> None:
        self.graph, self.bundle = graph, bundle
        self.domain, self.tax = bundle.domain, bundle.taxonomy
        self.nodes = graph.nodes
        self.static: list[Atom] = []
        self.fluent: list[Atom] = []
        self.fixed_states: set[Atom] = set()  # full/empty/folded/unfolded: fluent words no action changes
        self.guard: dict[str, str] = {}  # a drawer -> the drawer above it (every other openable guards itself)
        self.held: str | None = None


def _read_nodes(b: _Build) -> None:
    """Each node's category and lower-cased colour (refusing an unknown category or a colour
    that is not a name); every palette colour becomes an object, so a goal may name one no node has."""
    tax, nodes, domain = b.tax, b.nodes, b.domain
    known = tax.categories
    cat_list: list[Category] = []
    for n in nodes:
        cat = known.get(n.category)
        cat_list.append(cat if cat is not None else tax.get(n.category, where=f"node '{n.id}'"))
    b.cat_list = cat_list
    # id -> category: a dict where the household passes read every node's, else a few lookups
    # (inside edges' targets, parts, the held object) through the graph's own index
    b.cats = dict(zip([n.id for n in nodes], cat_list)) \
        if not _EVERY_CATEGORY.isdisjoint(domain.predicates) else _CategoryOf(b.graph, tax)
    color_list: list[str | None] = []
    valid_colors: set[str] = set()
    for n in nodes:
        c = n.attributes.get("color") if n.attributes else None
        if not isinstance(c, str):
            color_list.append(None)
            continue
        if c not in valid_colors:
            if not c or not c.replace("_", "").replace("-", "").isalnum() or not c[0].isalpha() or not c.isascii():
                raise CompileError(f"colour '{shown(c)}' is not a valid name (letters, digits, '_' or '-')",
                                   where=f"node '{shown(n.id)}': attributes.color")
            valid_colors.add(c)
        color_list.append(c.lower())
        more = n.attributes.get("colors")  # a multi-colour object (white_yellow_mug): every colour, one word each
        if isinstance(more, str):
            for c2 in more.split():
                if not c2.replace("_", "").replace("-", "").isalnum() or not c2[0].isalpha() or not c2.isascii():
                    raise CompileError(f"colour '{shown(c2)}' is not a valid name (letters, digits, '_' or '-')",
                                       where=f"node '{shown(n.id)}': attributes.colors")
                valid_colors.add(c2)
    b.color_list = color_list
    b.colors = sorted({c.lower() for c in valid_colors} | {c.lower() for c in tax.colors})


def _name_objects(b: _Build) -> None:
    """The PDDL objects: id <-> name and name -> type (dicts, or for a large scene maps over the
    lists in node order: see gsr_sym._views), the colours, and the count objects of counted room
    (household: a support of capacity N > 1 or furniture with a capacity, a container with room
    inside: count0 … countN)."""
    graph, domain, cats = b.graph, b.domain, b.cats
    id_list, name_list, renamed, back = _pddl_names(graph, domain, b.colors)
    b.name_list, b.renamed, b.back = name_list, renamed, back
    index = graph._index
    b.large = large = len(b.nodes) >= LARGE
    ids: Mapping[str, str] = IdMap(index, name_list) if large else dict(zip(id_list, name_list))
    b.ids = ids
    b.names = NameMap(index, renamed, back, id_list) if large else dict(zip(name_list, id_list))
    extra = {c: "color" for c in b.colors}  # the objects that are no node's
    b.counted = {ids[n.id]: c.capacity for n in graph.nodes
                 if (c := cats[n.id]).capacity and (c.capacity > 1 or c.kind == "furniture")} \
        if "level" in domain.predicates else {}
    b.capped = {ids[n.id]: c.inside_capacity for n in graph.nodes
                if (c := cats[n.id]).container and c.inside_capacity} \
        if "inner-level" in domain.predicates else {}
    b.top = top = max((*b.counted.values(), *b.capped.values()), default=0)
    if top:
        extra.update({c: "count" for c in COUNTS[:top + 1]})
    types = [c.type for c in b.cat_list]
    b.objects = NameMap(index, renamed, back, types, extra) if large \
        else {**dict(zip(name_list, types)), **extra}


def _place_facts(b: _Build) -> None:
    """Each node's ontop/inside atom, from the graph's first such edge of each node and its
    target's position (read side by side with the names: no id hashed again); what is inside
    something and what has something on it, for the node facts."""
    graph, name_list, cat_list, fluent = b.graph, b.name_list, b.cat_list, b.fluent
    n_nodes = len(b.nodes)
    support, up = graph._located()
    contained: dict[str, str] = {}  # name -> the container it is inside
    inside_at = bytearray(n_nodes)  # 1 where the node is inside something
    covered = bytearray(n_nodes)  # 1 where something stands on the node
    home_list: list[Atom | None] = [None] * n_nodes  # each node's ontop/inside atom
    for i, e in enumerate(support):
        if e is None:
            continue
        j = up[i]
        s, t = name_list[i], name_list[j]
        if e.relation == "inside":
            if not cat_list[j].container:
                raise CompileError(f"'{e.source} inside {e.target}': {e.target} is {a_noun(cat_list[j].name)},"
                                   " which cannot hold things inside", where=f"edge '{e}'")
            contained[s] = t
            inside_at[i] = 1
        else:
            covered[j] = 1
        atom = home_list[i] = (e.relation, s, t)
        fluent.append(atom)
    b.contained, b.inside_at, b.covered = contained, inside_at, covered
    b.home = NameMap(graph._index, b.renamed, b.back, home_list) if b.large else \
        {x: a for x, a in zip(name_list, home_list) if a is not None}
    domain, ids, names = b.domain, b.ids, b.names
    # a domain whose place-on needs (uncontained s) keeps stacks out of containers (gsr; household uses bears)
    stacks_inside = "place-on" in domain.schemas and not any(a[0] == "uncontained"
                                                             for a in domain.schemas["place-on"].pre)
    if contained and not stacks_inside:
        for e in graph.edges:  # (a second pass, for scenes with things inside containers only)
            if e.relation == "ontop" and (t := ids[e.target]) in contained:
                raise CompileError(f"'{e}': {e.target} is inside {names[contained[t]]}; "
                                   f"the {domain.name} domain does not stack things inside containers",
                                   where=f"edge '{e}'")


def _room_facts(b: _Build) -> None:
    """Counted room (household): the count objects' order, and how many things stand on each
    counted support and are inside each counted container (refused past its capacity)."""
    static, fluent, top = b.static, b.fluent, b.top
    if top:
        static.append(("zero", COUNTS[0]))
        for k in range(1, top + 1):
            static.append(("succ", COUNTS[k - 1], COUNTS[k]))
            static.append(("positive", COUNTS[k]))
    counted, capped, ids, names, cats = b.counted, b.capped, b.ids, b.names, b.cats
    rooms = ((counted, [ids[e.target] for e in b.graph.edges if e.relation == "ontop"] if counted else [],
              "level", "room-for", "stand on"),
             (capped, list(b.contained.values()), "inner-level", "inner-within", "are inside"))
    for caps, holders, level, within, verb in rooms:
        if not caps:
            continue
        n_by: dict[str, int] = {}
        for h in holders:
            if h in caps:
                n_by[h] = n_by.get(h, 0) + 1
        for x, cap in caps.items():
            k = n_by.get(x, 0)
            if k > cap:
                raise CompileError(f"{k} things {verb} {names[x]}; {a_noun(cats[names[x]].name)} holds {cap}",
                                   where=f"node '{names[x]}'")
            fluent.append((level, x, COUNTS[k]))
            static.extend((within, x, COUNTS[m]) for m in range(1, cap + 1))


def _gripper_facts(b: _Build) -> None:
    """``(holding x)`` (x must be movable) or ``(handempty)``."""
    graph = b.graph
    held = b.held = b.ids[graph.holding] if graph.holding else None
    if held is not None:
        cat = b.cats[graph.holding]  # type: ignore[index]
        if not cat.movable:
            raise CompileError(f"the robot holds {graph.holding}, {a_noun(cat.name)} that cannot be moved", where="robot")
        b.fluent.append(("holding", held))
    else:
        b.fluent.append(("handempty",))


def _node_facts(b: _Build) -> None:
    """Each node's own facts, one pass in node order: the affordance flags its category declares,
    the derived ``clear``/``uncontained`` (household: ``apart``, ``uncounted``), its states
    (refused where the category cannot have them), colour, parts and the drawers' guards."""
    domain, static, fluent, cats, ids, held = b.domain, b.static, b.fluent, b.cats, b.ids, b.held
    counted, capped, guard, fixed_states = b.counted, b.capped, b.guard, b.fixed_states
    drawers_seen: list[str] = []  # openable drawers: their guard is known once every cabinet's parts are read
    statics_of: dict[str, tuple[str, ...]] = {}  # per category: the static type facts it affords
    # the affordance predicates this domain declares (gsr has no switchable: its type says it)
    flag_preds = [f for f in ("support", "container", "openable", "switchable") if f in domain.predicates]
    packable = "packable" in domain.predicates
    uncounted, apart = "uncounted" in domain.predicates, "apart" in domain.predicates
    inner = "inner-uncounted" in domain.predicates
    static_add, fluent_add = static.append, fluent.append
    for n, x, cat, color, inn, cov in zip(b.nodes, b.name_list, b.cat_list, b.color_list, b.inside_at, b.covered):
        flags = statics_of.get(cat.name)
        if flags is None:
            flags = statics_of[cat.name] = tuple(
                [f for f in flag_preds if getattr(cat, f)]
                + (["packable"] if packable and cat.packable and cat.movable else []))
        for flag in flags:
            static_add((flag, x))
        if uncounted and x not in counted:
            static_add(("uncounted", x))
        if inner and cat.container and x not in capped:
            static_add(("inner-uncounted", x))
        if apart:
            fluent_add(("apart", x))
        if not inn:
            fluent_add(("uncontained", x))
        if x != held and (not cov or cat.kind == "furniture"):
            fluent_add(("clear", x))
        states = n.states
        if states:
            _check_states(n.id, states, cat)
            for word in ("full", "empty", "folded", "unfolded"):
                if word in states:
                    fluent.append((STATE_PREDICATES[word], x))
                    fixed_states.add((STATE_PREDICATES[word], x))
        if cat.openable:
            if cat.kind == "drawer":
                drawers_seen.append(x)
            else:
                static_add(("guard", x, x))
            fluent_add(("opened", x) if "open" in states else ("closed", x))
        elif cat.lidless:
            fluent.append(("opened", x))
        if cat.switchable:
            fluent.append(("turned-on", x) if "on" in states else ("turned-off", x))
        if color:
            static_add(("has-color", x, color))
            more = n.attributes.get("colors")
            if isinstance(more, str):
                for c2 in more.split():
                    if c2.lower() != color:
                        static_add(("has-color", x, c2.lower()))
        if n.parts:
            drawers = []
            for p in n.parts:
                pc = cats[p]
                if domain.is_subtype(pc.type, "part"):
                    static.append(("part-of", ids[p], x))
                if pc.openable and pc.kind == "drawer":
                    drawers.append(ids[p])
            for upper, lower in zip(drawers, drawers[1:]):
                static.append(("guard", upper, lower))
                guard[lower] = upper  # the top drawer guards itself, as every other openable (below)
    b.drawers_seen = drawers_seen


def _check_states(nid: str, states: Iterable[str], cat: Category) -> None:
    """Refuse open/closed on what cannot open and on/off on what cannot switch."""
    where = f"node '{nid}'"
    for word in ("open", "closed"):
        if word in states and not cat.openable:
            kind = "has no lid or door" if not cat.lidless else "has no lid (it is always open)"
            raise CompileError(f"state '{word}': {a_noun(cat.name)} {kind}", where=where)
    for word in ("on", "off"):
        if word in states and not cat.switchable:
            raise CompileError(f"state '{word}': {a_noun(cat.name)} cannot be turned on or off", where=where)


def _household_facts(b: _Build) -> None:
    """The household domain's static facts: what fits into what and what a one-thing support
    bears (by the categories' sizes), regions anchored to an object, and the guard of each
    drawer no drawer above guards (itself)."""
    graph, domain, cats, ids, static, index = b.graph, b.domain, b.cats, b.ids, b.static, b.graph._index
    if "fits" in domain.predicates:  # what goes into what: by the categories' sizes
        movables = [n for n in graph.nodes if cats[n.id].movable]
        for c in graph.nodes:
            cc = cats[c.id]
            if not cc.container:
                continue
            for o in movables:
                if o.id != c.id and cats[o.id].fits_inside(cc):
                    static.append(("fits", ids[o.id], ids[c.id]))
    if "bears" in domain.predicates:  # what a one-thing support takes on top: by size
        movables = [n for n in graph.nodes if cats[n.id].movable]
        for sup in graph.nodes:
            cs = cats[sup.id]
            if not cs.support or cs.kind == "furniture":
                continue
            for o in movables:
                if o.id != sup.id and cs.bears(cats[o.id]):
                    static.append(("bears", ids[sup.id], ids[o.id]))
    if "anchored" in domain.predicates:  # regions named after an object
        for n in graph.nodes:
            anchor, side = n.attributes.get("anchor"), n.attributes.get("side")
            if anchor is None or cats[n.id].name != "region":
                continue
            if not isinstance(anchor, str) or anchor not in index:
                raise CompileError(f"anchor '{shown(str(anchor))}' is not a node", where=f"node '{n.id}'")
            if side not in REGION_SIDES:
                raise CompileError(f"side '{shown(str(side))}' of an anchored region is one of "
                                   f"{', '.join(REGION_SIDES)}", where=f"node '{n.id}'")
            static.append(("beneath" if side == "under" else "anchored", ids[n.id], ids[anchor]))
    for x in b.drawers_seen:
        if x not in b.guard:
            static.append(("guard", x, x))


def _substance_facts(b: _Build) -> None:
    """Substances (household): each substance edge as its atom, its target a substance node; a source
    with no switch flows; and each tool's knowledge (BEHAVIOR's particleRemover, read by the importer
    into its node's attributes): ``removes`` (substance ids it wipes off), ``removes_when`` (substance
    id -> the substance ids it must be soaked with, any one), ``absorbs`` (it can be soaked); and cloth
    (``foldable``: the attribute, or a folded or unfolded state)."""
    graph, domain, ids, cats, static, fluent = b.graph, b.domain, b.ids, b.cats, b.static, b.fluent

    def substance(sid: object, where: str) -> str:
        if not isinstance(sid, str) or sid not in graph._index:
            raise CompileError(f"'{shown(str(sid))}' is not a node", where=where)
        if not domain.is_subtype(cats[sid].type, "substance"):
            raise CompileError(f"{sid} is {a_noun(cats[sid].name)}, not a substance", where=where)
        return ids[sid]

    if "pours-full" in domain.predicates:  # a full container poured into one no bigger than it fills it
        vessels = [(ids[n.id], c.size) for n in graph.nodes if (c := cats[n.id]).container and c.movable and c.size]
        static.extend(("pours-full", c, x) for c, cs in vessels for x, xs in vessels if x != c and xs <= cs)
    fixing = "attached" in domain.predicates
    for e in graph.edges:
        pred = SUBSTANCE_PREDICATES.get(e.relation)
        if pred is None:
            if fixing and e.relation in ("attached", "draped", "overlaid"):
                if not cats[e.source].movable:
                    raise CompileError(f"{e.source} is {a_noun(cats[e.source].name)}, which cannot be moved: only "
                                       f"what can be is {e.relation}", where=f"edge '{e}'")
                fluent.append((e.relation, ids[e.source], ids[e.target]))
            continue
        s = substance(e.target, f"edge '{e}'")
        x = ids[e.source]
        if domain.is_subtype(cats[e.source].type, "substance"):
            raise CompileError(f"{e.source} is a substance; only things are {e.relation}", where=f"edge '{e}'")
        if pred in ("filled", "contains") and not cats[e.source].container:
            raise CompileError(f"{e.source} is {a_noun(cats[e.source].name)}, which cannot hold things inside",
                               where=f"edge '{e}'")
        if pred == "insource":
            static.append((pred, x, s))
            if not cats[e.source].switchable:
                static.append(("flows", x))
        else:
            fluent.append((pred, x, s))
    foldable, heat = "foldable" in domain.predicates, "cookable" in domain.predicates
    for n in graph.nodes:
        a = n.attributes
        if foldable and (a.get("foldable") is True or "folded" in n.states or "unfolded" in n.states):
            static.append(("foldable", ids[n.id]))  # cloth: a node that says so, or one folded or unfolded
        if heat:
            _heat_facts(n, ids[n.id], cats[n.id], static, fluent)
            if a.get("cooks_into") is not None:  # what the substance becomes cooked (BEHAVIOR's substance cooking)
                if cats[n.id].name != "substance":
                    raise CompileError(f"{n.id} is {a_noun(cats[n.id].name)}; only a substance cooks into another",
                                       where=f"node '{n.id}': attributes.cooks_into")
                static.append(("cooks-into", ids[n.id], substance(a["cooks_into"], f"node '{n.id}': attributes.cooks_into")))
        for flag in ("attachable", "drapeable"):
            if a.get(flag) is True and flag in domain.predicates:
                static.append((flag, ids[n.id]))
        if not a or not ("removes" in a or "removes_when" in a or "absorbs" in a):
            continue
        where, x = f"node '{n.id}': attributes", ids[n.id]
        removes = a.get("removes", [])
        if not isinstance(removes, list):
            raise CompileError("'removes' is a list of substance ids", where=f"{where}.removes")
        for sid in removes:
            static.append(("removes", x, substance(sid, f"{where}.removes")))
        when = a.get("removes_when", {})
        if not isinstance(when, dict) or not all(isinstance(v, list) for v in when.values()):
            raise CompileError("'removes_when' maps a substance id to the substance ids the tool must be soaked "
                               "with", where=f"{where}.removes_when")
        for sid, soaks in when.items():
            s = substance(sid, f"{where}.removes_when")
            for wid in soaks:
                static.append(("removes-soaked", x, s, substance(wid, f"{where}.removes_when.{sid}")))
        if a.get("absorbs") is True:
            static.append(("absorbs", x))
        elif "absorbs" in a and a["absorbs"] is not False:
            raise CompileError("'absorbs' is true or false", where=f"{where}.absorbs")


#: a heat or cold source's attribute value -> its static predicate (household)
HEAT_SOURCES = {"on": "heats-on", "inside": "heats-in", "shut": "heats-shut"}
COLD_SOURCES = {"inside": "cools-in", "shut": "cools-shut"}


def _heat_facts(n, x: str, cat: Category, static: list[Atom], fluent: list[Atom]) -> None:
    """Heat and cold (household): ``cookable`` / ``freezable`` attributes, a ``heat_source`` (``on``: it
    heats what is on it, ``inside``, ``shut``: inside while closed) or ``cold_source`` (``inside``,
    ``shut``), and the states cooked, hot, frozen."""
    a, where = n.attributes, f"node '{n.id}': attributes"
    for flag in ("cookable", "freezable"):
        if a.get(flag) is True:
            static.append((flag, x))
        elif flag in a and a[flag] is not False:
            raise CompileError(f"'{flag}' is true or false", where=f"{where}.{flag}")
    for key, table in (("heat_source", HEAT_SOURCES), ("cold_source", COLD_SOURCES)):
        kind = a.get(key)
        if kind is None:
            continue
        if kind not in table:
            raise CompileError(f"'{key}' is one of {', '.join(table)}", where=f"{where}.{key}")
        if key == "heat_source" and not cat.switchable:
            raise CompileError(f"{n.id} is {a_noun(cat.name)}, which cannot be turned on: it heats nothing",
                               where=f"{where}.{key}")
        if kind == "shut" and not cat.openable:
            raise CompileError(f"{n.id} is {a_noun(cat.name)}, which does not close", where=f"{where}.{key}")
        if kind != "on" and not cat.container:
            raise CompileError(f"{n.id} is {a_noun(cat.name)}, which holds nothing inside", where=f"{where}.{key}")
        static.append((table[kind], x))
    for word in ("cooked", "hot", "frozen"):
        if word in n.states:
            fluent.append((word, x))
    if cat.name == "substance":  # it exists unless BEHAVIOR's future state says a transition makes it
        if "future" not in n.states:
            fluent.append(("real", x))



def _problem(b: _Build, name: str, instruction: str | None) -> Problem:
    """The problem: its PDDL name, the initial state and its static part (what no action changes,
    also full/empty/folded/unfolded: states no meta-skill touches), and the index the verifier
    starts from."""
    try:
        pddl_name = name.lower() if name[0].isalpha() else f"task-{name}".lower()
    except IndexError:
        pddl_name = "task"
    domain, static, fluent = b.domain, b.static, b.fluent
    sp = domain.static_predicates
    # the predicates `static` can hold here: those added when declared, and those added anyway
    possible = {p for p in _STATIC_ADDS if p in domain.predicates} | {"has-color", "part-of", "guard"}
    if b.top:
        possible |= {"zero", "succ", "positive"}
    if b.counted:
        possible.add("room-for")
    if b.capped:
        possible.add("inner-within")
    if "anchored" in domain.predicates:
        possible |= {"anchored", "beneath"}
    if "covered" in domain.predicates:
        possible |= {"insource", "flows", "removes", "removes-soaked", "absorbs", "foldable", "cookable", "freezable",
                     "heats-on", "heats-in", "heats-shut", "cools-in", "cools-shut", "attachable", "drapeable",
                     "cooks-into", "pours-full"}
    if possible <= sp and not (_FLUENT_ADDS & sp):
        # the usual domain: every atom put in `static` is of a static predicate, and of those put
        # in `fluent` only the fixed state words can be (no pass over every atom of a large scene);
        # each atom is hashed once, and the union reuses the sets' stored hashes
        static_facts = frozenset(itertools.chain(static, (a for a in b.fixed_states if a[0] in sp)))
        init = static_facts.union(fluent)
    else:
        init = frozenset(itertools.chain(fluent, static))
        static_facts = frozenset(a for a in init if a[0] in sp)
    indexed = Indexed(init, static_facts, b.held, b.home, b.guard if "guard" in sp else {})
    return Problem(pddl_name, b.bundle, b.graph, b.objects, init, static_facts, b.names, b.ids,
                   instruction=instruction, _home=b.home, _indexed=indexed)


__all__ = ["COUNTS", "GOAL_RELATIONS", "PREDICATE_STATES", "Problem", "REGION_SIDES", "STATE_PREDICATES", "compile_graph"]
