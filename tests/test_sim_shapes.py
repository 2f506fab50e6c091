"""Issue 21 item 4: things have their shapes at the catalogue's sizes, and a scene the physics must
change to build (a box too small for its contents) is reported."""

from __future__ import annotations

import pytest

pytest.importorskip("pybullet")
pytest.importorskip("ompl")

from gsr_sym.scene_graph import from_dict  # noqa: E402
from gsr_sym.sim.engine import Engine  # noqa: E402
from gsr_sym.sim.extract import extract  # noqa: E402
from gsr_sym.sim.shapes import shape_for  # noqa: E402
from gsr_sym.sim.world import build  # noqa: E402
from gsr_sym.tasks.assets import catalogue  # noqa: E402
from gsr_sym.tasks.freeze import load_task  # noqa: E402


def _node(nid: str, asset: str, states=()) -> dict:
    a = catalogue()[asset]
    return {"id": nid, "category": a.category, "attributes": {"asset": asset, "color": a.color or "white"},
            "states": list(states)}


def test_shapes_keep_the_catalogue_sizes_and_their_parts():
    cat = catalogue()
    for name in ("bowl_white", "plate_white", "mug_red", "ketchup", "milk", "cube_red", "basket", "tray_wood"):
        a = cat[name]
        sh = shape_for(a.category, a.size)
        assert all(x <= y + 1e-9 for x, y in zip(sh.size, a.size)), (name, sh.size, a.size)
        assert sh.size[0] == pytest.approx(a.size[0]) and sh.size[2] == pytest.approx(a.size[2]), name
    bowl = shape_for("bowl", cat["bowl_white"].size)
    assert bowl.concave and bowl.grasp == "rim" and len(bowl.parts) > 8  # a bottom and a ring of walls
    mug = shape_for("mug", cat["mug_red"].size)
    cup_edge = max(p.pos[0] + p.dims[0] for p in mug.parts[:-3])
    assert min(p.pos[0] for p in mug.parts[-3:]) > cup_edge - 0.01  # the handle stands out of the cup
    bottle = shape_for("ketchup", cat["ketchup"].size)
    assert bottle.grasp == "top" and bottle.width is not None and bottle.width < min(cat["ketchup"].size[:2])
    plate = shape_for("plate", cat["plate_white"].size)
    assert plate.parts[0].geom == "cylinder" and plate.parts[0].dims[1] < plate.size[2]  # a disc under a rim
    assert shape_for("cutting_board", cat["cutting_board"].size).grasp == "none"


def test_a_bowl_is_concave_and_holds_what_is_put_in_it():
    graph = from_dict({"nodes": [{"id": "table", "category": "table"}, _node("bowl_1", "bowl_white"),
                                 _node("cube_1", "cube_red")],
                       "edges": [["bowl_1", "ontop", "table"], ["cube_1", "inside", "bowl_1"]]})
    with build(graph, seed=0) as w:
        g = extract(w)
        assert str(g.support_of("cube_1")) == "cube_1 inside bowl_1"
        blo, bhi = w.aabb("bowl_1")
        clo, _ = w.aabb("cube_1")
        assert clo[2] < blo[2] + 0.02 < bhi[2]  # the cube rests on the bowl's bottom, below its rim


def test_what_the_fingers_cannot_take_fails_as_no_grasp():
    graph = from_dict({"nodes": [{"id": "table", "category": "table"}, _node("board_1", "cutting_board")],
                       "edges": [["board_1", "ontop", "table"]]})
    with build(graph, seed=0) as w:
        log = Engine(w).execute("pick", ("board_1", "table"))
        assert not log.success and log.cause == "no_grasp", log.to_dict()


def test_a_box_too_small_for_its_contents_is_widened_and_reported():
    with build(load_task("sas-complex-00").graph, seed=0) as w:  # seven things, two 19 cm tall, in one box
        assert any(n.startswith("yellow_box: widened") for n in w.notes), w.notes
        assert any("tallest content" in n for n in w.notes), w.notes
        g = extract(w)
        inside = [e.source for e in g.edges if e.relation == "inside" and e.target == "yellow_box"]
        assert len(inside) == 7 and "closed" in g.node("yellow_box").states


def _on_table(cubes: dict[str, tuple[float, float]]):
    nodes = [{"id": "table", "category": "table", "attributes": {"asset": "table"},
              "aabb": {"min": [-0.6, -0.4, 0.0], "max": [0.6, 0.4, 0.75]}}]
    edges = []
    for nid, (x, y) in cubes.items():
        n = _node(nid, "cube_red")
        n["aabb"] = {"min": [x - 0.025, y - 0.025, 0.75], "max": [x + 0.025, y + 0.025, 0.80]}
        nodes.append(n)
        edges.append([nid, "ontop", "table"])
    return from_dict({"nodes": nodes, "edges": edges})


def test_the_scene_files_own_places_are_used_when_they_do_not_collide():
    spots = {"cube_1": (-0.3, 0.1), "cube_2": (0.25, -0.2)}
    with build(_on_table(spots), seed=0) as w:
        assert w.notes == []
        t, _ = w.pose("table")
        for nid, (x, y) in spots.items():
            pos, _ = w.pose(nid)
            assert abs(pos[0] - t[0] - x) < 0.01 and abs(pos[1] - t[1] - y) < 0.01, (nid, pos)


def test_colliding_places_are_reported_and_laid_out_apart():
    with build(_on_table({"cube_1": (0.0, 0.0), "cube_2": (0.02, 0.0)}), seed=0) as w:
        assert any("cube_1 and cube_2" in n and "into each other" in n for n in w.notes), w.notes
        a, b = w.aabb("cube_1"), w.aabb("cube_2")
        assert a[1][0] <= b[0][0] + 1e-3 or b[1][0] <= a[0][0] + 1e-3 or a[1][1] <= b[0][1] + 1e-3 \
            or b[1][1] <= a[0][1] + 1e-3  # apart in the physics


def test_parts_with_no_physics_model_are_refused_and_counted_as_no_model():
    from gsr_sym.bench.runner import Episode, physics_summary
    from gsr_sym.sim.errors import SimError

    graph = from_dict({"nodes": [{"id": "table", "category": "table"},
                                 {"id": "caddy_1", "category": "caddy", "parts": ["caddy_1_left"]},
                                 {"id": "caddy_1_left", "category": "compartment"}],
                       "edges": [["caddy_1", "ontop", "table"]]})
    with pytest.raises(SimError, match="no physics model for a caddy with compartment parts"):
        build(graph, seed=0)
    ep = Episode("libero-long-09", "libero-long", 0, 0.0, "planner", 0.0, False, 0, False, None,
                 ({"physics_error": "node 'caddy_1': no physics model"},))
    s = physics_summary([ep])
    assert s["cells"]["libero-long"]["not_built"] == 1 and s["cells"]["libero-long"]["agreement"] is None
    assert s["causes"]["no_model"]["count"] == 1
