"""GSR-Bench speed: the full 180-task bench with the planner policy, and planning time per task.

Bars (issue: GSR-Bench):
  - the full 180-task bench with planner:fast-downward finishes in at most 5 minutes on 2 cores,
    with TP = 1.0 in every cell (noise 0);
  - per-task planning time median of Fast Downward, reported beside pyperplan's.

Run: .venv/bin/python benchmarks/bench_gsr_bench.py [--workers 2] [--baselines problems/gsr-bench/baselines.json]
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--baselines", default="problems/gsr-bench/baselines.json")
    args = ap.parse_args()

    from gsr_sym import bench
    from gsr_sym.bench.runner import run_bench

    tasks = bench.task_ids()
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        summary = run_bench("planner:fast-downward", tasks, out=out, workers=args.workers, progress=False)
        wall = time.perf_counter() - t0
    cells = summary["cells"]
    print(f"{'cell':<14} {'TP':>6} {'success':>8} {'mean steps':>11}")
    for key, c in cells.items():
        print(f"{c['cell']:<14} {c['tp']:>6.3f} {c['success_rate']:>8.3f} {c['mean_steps']:>11.1f}")
    tp_ok = all(c["tp"] == 1.0 for c in cells.values())
    print(f"\nfull bench, {len(tasks)} tasks, {args.workers} workers: {wall:.1f} s")
    print(f"{'PASS' if wall <= 300 else 'FAIL'}: 180-task planner bench <= 300 s ({wall:.1f} s)")
    print(f"{'PASS' if tp_ok else 'FAIL'}: planner TP = 1.0 in every cell")

    path = Path(args.baselines)
    if path.is_file():
        data = json.loads(path.read_text())
        print(f"\nplanning time per task (from {path}, timeout {data['timeout']} s):")
        print(f"{'planner':<20} {'solved':>8} {'median s':>9} {'mean length':>12}")
        for p in data["planners"]:
            s = data["summary"][p]
            print(f"{p:<20} {s['solved']:>4}/{s['tasks']:<3} {s['median_seconds']:>9.3f} "
                  f"{s['mean_length'] if s['mean_length'] is not None else float('nan'):>12.2f}")
        fd = data["summary"].get("fast-downward", {}).get("median_seconds")
        pp = data["summary"].get("pyperplan", {}).get("median_seconds")
        if fd and pp:
            print(f"median planning time: fast-downward {fd:.3f} s, pyperplan {pp:.3f} s (ratio {pp / fd:.2f})")
        times = [r["seconds"] for r in data["runs"] if r["planner"] == "fast-downward"]
        if times:
            print(f"fast-downward per-task planning time: median {statistics.median(times):.3f} s, "
                  f"max {max(times):.3f} s")
    else:
        print(f"\n(no {path}: run `gsr-sym baselines --out {path}` for planning times)")
    return 0 if wall <= 300 and tp_ok else 1


if __name__ == "__main__":
    sys.exit(main())
