import pytest

from gsr_sym.compile import compile_graph
from gsr_sym.scene_graph import from_dict


def make_graph(nodes, edges=(), holding=None):
    """Build a graph from compact tuples: nodes (id, category, {attrs}, [states], [parts])."""
    out = []
    for n in nodes:
        nid, cat, *rest = n
        d = {"id": nid, "category": cat}
        if rest and rest[0]:
            d["attributes"] = rest[0]
        if len(rest) > 1 and rest[1]:
            d["states"] = list(rest[1])
        if len(rest) > 2 and rest[2]:
            d["parts"] = list(rest[2])
        out.append(d)
    return from_dict({"nodes": out, "edges": [list(e) for e in edges], "robot": {"holding": holding}})


@pytest.fixture
def box_scene():
    """A closed red box, two red cubes (one under a blue cube), a three-drawer cabinet with the top one open."""
    g = make_graph(
        [("table", "table"), ("red_box", "box", {"color": "red"}, ["closed"]),
         ("red_cube_1", "cube", {"color": "red"}), ("red_cube_2", "cube", {"color": "red"}),
         ("blue_cube_1", "cube", {"color": "blue"}), ("mug_1", "mug", {"color": "blue"}),
         ("cab", "cabinet", {}, [], ["d_top", "d_mid", "d_bot"]),
         ("d_top", "drawer", {}, ["open"]), ("d_mid", "drawer", {}, ["closed"]), ("d_bot", "drawer", {}, ["closed"]),
         ("coffee", "coffee_machine", {}, ["off"]), ("bowl_1", "bowl", {"color": "white"})],
        [("red_box", "ontop", "table"), ("red_cube_1", "ontop", "table"), ("red_cube_2", "ontop", "table"),
         ("blue_cube_1", "ontop", "red_cube_2"), ("mug_1", "ontop", "table"), ("cab", "ontop", "table"),
         ("coffee", "ontop", "table"), ("bowl_1", "ontop", "table")])
    return g


@pytest.fixture
def box_problem(box_scene):
    return compile_graph(box_scene, "gsr",
                         goal="(forall (?x - cube) (imply (has-color ?x red) (inside ?x red_box)))")
