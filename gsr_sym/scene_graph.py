"""Scene graphs: objects with categories, attributes, states, parts and optional geometry;
spatial relations between them; and the robot's gripper.

The canonical form keeps one direction per relation, as the paper's cleaning
does: ``A under B`` is stored as ``B ontop A``, ``A contains B`` as ``B inside A``
and ``beside`` once per pair (sorted).  A graph built here is always canonical
and structurally valid: every id resolves, states do not contradict each other,
no object stands on or in two things, and ontop/inside has no cycle.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import MappingProxyType
from typing import Any

from gsr_sym._suggest import did_you_mean
from gsr_sym.errors import SceneGraphError, shown

#: Substance relations (household, after BEHAVIOR's particle systems): ``X covered S`` (dust, a stain,
#: water on X), ``C filled S`` (C full of S), ``C holds S`` (some S in C: BEHAVIOR's ``contains``;
#: ``contains`` here is the inverse of ``inside``), ``T saturated S`` (a rag soaked with S) and
#: ``X insource S`` (X gives S: a sink water, a salt shaker salt).  S is a substance node; none of
#: them locates anything, and a substance may be in any number of them.
SUBSTANCE_RELATIONS = ("covered", "filled", "holds", "saturated", "insource")
#: What hangs on, is draped over or overlaid on what (household, BEHAVIOR's attached, draped, overlaid):
#: ``X attached Y`` (a wreath on a nail), ``X draped Y`` (a cloth over a chair), ``X overlaid Y`` (a sheet
#: on a bed).  They locate nothing either: X stays where it is fixed until it is detached.
FIXING_RELATIONS = ("attached", "draped", "overlaid")
#: Relations a scene graph may use; under and contains are stored as their inverses.
RELATIONS = ("ontop", "inside", "beside", "under", "contains", *SUBSTANCE_RELATIONS, *FIXING_RELATIONS)
INVERSE = {"under": "ontop", "contains": "inside"}
#: Object states, in complementary pairs.
STATE_PAIRS = (("open", "closed"), ("on", "off"), ("empty", "full"), ("folded", "unfolded"), ("cooked", "raw"),
               ("hot", "unheated"), ("frozen", "thawed"), ("real", "future"))
STATES = frozenset(s for pair in STATE_PAIRS for s in pair)
_OPPOSITE = {a: b for a, b in STATE_PAIRS} | {b: a for a, b in STATE_PAIRS}
ID_PATTERN = re.compile(r"[A-Za-z][A-Za-z0-9_\-]*")  # matched whole (fullmatch): no trailing newline
#: Longest id accepted (characters).
MAX_ID = 256
#: Deepest nesting accepted inside ``attributes`` and ``meta`` values.
MAX_VALUE_DEPTH = 32
ROBOT = "robot"

_NODE_KEYS = {"id", "category", "attributes", "states", "parts", "pose", "aabb", "keypoints"}
_GRAPH_KEYS = {"nodes", "edges", "robot", "meta"}


@dataclass(frozen=True, slots=True)
class Pose:
    """A 6-D pose: position (x, y, z) in metres and orientation as a quaternion (x, y, z, w)."""

    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 1.0)


@dataclass(frozen=True, slots=True)
class AABB:
    """An axis-aligned bounding box (the input of the paper's Algorithm 1)."""

    min: tuple[float, float, float]
    max: tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class Node:
    """One object.  ``parts`` lists child nodes (a cabinet's drawers, top to bottom)."""

    id: str
    category: str
    attributes: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))
    states: frozenset[str] = frozenset()
    parts: tuple[str, ...] = ()
    pose: Pose | None = None
    aabb: AABB | None = None
    keypoints: Mapping[str, tuple[float, float, float]] = field(default_factory=lambda: MappingProxyType({}))

    @property
    def color(self) -> str | None:
        c = self.attributes.get("color")
        return c if isinstance(c, str) else None


@dataclass(frozen=True, slots=True, order=True)
class Edge:
    """``source relation target``, e.g. ``red_cube_1 ontop table``."""

    source: str
    relation: str
    target: str

    def __str__(self) -> str:
        return f"{self.source} {self.relation} {self.target}"


@dataclass(frozen=True, eq=False)
class SceneGraph:
    """An immutable, canonical, validated scene graph.  Build with :func:`scene_graph`
    or :func:`from_dict`; derive new graphs with :meth:`with_`."""

    nodes: tuple[Node, ...]
    edges: tuple[Edge, ...]
    holding: str | None = None
    meta: Mapping[str, Any] = field(default_factory=lambda: MappingProxyType({}))
    #: id -> position in ``nodes``
    _index: dict[str, int] = field(default_factory=dict, repr=False, compare=False)
    #: per node position: its first ontop/inside edge and the position of that edge's target (-1:
    #: none); made by :func:`scene_graph` as it checks the edges, else on first use (:meth:`_located`)
    _support: list[Edge | None] | None = field(default=None, repr=False, compare=False)
    _up: list[int] | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "_index", {n.id: i for i, n in enumerate(self.nodes)})

    # -- access -------------------------------------------------------------
    def node(self, node_id: str) -> Node:
        try:
            return self.nodes[self._index[node_id]]
        except KeyError:
            raise SceneGraphError(f"no node '{node_id}'{did_you_mean(node_id, self._index)}") from None

    def __contains__(self, node_id: object) -> bool:
        return node_id in self._index

    def _located(self) -> tuple[list[Edge | None], list[int]]:
        """Per node position: its first ontop/inside edge, and that edge's target's position (-1:
        none).  Lists in node order, so that the compiler reads a node's place without hashing its
        id again."""
        if self._support is None or self._up is None:
            support: list[Edge | None] = [None] * len(self.nodes)
            up = [-1] * len(self.nodes)
            get = self._index.get
            for e in self.edges:
                if e.relation == "ontop" or e.relation == "inside":
                    s, t = get(e.source), get(e.target)
                    if s is not None and t is not None and support[s] is None:
                        support[s], up[s] = e, t
            object.__setattr__(self, "_support", support)
            object.__setattr__(self, "_up", up)
        return self._support, self._up  # type: ignore[return-value]

    @property
    def ids(self) -> tuple[str, ...]:
        return tuple(n.id for n in self.nodes)

    def parent_of(self, node_id: str) -> str | None:
        """The node whose ``parts`` list ``node_id`` (a drawer's cabinet)."""
        for n in self.nodes:
            if node_id in n.parts:
                return n.id
        return None

    def support_of(self, node_id: str) -> Edge | None:
        """The ontop or inside edge locating ``node_id``, if any."""
        i = self._index.get(node_id)
        return None if i is None else self._located()[0][i]

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SceneGraph):
            return NotImplemented
        return (sorted(self.nodes, key=_node_key) == sorted(other.nodes, key=_node_key)
                and set(self.edges) == set(other.edges) and self.holding == other.holding)

    def __hash__(self) -> int:
        return hash((frozenset(self.edges), frozenset(n.id for n in self.nodes), self.holding))

    def with_(self, *, nodes: Iterable[Node] | None = None, edges: Iterable[Edge] | None = None,
              holding: str | None | type[...] = ...) -> "SceneGraph":
        """A new graph with some parts replaced (validated and canonicalised again)."""
        return scene_graph(self.nodes if nodes is None else nodes, self.edges if edges is None else edges,
                           self.holding if holding is ... else holding, meta=self.meta)  # type: ignore[arg-type]

    # -- I/O ----------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {"nodes": [_node_to_dict(n) for n in self.nodes],
                               "edges": [{"source": e.source, "relation": e.relation, "target": e.target}
                                         for e in self.edges],
                               "robot": {"holding": self.holding}}
        if self.meta:
            out["meta"] = dict(self.meta)
        return out

    def to_json(self, *, indent: int | None = 2) -> str:
        return json.dumps(self.to_dict(), indent=indent, sort_keys=False)

    def save(self, path: str | Path) -> None:
        """Write the graph as JSON atomically (a half-written file never appears)."""
        from gsr_sym._io import write_atomic

        write_atomic(path, self.to_json() + "\n")


def _node_key(n: Node) -> tuple:
    return (n.id, n.category, sorted(n.states), n.parts, sorted(n.attributes.items(), key=str), n.pose, n.aabb,
            sorted(n.keypoints.items()))


def _node_to_dict(n: Node) -> dict[str, Any]:
    d: dict[str, Any] = {"id": n.id, "category": n.category}
    if n.attributes:
        d["attributes"] = dict(n.attributes)
    if n.states:
        d["states"] = sorted(n.states)
    if n.parts:
        d["parts"] = list(n.parts)
    if n.pose is not None:
        d["pose"] = {"position": list(n.pose.position), "orientation": list(n.pose.orientation)}
    if n.aabb is not None:
        d["aabb"] = {"min": list(n.aabb.min), "max": list(n.aabb.max)}
    if n.keypoints:
        d["keypoints"] = {k: list(v) for k, v in n.keypoints.items()}
    return d


# -- construction and validation -----------------------------------------------

def canonical_edge(source: str, relation: str, target: str) -> Edge:
    """One direction per relation: under -> ontop, contains -> inside, beside sorted."""
    if relation in INVERSE:
        return Edge(target, INVERSE[relation], source)
    if relation == "beside" and target < source:
        return Edge(target, relation, source)
    return Edge(source, relation, target)


def scene_graph(nodes: Iterable[Node], edges: Iterable[Edge], holding: str | None = None, *,
                meta: Mapping[str, Any] | None = None) -> SceneGraph:
    """Build a canonical graph and check it.

    Raises:
        SceneGraphError: listing every structural or consistency problem,
            each naming the node or edge at fault.
    """
    nodes = tuple(nodes)
    problems: list[str] = []
    index: dict[str, int] = {n.id: i for i, n in enumerate(nodes)}  # the last node of an id, as before
    if len(index) < len(nodes):  # an id used twice: name each repeat, in order
        once: set[str] = set()
        for n in nodes:
            if n.id in once:
                problems.append(f"node '{shown(n.id)}': id used twice")
            once.add(n.id)
    # Each edge once, in its canonical direction and first-seen order.  An object's first
    # ontop/inside edge is kept in `support` (by the object's position in `nodes`, with its
    # target's position in `up`), which the consistency checks read too; a repeat of it is dropped
    # there, and only the rest (beside edges, an object's further locations, edges naming no node)
    # go through a set of (source, relation, target) keys.
    canonical: list[Edge] = []
    support: list[Edge | None] = [None] * len(nodes)
    up = [-1] * len(nodes)
    seen: set[tuple[str, str, str]] = set()
    further: list[str] = []  # the objects with a second location (an error, listed below)
    keep, get = canonical.append, index.get
    for e in edges:
        rel = e.relation
        if rel not in RELATIONS:
            problems.append(f"edge '{_e(e)}': unknown relation '{shown(rel)}'"
                            f"{_hint(problems, rel, RELATIONS)}")
            continue
        src, tgt = e.source, e.target
        at, to = get(src), get(tgt)
        if at is None:
            problems.append(f"edge '{_e(e)}': no node '{shown(src)}'{_hint(problems, src, index)}")
        if to is None:
            problems.append(f"edge '{_e(e)}': no node '{shown(tgt)}'{_hint(problems, tgt, index)}")
        if src == tgt:
            problems.append(f"edge '{_e(e)}': relates a node to itself")
        locates = True
        if rel == "ontop" or rel == "inside":
            c = e  # already in its canonical direction: kept, not rebuilt
        else:
            c = canonical_edge(src, rel, tgt)
            if rel in INVERSE:  # under/contains: the target is the object located
                at, to = to, at
            else:  # beside and the substance relations locate nothing
                locates = False
        if locates and at is not None and to is not None:
            had = support[at]
            if had is None:
                support[at], up[at] = c, to
                keep(c)
                continue
            if had.relation == c.relation and had.target == c.target:
                continue  # the object's first location, again
            further.append(c.source)
        key = (c.source, c.relation, c.target)
        if key not in seen:
            seen.add(key)
            keep(c)
    problems += consistency_problems(nodes, index, canonical, holding, support, up, further)
    if problems:
        raise SceneGraphError(_listing(problems))
    return _graph(tuple(canonical), nodes, holding, MappingProxyType(dict(meta or {})), index, support, up)


def _graph(edges: tuple[Edge, ...], nodes: tuple[Node, ...], holding: str | None, meta: Mapping[str, Any],
           index: dict[str, int], support: list[Edge | None], up: list[int]) -> SceneGraph:
    """A checked graph with the index and locations :func:`scene_graph` made (not made again)."""
    g = object.__new__(SceneGraph)
    for name, value in (("nodes", nodes), ("edges", edges), ("holding", holding), ("meta", meta), ("_index", index),
                        ("_support", support), ("_up", up)):
        object.__setattr__(g, name, value)
    return g


_LISTED = 20


def _hint(problems: list[str], name: str, pool) -> str:
    """A suggestion for a problem that will be listed (past the listing's length, none is computed)."""
    return did_you_mean(name, pool) if len(problems) < _LISTED else ""


def _e(e: Edge) -> str:
    return shown(str(e))


def _listing(problems: list[str], limit: int = _LISTED) -> str:
    head = problems[:limit]
    more = f"\n  … and {len(problems) - limit} more" if len(problems) > limit else ""
    if len(head) == 1:
        return head[0]
    return f"{len(problems)} problems in the scene graph:\n  " + "\n  ".join(head) + more


def consistency_problems(nodes: Sequence[Node], index: Mapping[str, int], edges: Sequence[Edge],
                         holding: str | None, support: Sequence[Edge | None], up: Sequence[int],
                         further: Iterable[str]) -> list[str]:
    """Physical-consistency problems of canonical ``edges`` (empty when consistent).  ``index``
    maps each id to its node's position; ``support`` and ``up`` give, per position, the node's
    first ontop/inside edge and its target's position (-1: none); ``further`` lists the objects
    with another (all as :func:`scene_graph` gathers them)."""
    problems: list[str] = []
    owners: dict[str, list[str]] = {}
    for n in (nodes if len(index) == len(nodes) else [nodes[i] for i in index.values()]):
        if n.states:
            for s in sorted(n.states):
                if s not in STATES:
                    problems.append(f"node '{shown(n.id)}': unknown state '{shown(s)}'{_hint(problems, s, STATES)}")
                elif _OPPOSITE[s] in n.states and s < _OPPOSITE[s]:
                    problems.append(f"node '{shown(n.id)}': states '{s}' and '{_OPPOSITE[s]}' contradict each other")
        for p in n.parts:
            if p not in index:
                problems.append(f"node '{shown(n.id)}': part '{shown(p)}' is not a node{_hint(problems, p, index)}")
            elif p == n.id:
                problems.append(f"node '{shown(n.id)}': is a part of itself")
            owners.setdefault(p, []).append(n.id)
    for p, own in owners.items():
        if len(own) > 1:
            problems.append(f"node '{shown(p)}': is a part of {len(own)} objects ({shown(', '.join(own))})")
    multi = set(further)  # the objects with more than one ontop/inside edge
    more: dict[str, list[Edge]] = {}  # all their ontop/inside edges (a second pass, only if any)
    if multi:
        for e in edges:
            if e.source in multi and e.relation in ("ontop", "inside"):
                more.setdefault(e.source, []).append(e)
    for obj, es in more.items():
        inside = [e.target for e in es if e.relation == "inside"]
        ontop = [e.target for e in es if e.relation == "ontop"]
        if len(inside) > 1:
            problems.append(f"node '{shown(obj)}': inside {len(inside)} containers ({shown(', '.join(inside))})")
        if len(ontop) > 1:
            problems.append(f"node '{shown(obj)}': on top of {len(ontop)} objects ({shown(', '.join(ontop))})")
        if inside and ontop:
            problems.append(f"node '{shown(obj)}': both inside {shown(inside[0])} and on top of {shown(ontop[0])}")
    if holding is not None:
        h = index.get(holding)
        if h is None:
            problems.append(f"robot: holds '{shown(holding)}', which is not a node{_hint(problems, holding, index)}")
        elif (e := support[h]) is not None:
            problems.append(f"robot: holds '{shown(holding)}', which is also {e.relation} {shown(e.target)}")
    # cycles: each object has one support (and each part one owner), so one walk per chain finds them all
    for cycle in _cycles(up):
        problems.append("ontop/inside cycle: " + _chain([nodes[i].id for i in cycle]))
    owner = {p: own[0] for p, own in owners.items() if p in index}
    if owner:
        pos = {p: i for i, p in enumerate(owner)}
        names = list(owner)
        for cycle in _cycles([pos.get(owner[p], -1) for p in names]):
            if len(cycle) > 1:  # a node that is its own part is reported above
                problems.append("parts cycle: " + _chain([names[i] for i in cycle][::-1]) +
                                " (each has the next as a part)")
    return problems


def _chain(cycle: list[str]) -> str:
    k = cycle.index(min(cycle))  # start at the smallest id: the same text whatever the input order
    cycle = cycle[k:] + cycle[:k]
    text = " -> ".join([*cycle, cycle[0]]) if len(cycle) <= 8 else \
        " -> ".join([*cycle[:4], f"… ({len(cycle) - 6} more)", *cycle[-2:], cycle[0]])
    return shown(text, 400)


def _cycles(up: Sequence[int]) -> list[list[int]]:
    """The cycles of a functional graph on positions 0 … n-1 (``up[i]`` is i's one parent, -1 for
    none), each as its positions in walk order, in linear time and without hashing."""
    walk_of = [0] * len(up)  # position -> the walk that reached it first (walks count from 1)
    out: list[list[int]] = []
    for start in range(len(up)):
        if walk_of[start] or up[start] < 0:
            continue
        walk = walk_of[start] = start + 1
        path = [start]
        cur = up[start]
        while True:
            w = walk_of[cur]
            if w:
                if w == walk:  # this walk came back to itself: a cycle
                    out.append(path[path.index(cur):])
                break
            nxt = up[cur]
            if nxt < 0:  # a root (nothing under it)
                break
            walk_of[cur] = walk
            path.append(cur)
            cur = nxt
    return out


# -- JSON ------------------------------------------------------------------------

def _vec(value: Any, n: int, where: str) -> tuple[float, ...]:
    if not isinstance(value, (list, tuple)) or len(value) != n or not all(_finite(x) for x in value):
        raise SceneGraphError(f"expected a list of {n} finite numbers, got {_short(value)}", where=where)
    return tuple(float(x) for x in value)


def _finite(x: Any) -> bool:
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        return False
    try:
        return math.isfinite(x) and abs(x) < 1e300
    except OverflowError:  # an int too large for a float
        return False


def _short(value: Any) -> str:
    if isinstance(value, str):
        return repr(shown(value, 57))
    if isinstance(value, (dict, list)) and len(value) > 8:
        return f"{'a list' if isinstance(value, list) else 'an object'} of {len(value)} items"
    try:
        text = json.dumps(value)
    except (ValueError, TypeError, RecursionError):
        text = type(value).__name__
    return shown(text, 60)


def _check_keys(d: Mapping, allowed: set[str], where: str) -> None:
    for k in d:
        if k not in allowed:
            raise SceneGraphError(f"unknown field '{shown(str(k))}'{did_you_mean(str(k), allowed)}", where=where)


def _check_depth(value: Any, where: str, limit: int = MAX_VALUE_DEPTH) -> None:
    """Refuse free-form values nested deeper than ``limit`` (an iterative walk: no recursion)."""
    stack = [(value, 0)]
    while stack:
        v, depth = stack.pop()
        if isinstance(v, (dict, list)):
            if depth >= limit:
                raise SceneGraphError(f"nested more than {limit} levels deep", where=where)
            stack.extend((x, depth + 1) for x in (v.values() if isinstance(v, dict) else v))


_SIMPLE_KEYS = frozenset({"id", "category", "attributes", "states", "parts"})
_EMPTY_MAP: Mapping[str, Any] = MappingProxyType({})
#: one empty state set for every node without states (each frozenset() is a new 200-byte object)
_NO_STATES: frozenset[str] = frozenset()


def _simple_node(d: Any) -> Node | None:
    """The common node (id, category, flat attributes, states, parts) checked in a few operations;
    None sends it to :func:`node_from_dict`, which checks it in full and names any fault."""
    if type(d) is not dict or not d.keys() <= _SIMPLE_KEYS:
        return None
    nid, cat = d.get("id"), d.get("category")
    if type(nid) is not str or type(cat) is not str or not cat or len(nid) > MAX_ID or not ID_PATTERN.fullmatch(nid):
        return None
    attrs = d.get("attributes")
    if attrs is not None and (type(attrs) is not dict
                              or not all(type(v) in (str, int, float, bool) for v in attrs.values())):
        return None
    states = d.get("states", ())
    parts = d.get("parts", ())
    if type(states) not in (list, tuple) or type(parts) not in (list, tuple) \
            or not all(type(x) is str for x in states) or not all(type(x) is str for x in parts):
        return None
    return Node(nid, cat, MappingProxyType(dict(attrs)) if attrs else _EMPTY_MAP,
                frozenset(states) if states else _NO_STATES, tuple(parts),
                None, None, _EMPTY_MAP)


def node_from_dict(d: Any, where: str) -> Node:
    if not isinstance(d, dict):
        raise SceneGraphError(f"a node must be an object, got {_short(d)}", where=where)
    _check_keys(d, _NODE_KEYS, where)
    for key in ("id", "category"):
        if key not in d:
            raise SceneGraphError(f"missing field '{key}'", where=where)
        if not isinstance(d[key], str) or not d[key]:
            raise SceneGraphError(f"'{key}' must be a non-empty string, got {_short(d[key])}", where=where)
    nid = d["id"]
    where = f"{where} ('{shown(nid, 60)}')"
    if len(nid) > MAX_ID:
        raise SceneGraphError(f"id of {len(nid)} characters; the limit is {MAX_ID}", where=where)
    if not ID_PATTERN.fullmatch(nid):
        raise SceneGraphError(f"id '{shown(nid)}' is not a valid name: use letters, digits, '_' or '-', "
                              "starting with a letter (no spaces, parentheses or line breaks)", where=where)
    attrs = d.get("attributes", {})
    if not isinstance(attrs, dict):
        raise SceneGraphError("'attributes' must be an object", where=where)
    if attrs:
        _check_depth(attrs, f"{where}.attributes")
    states = d.get("states", [])
    if not isinstance(states, list) or not all(isinstance(s, str) for s in states):
        raise SceneGraphError("'states' must be a list of strings", where=where)
    parts = d.get("parts", [])
    if not isinstance(parts, list) or not all(isinstance(p, str) for p in parts):
        raise SceneGraphError("'parts' must be a list of node ids", where=where)
    pose = None
    if d.get("pose") is not None:
        pd = d["pose"]
        if not isinstance(pd, dict) or "position" not in pd:
            raise SceneGraphError("'pose' must be {'position': [x, y, z], 'orientation': [x, y, z, w]}", where=where)
        _check_keys(pd, {"position", "orientation"}, f"{where}.pose")
        pose = Pose(_vec(pd["position"], 3, f"{where}.pose.position"),  # type: ignore[arg-type]
                    _vec(pd.get("orientation", [0, 0, 0, 1]), 4, f"{where}.pose.orientation"))  # type: ignore[arg-type]
    aabb = None
    if d.get("aabb") is not None:
        ad = d["aabb"]
        if not isinstance(ad, dict) or set(ad) != {"min", "max"}:
            raise SceneGraphError("'aabb' must be {'min': [x, y, z], 'max': [x, y, z]}", where=where)
        lo, hi = _vec(ad["min"], 3, f"{where}.aabb.min"), _vec(ad["max"], 3, f"{where}.aabb.max")
        if any(a > b for a, b in zip(lo, hi)):
            raise SceneGraphError("'aabb' has min above max", where=where)
        aabb = AABB(lo, hi)  # type: ignore[arg-type]
    kps = d.get("keypoints", {})
    if not isinstance(kps, dict):
        raise SceneGraphError("'keypoints' must be an object of name -> [x, y, z]", where=where)
    keypoints = {str(k): _vec(v, 3, f"{where}.keypoints.{shown(str(k), 60)}") for k, v in kps.items()}
    return Node(nid, d["category"], MappingProxyType(dict(attrs)), frozenset(states), tuple(parts), pose, aabb,
                MappingProxyType(keypoints))  # type: ignore[arg-type]


def _edge_from_json(e: Any, where: str) -> Edge:
    if isinstance(e, (list, tuple)) and len(e) == 3 and all(isinstance(x, str) for x in e):
        return Edge(e[0], e[1], e[2])
    if isinstance(e, dict):
        _check_keys(e, {"source", "relation", "target"}, where)
        missing = [k for k in ("source", "relation", "target") if k not in e]
        if missing:
            raise SceneGraphError(f"missing field '{missing[0]}'", where=where)
        if not all(isinstance(e[k], str) for k in ("source", "relation", "target")):
            raise SceneGraphError("source, relation and target must be strings", where=where)
        return Edge(e["source"], e["relation"], e["target"])
    raise SceneGraphError(f"an edge is {{'source', 'relation', 'target'}} or a [source, relation, target] "
                          f"triple, got {_short(e)}", where=where)


def from_dict(data: Any, *, source: str = "scene graph") -> SceneGraph:
    """Read a scene graph from its JSON form (see docs/scene-graph.md).

    The robot's state is ``{"robot": {"holding": ID or null}}``; an edge
    ``robot holding ID`` is read the same way.

    Raises:
        SceneGraphError: naming the field, node or edge at fault.
    """
    if not isinstance(data, dict):
        raise SceneGraphError(f"expected a JSON object with 'nodes' and 'edges', got {_short(data)}", where=source)
    _check_keys(data, _GRAPH_KEYS, source)
    if "nodes" not in data:
        raise SceneGraphError("missing field 'nodes'", where=source)
    if not isinstance(data["nodes"], list):
        raise SceneGraphError("'nodes' must be a list", where=source)
    from gsr_sym._io import paused_gc

    with paused_gc(len(data["nodes"])):
        return _from_dict(data, source)


def _from_dict(data: dict, source: str) -> SceneGraph:
    nodes = [_simple_node(n) or node_from_dict(n, f"{source}: nodes[{i}]") for i, n in enumerate(data["nodes"])]
    raw_edges = data.get("edges", [])
    if not isinstance(raw_edges, list):
        raise SceneGraphError("'edges' must be a list", where=source)
    edges: list[Edge] = []
    holding: list[str] = []
    for i, e in enumerate(raw_edges):
        # the usual [source, relation, target] triple read here; anything else, with the place named
        edge = Edge(e[0], e[1], e[2]) if type(e) is list and len(e) == 3 and type(e[0]) is str \
            and type(e[1]) is str and type(e[2]) is str else _edge_from_json(e, f"{source}: edges[{i}]")
        if edge.source == ROBOT and edge.relation == "holding":
            holding.append(edge.target)
        else:
            edges.append(edge)
    robot = data.get("robot", {})
    if robot is None:
        robot = {}
    if not isinstance(robot, dict):
        raise SceneGraphError("'robot' must be an object like {'holding': null}", where=source)
    _check_keys(robot, {"holding"}, f"{source}: robot")
    held = robot.get("holding")
    if isinstance(held, list):
        if not all(isinstance(h, str) for h in held):
            raise SceneGraphError("'holding' must be a node id, a list of ids, or null", where=f"{source}: robot")
        holding += held
    elif held is not None:
        if not isinstance(held, str):
            raise SceneGraphError("'holding' must be a node id or null", where=f"{source}: robot")
        holding.append(held)
    holding = list(dict.fromkeys(holding))
    if len(holding) > 1:
        raise SceneGraphError(f"robot: holds {len(holding)} things ({shown(', '.join(holding))}); it has one gripper",
                              where=source)
    meta = data.get("meta", {})
    if not isinstance(meta, dict):
        raise SceneGraphError("'meta' must be an object", where=source)
    if meta:
        _check_depth(meta, f"{source}: meta")
    try:
        return scene_graph(nodes, edges, holding[0] if holding else None, meta=meta)
    except SceneGraphError as exc:
        raise SceneGraphError(exc.message, where=source) from None


def read_json(path: str | Path, *, max_bytes: int | None = None) -> Any:
    """The JSON value of a file (a bounded read of a regular file; strict JSON, see :mod:`gsr_sym._io`).

    Raises:
        SceneGraphError: for an unreadable, oversized or non-UTF-8 file, or bad JSON
            (with line and column, or the path of a duplicate key or an absurd number).
    """
    from gsr_sym._io import read_json as _read

    return _read(path, cap=max_bytes, error=SceneGraphError)


def load(path: str | Path, *, max_bytes: int | None = None) -> SceneGraph:
    """Read a scene-graph JSON file.

    Raises:
        SceneGraphError: for an unreadable file, bad JSON (with line and column)
            or any problem :func:`from_dict` finds.
    """
    return from_dict(read_json(path, max_bytes=max_bytes), source=shown(str(path)))


# -- cleaning (the paper's structural normalisation) ---------------------------------

@dataclass(frozen=True, slots=True)
class CleanReport:
    """What :func:`clean` changed: every mismatch it found, in words."""

    flipped: tuple[str, ...]          # under/contains edges stored as their inverse
    duplicates: tuple[str, ...]       # an edge given twice (also as both directions)
    dangling: tuple[str, ...]         # edges that named an undeclared node (dropped)
    isolated: tuple[str, ...]         # nodes in no edge, no part list and not held

    @property
    def changed(self) -> bool:
        return bool(self.flipped or self.duplicates or self.dangling)


def clean(data: Mapping[str, Any], *, source: str = "scene graph") -> tuple[SceneGraph, CleanReport]:
    """Normalise a raw graph as the paper's data cleaning does and report every mismatch.

    Unlike :func:`from_dict`, edges naming undeclared nodes are dropped (and
    reported) rather than refused, and redundant bidirectional labels are
    merged.  Consistency problems are still errors.
    """
    if not isinstance(data, Mapping) or not isinstance(data.get("nodes"), list):
        raise SceneGraphError("expected an object with a 'nodes' list", where=source)
    ids = {n.get("id") for n in data["nodes"] if isinstance(n, dict) and isinstance(n.get("id"), str)}
    raw_edges = data.get("edges", []) or []
    if not isinstance(raw_edges, list):
        raise SceneGraphError("'edges' must be a list", where=source)
    flipped, dups, dangling, kept = [], [], [], []
    seen: set[Edge] = set()
    for i, raw in enumerate(raw_edges):
        e = _edge_from_json(raw, f"{source}: edges[{i}]")
        if e.source == ROBOT:
            kept.append(raw)
            continue
        if e.source not in ids or e.target not in ids:
            dangling.append(str(e))
            continue
        c = canonical_edge(e.source, e.relation, e.target) if e.relation in RELATIONS else e
        if c != e and e.relation != "beside":
            flipped.append(f"{e} -> {c}")
        if c in seen:
            dups.append(str(e))
            continue
        seen.add(c)
        kept.append([c.source, c.relation, c.target])
    graph = from_dict({**data, "edges": kept}, source=source)
    used = {x for e in graph.edges for x in (e.source, e.target)} | {p for n in graph.nodes for p in n.parts}
    used |= {n.id for n in graph.nodes if n.parts} | ({graph.holding} if graph.holding else set())
    isolated = tuple(n.id for n in graph.nodes if n.id not in used)
    return graph, CleanReport(tuple(flipped), tuple(dups), tuple(dangling), isolated)
