"""Hostile input on every surface but ``verify`` (issue 23): plan, compile, check, bench, the
``openai:``/``hf:`` backends, train configs and shards, ``datagen --check``, the environment.

Each test feeds one class of hostile input seen in the issue and asserts the one escaped ``error:``
line (exit 2), or the refusal, naming the file and the field or line.  Servers bind 127.0.0.1 and
stop by themselves; no test times anything: a ``deadline`` only turns a hang into a failure, and
the deadline tests use generous bounds.
"""

from __future__ import annotations

import json
import math
import os
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from gsr_sym.cli import main
from gsr_sym.errors import GsrError, LMError

from test_hardening import SCENE, deadline, one_error


def run(capsys, *argv) -> tuple[int, str, str]:
    """``main(argv)`` as the shell sees it: a bad command line (argparse) is exit 2 too."""
    with deadline(120):
        try:
            rc = main([str(a) for a in argv])
        except SystemExit as exc:
            rc = exc.code
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.fixture
def scene(tmp_path) -> Path:
    p = tmp_path / "scene.json"
    p.write_text(json.dumps(SCENE), encoding="utf-8")
    return p


FLOOR_SCENE = {"nodes": [{"id": "floor", "category": "floor"}, {"id": "table", "category": "table"},
                         {"id": "cube_1", "category": "cube"}, {"id": "bowl", "category": "bowl"}],
               "edges": [["cube_1", "ontop", "table"], ["table", "ontop", "floor"], ["bowl", "ontop", "floor"]]}


# -- plan and compile: numbers, output paths, --goal-file, the whole-call deadline --------------

@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "-1", "0", "1e300", "soon", "", "1e-400"])
def test_plan_refuses_a_timeout_that_is_not_a_finite_positive_number(capsys, scene, value):
    rc, out, err = run(capsys, "plan", scene, "--goal", "(holding red_cube_1)", "--timeout", value)
    one_error(rc, err, "--timeout")
    assert out == ""


@pytest.mark.parametrize("command", ["plan", "compile"])
def test_an_output_path_onto_a_folder_or_under_a_file_is_refused_before_work(capsys, tmp_path, scene, command):
    afile = tmp_path / "afile"
    afile.write_text("keep")
    for out, needle in ((tmp_path, "is a folder"), (afile / "x.json", "under a file")):
        rc, _, err = run(capsys, command, scene, "--goal", "(holding red_cube_1)", "-o", out)
        one_error(rc, err, "--out", needle)
    assert afile.read_text() == "keep"


def test_goal_file_for_plan_and_compile(capsys, tmp_path, scene):
    goal = tmp_path / "goal.pddl"
    goal.write_text("(inside red_cube_1 red_box)\n", encoding="utf-8")
    rc, out, _ = run(capsys, "compile", scene, "--goal-file", goal)
    assert rc == 0 and "(:goal (inside red_cube_1 red_box))" in out
    rc, out, _ = run(capsys, "plan", scene, "--goal-file", goal, "--commands", "--planner", "pyperplan")
    assert rc == 0 and out.splitlines() == ["pick red_cube_1", "place inside red_box", "END"]
    one_error(*run(capsys, "plan", scene, "--goal-file", goal, "--goal", "(holding red_cube_1)")[::2], "not both")
    one_error(*run(capsys, "plan", scene)[::2], "--goal-file")
    os.mkfifo(tmp_path / "pipe.pddl")
    one_error(*run(capsys, "compile", scene, "--goal-file", tmp_path / "pipe.pddl")[::2], "pipe.pddl", "FIFO")
    (tmp_path / "latin1.pddl").write_bytes(b"(holding red_cube_\xe9)")
    one_error(*run(capsys, "plan", scene, "--goal-file", tmp_path / "latin1.pddl")[::2], "latin1.pddl", "not UTF-8")


def test_run_within_stops_the_child_and_everything_it_started():
    from gsr_sym.planning import _run_group, run_within

    marker = f"gsr-sym-test-{os.getpid()}-{time.time_ns()}"

    def work():  # a planner that never ends: a process of its own, as Fast Downward's search is
        _run_group([sys.executable, "-c", "import time; time.sleep(300)", marker], os.getcwd(), None)

    t0 = time.monotonic()
    with deadline(60):
        assert run_within(work, 1.0) is None
    assert time.monotonic() - t0 < 30
    time.sleep(0.5)
    left = subprocess.run(["pgrep", "-f", marker], capture_output=True, text=True).stdout.split()
    assert left == [], "the planner's process outlived the deadline"
    assert run_within(lambda: 41 + 1, 30) == 42
    with pytest.raises(GsrError, match="bad goal"):
        run_within(lambda: (_ for _ in ()).throw(GsrError("bad goal", where="g")), 30)


def test_plan_timeout_bounds_the_whole_call_on_a_large_goal(tmp_path):
    """A 150-cube tower on a 172-object scene: unified-planning's reading and grounding alone take
    longer than the timeout; the call still returns (exit 1, "timeout") well within a generous bound."""
    n = 150
    nodes = ([{"id": "floor", "category": "floor"}, {"id": "table", "category": "table"}]
             + [{"id": f"c{i}", "category": "cube"} for i in range(n)]
             + [{"id": f"b{i}", "category": "box", "states": ["open"]} for i in range(20)])
    edges = ([["table", "ontop", "floor"]] + [[f"c{i}", "ontop", "table"] for i in range(n)]
             + [[f"b{i}", "ontop", "floor"] for i in range(20)])
    (tmp_path / "big.json").write_text(json.dumps({"nodes": nodes, "edges": edges}))
    (tmp_path / "tower.pddl").write_text("(and " + " ".join(f"(ontop c{i} c{i + 1})" for i in range(n - 1)) + ")")
    t0 = time.monotonic()
    r = subprocess.run([sys.executable, "-m", "gsr_sym", "plan", str(tmp_path / "big.json"), "--goal-file",
                        str(tmp_path / "tower.pddl"), "--timeout", "2"], capture_output=True, text=True, timeout=120)
    assert time.monotonic() - t0 < 60
    assert r.returncode == 1 and r.stderr.count("\n") == 1 and "timeout" in r.stderr, r.stderr


# -- messages in the user's words ----------------------------------------------------------------

def test_messages_name_ids_not_pddl_names_and_use_an_before_a_vowel(capsys, tmp_path):
    p = tmp_path / "floor.json"
    p.write_text(json.dumps(FLOOR_SCENE))
    line = one_error(*run(capsys, "compile", p, "--goal", "(holding table)")[::2], "'table' is a table")
    assert "table_obj" not in line and "needs a movable" in line
    line = one_error(*run(capsys, "compile", p, "--goal", "(turned-on bowl)")[::2], "needs an appliance")
    line = one_error(*run(capsys, "plan", p, "--goal", "(not (ontop cube_1 floor))", "--planner", "pyperplan")[::2],
                     "(ontop cube_1 floor)")
    assert "floor_obj" not in line


def test_check_flags_a_movable_object_on_nothing(capsys, tmp_path):
    scene = json.loads(json.dumps(FLOOR_SCENE))
    scene["nodes"].append({"id": "cube_2", "category": "cube"})
    scene["edges"].append(["cube_2", "beside", "cube_1"])
    p = tmp_path / "floating.json"
    p.write_text(json.dumps(scene))
    rc, out, _ = run(capsys, "check", p)
    assert rc == 1 and "movable objects standing on nothing" in out and "cube_2" in out and "not clean" in out
    p.write_text(json.dumps(FLOOR_SCENE))
    rc, out, _ = run(capsys, "check", p)
    assert rc == 0 and out.rstrip().endswith("clean")


def test_a_bad_command_line_is_one_error_line(capsys):
    rc, out, err = run(capsys, "plan", "--timeout")
    one_error(rc, err, "gsr-sym plan")
    rc, out, err = run(capsys, "no-such-command")
    one_error(rc, err, "invalid choice")


# -- the openai: backend against hostile servers --------------------------------------------------

class _Server:
    """A chat-completions server on 127.0.0.1 whose answer is chosen by the first path segment; it
    serves until closed (daemon threads; each connection ends by itself within 60 s)."""

    def __init__(self) -> None:
        self.sock = socket.socket()
        self.sock.bind(("127.0.0.1", 0))
        self.sock.listen(32)
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.hits: dict[str, int] = {}
        self.stop = threading.Event()
        threading.Thread(target=self._loop, daemon=True).start()

    def url(self, mode: str) -> str:
        return f"http://127.0.0.1:{self.port}/{mode}"

    def _loop(self) -> None:
        while not self.stop.is_set():
            try:
                conn, _ = self.sock.accept()
            except OSError:
                continue
            threading.Thread(target=self._serve, args=(conn,), daemon=True).start()

    def _serve(self, conn: socket.socket) -> None:
        try:
            conn.settimeout(10)
            data = b""
            while b"\r\n\r\n" not in data:
                b = conn.recv(65536)
                if not b:
                    return
                data += b
            head, _, body = data.partition(b"\r\n\r\n")
            length = next((int(v) for k, _, v in (ln.partition(b":") for ln in head.split(b"\r\n")[1:])
                           if k.strip().lower() == b"content-length"), 0)
            while len(body) < length:
                body += conn.recv(65536)
            mode = head.split(b" ")[1].decode().strip("/").split("/")[0]
            n = self.hits[mode] = self.hits.get(mode, 0) + 1
            if mode == "trickle":  # a header line a second, for up to 60 s
                conn.sendall(b"HTTP/1.1 200 OK\r\n")
                for _ in range(60):
                    if self.stop.is_set():
                        return
                    conn.sendall(b"X-Pad: y\r\n")
                    time.sleep(1)
                return
            if mode == "short":
                conn.sendall(b"HTTP/1.1 200 OK\r\nContent-Length: 1000\r\n\r\n{\"choices\"")
                return
            status, payload, extra = _ANSWERS[mode](n) if callable(_ANSWERS[mode]) else _ANSWERS[mode]
            head = (f"HTTP/1.1 {status} X\r\nContent-Length: {len(payload)}\r\nConnection: close\r\n"
                    + "".join(f"{k}: {v}\r\n" for k, v in extra.items()))
            conn.sendall(head.encode() + b"\r\n" + payload)
        except OSError:
            pass
        finally:
            conn.close()

    def close(self) -> None:
        self.stop.set()
        self.sock.close()


def _ok(text: str = "pick red_cube_1") -> bytes:
    return json.dumps({"choices": [{"message": {"role": "assistant", "content": text}}]}).encode()


_ANSWERS = {
    "ok": (200, _ok(), {}),
    "garbage": (200, b"<html>not json", {}),
    "latin1": (200, b'{"choices": [{"message": {"content": "\xe9"}}]}', {}),
    "nonstring": (200, b'{"choices": [{"message": {"content": {"a": 1}}}]}', {}),
    "nochoices": (200, b'{"choices": []}', {}),
    "nan": (200, b'{"choices": NaN}', {}),
    "big": (200, _ok("x" * 3000), {}),
    "e404": (404, b"not here", {}),
    "e500": (500, b"boom", {}),
    "flaky": lambda n: (503, b"busy", {"Retry-After": "0"}) if n <= 2 else (200, _ok("END"), {}),
    "e429": (429, b"slow down", {"Retry-After": "0"}),
}


@pytest.fixture(scope="module")
def server():
    s = _Server()
    yield s
    s.close()


def _model(server, mode: str, **kw):
    from gsr_sym.policy.openai_backend import OpenAIModel

    return OpenAIModel(server.url(mode), "m", **kw)


MESSAGES = [{"role": "user", "content": "hi"}]


@pytest.mark.parametrize("mode, needle", [
    ("garbage", "invalid JSON"), ("latin1", "not UTF-8"), ("nonstring", "content is dict, not a string"),
    ("nochoices", "not a chat-completions answer"), ("nan", "NaN"), ("short", "cut short"),
    ("e404", "answered 404"), ("e500", "answered 500 1 time(s)")])
def test_a_hostile_answer_is_an_lm_error_naming_the_url(server, mode, needle):
    with deadline(60), pytest.raises(LMError) as info:
        _model(server, mode, retries=0).generate(MESSAGES)
    assert needle in str(info.value) and f"127.0.0.1:{server.port}/{mode}" in str(info.value)


def test_the_answer_size_cap_and_the_retries(server):
    with pytest.raises(LMError, match="the limit is 1000"):
        _model(server, "big", max_bytes=1000).generate(MESSAGES)
    assert _model(server, "big").generate(MESSAGES) == "x" * 3000
    assert _model(server, "flaky", retries=2).generate(MESSAGES) == "END" and server.hits["flaky"] == 3
    with pytest.raises(LMError, match="answered 429 3 time"):
        _model(server, "e429", retries=2).generate(MESSAGES)


def test_a_trickling_server_is_given_up_at_the_total_deadline(server):
    t0 = time.monotonic()
    with deadline(60), pytest.raises(LMError, match="within the deadline of 2 s"):
        _model(server, "trickle", timeout=2, retries=0).generate(MESSAGES)
    assert time.monotonic() - t0 < 30  # generous: the per-read timeout alone would never end it


@pytest.mark.parametrize("options, needle", [
    ("timeout=nan", "finite"), ("timeout=0", "above 0"), ("timeout=1e9", "at most 86400"), ("max_bytes=-1", "max_bytes"),
    ("max_bytes=1.5", "whole number"), ("retries=99", "retries"), ("temperature=nan", "finite"),
    ("temperature=inf", "finite"), ("temperature=-1", "temperature"), ("k=1e3", "whole number"),
    ("mode=free&mode=rank", "given twice"), ("max_new_tokens=0", "max_new_tokens")])
def test_spec_numbers_are_checked(options, needle):
    from gsr_sym.policy import make_lm_policy

    with pytest.raises(LMError) as info:
        make_lm_policy(f"openai:http://127.0.0.1:9/v1#m?{options}")
    assert needle in str(info.value)


def test_backend_options_belong_to_the_openai_backend(tmp_path):
    from gsr_sym.policy import make_lm_policy

    with pytest.raises(LMError, match="for the openai backend"):
        make_lm_policy(f"hf:{tmp_path}?timeout=5")
    pol = make_lm_policy("openai:http://127.0.0.1:9/v1#m?timeout=7.5&max_bytes=5000&retries=0")
    assert (pol.model.timeout, pol.model.max_bytes, pol.model.retries) == (7.5, 5000, 0)


def test_a_hostile_policy_file_beside_an_hf_model_is_an_lm_error(tmp_path):
    from gsr_sym.policy.hf import load

    meta = tmp_path / "gsr_policy.json"
    for text, needle in (("{not json", "invalid JSON"), ('{"template": 5}', "template must be"),
                         ("[1, 2]", "expected a JSON object"), ('{"a": 1, "a": 2}', "duplicate key")):
        meta.write_text(text)
        with pytest.raises(LMError) as info:
            load(tmp_path)
        assert needle in str(info.value) and "gsr_policy.json" in str(info.value)
    meta.unlink()
    os.mkfifo(meta)
    with deadline(30), pytest.raises(LMError, match="FIFO"):
        load(tmp_path)


# -- train -----------------------------------------------------------------------------------------

@pytest.mark.parametrize("text, needle", [
    (b'out = "\xe9"\n', "not UTF-8"), (b"out = 5\n", "out: expected a string"),
    (b'[train]\nlearning_rate = "fast"\n', "train.learning_rate: expected a finite number"),
    (b"[train]\nlearning_rate = nan\n", "finite"), (b"[train]\nbatch_size = 0\n", "train.batch_size: must be from 1"),
    (b"[train]\nmax_steps = -5\n", "train.max_steps"), (b"[train]\npacking = 1\n", "true or false"),
    (b"[data]\nfolders = \"one\"\n", "a list of strings"), (b"[[[[", "not TOML"), (b"[lora]\ndropout = 2.0\n", "dropout"),
    (b"[data]\ncell_weights = {sod-easy = \"x\"}\n", "finite numbers"), (b"nope = 1\n", "unknown key 'nope'")])
def test_a_train_config_is_checked_before_work(capsys, tmp_path, text, needle):
    cfg = tmp_path / "c.toml"
    cfg.write_bytes(text)
    one_error(*run(capsys, "train", "sft", "--config", cfg)[::2], "c.toml", needle)


def test_train_refuses_a_fifo_config_a_file_as_the_run_folder_and_a_negative_max_steps(capsys, tmp_path):
    os.mkfifo(tmp_path / "pipe.toml")
    one_error(*run(capsys, "train", "sft", "--config", tmp_path / "pipe.toml")[::2], "FIFO")
    cfg = tmp_path / "c.toml"
    cfg.write_text(f'out = "{tmp_path / "afile"}"\n')
    (tmp_path / "afile").write_text("keep")
    one_error(*run(capsys, "train", "sft", "--config", cfg)[::2], "afile", "is a file, not a folder")
    one_error(*run(capsys, "train", "grpo", "--config", cfg, "--out", tmp_path / "afile" / "run")[::2], "under a file")
    one_error(*run(capsys, "train", "sft", "--config", cfg, "--max-steps", "-5")[::2], "--max-steps")


def test_a_truncated_or_malformed_training_shard_names_the_line(tmp_path):
    from gsr_sym.train.config import DataSpec
    from gsr_sym.train.data import load_rows
    from gsr_sym.train.errors import TrainError

    shards = tmp_path / "d" / "shards"
    shards.mkdir(parents=True)
    row = {"id": "a", "kind": "planning", "split": "train",
           "messages": [{"role": "user", "content": "u"}, {"role": "assistant", "content": "END"}]}
    good = json.dumps(row) + "\n"
    for tail, needle in (('{"id": "b", "kind"', ":2: invalid JSON"), ('["x"]', ":2: a sample is a JSON object"),
                         (json.dumps({**row, "messages": ["x", "y"]}), ":2: messages"),
                         (json.dumps({**row, "id": 7}), ":2: id")):
        (shards / "part-00000.jsonl").write_text(good + tail)
        with pytest.raises(TrainError) as info:
            load_rows(DataSpec(folders=(str(tmp_path / "d"),)))
        assert needle in str(info.value) and "part-00000.jsonl" in str(info.value)


# -- datagen --check ----------------------------------------------------------------------------------

def test_datagen_check_on_rows_of_any_shape_and_an_overlong_line(capsys, tmp_path, monkeypatch):
    shards = tmp_path / "d" / "shards"
    shards.mkdir(parents=True)
    rows = [{"id": "a", "kind": "planning", "scene_id": "s", "split": "train", "messages": ["x", "y", "z"]},
            [1], "text", {"id": "b", "kind": ["k"], "messages": None}, {"messages": [{"role": 1}]}]
    (shards / "part-00000.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    rc, out, err = run(capsys, "datagen", "--check", tmp_path / "d")
    assert rc == 1 and err == "" and out.count("FAIL ") == len(rows) and "malformed sample" in out
    (shards / "part-00001.jsonl").write_bytes(b"\x00" * 5000)  # a sparse shard: one line, no newline
    monkeypatch.setenv("GSR_SYM_MAX_BYTES", "4000")
    one_error(*run(capsys, "datagen", "--check", tmp_path / "d")[::2], "part-00001.jsonl:1", "longer than the limit")


def test_datagen_refuses_a_file_as_its_folder(capsys, tmp_path):
    (tmp_path / "afile").write_text("keep")
    one_error(*run(capsys, "datagen", "--samples", "10", "--out", tmp_path / "afile")[::2], "is a file, not a folder")
    (tmp_path / "d").mkdir()
    (tmp_path / "d" / "config.json").write_text('{"samples": "many"}')
    one_error(*run(capsys, "datagen", "--out", tmp_path / "d")[::2], "config.json", "samples")


# -- the environment and bench ------------------------------------------------------------------------

def test_a_step_after_the_episode_ended_is_refused_and_changes_nothing():
    import gymnasium

    from gsr_sym.bench import make
    from gsr_sym.env.gym_env import EpisodeOver

    env = make("sod-easy-00", max_steps=2)
    env.reset(seed=0)
    assert env.step("END")[2] is True
    state = env.state
    for action in ("pick red_cube_1", "END", "junk"):
        with pytest.raises(EpisodeOver):
            env.step(action)
        with pytest.raises(gymnasium.error.ResetNeeded):
            env.step(action)
    assert env.state == state
    env.reset(seed=0)
    env.step("pick table")
    assert env.step("pick table")[3] is True  # truncated at the budget
    with pytest.raises(EpisodeOver, match="call reset"):
        env.step("pick table")


def test_bench_refuses_a_file_as_its_results_folder_and_absurd_counts(capsys, tmp_path):
    (tmp_path / "afile").write_text("keep")
    one_error(*run(capsys, "bench", "--policy", "random", "--task", "sod-easy-00", "--out", tmp_path / "afile")[::2],
              "--out", "is a file")
    one_error(*run(capsys, "bench", "--policy", "random", "--task", "sod-easy-00", "--noise", "nan",
                   "--out", tmp_path / "r")[::2], "--noise")
    one_error(*run(capsys, "bench", "--policy", "random", "--trials", "100000000", "--out", tmp_path / "r")[::2],
              "--trials")
    assert not (tmp_path / "r").exists()


def test_the_bounded_line_reader():
    from gsr_sym._io import iter_lines

    with pytest.raises(GsrError, match="is a device"):
        list(iter_lines("/dev/zero"))


def test_verify_errors_use_the_users_words_too(capsys, tmp_path):
    p = tmp_path / "plan.json"
    p.write_text(json.dumps({"scene": FLOOR_SCENE, "goal": "(turned-on bowl)", "plan": ["pick cube_1"]}))
    line = one_error(*run(capsys, "verify", p)[::2], "'bowl' is a bowl", "needs an appliance")
    assert "bowl_obj" not in line
    rc, out, _ = run(capsys, "verify", p, "--json")
    assert rc == 2 and "'bowl' is a bowl" in json.loads(out)["error"]["message"]
    # a stream of plans too: the compiler's goal errors speak in the scene's ids at the source
    stream = tmp_path / "plans.jsonl"
    stream.write_text(json.dumps({"scene": FLOOR_SCENE, "goal": "(turned-on bowl)", "plan": ["pick cube_1"]}) + "\n")
    rc, out, _ = run(capsys, "verify", "--jsonl", stream)
    message = json.loads(out.splitlines()[0])["error"]["message"]
    assert rc == 2 and "'bowl' is a bowl" in message and "needs an appliance" in message and "bowl_obj" not in message


def test_a_replay_file_is_read_through_the_bounded_reader(capsys, tmp_path):
    os.mkfifo(tmp_path / "pipe.json")
    for path, needle in ((tmp_path / "pipe.json", "FIFO"), (Path("/dev/zero"), "device")):
        one_error(*run(capsys, "bench", "--policy", f"replay:{path}", "--task", "sod-easy-00",
                       "--out", tmp_path / "r")[::2], needle)


# -- the planning child: memory cap, scratch files; baselines bounded like plan ---------------------

def test_the_planning_child_memory_is_capped_and_running_out_is_one_clear_answer():
    from gsr_sym.planning import OutOfMemory, run_within

    def greedy():
        return len(bytearray(2 << 30))  # 2 GB, over a 512 MB cap

    with deadline(60), pytest.raises(OutOfMemory, match="ran out of memory .*512 MB.*--max-memory"):
        run_within(greedy, 30, memory=512)
    assert run_within(lambda: len(bytearray(1 << 20)), 30, memory=512) == 1 << 20


def test_plan_out_of_memory_is_one_error_line_and_a_bad_cap_is_refused(tmp_path, monkeypatch):
    p = tmp_path / "scene.json"
    p.write_text(json.dumps(SCENE))
    wide = tmp_path / "wide.json"  # 300,000 cubes on a table: reading it needs more than 256 MB
    n = 300_000
    wide.write_text(json.dumps({"nodes": [{"id": "table", "category": "table"}]
                                + [{"id": f"c{i}", "category": "cube"} for i in range(n)],
                                "edges": [[f"c{i}", "ontop", "table"] for i in range(n)]}))

    def gsr(*argv, env=None):
        return subprocess.run([sys.executable, "-m", "gsr_sym", *map(str, argv)], capture_output=True, text=True,
                              timeout=120, env={**os.environ, **(env or {})})

    r = gsr("plan", wide, "--goal", "(holding c5)", "--max-memory", "256")
    assert r.returncode == 1 and r.stderr.count("\n") == 1 and "ran out of memory (the cap is 256 MB" in r.stderr, \
        r.stderr
    r = gsr("plan", p, "--goal", "(inside red_cube_1 red_box)", "--max-memory", "256", "--commands")
    assert r.returncode == 0 and r.stdout.split() == ["pick", "red_cube_1", "place", "inside", "red_box", "END"]
    assert "Traceback" not in r.stderr and "internal error" not in r.stderr
    for bad in ("nan", "0", "1e3", "²"):
        r = gsr("plan", p, "--goal", "(holding red_cube_1)", "--max-memory", bad)
        one_error(r.returncode, r.stderr, "--max-memory", "megabytes")
    r = gsr("plan", p, "--goal", "(holding red_cube_1)", env={"GSR_SYM_PLAN_MEMORY": "lots"})
    one_error(r.returncode, r.stderr, "GSR_SYM_PLAN_MEMORY", "megabytes")


def test_a_child_stopped_at_the_deadline_leaves_no_scratch_files(tmp_path, monkeypatch):
    import tempfile

    from gsr_sym.planning import run_within

    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))

    def work():  # a planner that makes its scratch folder, then never ends
        os.mkdir(tempfile.mkdtemp(prefix="gsr-sym-fd-") + "/translator")
        time.sleep(300)

    with deadline(60):
        assert run_within(work, 1.0) is None
    assert list(tmp_path.iterdir()) == []


def test_baselines_run_each_job_in_a_stopped_child(capsys, tmp_path):
    from gsr_sym.bench.baselines import solve_task

    with deadline(120):
        t0 = time.monotonic()
        rec = solve_task("gcg-complex-00", "pyperplan", timeout=0.05)
    assert rec["status"] == "timeout" and rec["plan"] == [] and time.monotonic() - t0 < 60
    rec = solve_task("sod-easy-00", "fast-downward", timeout=60)
    assert rec["status"] == "solved" and rec["verified"]
    rc, _, err = run(capsys, "baselines", "--planners", ",,", "--out", tmp_path / "b.json")
    one_error(rc, err, "--planners")
    rc, _, err = run(capsys, "baselines", "--workers", "100000", "--out", tmp_path / "b.json")
    one_error(rc, err, "--workers")
    rc, _, err = run(capsys, "baselines", "--max-memory", "lots", "--out", tmp_path / "b.json")
    one_error(rc, err, "--max-memory")
    assert not (tmp_path / "b.json").exists()


# -- train: the data checked before the model libraries load ---------------------------------------

def test_a_truncated_shard_is_found_before_torch_loads(tmp_path):
    shards = tmp_path / "d" / "shards"
    shards.mkdir(parents=True)
    row = json.dumps({"id": "a", "kind": "planning", "split": "train",
                      "messages": [{"role": "user", "content": "u"}, {"role": "assistant", "content": "END"}]})
    (shards / "part-00000.jsonl").write_text(row + "\n" + row[:25])
    init = tmp_path / "init"
    init.mkdir()
    (init / "config.json").write_text("[1]")
    for stage, extra in (("sft", ""), ("grpo", f'init = "{init}"\n')):
        cfg = tmp_path / f"{stage}.toml"
        cfg.write_text(f'out = "{tmp_path / stage}"\n{extra}[data]\nfolders = ["{tmp_path / "d"}"]\n')
        probe = ("import sys; from gsr_sym.cli import main; rc = main(['train', sys.argv[1], '--config', sys.argv[2]]); "
                 "print(rc, sorted(m for m in ('torch', 'transformers', 'trl') if m in sys.modules))")
        r = subprocess.run([sys.executable, "-c", probe, stage, str(cfg)], capture_output=True, text=True, timeout=120)
        assert r.stdout.split("\n")[0] == "2 []", (r.stdout, r.stderr)
        one_error(2, r.stderr, "part-00000.jsonl:2", "invalid JSON")
    planning = {**json.loads(row), "scene": "{}", "goal": "(holding a)"}
    (shards / "part-00000.jsonl").write_text(json.dumps(planning) + "\n"
                                             + json.dumps({**planning, "id": "b", "split": "validation"}) + "\n")
    r = subprocess.run([sys.executable, "-c", probe, "grpo", str(tmp_path / "grpo.toml")], capture_output=True,
                       text=True, timeout=120)
    assert r.stdout.split("\n")[0] == "2 []", (r.stdout, r.stderr)  # GRPO's init folder, checked as early
    one_error(2, r.stderr, "config.json", "expected a JSON object")


def test_check_data_keeps_the_rows_for_the_stage_and_load_rows_reads_the_files_as_they_are(tmp_path):
    from gsr_sym.train.config import DataSpec
    from gsr_sym.train.data import check_data, load_rows

    shards = tmp_path / "d" / "shards"
    shards.mkdir(parents=True)
    row = {"id": "a", "kind": "planning", "split": "train",
           "messages": [{"role": "user", "content": "u"}, {"role": "assistant", "content": "END"}]}
    (shards / "part-00000.jsonl").write_text(json.dumps(row) + "\n")
    spec = DataSpec(folders=(str(tmp_path / "d"),))
    check_data(spec)
    assert [r["id"] for r in load_rows(spec)] == ["a"]
    (shards / "part-00000.jsonl").write_text(json.dumps({**row, "id": "bb"}) + "\n")  # a new size: read again
    assert [r["id"] for r in load_rows(spec)] == ["bb"]


# -- what the PDDL output says is what was given -----------------------------------------------------

def test_an_instruction_or_a_name_cannot_write_pddl(capsys, scene):
    rc, out, _ = run(capsys, "compile", scene, "--goal", "(holding red_cube_1)", "--instruction",
                     "put it away\n(:goal (and))\r(:init)\x1b[2J", "--name", "t)\n(:init")
    assert rc == 0
    head = out.split("(define", 1)[0]
    assert all(line.startswith(";; ") for line in head.splitlines()) and "\x1b" not in out
    body = out[len(head):]
    assert body.startswith("(define (problem t____init)\n") and body.count("(:init") == 1 and body.count("(:goal") == 1


def test_unsolvable_goals_are_explained_with_the_right_article(capsys, tmp_path):
    p = tmp_path / "oven.json"
    p.write_text(json.dumps({"nodes": [{"id": "floor", "category": "floor"}, {"id": "table", "category": "table"},
                                       {"id": "cube_1", "category": "cube"}, {"id": "oven", "category": "oven"}],
                             "edges": [["cube_1", "ontop", "table"], ["table", "ontop", "floor"],
                                       ["oven", "ontop", "floor"]]}))
    rc, _, err = run(capsys, "plan", p, "--goal", "(ontop oven cube_1)")
    assert rc == 1 and "oven is an oven" in err and "a oven" not in err and "_obj" not in err, err


@pytest.mark.parametrize("var, value", [("GSR_SYM_MAX_BYTES", "²"), ("GSR_SYM_MAX_BYTES", "9" * 5000),
                                        ("GSR_SYM_MAX_GROUNDING", "²"), ("GSR_SYM_MAX_GROUNDING", "9" * 5000)])
def test_a_malformed_limit_in_the_environment_means_the_default(capsys, monkeypatch, tmp_path, var, value):
    from gsr_sym._io import DEFAULT_MAX_BYTES, max_bytes
    from gsr_sym.pddl.formula import MAX_GROUNDING, max_grounding

    monkeypatch.setenv(var, value)
    assert (max_bytes(), max_grounding()) == (DEFAULT_MAX_BYTES, MAX_GROUNDING)
    p = tmp_path / "plan.json"
    p.write_text(json.dumps({"scene": SCENE, "plan": ["pick red_cube_1"], "goal": "(holding red_cube_1)"}))
    rc, _, err = run(capsys, "verify", "-q", p)
    assert rc == 0 and err == ""


def test_worker_counts_are_capped_before_any_process_starts(capsys, tmp_path):
    (tmp_path / "d" / "shards").mkdir(parents=True)
    for argv in (("datagen", "--samples", "5", "--out", tmp_path / "o", "--workers", "100000"),
                 ("datagen", "--check", tmp_path / "d", "--workers", "100000")):
        one_error(*run(capsys, *argv)[::2], "--workers is at most 256")
    assert not (tmp_path / "o").exists()


def test_a_grpo_config_with_an_unknown_reward_or_a_batch_grpo_cannot_split_is_refused_first(capsys, tmp_path):
    cfg = tmp_path / "g.toml"
    for text, needle in (("[rewards]\nstepp = 1.0\n", "rewards: unknown reward 'stepp' (did you mean 'step'?)"),
                         ("[reward_options]\ngamma = 1.0\n", "reward_options: reward option 'gamma'"),
                         ("[train]\nbatch_size = 3\nnum_generations = 2\n", "train: batch_size (3) must be a multiple")):
        cfg.write_text(f'out = "{tmp_path / "run"}"\n' + text)
        line = one_error(*run(capsys, "train", "grpo", "--config", cfg)[::2], needle)
        assert line.startswith(f"error: {cfg}: ")
    assert not (tmp_path / "run").exists()


def test_the_environment_refuses_a_step_budget_below_one():
    from gsr_sym.bench import make

    for bad in (0, -5, 2.5, True, "10"):
        with pytest.raises(ValueError, match="max_steps"):
            make("sod-easy-00", max_steps=bad)
    assert make("sod-easy-00", max_steps=1).max_steps == 1


@pytest.mark.parametrize("value", ["lots", "0", "²", "9" * 5000])
def test_a_malformed_torch_thread_count_means_one_thread(monkeypatch, value):
    pytest.importorskip("torch")
    from gsr_sym.policy.hf import set_threads

    monkeypatch.setenv("GSR_SYM_TORCH_THREADS", value)
    set_threads()  # no ValueError: one thread


def test_the_memory_cap_from_the_environment_is_checked(monkeypatch):
    from gsr_sym.planning import DEFAULT_MEMORY_MB, PlanningError, memory_limit

    monkeypatch.delenv("GSR_SYM_PLAN_MEMORY", raising=False)
    assert memory_limit() == DEFAULT_MEMORY_MB and memory_limit(1000) == 1000
    for bad in ("lots", "²", "9" * 5000, "-1", "100", "1e4"):
        monkeypatch.setenv("GSR_SYM_PLAN_MEMORY", bad)
        with pytest.raises(PlanningError, match="GSR_SYM_PLAN_MEMORY"):
            memory_limit()
    monkeypatch.setenv("GSR_SYM_PLAN_MEMORY", " 2048 ")
    assert memory_limit() == 2048


def test_the_planner_policy_bounds_each_plan_grounding_included(tmp_path):
    """A LIBERO task whose goal unified-planning grounds for minutes (a 150-cube tower): the planner
    policy's plan is given up at its timeout, not after the grounding (343 s before, for 60)."""
    from gsr_sym.env.gym_env import GSREnv
    from gsr_sym.policy.registry import PlannerPolicy
    from gsr_sym.tasks.libero import load_tasks

    n = 150
    objs = "\n".join(f"  cube_{i} - cube" for i in range(n))
    (tmp_path / "tower.bddl").write_text(
        f"(define (problem tower)\n (:domain robosuite)\n (:fixtures\n  main_table - table)\n (:objects\n{objs})\n"
        f" (:init {' '.join(f'(On cube_{i} main_table)' for i in range(n))})\n"
        f" (:goal (And {' '.join(f'(On cube_{i} cube_{i + 1})' for i in range(n - 1))})))\n")
    (task,) = load_tasks(tmp_path)
    env = GSREnv(task)
    obs, info = env.reset(seed=0)
    policy = PlannerPolicy("fast-downward", timeout=2.0)
    t0 = time.monotonic()
    with deadline(120):
        policy.reset(env.task, obs, info)
    assert time.monotonic() - t0 < 60 and policy.act(obs, info)  # no plan: it says something, and soon
