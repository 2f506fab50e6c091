"""Substances in the household domain (BEHAVIOR's particle systems) and the skills that change them:
clean, soak, fill, pour, apply; fold / unfold for cloth; cook and freeze by heat and cold sources;
attach, detach, drape and overlay.

The domain's PDDL and the verifier must say the same: planners' plans verify, and every step the
verifier takes or refuses agrees with unified-planning's reading of domains/household.pddl.
"""

import itertools
import random

import pytest

from gsr_sym import Verifier, compile_graph, scene_graph
from gsr_sym.actions import Command, parse_command
from gsr_sym.errors import CompileError
from gsr_sym.planning import solve
from gsr_sym.scene_graph import Edge
from gsr_sym.verify import ErrorKind

RAG = {"removes": ["dust_1"], "removes_when": {"stain_1": ["soap_1"]}, "absorbs": True}


def _kitchen(holding=None, extra_edges=()):
    nodes = [("counter_1", "counter", {}), ("sink_1", "sink", {}), ("plate_1", "plate", {}),
             ("rag_1", "towel", RAG), ("soap_bottle_1", "lidded_vessel", {}), ("bucket_1", "bucket", {}),
             ("shaker_1", "thing", {}), ("cloth_1", "towel", {"foldable": True}), ("dust_1", "substance", {}),
             ("stain_1", "substance", {}), ("soap_1", "substance", {}), ("water_1", "substance", {"cooks_into": "boiled_1"}),
             ("salt_1", "substance", {}), ("stove_1", "stove", {"heat_source": "on"}), ("pan_1", "pan", {}),
             ("steak_1", "food", {"cookable": True, "freezable": True}),
             ("fridge_1", "fridge", {"cold_source": "shut"}), ("wreath_1", "thing", {"attachable": True}),
             ("nail_1", "thing", {"attachable": True}), ("sheet_1", "towel", {"foldable": True, "drapeable": True}),
             ("bed_1", "bed", {}), ("boiled_1", "substance", {}), ("mug_1", "vessel", {})]
    edges = [[x, "ontop", "counter_1"] for x in ("plate_1", "rag_1", "soap_bottle_1", "bucket_1", "shaker_1",
                                                  "cloth_1", "pan_1", "steak_1", "wreath_1", "sheet_1",
                                                  "mug_1")]
    edges += [["nail_1", "ontop", "bed_1"]]
    edges += [["plate_1", "covered", "dust_1"], ["plate_1", "covered", "stain_1"],
              ["soap_bottle_1", "filled", "soap_1"], ["soap_bottle_1", "holds", "soap_1"],
              ["sink_1", "insource", "water_1"], ["shaker_1", "insource", "salt_1"], *extra_edges]
    return scene_graph.from_dict({"nodes": [{"id": i, "category": c, "attributes": a,
                                             "states": ["future"] if i == "boiled_1" else []} for i, c, a in nodes],
                                  "edges": [e for e in edges if e[0] != holding], "robot": {"holding": holding}})


def test_the_commands_read_and_write_back():
    for text, verb, sub in [("clean plate_1", "clean", None), ("wipe dust_1 off plate_1", "clean", "dust_1"),
                            ("soak in sink_1", "soak", None), ("soak water_1 in sink_1", "soak", "water_1"),
                            ("fill from sink_1", "fill", None), ("pour soap_1 into bucket_1", "pour", "soap_1"),
                            ("apply to plate_1", "apply", None), ("sprinkle plate_1", "apply", None),
                            ("pour salt_1 on plate_1", "apply", "salt_1"), ("fold cloth_1", "fold", None)]:
        parsed = parse_command(text)
        assert parsed.ok and parsed.command == Command(parsed.command.verb, parsed.command.args, None, sub)
        assert parsed.command.verb == verb
        assert parse_command(str(parsed.command)).command == parsed.command  # the written form reads back
    assert str(parse_command("clean dust_1 off plate_1").command) == "clean dust_1 off plate_1"
    assert parse_command("clean dust_9 off plate_1", ids={"plate_1", "dust_1"}).status.value == "hallucination"


def test_the_scene_compiles_substances_to_atoms_and_knowledge_to_static_facts():
    p = compile_graph(_kitchen(), "household")
    assert {("covered", "plate_1", "dust_1"), ("filled", "soap_bottle_1", "soap_1"),
            ("contains", "soap_bottle_1", "soap_1")} <= p.init - p.static
    assert {("insource", "sink_1", "water_1"), ("flows", "sink_1"), ("removes", "rag_1", "dust_1"),
            ("removes-soaked", "rag_1", "stain_1", "soap_1"), ("absorbs", "rag_1"), ("foldable", "cloth_1")} <= p.static
    assert ("flows", "shaker_1") in p.static and ("absorbs", "cloth_1") not in p.static
    back = p.to_graph(p.init)
    assert {Edge("plate_1", "covered", "dust_1"), Edge("soap_bottle_1", "holds", "soap_1"),
            Edge("sink_1", "insource", "water_1")} <= set(back.edges)


@pytest.mark.parametrize("edge, message", [
    (["plate_1", "covered", "rag_1"], "rag_1 is a towel, not a substance"),
    (["plate_1", "filled", "water_1"], "plate_1 is a plate, which cannot hold things inside"),
    (["dust_1", "covered", "water_1"], "dust_1 is a substance; only things are covered"),
])
def test_a_substance_edge_that_does_not_fit_is_refused(edge, message):
    with pytest.raises(CompileError, match=message):
        compile_graph(_kitchen(extra_edges=[edge]), "household")


def test_substances_locate_nothing_and_may_be_on_many_things():
    g = _kitchen(extra_edges=[["rag_1", "covered", "dust_1"], ["bucket_1", "covered", "dust_1"]])
    assert g.support_of("rag_1") == Edge("rag_1", "ontop", "counter_1")
    assert g.support_of("dust_1") is None


def test_cleaning_a_stain_needs_the_rag_soaked_first():
    v = Verifier(compile_graph(_kitchen(), "household"))
    r = v.verify(["pick rag_1", "clean plate_1", "clean stain_1 off plate_1"])
    assert r.steps[1].valid and r.steps[1].action == "(clean plate_1 rag_1 dust_1)"
    assert r.steps[1].delta.removed_edges == (Edge("plate_1", "covered", "dust_1"),)
    bad = r.steps[2]
    assert not bad.valid and bad.error is ErrorKind.MISSING_STEP
    assert "rag_1 is not soaked with soap_1" in bad.message
    ok = v.verify(["open soap_bottle_1", "pick rag_1", "soak in soap_bottle_1", "clean stain_1 off plate_1",
                   "clean plate_1"])
    assert ok.valid, [s.message for s in ok.steps]
    assert ok.steps[2].delta.added_edges == (Edge("rag_1", "saturated", "soap_1"),)
    assert {e for e in ok.final_graph.edges if e.relation == "covered"} == set()


def test_wrong_substance_steps_say_why_in_scene_graph_words():
    v = Verifier(compile_graph(_kitchen(), "household"))
    s0 = v.initial
    r = v.step(s0, "clean plate_1").report
    assert r.error is ErrorKind.MISSING_STEP and "the gripper is empty; clean needs a cleaning tool" in r.message
    held = v.step(s0, "pick shaker_1").state
    r = v.step(held, "clean plate_1").report
    assert r.error is ErrorKind.AFFORDANCE and "shaker_1 is a thing, which does not clean" in r.message
    r = v.step(held, "soak in sink_1").report
    assert r.error is ErrorKind.AFFORDANCE and "shaker_1 is a thing, which soaks nothing up" in r.message
    r = v.step(held, "apply to plate_1")
    assert r.report.valid and r.report.delta.added_edges == (Edge("plate_1", "covered", "salt_1"),)
    assert v.step(r.state, "apply to plate_1").report.error is ErrorKind.ADDITIONAL_STEP
    bucket = v.step(s0, "pick bucket_1").state
    filled = v.step(bucket, "fill from sink_1")
    assert filled.report.valid and set(filled.report.delta.added_edges) == {
        Edge("bucket_1", "filled", "water_1"), Edge("bucket_1", "holds", "water_1")}
    r = v.step(filled.state, "pour into plate_1").report
    assert r.error is ErrorKind.AFFORDANCE and "plate_1 is a plate; nothing can be placed inside it" in r.message
    # a full bucket fills the smaller mug; into the bigger (opened) soap bottle only some goes
    r = v.step(filled.state, "pour into mug_1").report
    assert r.action == "(pour-full bucket_1 mug_1 water_1)"
    assert set(r.delta.added_edges) == {Edge("mug_1", "filled", "water_1"), Edge("mug_1", "holds", "water_1")}
    opened = v.step(v.step(s0, "open soap_bottle_1").state, "pick bucket_1").state
    r = v.step(v.step(opened, "fill from sink_1").state, "pour into soap_bottle_1").report
    assert r.action == "(pour bucket_1 soap_bottle_1 water_1)" and r.delta.added_edges == (
        Edge("soap_bottle_1", "holds", "water_1"),)
    assert v.step(s0, "fold cloth_1").report.valid
    r = v.step(s0, "fold plate_1").report
    assert r.error is ErrorKind.AFFORDANCE and "it cannot be folded" in r.message


def test_cook_and_freeze_need_a_source_that_works_on_the_thing():
    v = Verifier(compile_graph(_kitchen(), "household"))
    s0 = v.initial
    r = v.step(s0, "cook steak_1").report
    assert r.error is ErrorKind.MISSING_STEP and "cook needs it on or in a heat source" in r.message
    plan = ["pick pan_1", "place on stove_1", "pick steak_1", "place on pan_1", "cook steak_1"]
    r = v.verify(plan)
    assert not r.steps[4].valid and "stove_1 is off; cook needs it on" in r.steps[4].message
    r = v.verify([*plan[:4], "turn on stove_1", "cook steak_1"])
    assert r.valid and r.steps[5].action == "(cook-on-vessel-on steak_1 stove_1 pan_1)"
    assert {c.node: c.added for c in r.steps[5].delta.states} == {"steak_1": ("cooked", "hot")}
    r = v.verify(["open fridge_1", "pick steak_1", "place inside fridge_1", "freeze steak_1"])
    assert not r.steps[3].valid and "fridge_1 is open; freeze needs it closed" in r.steps[3].message
    r = v.verify(["open fridge_1", "pick steak_1", "place inside fridge_1", "close fridge_1", "freeze steak_1"])
    assert r.valid and "frozen" in r.final_graph.node("steak_1").states
    r = v.step(s0, "freeze plate_1").report
    assert r.error is ErrorKind.AFFORDANCE and "it cannot be frozen" in r.message
    # a container's contents: the water it is filled with cooks into boiled_1, which then exists
    assert ("real", "boiled_1") not in s0 and ("real", "water_1") in s0
    r = v.verify(["pick bucket_1", "fill from sink_1", "place on stove_1", "turn on stove_1", "cook bucket_1"])
    assert r.valid and r.steps[4].action == "(cook-filled-on bucket_1 stove_1 water_1 boiled_1)"
    assert {("real", "boiled_1"), ("filled", "bucket_1", "boiled_1")} <= r.final_state
    assert ("filled", "bucket_1", "water_1") not in r.final_state
    assert str(parse_command("cook water_1 in bucket_1").command) == "cook water_1 in bucket_1"


def test_attach_drape_and_overlay_fix_the_held_thing_and_detach_takes_it_back():
    v = Verifier(compile_graph(_kitchen(), "household"))
    r = v.verify(["pick wreath_1", "attach to nail_1", "detach wreath_1", "attach wreath_1 to nail_1"])
    assert r.valid, [s.message for s in r.steps]
    assert r.steps[1].delta.added_edges == (Edge("wreath_1", "attached", "nail_1"),)
    assert r.steps[2].delta.holding == (None, "wreath_1")
    g = r.final_graph
    assert g.support_of("wreath_1") is None and Edge("wreath_1", "attached", "nail_1") in g.edges
    r = v.verify(["pick sheet_1", "drape over bed_1"])
    assert r.valid and r.steps[1].delta.added_edges == (Edge("sheet_1", "draped", "bed_1"),)
    r = v.verify(["pick sheet_1", "overlay on bed_1"])
    assert r.valid and r.steps[1].delta.added_edges == (Edge("sheet_1", "overlaid", "bed_1"),)
    r = v.verify(["pick steak_1", "attach to nail_1", "drape over bed_1"])
    assert r.steps[1].error is ErrorKind.AFFORDANCE and "nothing attaches to it" in r.steps[1].message
    assert r.steps[2].error is ErrorKind.AFFORDANCE and "cannot be draped" in r.steps[2].message


def test_the_gsr_domain_has_no_substance_skills():
    from gsr_sym.examples import load_example

    v = Verifier(load_example("stack_chairs").problem)
    for text in ("clean yellow_chair", "fold yellow_chair", "cook yellow_chair", "attach to yellow_chair"):
        r = v.verify([text]).steps[0]
        assert r.error is ErrorKind.UNKNOWN_ACTION and "gsr domain has no" in r.message


GOALS = ["(and (not (covered plate_1 dust_1)) (not (covered plate_1 stain_1)))",
         "(and (covered plate_1 salt_1) (filled bucket_1 water_1) (folded cloth_1) (cooked steak_1) "
         "(attached wreath_1 nail_1) (draped sheet_1 bed_1))",
         "(and (frozen steak_1) (overlaid sheet_1 bed_1) (real boiled_1))",
         "(and (contains bucket_1 soap_1) (saturated rag_1 water_1) (not (covered plate_1 stain_1)))"]


@pytest.mark.parametrize("planner, goal", [("fast-downward", g) for g in GOALS] + [("pyperplan", GOALS[2])])
def test_planners_plans_verify(planner, goal):
    """Differential: what a planner finds on domains/household.pddl, the verifier takes step by step
    (pyperplan reads only positive goals: a clean plate is a negated one)."""
    p = compile_graph(_kitchen(), "household", goal=goal)
    res = solve(p, planner, timeout=60)
    assert res.solved, res.message
    report = Verifier(p).verify([*res.commands, "END"])
    assert report.success, [(s.text, s.message) for s in report.steps if not s.valid]


# -- against unified-planning's simulator -------------------------------------------------------

#: The schemas a substance command can ground to, with the position of the command's object.
VERB_SCHEMAS = {"clean": (("clean", 0), ("clean-soaked", 0)),
                "soak": (("soak", 1), ("soak-switched", 1), ("soak-in", 1)),
                "fill": (("fill", 1), ("fill-switched", 1)), "pour": (("pour-full", 1), ("pour", 1)),
                "apply": (("apply", 1), ("apply-poured", 1)), "fold": (("fold", 0),), "unfold": (("unfold", 0),),
                "cook": tuple((n, 0) for n in ("cook-on", "cook-in-vessel-on", "cook-on-vessel-on", "cook-in",
                                               "cook-in-in-vessel", "cook-in-on-vessel", "cook-shut",
                                               "cook-shut-in-vessel", "cook-shut-on-vessel", "cook-filled-on",
                                               "cook-contents-on", "cook-filled-in", "cook-contents-in",
                                               "cook-filled-shut", "cook-contents-shut")),
                "freeze": tuple((n, 0) for n in ("freeze-in", "freeze-in-in-vessel", "freeze-in-on-vessel",
                                                 "freeze-shut", "freeze-shut-in-vessel", "freeze-shut-on-vessel")),
                "attach": (("attach", 1),), "detach": (("detach", 0),), "drape": (("drape", 1),),
                "overlay": (("overlay", 1),), "turn_on": (("turn-on", 0),), "turn_off": (("turn-off", 0),),
                "pick": (("pick", 0), ("pick-out", 0)), "place_on": (("place-on-surface", 1), ("place-on", 1)),
                "place_inside": (("place-inside", 1), ("place-inside-counted", 1)), "open": (("open", 0),),
                "close": (("close", 0),)}
VERBS = ("clean", "soak in", "fill from", "pour into", "apply to", "fold", "unfold", "cook", "freeze", "attach to",
         "detach", "drape over", "overlay on", "pick", "place on", "place inside", "open", "close", "turn on",
         "turn off")


@pytest.mark.parametrize("seed", range(2))
def test_substance_steps_agree_with_unified_planning(seed):
    pytest.importorskip("unified_planning")
    import unified_planning.shortcuts as ups
    from unified_planning.io import PDDLReader
    from unified_planning.plans import ActionInstance

    from test_differential import up_atoms

    ups.get_environment().credits_stream = None
    rng = random.Random(seed)
    graph = _kitchen()
    p = compile_graph(graph, "household")
    prob = PDDLReader().parse_problem_string(p.bundle.path.read_text(encoding="utf-8"), p.to_pddl())
    sim = ups.SequentialSimulator(prob, name="sequential_simulator")
    objects = {o.name: o for o in prob.all_objects}
    v = Verifier(p)
    ups_state = sim.get_initial_state()
    state = p.init
    things = [n.id for n in graph.nodes if n.category != "substance"]
    candidates = [f"{verb} {x}" for verb in VERBS for x in things]
    valid = 0
    for _ in range(50):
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
            target = p.ids[cmd.args[0]]
            for name, pos in VERB_SCHEMAS[cmd.verb]:
                act = prob.action(name)
                pools = [[objects[target]] if k == pos else list(objects.values()) for k in range(len(act.parameters))]
                pools = [[o for o in pool if prm.type.is_compatible(o.type)] for pool, prm in zip(pools, act.parameters)]
                schema = p.domain.schemas[name]
                for combo in itertools.product(*pools):
                    pre = schema.ground(tuple(o.name for o in combo))[0]
                    if any(a[0] in p.domain.static_predicates and a not in state for a in pre):
                        continue
                    assert not sim.is_applicable(ups_state, ActionInstance(act, combo)), (text, name, combo)
        state = res.state
        assert state == up_atoms(ups_state), (text, sorted(state ^ up_atoms(ups_state)))
    assert valid >= 15


BDDL = """(define (problem clean_the_plate-0)
    (:domain omnigibson)
    (:objects
        plate.n.04_1 - plate.n.04
        rag.n.01_1 - rag.n.01
        dust.n.01_1 - dust.n.01
        countertop.n.01_1 - countertop.n.01
        floor.n.01_1 - floor.n.01
        agent.n.01_1 - agent.n.01
    )
    (:init
        (ontop plate.n.04_1 countertop.n.01_1)
        (ontop rag.n.01_1 countertop.n.01_1)
        (covered plate.n.04_1 dust.n.01_1)
        (inroom countertop.n.01_1 kitchen)
        (inroom floor.n.01_1 kitchen)
        (ontop agent.n.01_1 floor.n.01_1)
    )
    (:goal (and (not (covered ?plate.n.04_1 ?dust.n.01_1))))
)
"""


def test_a_behavior_cleaning_task_imports_as_written_and_the_rag_comes_from_the_knowledge_base():
    from gsr_sym.bddl import import_task, parse_bddl
    from gsr_sym.bddl.knowledge import knowledge

    if knowledge() is None:
        pytest.skip("BEHAVIOR's bddl package is not installed")
    im = import_task(parse_bddl(BDDL, source="clean.bddl"))
    assert not im.weakened and im.goal == "(not (covered plate_n_04_1 dust_n_01_1))"
    rag = next(n for n in im.scene["nodes"] if n["id"] == "rag_n_01_1")
    assert rag["attributes"]["removes"] == ["dust_n_01_1"] and rag["attributes"]["absorbs"] is True
    assert ["plate_n_04_1", "covered", "dust_n_01_1"] in im.scene["edges"]
    p = compile_graph(im.graph, "household", goal=im.goal)
    res = solve(p, "fast-downward", timeout=60)
    assert res.commands == ("pick rag_n_01_1", "clean dust_n_01_1 off plate_n_04_1")
    assert Verifier(p).verify([*res.commands, "END"]).success


def test_a_remover_uses_its_default_conditions_for_the_substances_it_does_not_name():
    from gsr_sym.bddl.knowledge import knowledge, remover, substance_kind

    if knowledge() is None:
        pytest.skip("BEHAVIOR's bddl package is not installed")
    rag, apron = remover("rag.n.01"), remover("apron.n.01")
    assert "crumb.n.03" not in rag and substance_kind("crumb.n.03") == "non_fluid" and rag["*non_fluid"] == ()
    assert substance_kind("dust.n.01") == "visual" and substance_kind("water.n.06") == "fluid"
    assert apron["dust.n.01"] is None and rag["mud.n.03"] == (("saturated", "water.n.06"),)
    assert remover("apple.n.01") is None and substance_kind("apple.n.01") is None
