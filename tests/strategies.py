"""Hypothesis strategies: valid scene graphs over the gsr taxonomy (domains/gsr.taxonomy.json).

A drawn graph has furniture roots (tables, counters, a floor…), optionally a
cabinet whose drawers are listed top to bottom in ``cabinet.parts``, appliances
on furniture, boxes (open or closed, possibly stacked on closed boxes), items
on furniture, on a clear support item or a closed box, or inside a container,
an optional held item, colours and ``beside`` edges.

What it never draws, because the gsr compiler refuses it or the domain cannot
represent it: anything on top of something that is inside a container, two
things on one movable support, something non-packable inside a container,
and a held object with anything on it.

``explicit_states=True`` gives every openable an open/closed state and every
appliance an on/off state, so the graph is exactly what
``Problem.to_graph(problem.init)`` gives back.
"""

from __future__ import annotations

from typing import Any

from hypothesis import strategies as st

from gsr_sym.resources import resolve_domain

_TAX = resolve_domain("gsr").taxonomy
CATEGORIES = _TAX.categories
COLORS = tuple(_TAX.colors)

#: Furniture roots (the cabinet is drawn on its own, with drawers).
FURNITURE = tuple(sorted(c.name for c in CATEGORIES.values() if c.kind == "furniture" and c.name != "cabinet"))
#: Movable items (not boxes) and which of them afford what.
ITEMS = tuple(sorted(c.name for c in CATEGORIES.values() if c.kind == "item"))
SUPPORT_ITEMS = frozenset(c.name for c in CATEGORIES.values() if c.kind == "item" and c.support)
APPLIANCES = tuple(sorted(c.name for c in CATEGORIES.values() if c.switchable))
#: States no meta-skill changes, by the categories that plausibly carry them.
FILL_STATES = {"mug": ("full", "empty"), "bowl": ("full", "empty"), "bottle": ("full", "empty"),
               "milk": ("full", "empty")}


def _cat(name: str):
    return CATEGORIES[name]


@st.composite
def scene_dicts(draw, *, explicit_states: bool | None = None, max_items: int = 6,
                max_boxes: int = 3) -> dict[str, Any]:
    """The JSON form of a valid, compilable scene graph (edges in canonical direction).

    ``explicit_states``: True gives every openable/appliance its state, False
    leaves states to the compiler's defaults (closed, off), None mixes both.
    """
    nodes: list[dict[str, Any]] = []
    edges: list[list[str]] = []
    used_lower: set[str] = set()
    cats: dict[str, str] = {}
    counter = [0]
    capitalise = draw(st.booleans()) and draw(st.booleans())  # ids are case-sensitive; PDDL lowercases them
    bare_ok = draw(st.booleans())  # allow ids equal to a domain type ("table", "box") -> PDDL '<id>_obj'

    def new_id(cat: str, color: str | None) -> str:
        counter[0] += 1
        base = f"{color}_{cat}" if color else cat
        if bare_ok and base.lower() not in used_lower and draw(st.booleans()):
            nid = base
        else:
            nid = f"{base}_{counter[0]}"
        if capitalise:
            nid = nid[0].upper() + nid[1:]
        assert nid.lower() not in used_lower
        used_lower.add(nid.lower())
        return nid

    def color() -> str | None:
        return draw(st.none() | st.sampled_from(COLORS))

    def state(pair: tuple[str, str]) -> list[str]:
        explicit = explicit_states if explicit_states is not None else draw(st.booleans())
        if explicit:
            return [draw(st.sampled_from(pair))]
        return []

    def add_node(cat: str, *, states: list[str] = (), parts: list[str] = (), colored: bool = True) -> str:
        c = color() if colored else None
        nid = new_id(cat, c)
        d: dict[str, Any] = {"id": nid, "category": cat}
        if c:
            d["attributes"] = {"color": c}
        if states:
            d["states"] = list(states)
        if parts:
            d["parts"] = list(parts)
        nodes.append(d)
        cats[nid] = cat
        return nid

    surfaces: list[str] = []      # furniture: unlimited room on top
    stackable: list[str] = []     # clear, uncontained movable supports and closed boxes: one thing each
    containers: list[str] = []    # things may go inside (packable ones only)
    located: list[str] = []       # nodes with an ontop/inside edge (for beside edges)

    for cat in draw(st.lists(st.sampled_from(FURNITURE), min_size=1, max_size=2)):
        surfaces.append(add_node(cat, colored=False))

    if draw(st.booleans()):
        n_drawers = draw(st.integers(0, 3))
        drawer_ids = []
        for _ in range(n_drawers):
            drawer_ids.append(add_node("drawer", states=state(("open", "closed")), colored=False))
        # the cabinet's node comes after its drawers' in the list half the time
        cab = add_node("cabinet", parts=drawer_ids, colored=False)
        if draw(st.booleans()):
            nodes.insert(0, nodes.pop())
        surfaces.append(cab)
        containers.extend(drawer_ids)

    for cat in draw(st.lists(st.sampled_from(APPLIANCES), max_size=2)):
        c = _cat(cat)
        states = state(("on", "off"))
        if c.openable:
            states += state(("open", "closed"))
        a = add_node(cat, states=states, colored=False)
        edges.append([a, "ontop", draw(st.sampled_from(surfaces))])
        located.append(a)
        if c.container:
            containers.append(a)

    for _ in range(draw(st.integers(0, max_boxes))):
        st_ = state(("open", "closed"))
        b = add_node("box", states=st_)
        closed = st_ != ["open"]
        boxes = [x for x in stackable if cats[x] == "box"]
        if boxes and draw(st.booleans()):
            under = draw(st.sampled_from(boxes))
            stackable.remove(under)
            edges.append([b, "ontop", under])
        else:
            edges.append([b, "ontop", draw(st.sampled_from(surfaces))])
        located.append(b)
        containers.append(b)
        if closed:
            stackable.append(b)  # a closed box is a support (an open one is not)

    for _ in range(draw(st.integers(0, max_items))):
        cat = draw(st.sampled_from(ITEMS))
        c = _cat(cat)
        states = []
        if cat in FILL_STATES and draw(st.booleans()):
            states = [draw(st.sampled_from(FILL_STATES[cat]))]
        x = add_node(cat, states=states)
        options = ["surface"]
        if stackable:
            options.append("stack")
        if containers and c.packable:
            options.append("inside")
        where = draw(st.sampled_from(options))
        if where == "surface":
            edges.append([x, "ontop", draw(st.sampled_from(surfaces))])
            contained = False
        elif where == "stack":
            s = draw(st.sampled_from(stackable))
            stackable.remove(s)
            edges.append([x, "ontop", s])
            contained = False
        else:
            edges.append([x, "inside", draw(st.sampled_from(containers))])
            contained = True
        located.append(x)
        if not contained:  # never stack on something inside a container
            if c.support:
                stackable.append(x)
            if c.container:
                containers.append(x)

    holding = None
    if draw(st.booleans()):
        cat = draw(st.sampled_from(ITEMS + ("box",)))
        states = state(("open", "closed")) if _cat(cat).openable else []
        holding = add_node(cat, states=states)

    if len(located) >= 2:
        for a, b in draw(st.lists(st.tuples(st.sampled_from(located), st.sampled_from(located))
                                  .filter(lambda p: p[0] != p[1]), max_size=3)):
            if not any(e[1] == "beside" and {e[0], e[2]} == {a, b} for e in edges):
                a, b = sorted((a, b))
                edges.append([a, "beside", b])

    edges = draw(st.permutations(edges))
    return {"nodes": nodes, "edges": [list(e) for e in edges], "robot": {"holding": holding}}


def scene_graphs(**kw):
    """Validated :class:`~gsr_sym.scene_graph.SceneGraph` objects (see :func:`scene_dicts`)."""
    from gsr_sym.scene_graph import from_dict

    return scene_dicts(**kw).map(from_dict)


__all__ = ["scene_dicts", "scene_graphs", "COLORS", "FURNITURE", "ITEMS", "APPLIANCES", "SUPPORT_ITEMS"]
