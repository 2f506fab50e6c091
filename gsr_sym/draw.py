"""Pictures of scene graphs (PNG), for the docs and for looking at a task.

Objects are drawn as boxes labelled with their id and states, laid out as a
tree of supports: furniture at the bottom, what stands on or in a thing above
it.  ``ontop`` edges are solid, ``inside`` dashed, ``beside`` dotted; a part
(a drawer) hangs off its parent with a thin grey line.  networkx builds the
graph, matplotlib draws it; both are imported only here.
"""

from __future__ import annotations

from pathlib import Path

from gsr_sym.scene_graph import SceneGraph

_STYLE = {"ontop": ("-", "#333333"), "inside": ("--", "#1f77b4"), "beside": (":", "#999999"),
          "part": ("-", "#bbbbbb")}
_FILL = {"red": "#f4a6a6", "yellow": "#f7e08a", "blue": "#a6c8f4", "green": "#a6e3a6", "white": "#f5f5f5",
         "purple": "#d0b0f0", "orange": "#f7c28a", "brown": "#d2b48c", "grey": "#d0d0d0", "silver": "#e0e0e0",
         "black": "#b0b0b0", "pink": "#f7c6d9"}


def _positions(graph: SceneGraph) -> dict[str, tuple[float, float]]:
    parent: dict[str, str] = {}
    for e in graph.edges:
        if e.relation in ("ontop", "inside"):
            parent[e.source] = e.target
    for n in graph.nodes:
        for p in n.parts:
            parent[p] = n.id
    children: dict[str | None, list[str]] = {}
    for n in graph.nodes:
        children.setdefault(parent.get(n.id), []).append(n.id)
    if graph.holding:
        children.setdefault(None, [])
    pos: dict[str, tuple[float, float]] = {}
    cursor = [0.0]

    def place(nid: str, depth: int) -> float:
        kids = children.get(nid, [])
        if not kids:
            node = graph.node(nid)
            longest = max(len(nid), *(len(s) for s in node.states)) if node.states else len(nid)
            step = max(1.0, 0.085 * longest)  # room for the label
            x = cursor[0] + step / 2
            cursor[0] += step
        else:
            xs = [place(k, depth + 1) for k in kids]
            x = sum(xs) / len(xs)
        pos[nid] = (x, float(depth))
        return x

    for root in children.get(None, []):
        place(root, 0)
    return pos


def draw(graph: SceneGraph, path: str | Path, *, title: str | None = None) -> Path:
    """Draw ``graph`` into a PNG at ``path`` (deterministic for a given graph)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import networkx as nx

    g = nx.DiGraph()
    for n in graph.nodes:
        g.add_node(n.id)
    for e in graph.edges:
        g.add_edge(e.source, e.target, relation=e.relation)
    for n in graph.nodes:
        for p in n.parts:
            g.add_edge(p, n.id, relation="part")
    pos = _positions(graph)
    width = max(6.0, 1.25 * (max((x for x, _ in pos.values()), default=0) + 1))
    height = max(2.5, 1.1 * (max((y for _, y in pos.values()), default=0) + 1) + 0.8)
    fig, ax = plt.subplots(figsize=(min(width, 24), height), dpi=110)
    for rel, (style, color) in _STYLE.items():
        edges = [(u, v) for u, v, d in g.edges(data=True) if d["relation"] == rel]
        if edges:
            nx.draw_networkx_edges(g, pos, edgelist=edges, style=style, edge_color=color, ax=ax, arrows=rel != "beside",
                                   arrowsize=10, node_size=1800, width=1.2)
    for n in graph.nodes:
        x, y = pos[n.id]
        label = n.id + (f"\n{', '.join(sorted(n.states))}" if n.states else "")
        fill = _FILL.get(n.color or "", "#ffffff")
        edge = "#d62728" if graph.holding == n.id else "#555555"
        ax.text(x, y, label, ha="center", va="center", fontsize=7,
                bbox={"boxstyle": "round,pad=0.35", "fc": fill, "ec": edge, "lw": 1.0})
    if graph.holding:
        ax.text(0.99, 0.02, f"robot holding {graph.holding}", transform=ax.transAxes, ha="right", fontsize=8,
                color="#d62728")
    ax.set_title(title or "", fontsize=9)
    ax.set_axis_off()
    ax.margins(0.08, 0.18)
    fig.tight_layout()
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, metadata={"Software": None})
    plt.close(fig)
    return out
