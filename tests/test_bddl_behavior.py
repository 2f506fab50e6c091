"""BEHAVIOR-1K as written: categories from BEHAVIOR's knowledge base (the bddl package), no silent
weakening, wildcard instances, multi-formula goals, and the reader's hard edges (issue 23)."""

import json

import pytest

from gsr_sym.bddl import BddlError, WeakenedGoal, import_task, parse_bddl, read_bddl
from gsr_sym.cli.imports import main as import_main

from gsr_sym.bddl.knowledge import package_root

# the knowledge base is the installed package's data (read, never imported: its __init__ needs `future`)
pytestmark = pytest.mark.skipif(package_root() is None, reason="needs BEHAVIOR's BDDL library (pip install bddl)")

STORE = """(define (problem store-0)
    (:domain omnigibson)
    (:objects
        bottle__of__apple_juice.n.01_1 - bottle__of__apple_juice.n.01
        box__of__chocolates.n.01_1 - box__of__chocolates.n.01
        cookie_sheet.n.01_1 - cookie_sheet.n.01
        recycling_bin.n.01_1 - recycling_bin.n.01
        checkout.n.03_1 - checkout.n.03
        lawn.n.01_1 - lawn.n.01
        money.n.01_1 - money.n.01
        cabinet.n.01_1 cabinet.n.01_* - cabinet.n.01
        dust.n.01_1 - dust.n.01
        floor.n.01_1 - floor.n.01
        agent.n.01_1 - agent.n.01
    )
    (:init
        (ontop bottle__of__apple_juice.n.01_1 checkout.n.03_1)
        (ontop box__of__chocolates.n.01_1 checkout.n.03_1)
        (ontop cookie_sheet.n.01_1 checkout.n.03_1)
        (ontop money.n.01_1 lawn.n.01_1)
        (ontop recycling_bin.n.01_1 floor.n.01_1)
        (inroom cabinet.n.01_* kitchen)
        (ontop agent.n.01_1 floor.n.01_1)
    )
    (:goal
        (and
            (inside ?bottle__of__apple_juice.n.01_1 ?recycling_bin.n.01_1)
            (exists (?cabinet.n.01 - cabinet.n.01) (inside ?box__of__chocolates.n.01_1 ?cabinet.n.01))
        )
        (ontop ?money.n.01_1 ?checkout.n.03_1)
    )
)
"""


def _task(text=STORE, **kw):
    return import_task(parse_bddl(text, source="store.bddl"), **kw)


def test_categories_come_from_the_knowledge_base_and_say_their_rule():
    im = _task()
    by = {m.name: (m.category, m.how) for m in im.mapped}
    # a bottle of apple juice is one graspable thing, not fruit; a box of chocolates does not open
    assert by["bottle__of__apple_juice.n.01_1"] == ("thing", "knowledge base abilities (graspable, nothing else)")
    assert by["box__of__chocolates.n.01_1"][0] == "thing"
    assert by["cookie_sheet.n.01_1"] == ("vessel", "knowledge base abilities (fillable)")       # not cookies
    assert by["recycling_bin.n.01_1"] == ("lidded_vessel", "knowledge base abilities (fillable, openable)")
    assert by["checkout.n.03_1"] == ("counter", "hypernym counter.n.01")      # fixed furniture: a support
    assert by["lawn.n.01_1"] == ("surface", "knowledge base abilities (fixed)")
    assert by["cabinet.n.01_1"] == ("cabinet", "same name")
    assert by["dust.n.01_1"] == ("substance", "knowledge base: a substance")
    # only the robot and the room facts are left out, never an object
    assert {d.what.split()[0] for d in im.dropped} == {"agent.n.01_1", "(inroom", "(ontop"}
    assert [d.what for d in im.dropped if d.what.startswith("(ontop")] == ["(ontop agent.n.01_1 floor.n.01_1)"]
    nodes = {n["id"]: n for n in im.scene["nodes"]}
    assert nodes["cabinet_n_01_others"]["attributes"]["wildcard"] == "cabinet.n.01_*"  # BEHAVIOR's wildcard
    assert ["money_n_01_1", "ontop", "lawn_n_01_1"] in im.scene["edges"]
    # the second formula of :goal is kept (a conjunction), the exists ranges over the wildcard too
    assert im.goal == ("(and (inside bottle__of__apple_juice_n_01_1 recycling_bin_n_01_1) "
                       "(or (inside box__of__chocolates_n_01_1 cabinet_n_01_1) "
                       "(inside box__of__chocolates_n_01_1 cabinet_n_01_others)) "
                       "(ontop money_n_01_1 checkout_n_03_1))")
    assert not im.weakened


def test_the_imported_task_plans_and_verifies():
    from gsr_sym import Verifier, compile_graph
    from gsr_sym.planning import solve

    im = _task()
    problem = compile_graph(im.graph, "household", goal=im.goal)
    res = solve(problem, "fast-downward")
    assert res.solved and "open recycling_bin_n_01_1" in res.commands
    assert Verifier(problem).verify([*res.commands, "END"]).success


WEAK = STORE.replace("(ontop ?money.n.01_1 ?checkout.n.03_1)",
                     "(ontop ?money.n.01_1 ?checkout.n.03_1) (broken ?money.n.01_1)")
EMPTY = STORE.split("(:goal")[0] + "(:goal (and (touching ?floor.n.01_1 ?money.n.01_1) (sliced ?money.n.01_1))))"


def test_a_weakened_goal_is_refused_unless_asked_and_then_says_so(tmp_path, capsys):
    with pytest.raises(WeakenedGoal) as exc:
        _task(WEAK)
    assert "(broken ?money.n.01_1) (store.bddl:" in str(exc.value) and "unknown predicates: broken" in str(exc.value)
    im = _task(WEAK, allow_weakened=True)
    assert im.weakened and "broken" not in im.goal
    assert "weakened" in im.plan_dict("s.json")["description"] and im.report_dict()["weakened"]
    assert [d.what for d in im.dropped if d.goal] == ["(broken ?money.n.01_1)"]
    src = tmp_path / "weak.bddl"
    src.write_text(WEAK)
    assert import_main([str(src)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {src}: the import would weaken the goal") and err.count("\n") == 1
    assert import_main([str(src), "--allow-weakened", "-o", str(tmp_path / "o")]) == 0
    plan = json.loads((tmp_path / "o" / "weak.plan.json").read_text())
    assert "weakened" in plan["description"]


def test_a_goal_emptied_by_the_import_is_refused_even_when_allowed(tmp_path, capsys):
    for allow in (False, True):
        with pytest.raises(WeakenedGoal, match=r"keeps nothing the household domain can say \(unknown predicates: "
                                               r"sliced\)") as exc:
            _task(EMPTY, allow_weakened=allow)
        assert exc.value.empty
    src = tmp_path / "empty.bddl"
    src.write_text(EMPTY)
    assert import_main([str(src), "--allow-weakened", "-o", str(tmp_path / "o")]) == 2
    assert not (tmp_path / "o").exists() or not any((tmp_path / "o").iterdir())   # nothing half-written


def test_a_negated_state_the_thing_lacks_holds_and_is_not_a_weakening():
    text = STORE.split("(:goal")[0] + "(:goal (and (not (open ?money.n.01_1)) (ontop ?money.n.01_1 ?checkout.n.03_1))))"
    im = _task(text)
    assert im.goal == "(ontop money_n_01_1 checkout_n_03_1)" and not im.weakened
    assert "never open" in im.trivial[0].why


@pytest.mark.parametrize("goal, message", [
    ("(forn (\u00b2) (?c - cabinet.n.01) (open ?c))", "expected (forn (N) (?x - CATEGORY) FORMULA)"),
    ("(forn (99999999) (?c - cabinet.n.01) (open ?c))", "expected (forn (N)"),
])
def test_forn_with_a_non_ascii_count_is_a_clear_error(tmp_path, capsys, goal, message):
    src = tmp_path / "f.bddl"
    src.write_text(STORE.split("(:goal")[0] + f"(:goal {goal}))", encoding="utf-8")
    assert import_main([str(src)]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: {src}:") and message in err


def test_a_region_whose_target_is_a_drawer_is_exit_2(tmp_path, capsys):
    text = """(define (problem t) (:domain robosuite)
  (:regions (top_region (:target cabinet_1)) (inner (:target cabinet_1_top_region)))
  (:fixtures table - table cabinet_1 - wooden_cabinet) (:objects bowl_1 - white_bowl)
  (:init (On bowl_1 table)) (:goal (And (In bowl_1 cabinet_1_top_region))))"""
    src = tmp_path / "r.bddl"
    src.write_text(text)
    assert import_main([str(src)]) == 2
    err = capsys.readouterr().err
    assert "region 'inner': its target 'cabinet_1_top_region' is a drawer" in err and "internal error" not in err


def test_a_huge_file_is_refused_quickly_and_trailing_text_early(tmp_path, capsys):
    big = tmp_path / "big.bddl"
    with open(big, "w") as fh:
        fh.write("(define (problem t))\n")
        fh.write(("(x " * 1000 + "\n") * 12_500)  # 50 MB
    assert import_main([str(big)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and err.count("\n") == 1
    text = "(define (problem t))\n" + "(x) " * 200_000
    with pytest.raises(BddlError, match=r"^f:2:1: text after the problem's closing"):
        parse_bddl(text, source="f")


def test_out_onto_a_file_or_under_one_is_refused_before_any_work(tmp_path, capsys):
    src = tmp_path / "s.bddl"
    src.write_text(STORE)
    afile = tmp_path / "afile"
    afile.write_text("keep")
    for out in (afile, afile / "sub"):
        assert import_main([str(src), "-o", str(out), "--plan"]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: ") and "--out" in err and "file" in err
    assert afile.read_text() == "keep"


def test_import_help_works(capsys):
    from gsr_sym.cli import main

    with pytest.raises(SystemExit) as exc:
        main(["import", "--help"])
    assert exc.value.code == 0 and "--allow-weakened" in capsys.readouterr().out


def test_reading_the_packages_activities():
    from gsr_sym.bddl.knowledge import activity_files, knowledge

    files = activity_files()
    assert len(files) >= 1000 and files == sorted(files)
    kb = knowledge()
    assert kb is not None and "fruit.n.01" in kb.get("apple.n.01").hypernyms
    im = import_task(read_bddl(next(f for f in files if f.parent.name == "bag_groceries")))
    assert im.goal.count("(inside ") == 8 and not im.weakened


def test_folded_is_kept_as_written_and_said_unreachable():
    from gsr_sym import compile_graph
    from gsr_sym.diagnose import diagnose

    text = STORE.split("(:goal")[0] + "(:goal (and (folded ?money.n.01_1))))"
    im = _task(text)
    assert im.goal == "(folded money_n_01_1)" and not im.weakened
    d = diagnose(compile_graph(im.graph, "household", goal=im.goal))
    # fold is a skill for cloth (BEHAVIOR's cloth ability): money is none, and the diagnosis says so
    assert d.unreachable and "(folded money_n_01_1): money_n_01_1 is a thing, which is no cloth" in d.message
    im = _task(text.replace("(ontop money.n.01_1 lawn.n.01_1)", "(ontop money.n.01_1 lawn.n.01_1) (folded money.n.01_1)"))
    assert "folded" in {n["id"]: n for n in im.scene["nodes"]}["money_n_01_1"]["states"]


def test_import_plan_says_why_a_goal_cannot_be_reached(tmp_path, capsys):
    src = tmp_path / "stuck.bddl"
    src.write_text(STORE.split("(:goal")[0] + "(:goal (and (open ?checkout.n.03_1))))")
    assert import_main([str(src), "--plan", "-o", str(tmp_path / "o")]) == 1
    out = capsys.readouterr().out
    assert "plan: unsolvable (the goal cannot be reached: (opened checkout_n_03_1): checkout_n_03_1 is a counter, " \
           "which has no lid, door or drawer to open or close)" in out
    report = json.loads((tmp_path / "o" / "stuck.import.json").read_text())
    assert report["plan"]["diagnosis"][0]["literal"] == "(opened checkout_n_03_1)"
    assert "driver exit code" not in out
