"""The Manip-Cognition data engine: labels re-verify, determinism, resume, shards, no eval leak."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from gsr_sym.tasks.generate import CELLS
from gsr_sym.cli import main
from gsr_sym.data import KINDS, SetPlan, check_folder, recheck, run
from gsr_sym.data.augment import rename_graph, rename_map, rename_text, strip, word_map
from gsr_sym.data.shards import meta_path, shard_path
from gsr_sym.data.trajectories import FIRST_SEED, content_hash, eval_hashes, scene_task
from gsr_sym.compile import compile_graph

PLAN = SetPlan(samples=700, seed=0, per_scene=350, scenes_per_shard=1)


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("data") / "set"
    manifest = run(out, PLAN, workers=1)
    assert manifest is not None
    return out


def _rows(out: Path) -> list[dict]:
    return [json.loads(ln) for p in sorted((out / "shards").glob("*.jsonl")) for ln in p.read_text().splitlines()]


def test_every_sample_reverifies_and_every_kind_is_there(dataset):
    rep = check_folder(dataset)
    assert rep.ok, rep.failures
    assert rep.samples == 700
    assert set(rep.kinds) == set(KINDS)
    manifest = json.loads((dataset / "manifest.json").read_text())
    assert manifest["samples"] == 700 and manifest["shards"] == 2
    assert sum(manifest["kinds"].values()) == 700
    assert set(manifest["cells"]) == {CELLS[0], CELLS[1]}


def test_rows_are_chat_samples_with_reward_columns(dataset):
    for r in _rows(dataset):
        assert [m["role"] for m in r["messages"]] == ["system", "user", "assistant"]
        assert r["split"] in ("train", "validation", "test")
        json.loads(r["scene"])
        if r["kind"] == "planning":
            assert r["goal"].startswith("(")
    from gsr_sym.rewards import step_reward

    plan = [r for r in _rows(dataset) if r["kind"] == "planning"][:20]
    scores = step_reward(None, [r["messages"][-1]["content"] for r in plan], scene=[r["scene"] for r in plan],
                         goal=[r["goal"] for r in plan])
    assert len(scores) == len(plan)


def test_a_tampered_label_fails_the_check(dataset, tmp_path):
    rows = _rows(dataset)
    row = next(r for r in rows if r["kind"] == "world_model")
    assert recheck(row) is None
    bad = {**row, "messages": [*row["messages"][:2], {"role": "assistant", "content": "no change"}]}
    assert recheck(bad) is not None
    pre = next(r for r in rows if r["kind"] == "precondition")
    assert "[unmet (" in pre["messages"][-1]["content"]
    assert recheck({**pre, "actions": ["pick nothing_here"]}) is not None


def test_same_seed_gives_byte_identical_shards_and_resume_keeps_done_shards(dataset, tmp_path):
    other = tmp_path / "again"
    other.mkdir()
    shutil.copytree(dataset / ".plans", other / ".plans")  # the plan cache: FD is not rerun
    run(other, PLAN, shard=(1, 2))  # only shard 1 of 2
    assert not shard_path(other, 0).exists() and shard_path(other, 1).exists()
    assert not (other / "manifest.json").exists()
    before = shard_path(other, 1).stat().st_mtime_ns
    run(other, PLAN)  # resumes: makes shard 0, leaves shard 1 alone
    assert shard_path(other, 1).stat().st_mtime_ns == before
    for i in range(PLAN.shards):
        assert shard_path(other, i).read_bytes() == shard_path(dataset, i).read_bytes()
    # an interrupted shard (data without its meta file) is made again, identically
    meta_path(other, 0).unlink()
    run(other, PLAN)
    assert shard_path(other, 0).read_bytes() == shard_path(dataset, 0).read_bytes()
    assert json.loads((other / "manifest.json").read_text())["content_hash"] == \
        json.loads((dataset / "manifest.json").read_text())["content_hash"]


def test_no_training_scene_is_an_evaluation_scene():
    evals = eval_hashes()
    assert 170 <= len(evals) <= 180  # two frozen tasks share their symbolic content with another one
    for i in range(90):
        task = scene_task(0, i)
        assert task.seed >= FIRST_SEED
        assert content_hash(task.graph) not in evals


def test_a_scene_equal_to_an_evaluation_scene_is_skipped(monkeypatch):
    from gsr_sym.data import trajectories as tr

    first = scene_task(0, 0)
    monkeypatch.setattr(tr, "eval_hashes", lambda: frozenset({content_hash(first.graph)}))
    again = tr.scene_task(0, 0)
    assert again.seed != first.seed and content_hash(again.graph) != content_hash(first.graph)


def test_renamed_scene_compiles_and_instruction_follows():
    import random

    task = scene_task(0, 7)  # gcg-general: cubes, mugs, boxes
    graph = strip(task.graph)
    mapping = rename_map(graph, random.Random(0))
    renamed = rename_graph(graph, mapping)
    compile_graph(renamed)
    assert set(mapping.values()) != set(mapping)
    assert any("cup" in x or "block" in x or "brick" in x for x in mapping.values())
    text = rename_text(task.instruction, word_map(mapping))
    assert "cube" not in text and "mug" not in text


def test_cli_datagen_and_check(dataset, tmp_path, capsys):
    assert main(["datagen", "--check", str(dataset)]) == 0
    assert "OK" in capsys.readouterr().out
    bad = tmp_path / "bad"
    shutil.copytree(dataset, bad)
    p = shard_path(bad, 0)
    lines = p.read_text().splitlines()
    row = json.loads(lines[0])
    row["actions"] = ["pick table"]
    p.write_text("\n".join([json.dumps(row), *lines[1:]]) + "\n")
    assert main(["datagen", "--check", str(bad)]) == 1
    assert main(["datagen", "--out", str(tmp_path / "x"), "--shard", "3/2"]) == 2


def test_cli_datagen_options_make_the_python_plans_set(tmp_path, capsys):
    from gsr_sym.data import SetPlan, run

    plan = SetPlan(samples=120, seed=3, per_scene=60, kinds=("planning",), variants=1, prompt="grounded",
                   cells=("sod-easy", "sas-general"), orders="shuffled", reorders=4)
    want = run(tmp_path / "py", plan, workers=1, progress=False)
    assert main(["datagen", "--samples", "120", "--seed", "3", "--per-scene", "60", "--kinds", "planning",
                 "--variants", "1", "--prompt", "grounded", "--cells", "sod-easy, sas-general", "--orders", "shuffled",
                 "--reorders", "4", "--out", str(tmp_path / "cli"), "--quiet"]) == 0
    assert want["content_hash"][:16] in capsys.readouterr().out
    assert (tmp_path / "cli" / "config.json").read_bytes() == (tmp_path / "py" / "config.json").read_bytes()
    # a bad option is refused before anything is written
    for bad in (["--prompt", "nonsense"], ["--cells", "sod-easyy"], ["--kinds", "planing"], ["--reorders", "99"]):
        assert main(["datagen", "--samples", "10", "--out", str(tmp_path / "bad"), "--quiet", *bad]) == 2
        assert not (tmp_path / "bad").exists()
    assert "unknown template 'nonsense'" in capsys.readouterr().err


def test_datasets_reads_the_shards(dataset):
    datasets = pytest.importorskip("datasets")
    ds = datasets.load_dataset("json", data_files=sorted(str(p) for p in (dataset / "shards").glob("*.jsonl")))
    assert ds["train"].num_rows == 700


def test_planning_only_compact_set_reverifies_and_default_configs_keep_their_form(dataset, tmp_path):
    plan = SetPlan(samples=3 * 60, seed=0, per_scene=60, kinds=("planning",), variants=1, prompt="compact")
    out = tmp_path / "plan"
    manifest = run(out, plan, workers=1)
    assert manifest is not None and set(manifest["kinds"]) == {"planning"}
    rows = _rows(out)
    rep = check_folder(out)
    assert rep.ok and rep.samples == len(rows), rep.failures
    # one augmented copy of every decision point: each (state, next action) appears once
    assert len({(r["scene_id"], r["scene"], r["messages"][2]["content"]) for r in rows}) == len(rows)
    assert len({r["scene"] for r in rows}) > 0.8 * len(rows)
    # later steps, not only first steps: states after a place are there
    assert any("robot: empty" in r["messages"][1]["content"] and ", in " in r["messages"][1]["content"] for r in rows)
    user = rows[0]["messages"][1]["content"]
    assert "\ntask: " in user and user.splitlines()[-2].startswith("robot: ")
    cfg = json.loads((out / "config.json").read_text())
    assert (cfg["kinds"], cfg["variants"], cfg["prompt"]) == (["planning"], 1, "compact")
    run(out, plan, workers=1)  # resume: the same set is recognised
    # a default plan's config.json has none of the new keys (existing sets stay byte-identical)
    assert not {"kinds", "variants", "prompt", "cells"} & set(json.loads((dataset / "config.json").read_text()))
    with pytest.raises(Exception, match="unknown sample kind"):
        SetPlan(samples=10, kinds=("plannnig",))


def test_a_set_of_some_cells_has_their_scenes_only_in_turn():
    cells = ("sod-easy", "sas-simple")
    tasks = [scene_task(1, i, cells) for i in range(4)]
    assert [t.cell for t in tasks] == ["sod-easy", "sas-simple", "sod-easy", "sas-simple"]
    assert len({content_hash(t.graph) for t in tasks}) == 4
    assert content_hash(scene_task(0, 0).graph) == content_hash(scene_task(0, 0, ()).graph)  # the default: all nine cells, as before
    plan = SetPlan(samples=10, kinds=("planning",), cells=list(cells))
    assert plan.cells == cells and plan.to_dict()["cells"] == list(cells)
    with pytest.raises(Exception, match="unknown cell"):
        SetPlan(samples=10, cells=("sod-eazy",))


def test_shuffled_orders_are_accepted_deterministic_and_leave_the_planners_habit():
    """orders="shuffled" puts each run of a plan's pick/place pairs in random orders: every order
    is accepted by the verifier, the same seed gives the same orders, and the first object picked
    is not always the plan's (the lowest number first, which a model learns instead of the scene)."""
    import random

    from gsr_sym.data.trajectories import PlanCache, _blocks, accepted, reorderings
    from gsr_sym.verify import Verifier

    firsts_plan, firsts_shuffled = set(), set()
    for index in range(6):
        task = scene_task(0, index, ("sod-easy",))
        problem = compile_graph(strip(task.graph), goal=task.goal, name=task.id)
        v = Verifier(problem)
        plan = PlanCache().plan(problem)
        assert plan is not None
        a = reorderings(v, plan, random.Random(index), limit=8, orders="shuffled")
        b = reorderings(v, plan, random.Random(index), limit=8, orders="shuffled")
        assert a == b and all(accepted(v, o) for o in a) and plan not in a
        assert all(sorted(_blocks(o)) == sorted(_blocks(plan)) for o in a)
        firsts_plan.add(plan[0].split("_")[-1])
        firsts_shuffled |= {o[0].split("_")[-1] for o in a}
    assert len(firsts_shuffled) > len(firsts_plan)


def test_bad_orders_and_reorders_are_refused_by_name():
    from gsr_sym.data.shards import DataError

    with pytest.raises(DataError, match="orders"):
        SetPlan(samples=10, orders="sorted")
    with pytest.raises(DataError, match="reorders"):  # noqa: PT012
        SetPlan(samples=10, reorders=1000)
    assert "orders" not in SetPlan(samples=10).to_dict() and SetPlan(samples=10, orders="shuffled").to_dict()["orders"] == "shuffled"
