"""Property tests for hostile input on every surface but ``verify`` (issue 23), in the style of
test_hostile_properties.py: whatever the input, a result or the surface's own
:class:`~gsr_sym.errors.GsrError` -- never another exception, never exit 3, never a changed meaning.

One property per surface: ``plan --timeout`` numbers, output paths, the bounded line reader,
``compile --goal-file``, chat-completions answers, policy specs, train configs, ``datagen --check``
rows and the environment after the episode's end."""

from __future__ import annotations

import argparse
import copy
import dataclasses
import json
import math
import os
import tempfile
import tomllib

import pytest
from hypothesis import given
from hypothesis import strategies as st

from gsr_sym.errors import GsrError, LMError

from test_hostile_properties import PROFILE, SCENE, junk_text, json_values, mutated

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


# -- plan --timeout ---------------------------------------------------------------------------------

@PROFILE
@given(text=st.one_of(st.floats().map(repr), st.integers(-10**30, 10**30).map(str), junk_text,
                      st.sampled_from(["nan", "inf", "-inf", "1e309", "1e-400", "0x10", "1_0", "٣", " 5 ", "5s"])))
def test_a_timeout_is_a_finite_positive_number_of_seconds_or_refused(text):
    from gsr_sym.cli import _seconds

    try:
        value = _seconds(text)
    except argparse.ArgumentTypeError as exc:
        assert str(exc).isprintable()
        return
    assert isinstance(value, float) and math.isfinite(value) and 0 < value <= 604_800


# -- output paths -----------------------------------------------------------------------------------

@PROFILE
@given(parts=st.lists(st.sampled_from(["afile", "adir", "new", "..", ".", "", "x\x00y", "fifo", "\udc80"]),
                      min_size=1, max_size=4), folder=st.booleans())
def test_an_output_path_is_accepted_only_where_it_can_be_written(parts, folder):
    from gsr_sym._io import check_output

    with tempfile.TemporaryDirectory() as tmp:
        open(os.path.join(tmp, "afile"), "w").close()
        os.mkdir(os.path.join(tmp, "adir"))
        os.mkfifo(os.path.join(tmp, "fifo"))
        path = os.path.join(tmp, *parts)
        try:
            p = check_output(path, folder=folder, what="--out")
        except GsrError as exc:
            assert "--out" in str(exc)
            return
        # accepted: it is what was asked for, or can be made, under a folder
        real = os.path.realpath(p)
        if os.path.exists(real):
            assert os.path.isdir(real) if folder else os.path.isfile(real)
        probe = os.path.dirname(os.path.abspath(p)) if not (folder and os.path.exists(real)) else real
        while not os.path.exists(probe):
            probe = os.path.dirname(probe)
        assert os.path.isdir(probe)


# -- the bounded line reader ------------------------------------------------------------------------

@PROFILE
@given(data=st.binary(max_size=300).map(lambda b: b.replace(b"\r", b"")), cap=st.integers(1, 40))
def test_the_line_reader_gives_the_lines_or_refuses_one_longer_than_the_cap(data, cap):
    from gsr_sym._io import iter_lines

    too_long = any(len(segment) > cap for segment in data.split(b"\n"))
    with tempfile.NamedTemporaryFile() as fh:
        fh.write(data)
        fh.flush()
        try:
            got = [line for _, line in iter_lines(fh.name, cap=cap)]
        except GsrError as exc:
            assert too_long and "longer than the limit" in str(exc)
            return
    assert not too_long
    assert b"".join(got) == data and got == data.splitlines(keepends=True)


# -- compile --goal-file ------------------------------------------------------------------------------

goal_bytes = st.one_of(
    st.binary(max_size=80),
    st.lists(st.sampled_from(["(", ")", "and", "or", "not", "forall", "?x", "-", "cube", "inside", "red_cube_1",
                              "red_box", "holding", "table", "\x00", "\x1b[2J", "é", "\n"]), max_size=30)
    .map(lambda xs: " ".join(xs).encode("utf-8")))


@PROFILE
@given(goal=goal_bytes)
def test_any_goal_file_compiles_or_gives_one_error_line(capsys, goal):
    from gsr_sym.cli import main

    with tempfile.TemporaryDirectory() as tmp:
        scene, gf = os.path.join(tmp, "scene.json"), os.path.join(tmp, "goal.pddl")
        with open(scene, "w") as fh:
            json.dump(SCENE, fh)
        with open(gf, "wb") as fh:
            fh.write(goal)
        rc = main(["compile", scene, "--goal-file", gf])
    out, err = capsys.readouterr()
    assert rc in (0, 2), err
    if rc == 2:
        lines = err.strip("\n").split("\n")
        assert len(lines) == 1 and lines[0].startswith("error: ") and lines[0].isprintable() and out == ""
        assert "_obj" not in lines[0]
    else:
        assert "(:goal" in out and err == ""


# -- chat-completions answers ----------------------------------------------------------------------------

ANSWER = {"id": "x", "choices": [{"index": 0, "message": {"role": "assistant", "content": "pick red_cube_1"}}]}


@PROFILE
@given(data=st.data())
def test_any_chat_answer_is_a_reply_or_an_lm_error(data):
    from gsr_sym.policy.openai_backend import _content

    kind = data.draw(st.sampled_from(["mutated", "bytes", "cut"]))
    if kind == "mutated":
        raw = json.dumps(data.draw(mutated(ANSWER))).encode()
    elif kind == "bytes":
        raw = data.draw(st.binary(max_size=200))
    else:
        text = json.dumps(ANSWER).encode()
        raw = text[:data.draw(st.integers(0, len(text)))]
    try:
        reply = _content(raw, "http://127.0.0.1/v1/chat/completions")
    except LMError as exc:
        assert "127.0.0.1" in str(exc)
        return
    assert isinstance(reply, str)


# -- policy specs -----------------------------------------------------------------------------------------

option_names = st.sampled_from(["mode", "k", "temperature", "max_new_tokens", "history", "score", "template",
                                "timeout", "max_bytes", "retries", "seed", "nosuch", ""])
option_values = st.one_of(junk_text, st.sampled_from(["nan", "inf", "-1", "0", "1", "2.5", "1e999", "free", "rank",
                                                      "feedback", "grammar", "mean", "gsr", "engine", "10", "1e9"]))


@PROFILE
@given(opts=st.lists(st.tuples(option_names, option_values), max_size=5))
def test_any_spec_gives_a_policy_with_checked_numbers_or_an_lm_error(opts):
    from gsr_sym.policy import make_lm_policy

    spec = "openai:http://127.0.0.1:9/v1#m" + ("?" + "&".join(f"{k}={v}" for k, v in opts) if opts else "")
    try:
        pol = make_lm_policy(spec)
    except LMError:
        return
    d, m = pol.decoding, pol.model
    assert math.isfinite(d.temperature) and 0 <= d.temperature and d.max_new_tokens >= 1 and d.k >= 0
    assert math.isfinite(m.timeout) and m.timeout > 0 and m.max_bytes >= 1 and 0 <= m.retries <= 10
    assert d.mode in ("free", "feedback")  # rank and grammar need a local model


# -- train configs -----------------------------------------------------------------------------------------

def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v) if isinstance(v, float) else str(v)  # nan, inf and -inf are TOML
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{json.dumps(str(k))} = {_toml_value(x)}" for k, x in v.items()) + "}"
    return '""' if v is None else json.dumps(str(v))


def _toml(table: dict) -> str:
    flat = [f"{json.dumps(str(k))} = {_toml_value(v)}" for k, v in table.items() if not isinstance(v, dict)]
    subs = [f"[{json.dumps(str(k))}]\n" + _toml(v) for k, v in table.items() if isinstance(v, dict)]
    return "\n".join(flat) + "\n" + "\n".join(subs)


with open(os.path.join(ROOT, "configs", "cpu-sft.toml"), "rb") as _fh:
    SFT = tomllib.load(_fh)
config_values = st.one_of(json_values, st.sampled_from([math.nan, math.inf, -math.inf, -5, 0, 10**16, 1e300, "",
                                                        [1, "a"], {"a": "b"}]))


@st.composite
def mutated_config(draw):
    data = json.loads(json.dumps(SFT))
    for _ in range(draw(st.integers(1, 3))):
        table = draw(st.sampled_from([t for t in (data, *[v for v in data.values() if isinstance(v, dict)])]))
        key = draw(st.sampled_from(sorted(table) + ["nosuch"]))
        table[key] = copy.deepcopy(draw(config_values))  # a shared {'a': 'b'} must not end up inside itself
    return data


def _floats(cfg):
    for f in dataclasses.fields(cfg):
        v = getattr(cfg, f.name)
        if dataclasses.is_dataclass(v):
            yield from _floats(v)
        elif isinstance(v, float):
            yield v
        elif isinstance(v, dict):
            yield from (x for x in v.values() if isinstance(x, float))


@PROFILE
@given(doc=mutated_config())
def test_a_mutated_train_config_loads_with_finite_numbers_or_raises_a_train_error(doc):
    from gsr_sym.train.config import load_sft
    from gsr_sym.train.errors import TrainError

    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "c.toml")
        with open(path, "w", encoding="utf-8", errors="surrogatepass") as fh:
            fh.write(_toml(doc))
        try:
            cfg = load_sft(path)
        except TrainError as exc:
            assert "c.toml" in str(exc)
            return
    assert all(math.isfinite(x) for x in _floats(cfg))
    assert cfg.train.max_steps == -1 or cfg.train.max_steps >= 1
    assert isinstance(cfg.out, str) and cfg.train.batch_size >= 1


# -- datagen --check rows -------------------------------------------------------------------------------------

def _sample_row() -> dict:
    from gsr_sym.data.samples import compute

    scene = json.dumps(SCENE)
    params = json.dumps({"naming": 0, "seed": 1, "template": 0})
    user, assistant = compute("grounding", scene, None, None, [], json.loads(params))
    return {"id": "r1", "kind": "grounding", "scene_id": "s1", "task": "t", "cell": "sod-easy", "split": "train",
            "scene": scene, "goal": None, "instruction": None, "actions": [], "params": params,
            "messages": [{"role": "system", "content": "s"}, {"role": "user", "content": user},
                         {"role": "assistant", "content": assistant}]}


ROW = _sample_row()


def test_the_sample_row_reverifies():
    from gsr_sym.data.check import _check_file

    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "part-00000.jsonl")
        with open(path, "w") as fh:
            fh.write(json.dumps(ROW) + "\n")
        n, kinds, fails, _ = _check_file(path)
    assert (n, fails, dict(kinds)) == (1, [], {"grounding": 1})


@PROFILE
@given(rows=st.lists(mutated(ROW), min_size=1, max_size=3))
def test_mutated_sample_rows_fail_the_check_or_pass_it_never_crash_it(rows):
    from gsr_sym.data.check import _check_file
    from gsr_sym.data.shards import DataError

    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "part-00000.jsonl")
        with open(path, "w", encoding="utf-8", errors="surrogatepass") as fh:
            fh.write("".join(json.dumps(r) + "\n" for r in rows))
        try:
            n, _, fails, _ = _check_file(path)
        except DataError as exc:
            assert "part-00000.jsonl:" in str(exc)
            return
    assert n == len(rows) and len(fails) <= n
    failed = {int(f.split(":", 2)[1].split(" ")[0]) for f in fails}
    assert not any(r == ROW and i in failed for i, r in enumerate(rows, 1))  # an intact row passes
    assert all(f.isprintable() for f in fails)


# -- the environment after the end -------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def env():
    from gsr_sym.bench import make

    return make("sod-easy-00", max_steps=6)


@PROFILE
@given(actions=st.lists(st.sampled_from(["END", "pick red_cube_1", "pick table", "place on table", "open x", "",
                                         "place inside yellow_box", "junk"]), max_size=12))
def test_no_step_after_the_end_changes_the_state(env, actions):
    from gsr_sym.env.gym_env import EpisodeOver

    env.reset(seed=0)
    ended_at = None
    for a in actions:
        if ended_at is not None:
            with pytest.raises(EpisodeOver):
                env.step(a)
            assert env.state == ended_at
            continue
        _, _, terminated, truncated, info = env.step(a)
        if terminated or truncated:
            ended_at = env.state
    assert ended_at is None or env.state == ended_at


# -- bench: reading back a results file -------------------------------------------------------------

EPISODE = {"task": "sod-easy-00", "cell": "sod-easy", "trial": 0, "noise": 0.0, "policy": "random", "progress": 0.5,
           "success": False, "steps": 3, "ended": True, "replans": None, "reports": []}


@PROFILE
@given(lines=st.lists(st.one_of(st.just(json.dumps(EPISODE)), mutated(EPISODE).map(json.dumps),
                                st.binary(max_size=40).map(lambda b: b.decode("latin-1")),
                                st.just('{"task": "cut-off')), max_size=6))
def test_a_results_file_reads_back_its_whole_episodes_and_skips_the_rest(lines):
    from gsr_sym.bench.runner import Episode, _read_episodes

    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "episodes.partial.jsonl")
        with open(path, "w", encoding="latin-1") as fh:
            fh.write("\n".join(ln.replace("\n", " ") for ln in lines))
        from pathlib import Path

        eps = _read_episodes(Path(path))
    assert all(isinstance(e, Episode) for e in eps)
    assert sum(1 for ln in lines if ln == json.dumps(EPISODE)) <= len(eps) <= len(lines)


# -- the PDDL text: an instruction or a name cannot write PDDL ----------------------------------------

@PROFILE
@given(instruction=junk_text, name=junk_text)
def test_any_instruction_and_name_leave_one_define_with_the_goal_as_given(instruction, name):
    import re

    from gsr_sym.compile import compile_graph
    from gsr_sym.scene_graph import from_dict

    text = compile_graph(from_dict(SCENE), "gsr", goal="(holding red_cube_1)", instruction=instruction or None,
                         name=name).to_pddl()
    head, sep, body = text.partition("(define (problem ")
    assert sep and all(line.startswith(";; ") and line.isprintable() for line in head.splitlines())
    problem_name, _, rest = body.partition(")\n")
    assert re.fullmatch(r"[A-Za-z][A-Za-z0-9_\-]*", problem_name)
    assert rest.count("(:init") == 1 and rest.count("(:goal") == 1 and rest.endswith("(:goal (holding red_cube_1)))\n")


# -- the memory cap's settings ---------------------------------------------------------------------------

@PROFILE
@given(text=st.one_of(st.integers(-10**6, 10**8).map(str), junk_text, st.floats().map(repr)))
def test_a_memory_cap_is_a_whole_number_of_megabytes_in_range_or_refused(text):
    from gsr_sym.cli._args import megabytes
    from gsr_sym.planning import MEMORY_RANGE_MB

    lo, hi = MEMORY_RANGE_MB
    try:
        value = megabytes(text)
    except argparse.ArgumentTypeError as exc:
        assert "megabytes" in str(exc)
        return
    assert text.strip().isascii() and lo <= value <= hi and value == int(text)
