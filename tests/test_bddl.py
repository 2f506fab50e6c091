"""BDDL import: the reader's errors, the mapping onto the gsr domain (the household domain, the default,
has its own tests in test_household.py), and plans that verify."""

import json

import pytest

from gsr_sym.bddl import MAX_EXPANSION, BddlError, WeakenedGoal, import_task, parse_bddl, read_bddl
from gsr_sym.cli.imports import main as import_main
from gsr_sym.cli import main as gsr_main
from gsr_sym.compile import compile_graph
from gsr_sym.planning import solve
from gsr_sym.scene_graph import from_dict
from gsr_sym.verify import Verifier

KITCHEN, REGIONS, BEHAVIOR = (f"problems/bddl/{n}.bddl" for n in ("libero_kitchen", "libero_regions", "behavior_style"))


def _mini(goal: str = "(And (On cube_1 plate_1))", objects: str = "cube_1 - cube\n plate_1 - plate",
          extra: str = "") -> str:
    return (f"(define (problem t)\n (:domain robosuite)\n (:language do it)\n (:fixtures\n main_table - table)\n"
            f" (:objects\n {objects})\n{extra} (:init (On cube_1 main_table) (On plate_1 main_table))\n"
            f" (:goal {goal}))\n")


@pytest.mark.parametrize("text, where, message", [
    ("(define (problem t)\n  (:objects a - cube\n", "f.bddl:2:3", "unclosed '('"),
    ("(define (problem t))\n)", "f.bddl:2:1", "unexpected ')'"),
    ("(define (problem t)\n (:objets a - cube))", "f.bddl:2:2", "unknown section ':objets' (did you mean ':objects'?)"),
    ("(define (problem t)\n (:objects a b))", "f.bddl:2:12", "'a' has no category"),
    (_mini("(And (On cube_1 plat_1))"), "f.bddl:10:25", "'plat_1' is neither an object, a fixture nor a region of this "
                                                         "file (did you mean 'plate_1'?)"),
    (_mini("(And (On ?x plate_1))"), "f.bddl:10:18", "variable ?x is not bound by a quantifier"),
    (_mini("(And (Forall ?x (On ?x plate_1)))"), "f.bddl:10:22", "expected (?x - CATEGORY)"),
    ("(define (problem t) (:regions (r (:ranges ((0 0 1 x))))))", "f.bddl:1:44", "not a number in '(0 0 1 x)'"),
    ("(define (problem t) (:regions (r (:ranges ((0 0 1 1))))))", "f.bddl:1:31", "region 'r' has no (:target …)"),
    ("(define (problem t)\n (:objects a - cube)\n (:objects b - cube))", "f.bddl:3:2", "section :objects given twice"),
])
def test_errors_name_file_line_and_column(text, where, message):
    with pytest.raises(BddlError) as exc:
        import_task(parse_bddl(text, source="f.bddl"))
    assert str(exc.value).startswith(where + ": ") and message in str(exc.value)


def test_nesting_is_bounded_and_reading_is_linear(tmp_path):
    with pytest.raises(BddlError, match=r"f.bddl:1:\d+: nested more than 100 levels"):
        parse_bddl("(" * 5000 + ")" * 5000, source="f.bddl")
    objs = "\n".join(f"cube_{i} - cube" for i in range(20_000))
    inits = "\n".join(f"(On cube_{i} main_table)" for i in range(20_000))
    text = f"(define (problem big) (:fixtures main_table - table) (:objects {objs}) (:init {inits}) (:goal (And)))"
    im = import_task(parse_bddl(text))  # (its time is benchmarks/libero_import.py's business)
    assert len(im.scene["nodes"]) == 20_001
    fifo = tmp_path / "fifo.bddl"
    import os

    os.mkfifo(fifo)
    with pytest.raises(BddlError, match="not a regular file"):
        read_bddl(fifo)


def test_a_quantified_goal_too_big_to_expand_is_refused():
    objs = " ".join(f"cube_{i}" for i in range(12)) + " - cube\n plate_1 - plate"
    goal = "(forpairs (?x - cube) (?y - cube) (On ?x ?y))"
    with pytest.raises(BddlError, match=f"forpairs over 12 and 12 objects would expand to 479001600 pairings "
                                        f"\\(the limit is {MAX_EXPANSION} formulas\\)"):
        import_task(parse_bddl(_mini(goal, objs), source="f.bddl"))


def test_the_libero_kitchen_task_maps_sites_and_every_goal_connective():
    im = import_task(read_bddl(KITCHEN), "gsr")
    nodes = {n["id"]: n for n in im.scene["nodes"]}
    assert nodes["wooden_cabinet_1"]["parts"] == ["wooden_cabinet_1_top_region", "wooden_cabinet_1_middle_region",
                                                  "wooden_cabinet_1_bottom_region"]
    assert nodes["wooden_cabinet_1_middle_region"] == {"id": "wooden_cabinet_1_middle_region", "category": "drawer",
                                                       "attributes": {"bddl": "middle_region of wooden_cabinet_1"},
                                                       "states": ["open"]}
    assert nodes["flat_stove_1"]["category"] == "oven" and nodes["flat_stove_1"]["states"] == ["off"]
    assert nodes["flat_stove_1_cook_region"]["category"] == "counter"          # the burner: a support of its own
    assert nodes["flat_stove_1"]["pose"] == {"position": [-0.41, 0.21, 0.0]}   # the centre of its region's range
    assert nodes["akita_black_bowl_1"]["attributes"] == {"bddl": "akita_black_bowl", "color": "black"}
    assert ["butter_1", "inside", "microwave_1"] in im.scene["edges"]
    assert ["akita_black_bowl_1", "ontop", "wooden_cabinet_1"] in im.scene["edges"]   # top_side: the cabinet itself
    assert not any(e[0] in ("wooden_cabinet_1", "flat_stove_1") for e in im.scene["edges"])  # fixtures: poses only
    assert im.goal == ("(and (inside cream_cheese_1 wooden_cabinet_1_top_region) (closed wooden_cabinet_1_top_region) "
                       "(not (inside butter_1 microwave_1)) (closed microwave_1) "
                       "(or (ontop moka_pot_1 flat_stove_1_cook_region) (ontop moka_pot_1 plate_1)) "
                       "(ontop moka_pot_1 flat_stove_1_cook_region) (ontop akita_black_bowl_1 wooden_cabinet_1) "
                       "(turned-on flat_stove_1) (not (turned-off flat_stove_1)))")
    assert not im.weakened and im.dropped == ()
    assert im.instruction.startswith("put the cream cheese in the top drawer")
    problem = compile_graph(from_dict(im.scene), goal=im.goal)
    result = solve(problem, "fast-downward")
    assert result.goal_route == "native"            # (not (inside …)) has no STRIPS compilation
    assert Verifier(problem).verify([*result.commands, "END"]).success


def test_regions_the_domain_cannot_say_are_reported_and_the_goal_weakened():
    with pytest.raises(WeakenedGoal, match=r"the import would weaken the goal \(3 literals; pass --allow-weakened"):
        import_task(read_bddl(REGIONS), "gsr")                      # refused unless asked for
    im = import_task(read_bddl(REGIONS), "gsr", allow_weakened=True)
    assert im.weakened
    assert im.goal == ("(and (ontop red_coffee_mug_1 study_table) (inside black_book_1 desk_caddy_1) "
                       "(ontop chefmate_8_frypan_1 wooden_two_layer_shelf_1_top_region))")
    why = {d.what: d.why for d in im.dropped}
    assert why["toy_robot_1"] == "no category of the taxonomy fits 'toy_robot'; add it to gsr.bddl.json"
    assert why["(On red_coffee_mug_1 study_table_plate_right_region)"] == (
        "region 'study_table_plate_right_region': the gsr domain has no regions, so the goal asks only for "
        "(ontop red_coffee_mug_1 study_table)")
    assert "one of 2 compartments of desk_caddy_1" in why["(In black_book_1 desk_caddy_1_back_contain_region)"]
    by = {m.name: (m.category, m.how) for m in im.mapped}
    assert by["blue_ceramic_plate_1"] == ("plate", "last words") and by["desk_caddy_1"] == ("basket", "mapping table")
    assert {n["id"]: n for n in im.scene["nodes"]}["blue_ceramic_plate_1"]["attributes"]["color"] == "blue"


def test_behavior_style_quantifiers_expand_over_the_files_objects():
    im = import_task(read_bddl(BEHAVIOR), "gsr", allow_weakened=True)
    assert im.goal.startswith("(and (or (and (inside apple_n_01_1 basket_n_01_1) (inside apple_n_01_2 basket_n_01_2)) "
                              "(and (inside apple_n_01_1 basket_n_01_2) (inside apple_n_01_2 basket_n_01_1))) "
                              "(inside peach_n_03_1 carton_n_02_1) (not (opened carton_n_02_1))")
    assert im.goal.endswith("(turned-on table_lamp_n_01_1) (not (opened electric_refrigerator_n_01_1)))")
    dropped = [d.why for d in im.dropped]
    assert "the robot is not a node of the scene graph" in dropped
    assert "the gsr domain has no next-to relation; the goal no longer asks for it" in dropped
    assert dropped.count("the gsr domain has no next-to relation; the goal no longer asks for it") == 1
    nodes = {n["id"]: n for n in im.scene["nodes"]}
    assert nodes["electric_refrigerator_n_01_1"]["states"] == ["closed"] and nodes["table_lamp_n_01_1"]["states"] == ["off"]


def test_the_cli_writes_files_that_verify(tmp_path, capsys):
    assert import_main([KITCHEN, BEHAVIOR, "-o", str(tmp_path), "--plan"]) == 0
    out = capsys.readouterr().out
    assert "problems/bddl/libero_kitchen.bddl: 9 mapped, 0 dropped" in out and "plan: solved, " in out
    for stem in ("libero_kitchen", "behavior_style"):
        plan = json.loads((tmp_path / f"{stem}.plan.json").read_text())
        assert plan["scene"] == f"{stem}.scene.json" and plan["plan"][-1] == "END"
        assert json.loads((tmp_path / f"{stem}.import.json").read_text())["plan"]["status"] == "solved"
        assert gsr_main(["verify", str(tmp_path / f"{stem}.plan.json")]) == 0
    capsys.readouterr()
    assert import_main(["nope.bddl"]) == 2
    assert capsys.readouterr().err.startswith("error: nope.bddl: ")


@pytest.mark.parametrize("domain", ["household", "gsr"])
def test_forgetting_to_open_the_drawer_is_a_missing_step(domain):
    im = import_task(read_bddl(KITCHEN), domain)
    problem = compile_graph(from_dict(im.scene), domain, goal=im.goal)
    report = Verifier(problem).verify(["pick cream_cheese_1", "place inside wooden_cabinet_1_top_region"])
    step = report.steps[1]
    assert step.error.value == "missing_step" and "wooden_cabinet_1_top_region" in step.message
    bad = Verifier(problem).verify(["pick cream_cheese_1", "place on kitchen_table_plate_region"])
    assert bad.steps[1].error.value == "hallucination"


def test_a_quantifier_over_dropped_objects_imposes_nothing():
    objs = "cube_1 - cube\n plate_1 - plate\n gizmo_1 gizmo_2 - gizmo"
    im = import_task(parse_bddl(_mini("(And (On cube_1 plate_1) (Exists (?g - gizmo) (On ?g plate_1)) "
                                      "(forpairs (?g - gizmo) (?p - plate) (On ?g ?p)))", objs), source="f.bddl"),
                     allow_weakened=True)
    assert im.goal == "(ontop cube_1 plate_1)" and im.weakened      # not false: the gizmos were dropped
    assert [d.what for d in im.dropped][:2] == ["gizmo_1", "gizmo_2"]


def test_an_inconsistent_initial_state_is_refused_with_the_file():
    text = _mini(extra=" (:regions)\n").replace("(On plate_1 main_table)", "(On plate_1 cube_1) (On cube_1 plate_1)")
    text = text.replace("(On cube_1 main_table) ", "")
    with pytest.raises(BddlError, match="^f.bddl: the initial state is not a consistent scene graph: .*cycle"):
        import_task(parse_bddl(text, source="f.bddl"))


def test_mutated_files_raise_only_gsr_errors():
    import random

    from gsr_sym.errors import GsrError

    texts = [open(p, encoding="utf-8").read() for p in (KITCHEN, REGIONS, BEHAVIOR)]
    rng = random.Random(7)
    junk = ["(", ")", "?x", "-", "(forall (?x - plate) ", "(not ", "(On a b)", "\x00", "é", "(forn (3) (?y - plate) "]
    for _ in range(300):
        t = rng.choice(texts)
        for _ in range(rng.randint(1, 4)):
            k = rng.randrange(len(t))
            t = t[:k] + t[k + rng.randint(1, 30):] if rng.random() < 0.5 else t[:k] + rng.choice(junk) + t[k:]
        try:
            import_task(parse_bddl(t, source="f"))
        except GsrError:
            pass


def test_the_cli_reports_an_unsatisfiable_goal_as_no_plan(tmp_path, capsys):
    path = tmp_path / "t.bddl"
    path.write_text(_mini("(And (On cube_1 plate_1) (Not (On cube_1 plate_1)))"))
    assert import_main([str(path), "--plan", "--json"]) == 1
    report = json.loads(capsys.readouterr().out)
    assert report["plan"]["status"] == "unsolvable"
