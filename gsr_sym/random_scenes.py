"""Seeded random scene graphs, goals and plans over the gsr taxonomy (for tests and benchmarks).

Every scene is consistent and compiles with :func:`gsr_sym.compile.compile_graph`:

- furniture surfaces (a table always, sometimes a floor, a counter, a shelf;
  tables may stand on the floor), unlimited room on each;
- a cabinet with 1-3 drawers (``cabinet.parts`` lists them top to bottom),
  each drawer open or closed;
- appliances, on or off (and open or closed when they have a door), some
  standing on a surface;
- boxes, open or closed, on surfaces or stacked on closed boxes;
- items on surfaces, stacked on support items or closed boxes (one thing on
  each), or -- packable ones only -- inside open or closed boxes, drawers,
  bowls and appliances.  Nothing is ever stacked on something inside a
  container (the compiler refuses that);
- optionally the robot holds one movable object (nothing on it);
- colours from the taxonomy's palette, a few ``beside`` edges, ``full`` /
  ``empty`` states on some items, and now and then a capitalised id (PDDL
  names are lowercase, so this exercises the name mapping).

All randomness comes from ``random.Random(seed)``: the same arguments give
the same output.
"""

from __future__ import annotations

import random
from collections.abc import Sequence

from gsr_sym.compile import Problem
from gsr_sym.resources import resolve_domain
from gsr_sym.scene_graph import Edge, Node, SceneGraph, scene_graph
from gsr_sym.taxonomy import Category, Taxonomy
from gsr_sym.verify import Verifier

#: The language verbs random plans use (``END`` is never generated).
PLAN_VERBS = ("pick", "place on", "place inside", "open", "close", "turn on", "turn off")


def _taxonomy() -> Taxonomy:
    return resolve_domain("gsr").taxonomy


class _Builder:
    """Collects nodes and edges and tracks what may still receive things."""

    def __init__(self, rng: random.Random, tax: Taxonomy) -> None:
        self.rng = rng
        self.tax = tax
        self.nodes: list[Node] = []
        self.cats: dict[str, Category] = {}
        self.edges: list[Edge] = []
        self.counter = 0
        self.topped: set[str] = set()     # something stands on it
        self.contained: set[str] = set()  # it is inside a container
        self.states: dict[str, set[str]] = {}

    def new_id(self, base: str, color: str | None = None) -> str:
        """``red_cube_3``: colour, category, a running number; now and then capitalised."""
        self.counter += 1
        nid = f"{color}_{base}_{self.counter}" if color else f"{base}_{self.counter}"
        return nid[0].upper() + nid[1:] if self.rng.random() < 0.08 else nid

    def color(self, p: float = 1.0) -> str | None:
        return self.rng.choice(self.tax.colors) if self.tax.colors and self.rng.random() < p else None

    def add(self, nid: str | None, cat: str, *, color: str | None = None, states: Sequence[str] = (),
            parts: Sequence[str] = ()) -> str:
        """Add a node (``nid`` None: a fresh id from the colour and the category)."""
        nid = nid if nid is not None else self.new_id(cat, color)
        attrs = {"color": color} if color else {}
        self.nodes.append(Node(nid, cat, attrs, frozenset(states), tuple(parts)))
        self.cats[nid] = self.tax.categories[cat]
        return nid

    def edge(self, source: str, relation: str, target: str) -> None:
        self.edges.append(Edge(source, relation, target))
        if relation == "ontop":
            self.topped.add(target)
        elif relation == "inside":
            self.contained.add(source)


def random_scene(seed: int, n_objects: int = 12) -> SceneGraph:
    """A random consistent scene graph of exactly ``n_objects`` nodes (at least 1).

    Raises:
        ValueError: ``n_objects`` < 1.
    """
    if n_objects < 1:
        raise ValueError(f"n_objects must be >= 1, got {n_objects}")
    rng = random.Random(seed)
    tax = _taxonomy()
    cats = tax.categories
    b = _Builder(rng, tax)
    left = n_objects

    def take(k: int = 1) -> bool:
        nonlocal left
        if left < k:
            return False
        left -= k
        return True

    # furniture surfaces
    surfaces: list[str] = []
    take()
    surfaces.append(b.add("table" if rng.random() < 0.5 else None, "table", color=b.color(0.3)))
    floor = None
    if left >= 4 and rng.random() < 0.5 and take():
        floor = b.add("floor", "floor")
        surfaces.append(floor)
    extra = [c for c in ("counter", "shelf") if c in cats]
    if left >= 6 and extra and rng.random() < 0.4 and take():
        c = rng.choice(extra)
        surfaces.append(b.add(None, c, color=b.color(0.3)))
    if floor is not None:
        for s in surfaces:
            if s != floor and rng.random() < 0.5:
                b.edge(s, "ontop", floor)

    # a cabinet with 1-3 drawers, top first
    containers: list[str] = []  # things that can hold packable items inside
    if left >= 3 and "cabinet" in cats and "drawer" in cats and rng.random() < 0.85:
        k = rng.randint(1, min(3, left - 1))
        take(k + 1)
        cab = b.new_id("cabinet")
        drawers = [f"{cab}_drawer_{i}" for i in ("top", "middle", "bottom")[:k]] if k > 1 else [f"{cab}_drawer"]
        b.add(cab, "cabinet", color=b.color(0.3), parts=drawers)
        surfaces.append(cab)
        for d in drawers:
            b.add(d, "drawer", states=[rng.choice(("open", "closed"))])
            containers.append(d)

    # appliances
    appliances = [c for c, cat in cats.items() if cat.switchable]
    n_app = rng.choice((0, 0, 1, 1, 2)) if left >= 4 and appliances else 0
    for _ in range(n_app):
        if not take():
            break
        c = rng.choice(appliances)
        states = [rng.choice(("on", "off"))]
        if cats[c].openable:
            states.append(rng.choice(("open", "closed")))
        a = b.add(None, c, color=b.color(0.5), states=states)
        if rng.random() < 0.5:
            b.edge(a, "ontop", rng.choice(surfaces))
        if cats[c].container:
            containers.append(a)

    # movable objects: boxes and items
    items = sorted(c for c, cat in cats.items() if cat.kind == "item")
    boxes = sorted(c for c, cat in cats.items() if cat.kind == "box")
    n_box = rng.randint(0, min(3, left // 3)) if boxes and left >= 2 else 0
    movables: list[str] = []
    for _ in range(n_box):
        if not take():
            break
        c = rng.choice(boxes)
        movables.append(b.add(None, c, color=b.color(0.9), states=[rng.choice(("open", "closed"))]))
    while take():
        c = rng.choice(items)
        states = [rng.choice(("full", "empty"))] if c in ("mug", "bottle", "bowl") and rng.random() < 0.3 else []
        movables.append(b.add(None, c, color=b.color(0.9), states=states))

    held = None
    if movables and rng.random() < 0.3:
        held = rng.choice(movables)
    order = [m for m in movables if m != held]
    rng.shuffle(order)
    # boxes go first so items can go into and onto them
    order.sort(key=lambda m: b.cats[m].kind != "box")
    placed: list[str] = []
    for m in order:
        cat = b.cats[m]
        opts: list[tuple[float, str, str]] = [(4.0, "ontop", s) for s in surfaces]
        for t in placed:
            tc = b.cats[t]
            free = t not in b.topped and t not in b.contained
            if free and tc.support and tc.kind == "item":
                opts.append((2.0, "ontop", t))
            if free and tc.kind == "box" and "closed" in _states(b, t):
                opts.append((2.0, "ontop", t))
            if cat.packable and tc.container and t not in b.contained:
                opts.append((3.0, "inside", t))
        if cat.packable:
            opts += [(3.0, "inside", c) for c in containers]
        weights = [w for w, _, _ in opts]
        _, rel, target = rng.choices(opts, weights=weights)[0]
        b.edge(m, rel, target)
        placed.append(m)

    # a few beside edges between things on the same support
    by_support: dict[str, list[str]] = {}
    for e in b.edges:
        if e.relation == "ontop":
            by_support.setdefault(e.target, []).append(e.source)
    groups = [g for g in by_support.values() if len(g) >= 2]
    for _ in range(rng.randint(0, 2) if groups else 0):
        x, y = rng.sample(rng.choice(groups), 2)
        b.edges.append(Edge(x, "beside", y))

    return scene_graph(b.nodes, b.edges, held, meta={"generator": "gsr_sym.random_scenes", "seed": seed})


def _states(b: _Builder, nid: str) -> frozenset[str]:
    return next(n.states for n in b.nodes if n.id == nid)


def random_goal(graph: SceneGraph, seed: int) -> str:
    """A PDDL conjunction of 1-3 ``ontop`` / ``inside`` / ``opened`` atoms over ``graph``'s ids.

    Some atoms hold in the graph already, so the goal is sometimes satisfied.
    Returns ``(and)`` when the graph offers no atom of these kinds.
    """
    rng = random.Random(seed)
    cats = _taxonomy().categories
    nodes = list(graph.nodes)
    cat = {n.id: cats[n.category] for n in nodes}
    movable = [n.id for n in nodes if cat[n.id].movable]
    packable = [x for x in movable if cat[x].packable]
    supports = [n.id for n in nodes if cat[n.id].support or cat[n.id].kind == "box"]
    containers = [n.id for n in nodes if cat[n.id].container]
    openable = [n.id for n in nodes if cat[n.id].openable]
    true_now = [f"({e.relation} {e.source} {e.target})" for e in graph.edges if e.relation in ("ontop", "inside")]
    true_now += [f"(opened {n.id})" for n in nodes if "open" in n.states]
    atoms: list[str] = []
    for _ in range(rng.randint(1, 3)):
        if true_now and rng.random() < 0.4:
            atoms.append(rng.choice(true_now))
            continue
        kinds = [k for k, ok in (("ontop", movable and supports), ("inside", packable and containers),
                                 ("opened", openable)) if ok]
        if not kinds:
            continue
        k = rng.choice(kinds)
        if k == "ontop":
            x = rng.choice(movable)
            s = rng.choice([s for s in supports if s != x] or supports)
            if s != x:
                atoms.append(f"(ontop {x} {s})")
        elif k == "inside":
            atoms.append(f"(inside {rng.choice(packable)} {rng.choice(containers)})")
        else:
            atoms.append(f"(opened {rng.choice(openable)})")
    atoms = list(dict.fromkeys(atoms))
    return f"(and {' '.join(atoms)})" if atoms else "(and)"


_JUNK = ("hmm, let me think", "I would like to tidy up", "???", "", "Action: look around carefully")
_UNKNOWN_VERBS = ("push", "pour", "wipe", "lift", "throw")


def _affords(cat: Category, verb: str) -> bool:
    """Whether ``verb`` suits an object of category ``cat`` at all."""
    if verb == "pick":
        return cat.movable
    if verb == "place on":
        return cat.support or cat.kind == "box"
    if verb == "place inside":
        return cat.container
    if verb in ("open", "close"):
        return cat.openable
    return cat.switchable


def _random_command(rng: random.Random, problem: Problem) -> str:
    """One random command: mostly 'verb id' (often inapplicable), sometimes malformed."""
    ids = list(problem.graph.ids)
    x, y = rng.choice(ids), rng.choice(ids)
    r = rng.random()
    if r < 0.30:  # the verb fits the object's kind: inapplicable, if at all, because of the state
        verb = rng.choice(PLAN_VERBS)
        fits = [i for i in ids if _affords(problem.category(problem.ids[i]), verb)]
        return f"{verb} {rng.choice(fits or ids)}"
    if r < 0.50:
        return f"{rng.choice(PLAN_VERBS)} {x}"
    if r < 0.58:
        return f"place {x} {rng.choice(('on', 'inside'))} {y}"
    if r < 0.70:
        schema = rng.choice(sorted(problem.domain.schemas.values(), key=lambda s: s.name))
        names = sorted(problem.objects)
        return f"({schema.name} {' '.join(rng.choice(names) for _ in range(schema.arity))})"
    if r < 0.77:
        color = rng.choice(_taxonomy().colors)
        return f"{rng.choice(PLAN_VERBS)} {color}_unicorn_{rng.randint(1, 9)}"
    if r < 0.83:
        return f"{rng.choice(_UNKNOWN_VERBS)} {x}"
    if r < 0.88:
        return rng.choice(_JUNK)
    if r < 0.92:
        return rng.choice(("pick", "open", "place on"))
    if r < 0.96:
        return f"pick {x} and place on {y}"
    return rng.choice((f"pick up the {x}", f"put in {x}", f"switch on {x}", f"Action: close {x}."))


def random_plan(problem: Problem, seed: int, length: int, p_valid: float = 0.6) -> list[str]:
    """A plan of ``length`` commands: each, with probability ``p_valid``, an action that
    is applicable where the plan has got to (found by trying grounded candidates
    with the :class:`Verifier`), otherwise a random command -- usually
    inapplicable, sometimes malformed, a hallucinated id or a ground PDDL action.

    A step that is invalid changes nothing (the verifier's ``continue`` mode),
    so the walk follows the valid steps only.
    """
    rng = random.Random(seed)
    v = Verifier(problem)
    ids = list(problem.graph.ids)
    candidates = [f"{verb} {x}" for verb in PLAN_VERBS for x in ids]
    state = v.initial
    plan: list[str] = []
    for _ in range(length):
        cmd = None
        if rng.random() < p_valid:
            order = candidates[:]
            rng.shuffle(order)
            for c in order:
                res = v.step(state, c)
                if res.report.valid:
                    cmd, state = c, res.state
                    break
        if cmd is None:
            cmd = _random_command(rng, problem)
            state = v.step(state, cmd).state
        plan.append(cmd)
    return plan


__all__ = ["PLAN_VERBS", "random_goal", "random_plan", "random_scene"]
