"""The verifier: preconditions in scene-graph words, the error taxonomy, modes, ΔSG and task progress."""

import pytest

from gsr_sym.compile import compile_graph
from gsr_sym.scene_graph import Edge
from gsr_sym.verify import ErrorKind, Verifier


def run(problem, plan, mode="continue"):
    return Verifier(problem).verify(plan, mode=mode)


def kinds(report):
    return [s.error for s in report.steps]


def test_a_valid_plan_reaches_the_goal(box_problem):
    r = run(box_problem, ["open red_box", "pick red_cube_1", "place inside red_box", "pick blue_cube_1",
                          "place on table", "pick red_cube_2", "place inside red_box", "END"])
    assert r.valid and r.goal_satisfied and r.success
    assert [s.progress for s in r.steps] == [0, 0, 0.5, 0.5, 0.5, 0.5, 1.0, 1.0]
    assert r.final_graph.support_of("red_cube_2") == Edge("red_cube_2", "inside", "red_box")


def test_closed_lid_is_a_missing_step_in_scene_graph_words(box_problem):
    r = run(box_problem, ["pick red_cube_1", "place inside red_box"])
    s = r.steps[1]
    assert not s.valid and s.error is ErrorKind.MISSING_STEP
    assert s.unmet[0].atom == "(opened red_box)"
    assert s.unmet[0].sentence == "red_box is closed; place inside needs it open"
    assert s.action == "(place-inside red_cube_1 red_box)"


def test_only_a_clear_object_can_be_picked(box_problem):
    s = run(box_problem, ["pick red_cube_2"]).steps[0]
    assert s.error is ErrorKind.MISSING_STEP
    assert s.message == "blue_cube_1 is on top of red_cube_2; pick needs nothing on it"


def test_wrong_order_when_the_precondition_held_earlier(box_problem):
    r = run(box_problem, ["pick red_cube_1", "pick blue_cube_1"])
    assert r.steps[1].error is ErrorKind.WRONG_ORDER
    assert r.steps[1].unmet[0].atom == "(handempty)"
    assert "the gripper holds red_cube_1" in r.steps[1].message


@pytest.mark.parametrize("plan, needle", [
    (["pick table"], "table is a table (furniture); pick needs a movable object there"),
    (["pick cab"], "furniture"),
    (["open red_cube_1"], "red_cube_1 is a cube; it cannot be opened or closed"),
    (["pick red_cube_1", "place inside mug_1"], "mug_1 is a mug; nothing can be placed inside it"),
    (["pick red_cube_1", "place on mug_1"], "mug_1 is a mug; nothing can be placed on top of it"),
    (["turn on red_box"], "red_box is a box"),
    (["pick red_cube_1", "place on d_mid"], "d_mid is a drawer"),
])
def test_affordance_errors(box_problem, plan, needle):
    s = run(box_problem, plan).steps[-1]
    assert s.error is ErrorKind.AFFORDANCE
    assert needle in s.message


@pytest.mark.parametrize("plan", [["open d_top"], ["close d_mid"], ["pick red_cube_1", "pick red_cube_1"],
                                  ["turn on coffee", "turn on coffee"]])
def test_additional_step_when_every_effect_already_holds(box_problem, plan):
    s = run(box_problem, plan).steps[-1]
    assert not s.valid and s.error is ErrorKind.ADDITIONAL_STEP


def test_hallucinated_id(box_problem):
    s = run(box_problem, ["pick red_cube"]).steps[0]
    assert s.error is ErrorKind.HALLUCINATION and s.suggestion == "red_cube_1"


def test_an_open_drawer_blocks_the_one_below(box_problem):
    s = run(box_problem, ["open d_mid"]).steps[0]
    assert s.error is ErrorKind.MISSING_STEP
    assert s.unmet[0].atom == "(closed d_top)"
    assert "d_top is open and blocks d_mid below it" in s.message
    r = run(box_problem, ["close d_top", "open d_mid", "open d_bot"])
    assert r.steps[1].valid
    # d_mid was closed at the start: the unmet precondition held earlier in the trajectory
    assert r.steps[2].error is ErrorKind.WRONG_ORDER and "d_mid is open and blocks d_bot" in r.steps[2].message


def test_a_box_with_something_on_it_cannot_be_opened(box_problem):
    r = run(box_problem, ["pick red_cube_1", "place on red_box", "open red_box"])
    assert r.steps[1].valid
    assert r.steps[2].unmet[0].atom == "(clear red_box)"
    assert "red_cube_1 is on top of red_box" in r.steps[2].message


def test_an_open_box_is_not_a_support(box_problem):
    s = run(box_problem, ["open red_box", "pick red_cube_1", "place on red_box"]).steps[-1]
    assert s.unmet[0].atom == "(closed red_box)" and "red_box is open" in s.message


def test_nothing_stacks_inside_a_container(box_problem):
    r = run(box_problem, ["pick red_cube_1", "place inside bowl_1", "pick mug_1", "place on red_cube_1"])
    assert r.steps[1].valid
    assert r.steps[3].unmet[0].atom == "(uncontained red_cube_1)"


def test_nothing_is_placed_on_the_held_object(box_problem):
    s = run(box_problem, ["pick red_cube_1", "place on red_cube_1"]).steps[-1]
    assert not s.valid and "red_cube_1 is in the gripper" in s.message


def test_place_needs_something_held(box_problem):
    s = run(box_problem, ["place on table"]).steps[0]
    assert s.error is ErrorKind.MISSING_STEP and s.action == "(place-on-surface ?o table_obj)"
    assert "the gripper is empty" in s.message


def test_place_naming_another_object_than_the_held_one(box_problem):
    s = run(box_problem, ["pick red_cube_1", "place mug_1 on table"]).steps[-1]
    assert not s.valid and "the gripper holds red_cube_1, not mug_1" in s.message


def test_continue_mode_leaves_the_state_unchanged_and_goes_on(box_problem):
    r = run(box_problem, ["place inside red_box", "open red_box", "pick red_cube_1", "place inside red_box"])
    assert [s.valid for s in r.steps] == [False, True, True, True]
    assert r.steps[0].delta.empty


def test_stop_mode_stops_at_the_first_failure(box_problem):
    r = run(box_problem, ["pick red_cube_1", "place inside red_box", "open red_box"], mode="stop")
    assert [s.checked for s in r.steps] == [True, True, False]
    assert r.steps[2].error is ErrorKind.NOT_CHECKED and r.first_failure == 1


def test_end(box_problem):
    r = run(box_problem, ["END", "pick red_cube_1"])
    assert r.steps[0].error is ErrorKind.PREMATURE_END and r.ended
    assert r.steps[1].error is ErrorKind.AFTER_END and not r.steps[1].checked


def test_multi_action_reply_changes_nothing(box_problem):
    s = run(box_problem, ["Action: open red_box; pick red_cube_1"]).steps[0]
    assert s.error is ErrorKind.MULTI_ACTION and s.delta.empty


def test_structured_and_pddl_steps(box_problem):
    r = run(box_problem, [{"action": "open", "args": ["red_box"]}, "(pick red_cube_1 table_obj)",
                          "(place-inside red_cube_1 red_box)", "(pick red_cube_2 table_obj)"])
    assert [s.valid for s in r.steps] == [True, True, True, False]


def test_delta_speaks_scene_graph(box_problem):
    r = run(box_problem, ["open red_box", "pick red_cube_1", "place inside red_box", "turn on coffee"])
    d0, d1, d2, d3 = (s.delta for s in r.steps)
    assert [(c.node, c.removed, c.added) for c in d0.states] == [("red_box", ("closed",), ("open",))]
    assert d1.removed_edges == (Edge("red_cube_1", "ontop", "table"),) and d1.holding == (None, "red_cube_1")
    assert d2.added_edges == (Edge("red_cube_1", "inside", "red_box"),) and d2.holding == ("red_cube_1", None)
    assert [(c.node, c.added) for c in d3.states] == [("coffee", ("on",))]


def test_progress_of_existential_and_disjunctive_goals(box_scene):
    p = compile_graph(box_scene, goal="(exists (?d - drawer) (inside red_cube_1 ?d))")
    r = run(p, ["pick red_cube_1", "place inside d_top"])
    assert [s.progress for s in r.steps] == [0.0, 1.0] and r.goal_satisfied
    # "or" takes the alternative with the best satisfied fraction
    p = compile_graph(box_scene, goal="(or (and (inside red_cube_1 d_top) (inside mug_1 d_top) (opened red_box))"
                                      "    (and (inside mug_1 bowl_1) (closed d_top)))")
    r = run(p, ["open red_box", "close d_top"])
    assert r.initial_progress == 0.0
    assert r.steps[0].progress == pytest.approx(1 / 3)
    assert r.steps[1].progress == pytest.approx(1 / 2)


def test_goal_without_matching_objects_is_satisfied(box_scene):
    p = compile_graph(box_scene, goal="(forall (?x - cube) (imply (has-color ?x green) (inside ?x red_box)))")
    assert Verifier(p).verify([]).goal_satisfied and Verifier(p).verify([]).progress == 1.0


def test_negative_goal_literals(box_scene):
    p = compile_graph(box_scene, goal="(and (not (opened d_top)) (not (ontop blue_cube_1 red_cube_2)))")
    r = run(p, ["close d_top", "pick blue_cube_1", "place on table"])
    assert [s.progress for s in r.steps] == [0.5, 1.0, 1.0] and r.goal_satisfied


def test_initially_selects_objects_by_where_they_start(box_scene):
    p = compile_graph(box_scene, goal="(forall (?x - movable) (imply (initially (ontop ?x red_cube_2)) (inside ?x red_box)))")
    from gsr_sym.pddl.formula import literals

    assert [l.atom for l in literals(p.goal)] == [("inside", "blue_cube_1", "red_box")]


def test_assignment_goal_with_distinct_drawers(box_scene):
    goal = ("(exists (?a ?b - drawer) (and (not (= ?a ?b)) (inside red_cube_1 ?a) (inside mug_1 ?b)))")
    p = compile_graph(box_scene, goal=goal)
    r = run(p, ["pick red_cube_1", "place inside d_top", "pick mug_1", "place inside d_top"])
    assert r.steps[1].progress == 0.5 and r.steps[3].progress == 0.5 and not r.goal_satisfied


def test_states_no_action_changes_are_read_from_the_scene():
    from conftest import make_graph

    g = make_graph([("table", "table"), ("mug_1", "mug", {}, ["full"]), ("orange", "fruit", {"color": "orange"})],
                   [("mug_1", "ontop", "table"), ("orange", "ontop", "table")])
    assert Verifier(compile_graph(g, goal="(full mug_1)")).verify(["END"]).success
    assert not Verifier(compile_graph(g, goal="(empty mug_1)")).verify([]).goal_satisfied
    # a node called like a colour does not hide the colour in goals
    p = compile_graph(g, goal="(forall (?x - fruit) (imply (has-color ?x orange) (ontop ?x table)))")
    assert Verifier(p).verify([]).goal_satisfied


def test_nothing_stacks_on_a_box_inside_a_container():
    from conftest import make_graph

    g = make_graph([("table", "table"), ("fridge_1", "fridge", {}, ["open"]), ("box_1", "box", {}, ["closed"]),
                    ("cube_1", "cube")],
                   [("fridge_1", "ontop", "table"), ("box_1", "inside", "fridge_1"), ("cube_1", "ontop", "table")])
    s = Verifier(compile_graph(g)).verify(["pick cube_1", "place on box_1"]).steps[-1]
    assert not s.valid and s.unmet[0].atom == "(uncontained box_1)"


def test_paper_style_replies(box_problem):
    v = Verifier(box_problem)
    assert v.parse("Pick A, then Place B").status.value == "multi_action"
    p = v.parse("LLM: pick red cube 1")
    assert p.status.value == "hallucination" and p.suggestion == "red_cube_1"


@pytest.mark.parametrize("seed", range(40))
def test_the_plan_loop_fast_path_reports_what_step_by_step_checking_reports(seed):
    """verify() takes a fast path for applicable commands (memoised grounding, a memoised ΔSG
    per ground action, an incremental goal count); every field of every step must be what
    step() -- the general path -- reports, beside edges and goal progress included."""
    from gsr_sym.random_scenes import random_goal, random_plan, random_scene

    graph = random_scene(500 + seed, 8 + seed % 30)
    goal = random_goal(graph, seed)
    problem = compile_graph(graph, goal=goal)
    v = Verifier(problem)
    for j, p_valid in enumerate((0.5, 0.9, 1.0)):
        plan = random_plan(problem, seed * 7 + j, 40, p_valid=p_valid)
        plan = plan + plan[: len(plan) // 2]  # repeated commands: the memoised paths are taken again
        for _ in range(2):  # the second run reuses the verifier's memos
            report = v.verify(plan)
            state, seen = set(v.initial), set(v.initial)
            for i, text in enumerate(plan):
                res = v.step(frozenset(state), text, index=i, seen=frozenset(seen))
                assert report.steps[i] == res.report, f"seed {seed}, plan {j}, step {i}: {text!r}"
                state = set(res.state)
                seen |= res.added
            assert report.final_state == frozenset(state)


@pytest.mark.parametrize("domain", ["gsr", "household"])
def test_generated_grounders_give_the_schemas_own_sets(domain):
    from gsr_sym.resources import resolve_domain
    from gsr_sym._grounder import _grounder

    d = resolve_domain(domain).domain
    for schema in d.schemas.values():
        for k in range(3):
            args = tuple(f"x{k}_{i}" if (i + k) % 2 else "table_obj" for i in range(schema.arity))
            assert _grounder(schema)(args) == schema.ground(args), schema.name
