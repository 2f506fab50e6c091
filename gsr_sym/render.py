"""A deterministic, compact text form of a scene graph, for prompts.

::

    objects: red_box (box, red, closed); red_cube_1 (cube, red); table (table)
    relations: red_box ontop table; red_cube_1 ontop table
    robot: hand empty

Node and edge order is the graph's own unless ``seed`` is given, in which case
both are shuffled with ``random.Random(seed)`` (the paper's graph-order
augmentation); the same seed always gives the same text.
"""

from __future__ import annotations

import random

from collections.abc import Iterable

from gsr_sym.scene_graph import Edge, Node, SceneGraph


#: Attributes left out of the prompt text (bookkeeping, not something to reason about).
_HIDDEN = frozenset({"asset"})


_NODE_TEXT: dict[int, tuple[Node, str]] = {}


def _node_text(n: Node) -> str:
    """The text of a node, memoised per node object (graphs derived from one another share
    their unchanged nodes, so the same node is rendered many times)."""
    hit = _NODE_TEXT.get(id(n))
    if hit is not None and hit[0] is n:
        return hit[1]
    text = _node_text_new(n)
    if len(_NODE_TEXT) > 1 << 16:
        _NODE_TEXT.clear()
    _NODE_TEXT[id(n)] = (n, text)
    return text


def _node_text_new(n: Node) -> str:
    bits = [n.category]
    for k in sorted(n.attributes):
        if k in _HIDDEN:
            continue
        v = n.attributes[k]
        if isinstance(v, (str, int, float)) and not isinstance(v, bool):
            bits.append(str(v) if k == "color" else f"{k}={v}")
    bits += sorted(n.states)
    if n.parts:
        bits.append("parts: " + ", ".join(n.parts))
    return f"{n.id} ({', '.join(bits)})"


def render(graph: SceneGraph, *, seed: int | None = None) -> str:
    """The graph as three lines of text (objects, relations, robot)."""
    return render_parts(graph.nodes, graph.edges, graph.holding, seed=seed)


def render_parts(nodes: Iterable[Node], edges: Iterable[Edge], holding: str | None, *,
                 seed: int | None = None) -> str:
    """The same text from loose parts: for observations that need not be a consistent graph
    (GSR-Bench's perception noise may drop or flip relations)."""
    nodes = list(nodes)
    edges = list(edges)
    if seed is not None:
        rng = random.Random(seed)
        rng.shuffle(nodes)
        rng.shuffle(edges)
    robot = f"holding {holding}" if holding else "hand empty"
    return (f"objects: {'; '.join(_node_text(n) for n in nodes)}\n"
            f"relations: {'; '.join(str(e) for e in edges) or 'none'}\n"
            f"robot: {robot}")
