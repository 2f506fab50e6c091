"""LIBERO fidelity and one meaning for the household domain (issue 22): cabinets open only through
their drawers, fixtures stand on their support, shelf layers are parts of their shelf, ground PDDL
actions name mixed-case ids.  A small hand-made LIBERO-style file stands in for LIBERO's own."""

from gsr_sym import Verifier, compile_graph, scene_graph
from gsr_sym.bddl import import_task, parse_bddl
from gsr_sym.planning import solve

LIBERO = """(define (problem LIBERO_Study_Scene_1)
  (:domain robosuite)
  (:language put the mug on the top layer of the shelf and the book in the caddy)
  (:regions
    (caddy_init_region (:target study_table) (:ranges ((-0.2 -0.2 -0.1 -0.1))))
    (shelf_init_region (:target study_table) (:ranges ((0.1 0.1 0.2 0.2))))
    (cabinet_init_region (:target study_table) (:ranges ((0.3 0.3 0.4 0.4))))
    (top_region (:target wooden_cabinet_1))
    (bottom_region (:target wooden_cabinet_1))
    (top_side (:target wooden_cabinet_1))
    (back_contain_region (:target desk_caddy_1))
    (front_contain_region (:target desk_caddy_1))
    (top_region (:target wooden_two_layer_shelf_1))
    (bottom_region (:target wooden_two_layer_shelf_1))
  )
  (:fixtures
    study_table - study_table
    wooden_cabinet_1 - wooden_cabinet
    desk_caddy_1 - desk_caddy
    wooden_two_layer_shelf_1 - wooden_two_layer_shelf
  )
  (:objects
    white_yellow_mug_1 - white_yellow_mug
    black_book_1 - black_book
  )
  (:init
    (On desk_caddy_1 study_table_caddy_init_region)
    (On wooden_two_layer_shelf_1 study_table_shelf_init_region)
    (On wooden_cabinet_1 study_table_cabinet_init_region)
    (On white_yellow_mug_1 study_table)
    (On black_book_1 study_table)
    (Close wooden_cabinet_1_top_region)
  )
  (:goal (And (On white_yellow_mug_1 wooden_two_layer_shelf_1_top_region)
              (In black_book_1 desk_caddy_1_back_contain_region)))
)
"""


def _imported():
    return import_task(parse_bddl(LIBERO, source="study.bddl"))


def test_a_cabinet_opens_only_through_its_drawers():
    im = _imported()
    nodes = {n["id"]: n for n in im.scene["nodes"]}
    cab = nodes["wooden_cabinet_1"]
    assert cab["category"] == "dresser" and cab["parts"] == ["wooden_cabinet_1_top_region",
                                                              "wooden_cabinet_1_bottom_region"]
    problem = compile_graph(im.graph, "household", goal=im.goal)
    cat = problem.bundle.taxonomy.categories["dresser"]
    assert not cat.openable and not cat.container and cat.support
    v = Verifier(problem)
    assert not v.verify(["open wooden_cabinet_1"]).steps[0].valid
    assert v.verify(["open wooden_cabinet_1_top_region"]).steps[0].valid


def test_a_fixture_that_can_be_picked_stands_on_its_support():
    im = _imported()
    assert ["desk_caddy_1", "ontop", "study_table"] in im.scene["edges"]
    assert not any(e[0] in ("wooden_cabinet_1", "wooden_two_layer_shelf_1") for e in im.scene["edges"])
    v = Verifier(compile_graph(im.graph, "household", goal=im.goal))
    step = v.verify(["pick desk_caddy_1"]).steps[0]
    assert step.valid, step.message


def test_shelf_layers_are_parts_of_their_shelf_and_the_task_plans():
    im = _imported()
    nodes = {n["id"]: n for n in im.scene["nodes"]}
    assert nodes["wooden_two_layer_shelf_1"]["parts"] == ["wooden_two_layer_shelf_1_top_region",
                                                          "wooden_two_layer_shelf_1_bottom_region"]
    problem = compile_graph(im.graph, "household", goal=im.goal)
    res = solve(problem, "fast-downward")
    assert res.solved and Verifier(problem).verify([*res.commands, "END"]).success


def test_a_ground_action_names_a_mixed_case_id_whose_pddl_name_has_the_suffix():
    g = scene_graph.from_dict({"nodes": [{"id": "Table", "category": "table"}, {"id": "orange", "category": "fruit"}],
                               "edges": [["orange", "ontop", "Table"]]})
    problem = compile_graph(g, "household")
    assert problem.ids["Table"] == "table_obj"
    v = Verifier(problem)
    for action in ("(pick orange Table)", "(pick orange table_obj)", "(PICK ORANGE TABLE)"):
        step = v.verify([action]).steps[0]
        assert step.valid and step.action == "(pick orange_obj table_obj)", action
    assert v.verify(["(pick orange tabel)"]).steps[0].error.value == "hallucination"


def test_a_multi_colour_object_keeps_both_colours():
    im = _imported()
    mug = {n["id"]: n for n in im.scene["nodes"]}["white_yellow_mug_1"]
    assert mug["attributes"]["color"] == "white" and mug["attributes"]["colors"] == "white yellow"
    problem = compile_graph(im.graph, "household", goal="(and (has-color white_yellow_mug_1 yellow) "
                                                        "(has-color white_yellow_mug_1 white))")
    assert {a for a in problem.static if a[0] == "has-color"} >= {("has-color", "white_yellow_mug_1", "white"),
                                                                   ("has-color", "white_yellow_mug_1", "yellow")}
    assert Verifier(problem).verify(["END"]).success


def test_what_compile_writes_has_no_pddl_keyword_as_a_name():
    """VAL reads within, always, number … as keywords: the domain and every problem avoid them."""
    import re

    from gsr_sym.resources import resolve_domain

    words = {"within", "always", "number", "sometime", "at", "over", "start", "end", "all"}
    domain_text = resolve_domain("household").path.read_text()
    body = "\n".join(line.split(";")[0] for line in domain_text.splitlines())
    assert not words & set(re.findall(r"[A-Za-z][\w-]*", body))
    g = scene_graph.from_dict({"nodes": [{"id": "table", "category": "table"}, {"id": "always", "category": "tray"},
                                         {"id": "number", "category": "cup"}],
                               "edges": [["always", "ontop", "table"], ["number", "ontop", "always"]]})
    problem = compile_graph(g, "household", goal="(ontop number table)")
    names = set(re.findall(r"[A-Za-z][\w-]*", problem.to_pddl()))
    assert not words & names and {"always_obj", "number_obj", "room-for"} <= names
    res = solve(problem, "fast-downward")
    assert res.commands == ("pick number", "place on table")
