"""World -> scene graph: the paper's Algorithm 1 ("SG from AABBs") on the physics.

For every node, from its AABB, its contacts and its joints:

- **Holding**: the gripper's fixed constraint holds the object and the fingers are not wide open
  (``gripper_max`` opening, the paper's G_τ);
- **Open/Closed**: a lid, drawer or door joint beyond ``lid_open``/``drawer_open``/``door_open``
  (the paper's J_τ); **On/Off**: a switch knob beyond ``knob_on``;
- **Inside/Contains**: the part of the object's AABB inside a container's shell (a box's walls, a
  drawer's tray) over the object's volume (IoA) exceeds ``inside_ioa``;
- **OnTop/Under**: the object's bottom lies within ``ontop_gap`` above the top of a support (and
  no lower than ``ontop_sink`` into it), their footprints overlap by ``xy_overlap`` of the
  object's, and they touch (a contact point) — or both are fixed bodies; the highest such
  support wins; suppressed when Inside holds.

States the physics does not model (full/empty, folded/unfolded) are copied from the source
graph, and a source graph's ``beside`` edges hold while neither end has moved more than ``moved``
from where it was built.  Nodes keep their ids, categories, attributes and parts; poses and AABBs
are measured.
"""

from __future__ import annotations

from dataclasses import dataclass

from gsr_sym.scene_graph import AABB, Edge, Node, Pose, SceneGraph, scene_graph
from gsr_sym.sim.world import World


@dataclass(frozen=True, slots=True)
class Thresholds:
    """Named thresholds of the extraction (defaults documented in docs/physics.md)."""

    inside_ioa: float = 0.5       # IoA above which A is inside B
    ontop_gap: float = 0.02       # m: largest gap between A's bottom and B's top
    ontop_sink: float = 0.03      # m: deepest A's bottom may sit below B's top
    xy_overlap: float = 0.3       # share of A's footprint over B's
    lid_open: float = 0.35        # rad
    drawer_open: float = 0.05     # m
    door_open: float = 0.35       # rad
    knob_on: float = 0.6          # rad
    gripper_max: float = 0.079    # m: fingers opened this wide hold nothing
    moved: float = 0.02           # m: a source graph's beside edge holds while neither end moved this far


DEFAULT = Thresholds()
_UNMODELLED = frozenset({"full", "empty", "folded", "unfolded"})


def _volume(lo, hi) -> float:
    v = 1.0
    for a, b in zip(lo, hi):
        v *= max(0.0, b - a)
    return v


def _overlap(lo1, hi1, lo2, hi2, dims=(0, 1, 2)) -> float:
    v = 1.0
    for d in dims:
        v *= max(0.0, min(hi1[d], hi2[d]) - max(lo1[d], lo2[d]))
    return v


def _still(world: World, node: str, tol: float) -> bool:
    if node not in world.bodies or node not in world.home:
        return True
    if world.grasp is not None and world.grasp.node == node:
        return False
    import math

    return math.dist(world.pose(node)[0], world.home[node]) <= tol


def extract(world: World, thresholds: Thresholds = DEFAULT) -> SceneGraph:
    """The scene graph the physics shows now (see the module doc)."""
    p = world.p
    th = thresholds
    g = world.graph
    p.performCollisionDetection()
    kinds = world.kinds
    boxes = {nid: world.aabb(nid) for nid in world.bodies}
    holding = None
    if world.grasp is not None and world.grasp.link < 0 and world.fingers() < th.gripper_max:
        holding = world.grasp.node
    containers = [nid for nid in world.bodies if kinds[nid] in ("box", "container", "drawer")]
    supports = [nid for nid in world.bodies if kinds[nid] not in ("drawer", "part")]
    shells = {c: world.shell(c) for c in containers}
    movable = [n.id for n in g.nodes if n.id in world.bodies and kinds[n.id] not in ("floor", "drawer", "part")]
    edges: list[Edge] = []
    for a in movable:
        if a == holding:
            continue
        lo, hi = boxes[a]
        vol = _volume(lo, hi)
        best, best_ioa = None, th.inside_ioa
        for c in containers:
            if c == a or world.bodies[c] == world.bodies[a]:
                continue
            slo, shi = shells[c]
            if slo[2] - 0.01 <= lo[2] < shi[2] - 0.02 and hi[2] > shi[2]:
                # standing in it and taller than its walls (a bottle in a box): the walls' column counts
                shi = (shi[0], shi[1], hi[2])
            ioa = _overlap(lo, hi, slo, shi) / vol if vol > 0 else 0.0
            if ioa > best_ioa:
                best, best_ioa = c, ioa
        if best is not None:
            edges.append(Edge(a, "inside", best))
            continue
        area = (hi[0] - lo[0]) * (hi[1] - lo[1])
        cand = []
        for b in supports:
            if b == a or b == holding or world.bodies[b] == world.bodies[a]:
                continue
            blo, bhi = boxes[b]
            gap = lo[2] - bhi[2]
            if gap > th.ontop_gap or gap < -th.ontop_sink:
                continue
            if area <= 0 or _overlap(lo, hi, blo, bhi, (0, 1)) / area < th.xy_overlap:
                continue
            ba, bb = world.bodies[a], world.bodies[b]
            touching = (ba in world.fixed and bb in world.fixed) or bool(p.getContactPoints(ba, bb))
            if touching:
                cand.append((bhi[2], b))
        if cand:
            edges.append(Edge(a, "ontop", max(cand)[1]))
    # beside is not geometric here (the physics re-lays the scene out): a source graph's beside
    # edge holds while neither end has moved from where it was built
    for e in g.edges:
        if e.relation == "beside" and all(_still(world, n, th.moved) for n in (e.source, e.target)):
            edges.append(e)
    nodes = []
    for n in g.nodes:
        states = set(n.states & _UNMODELLED)
        art = world.joints.get(n.id)
        if art is not None:
            q = world.joint_value(n.id)
            limit = {"lid": th.lid_open, "drawer": th.drawer_open, "door": th.door_open}[art.role]
            states.add("open" if q > limit else "closed")
        else:
            states |= set(n.states & {"open", "closed"})
        if n.id in world.knobs:
            states.add("on" if world.joint_value(n.id, knob=True) > th.knob_on else "off")
        else:
            states |= set(n.states & {"on", "off"})
        pose, aabb = n.pose, n.aabb
        if n.id in world.bodies:
            pos, orn = world.pose(n.id)
            lo, hi = boxes[n.id]
            pose = Pose(tuple(round(v, 4) for v in pos), tuple(round(v, 5) for v in orn))  # type: ignore[arg-type]
            aabb = AABB(tuple(round(v, 4) for v in lo), tuple(round(v, 4) for v in hi))  # type: ignore[arg-type]
        nodes.append(Node(n.id, n.category, n.attributes, frozenset(states), n.parts, pose, aabb, n.keypoints))
    return scene_graph(nodes, edges, holding, meta=g.meta)


def symbolic_difference(expected: SceneGraph, observed: SceneGraph) -> list[str]:
    """What differs between two graphs of the same nodes, in words (empty when they agree):
    edges, node states and the gripper; poses and AABBs are not compared."""
    out = [f"missing edge: {e}" for e in sorted(set(expected.edges) - set(observed.edges))]
    out += [f"extra edge: {e}" for e in sorted(set(observed.edges) - set(expected.edges))]
    for n in expected.nodes:
        if n.id in observed and observed.node(n.id).states != n.states:
            out.append(f"states of {n.id}: expected {sorted(n.states)}, observed {sorted(observed.node(n.id).states)}")
    if expected.holding != observed.holding:
        out.append(f"holding: expected {expected.holding}, observed {observed.holding}")
    return out


def scene_check(graph: SceneGraph, *, seed: int = 0, depth: float = 0.003) -> list[str]:
    """Build ``graph``, settle, extract: its differences from the source graph, plus contacts that
    sink deeper than ``depth`` metres (an unsettled, colliding layout); empty when all is well."""
    from gsr_sym.sim.world import build

    with build(graph, seed=seed) as world:
        diffs = symbolic_difference(graph, extract(world))
        world.p.performCollisionDetection()
        deep = [c for c in world.p.getContactPoints() if c[8] < -depth and c[1] != world.robot]
        if deep:
            diffs.append(f"{len(deep)} contacts deeper than {depth * 1000:.0f} mm")
    return diffs
