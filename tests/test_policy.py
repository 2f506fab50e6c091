"""Language-model policies: prompts, specs, the hf backend's rank scoring (KV cache reuse), grammar,
feedback and the embedded SmolLM2, all on real transformers models (tiny ones built from a config)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("transformers")

from gsr_sym import bench  # noqa: E402
from gsr_sym.actions import ParseStatus, parse_reply  # noqa: E402
from gsr_sym.policy import LMError, load_template, make_lm_policy, parse_spec  # noqa: E402
from gsr_sym.policy.actionspace import action_space, grammar  # noqa: E402
from gsr_sym.train.config import ScratchModel  # noqa: E402

os.environ.setdefault("HF_HUB_OFFLINE", "1")
TINY = ScratchModel(hidden_size=64, layers=2, heads=4, kv_heads=2, intermediate_size=128, vocab_size=400)


def _texts() -> list[str]:
    out = []
    for t in ("sod-easy-00", "sas-simple-00", "gcg-simple-00"):
        env = bench.make(t)
        obs, _ = env.reset(seed=0)
        msgs = load_template("engine").messages(scene=obs["scene"], instruction=obs["instruction"])
        out += [m["content"] for m in msgs] + [f"pick {i}" for i in obs["objects"]] + ["END"]
    return out * 3


@pytest.fixture(scope="module")
def tiny(tmp_path_factory) -> Path:
    from gsr_sym.train.model import save_scratch

    return save_scratch(tmp_path_factory.mktemp("tiny") / "model", _texts(), TINY, seed=0)


# -- prompts --------------------------------------------------------------------------------------

def test_engine_template_is_the_data_engine_prompt(tmp_path):
    from gsr_sym.data import SetPlan, run

    run(tmp_path / "d", SetPlan(samples=120, seed=0, per_scene=120), workers=1, progress=False)
    rows = [json.loads(x) for x in (tmp_path / "d" / "shards" / "part-00000.jsonl").read_text().splitlines()]
    row = next(r for r in rows if r["kind"] == "planning")
    user = row["messages"][1]["content"]
    scene = user.removeprefix("Scene graph:\n").split("\nTask: ")[0]
    msgs = load_template("engine").messages(scene=scene, instruction=row["instruction"])
    assert msgs == row["messages"][:2]


def test_gsr_template_shows_history_vocabulary_and_one_action():
    t = load_template("gsr")
    m = t.messages(scene="objects: a (cube)", instruction="Do it.", history=["pick a"],
                   feedback=[("place on b", "b is not in the scene")])
    user = m[1]["content"]
    assert "Actions so far: pick a" in user and "exactly one action" in user and "place inside X" in user
    assert user.endswith('Your action "place on b" was rejected: b is not in the scene\nChoose a different action.')
    assert "Actions so far: none" in t.messages(scene="s", instruction="i")[1]["content"]


def test_template_file_errors(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('system = "s"\nuser = "{scene} {colour}"\nfeedback = "f"\n')
    with pytest.raises(LMError, match=r"unknown placeholder \{colour\}"):
        load_template(str(bad))
    with pytest.raises(LMError, match="did you mean 'engine'"):
        load_template("engin")


def test_prompt_cli(capsys):
    from gsr_sym.cli.prompt import main

    assert main(["sas-complex-00", "--candidates"]) == 0
    out = capsys.readouterr().out
    assert "Task: Transfer all objects from the box into the middle drawer." in out
    assert "close cabinet_1_drawer_top" in out.split("[candidates]")[1]
    assert main(["sod-easy-20"]) == 2
    assert "did you mean" in capsys.readouterr().err


# -- specs ----------------------------------------------------------------------------------------

def test_spec_parsing_and_errors():
    s = parse_spec("openai:http://127.0.0.1:8000/v1#m?mode=feedback&k=2")
    assert (s.backend, s.target, s.options) == ("openai", "http://127.0.0.1:8000/v1#m", (("mode", "feedback"), ("k", "2")))
    with pytest.raises(LMError, match="did you mean 'smollm2'"):
        parse_spec("smolm2")
    with pytest.raises(LMError, match="unknown option 'mdoe' \\(did you mean 'mode'\\?\\)"):
        parse_spec("smollm2?mdoe=rank")
    with pytest.raises(LMError, match="model name after '#'"):
        parse_spec("openai:http://127.0.0.1:8000/v1")
    with pytest.raises(LMError, match="unknown mode 'rnak'"):
        make_lm_policy("hf:/nonexistent?mode=rnak")
    with pytest.raises(LMError, match="no such model folder"):
        make_lm_policy("hf:/nonexistent")


def test_make_policy_knows_lm_specs(tiny):
    from gsr_sym.policy.registry import PolicyError, make_policy

    pol = make_policy(f"hf:{tiny}?mode=rank")
    assert pol.settings()["mode"] == "rank" and pol.settings()["template"] == "engine"
    with pytest.raises(PolicyError, match="hf:<dir>, smollm2"):
        make_policy("gpt4")


# -- the hf backend ----------------------------------------------------------------------------------

def test_rank_scores_with_the_kv_cache_equal_a_full_forward(tiny):
    from gsr_sym.policy.hf import load

    m = load(tiny)
    msgs = load_template("engine").messages(scene="objects: red_cube_1 (cube, red)", instruction="Pick it.")
    cands = ["pick red_cube_1", "END", "place inside red_box", "open cabinet_1_drawer_top"]
    fast = m.score(msgs, cands)
    prompt = m.prompt_ids(msgs)
    for c, got in zip(cands, fast):
        ids = m.tokenizer(c + m.end_text, add_special_tokens=False)["input_ids"]
        with torch.inference_mode():
            logp = torch.log_softmax(m.model(torch.tensor([prompt + ids])).logits[0].float(), -1)
        want = sum(float(logp[len(prompt) - 1 + j, t]) for j, t in enumerate(ids))
        assert got == pytest.approx(want, abs=1e-3)
    assert m.score(msgs, cands, mean=True)[1] == pytest.approx(fast[1] / len(m.tokenizer("END" + m.end_text)["input_ids"]))


def test_grammar_decoding_emits_one_command_over_the_scene_ids(tiny):
    from gsr_sym.bench.runner import run_episode

    ep = run_episode("sod-easy-00", 0, 0.0, f"hf:{tiny}?mode=grammar", max_steps=3)
    ids = set(bench.make("sod-easy-00").reset(seed=0)[0]["objects"])
    for r in ep.reports:
        p = parse_reply(r["text"], ids)
        assert p.status is ParseStatus.OK, r["text"]
    g = grammar(["a_1", "b"])
    assert '"a_1" | "b"' in g and '"END"' in g


def test_grammar_decoding_in_the_grounded_reply_form(tiny):
    """Under the grounded template the grammar keeps the reply's form (a quoted line, then the
    command): it constrains the command's syntax and ids, not what the quote says."""
    import xgrammar as xgr
    from gsr_sym.bench.runner import run_episode
    from gsr_sym.prompt import load_template

    t = load_template("grounded")
    g = grammar(["a_1", "b"], t.answer, t.answer_end)
    assert xgr.Grammar.from_ebnf(g) is not None and '"Action: END"' in g and '"\\nAction: "' in g
    ep = run_episode("sod-easy-00", 0, 0.0, f"hf:{tiny}?mode=grammar&template=grounded&max_new_tokens=160", max_steps=2)
    ids = set(bench.make("sod-easy-00").reset(seed=0)[0]["objects"])
    for r in ep.reports:
        head, sep, action = r["text"].rpartition("\nAction: ")
        assert (sep and head and "\n" not in head) or r["text"] == "Action: END", r["text"]
        assert parse_reply(r["text"], ids).status is ParseStatus.OK, r["text"]
    with pytest.raises(ValueError, match="line"):
        grammar(["a"], "Action: {action} because {line}")


def test_rank_decoding_takes_only_executable_actions(tiny):
    from gsr_sym.bench.runner import run_episode

    ep = run_episode("sas-complex-00", 0, 0.0, f"hf:{tiny}?mode=rank", max_steps=4)
    assert all(r["valid"] for r in ep.reports)
    env = bench.make("sas-complex-00")
    obs, info = env.reset(seed=0)
    ex = action_space(env.task, info).executable()
    assert "open cabinet_1_drawer_middle" not in ex and "close cabinet_1_drawer_top" in ex
    assert "END" not in ex  # the verifier rejects a premature END


def test_feedback_puts_the_verifiers_explanation_into_the_prompt(tiny):
    pol = make_lm_policy(f"hf:{tiny}?mode=feedback&k=2&max_new_tokens=6")
    env = bench.make("sas-complex-00")
    obs, info = env.reset(seed=0)
    pol.reset(env.task, obs, info)
    seen = []
    original = pol.model.generate

    def spy(messages, **kw):
        seen.append(messages[1]["content"])
        return original(messages, **kw)

    pol.model.generate = spy
    try:
        reply = pol.act(obs, info)
    finally:
        pol.model.generate = original
    verdict = action_space(env.task, info).check(reply)
    assert len(seen) == (1 if verdict.valid else 3)
    if len(seen) > 1:  # an untrained model's first reply is rejected: its explanation is in the retry
        assert "was rejected:" in seen[1] and "was rejected:" not in seen[0]


def test_sampling_is_deterministic_under_a_seed(tiny):
    from gsr_sym.bench.runner import run_episode

    spec = f"hf:{tiny}?mode=free&temperature=1.0&max_new_tokens=8"
    a = run_episode("sod-easy-01", 0, 0.0, spec, max_steps=2)
    b = run_episode("sod-easy-01", 0, 0.0, spec, max_steps=2)
    assert [r["text"] for r in a.reports] == [r["text"] for r in b.reports]


# -- the embedded default -----------------------------------------------------------------------------

def test_smollm2_embedded_default_runs_offline():
    pytest.importorskip("gguf")
    from gsr_sym.policy.smollm2 import gguf_path, plain_checkpoint

    assert gguf_path().suffix == ".gguf"
    folder = plain_checkpoint()  # converted once, then cached
    assert "quantization_config" not in json.loads((folder / "config.json").read_text())
    from gsr_sym.bench.runner import run_episode

    ep = run_episode("sod-easy-00", 0, 0.0, "smollm2?mode=rank&score=mean", max_steps=1)
    assert ep.steps == 1 and ep.reports[0]["valid"]


def test_import_gsr_sym_policy_does_not_import_torch():
    code = "import sys, gsr_sym.policy, gsr_sym.train, gsr_sym.policy.registry; print('torch' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


def test_compact_template_renders_the_observed_graph_as_the_data_engine_does(tmp_path):
    from gsr_sym.data import SetPlan, run
    from gsr_sym.prompt import compact_scene

    t = load_template("compact")
    assert t.scene == "compact"
    env = bench.make("sas-simple-00")
    obs, info = env.reset(seed=0)
    text = t.scene_text(obs, info)
    assert "closed, on table: red_box" in text.splitlines() and "white, in yellow_box: yogurt_1" in text and text.endswith("robot: empty")
    env.step("open yellow_box")
    obs, _, _, _, info = env.step("pick yogurt_1")
    text = t.scene_text(obs, info)
    assert "white, held: yogurt_1" in text.splitlines() and text.endswith("robot: holding yogurt_1")
    with pytest.raises(LMError, match="needs the observed scene graph"):
        t.scene_text(obs, None)
    # the data engine's compact planning samples are this template's messages of their own scene
    run(tmp_path / "d", SetPlan(samples=60, seed=0, per_scene=60, kinds=("planning",), variants=3, prompt="compact"),
        workers=1, progress=False)
    rows = [json.loads(x) for x in (tmp_path / "d" / "shards" / "part-00000.jsonl").read_text().splitlines()]
    row = next(r for r in rows if json.loads(r["params"])["shuffle"] == 0)
    msgs = t.messages(scene=compact_scene(json.loads(row["scene"])), instruction=row["instruction"])
    assert msgs == row["messages"][:2]


def test_grounded_template_replies_with_the_objects_line_then_the_action(tmp_path):
    """The grounded template's reply quotes the compact line of the object the action names, then
    'Action: <command>'; the data engine's planning rows are written that way, the verifier reads
    the command after 'Action:', and rank decoding scores each executable action in that form."""
    from gsr_sym.data import SetPlan, run
    from gsr_sym.prompt import compact_lines, compact_scene

    t = load_template("grounded")
    assert t.scene == "compact" and t.answer != "{action}"
    env = bench.make("sod-easy-00")
    obs, info = env.reset(seed=0)
    lines = {k: v for k, v in compact_lines(info["graph"]) if k is not None}
    reply = t.answer_text("pick blue_cube_1", lines)
    assert reply == "on table: blue_cube_1\nAction: pick blue_cube_1"
    assert t.answer_text("END", lines) == "Action: END"
    assert t.answer_text("place inside blue_box", lines).startswith("open, on table: blue_box\n")
    p = parse_reply(reply, set(lines))
    assert p.status is ParseStatus.OK and p.command.args == ("blue_cube_1",)
    from gsr_sym.train.data import answer_word

    assert answer_word({"messages": [{"content": reply}]}) == "pick"  # SFT's action weights read the action
    run(tmp_path / "d", SetPlan(samples=80, seed=0, per_scene=80, kinds=("planning",), variants=2, prompt="grounded",
                                cells=("sod-easy",)), workers=1, progress=False)
    rows = [json.loads(x) for x in (tmp_path / "d" / "shards" / "part-00000.jsonl").read_text().splitlines()]
    assert rows and all(r["messages"][2]["content"].split("\nAction: ")[-1] in (r["actions"] or ["END"])[:1]
                        or r["messages"][2]["content"] == "Action: END" for r in rows)
    row = next(r for r in rows if json.loads(r["params"])["shuffle"] == 0 and r["actions"])
    scene = json.loads(row["scene"])
    got = t.answer_text(row["actions"][0], {k: v for k, v in compact_lines(scene) if k is not None})
    assert got == row["messages"][2]["content"]
    assert t.messages(scene=compact_scene(scene), instruction=row["instruction"]) == row["messages"][:2]


def test_fused_template_writes_each_relation_and_target_as_one_word(tmp_path):
    """The fused scene form: ``in_blue_box blue_cube_1``; with idtail the token two before the id's
    rest names the object's place.  Its rows, rank answers and quote reward use that form."""
    from gsr_sym.data import SetPlan, run
    from gsr_sym.rewards import quote_reward
    from gsr_sym.train.tokenizer import train_tokenizer

    t = load_template("fused")
    env = bench.make("sod-easy-00")
    obs, info = env.reset(seed=0)
    obs, _, _, _, info = env.step("pick blue_cube_1")
    obs, _, _, _, info = env.step("place inside blue_box")
    text = t.scene_text(obs, info)
    assert "in_blue_box blue_cube_1" in text.splitlines() and "open on_table blue_box" in text.splitlines()
    assert ":" not in text.replace("robot:", "")
    lines = {k: v for k, v in t.lines(info["graph"]) if k is not None}
    assert t.answer_text("pick blue_cube_2", lines) == "on_table blue_cube_2\nAction: pick blue_cube_2"
    tok = train_tokenizer([text] * 20, vocab_size=300, pretokenizer="idtail")
    pieces = tok.tokenize("\nin_blue_box blue_cube_1\non_table blue_cube_2")
    i, j = pieces.index("_cube_1"), pieces.index("_cube_2")
    assert pieces[i - 2] != pieces[j - 2] and pieces[i - 1] == pieces[j - 1]  # the place differs two back
    scene = info["graph"]
    assert quote_reward(None, ["on_table blue_cube_2\nAction: pick blue_cube_2",
                               "on_table blue_cube_1\nAction: pick blue_cube_1",
                               "on table: blue_cube_2\nAction: pick blue_cube_2"], scene=[scene] * 3) == [1.0, 0.0, 1.0]
    run(tmp_path / "d", SetPlan(samples=80, seed=0, per_scene=80, kinds=("planning",), variants=1, prompt="fused",
                                cells=("sod-easy",)), workers=1, progress=False)
    from gsr_sym.data.check import check_folder

    assert check_folder(tmp_path / "d").ok


def test_rank_decoding_scores_the_templates_reply_form(tiny, monkeypatch):
    pol = make_lm_policy(f"hf:{tiny}?mode=rank")
    pol_t = load_template("grounded")
    pol.template = pol_t
    env = bench.make("sod-easy-00")
    obs, info = env.reset(seed=0)
    pol.reset(env.task, obs, info)
    seen = []
    original = pol.model.score

    def spy(messages, conts, **kw):
        seen.extend(conts)
        return original(messages, conts, **kw)

    pol.model.score = spy
    reply = pol.act(obs, info)
    assert seen and all("\nAction: " in c for c in seen) and "on table: blue_cube_1\nAction: pick blue_cube_1" in seen
    assert not reply.startswith("on table")  # the command is sent, not the quote
