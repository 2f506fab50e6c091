"""The household domain: affordances as data, regions, next to / under, and the BDDL import onto it."""

import json

import pytest

from gsr_sym import Verifier, compile_graph, scene_graph
from gsr_sym.bddl import import_task, read_bddl
from gsr_sym.errors import GoalError, TaxonomyError
from gsr_sym.planning import solve, to_command
from gsr_sym.resources import resolve_domain
from gsr_sym.taxonomy import taxonomy_from_dict

HOUSEHOLD = "problems/bddl/household_kitchen.bddl"


def _graph(nodes, edges, holding=None):
    return scene_graph.from_dict({"nodes": nodes, "edges": edges, "robot": {"holding": holding}})


def _kitchen():
    return _graph([{"id": "table", "category": "table"}, {"id": "cabinet_1", "category": "cabinet",
                                                          "parts": ["drawer_1"]},
                   {"id": "drawer_1", "category": "drawer", "states": ["closed"]},
                   {"id": "bowl_1", "category": "bowl"}, {"id": "bowl_2", "category": "bowl"},
                   {"id": "plate_1", "category": "plate"}, {"id": "stove_1", "category": "stove"},
                   {"id": "pot_1", "category": "pot"}, {"id": "toaster_1", "category": "toaster"},
                   {"id": "can_1", "category": "can"},
                   {"id": "table_right_of_plate", "category": "region",
                    "attributes": {"side": "right_of", "anchor": "plate_1"}},
                   {"id": "table_under_region", "category": "region", "attributes": {"side": "under",
                                                                                    "anchor": "table"}}],
                  [["bowl_1", "ontop", "table"], ["bowl_2", "ontop", "table"], ["plate_1", "ontop", "table"],
                   ["pot_1", "ontop", "table"], ["toaster_1", "ontop", "table"], ["can_1", "inside", "bowl_2"]])


def test_the_domain_types_and_the_taxonomy_agree():
    bundle = resolve_domain("household")
    tax, dom = bundle.taxonomy, bundle.domain
    leaves = set(dom.leaf_types) - {"color", "count"}
    assert leaves == set(tax.categories)                  # every category is a leaf type, and back
    for c in tax.categories.values():
        assert c.movable == dom.is_subtype(c.type, "movable")
        assert c.capacity is not None or c.kind == "furniture"   # unlimited room is furniture's only
        assert c.capacity is None or 0 <= c.capacity <= 9
        if c.kind == "box":
            assert c.openable and c.container and c.capacity == 1
    cats = tax.categories
    assert cats["stove"].switchable and cats["stove"].support and cats["stove"].capacity is None
    assert cats["toaster"].movable and cats["toaster"].switchable   # small appliances are graspable
    assert cats["bowl"].container and cats["bowl"].capacity == 1 and cats["plate"].capacity == 1
    assert cats["tray"].capacity == 3 and cats["cutting_board"].capacity == 2   # numbers: counted room
    assert cats["shelf"].capacity == 4 and cats["table"].capacity is None
    assert cats["bowl"].fits_inside(cats["drawer"]) and cats["can"].fits_inside(cats["bowl"])
    assert not cats["drawer"].fits_inside(cats["bowl"]) and not cats["bowl"].fits_inside(cats["bowl"])
    assert cats["bag"].fits_inside(cats["car"])           # containers into containers


@pytest.mark.parametrize("entry, message", [
    ({"graspable": True, "support": "unlimited"}, "graspable is true, but its type is not under 'movable'"),
    ({"support": 10}, "a support capacity of 10: a counted capacity is at most 9"),
    ({"support": "lots"}, "'support' is true, false, a capacity"),
    ({"support": "unlimited", "holds": 2}, "'holds' is for containers"),
    ({"support": "unlimited", "wheels": 4}, "unknown flag(s) ['wheels']"),
])
def test_a_taxonomy_entry_that_does_not_fit_its_type_is_refused(entry, message):
    bundle = resolve_domain("household")
    data = json.loads(bundle.path.with_name("household.taxonomy.json").read_text())
    data["categories"]["table"] = entry
    with pytest.raises(TaxonomyError, match="categories.table") as exc:
        taxonomy_from_dict(data, bundle.domain, source="t.json")
    assert message in str(exc.value)


def test_a_graspable_container_holds_only_smaller_things():
    bundle = resolve_domain("household")
    data = json.loads(bundle.path.with_name("household.taxonomy.json").read_text())
    data["categories"]["bowl"]["holds"] = 2
    with pytest.raises(TaxonomyError, match="holds 2 must be below its size 2"):
        taxonomy_from_dict(data, bundle.domain)


def test_affordances_compile_to_static_facts():
    p = compile_graph(_kitchen(), "household")
    s = p.static
    assert ("fits", "bowl_1", "drawer_1") in s and ("fits", "can_1", "bowl_1") in s
    assert ("fits", "plate_1", "bowl_1") not in s and ("fits", "bowl_1", "bowl_2") not in s
    assert {("switchable", "stove_1"), ("switchable", "toaster_1"), ("support", "stove_1")} <= s
    assert ("anchored", "table_right_of_plate", "plate_1") in s and ("beneath", "table_under_region", "table_obj") in s
    assert ("turned-off", "stove_1") in p.init and ("turned-off", "toaster_1") in p.init


def test_household_plans_the_tasks_gsr_cannot():
    g = _kitchen()
    goal = ("(and (inside bowl_1 drawer_1) (closed drawer_1) (ontop pot_1 stove_1) (turned-on stove_1) "
            "(ontop plate_1 bowl_2) (inside toaster_1 cabinet_1_drawer_missing))")
    with pytest.raises(GoalError, match="unknown object 'cabinet_1_drawer_missing'"):
        compile_graph(g, "household", goal=goal)
    goal = "(and (inside bowl_1 drawer_1) (closed drawer_1) (ontop pot_1 stove_1) (turned-on stove_1) (ontop plate_1 bowl_2))"
    p = compile_graph(g, "household", goal=goal)
    res = solve(p, "fast-downward")
    assert res.solved and Verifier(p).verify([*res.commands, "END"]).success
    toast = compile_graph(g, "household", goal="(and (ontop toaster_1 stove_1) (turned-on toaster_1))")
    res = solve(toast, "fast-downward")
    assert res.solved and Verifier(toast).verify(res.commands).success


def test_wrong_plans_get_the_right_kind_and_a_sentence():
    v = Verifier(compile_graph(_kitchen(), "household"))
    r = v.verify(["pick bowl_1", "place inside drawer_1"])
    assert r.steps[1].error.value == "missing_step"
    assert r.steps[1].message == "drawer_1 is closed; place inside needs it open"
    r = v.verify(["pick plate_1", "place inside bowl_1"])
    assert r.steps[1].error.value == "affordance"
    assert r.steps[1].message == "plate_1 is a plate; it does not fit inside bowl_1 (a bowl)"
    r = v.verify(["turn on bowl_1"])
    assert (r.steps[0].error.value, r.steps[0].message) == ("affordance", "bowl_1 is a bowl; it cannot be turned on or off")
    r = v.verify(["pick pot_1", "place on bowl_2", "pick plate_1", "place on bowl_2"])
    assert r.steps[1].valid and r.steps[3].error.value == "wrong_order"   # a bowl is a support for one thing
    r = v.verify(["pick bowl_1", "place on plate_1", "pick pot_1", "place on plate_1"])
    assert r.steps[3].error.value == "wrong_order" and r.steps[3].message == (
        "bowl_1 is on top of plate_1; place on needs nothing on it")   # a plate holds one thing
    r = v.verify(["pick bowl_1", "place on table_left_of_plate"])
    assert r.steps[1].error.value == "hallucination" and r.steps[1].suggestion is not None
    r = v.verify(["pick cabinet_1"])
    assert r.steps[0].error.value == "affordance" and "cabinet_1 is a cabinet" in r.steps[0].message


def test_regions_next_to_and_under_are_goal_relations():
    g = _kitchen()
    p = compile_graph(g, "household", goal="(beside bowl_1 plate_1)")
    assert Verifier(p).score(p.init)[1]                  # both on the table: next to each other
    p = compile_graph(g, "household", goal="(and (beside bowl_1 plate_1) (not (ontop bowl_1 table)))")
    res = solve(p, "fast-downward")
    assert res.solved and res.commands == ("pick bowl_1", "place on table_right_of_plate")
    p = compile_graph(g, "household", goal="(forall (?b - bowl) (under ?b table))")
    res = solve(p, "fast-downward")
    assert res.solved and Verifier(p).verify(res.commands).success
    assert {c for c in res.commands if c.startswith("place")} == {"place on table_under_region"}
    with pytest.raises(GoalError, match="no region lies under plate_1; add a region node with attributes side"):
        compile_graph(g, "household", goal="(under bowl_1 plate_1)")
    with pytest.raises(GoalError, match="unknown predicate 'beside'"):
        compile_graph(scene_graph.load("problems/examples/stack_chairs.scene.json"), "gsr",
                      goal="(beside yellow_chair blue_chair)")   # gsr keeps its goals: no such relation


def test_place_next_to_is_a_meta_skill_of_the_domain():
    p = compile_graph(_kitchen(), "household")
    v = Verifier(p)
    from gsr_sym.actions import VERB_TEXT

    if "place_next_to" in VERB_TEXT:  # the command form (actions.py)
        r = v.verify(["pick can_1", "place next to plate_1"])
        assert r.valid and r.steps[1].action == "(place-next-to can_1 plate_1 table_obj)"
        gsr = Verifier(compile_graph(scene_graph.load("problems/examples/stack_chairs.scene.json"), "gsr"))
        assert gsr.verify(["pick yellow_chair", "place next to blue_chair"]).steps[1].error.value == "unknown_action"
    r = v.verify(["pick can_1", "(place-next-to can_1 plate_1 table)"])
    assert r.valid and [str(e) for e in r.steps[1].delta.added_edges] == ["can_1 beside plate_1", "can_1 ontop table"]
    r = v.verify(["pick can_1", "(place-next-to can_1 drawer_1 table)"])
    assert r.steps[1].error.value == "missing_step"
    assert r.steps[1].message == "drawer_1 is not on table; place next to puts things on the support of drawer_1"
    from gsr_sym.actions import VERB_TEXT
    expected = "place next to plate_1" if "place_next_to" in VERB_TEXT else "(place-next-to can_1 plate_1 table_obj)"
    assert to_command(p, "(place-next-to can_1 plate_1 table_obj)") == expected


def test_the_household_bddl_file_imports_with_its_goal_as_written(tmp_path):
    im = import_task(read_bddl(HOUSEHOLD))
    assert im.domain == "household" and not im.weakened and im.dropped == ()
    nodes = {n["id"]: n for n in im.scene["nodes"]}
    assert nodes["flat_stove_1"]["category"] == "stove"           # a switchable support, no burner node
    assert nodes["kitchen_table_plate_right_region"]["attributes"] == {
        "bddl": "plate_right_region of kitchen_table", "side": "right_of", "anchor": "plate_1"}
    assert nodes["desk_caddy_1_front_contain_region"]["category"] == "compartment"
    assert "desk_caddy_1_front_contain_region" in nodes["desk_caddy_1"]["parts"]
    assert "kitchen_table_plate_init_region" not in nodes          # a region the goal does not name: the table
    p = compile_graph(scene_graph.from_dict(im.scene), "household", goal=im.goal)
    res = solve(p, "fast-downward")
    assert res.solved and Verifier(p).verify([*res.commands, "END"]).success
    step = Verifier(p).verify(["pick akita_black_bowl_1", "place inside wooden_cabinet_1_top_region"]).steps[1]
    assert step.error.value == "missing_step"
    assert step.message == "wooden_cabinet_1_top_region is closed; place inside needs it open"
    step = Verifier(p).verify(["pick akita_black_bowl_1", "place on kitchen_table_plate_left_region"]).steps[1]
    assert step.error.value == "hallucination" and step.suggestion


def test_behavior_next_to_and_under_become_regions():
    im = import_task(read_bddl("problems/bddl/behavior_style.bddl"))
    assert "(beside basket_n_01_1 countertop_n_01_1)" in im.goal
    nodes = {n["id"]: n for n in im.scene["nodes"]}
    assert nodes["countertop_n_01_1_next_to_region"]["attributes"]["side"] == "next_to"
    assert not any("next-to" in d.why for d in im.dropped)
    p = compile_graph(scene_graph.from_dict(im.scene), "household", goal=im.goal)
    res = solve(p, "fast-downward")
    assert res.solved and Verifier(p).verify(res.commands).success


def test_the_gsr_domain_is_untouched_by_the_household_data():
    tax = resolve_domain("gsr").taxonomy.categories
    assert tax["bowl"].container and not tax["bowl"].support and not tax["bowl"].packable
    assert tax["table"].capacity is None and tax["plate"].capacity == 1 and tax["oven"].switchable
    p = compile_graph(scene_graph.load("problems/examples/closed_box.scene.json"), "gsr")
    assert not any(a[0] in ("fits", "switchable", "anchored") for a in p.init)


def test_under_and_next_to_in_the_initial_state_place_what_nothing_else_places():
    text = ("(define (problem t) (:domain igibson)\n (:objects table.n.02_1 - table.n.02\n notebook.n.01_1 - notebook.n.01\n"
            " floor.n.01_1 - floor.n.01\n mug.n.04_1 - mug.n.04\n cup.n.01_1 - cup.n.01)\n"
            " (:init (under notebook.n.01_1 table.n.02_1) (onfloor mug.n.04_1 floor.n.01_1) (under mug.n.04_1 table.n.02_1)"
            " (nextto cup.n.01_1 mug.n.04_1))\n"
            " (:goal (and (ontop ?notebook.n.01_1 ?table.n.02_1) (under ?cup.n.01_1 ?table.n.02_1))))")
    from gsr_sym.bddl import parse_bddl

    im = import_task(parse_bddl(text, source="t.bddl"))
    edges = {e[0]: (e[1], e[2]) for e in im.scene["edges"]}
    assert edges["notebook_n_01_1"] == ("ontop", "table_n_02_1_under_region")
    assert edges["mug_n_04_1"] == ("ontop", "floor_n_01_1")       # where it stands wins over under
    assert edges["cup_n_01_1"] == ("ontop", "floor_n_01_1")       # next to the mug: on the mug's support
    p = compile_graph(scene_graph.from_dict(im.scene), "household", goal=im.goal)
    res = solve(p, "fast-downward")
    assert res.solved and Verifier(p).verify(res.commands).success


def test_an_anchor_must_be_a_node_and_a_side_one_of_the_known():
    from gsr_sym.errors import CompileError

    for attrs, msg in (({"anchor": "nope", "side": "left_of"}, "anchor 'nope' is not a node"),
                       ({"anchor": "table", "side": "above"}, "side 'above' of an anchored region is one of")):
        g = _graph([{"id": "table", "category": "table"}, {"id": "r", "category": "region", "attributes": attrs}], [])
        with pytest.raises(CompileError, match=msg):
            compile_graph(g, "household")


def test_stacks_stand_inside_containers_but_nothing_goes_onto_what_it_carries():
    g = _graph([{"id": "table", "category": "table"}, {"id": "fridge_1", "category": "fridge", "states": ["open"]},
                {"id": "tray_1", "category": "tray"}, {"id": "food_1", "category": "food"},
                {"id": "bowl_1", "category": "bowl"}, {"id": "cube_1", "category": "cube"},
                {"id": "book_1", "category": "book"}],
               [["tray_1", "inside", "fridge_1"], ["food_1", "ontop", "table"], ["bowl_1", "ontop", "table"],
                ["cube_1", "inside", "bowl_1"], ["book_1", "ontop", "table"]])
    p = compile_graph(g, "household", goal="(and (ontop food_1 tray_1) (inside tray_1 fridge_1))")
    v = Verifier(p)
    assert v.verify(["pick food_1", "place on tray_1"]).success        # a tray of food in the fridge
    r = v.verify(["pick bowl_1", "place on cube_1"])                     # the cube is inside the bowl
    assert r.steps[1].error.value == "affordance"
    assert r.steps[1].message == "bowl_1 is a bowl, too big to stand on cube_1 (a cube)"
    r = v.verify(["pick food_1", "place on tray_1", "pick tray_1"])
    assert r.steps[2].error.value == "wrong_order"                      # take the food off first (it was clear)
    stacked = _graph([{"id": "table", "category": "table"}, {"id": "fridge_1", "category": "fridge"},
                      {"id": "tray_1", "category": "tray"}, {"id": "food_1", "category": "food"}],
                     [["tray_1", "inside", "fridge_1"], ["food_1", "ontop", "tray_1"]])
    assert ("ontop", "food_1", "tray_1") in compile_graph(stacked, "household").init


def test_the_import_report_lists_the_nodes_it_made(capsys):
    from gsr_sym.cli.imports import main

    im = import_task(read_bddl(HOUSEHOLD))
    made = {i: (c, w) for i, c, w in im.made}
    assert made["kitchen_table_plate_right_region"] == ("region", "plate_right_region of kitchen_table; right of plate_1")
    assert made["wooden_cabinet_1_top_region"] == ("drawer", "top_region of wooden_cabinet_1")
    assert im.report_dict()["made"][0]["id"] == next(iter(made))
    assert main([HOUSEHOLD]) == 0
    assert ("  region  kitchen_table_plate_right_region: plate_right_region of kitchen_table; right of plate_1"
            in capsys.readouterr().out)
