"""The OpenAI-compatible backend against a real server: ``transformers serve`` (transformers[serving]:
fastapi, uvicorn) on 127.0.0.1, offline, serving a tiny model folder built from a config.

The same model through the server and through ``hf:`` must give the same greedy reply: both apply the
model's chat template and decode greedily.
"""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

pytest.importorskip("torch")
pytest.importorskip("fastapi")
pytest.importorskip("uvicorn")

from gsr_sym import bench  # noqa: E402
from gsr_sym.policy import LMError, load_template, make_lm_policy  # noqa: E402
from gsr_sym.train.config import ScratchModel  # noqa: E402


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    from gsr_sym.train.model import save_scratch

    env0 = bench.make("sod-easy-00")
    obs, _ = env0.reset(seed=0)
    texts = [m["content"] for m in load_template("engine").messages(scene=obs["scene"], instruction=obs["instruction"])]
    folder = save_scratch(tmp_path_factory.mktemp("served") / "model", texts * 4 + [f"pick {i}" for i in obs["objects"]],
                          ScratchModel(hidden_size=32, layers=1, heads=2, kv_heads=1, intermediate_size=64,
                                       vocab_size=300), seed=1)
    port = _free_port()
    exe = shutil.which("transformers", path=str(Path(sys.executable).parent)) or "transformers"
    env = dict(os.environ, HF_HUB_OFFLINE="1", OMP_NUM_THREADS="1")
    proc = subprocess.Popen([exe, "serve", str(folder), "--host", "127.0.0.1", "--port", str(port), "--device", "cpu",
                             "--log-level", "warning"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    url = f"http://127.0.0.1:{port}/v1"
    # The server's start-up is importing torch, transformers and fastapi: under load (the suite's
    # other processes on two cores) that took more than 90 s. Wait as long as the process lives and
    # is still starting, with a generous bound (GSR_SYM_SERVE_START_S, default 600 s) that only
    # turns a hang into a failure.
    deadline = time.monotonic() + float(os.environ.get("GSR_SYM_SERVE_START_S", "600"))
    while True:
        if proc.poll() is not None:
            pytest.fail(f"transformers serve exited: {proc.stderr.read().decode()[-2000:]}")
        try:
            urllib.request.urlopen(url + "/models", timeout=5).read()
            break
        except OSError:
            if time.monotonic() > deadline:
                proc.kill()
                pytest.fail("transformers serve did not answer within GSR_SYM_SERVE_START_S seconds")
            time.sleep(0.5)
    yield url, folder
    proc.terminate()
    try:
        proc.wait(10)
    except subprocess.TimeoutExpired:
        proc.kill()


def test_openai_backend_matches_the_local_model(server):
    url, folder = server
    from gsr_sym.bench.runner import run_episode

    remote = run_episode("sod-easy-00", 0, 0.0, f"openai:{url}#{folder}?mode=free&template=engine&max_new_tokens=8",
                         max_steps=2)
    local = run_episode("sod-easy-00", 0, 0.0, f"hf:{folder}?mode=free&template=engine&max_new_tokens=8", max_steps=2)
    assert remote.steps == 2
    assert [r["text"] for r in remote.reports] == [r["text"] for r in local.reports]


def test_openai_backend_feedback_and_refusals(server):
    url, folder = server
    pol = make_lm_policy(f"openai:{url}#{folder}?mode=feedback&k=1&max_new_tokens=6&template=engine")
    env = bench.make("sod-easy-00")
    obs, info = env.reset(seed=0)
    pol.reset(env.task, obs, info)
    pol.act(obs, info)
    assert pol.calls in (1, 2) and pol.retries == pol.calls - 1
    with pytest.raises(LMError, match="rank decoding needs a local model"):
        make_lm_policy(f"openai:{url}#{folder}?mode=rank")
    dead = make_lm_policy(f"openai:http://127.0.0.1:{_free_port()}/v1#m")
    dead.reset(env.task, obs, info)
    with pytest.raises(LMError, match="cannot reach the server"):
        dead.act(obs, info)
