"""One scene -> its samples: trajectories, base samples of every kind, augmentation variants.

Everything random comes from ``random.Random(f"gsr-sym/data/{seed}/{index}")`` (and from
content hashes), so a scene's samples depend only on the dataset seed and the scene's index.
"""

from __future__ import annotations

import random
from collections.abc import Iterator
from dataclasses import dataclass
from itertools import product
from typing import Any

from gsr_sym.compile import compile_graph
from gsr_sym.data.augment import (END_STATES, GROUNDING_TEMPLATES, NAMINGS, PHRASINGS, SHUFFLES, phrasings,
                                  rename_graph, rename_ids, rename_map, rename_text, stable_int, word_map)
from gsr_sym.data.samples import KINDS, LabelError, make_row, scene_json
from gsr_sym.data.trajectories import PlanCache, build_trajectories, content_hash, ids_goal, scene_task
from gsr_sym.verify import Verifier

GENERATOR_VERSION = "1"
#: samples per scene (the last scene of a set may have fewer)
SAMPLES_PER_SCENE = 1200
#: each kind's share of a scene's samples (the rest is filled by whatever kind has bases left)
SHARES = {"grounding": 0.02, "world_model": 0.22, "forward": 0.20, "planning": 0.26, "goal": 0.18,
          "precondition": 0.12}
MAX_FORWARD = 4
#: variants per base sample: the paper's augmentation factors
FACTORS = {"grounding": GROUNDING_TEMPLATES * SHUFFLES * NAMINGS,
           **{k: SHUFFLES * NAMINGS * PHRASINGS for k in ("world_model", "forward", "planning", "precondition")},
           "goal": SHUFFLES * NAMINGS * PHRASINGS * len(END_STATES)}


def split_of(scene_id: str) -> str:
    """train / validation / test (90/5/5) by the scene's content hash."""
    b = int(scene_id[:8], 16) % 100
    return "train" if b < 90 else "validation" if b < 95 else "test"


@dataclass(frozen=True, slots=True)
class Base:
    """A sample before augmentation: trajectory ``traj`` at step ``t`` (and ``n`` steps on, or ``action``)."""

    kind: str
    traj: int
    t: int
    n: int = 0
    action: str | None = None


@dataclass(frozen=True, slots=True)
class SceneStats:
    index: int
    task: str
    scene_id: str
    trajectories: int
    samples: int
    skipped: str = ""


def _bases(trajs: list[tuple[str, ...]], starts: list[int], states: list[list[frozenset]], verifier: Verifier, space: list[str],
           rng: random.Random, kinds: tuple[str, ...] = ()) -> dict[str, list[Base]]:
    pools: dict[str, list[Base]] = {k: [] for k in KINDS}
    seen: set = set()
    if kinds and not set(kinds) & {"grounding", "world_model", "precondition"}:
        return _plan_bases(trajs, starts, states, kinds, rng)

    def add(key: tuple, base: Base) -> None:
        if kinds and base.kind not in kinds:
            return
        if key not in seen:
            seen.add(key)
            pools[base.kind].append(base)

    first: dict[frozenset, tuple[int, int]] = {}
    for ti, cmds in enumerate(trajs):
        st = states[ti]
        for t in range(len(cmds) + 1):
            first.setdefault(st[t], (ti, t))
            if t >= starts[ti]:  # the random first actions of an intermediate start are no planning labels
                add(("planning", st[t], cmds[t] if t < len(cmds) else "END"), Base("planning", ti, t))
            if t < len(cmds):
                add(("goal", st[t], st[-1]), Base("goal", ti, t))
            for n in range(1, min(MAX_FORWARD, len(cmds) - t) + 1):
                add(("forward", st[t], st[t + n]), Base("forward", ti, t, n))
    for state, (ti, t) in first.items():
        add(("grounding", state), Base("grounding", ti, t))
        ok = set(verifier.executable(state, space))
        for a in sorted(ok):
            add(("world_model", state, a), Base("world_model", ti, t, action=a))
        bad = [a for a in space if a not in ok]
        for a in rng.sample(bad, min(6, len(bad))):
            r = verifier.step(state, a).report
            if not r.valid and r.unmet:
                add(("precondition", state, a), Base("precondition", ti, t, action=a))
    for k in KINDS:
        rng.shuffle(pools[k])
    return pools


def _plan_bases(trajs: list[tuple[str, ...]], starts: list[int], states: list[list[frozenset]],
                kinds: tuple[str, ...], rng: random.Random) -> dict[str, list[Base]]:
    """The bases of the trajectory kinds only (planning, goal, forward): no per-state action scan."""
    pools: dict[str, list[Base]] = {k: [] for k in KINDS}
    seen: set = set()
    for ti, cmds in enumerate(trajs):
        st = states[ti]
        for t in range(len(cmds) + 1):
            cands = []
            if t >= starts[ti]:
                cands.append((("planning", st[t], cmds[t] if t < len(cmds) else "END"), Base("planning", ti, t)))
            if t < len(cmds):
                cands.append((("goal", st[t], st[-1]), Base("goal", ti, t)))
            for n in range(1, min(MAX_FORWARD, len(cmds) - t) + 1):
                cands.append((("forward", st[t], st[t + n]), Base("forward", ti, t, n)))
            for key, base in cands:
                if base.kind in kinds and key not in seen:
                    seen.add(key)
                    pools[base.kind].append(base)
    for k in KINDS:
        rng.shuffle(pools[k])
    return pools


def _variants(kind: str) -> list[dict[str, int]]:
    if kind == "grounding":
        return [{"shuffle": s, "naming": m, "template": p}
                for m, s, p in product(range(NAMINGS), range(SHUFFLES), range(GROUNDING_TEMPLATES))]
    ends = range(len(END_STATES)) if kind == "goal" else [None]
    out = []
    for m, s, p, e in product(range(NAMINGS), range(SHUFFLES), range(PHRASINGS), ends):
        v = {"shuffle": s, "naming": m, "phrasing": p}
        if e is not None:
            v["end"] = e
        out.append(v)
    return out


def _order(pools: dict[str, list[Base]], quota: int) -> Iterator[Base]:
    """Bases in the order their variants are taken: always the kind furthest below its share
    (so a small quota still has every kind), then whatever kind has bases left."""
    taken = {k: 0 for k in KINDS}
    given = {k: 0.0 for k in KINDS}
    while True:
        left = [k for k in KINDS if taken[k] < len(pools[k])]
        if not left:
            return
        k = min(left, key=lambda k: (given[k] / (SHARES[k] * quota), KINDS.index(k)))
        given[k] += FACTORS[k]
        taken[k] += 1
        yield pools[k][taken[k] - 1]


def scene_samples(seed: int, index: int, cache: PlanCache, *, quota: int = SAMPLES_PER_SCENE,
                  intermediate: bool = True, kinds: tuple[str, ...] = (), variants: int = 0,
                  prompt: str = "", cells: tuple[str, ...] = (), orders: str = "swaps",
                  reorders: int = 3) -> tuple[list[dict[str, Any]], SceneStats]:
    """The samples of scene ``index`` of dataset seed ``seed`` (at most ``quota``), deduplicated.

    ``kinds``: only these sample kinds (all six when empty); ``variants``: at most this many
    augmentation variants per base sample (all of the paper's factors when 0), a different
    subset for each base; ``prompt``: ``"compact"`` writes planning samples in the compact
    policy template's form (gsr_sym/templates/compact.toml); ``cells``: the scenes of these
    GSR-Bench cells only, in turn (all nine when empty); ``orders``: how other orders of the plan
    are found (:func:`~gsr_sym.data.trajectories.reorderings`), at most ``reorders`` of them.  The defaults give the engine's
    original samples, byte for byte.
    """
    task = scene_task(seed, index, tuple(cells))
    rng = random.Random(f"gsr-sym/data/{seed}/{index}")
    problem, trajectories = build_trajectories(task, cache, rng, intermediate=intermediate, orders=orders,
                                               reorders=reorders)
    scene_id = content_hash(task.graph)
    if not trajectories:
        return [], SceneStats(index, task.id, scene_id, 0, 0, "no plan")
    trajs = [t.commands for t in trajectories]
    goal = ids_goal(problem)
    maps = [{n.id: n.id for n in problem.graph.nodes}, rename_map(problem.graph, rng)]
    worlds = []
    for mapping in maps:
        words = word_map(mapping)
        graph = rename_graph(problem.graph, mapping)
        g = rename_ids(goal, mapping)
        prob = compile_graph(graph, goal=g)
        ver = Verifier(prob)
        states = []
        for cmds in trajs:
            st = [prob.init]
            for c in cmds:
                r = ver.step(st[-1], rename_ids(c, mapping))
                if not r.report.valid:
                    raise LabelError(f"{task.id}: '{c}' does not execute in the renamed scene")
                st.append(r.state)
            states.append(st)
        instr = tuple(rename_text(p, words) for p in phrasings(task.instruction, task.family.paraphrases, scene_id))
        worlds.append((mapping, prob, ver, states, g, instr, {}))
    pools = _bases(trajs, [t.start for t in trajectories], worlds[0][3], worlds[0][2], worlds[0][2].commands(), rng,
                   tuple(kinds))
    meta = {"scene_id": scene_id, "task": task.id, "cell": task.cell, "split": split_of(scene_id)}
    rows: list[dict[str, Any]] = []
    ids: set[str] = set()
    for base in _order(pools, quota):
        if len(rows) >= quota:
            break
        vs = _variants(base.kind)
        if variants:
            first = stable_int(f"{scene_id}/{base.kind}/{base.traj}/{base.t}/{base.n}/{base.action}", "variants") % len(vs)
            vs = (vs[first:] + vs[:first])[:variants]
        for v in vs:
            if len(rows) >= quota:
                break
            mapping, prob, _, states, g, instr, jcache = worlds[v["naming"]]
            state = states[base.traj][base.t]
            sj = jcache.get(state)
            if sj is None:
                sj = jcache[state] = scene_json(prob.to_graph(state, check=False))
            cmds = trajs[base.traj]
            if base.kind in ("world_model", "precondition"):
                actions = [rename_ids(base.action or "", mapping)]
            elif base.kind == "forward":
                actions = [rename_ids(c, mapping) for c in cmds[base.t:base.t + base.n]]
            elif base.kind in ("planning", "goal"):
                actions = [rename_ids(c, mapping) for c in cmds[base.t:]]
            else:
                actions = []
            key = f"{scene_id}/{base.kind}/{base.traj}/{base.t}/{base.n}/{base.action}"
            params: dict[str, Any] = {"seed": stable_int(key, v["shuffle"]), "naming": v["naming"]}
            if base.kind == "forward":
                params["seed2"] = stable_int(key, v["shuffle"], "after")
            if "template" in v:
                params["template"] = v["template"]
            if "end" in v:
                params["end"] = v["end"]
            if prompt and base.kind == "planning":
                params["prompt"] = prompt
                params["shuffle"] = v["shuffle"]
            text = None
            if base.kind != "grounding":
                text = instr[min(v["phrasing"], len(instr) - 1)]
                params["phrasing"] = v["phrasing"]
            row = make_row(base.kind, sj, g if base.kind != "grounding" else None, text, actions, params, meta)
            if row["id"] not in ids:
                ids.add(row["id"])
                rows.append(row)
    return rows, SceneStats(index, task.id, scene_id, len(trajs), len(rows))
