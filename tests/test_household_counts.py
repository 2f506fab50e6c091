"""The household domain's numeric capacities (a tray holds 3) and `place next to` as a beside edge.

Capacities are counted with count objects (``(level tray_1 count2)``) that the command never names:
the verifier fills them.  ``place next to X`` adds a beside pair that a pick of either end deletes.
Both must agree with unified-planning's reading of the same PDDL (the differential test at the end).
"""

import itertools
import json
import random

import pytest

from gsr_sym import Verifier, compile_graph, scene_graph
from gsr_sym.errors import CompileError, TaxonomyError
from gsr_sym.planning import solve
from gsr_sym.resources import resolve_domain
from gsr_sym.taxonomy import taxonomy_from_dict


def _graph(nodes, edges, holding=None):
    return scene_graph.from_dict({"nodes": [{"id": i, "category": c} for i, c in nodes], "edges": edges,
                                  "robot": {"holding": holding}})


def _trays():
    return _graph([("table", "table"), ("tray_1", "tray"), ("board_1", "cutting_board"), ("plate_1", "plate"),
                   ("cup_1", "cup"), ("cup_2", "cup"), ("cup_3", "cup"), ("cup_4", "cup"), ("mug_1", "mug")],
                  [["tray_1", "ontop", "table"], ["board_1", "ontop", "table"], ["plate_1", "ontop", "table"],
                   ["cup_1", "ontop", "table"], ["cup_2", "ontop", "table"], ["cup_3", "ontop", "table"],
                   ["cup_4", "ontop", "table"], ["mug_1", "ontop", "board_1"]])


def test_a_tray_of_capacity_3_takes_3_and_refuses_the_4th():
    p = compile_graph(_trays(), "household")
    assert ("level", "tray_1", "count0") in p.init and ("level", "board_1", "count1") in p.init
    assert {a for a in p.static if a[0] == "room-for" and a[1] == "tray_1"} == {
        ("room-for", "tray_1", f"count{k}") for k in (1, 2, 3)}
    _takes_3_and_refuses_the_4th(p, "tray_1", "place on", "ontop", "place-on-counted", "on")


def _takes_3_and_refuses_the_4th(p, holder: str, verb: str, relation: str, schema: str, room: str):
    """Cups 1-4 into ``holder`` (capacity 3): the counts filled in, the 4th refused in scene-graph
    words, no count atom as an edge or a state.  Returns the verifier and the plan."""
    v = Verifier(p)
    plan = [s for k in (1, 2, 3, 4) for s in (f"pick cup_{k}", f"{verb} {holder}")]
    r = v.verify(plan)
    assert [s.valid for s in r.steps] == [True] * 7 + [False]
    assert r.steps[5].action == f"({schema} cup_3 {holder} count2 count3)"   # the counts are filled in
    bad = r.steps[7]
    assert bad.error.value == "wrong_order"     # it had room before it was filled
    assert bad.message == f"{holder} already holds 3 things (its capacity); {verb} needs room {room} it"
    # in the scene graph's words only: the count atoms are neither edges nor states
    assert [str(e) for e in r.steps[5].delta.added_edges] == [f"cup_3 {relation} {holder}"]
    assert not r.steps[5].delta.states
    g = r.final_graph
    assert {n.id for n in g.nodes} == {n.id for n in p.graph.nodes} and all(not n.states for n in g.nodes)
    assert sorted(str(e) for e in g.edges if e.target == holder) == [f"cup_{k} {relation} {holder}" for k in (1, 2, 3)]
    return v, plan


def test_a_tray_already_full_in_the_scene_is_missing_a_step_and_a_pick_frees_a_slot():
    g = _graph([("table", "table"), ("tray_1", "tray"), ("cup_1", "cup"), ("cup_2", "cup"), ("cup_3", "cup"),
                ("cup_4", "cup")],
               [["tray_1", "ontop", "table"], ["cup_1", "ontop", "tray_1"], ["cup_2", "ontop", "tray_1"],
                ["cup_3", "ontop", "tray_1"], ["cup_4", "ontop", "table"]])
    v = Verifier(compile_graph(g, "household"))
    step = v.verify(["pick cup_4", "place on tray_1"]).steps[1]
    assert (step.error.value, step.message) == (
        "missing_step", "tray_1 already holds 3 things (its capacity); place on needs room on it")
    r = v.verify(["pick cup_1", "place on table", "pick cup_4", "place on tray_1"])
    assert r.valid and r.steps[0].action == "(pick-counted cup_1 tray_1 count2 count3)"
    assert r.steps[3].action == "(place-on-counted cup_4 tray_1 count2 count3)"
    # the tray can be picked only once nothing is on it: the last pick makes it clear again
    step = v.verify(["pick tray_1"]).steps[0]
    assert step.error.value == "missing_step" and step.message == (
        "cup_1, cup_2, cup_3 are on top of tray_1; pick needs nothing on it")
    # a plan may write the ground action, count objects included (as a planner prints it)
    assert v.verify(["pick cup_4", "(place-on-counted cup_4 tray_1 count3 count4)"]).steps[1].error.value == \
        "hallucination"                                         # no such count: the tray holds 3
    step = v.verify(["(pick-counted cup_1 tray_1 count1 count2)"]).steps[0]
    assert (step.error.value, step.message) == ("missing_step", "tray_1 holds 3 things on top, not 2")
    assert v.verify(["(pick-counted cup_1 tray_1 count2 count3)"]).valid
    empty = [s for k in (1, 2, 3) for s in (f"pick cup_{k}", "place on table")] + ["pick tray_1"]
    r = v.verify(empty)
    assert r.valid and r.steps[4].action == "(pick-last cup_3 tray_1 count0 count1)"


def test_capacities_are_numbers_in_the_taxonomy():
    bundle = resolve_domain("household")
    data = json.loads(bundle.path.with_name("household.taxonomy.json").read_text())
    assert data["categories"]["tray"]["support"] == 3 and data["categories"]["plate"]["support"] == 1
    for cat, cap, message in [("tray", 12, "a counted capacity is at most 9"),
                              ("box", 2, "a box (its lid) holds one thing on top")]:
        bad = json.loads(json.dumps(data))
        bad["categories"][cat]["support"] = cap
        with pytest.raises(TaxonomyError, match=f"categories.{cat}") as exc:
            taxonomy_from_dict(bad, bundle.domain)
        assert message in str(exc.value)
    gsr = resolve_domain("gsr")
    data = json.loads(gsr.path.with_name("gsr.taxonomy.json").read_text())
    item = next(c for c, e in data["categories"].items() if e.get("support") and gsr.taxonomy.categories[c].kind == "item")
    data["categories"][item]["support"] = 2
    with pytest.raises(TaxonomyError, match="this domain has no count of things on top"):
        taxonomy_from_dict(data, gsr.domain)      # the gsr domain keeps one thing per item support
    g = _graph([("table", "table"), ("board_1", "cutting_board"), ("cup_1", "cup"), ("cup_2", "cup"),
                ("cup_3", "cup")],
               [["board_1", "ontop", "table"], ["cup_1", "ontop", "board_1"], ["cup_2", "ontop", "board_1"],
                ["cup_3", "ontop", "board_1"]])
    with pytest.raises(CompileError, match="3 things stand on board_1; a cutting_board holds 2"):
        compile_graph(g, "household")


def test_a_shelf_of_capacity_4_counts_what_is_placed_on_it_and_next_to_things_on_it():
    g = _graph([("table", "table"), ("shelf_1", "shelf"), *((f"book_{k}", "book") for k in range(1, 6))],
               [["book_1", "ontop", "shelf_1"], *([f"book_{k}", "ontop", "table"] for k in range(2, 6))])
    p = compile_graph(g, "household", goal="(beside book_2 book_1)")
    assert ("level", "shelf_1", "count1") in p.init and ("clear", "shelf_1") in p.init   # furniture stays clear
    v = Verifier(p)
    r = v.verify(["pick book_2", "place next to book_1", "pick book_3", "place on shelf_1", "pick book_4",
                  "place on shelf_1", "pick book_5", "place on shelf_1"])
    assert [s.valid for s in r.steps] == [True] * 7 + [False]
    assert r.steps[1].action == "(place-next-to-counted book_2 book_1 shelf_1 count1 count2)"
    assert r.steps[3].action == "(place-on-surface-counted book_3 shelf_1 count2 count3)"
    assert r.steps[7].message == "shelf_1 already holds 4 things (its capacity); place on needs room on it"
    r = v.verify(["pick book_2", "place next to book_1", "pick book_1", "place on table"])
    assert r.valid and r.steps[2].action == "(pick-beside-counted book_1 shelf_1 book_2 count1 count2)"
    assert [str(e) for e in r.steps[2].delta.removed_edges] == ["book_1 beside book_2", "book_1 ontop shelf_1"]
    res = solve(p.with_goal("(and (ontop book_2 shelf_1) (ontop book_3 shelf_1) (ontop book_4 shelf_1) "
                            "(ontop book_5 shelf_1))"), "fast-downward")
    assert res.solved and "pick book_1" in res.commands      # four on the shelf: book_1 had to leave


def test_a_node_named_like_a_count_object_is_renamed():
    g = _graph([("table", "table"), ("tray_1", "tray"), ("count1", "cup")], [["count1", "ontop", "table"],
                                                                           ["tray_1", "ontop", "table"]])
    p = compile_graph(g, "household")
    assert p.ids["count1"] == "count1_obj" and p.objects["count1"] == "count"
    assert Verifier(p).verify(["pick count1", "place on tray_1"]).valid


@pytest.mark.parametrize("planner", ["fast-downward", "pyperplan"])
def test_planners_solve_a_task_that_needs_a_capacity_of_2(planner):
    goal = "(and (ontop cup_1 board_1) (ontop cup_2 board_1) (ontop board_1 tray_1))"
    g = _trays()
    if planner == "pyperplan":  # a blind search: a smaller scene
        g = _graph([(n.id, n.category) for n in g.nodes if n.id not in ("cup_3", "cup_4", "plate_1")],
                   [[e.source, e.relation, e.target] for e in g.edges if e.source not in ("cup_3", "cup_4", "plate_1")])
    p = compile_graph(g, "household", goal=goal)
    res = solve(p, planner)
    assert res.solved
    r = Verifier(p).verify([*res.commands, "END"])
    assert r.success
    # the mug had to leave the board first: it holds two things
    assert res.commands.index("pick mug_1") < max(i for i, c in enumerate(res.commands) if c == "place on board_1")


def _kitchen():
    return _graph([("table", "table"), ("counter_1", "counter"), ("plate_1", "plate"), ("cup_1", "cup"),
                   ("cup_2", "cup"), ("bowl_1", "bowl")],
                  [["plate_1", "ontop", "table"], ["cup_1", "ontop", "counter_1"], ["cup_2", "ontop", "counter_1"],
                   ["bowl_1", "ontop", "counter_1"]])


def test_place_next_to_adds_a_beside_edge_and_a_pick_removes_it():
    p = compile_graph(_kitchen(), "household", goal="(nextto cup_1 plate_1)")
    v = Verifier(p)
    r = v.verify(["pick cup_1", "place next to plate_1"])
    assert r.success
    step = r.steps[1]
    assert [str(e) for e in step.delta.added_edges] == ["cup_1 beside plate_1", "cup_1 ontop table"]
    edges = {str(e) for e in r.final_graph.edges}
    assert {"cup_1 beside plate_1", "cup_1 ontop table", "plate_1 ontop table"} <= edges
    # either end picked: the pair is no longer beside (the plate here, the cup below)
    r = v.verify(["pick cup_1", "place next to plate_1", "pick plate_1"])
    assert r.valid and r.steps[2].action == "(pick-beside plate_1 table_obj cup_1)"
    assert [str(e) for e in r.steps[2].delta.removed_edges] == ["cup_1 beside plate_1", "plate_1 ontop table"]
    assert not any(e.relation == "beside" for e in r.final_graph.edges)
    r = v.verify(["pick cup_1", "place next to plate_1", "pick cup_1", "place next to plate_1"])
    assert r.valid and [str(e) for e in r.steps[2].delta.removed_edges] == ["cup_1 beside plate_1",
                                                                           "cup_1 ontop table"]
    # one thing beside another at a time
    step = v.verify(["pick cup_1", "place next to plate_1", "pick cup_2", "place next to plate_1"]).steps[3]
    assert (step.error.value, step.message) == (
        "wrong_order", "plate_1 is already beside cup_1 (placed next to each other); "
        "place next to needs plate_1 beside nothing else")
    assert v.verify(["pick cup_1", "place next to plate_1", "pick cup_2", "place next to cup_1"]).steps[3].error


def test_a_nextto_goal_plans_and_the_plan_shows_the_beside_edge():
    p = compile_graph(_kitchen(), "household", goal="(and (nextto cup_1 plate_1) (not (ontop cup_1 counter_1)))")
    res = solve(p, "fast-downward")
    assert res.solved
    r = Verifier(p).verify([*res.commands, "END"])
    assert r.success
    ground = compile_graph(_kitchen(), "household", goal="(beside bowl_1 plate_1)")
    r = Verifier(ground).verify(["pick bowl_1", "(place-next-to bowl_1 plate_1 table)"])
    assert r.success and r.final_graph.edges[-1] == scene_graph.Edge("bowl_1", "beside", "plate_1")


def test_the_gsr_domain_has_no_counts_and_no_beside_fluent():
    p = compile_graph(scene_graph.load("problems/examples/stack_chairs.scene.json"), "gsr")
    assert not any(a[0] in ("level", "apart", "uncounted", "beside") for a in p.init)
    assert "count" not in set(p.objects.values())


def _walk(p, seed, n, verbs=("pick", "place on", "place next to", "place inside")):
    """A random plan of ``n`` commands, 70 % applicable where the plan has got to."""
    rng = random.Random(seed)
    v = Verifier(p)
    candidates = [f"{verb} {x.id}" for verb in verbs for x in p.graph.nodes]
    state, plan = p.init, []
    for _ in range(n):
        order = candidates[:]
        rng.shuffle(order)
        text = next((c for c in order if v.step(state, c).report.valid), order[0]) if rng.random() < 0.7 else order[0]
        state = v.step(state, text).state
        plan.append(text)
    return plan


@pytest.mark.parametrize("seed", range(8))
def test_the_plan_loop_reports_what_step_by_step_checking_reports(seed):
    """verify()'s fast path must not take the commands whose grounding depends on counts or pairs."""
    p = compile_graph(_trays(), "household", goal="(and (ontop cup_1 tray_1) (beside cup_2 plate_1))")
    v = Verifier(p)
    plan = _walk(p, seed, 40)
    plan += plan[:20]
    for _ in range(2):
        state = _loop_equals_steps(v, p, plan, seed)


def _loop_equals_steps(v, p, plan, seed):
    """verify()'s report equals step() at every step; returns the final state."""
    report = v.verify(plan)
    state, seen = p.init, set(p.init)
    for i, text in enumerate(plan):
        res = v.step(state, text, index=i, seen=frozenset(seen))
        assert report.steps[i] == res.report, (seed, i, text)
        state = res.state
        seen |= res.added
    assert report.final_state == state
    return state


def test_the_report_writer_writes_beside_pairs_as_to_graph_does():
    from gsr_sym.batch import ReportWriter, _GraphText

    p = compile_graph(_kitchen(), "household")
    gt, writer = _GraphText(p), ReportWriter()
    pairs = 0
    for seed in range(4):
        report = Verifier(p).verify(_walk(p, seed, 30))
        pairs += any(e.relation == "beside" for e in report.final_graph.edges)
        assert gt(report.final_state) == writer._graph_json(report.final_graph)
    assert pairs



# -- containers of counted room (a bowl holds 3, a basket 6) ---------------------------------------------------

def _bowls(inside=()):
    """A bowl (capacity 3), a basket (6) and cups; ``inside`` lists the cups already in the bowl."""
    return _graph([("table", "table"), ("bowl_1", "bowl"), ("basket_1", "basket"), ("sink_1", "sink"),
                   *((f"cup_{k}", "cup") for k in range(1, 6))],
                  [["bowl_1", "ontop", "table"], ["basket_1", "ontop", "table"],
                   *([f"cup_{k}", "inside" if k in inside else "ontop", "bowl_1" if k in inside else "table"]
                     for k in range(1, 6))])


def _taxonomy_with(**capacities):
    """The household bundle with some containers' capacities changed (a test taxonomy)."""
    from gsr_sym.resources import DomainBundle

    bundle = resolve_domain("household")
    data = json.loads(bundle.path.with_name("household.taxonomy.json").read_text())
    for cat, cap in capacities.items():
        data["categories"][cat]["container"] = cap
    return DomainBundle(bundle.domain, taxonomy_from_dict(data, bundle.domain), bundle.path)


def test_a_bowl_of_capacity_3_takes_3_inside_and_refuses_the_4th():
    p = compile_graph(_bowls(), "household")
    assert ("inner-level", "bowl_1", "count0") in p.init and ("inner-level", "basket_1", "count0") in p.init
    assert {a for a in p.static if a[0] == "inner-within" and a[1] == "bowl_1"} == {
        ("inner-within", "bowl_1", f"count{k}") for k in (1, 2, 3)}
    assert ("inner-uncounted", "sink_1") in p.static and ("inner-uncounted", "bowl_1") not in p.static
    v, plan = _takes_3_and_refuses_the_4th(p, "bowl_1", "place inside", "inside", "place-inside-counted", "in")
    # the basket holds 6 and the sink any number: both take the fourth cup
    assert v.verify([*plan[:6], "pick cup_4", "place inside basket_1"]).steps[7].action == \
        "(place-inside-counted cup_4 basket_1 count0 count1)"
    assert v.verify([*plan[:6], "pick cup_4", "place inside sink_1"]).steps[7].action == \
        "(place-inside cup_4 sink_1)"


def test_a_bowl_already_full_in_the_scene_is_missing_a_step_and_a_pick_frees_a_slot():
    v = Verifier(compile_graph(_bowls(inside=(1, 2, 3)), "household"))
    step = v.verify(["pick cup_4", "place inside bowl_1"]).steps[1]
    assert (step.error.value, step.message) == (
        "missing_step", "bowl_1 already holds 3 things (its capacity); place inside needs room in it")
    r = v.verify(["pick cup_2", "place on table", "pick cup_4", "place inside bowl_1"])
    assert r.valid and r.steps[0].action == "(pick-out-counted cup_2 bowl_1 count2 count3)"
    assert r.steps[3].action == "(place-inside-counted cup_4 bowl_1 count2 count3)"
    assert [str(e) for e in r.steps[0].delta.removed_edges] == ["cup_2 inside bowl_1"]
    r = v.verify([s for k in (1, 2, 3) for s in (f"pick cup_{k}", "place on table")])
    assert r.valid and r.steps[4].action == "(pick-out-counted cup_3 bowl_1 count0 count1)"
    # a plan may write the ground action, count objects included (as a planner prints it)
    step = v.verify(["(pick-out-counted cup_1 bowl_1 count1 count2)"]).steps[0]
    assert (step.error.value, step.message) == ("missing_step", "bowl_1 holds 3 things inside, not 2")
    assert v.verify(["(pick-out-counted cup_1 bowl_1 count2 count3)"]).valid
    step = v.verify(["pick cup_4", "(place-inside cup_4 bowl_1)"]).steps[1]
    assert step.error is not None and "which counts what is inside it (it holds 3)" in step.message
    # what does not fit is refused for its size, full or not
    step = v.verify(["pick basket_1", "place inside bowl_1"]).steps[1]
    assert "does not fit inside bowl_1" in step.message


def test_container_capacities_are_numbers_in_the_taxonomy():
    bundle = resolve_domain("household")
    data = json.loads(bundle.path.with_name("household.taxonomy.json").read_text())
    assert data["categories"]["bowl"]["container"] == 3 and data["categories"]["basket"]["container"] == 6
    assert data["categories"]["drawer"]["container"] is True        # any number, as before
    assert bundle.taxonomy.categories["bowl"].inside_capacity == 3
    assert bundle.taxonomy.categories["drawer"].inside_capacity is None
    for cap, message in [(12, "a container capacity of 12: a counted capacity is at most 9"),
                         (0, "'container' is true, false, a capacity"), ("many", "'container' is true, false")]:
        bad = json.loads(json.dumps(data))
        bad["categories"]["bowl"]["container"] = cap
        with pytest.raises(TaxonomyError, match="categories.bowl") as exc:
            taxonomy_from_dict(bad, bundle.domain)
        assert message in str(exc.value)
    assert _taxonomy_with(bowl="unlimited").taxonomy.categories["bowl"].inside_capacity is None
    gsr = resolve_domain("gsr")
    data = json.loads(gsr.path.with_name("gsr.taxonomy.json").read_text())
    box = next(c for c, e in data["categories"].items() if e.get("container"))
    data["categories"][box]["container"] = 2
    with pytest.raises(TaxonomyError, match="this domain has no count of things inside"):
        taxonomy_from_dict(data, gsr.domain)      # the gsr domain's containers hold any number
    with pytest.raises(CompileError, match="4 things are inside bowl_1; a bowl holds 3"):
        compile_graph(_bowls(inside=(1, 2, 3, 4)), "household")


@pytest.mark.parametrize("planner", ["fast-downward", "pyperplan"])
def test_planners_solve_a_task_that_needs_a_container_of_capacity_2(planner):
    bundle = _taxonomy_with(basket=2)
    g = _graph([("table", "table"), ("basket_1", "basket"), ("cup_1", "cup"), ("cup_2", "cup"), ("cup_3", "cup")],
               [["basket_1", "ontop", "table"], ["cup_1", "inside", "basket_1"], ["cup_2", "ontop", "table"],
                ["cup_3", "ontop", "table"]])
    p = compile_graph(g, bundle, goal="(and (inside cup_2 basket_1) (inside cup_3 basket_1))")
    assert {a for a in p.static if a[0] == "inner-within"} == {("inner-within", "basket_1", "count1"),
                                                                ("inner-within", "basket_1", "count2")}
    res = solve(p, planner)
    assert res.solved
    r = Verifier(p).verify([*res.commands, "END"])
    assert r.success
    # the basket holds two: cup_1 had to come out before the second cup went in
    assert res.commands.index("pick cup_1") < max(i for i, c in enumerate(res.commands)
                                                  if c == "place inside basket_1")
    with_room = compile_graph(g, "household", goal="(and (inside cup_2 basket_1) (inside cup_3 basket_1))")
    res = solve(with_room, planner)             # the real basket holds 6: cup_1 stays
    assert res.solved and "pick cup_1" not in res.commands


@pytest.mark.parametrize("seed", range(8))
def test_the_plan_loop_reports_what_step_by_step_checking_reports_on_counted_containers(seed):
    """verify()'s fast path must not take the commands whose grounding depends on counts inside."""
    p = compile_graph(_graph([("table", "table"), ("bowl_1", "bowl"), ("sink_1", "sink"),
                              *((f"cup_{k}", "cup") for k in range(1, 6))],
                             [["bowl_1", "ontop", "table"],
                              ["cup_1", "inside", "bowl_1"], ["cup_2", "inside", "bowl_1"],
                              *([f"cup_{k}", "ontop", "table"] for k in range(3, 6))]),
                      _taxonomy_with(bowl=2), goal="(and (inside cup_3 bowl_1) (inside cup_4 sink_1))")
    v = Verifier(p)
    # a full bowl refused (missing, then wrong order), a pick out of it, then a random walk
    fixed = ["pick cup_3", "place inside bowl_1", "place inside sink_1", "pick cup_1", "place on table", "pick cup_3",
             "place inside bowl_1", "pick cup_4", "place inside bowl_1", "place inside sink_1", "pick cup_2"]
    walk = _walk(p, seed, 40, verbs=("pick", "place on", "place inside"))
    plan = fixed + walk + walk[:20]
    for _ in range(2):
        state = _loop_equals_steps(v, p, plan, seed)
        assert sum(a[2] == "bowl_1" for a in state if a[0] == "inside") <= 2

# -- against unified-planning's simulator ---------------------------------------------------------------
from test_differential import up_atoms as _up_atoms  # noqa: E402  (UP's state as our atoms)


up = pytest.importorskip("unified_planning")

#: The schemas a household command can ground to, with the position of the command's object.
VERB_SCHEMAS = {"pick": (("pick", 0), ("pick-out", 0), ("pick-counted", 0), ("pick-last", 0), ("pick-beside", 0),
                         ("pick-beside-counted", 0), ("pick-out-counted", 0)),
                "place_on": (("place-on-surface", 1), ("place-on-surface-counted", 1), ("place-on", 1),
                             ("place-on-box", 1), ("place-on-counted", 1)),
                "place_next_to": (("place-next-to", 1), ("place-next-to-counted", 1)),
                "place_inside": (("place-inside", 1), ("place-inside-counted", 1))}
VERBS = ("pick", "place on", "place next to", "place inside")


@pytest.mark.parametrize("seed", range(8))
def test_household_steps_agree_with_unified_planning(seed):
    import unified_planning.shortcuts as ups
    from unified_planning.io import PDDLReader
    from unified_planning.plans import ActionInstance

    from gsr_sym.actions import Command

    ups.get_environment().credits_stream = None
    rng = random.Random(seed)
    graph = _graph([("table", "table"), ("counter_1", "counter"), ("tray_1", "tray"), ("board_1", "cutting_board"),
                    ("shelf_1", "shelf"), ("plate_1", "plate"), ("bowl_1", "bowl"), ("cup_1", "cup"), ("cup_2", "cup"),
                    ("can_1", "can")],
                   [["tray_1", "ontop", "table"], ["board_1", "ontop", "counter_1"], ["plate_1", "ontop", "shelf_1"],
                    ["bowl_1", "ontop", "counter_1"], ["cup_1", "ontop", "tray_1"], ["cup_2", "ontop", "shelf_1"],
                    ["can_1", "ontop", "board_1"]])
    p = compile_graph(graph, "household")
    prob = PDDLReader().parse_problem_string(p.bundle.path.read_text(encoding="utf-8"), p.to_pddl())
    sim = ups.SequentialSimulator(prob, name="sequential_simulator")
    objects = {o.name: o for o in prob.all_objects}
    v = Verifier(p)
    ups_state = sim.get_initial_state()
    state = p.init
    ids = [n.id for n in graph.nodes]
    candidates = [f"{verb} {x}" for verb in VERBS for x in ids]
    valid = 0
    for _ in range(40):
        order = candidates[:]
        rng.shuffle(order)
        text = next((c for c in order if v.step(state, c).report.valid), order[0]) if rng.random() < 0.7 else order[0]
        res = v.step(state, text)
        rep = res.report
        if rep.valid:
            name, *args = rep.action.strip("()").split()
            inst = ActionInstance(prob.action(name), [objects[a] for a in args])
            assert sim.is_applicable(ups_state, inst), (text, rep.action)
            ups_state = sim.apply(ups_state, inst)
            valid += 1
        else:  # invalid for us: every schema the verb can mean, under every binding, is inapplicable for UP
            cmd = v.parse(text).command
            assert isinstance(cmd, Command)
            target = p.ids[cmd.args[0]]
            for name, pos in VERB_SCHEMAS[cmd.verb]:
                act = prob.action(name)
                pools = [[objects[target]] if k == pos else list(objects.values()) for k in range(len(act.parameters))]
                pools = [[o for o in pool if prm.type.is_compatible(o.type)] for pool, prm in zip(pools, act.parameters)]
                schema = p.domain.schemas[name]
                for combo in itertools.product(*pools):
                    pre = schema.ground(tuple(o.name for o in combo))[0]
                    if any(a[0] in p.domain.static_predicates and a not in state for a in pre):
                        continue  # a static fact it lacks (the states agree, statics included): not UP's work
                    assert not sim.is_applicable(ups_state, ActionInstance(act, combo)), (text, name, combo)
        state = res.state
        assert state == _up_atoms(ups_state), (text, sorted(state ^ _up_atoms(ups_state)))
        assert Verifier(p).problem.to_graph(state) is not None   # a consistent scene graph after every step
    assert valid >= 15


def _scan_static(p):
    return frozenset(a for a in p.init if a[0] in p.domain.static_predicates)


def test_the_static_facts_are_those_of_the_static_predicates():
    """compile takes the static facts from what it put among them, without a pass over every
    atom; on household scenes (counted supports and containers, regions, fixed states) they must
    be the initial atoms of the domain's static predicates."""
    from gsr_sym.bddl.importer import import_task
    from gsr_sym.bddl.reader import read_bddl
    from gsr_sym.resources import home

    problems = [compile_graph(g, "household") for g in (_trays(), _kitchen(), _bowls(inside=(1, 2)))]
    for path in sorted((home() / "problems" / "bddl").glob("*.bddl")):
        imp = import_task(read_bddl(path))
        problems.append(compile_graph(scene_graph.from_dict(imp.scene), "household", goal=imp.goal))
    for p in problems:
        assert p.static == _scan_static(p)
    assert any(a[0] == "room-for" for p in problems for a in p.static)
    assert any(a[0] == "anchored" for p in problems for a in p.static)
