"""GSR-Bench: catalogue, families, generator, frozen tasks, environment, noise, policies, runner."""

import json
import random
from collections import Counter

import pytest

from gsr_sym import bench
from gsr_sym.tasks.assets import catalogue
from gsr_sym.tasks.families import load_families
from gsr_sym.tasks.freeze import benchmark_dir, load_task, write_benchmark
from gsr_sym.tasks.generate import CELLS, generate
from gsr_sym.env.noise import observe, repair
from gsr_sym.resources import resolve_domain
from gsr_sym.verify import Verifier


def test_catalogue_has_the_papers_63_types_in_five_groups():
    assets = catalogue()
    assert len(assets) == 63
    assert Counter(a.group for a in assets.values()) == {"basic_primitives": 11, "articulated": 10,
                                                         "stable_hope": 14, "stable_scanned": 11, "turbosquid": 17}
    tax = resolve_domain("gsr").taxonomy
    for a in assets.values():
        cat = tax.get(a.category)
        assert a.graspable == cat.movable, a.name
        assert a.appliance == cat.switchable, a.name
        assert a.container == (cat.container or a.drawers > 0), a.name
        assert a.articulated == (cat.openable or a.drawers > 0), a.name
        assert len(a.size) == 3 and all(x > 0 for x in a.size)
    basic = {a.name for a in assets.values() if a.group == "basic_primitives"}
    assert {"box_red", "box_yellow", "box_blue", "mug_red", "cube_green", "cube_white"} <= basic


def test_every_cell_has_one_family_and_its_goal_names_declared_roles():
    fams = load_families()
    assert len(fams) == 7
    cells = [c for f in fams.values() for c in f.cells]
    assert sorted(cells) == sorted(CELLS)
    for f in fams.values():
        assert len(f.paraphrases) >= 3 and f.instruction


def test_a_user_adds_a_family_by_adding_a_file(tmp_path):
    src = load_families()["sod"].path.read_text()
    (tmp_path / "sod-copy.toml").write_text(src.replace('family = "sod"', 'family = "sod-copy"'))
    assert list(load_families(str(tmp_path))) == ["sod-copy"]
    (tmp_path / "bad.toml").write_text(src.replace("roles = [\"box\"]", "roles = []"))
    with pytest.raises(Exception, match="undeclared role"):
        load_families.__wrapped__(str(tmp_path))


@pytest.mark.parametrize("cell", CELLS)
def test_generation_is_deterministic(cell):
    a, b = generate(cell, 7), generate(cell, 7)
    assert a.graph.to_json() == b.graph.to_json() and a.goal == b.goal
    assert generate(cell, 8).graph.to_json() != a.graph.to_json()


def test_frozen_benchmark_regenerates_byte_identical(tmp_path):
    files = write_benchmark(tmp_path)
    assert len(files) == 2 * 180 + 1
    for f in files:
        rel = f.relative_to(tmp_path)
        assert (benchmark_dir() / rel).read_bytes() == f.read_bytes(), rel


def _count(graph, pred):
    return sum(1 for n in graph.nodes if pred(n))


@pytest.mark.parametrize("seed", range(0, 20, 3))
def test_cells_follow_the_paper(seed):
    g = load_task(f"sod-easy-{seed:02d}").graph
    assert _count(g, lambda n: n.category == "box") == 1
    assert 7 <= _count(g, lambda n: n.category == "cube") <= 10
    assert _count(g, lambda n: n.category == "mug") == 0
    g = load_task(f"sod-general-{seed:02d}").graph
    assert 9 <= _count(g, lambda n: n.category in ("cube", "mug")) <= 12
    gc = load_task(f"sod-complex-{seed:02d}").graph
    assert len(gc.nodes) - _count(gc, lambda n: n.category in ("cube", "mug", "box", "table")) == 3
    t = load_task(f"sas-simple-{seed:02d}")
    boxes = [n for n in t.graph.nodes if n.category == "box"]
    assert sorted(n.id for n in boxes) == ["red_box", "yellow_box"] and all("closed" in n.states for n in boxes)
    assert 5 <= sum(1 for e in t.graph.edges if e.relation == "inside" and e.target == "yellow_box") <= 8
    g = load_task(f"sas-general-{seed:02d}").graph
    assert {(e.source, e.target) for e in g.edges if e.relation == "ontop" and e.source.endswith("_box")} == {
        ("red_box", "table"), ("yellow_box", "red_box"), ("blue_box", "yellow_box")}
    assert 5 <= sum(1 for e in g.edges if e.target == "table" and not e.source.endswith("_box")) <= 8
    g = load_task(f"sas-complex-{seed:02d}").graph
    assert "open" in g.node("cabinet_1_drawer_top").states
    assert "closed" in g.node("cabinet_1_drawer_middle").states
    assert 5 <= sum(1 for e in g.edges if e.relation == "inside") <= 8
    for level in ("simple", "general", "complex"):
        g = load_task(f"gcg-{level}-{seed:02d}").graph
        assert _count(g, lambda n: n.category == "box") == 3
        assert 6 <= _count(g, lambda n: n.category in ("cube", "mug")) <= 10
        assert {"milk_1", "popcorn_1", "book_1", "cabinet_1"} <= set(g.ids)
        assert len(g.node("cabinet_1").parts) == 3


def test_scenes_carry_poses_and_aabbs():
    g = load_task("sas-general-00").graph
    red, yellow = g.node("red_box"), g.node("yellow_box")
    assert red.aabb is not None and yellow.aabb is not None
    assert yellow.aabb.min[2] == pytest.approx(red.aabb.max[2])  # stacked straight up
    table = g.node("table")
    assert red.aabb.min[2] == pytest.approx(table.aabb.max[2])


def test_every_frozen_task_compiles_and_starts_unsolved():
    for tid in bench.task_ids():
        p = load_task(tid).problem()
        r = Verifier(p).verify([])
        assert r.goal_satisfied is False and r.initial_progress < 1.0, tid


def test_all_180_tasks_are_solved_by_fast_downward_and_verify():
    """The bar: every frozen task is solved by Fast Downward through the project; every plan verifies."""
    from concurrent.futures import ProcessPoolExecutor

    from gsr_sym.bench.baselines import solve_task

    tids = bench.task_ids()
    with ProcessPoolExecutor(max_workers=2) as pool:
        records = list(pool.map(solve_task, tids, ["fast-downward"] * len(tids)))
    bad = [(r["task"], r["status"]) for r in records if not (r["status"] == "solved" and r["verified"])]
    assert not bad


def test_environment_contract():
    from gymnasium.utils.env_checker import check_env

    env = bench.make("sas-simple-00")
    check_env(env, skip_render_check=True)
    obs, info = env.reset(seed=3)
    assert obs["instruction"] == "Transfer all items from the yellow box to the red box."
    assert "yellow_box" in obs["objects"] and info["max_steps"] >= 10
    state = env.state
    obs, reward, term, trunc, info = env.step("pick table")
    assert env.state == state and not info["valid"] and info["report"]["error"] == "affordance"
    assert (reward, term, trunc) == (0.0, False, False) and info["steps"] == 1
    _, _, term, _, info = env.step("END")
    assert term and info["report"]["error"] == "premature_end"


def test_environment_truncates_at_the_budget():
    env = bench.make("sod-easy-00", max_steps=3)
    env.reset(seed=0)
    outs = [env.step("pick table") for _ in range(3)]
    assert [o[3] for o in outs] == [False, False, True]


def test_rewards_add_up_to_progress():
    env = bench.make("sod-easy-00")
    env.reset(seed=0)
    task = env.task
    from gsr_sym.planning import solve

    plan = solve(task.problem()).commands
    total = 0.0
    for cmd in plan:
        _, r, _, _, info = env.step(cmd)
        total += r
    assert total == pytest.approx(1.0) and info["success"]


def test_noise_changes_the_observation_not_the_state():
    env = bench.make("gcg-general-00", noise=0.5)
    o1, i1 = env.reset(seed=1)
    o2, _ = env.reset(seed=1)
    assert o1 == o2  # same seed, same noise
    true_edges = {(e.source, e.relation, e.target) for e in env.problem.to_graph(env.state).edges}
    seen = {(e["source"], e["relation"], e["target"]) for e in i1["graph"]["edges"]}
    assert seen != true_edges
    assert env.problem.to_graph(env.state).edges == env.problem.graph.edges


def test_observe_and_repair():
    g = load_task("sas-general-04").graph
    assert observe(g, 0.0).edges == g.edges
    o = observe(g, 1.0, random.Random(0))
    assert o.dropped + o.flipped == len(g.edges)
    fixed = repair(o, resolve_domain("gsr").taxonomy)
    assert all(n.id in {e.source for e in fixed.edges} for n in fixed.nodes
               if resolve_domain("gsr").taxonomy.get(n.category).movable)


@pytest.mark.parametrize("cell", CELLS)
def test_planner_policy_completes_a_task_of_each_cell(cell):
    from gsr_sym.bench.runner import run_episode

    ep = run_episode(f"{cell}-01", 0, 0.0, "planner:fast-downward")
    assert ep.success and ep.progress == 1.0 and ep.ended


def test_random_policy_is_a_low_reproducible_floor():
    from gsr_sym.bench.runner import run_episode

    a = run_episode("sod-easy-02", 0, 0.0, "random", max_steps=30)
    b = run_episode("sod-easy-02", 0, 0.0, "random", max_steps=30)
    assert a.to_dict() == b.to_dict() and a.progress < 1.0


def test_runner_writes_results_reproducibly_and_resumes(tmp_path):
    from gsr_sym.bench.runner import run_bench

    tasks = ["sod-easy-00", "sas-simple-01", "gcg-simple-02"]
    s1 = run_bench("random", tasks, trials=2, out=tmp_path / "a", workers=2, progress=False, max_steps=15)
    for name in ("episodes.jsonl", "summary.json", "table.md", "tp.png"):
        assert (tmp_path / "a" / name).is_file()
    s2 = run_bench("random", tasks, trials=2, out=tmp_path / "b", workers=1, progress=False, max_steps=15)
    assert s1 == s2
    assert (tmp_path / "a" / "episodes.jsonl").read_bytes() == (tmp_path / "b" / "episodes.jsonl").read_bytes()
    # a finished run leaves no partial file; an interrupted one: only two episodes logged, then resume
    partial = tmp_path / "b" / "episodes.partial.jsonl"
    assert not partial.exists() and not (tmp_path / "a" / "episodes.partial.jsonl").exists()
    final = tmp_path / "b" / "episodes.jsonl"
    partial.write_text("".join(final.read_text().splitlines(keepends=True)[:2]) + '{"task": "cut-off')
    final.unlink()
    s3 = run_bench("random", tasks, trials=2, out=tmp_path / "b", workers=1, progress=False, max_steps=15)
    assert s3 == s1
    assert len((tmp_path / "b" / "episodes.jsonl").read_text().splitlines()) == 6
    table = (tmp_path / "a" / "table.md").read_text()
    assert "| SOD | easy |" in table and "| GCG | simple |" in table


def test_noise_table(tmp_path):
    from gsr_sym.bench.runner import run_bench

    run_bench("random", ["sod-easy-00"], noise=(0.0, 0.1), out=tmp_path, workers=1, progress=False, max_steps=5)
    table = (tmp_path / "table.md").read_text()
    assert "Robustness to perceptual noise" in table and "| Task-SOD | 10% |" in table


def test_cli_plan_output_verifies(tmp_path):
    from gsr_sym.cli import main

    out = tmp_path / "plan.json"
    assert main(["plan", "problems/examples/drawer_blocking.scene.json", "--goal",
                 "(inside milk_1 cabinet_1_drawer_middle)", "-o", str(out)]) == 0
    assert json.loads(out.read_text())["plan"][-1] == "END"
    assert main(["verify", str(out), "-q"]) == 0


def test_cli_bench_rejects_unknown_names(capsys):
    from gsr_sym.cli import main

    assert main(["bench", "--policy", "randon"]) == 2
    assert "did you mean 'random'" in capsys.readouterr().err
    assert main(["bench", "--suite", "sodd"]) == 2
    assert main(["bench", "--noise", "0,2"]) == 2
    assert main(["bench", "--task", "sod-easy"]) == 2


def test_replay_policy_runs_a_fixed_plan(tmp_path):
    from gsr_sym.bench.runner import run_bench
    from gsr_sym.planning import solve

    plan = list(solve(load_task("sas-general-02").problem()).commands)
    path = tmp_path / "plans.json"
    path.write_text(json.dumps({"sas-general-02": plan, "sod-easy-01": ["pick table"]}))
    s = run_bench(f"replay:{path}", ["sas-general-02", "sod-easy-01"], out=tmp_path / "out", workers=1,
                  progress=False)
    assert s["cells"]["sas-general@0"]["tp"] == 1.0 and s["cells"]["sas-general@0"]["mean_steps"] == len(plan) + 1
    assert s["cells"]["sod-easy@0"]["tp"] == 0.0 and s["cells"]["sod-easy@0"]["mean_steps"] == 2


def test_the_180_frozen_tasks_are_180_different_tasks():
    from gsr_sym.tasks.generate import symbolic_key

    keys = {symbolic_key(load_task(t).graph) for t in bench.task_ids()}
    assert len(keys) == 180


def test_repair_keeps_a_container_inside_a_container_on_the_household_domain():
    """A bowl in a drawer is right on the household domain (containers go into containers) and
    must survive the observation repair; on gsr a container inside a container is still turned back."""
    from gsr_sym.env.noise import Observation, repair
    from gsr_sym.resources import resolve_domain
    from gsr_sym.scene_graph import Edge, Node

    nodes = (Node("table", "table"), Node("drawer_1", "drawer"), Node("bowl_1", "bowl"))
    edges = (Edge("drawer_1", "ontop", "table"), Edge("bowl_1", "inside", "drawer_1"))
    g = repair(Observation(nodes, edges, None, 0, 0), resolve_domain("household").taxonomy)
    assert Edge("bowl_1", "inside", "drawer_1") in g.edges
    big = (Node("table", "table"), Node("basket_1", "basket"), Node("bowl_1", "bowl"))
    g = repair(Observation(big, (Edge("basket_1", "inside", "bowl_1"), Edge("bowl_1", "ontop", "table")), None, 0, 0),
               resolve_domain("household").taxonomy)
    assert Edge("basket_1", "inside", "bowl_1") not in g.edges  # a basket does not fit in a bowl



def test_repair_keeps_no_more_inside_a_container_than_its_capacity():
    """A noisy observation with four cups in a bowl (it holds 3) repairs to a graph that compiles."""
    from gsr_sym import compile_graph
    from gsr_sym.env.noise import Observation, repair
    from gsr_sym.resources import resolve_domain
    from gsr_sym.scene_graph import Edge, Node

    nodes = (Node("table", "table"), Node("bowl_1", "bowl"), *(Node(f"cup_{k}", "cup") for k in range(1, 5)))
    edges = (Edge("bowl_1", "ontop", "table"), *(Edge(f"cup_{k}", "inside", "bowl_1") for k in range(1, 5)))
    g = repair(Observation(nodes, edges, None, 0, 0), resolve_domain("household").taxonomy)
    assert [e.source for e in g.edges if e.target == "bowl_1"] == ["cup_1", "cup_2", "cup_3"]
    assert Edge("cup_4", "ontop", "table") in g.edges
    compile_graph(g, "household")
