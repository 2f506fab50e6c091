"""Throughput of the data engine: ``python benchmarks/bench_datagen.py [--samples N] [--workers W]``.

Runs ``gsr-sym datagen`` twice into temporary folders: cold (every Fast Downward plan is
computed) and warm (the same set again with the plan cache of the first run, so only the
sample making and the verifier are timed).  Prints samples per second per core for both,
the planner's share, the peak resident memory of a worker, and the time the full 1.6M set
would take with the same number of workers (extrapolated linearly: scenes are independent).
"""

from __future__ import annotations

import argparse
import json
import resource
import shutil
import tempfile
import time
from pathlib import Path

from gsr_sym.data import SetPlan, check_folder, run

FULL = 1_600_000


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=20_000)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    plan = SetPlan(samples=args.samples, seed=args.seed)
    with tempfile.TemporaryDirectory() as tmp:
        cold, warm = Path(tmp) / "cold", Path(tmp) / "warm"
        t0 = time.perf_counter()
        m = run(cold, plan, workers=args.workers)
        t_cold = time.perf_counter() - t0
        warm.mkdir()
        shutil.copytree(cold / ".plans", warm / ".plans")
        t0 = time.perf_counter()
        m2 = run(warm, plan, workers=args.workers)
        t_warm = time.perf_counter() - t0
        t0 = time.perf_counter()
        rep = check_folder(cold, workers=args.workers)
        t_check = time.perf_counter() - t0
        size = sum(p.stat().st_size for p in (cold / "shards").glob("*.jsonl"))
    assert m is not None and m2 is not None and m["content_hash"] == m2["content_hash"], "not deterministic"
    n = m["samples"]
    rss = max(resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss, resource.getrusage(resource.RUSAGE_SELF).ru_maxrss)
    w = args.workers
    out = {
        "samples": n, "workers": w, "scenes": m["scenes"], "planner_calls": m["planner_calls"],
        "cold_seconds": round(t_cold, 1), "cold_samples_per_s_per_core": round(n / t_cold / w),
        "warm_seconds": round(t_warm, 1), "warm_samples_per_s_per_core": round(n / t_warm / w),
        "planner_share_of_worker_time": round(m["planner_seconds"] / m["worker_seconds"], 2),
        "check_seconds": round(t_check, 1), "check_ok": rep.ok,
        "peak_rss_MiB": round(rss / 1024), "bytes_per_sample": round(size / n),
        "full_1.6M_minutes_cold": round(FULL / n * t_cold / 60, 1),
        "full_1.6M_minutes_warm": round(FULL / n * t_warm / 60, 1),
        "full_1.6M_GiB": round(FULL * size / n / 2**30, 1),
    }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
