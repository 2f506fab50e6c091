"""The experiment's honest-table machinery: the dev and second test sets, the distance reward, the
table's three kinds of rows, both GCG mappings and the provenance (no model is trained here)."""

import json
from collections import Counter
from pathlib import Path

import pytest

from gsr_sym.train import experiment, splits


# -- the evaluation sets --------------------------------------------------------------------------

@pytest.fixture(scope="module")
def training():
    return splits.training_scenes()


def test_the_generated_sets_are_disjoint_by_content_from_the_frozen_and_training_scenes(training):
    frozen = splits.load_split("frozen")
    dev, test2 = splits.load_split("dev"), splits.load_split("test2")
    assert len(frozen) == 180 and len(dev) == len(test2) == 180
    hashes = {"training": {s.hash for s in training}, "frozen": {r["hash"] for r in frozen},
              "dev": {r["hash"] for r in dev}, "test2": {r["hash"] for r in test2}}
    assert len(hashes["dev"]) == len(hashes["test2"]) == 180
    names = list(hashes)
    for i, a in enumerate(names):
        for b in names[i + 1:]:
            assert not hashes[a] & hashes[b], (a, b)
    # every seed of a generated set lies outside the frozen seeds (0..19) and the training seeds (>= 1000)
    assert all(100 <= int(r["id"].rsplit("-", 1)[1]) < 1000 for r in dev + test2)
    assert Counter(r["id"].rsplit("-", 1)[0] for r in dev) == Counter({c: 20 for c in experiment.PAPER_GSR8B})


def test_the_set_files_are_what_the_generator_gives(training):
    from gsr_sym.tasks import load_task

    taken = {s.hash for s in training} | {r["hash"] for r in splits.load_split("frozen")}
    dev = splits.load_split("dev")
    chosen = splits.choose("dev", taken, cells=["sod-easy"], per_cell=3)
    assert [t for t, _ in chosen] == [r["id"] for r in dev[:3]]
    assert [s.hash for _, s in chosen] == [r["hash"] for r in dev[:3]]
    row = dev[0]
    assert splits.scene_of(load_task(row["id"])).hash == row["hash"]
    assert splits.nearest(chosen[0][1], training) == row["nearest_training"]


def test_generated_tasks_get_the_frozen_budget_rule():
    from gsr_sym.env import make
    from gsr_sym.tasks import optimal_lengths

    row = splits.load_split("test2")[0]
    assert optimal_lengths()[row["id"]] == row["optimal_length"]
    assert make(row["id"]).max_steps == 2 * row["optimal_length"] + 10


def test_scene_distance_counts_objects_whose_line_differs():
    from gsr_sym.tasks import load_task

    a = splits.scene_of(load_task("sod-easy-00"))
    assert a.distance(a) == 0
    moved = Counter(a.lines)
    line = next(iter(moved))
    moved[line] -= 1
    moved["in blue_box: " + line.rsplit(": ", 1)[1]] += 1
    b = splits.Scene(a.cell, "x", +moved)
    assert a.distance(b) == b.distance(a) == 1
    fewer = Counter(a.lines)
    fewer[line] -= 1
    assert a.distance(splits.Scene(a.cell, "y", +fewer)) == 1


# -- the distance reward ------------------------------------------------------------------------

def test_distance_reward_tells_a_useful_pick_from_a_useless_valid_one():
    from gsr_sym.data.trajectories import ids_goal
    from gsr_sym.rewards import distance_reward, step_reward
    from gsr_sym.tasks import load_task

    task = load_task(splits.load_split("dev")[0]["id"])  # sod-easy: cubes of the box's colour into it
    problem = task.problem()
    box = task.roles["box"] if "box" in task.roles else next(n.id for n in task.graph.nodes if n.category == "box")
    colour = next(n for n in task.graph.nodes if n.id == box).attributes["color"]
    cubes = [n for n in task.graph.nodes if n.category == "cube"]
    useful = next(n.id for n in cubes if n.attributes.get("color") == colour)
    useless = next(n.id for n in cubes if n.attributes.get("color") != colour)
    scene, goal = json.dumps(task.graph.to_dict()), ids_goal(problem)
    replies = [f"pick {useful}", f"pick {useless}", f"place inside {box}", "END", "pick nothing_1"]
    got = distance_reward(None, replies, scene=[scene] * 5, goal=[goal] * 5, penalty=0.5)
    assert got == [1.0, -1.0, -0.5, -0.5, -0.5]
    # the paper's R_S cannot tell the first two apart
    rs = step_reward(None, replies[:2], scene=[scene] * 2, goal=[goal] * 2)
    assert rs[0] == rs[1]


def test_grpo_knows_the_distance_reward():
    from gsr_sym.train.grpo import reward_functions

    funcs, weights = reward_functions({"step": 1.0, "distance": 2.0}, {"penalty": 0.5, "timeout": 5.0})
    assert [f.__name__ for f in funcs] == ["step_reward", "distance_reward"] and weights == [1.0, 2.0]


# -- the table ------------------------------------------------------------------------------------

def _bench(folder: Path, rows: list[tuple[str, str, int, float]]) -> None:
    folder.mkdir(parents=True)
    eps = [{"task": t, "cell": c, "trial": k, "progress": tp, "success": tp == 1.0,
            "reports": [{"valid": True}, {"valid": tp > 0}]} for t, c, k, tp in rows]
    (folder / "episodes.jsonl").write_text("".join(json.dumps(e) + "\n" for e in eps))


def test_the_table_has_three_kinds_of_rows_both_gcg_mappings_and_provenance(tmp_path):
    out = tmp_path / "exp"
    _bench(out / "bench" / "random-rank", [("gcg-simple-00", "gcg-simple", k, tp) for k, tp in enumerate([0.0, 0.5, 1.0])])
    _bench(out / "bench" / "grpo-free", [("gcg-simple-00", "gcg-simple", 0, 0.5), ("sod-easy-00", "sod-easy", 0, 1.0)])
    _bench(out / "bench" / "grpo-rank", [("gcg-simple-00", "gcg-simple", 0, 1.0)])
    _bench(out / "bench" / "grpo-free@test2", [("gcg-simple-200", "gcg-simple", 0, 0.25)])
    (out / "sft" / "final").mkdir(parents=True)
    (out / "sft" / "final" / "model.bin").write_bytes(b"weights")
    experiment.record_stage(out, "sft", 12.0, skipped=False)
    experiment.record_stage(out, "sft", 3.0, skipped=True)
    text = experiment.stage_table(out)
    sections = [line for line in text.splitlines() if line.startswith("## ")]
    assert [s.split(":")[0] for s in sections] == ["## The model alone (writes its own action; stands beside GSR-8B)",
                                                  "## The model alone (writes its own action; stands beside GSR-8B)",
                                                  "## The model with the verifier (rank", "## No model (random over the full command space; random and 1-/2-step verifier-progress lookahead over the rank candidates; Fast Downward's plan)",
                                                  "## Provenance"]
    assert "| random-rank | 3 | 1 | – | – | – | – | – | – | 0.50 ± 0.57 | – | – |" in text
    assert "GCG by the table mapping (used) | | | 1.000 | 0.980 | 0.969 | 0.975 | 0.980 | 0.940 | 0.367 | 0.917 | 0.250 |" in text
    assert "GCG by the text mapping | | | 1.000 | 0.980 | 0.969 | 0.975 | 0.980 | 0.940 | 0.917 | 0.367 | 0.250 |" in text
    assert "| gcg-simple | +0.133 (-0.417) |" in text  # 0.5 - 0.367, and 0.5 - 0.917 by the other mapping
    assert "the second test set" in text and "| grpo-free | 1 | 1 |" in text
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["stages"]["sft"]["seconds"] == 15.0 and [r["skipped"] for r in prov["stages"]["sft"]["runs"]] == [False, True]
    import hashlib

    want = hashlib.sha256(b"model.bin\0weights").hexdigest()
    assert prov["checkpoints"]["sft"] == want and f"checkpoint sft: sha256 {want}" in text
    assert "stage sft: 15 s (found done in a later invocation)" in text


def test_every_row_runs_on_a_whole_set_with_the_bench_budget():
    rows = experiment.runs(Path("x"))
    assert {r.tasks for r in rows} == {"frozen", "dev", "test2"}
    assert {r.kind for r in rows} == set(experiment.KINDS)
    sampled = [r for r in rows if r.policy.startswith(("random", "lookahead"))]
    assert sampled and all(r.trials >= 3 for r in sampled)
    assert not any("max_steps" in r.policy for r in rows)
    assert experiment.TASKS_PER_CELL is None and len(experiment._tasks("frozen")) == 180


def test_decision_level_evaluation_scores_the_planners_states():
    from gsr_sym.train.decisions import decisions, table

    ids = ["sod-easy-100"]
    best = decisions("lookahead:2", ids)
    assert best and best[-1].best == "END" and all(d.valid and d.useful for d in best)
    rand = decisions("random-rank", ids)
    assert [d.step for d in rand] == [d.step for d in best] and all(d.valid for d in rand)
    assert not all(d.useful for d in rand)  # a random executable pick is often useless
    assert table(best).splitlines()[2].startswith(f"| sod-easy | {len(best)} | 1.00 | 1.00 |")
