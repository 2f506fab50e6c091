"""Physics execution with real pybullet and OMPL: IK, collision checks, RRT*, meta-skills, the
engine's log and ΔSG comparison, the CLI run folder and the environment's physics mode."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import pytest

pytest.importorskip("pybullet")
pytest.importorskip("ompl")

from gsr_sym.tasks.freeze import load_task  # noqa: E402
from gsr_sym.compile import compile_graph  # noqa: E402
from gsr_sym.scene_graph import from_dict  # noqa: E402
from gsr_sym.sim import motion, skills  # noqa: E402
from gsr_sym.sim.engine import CARRY, Engine  # noqa: E402
from gsr_sym.sim.extract import extract  # noqa: E402
from gsr_sym.sim.run import delta_difference, run_plan  # noqa: E402
from gsr_sym.sim.world import build  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture()
def world():
    w = build(load_task("sod-easy-00").graph, seed=0)
    yield w
    w.close()


@pytest.fixture()
def bare():
    """A table with one cube on it (at the table's -x end)."""
    g = from_dict({"nodes": [{"id": "table", "category": "table"},
                             {"id": "red_cube_1", "category": "cube", "attributes": {"color": "red"}}],
                   "edges": [["red_cube_1", "ontop", "table"]]})
    w = build(g, seed=0)
    yield w
    w.close()


def _appliance_problem():
    g = from_dict({"nodes": [{"id": "table", "category": "table"},
                             {"id": "microwave_1", "category": "microwave", "states": ["closed", "off"]},
                             {"id": "red_cube_1", "category": "cube", "attributes": {"color": "red"}}],
                   "edges": [["microwave_1", "ontop", "table"], ["red_cube_1", "ontop", "table"]]})
    return compile_graph(g, goal="(and (turned-on microwave_1) (opened microwave_1))")


# -- motion -------------------------------------------------------------------------------

def test_ik_meets_the_fk_check_and_refuses_an_unreachable_pose(bare):
    world = bare
    world.set_base((0.0, -0.9, 0.7), math.pi / 2)
    orn = skills.down(world.p, math.pi / 2)
    r = motion.solve_ik(world, (0.0, -0.4, 0.95), orn, rest=CARRY)
    assert r.q is not None and r.pos_err <= 1e-3 and r.rot_err <= 0.01
    assert all(lo <= v <= hi for v, lo, hi in zip(r.q, world.lower, world.upper))
    world.set_arm(r.q)
    pos, o = world.ee()
    assert math.dist(pos, (0.0, -0.4, 0.95)) <= 1e-3 and motion.quat_angle(o, orn) <= 0.01
    far = motion.solve_ik(world, (0.0, 1.5, 0.95), orn, rest=CARRY)
    assert far.q is None and far.pos_err > 0.1


def test_collision_checker_sees_the_table_and_ignores_always_touching_links(bare):
    world = bare
    world.set_base((0.0, -0.9, 0.7), math.pi / 2)
    ck = motion.Checker(world)
    assert ck.valid(CARRY)  # the hand and the fingers touch in every configuration: filtered
    orn = skills.down(world.p, math.pi / 2)
    inside = motion.solve_ik(world, (0.0, -0.3, 0.70), orn, rest=CARRY, pos_tol=0.02, rot_tol=0.1)
    assert inside.q is not None
    assert not ck.valid(inside.q)  # the hand 5 cm into the table top
    assert ck.last and "body" in ck.last[0]
    ck.allowed = frozenset({world.bodies["table"]})
    assert ck.valid(inside.q)


def test_free_motion_is_a_line_when_clear_and_rrt_around_an_obstacle(bare):
    world = bare
    p = world.p
    world.set_base((0.0, -0.9, 0.7), math.pi / 2)
    ck = motion.Checker(world)
    orn = skills.down(p, math.pi / 2)
    a = motion.solve_ik(world, (-0.25, -0.45, 0.95), orn, rest=CARRY).q
    b = motion.solve_ik(world, (0.25, -0.45, 0.95), orn, rest=CARRY).q
    assert a and b
    m = motion.plan_free(world, a, b, ck, seed=0)
    assert m.planner == "line" and len(m.path) == 2
    wall = p.createMultiBody(0, p.createCollisionShape(p.GEOM_BOX, halfExtents=[0.02, 0.3, 0.12]),
                             basePosition=[0.0, -0.45, 0.97])
    assert not ck.segment(a, b)
    m = motion.plan_free(world, a, b, ck, seed=0, time_cap=5.0)
    assert m.planner in ("rrtstar", "rrtconnect") and m.ok
    assert m.path[0] == pytest.approx(a) and m.path[-1] == pytest.approx(b)
    assert all(ck.valid(q) for q in motion.densify(m.path, 0.04))
    p.removeBody(wall)


# -- skills and the engine ---------------------------------------------------------------------

def test_pick_and_place_inside_with_a_constraint_grasp(world):
    eng = Engine(world)
    log = eng.execute("pick", ("blue_cube_1", "table"), "pick blue_cube_1")
    assert log.success, log.to_dict()
    assert [w.kind for w in log.waypoints] == ["base", "gripper", "free", "cartesian", "gripper", "cartesian"]
    assert all(w.ok for w in log.waypoints) and log.sim_steps > 0
    g = extract(world)
    assert g.holding == "blue_cube_1" and g.support_of("blue_cube_1") is None
    assert world.grasp is not None and world.p.getConstraintInfo(world.grasp.constraint)[4] == world.p.JOINT_FIXED
    log = eng.execute("place-inside", ("blue_cube_1", "blue_box"), "place inside blue_box")
    assert log.success, log.to_dict()
    g = extract(world)
    assert g.holding is None and str(g.support_of("blue_cube_1")) == "blue_cube_1 inside blue_box"


def test_a_failed_waypoint_names_its_cause(world):
    eng = Engine(world)
    assert eng.execute("pick", ("blue_cube_1", "table")).success
    # nothing can go inside the held cube; the engine says why instead of raising
    log = eng.execute("open", ("blue_cube_1", "blue_cube_1"))
    assert not log.success and log.cause == "no_skill" and "no lid" in log.waypoints[0].detail
    # a verb the domain may gain (BEHAVIOR's skills) with no meta-skill here: refused, not raised
    log = eng.execute("fold", ("blue_cube_1",))
    assert not log.success and log.cause == "no_skill" and "no meta-skill" in log.waypoints[0].detail


def test_drawers_and_lids_are_opened_by_the_arm():
    task = load_task("sas-complex-00")  # top drawer open; items in a closed box
    res = run_plan(task.problem(), ["close cabinet_1_drawer_top", "open cabinet_1_drawer_middle", "open yellow_box"])
    assert [s.agree for s in res.steps] == [True, True, True], [s.differences for s in res.steps]
    assert all(s.action.success for s in res.steps)
    for s in res.steps:
        follow = [w for w in s.action.waypoints if w.kind == "follow_joint"]
        assert follow and follow[0].ok and "passive joint" in follow[0].detail and "tracking error" in follow[0].detail
        err_mm = float(follow[0].detail.split("hand-handle tracking error ")[1].split(" mm")[0])
        assert err_mm <= 15.0  # bounded: past the bound the grasp slips and the step fails
    g = res.final_graph
    assert "closed" in g.node("cabinet_1_drawer_top").states and "open" in g.node("cabinet_1_drawer_middle").states
    assert "open" in g.node("yellow_box").states


def test_opening_fails_when_the_arm_does_not_move(monkeypatch):
    """The joints have no drive of their own: with the arm held still during the follow, the drawer
    stays shut and the step fails as joint_stuck."""
    from gsr_sym.sim import engine as engine_mod

    real = engine_mod.motion.execute

    def frozen(world, path, *, speed=None, watch=None):
        if speed == engine_mod.FOLLOW_SPEED:  # the follow: keep the arm where it is, let time pass
            world.command_arm(world.arm())
            world.step(len(path) * 20)
            return 0.0
        return real(world, path, speed=speed, watch=watch)

    monkeypatch.setattr(engine_mod.motion, "execute", frozen)
    task = load_task("sas-complex-00")
    with build(task.graph, seed=0) as w:
        log = Engine(w).execute("open", ("cabinet_1_drawer_bottom",), "open cabinet_1_drawer_bottom")
        assert not log.success and log.cause == "joint_stuck", log.to_dict()
        assert w.joint_value("cabinet_1_drawer_bottom") < 0.02
        assert "closed" in extract(w).node("cabinet_1_drawer_bottom").states


def test_articulated_joints_are_passive():
    """No joint of the scene holds a position target of its own: pulled by its handle, a drawer slides."""
    with build(load_task("sas-complex-00").graph, seed=0) as w:
        art = w.joints["cabinet_1_drawer_bottom"]
        q0 = w.joint_value("cabinet_1_drawer_bottom")
        for _ in range(120):
            w.p.applyExternalForce(art.body, art.link, [0, -20.0, 0], [0, 0, 0], w.p.LINK_FRAME)
            w.step(1)
        assert w.joint_value("cabinet_1_drawer_bottom") - q0 > 0.05


def test_a_grasp_needs_two_fingers_and_breaks_when_they_let_go(world):
    eng = Engine(world)
    ok, why = world.grasp_node("blue_cube_1")  # the hand is nowhere near it
    assert not ok and "left no" in why and world.grasp is None
    log = eng.execute("pick", ("blue_cube_1", "table"), "pick blue_cube_1")
    assert log.success, log.to_dict()
    close = next(w for w in log.waypoints if w.name == "close")
    assert "both fingers in contact" in close.detail
    # open the fingers without letting go on purpose: the object drops and the grasp says why
    world.set_fingers(0.08, steps=60)
    world.step(30)
    assert world.grasp is None and world.grasp_lost is not None and world.grasp_lost[0] == "drop"
    assert extract(world).holding is None


def _drawer_scene():
    """A three-drawer cabinet, a mug (a cup with a handle at the catalogue's size) on the table and
    an open box holding a cube."""
    nodes = [{"id": "floor", "category": "floor"}, {"id": "table", "category": "table", "attributes": {"asset": "table"}},
             {"id": "cabinet_1", "category": "cabinet", "attributes": {"asset": "cabinet_three_drawer"},
              "parts": [f"cabinet_1_drawer_{t}" for t in ("top", "middle", "bottom")]},
             {"id": "yellow_box", "category": "box", "attributes": {"asset": "box_yellow", "color": "yellow"},
              "states": ["open"]},
             {"id": "blue_mug_1", "category": "mug", "attributes": {"asset": "mug_blue", "color": "blue"}},
             {"id": "white_cube_1", "category": "cube", "attributes": {"asset": "cube_white", "color": "white"}}]
    nodes += [{"id": f"cabinet_1_drawer_{t}", "category": "drawer", "states": ["closed"]}
              for t in ("top", "middle", "bottom")]
    edges = [["table", "ontop", "floor"], ["cabinet_1", "ontop", "floor"], ["yellow_box", "ontop", "table"],
             ["blue_mug_1", "ontop", "table"], ["white_cube_1", "inside", "yellow_box"]]
    return from_dict({"nodes": nodes, "edges": edges})


def test_plan_run_agrees_with_the_verifier_and_meets_the_goal():
    problem = compile_graph(_drawer_scene(), "gsr")
    plan = ["open cabinet_1_drawer_middle", "pick white_cube_1", "place inside cabinet_1_drawer_middle"]
    res = run_plan(problem, plan, seed=0)
    assert res.initial_differences == ()
    assert all(s.executed and s.agree for s in res.steps), [s.differences for s in res.steps]
    assert str(res.final_graph.support_of("white_cube_1")) == "white_cube_1 inside cabinet_1_drawer_middle"
    assert res.agreement == 1.0


def test_a_pull_past_the_pads_friction_is_a_slip(world):
    eng = Engine(world)
    assert eng.execute("pick", ("blue_cube_1", "table")).success
    body = world.bodies["blue_cube_1"]
    for _ in range(60):  # 100 N down: more than the two pads' friction (2 x 0.9 x 20 N) can bear
        if world.grasp is None:
            break
        world.p.applyExternalForce(body, -1, [0, 0, -100.0], [0, 0, 0], world.p.LINK_FRAME)
        world.step(1)
    assert world.grasp is None and world.grasp_lost[0] == "slip", world.grasp_lost


def test_a_box_is_carried_by_its_tab():
    task = load_task("sas-general-00")  # blue box on yellow box on red box
    res = run_plan(task.problem(), ["pick blue_box", "place on table"], seed=0)
    assert [s.agree for s in res.steps] == [True, True], [s.differences for s in res.steps]
    assert all(s.action.success for s in res.steps)
    close = next(w for w in res.steps[0].action.waypoints if w.name == "close")
    assert "both fingers in contact" in close.detail
    assert str(res.final_graph.support_of("blue_box")) == "blue_box ontop table"


def test_agreement_is_undefined_without_an_executed_step():
    res = run_plan(load_task("sod-easy-00").problem(), ["place inside blue_box"])
    assert not any(s.executed for s in res.steps)
    assert res.agreement is None and res.to_dict()["agreement"] is None and res.failed_actions == ()


def test_a_full_box_fails_as_no_room():
    from gsr_sym.sim.errors import SkillError

    task = load_task("sod-easy-00")
    with build(task.graph, seed=0) as w:
        eng = Engine(w)
        assert eng.execute("pick", ("blue_cube_1", "table")).success
        import gsr_sym.sim.skills as sk

        real, real_floor = sk.container_slots, sk._free_floor
        try:
            sk.container_slots = lambda *a, **k: []  # noqa: E731 - every slot taken
            sk._free_floor = lambda *a, **k: None  # noqa: E731 - and no free spot on its floor
            log = eng.execute("place-inside", ("blue_cube_1", "blue_box"))
        finally:
            sk.container_slots, sk._free_floor = real, real_floor
        assert not log.success and log.cause == "no_room", log.to_dict()
        assert issubclass(SkillError, Exception)


def test_an_invalid_step_is_not_executed_and_a_disagreement_is_reported():
    task = load_task("sod-easy-00")
    res = run_plan(task.problem(), ["place inside blue_box", "pick blue_cube_1"])
    assert not res.steps[0].valid and not res.steps[0].executed and res.steps[0].action is None
    assert res.steps[1].executed and res.steps[1].agree
    d = res.steps[1].observed
    assert delta_difference(d, d) == []
    other = d._replace(holding=None)
    assert any("holding" in x for x in delta_difference(d, other))


def test_runs_are_deterministic_under_a_seed():
    task = load_task("sod-general-02")
    plan = ["pick " + task.graph.edges[1].source]
    a = run_plan(task.problem(), plan, seed=4)
    b = run_plan(task.problem(), plan, seed=4)
    assert a.final_graph.to_dict() == b.final_graph.to_dict()
    strip = lambda r: [{k: v for k, v in s.to_dict().items() if k != "execution"} for s in r.steps]  # noqa: E731
    assert strip(a) == strip(b)
    assert [s.action.sim_steps for s in a.steps] == [s.action.sim_steps for s in b.steps]


# -- CLI and environment ---------------------------------------------------------------------------

def test_cli_run_writes_the_run_folder(tmp_path):
    from PIL import Image

    from gsr_sym.cli.sim import main

    out = tmp_path / "run"
    rc = main(["run", str(ROOT / "problems/examples/closed_box_fixed.json"), "--out", str(out)])
    assert rc == 0
    log = json.loads((out / "log.json").read_text())
    steps = [s for s in log["steps"] if s["executed"]]
    assert steps and all(s["agree"] for s in steps) and log["goal_satisfied"] is True
    assert {"predicted", "observed", "execution"} <= set(steps[0])
    assert steps[0]["execution"]["waypoints"][0]["kind"] == "base"
    frames = sorted((out / "frames").glob("step-*.png"))
    assert len(frames) == len(steps) + 1
    assert Image.open(frames[0]).size == (320, 240)
    gif = Image.open(out / "run.gif")
    assert gif.n_frames == len(frames)


def test_cli_errors_are_typed(monkeypatch, tmp_path):
    from gsr_sym.cli import main as top

    monkeypatch.delenv("DISPLAY", raising=False)
    assert top(["sim", "run", "sod-easy-00", "--gui", "--out", str(tmp_path / "x")]) == 2
    assert top(["sim", "run", "no-such-task-00", "--no-frames", "--out", str(tmp_path / "y")]) == 2
    import importlib.util

    real = importlib.util.find_spec
    monkeypatch.setattr(importlib.util, "find_spec", lambda name, *a: None if name == "ompl" else real(name, *a))
    from gsr_sym.sim.errors import SimUnavailable, require_sim

    with pytest.raises(SimUnavailable, match=r"pip install 'gsr-sym\[sim\]'"):
        require_sim()


def test_cli_out_onto_a_file_is_one_error_line_and_exit_2(tmp_path, capsys):
    from gsr_sym.cli import main as top

    f = tmp_path / "file"
    f.write_text("x")
    for out in (f, f / "sub"):
        assert top(["sim", "run", "sod-easy-00", "--no-frames", "--out", str(out)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("error:") and "--out" in err[0]
    assert f.read_text() == "x"


def test_cli_prints_an_initial_edge_the_physics_lost(tmp_path, capsys):
    from gsr_sym.cli.sim import main

    g = load_task("sod-easy-00").graph.to_dict()
    g["nodes"].append({"id": "shelf_1", "category": "shelf",
                       "aabb": {"min": [0, 0, 0], "max": [9e299, 9e299, 9e299]}})
    g["edges"] = [e for e in g["edges"] if e["source"] != "yellow_cube_1"] + [
        {"source": "yellow_cube_1", "relation": "ontop", "target": "shelf_1"}]
    plan = tmp_path / "p.json"
    plan.write_text(json.dumps({"name": "x", "scene": g, "goal": {"pddl": "(inside blue_cube_1 blue_box)"},
                                "plan": ["END"]}))
    rc = main(["run", str(plan), "--no-frames", "--out", str(tmp_path / "o")])
    out = capsys.readouterr().out
    assert "initial scene: missing edge: yellow_cube_1 ontop shelf_1" in out
    assert "agreement undefined" in out and rc == 1


def test_bench_physics_summary_tables_failures_by_cause():
    from gsr_sym.bench.runner import Episode, markdown_tables, summarize

    rep_ok = {"physics": {"agree": True, "execution": {"skill": "pick", "success": True, "cause": None}}}
    rep_bad = {"physics": {"agree": True, "execution": {"skill": "open", "success": False, "cause": "joint_stuck"}}}
    ep = Episode("sod-easy-00", "sod-easy", 0, 0.0, "p", 0.5, False, 2, True, None, (rep_ok, rep_bad, {}))
    s = summarize([ep], {"policy": "p", "trials": 1, "noise": [0.0], "base_seed": 0, "tasks": 1, "physics": True})
    assert s["physics"]["cells"]["sod-easy"]["executed"] == 2
    assert s["physics"]["cells"]["sod-easy"]["success_rate"] == 0.5
    assert s["physics"]["causes"]["joint_stuck"]["count"] == 1
    text = markdown_tables(s)
    assert "failed actions by cause" in text and "| joint_stuck | 1 | 1 | open 1 |" in text


def test_importing_gsr_sym_sim_does_not_import_pybullet():
    import subprocess

    code = "import sys, gsr_sym.sim, gsr_sym.env.gym_env, gsr_sym.bench.runner; print('pybullet' in sys.modules, 'ompl' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False False"


def test_environment_physics_mode_observes_the_extracted_graph():
    from gsr_sym.env.gym_env import GSREnv

    task = load_task("sod-easy-00")
    env = GSREnv(task, physics=True)
    try:
        obs, info = env.reset(seed=0)
        obs, reward, term, trunc, info = env.step("pick blue_cube_1")
        phys = info["report"]["physics"]
        assert phys["agree"] and phys["execution"]["success"]
        assert info["graph"]["robot"]["holding"] == "blue_cube_1"
        obs, reward, term, trunc, info = env.step("place inside blue_box")
        assert info["report"]["physics"]["agree"] and reward > 0
        obs, reward, term, trunc, info = env.step("place on table")  # the hand is empty: not executed
        assert "physics" not in info["report"] and not info["valid"]
    finally:
        env.close()
