"""The GSR-Bench task generator: nine cells (3 suites x 3 levels), seeded.

Each task is a scene graph (with nominal poses and AABBs from the asset
catalogue, ready for the physics issue) plus the goal of its task family
(``verifiers/*.toml``) with the family's roles bound to node ids.  The same
``(cell, seed)`` always gives the same task, byte for byte: the generator
draws from ``random.Random(f"gsr-bench/{cell}/{seed}")`` and nothing else.

Where the paper leaves a choice open (docs/gsr-bench.md lists them): the SOD
and GCG boxes start open, the SAS boxes closed; the cabinet stands on a floor
node beside the table; GCG cubes and mugs are red, yellow or blue (the colours
that have a box).
"""

from __future__ import annotations

import functools
import random
from collections import Counter
from dataclasses import dataclass, field

from gsr_sym.tasks.assets import Asset, catalogue
from gsr_sym.tasks.families import Family, family_for_cell
from gsr_sym.compile import Problem, compile_graph
from gsr_sym.errors import GsrError
from gsr_sym.scene_graph import AABB, Edge, Node, Pose, SceneGraph, scene_graph

SUITES = ("sod", "sas", "gcg")
LEVELS = {"sod": ("easy", "general", "complex"), "sas": ("simple", "general", "complex"),
          "gcg": ("simple", "general", "complex")}
CELLS = tuple(f"{s}-{lvl}" for s in SUITES for lvl in LEVELS[s])
SEEDS_PER_CELL = 20
BOX_COLORS = ("red", "yellow", "blue")
CUBE_COLORS = ("red", "yellow", "blue", "green", "white")
#: Assets that the generator scatters as "items" (graspable and packable).
ITEM_POOL = ("cube_red", "cube_yellow", "cube_blue", "cube_green", "cube_white", "mug_red", "mug_yellow", "mug_blue",
             "milk", "ketchup", "mustard", "popcorn", "mayo", "bbq_sauce", "orange_juice", "yogurt", "butter",
             "cream_cheese", "tomato_sauce", "cookies", "tuna", "corn", "book", "vase")
OTHER_TYPES = ("plate_white", "plate_blue", "bowl_white", "bowl_red", "tray_wood", "milk", "ketchup", "mustard",
               "popcorn", "cookies", "book", "frying_pan", "cutting_board")
_TIERS = {1: ("drawer",), 2: ("drawer_top", "drawer_bottom"), 3: ("drawer_top", "drawer_middle", "drawer_bottom"),
          4: ("drawer_1", "drawer_2", "drawer_3", "drawer_4")}


class UnknownCell(GsrError):
    pass


@dataclass(frozen=True, eq=False)
class Task:
    """One benchmark task: ``id`` is ``<cell>-<seed:02d>``, e.g. ``sod-easy-00``."""

    id: str
    cell: str
    seed: int
    graph: SceneGraph
    family: Family
    roles: dict[str, str] = field(default_factory=dict)

    @property
    def suite(self) -> str:
        return self.cell.split("-")[0]

    @property
    def level(self) -> str:
        return self.cell.split("-", 1)[1]

    @property
    def instruction(self) -> str:
        return self.family.instruction

    @property
    def goal(self) -> str:
        return self.family.goal_for(self.roles)

    def problem(self, domain: str = "gsr") -> Problem:
        return compile_graph(self.graph, domain, goal=self.goal, instruction=self.instruction, name=self.id)


def task_id(cell: str, seed: int) -> str:
    return f"{cell}-{seed:02d}"


def parse_task_id(tid: str) -> tuple[str, int]:
    cell, _, seed = tid.rpartition("-")
    if cell not in CELLS or not seed.isdigit():
        from gsr_sym._suggest import did_you_mean

        raise UnknownCell(f"unknown task '{tid}'{did_you_mean(tid, [task_id(c, 0) for c in CELLS])}; "
                          "task ids look like sod-easy-00")
    return cell, int(seed)


# -- scene building -------------------------------------------------------------------

class _Scene:
    """Collects nodes and edges; ids are ``<colour>_<category>_<k>`` or ``<category>_<k>``."""

    def __init__(self, rng: random.Random) -> None:
        self.rng = rng
        self.assets = catalogue()
        self.nodes: dict[str, dict] = {}
        self.edges: list[Edge] = []
        self.counts: Counter[str] = Counter()
        self.parent: dict[str, tuple[str, str]] = {}  # child -> (relation, support)

    def add(self, asset: str, *, nid: str | None = None, states: tuple[str, ...] = ()) -> str:
        if asset == "floor":  # the room's floor: not an asset of the catalogue
            self.nodes["floor"] = {"id": "floor", "category": "floor", "attributes": {}, "states": (), "parts": ()}
            return "floor"
        a = self.assets[asset]
        if nid is None:
            base = f"{a.color}_{a.category}" if a.group == "basic_primitives" and a.category != "box" else a.category
            self.counts[base] += 1
            nid = f"{base}_{self.counts[base]}"
        attrs = {"color": a.color, "asset": a.name} if a.color else {"asset": a.name}
        self.nodes[nid] = {"id": nid, "category": a.category, "attributes": attrs, "states": states, "parts": ()}
        if a.drawers:
            names = _TIERS[a.drawers]
            parts = tuple(f"{nid}_{n}" for n in names)
            self.nodes[nid]["parts"] = parts
            for p in parts:
                self.nodes[p] = {"id": p, "category": "drawer", "attributes": {}, "states": ("closed",), "parts": ()}
        return nid

    def relate(self, child: str, relation: str, support: str) -> None:
        self.edges.append(Edge(child, relation, support))
        self.parent[child] = (relation, support)

    def set_state(self, nid: str, *states: str) -> None:
        self.nodes[nid]["states"] = states

    def build(self, roles: dict[str, str]) -> SceneGraph:
        poses = _layout(self)
        nodes = []
        for nid, d in self.nodes.items():
            pose, aabb = poses.get(nid, (None, None))
            nodes.append(Node(nid, d["category"], d["attributes"], frozenset(d["states"]), d["parts"], pose, aabb))
        return scene_graph(nodes, self.edges, None, meta={"roles": roles})


def _layout(scene: _Scene) -> dict[str, tuple[Pose, AABB]]:
    """Nominal poses: the table at the origin, top-level things on a grid over its top,
    stacks straight up, contents at their container's bottom, drawers as tiers."""
    out: dict[str, tuple[Pose, AABB]] = {}
    assets = scene.assets

    def size_of(nid: str) -> tuple[float, float, float]:
        asset = scene.nodes[nid]["attributes"].get("asset")
        if asset:
            return assets[asset].size
        return (0.45, 0.40, 0.25)  # a drawer

    def put(nid: str, x: float, y: float, z0: float) -> None:
        sx, sy, sz = size_of(nid)
        out[nid] = (Pose((round(x, 4), round(y, 4), round(z0 + sz / 2, 4))),
                    AABB((round(x - sx / 2, 4), round(y - sy / 2, 4), round(z0, 4)),
                         (round(x + sx / 2, 4), round(y + sy / 2, 4), round(z0 + sz, 4))))

    if "floor" in scene.nodes:
        out["floor"] = (Pose((0.0, 0.0, -0.005)), AABB((-3.0, -3.0, -0.01), (3.0, 3.0, 0.0)))
    put("table", 0.0, 0.0, 0.0)
    top = out["table"][1].max[2]
    grid = [(round(-0.5 + 0.125 * i, 4), round(-0.3 + 0.15 * j, 4)) for j in range(5) for i in range(9)]
    scene.rng.shuffle(grid)
    slots = iter(grid)
    order = [nid for nid in scene.nodes if nid not in out]
    placed = True
    while placed:
        placed = False
        for nid in order:
            if nid in out:
                continue
            rel = scene.parent.get(nid)
            if rel is None:  # drawers are laid out with their cabinet
                continue
            relation, sup = rel
            if sup not in out:
                continue
            if sup == "table":
                x, y = next(slots)
                put(nid, x, y, top)
            elif sup == "floor":
                put(nid, 1.1, 0.0, 0.0)
                _drawers(scene, nid, out)
            elif relation == "ontop":
                b = out[sup][1]
                put(nid, out[sup][0].position[0], out[sup][0].position[1], b.max[2])
            else:
                b = out[sup][1]
                k = sum(1 for c, (r, s) in scene.parent.items() if s == sup and r == "inside" and c < nid)
                cx = (b.min[0] + b.max[0]) / 2 + (k % 3 - 1) * 0.05
                cy = (b.min[1] + b.max[1]) / 2 + (k // 3 % 3 - 1) * 0.05
                put(nid, cx, cy, b.min[2] + 0.01)
            placed = True
    return out


def _drawers(scene: _Scene, cab: str, out: dict) -> None:
    parts = scene.nodes[cab]["parts"]
    b = out[cab][1]
    h = (b.max[2] - b.min[2]) / max(len(parts), 1)
    for k, p in enumerate(parts):
        z1 = b.max[2] - k * h
        dx = 0.3 if "open" in scene.nodes[p]["states"] else 0.0
        out[p] = (Pose((round(out[cab][0].position[0] - dx, 4), out[cab][0].position[1], round(z1 - h / 2, 4))),
                  AABB((round(b.min[0] - dx, 4), round(b.min[1] + 0.02, 4), round(z1 - h + 0.02, 4)),
                       (round(b.max[0] - dx, 4), round(b.max[1] - 0.02, 4), round(z1 - 0.02, 4))))


# -- the nine cells ---------------------------------------------------------------------

def _colored(colors: list[str], must: str, rng: random.Random, pool: tuple[str, ...]) -> list[str]:
    """Random colours from ``pool`` with two to four ``must`` and at least two others."""
    out = list(colors)
    k = rng.randint(2, min(4, len(out) - 2))
    others = [c for c in pool if c != must]
    out[:k] = [must] * k
    out[k:] = [c if c != must else rng.choice(others) for c in out[k:]]
    rng.shuffle(out)
    return out


def _sod(level: str, rng: random.Random) -> tuple[_Scene, dict[str, str]]:
    s = _Scene(rng)
    s.add("table", nid="table")
    color = rng.choice(BOX_COLORS)
    box = s.add(f"box_{color}", nid=f"{color}_box", states=("open",))
    s.relate(box, "ontop", "table")
    if level == "easy":
        n_cubes, n_mugs = rng.randint(7, 10), 0
    else:
        n = rng.randint(9, 12)
        n_mugs = rng.randint(2, 4)
        n_cubes = n - n_mugs
    for c in _colored(rng.choices(CUBE_COLORS, k=n_cubes), color, rng, CUBE_COLORS):
        s.relate(s.add(f"cube_{c}"), "ontop", "table")
    for c in rng.choices(BOX_COLORS, k=n_mugs):
        s.relate(s.add(f"mug_{c}"), "ontop", "table")
    if level == "complex":
        for asset in rng.sample(OTHER_TYPES, 3):
            s.relate(s.add(asset), "ontop", "table")
    return s, {"box": box}


def _items(s: _Scene, rng: random.Random, n: int, relation: str, support: str) -> None:
    for asset in rng.choices(ITEM_POOL, k=n):
        s.relate(s.add(asset), relation, support)


def _sas(level: str, rng: random.Random) -> tuple[_Scene, dict[str, str]]:
    s = _Scene(rng)
    s.add("table", nid="table")
    if level == "simple":
        red = s.add("box_red", nid="red_box", states=("closed",))
        yellow = s.add("box_yellow", nid="yellow_box", states=("closed",))
        pair = [red, yellow]
        rng.shuffle(pair)
        for b in pair:
            s.relate(b, "ontop", "table")
        _items(s, rng, rng.randint(5, 8), "inside", yellow)
        return s, {"source": yellow, "target": red}
    if level == "general":
        red = s.add("box_red", nid="red_box", states=("closed",))
        yellow = s.add("box_yellow", nid="yellow_box", states=("closed",))
        blue = s.add("box_blue", nid="blue_box", states=("closed",))
        s.relate(red, "ontop", "table")
        s.relate(yellow, "ontop", red)
        s.relate(blue, "ontop", yellow)
        _items(s, rng, rng.randint(5, 8), "ontop", "table")
        return s, {"target": red, "table": "table"}
    s.add("floor", nid="floor")
    s.relate("table", "ontop", "floor")
    cab = s.add("cabinet_three_drawer", nid="cabinet_1")
    s.relate(cab, "ontop", "floor")
    s.set_state(f"{cab}_drawer_top", "open")
    color = rng.choice(BOX_COLORS)
    box = s.add(f"box_{color}", nid=f"{color}_box", states=("closed",))
    s.relate(box, "ontop", "table")
    _items(s, rng, rng.randint(5, 8), "inside", box)
    return s, {"source": box, "drawer": f"{cab}_drawer_middle"}


def _gcg(level: str, rng: random.Random) -> tuple[_Scene, dict[str, str]]:
    s = _Scene(rng)
    s.add("floor", nid="floor")
    s.add("table", nid="table")
    s.relate("table", "ontop", "floor")
    cab = s.add("cabinet_three_drawer", nid="cabinet_1")
    s.relate(cab, "ontop", "floor")
    for c in BOX_COLORS:
        s.relate(s.add(f"box_{c}", nid=f"{c}_box", states=("open",)), "ontop", "table")
    n = rng.randint(6, 10)
    kinds = [rng.choice(("cube", "mug")) for _ in range(n)]
    for kind in kinds:
        s.relate(s.add(f"{kind}_{rng.choice(BOX_COLORS)}"), "ontop", "table")
    roles = {"cabinet": cab}
    for asset in ("milk", "popcorn", "book"):
        nid = s.add(asset)
        s.relate(nid, "ontop", "table")
        roles[asset] = nid
    return s, roles


_SUITE_FN = {"sod": _sod, "sas": _sas, "gcg": _gcg}


def symbolic_key(graph: SceneGraph) -> tuple:
    """What a task is about, without geometry or asset names: nodes (id, category, colour,
    states, parts), edges and the gripper.  Two frozen tasks of a cell never share it."""
    nodes = tuple(sorted((n.id, n.category, n.color or "", tuple(sorted(n.states)), n.parts) for n in graph.nodes))
    return nodes, tuple(sorted(graph.edges)), graph.holding


def _draw(cell: str, seed: int, attempt: int) -> tuple[_Scene, dict[str, str]]:
    suite, level = cell.split("-", 1)
    key = f"gsr-bench/{cell}/{seed}" + (f"/{attempt}" if attempt else "")
    return _SUITE_FN[suite](level, random.Random(key))


def generate(cell: str, seed: int) -> Task:
    """The task of ``cell`` (e.g. ``sas-complex``) for ``seed``; deterministic.

    Within the frozen seeds (``0 .. SEEDS_PER_CELL - 1``) a draw whose symbolic content equals an
    earlier seed's of the same cell is drawn again (``…/{seed}/1``, ``/2`` …), so the 180 frozen
    tasks are 180 different tasks.
    """
    if cell not in CELLS:
        from gsr_sym._suggest import did_you_mean

        raise UnknownCell(f"unknown cell '{cell}'{did_you_mean(cell, CELLS)}; cells: {', '.join(CELLS)}")
    family = family_for_cell(cell)
    earlier = _earlier_keys(cell, seed) if 0 < seed < SEEDS_PER_CELL else frozenset()
    attempt = 0
    while True:
        scene, roles = _draw(cell, seed, attempt)
        graph = scene.build(roles)
        if symbolic_key(graph) not in earlier:
            return Task(task_id(cell, seed), cell, seed, graph, family, roles)
        attempt += 1


@functools.lru_cache(maxsize=len(CELLS) * SEEDS_PER_CELL)
def _earlier_keys(cell: str, seed: int) -> frozenset:
    return frozenset(symbolic_key(generate(cell, s).graph) for s in range(seed))


__all__ = ["CELLS", "LEVELS", "SEEDS_PER_CELL", "SUITES", "Task", "generate", "parse_task_id", "task_id", "Asset"]
