"""Perception noise for GSR-Bench observations: drop or flip scene-graph relations.

Each ``ontop``/``inside``/``beside`` edge is corrupted independently with
probability ``rate``; a corrupted edge is dropped or flipped with equal
chance.  Flipping reverses the edge (``A ontop B`` becomes ``B ontop A``; for
``inside`` likewise; a flipped ``beside`` is the same fact, so it is dropped
instead).  Noise changes only what the policy observes, never the true state;
the result need not be a consistent scene graph, so it is kept as loose parts.
"""

from __future__ import annotations

import random
from dataclasses import dataclass

from gsr_sym.render import render_parts
from gsr_sym.scene_graph import Edge, Node, SceneGraph, _node_to_dict


@dataclass(frozen=True, slots=True)
class Observation:
    """What a policy sees: nodes, possibly corrupted edges, the gripper."""

    nodes: tuple[Node, ...]
    edges: tuple[Edge, ...]
    holding: str | None
    dropped: int = 0
    flipped: int = 0

    def text(self, *, seed: int | None = None) -> str:
        return render_parts(self.nodes, self.edges, self.holding, seed=seed)

    def to_dict(self) -> dict:
        return {"nodes": [_node_to_dict(n) for n in self.nodes],
                "edges": [{"source": e.source, "relation": e.relation, "target": e.target} for e in self.edges],
                "robot": {"holding": self.holding}}


def observe(graph: SceneGraph, rate: float = 0.0, rng: random.Random | None = None) -> Observation:
    """The observation of ``graph`` under noise ``rate`` (0 gives the graph itself)."""
    if not 0.0 <= rate <= 1.0:
        raise ValueError(f"noise rate must be in [0, 1], got {rate}")
    if rate == 0.0:
        return Observation(graph.nodes, graph.edges, graph.holding)
    rng = rng or random.Random(0)
    edges: list[Edge] = []
    dropped = flipped = 0
    for e in graph.edges:
        if rng.random() >= rate:
            edges.append(e)
        elif e.relation == "beside" or rng.random() < 0.5:
            dropped += 1
        else:
            edges.append(Edge(e.target, e.relation, e.source))
            flipped += 1
    return Observation(graph.nodes, tuple(edges), graph.holding, dropped, flipped)


def repair(obs: Observation, taxonomy=None) -> SceneGraph:
    """A consistent graph from an observation: the best a planner can make of it.

    With a ``taxonomy`` (of the domain), edges that cannot be right are turned
    back: furniture never stands on a movable object, and only containers hold
    things.  Then the first support (ontop or inside) of each object is kept,
    edges that would close an ontop/inside cycle, touch the held object or put
    more into a container than its capacity are dropped, and a movable object left with no support is put on the furniture
    that supports most things (a dropped relation is the likelier error).
    """
    from gsr_sym.scene_graph import scene_graph

    cats = {n.id: taxonomy.categories.get(n.category) for n in obs.nodes} if taxonomy is not None else {}

    def plausible(e: Edge) -> bool:
        src, dst = cats.get(e.source), cats.get(e.target)
        if src is None or dst is None:
            return True
        if e.relation == "ontop":
            return not (src.kind == "furniture" and dst.movable)
        if dst.holds:  # a taxonomy with sizes (household): what fits, containers into containers too
            return src.fits_inside(dst)
        return dst.container and not src.container

    located: dict[str, str] = {}
    inside: dict[str, int] = {}
    kept: list[Edge] = []
    for e in obs.edges:
        if e.relation == "beside":
            kept.append(e)
            continue
        if cats and not plausible(e):
            e = Edge(e.target, e.relation, e.source)
            if not plausible(e):
                continue
        if e.source in located or e.source == obs.holding or e.target == obs.holding:
            continue
        cur, cyclic = e.target, False
        while cur in located:
            if cur == e.source:
                cyclic = True
                break
            cur = located[cur]
        if cyclic or cur == e.source:
            continue
        dst = cats.get(e.target)
        if e.relation == "inside" and dst is not None and dst.inside_capacity:
            if inside.get(e.target, 0) >= dst.inside_capacity:  # a full container (household: a bowl holds 3)
                continue
            inside[e.target] = inside.get(e.target, 0) + 1
        located[e.source] = e.target
        kept.append(e)
    if cats:
        load: dict[str, int] = {}
        for e in kept:
            if e.relation == "ontop" and cats.get(e.target) is not None and cats[e.target].kind == "furniture":
                load[e.target] = load.get(e.target, 0) + 1
        if load:
            surface = max(sorted(load), key=lambda k: load[k])
            for n in obs.nodes:
                c = cats.get(n.id)
                if c is not None and c.movable and n.id not in located and n.id != obs.holding:
                    kept.append(Edge(n.id, "ontop", surface))
                    located[n.id] = surface
    return scene_graph(obs.nodes, kept, obs.holding)


def observation_of(info: dict) -> Observation:
    """The observation a step's ``info["graph"]`` (the environment's dict form) carries."""
    from gsr_sym.scene_graph import from_dict

    g = info["graph"]
    nodes = tuple(from_dict({"nodes": g["nodes"], "edges": []}).nodes)
    edges = tuple(Edge(e["source"], e["relation"], e["target"]) for e in g["edges"])
    return Observation(nodes, edges, g["robot"]["holding"])


def observed_graph(info: dict, taxonomy=None) -> SceneGraph:
    """The consistent graph a policy plans on: the observation in ``info``, repaired with the
    domain's ``taxonomy`` (:func:`repair`)."""
    return repair(observation_of(info), taxonomy)
