"""ΔSG: what changes between two scene graphs of the same objects."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

from gsr_sym.scene_graph import Edge, SceneGraph


@dataclass(frozen=True, slots=True)
class StateChange:
    node: str
    removed: tuple[str, ...]
    added: tuple[str, ...]

    def __str__(self) -> str:
        before = ",".join(self.removed) or "-"
        after = ",".join(self.added) or "-"
        return f"{self.node}: {before} -> {after}"


class Delta(NamedTuple):
    """Added and removed edges, changed node states and the gripper change.

    ``added_edges``/``removed_edges`` alone are the paper's ΔSG_edge.  (A named tuple: the
    verifier builds one per step.)
    """

    added_edges: tuple[Edge, ...] = ()
    removed_edges: tuple[Edge, ...] = ()
    states: tuple[StateChange, ...] = ()
    holding: tuple[str | None, str | None] | None = None  # (before, after) when it changed

    @property
    def empty(self) -> bool:
        return not (self.added_edges or self.removed_edges or self.states or self.holding)

    def to_dict(self) -> dict:
        return {"added_edges": [[e.source, e.relation, e.target] for e in self.added_edges],
                "removed_edges": [[e.source, e.relation, e.target] for e in self.removed_edges],
                "states": [{"node": s.node, "removed": list(s.removed), "added": list(s.added)} for s in self.states],
                "holding": None if self.holding is None else {"before": self.holding[0], "after": self.holding[1]}}

    def __str__(self) -> str:
        parts = [f"+{e}" for e in self.added_edges] + [f"-{e}" for e in self.removed_edges]
        parts += [str(s) for s in self.states]
        if self.holding:
            parts.append(f"holding: {self.holding[0] or '-'} -> {self.holding[1] or '-'}")
        return "; ".join(parts) or "no change"


def diff(before: SceneGraph, after: SceneGraph) -> Delta:
    """ΔSG from ``before`` to ``after``; edges and nodes are sorted for a stable result."""
    b_edges, a_edges = set(before.edges), set(after.edges)
    changes = []
    after_nodes = {n.id: n for n in after.nodes}
    for n in sorted(before.nodes, key=lambda n: n.id):
        m = after_nodes.get(n.id)
        if m is not None and m.states != n.states:
            changes.append(StateChange(n.id, tuple(sorted(n.states - m.states)), tuple(sorted(m.states - n.states))))
    holding = (before.holding, after.holding) if before.holding != after.holding else None
    return Delta(tuple(sorted(a_edges - b_edges)), tuple(sorted(b_edges - a_edges)), tuple(changes), holding)
