"""Planning says why not: a diagnosis in scene-graph words for goals no plan reaches (gsr_sym.diagnose)."""

import json

import pytest

from gsr_sym import Verifier, compile_graph, scene_graph
from gsr_sym.diagnose import diagnose, infer_domain
from gsr_sym.planning import solve

SCENE = {"nodes": [
    {"id": "table", "category": "table"}, {"id": "cabinet_1", "category": "dresser", "parts": ["drawer_1"]},
    {"id": "drawer_1", "category": "drawer"}, {"id": "bowl_1", "category": "bowl"},
    {"id": "plate_1", "category": "plate"}, {"id": "cup_1", "category": "cup"}, {"id": "cup_2", "category": "cup"},
    {"id": "pot_1", "category": "pot"}, {"id": "mug_1", "category": "mug"}, {"id": "laptop_1", "category": "laptop"},
    {"id": "box_1", "category": "box", "states": ["open"]}],
    "edges": [["bowl_1", "ontop", "table"], ["pot_1", "ontop", "table"], ["mug_1", "ontop", "table"],
              ["plate_1", "ontop", "table"], ["cup_1", "ontop", "table"], ["cup_2", "ontop", "table"],
              ["laptop_1", "ontop", "table"], ["box_1", "ontop", "table"]]}


def _problem(goal):
    return compile_graph(scene_graph.from_dict(SCENE), "household", goal=goal)


# five hand-made unsolvable goals: each diagnosis names the blocking literal and what blocks it
UNSOLVABLE = [
    ("(and (ontop mug_1 table) (opened table))", "(opened table)",
     "table is a table, which has no lid, door or drawer to open or close"),
    ("(inside pot_1 bowl_1)", "(inside pot_1 bowl_1)",
     "pot_1 (a pot, size 2) does not fit inside bowl_1 (a bowl, which holds things up to size 1)"),
    ("(ontop table mug_1)", "(ontop table mug_1)", "table is a table, which is fixed: it cannot be picked up"),
    ("(and (ontop cup_1 plate_1) (ontop cup_2 plate_1))", "(ontop … plate_1)",
     "the goal puts 2 things on plate_1 (cup_1, cup_2), and a plate holds 1"),
    ("(and (opened drawer_1) (closed drawer_1))", "(closed drawer_1)",
     "the goal also asks for the opposite state of drawer_1"),
    ("(turned-on bowl_1)", "(turned-on bowl_1)", "bowl_1 is a bowl, which cannot be turned on or off"),
    ("(opened cabinet_1)", "(opened cabinet_1)",          # a LIBERO cabinet opens only through its drawers
     "cabinet_1 is a dresser, which has no lid, door or drawer to open or close"),
]


@pytest.mark.parametrize("goal, literal, why", UNSOLVABLE, ids=[g for g, _, _ in UNSOLVABLE])
def test_an_unsolvable_goal_names_the_blocking_literal(goal, literal, why):
    d = diagnose(_problem(goal))
    assert d.unreachable
    assert [(f.literal, f.why) for f in d.findings][:1] == [(literal, why)]
    assert d.message.startswith("the goal cannot be reached: " + literal)


def test_a_reachable_goal_has_no_finding_and_plans():
    p = _problem("(and (inside cup_1 drawer_1) (closed drawer_1) (ontop mug_1 bowl_1))")
    d = diagnose(p)
    assert not d.unreachable and d.findings == ()
    assert solve(p).solved


def test_a_disjunction_is_unreachable_only_when_every_alternative_is():
    assert not diagnose(_problem("(or (opened table) (ontop mug_1 plate_1))")).unreachable
    d = diagnose(_problem("(or (opened table) (turned-on mug_1))"))
    assert d.unreachable and "none of the other 1 alternatives" in d.findings[0].why


def test_a_negated_state_a_thing_lacks_holds_for_planner_and_verifier_alike():
    # a laptop of the household taxonomy never opens: (not (opened laptop_1)) holds as it is
    p = _problem("(and (not (opened laptop_1)) (ontop mug_1 laptop_1))")
    assert not diagnose(p).unreachable
    res = solve(p, "fast-downward")
    assert res.solved and Verifier(p).verify([*res.commands, "END"]).success
    assert Verifier(_problem("(not (opened laptop_1))")).verify(["END"]).success
    assert solve(_problem("(not (opened laptop_1))"), "fast-downward").solved


@pytest.mark.parametrize("planner", ["fast-downward", "pyperplan"])
def test_planner_plans_verify_an_open_box_takes_nothing_on_top(planner):
    """Differential: every plan a planner returns is one the verifier accepts (place-on vs an open box)."""
    goals = ["(ontop mug_1 box_1)", "(ontop cup_1 plate_1)", "(inside cup_1 box_1)", "(ontop plate_1 box_1)",
             "(and (inside cup_1 drawer_1) (ontop mug_1 box_1))", "(and (inside cup_2 box_1) (closed box_1))"]
    for goal in goals:
        p = _problem(goal)
        res = solve(p, planner)
        assert res.solved, goal
        report = Verifier(p).verify([*res.commands, "END"])
        assert report.success, (goal, res.commands, [s.message for s in report.steps])
    step = Verifier(_problem("(ontop mug_1 box_1)")).verify(["pick mug_1", "place on box_1"]).steps[1]
    assert step.message == "box_1 is open; place on needs it closed"


def test_plan_infers_the_domain_or_refuses_to_guess(tmp_path, capsys):
    from gsr_sym.cli import main

    scene = tmp_path / "s.json"
    scene.write_text(json.dumps(SCENE))
    assert infer_domain(scene_graph.from_dict(SCENE)) == "household"
    assert main(["plan", str(scene), "--goal", "(ontop mug_1 plate_1)", "--commands"]) == 0
    assert capsys.readouterr().out.split() == ["pick", "mug_1", "place", "on", "plate_1", "END"]
    assert main(["plan", str(scene), "--goal", "(opened table)"]) == 1
    err = capsys.readouterr().err
    assert "table is a table, which has no lid, door or drawer to open or close" in err
    assert "driver exit code" not in err and "UNSOLVABLE" not in err
    odd = dict(SCENE, nodes=[*SCENE["nodes"], {"id": "gizmo_1", "category": "gizmo"}])
    from gsr_sym.errors import InputError

    with pytest.raises(InputError, match=r"no domain has every category of the scene, so none is guessed .*gizmo"):
        infer_domain(_FakeGraph(odd))


class _FakeGraph:
    def __init__(self, d):
        self.nodes = tuple(type("N", (), {"category": n["category"]})() for n in d["nodes"])


def test_gsr_scenes_still_plan_over_gsr(capsys):
    from gsr_sym.cli import main

    assert main(["plan", "problems/examples/closed_box.scene.json", "--goal", "(inside red_cube_1 red_box)",
                 "--commands"]) == 0
    assert capsys.readouterr().out.split()[:2] == ["open", "red_box"]


def test_a_fixed_state_the_start_lacks_is_named():
    g = scene_graph.from_dict({"nodes": [{"id": "table", "category": "table"}, {"id": "towel_1", "category": "towel"}],
                               "edges": [["towel_1", "ontop", "table"]]})
    d = diagnose(compile_graph(g, "household", goal="(and (folded towel_1) (ontop towel_1 table))"))
    # fold exists (household, for cloth): a towel that the scene does not call cloth is named as the block
    assert d.unreachable and d.message == ("the goal cannot be reached: (folded towel_1): towel_1 is a towel, which "
                                           "is no cloth: nothing folds or unfolds it")
