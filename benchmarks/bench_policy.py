"""Language-model policy speed: actions per second per backend and decoding mode, on GSR-Bench steps.

Each (backend, mode) runs ``--steps`` environment steps of sod-easy-00 (a fresh episode when one
ends), after one warm-up step that loads the model; one torch thread (GSR_SYM_TORCH_THREADS=1).

Backends: ``tiny`` (an untrained ~0.9M-parameter Qwen3-architecture model built from the CPU
recipe's config, as after SFT), ``smollm2`` (SmolLM2-135M-Instruct), and with ``--openai`` the tiny
model behind a local ``transformers serve``.

Run: .venv/bin/python benchmarks/bench_policy.py [--steps 10] [--backends tiny,smollm2] [--openai]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path

os.environ.setdefault("HF_HUB_OFFLINE", "1")


def _tiny(folder: Path) -> Path:
    from gsr_sym import bench
    from gsr_sym.policy import load_template
    from gsr_sym.train.config import ScratchModel
    from gsr_sym.train.model import save_scratch

    texts = []
    for t in bench.task_ids()[::9]:
        obs, _ = bench.make(t).reset(seed=0)
        texts += [m["content"] for m in load_template("engine").messages(scene=obs["scene"],
                                                                         instruction=obs["instruction"])]
    return save_scratch(folder, texts, ScratchModel(), seed=0)


def _rate(spec: str, steps: int, task: str = "sod-easy-00") -> float:
    from gsr_sym import bench
    from gsr_sym.policy.registry import make_policy

    env = bench.make(task)
    pol = make_policy(spec)
    obs, info = env.reset(seed=0)
    pol.reset(env.task, obs, info)
    obs, _, done, trunc, info = env.step(pol.act(obs, info))  # warm-up: loads the model
    t0 = time.perf_counter()
    for _ in range(steps):
        if done or trunc:
            obs, info = env.reset(seed=0)
            pol.reset(env.task, obs, info)
        obs, _, done, trunc, info = env.step(pol.act(obs, info))
    return steps / (time.perf_counter() - t0)


def _serve(folder: Path) -> tuple[subprocess.Popen, str]:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    exe = shutil.which("transformers", path=str(Path(sys.executable).parent)) or "transformers"
    proc = subprocess.Popen([exe, "serve", str(folder), "--host", "127.0.0.1", "--port", str(port), "--device", "cpu",
                             "--log-level", "warning"], env=dict(os.environ, OMP_NUM_THREADS="1"),
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    url = f"http://127.0.0.1:{port}/v1"
    for _ in range(240):
        try:
            urllib.request.urlopen(url + "/models", timeout=2).read()
            return proc, url
        except OSError:
            time.sleep(0.5)
    proc.kill()
    raise SystemExit("transformers serve did not start")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--backends", default="tiny,smollm2")
    ap.add_argument("--openai", action="store_true")
    ap.add_argument("--json", help="also write the figures to this file")
    args = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tiny = _tiny(Path(tmp) / "tiny")
        specs = {"tiny": f"hf:{tiny}", "smollm2": "smollm2"}
        for backend in args.backends.split(","):
            for mode in ("free", "grammar", "rank", "feedback"):
                extra = "&score=mean" if (backend == "smollm2" and mode == "rank") else ""
                spec = f"{specs[backend]}?mode={mode}&k=1&max_new_tokens=16{extra}"
                rows.append((backend, mode, _rate(spec, args.steps)))
                print(f"{backend:<8} {mode:<9} {rows[-1][2]:8.2f} actions/s", flush=True)
        if args.openai:
            proc, url = _serve(tiny)
            try:
                for mode in ("free", "feedback"):
                    spec = f"openai:{url}#{tiny}?mode={mode}&k=1&max_new_tokens=16&template=engine"
                    rows.append(("openai", mode, _rate(spec, args.steps)))
                    print(f"{'openai':<8} {mode:<9} {rows[-1][2]:8.2f} actions/s", flush=True)
            finally:
                proc.terminate()
    if args.json:
        Path(args.json).write_text(json.dumps([{"backend": b, "mode": m, "actions_per_s": round(r, 3)}
                                               for b, m, r in rows], indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
