"""The training pipeline in miniature: data-engine samples -> SFT (TRL SFTTrainer) -> GRPO (TRL
GRPOTrainer on the verifier's rewards) -> the checkpoint as a GSR-Bench policy; the GPU recipe's dry run;
config errors.  A model of a few hundred thousand parameters, a few hundred samples, a few steps."""

from __future__ import annotations

import dataclasses
import json
import os
from pathlib import Path

import pytest

pytest.importorskip("torch")
pytest.importorskip("trl")

from gsr_sym.actions import ParseStatus, parse_reply  # noqa: E402
from gsr_sym.train import TrainError, load_grpo, load_sft  # noqa: E402

os.environ.setdefault("HF_HUB_OFFLINE", "1")
ROOT = Path(__file__).resolve().parent.parent

SFT_TOML = """
out = "{out}"
template = "compact"
[model]
source = "scratch"
[model.scratch]
architecture = "qwen3"
hidden_size = 96
layers = 2
heads = 4
kv_heads = 2
intermediate_size = 256
vocab_size = 600
[data]
folders = ["{data}"]
kinds = ["planning"]
[train]
learning_rate = 3e-3
warmup_ratio = 0.05
max_steps = 30
batch_size = 2
max_length = 1024
logging_steps = 1
save_steps = 15
"""

GRPO_TOML = """
out = "{out}"
init = "{init}"
eval_samples = 4
eval_split = "train"
[data]
folders = ["{data}"]
[rewards]
step = 1.0
grounding = 1.0
termination = 1.0
progress = 0.5
distance = 0.5
[reward_options]
penalty = 0.5
[train]
learning_rate = 1e-4
max_steps = 2
batch_size = 8
num_generations = 4
max_completion_length = 8
logging_steps = 1
save_steps = 100
"""


@pytest.fixture(scope="module")
def data(tmp_path_factory) -> Path:
    from gsr_sym.data import SetPlan, run

    out = tmp_path_factory.mktemp("data") / "set"
    # the CPU recipe's kind of set: planning only, in the compact prompt; 4 scenes, ~200 rows
    run(out, SetPlan(samples=320, seed=0, per_scene=80, kinds=("planning",), variants=2, prompt="compact"),
        workers=1, progress=False)
    return out


@pytest.fixture(scope="module")
def sft(tmp_path_factory, data) -> Path:
    from gsr_sym.train.sft import run_sft

    root = tmp_path_factory.mktemp("sft")
    (root / "c.toml").write_text(SFT_TOML.format(out=root / "run", data=data))
    return run_sft(load_sft(root / "c.toml"))


def _log(folder: Path) -> list[dict]:
    return [json.loads(x) for x in (folder / "log.jsonl").read_text().splitlines()]


def test_sft_loss_falls_and_the_checkpoint_is_a_policy(sft):
    run = sft.parent
    losses = [r["loss"] for r in _log(run) if "loss" in r]
    assert len(losses) == 30
    assert sum(losses[-5:]) / 5 < 0.6 * sum(losses[:5]) / 5
    summary = json.loads((run / "summary.json").read_text())
    assert 1e5 < summary["params"] < 1e6  # a few hundred thousand parameters
    assert json.loads((sft / "gsr_policy.json").read_text())["template"] == "compact"

    from gsr_sym import bench
    from gsr_sym.bench.runner import run_episode

    for task in ("sod-easy-00", "sas-simple-00"):
        ids = set(bench.make(task).reset(seed=0)[0]["objects"])
        ep = run_episode(task, 0, 0.0, f"hf:{sft}?mode=free&max_new_tokens=12", max_steps=3)
        parsed = [parse_reply(r["text"], ids).status for r in ep.reports]
        assert ParseStatus.UNPARSEABLE not in parsed and ParseStatus.UNKNOWN_ACTION not in parsed, \
            [r["text"] for r in ep.reports]
        ranked = run_episode(task, 0, 0.0, f"hf:{sft}?mode=rank", max_steps=3)
        assert all(r["valid"] for r in ranked.reports)


def test_sft_resumes_from_its_last_checkpoint(tmp_path, data):
    from gsr_sym.train.sft import run_sft

    (tmp_path / "c.toml").write_text(SFT_TOML.format(out=tmp_path / "run", data=data).replace(
        "save_steps = 15", "save_steps = 2").replace("hidden_size = 96", "hidden_size = 32"))
    cfg = load_sft(tmp_path / "c.toml")
    run_sft(cfg, max_steps=2)
    run_sft(cfg, max_steps=3)
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    assert summary["resumed_from"].endswith("checkpoint-2") and summary["global_step"] == 3


def test_grpo_logs_every_reward_component_and_reloads(tmp_path, data, sft):
    from gsr_sym.train.grpo import run_grpo

    (tmp_path / "g.toml").write_text(GRPO_TOML.format(out=tmp_path / "grpo", init=sft, data=data))
    final = run_grpo(load_grpo(tmp_path / "g.toml"))
    rows = [r for r in _log(tmp_path / "grpo") if "reward" in r]
    assert len(rows) == 2
    for name in ("step_reward", "grounding_reward", "termination_reward", "progress_reward", "distance_reward"):
        assert f"rewards/{name}/mean" in rows[0]
    assert all(-1.0 <= r["rewards/distance_reward/mean"] <= 1.0 for r in rows)
    ev = json.loads((tmp_path / "grpo" / "eval.json").read_text())
    assert set(ev) == {"before", "after"} and -3 <= ev["after"]["sampled_total"] <= 3
    from gsr_sym.bench.runner import run_episode

    ep = run_episode("sod-easy-00", 0, 0.0, f"hf:{final}?mode=rank", max_steps=2)
    assert ep.steps == 2 and all(r["valid"] for r in ep.reports)


def test_the_experiment_in_miniature_evaluates_and_tables_every_kind_of_row(tmp_path, sft, monkeypatch):
    """make experiment's eval and table stages on a tiny checkpoint, one task per cell."""
    import shutil

    from gsr_sym.train import experiment

    out = tmp_path / "exp"
    for stage in ("sft", "grpo"):
        shutil.copytree(sft, out / stage / "final")
    monkeypatch.setattr(experiment, "TASKS_PER_CELL", 1)
    keep = ["random-rank", "grpo-free", "grpo-grammar", "grpo-rank", "grpo-free@test2"]
    experiment.stage_eval(out, keep)
    experiment.record_stage(out, "eval", 1.0, skipped=False)
    text = experiment.stage_table(out)
    for kind in ("## The model alone", "## The model with the verifier", "## No model", "## Provenance"):
        assert kind in text
    assert "second test set" in text and "GSR-8B (paper), GCG by the table mapping (used)" in text
    res = json.loads((out / "results.json").read_text())["runs"]
    assert set(res) == set(keep)
    assert all(sum(c["tasks"] for c in r["cells"].values()) == 9 for r in res.values())
    assert res["random-rank"]["trials"] == 3 and res["grpo-free"]["trials"] == 1
    gen = json.loads((out / "bench" / "grpo-grammar" / "generation.json").read_text())
    assert gen["mode"] == "grammar" and gen["kind"] == "model" and gen["tasks"] == "frozen"


def test_gpu_recipe_dry_run_on_a_tiny_qwen3(tmp_path, data):
    from gsr_sym.train.sft import run_sft

    cfg = load_sft(ROOT / "configs" / "gpu-sft-qwen3-8b.toml", out=str(tmp_path / "dry"))
    assert (cfg.model.source, cfg.lora.r, cfg.lora.alpha, cfg.train.learning_rate) == ("Qwen/Qwen3-8B", 8, 32, 1e-4)
    assert cfg.train.batch_size * cfg.train.grad_accum * 2 == 128 and cfg.train.epochs == 20
    cfg = dataclasses.replace(cfg, data=dataclasses.replace(cfg.data, folders=(str(data),), max_samples=40),
                              train=dataclasses.replace(cfg.train, bf16=False, use_cpu=True, max_length=1024))
    final = run_sft(cfg, dry_run=True)
    assert (final / "adapter_config.json").is_file()  # LoRA, as on the GPU
    assert json.loads((tmp_path / "dry" / "summary.json").read_text())["global_step"] == 2


def test_config_errors(tmp_path):
    (tmp_path / "c.toml").write_text('out = "x"\n[train]\nlearnig_rate = 1\n')
    with pytest.raises(TrainError, match="unknown key 'learnig_rate' \\(did you mean 'learning_rate'\\?\\)"):
        load_sft(tmp_path / "c.toml")
    (tmp_path / "g.toml").write_text('[rewards]\nstep = 1.0\n[reward_options]\npenalty = 0.5\n')
    from gsr_sym.train.grpo import reward_functions

    cfg = load_grpo(tmp_path / "g.toml")
    with pytest.raises(TrainError, match="'penalty' is used by none"):
        reward_functions(cfg.rewards, cfg.reward_options)
    from gsr_sym.cli.train import main

    assert main(["sft", "--config", str(tmp_path / "missing.toml")]) == 2


def test_ids_pretokenizer_keeps_a_scene_id_whole():
    from gsr_sym.train.tokenizer import train_tokenizer

    texts = ["on table: blue_cube_2\nin blue_box: red_cube_1\npick blue_cube_2"] * 50
    ids = train_tokenizer(texts, vocab_size=400, pretokenizer="ids")
    assert [ids.decode([i]) for i in ids("pick blue_cube_2")["input_ids"]] == ["pick", " blue_cube_2"]
    byte = train_tokenizer(texts, vocab_size=400)
    assert len(byte("pick blue_cube_2")["input_ids"]) > 2  # GPT-2's split: ' blue', '_', 'cube', '_', '2'
    with pytest.raises(ValueError, match="unknown pretokenizer"):
        train_tokenizer(texts, pretokenizer="words")


def test_idtail_pretokenizer_splits_an_id_after_its_first_word():
    from gsr_sym.train.tokenizer import train_tokenizer

    texts = ["on table: blue_cube_2\nin blue_box: red_cube_1\npick blue_cube_2"] * 50
    tok = train_tokenizer(texts, vocab_size=400, pretokenizer="idtail")
    assert [tok.decode([i]) for i in tok("pick blue_cube_2")["input_ids"]] == ["pick", " blue", "_cube_2"]


def test_cell_and_action_weights_repeat_rows_deterministically(data):
    from gsr_sym.train.config import DataSpec
    from gsr_sym.train.data import answer_word, load_rows

    plain = load_rows(DataSpec(folders=(str(data),)))
    spec = DataSpec(folders=(str(data),), cell_weights={"sod-easy": 3.0}, action_weights={"place": 0.5})
    heavy = load_rows(spec)
    assert heavy == load_rows(spec)  # seeded
    count = lambda rows, f: sum(1 for r in rows if f(r))  # noqa: E731
    easy = lambda r: r["cell"] == "sod-easy" and answer_word(r) != "place"  # noqa: E731
    other_place = lambda r: r["cell"] != "sod-easy" and answer_word(r) == "place"  # noqa: E731
    assert count(heavy, easy) == 3 * count(plain, easy) > 0
    assert 0 < count(heavy, other_place) < count(plain, other_place)


def test_depth_balance_evens_the_distances_of_a_scene(data):
    from collections import Counter

    from gsr_sym.train.config import DataSpec
    from gsr_sym.train.data import depth_key, depth_weights, load_rows

    plain = load_rows(DataSpec(folders=(str(data),)))
    w = depth_weights(plain, 1.0)
    assert abs(sum(w) / len(w) - 1) < 1e-9
    count = Counter(depth_key(r) for r in plain)
    crowded = max(count, key=count.get)
    sparse = min(count, key=count.get)
    assert count[crowded] >= 3 * count[sparse]  # the set has crowded and sparse distances
    by_key: dict = {}
    for r, x in zip(plain, w):
        by_key[depth_key(r)] = by_key.get(depth_key(r), 0.0) + x
    # at 1 every (scene, distance) carries the same total weight
    assert max(by_key.values()) - min(by_key.values()) < 1e-9
    spec = DataSpec(folders=(str(data),), depth_balance=1.0)
    heavy = load_rows(spec)
    assert heavy == load_rows(spec)  # seeded
    taken = Counter(depth_key(r) for r in heavy)
    assert taken[sparse] / count[sparse] > 2 * taken[crowded] / count[crowded]
    assert load_rows(DataSpec(folders=(str(data),), depth_balance=0.0)) == plain


@pytest.mark.parametrize("field, value", [("depth_balance", 1.5), ("depth_balance", "1"), ("depth_balance", -0.1),
                                          ("cell_weights", {"sod-easy": -1.0}), ("action_weights", {"place": "x"}),
                                          ("action_weights", {"END": float("nan")})])
def test_bad_weights_are_refused_with_the_field(data, field, value):
    from gsr_sym.train.config import DataSpec
    from gsr_sym.train.data import load_rows
    from gsr_sym.train.errors import TrainError

    with pytest.raises(TrainError) as err:
        load_rows(DataSpec(folders=(str(data),), **{field: value}))
    assert f"data.{field}" in str(err.value)
