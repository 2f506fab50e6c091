"""Algorithm 1 on the physics: every frozen GSR-Bench scene, built and settled, extracts to its source graph."""

from __future__ import annotations

import random

import pytest

pytest.importorskip("pybullet")
pytest.importorskip("ompl")

from gsr_sym.bench import task_ids  # noqa: E402
from gsr_sym.tasks.freeze import load_task  # noqa: E402
from gsr_sym.sim.extract import Thresholds, extract, scene_check  # noqa: E402
from gsr_sym.sim.world import build  # noqa: E402


def test_frozen_scenes_extract_to_their_source_graph():
    """Built, settled (collision-free: nothing sunk more than 3 mm into anything) and extracted, a
    seeded third of the frozen scenes gives back its source graph (benchmarks/bench_sim_extract.py
    runs all 180; the figure is in docs/physics.md)."""
    bad = {}
    ids = task_ids()
    assert len(ids) == 180
    for tid in random.Random(9).sample(ids, 60):
        diffs = scene_check(load_task(tid).graph, seed=0)
        if diffs:
            bad[tid] = diffs
    assert not bad, bad


def test_thresholds_decide_open_inside_and_ontop():
    graph = load_task("sas-complex-00").graph  # top drawer open, items inside a closed box
    with build(graph, seed=0) as world:
        g0 = extract(world)
        assert "open" in g0.node("cabinet_1_drawer_top").states
        # a drawer pulled out less than the threshold reads closed; past it, open
        art = world.joints["cabinet_1_drawer_middle"]
        world.p.resetJointState(art.body, art.joint, 0.04)
        assert "closed" in extract(world).node("cabinet_1_drawer_middle").states
        world.p.resetJointState(art.body, art.joint, 0.06)
        assert "open" in extract(world).node("cabinet_1_drawer_middle").states
        assert "open" in extract(world, Thresholds(drawer_open=0.05)).node("cabinet_1_drawer_middle").states
        assert "closed" in extract(world, Thresholds(drawer_open=0.07)).node("cabinet_1_drawer_middle").states
        # an item lifted clear of its box (its own height and 5 cm) is neither inside it nor on anything
        item = next(e.source for e in graph.edges if e.relation == "inside")
        body = world.bodies[item]
        pos, orn = world.p.getBasePositionAndOrientation(body)
        world.p.resetBasePositionAndOrientation(body, (pos[0], pos[1], pos[2] + world.sizes[item][2] + 0.05), orn)
        g1 = extract(world)
        assert g1.support_of(item) is None
        # put it on the table beside the box: on top of the table, not inside
        lo, hi = world.aabb("table")
        world.p.resetBasePositionAndOrientation(body, (hi[0] - 0.1, hi[1] - 0.1, hi[2] + world.sizes[item][2] / 2), orn)
        world.step(60)
        assert str(extract(world).support_of(item)) == f"{item} ontop table"


def test_extraction_is_deterministic():
    graph = load_task("gcg-complex-03").graph
    with build(graph, seed=3) as a, build(graph, seed=3) as b:
        ga, gb = extract(a), extract(b)
    assert ga.to_dict() == gb.to_dict()
