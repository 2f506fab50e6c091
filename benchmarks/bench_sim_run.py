"""Wall time of ``gsr-sym sim run`` on a pick-and-place plan (the whole command: start, build,
settle, verify, execute, extract, write the run folder).

Bar (issue 21): under 2 s on this machine.  The plan is ``pick blue_cube_1`` and
``place inside blue_box`` on GSR-Bench's ``sod-easy-00`` scene (written to a temporary plan file);
best and median of ``--repeat`` runs, with and without frames.

Run: .venv/bin/python benchmarks/bench_sim_run.py [--repeat 5]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    from gsr_sym.tasks.freeze import load_task

    task = load_task("sod-easy-00")
    with tempfile.TemporaryDirectory() as tmp:
        plan = Path(tmp) / "pick_place.json"
        plan.write_text(json.dumps({"name": "pick_place", "scene": task.graph.to_dict(),
                                    "goal": {"pddl": "(inside blue_cube_1 blue_box)"},
                                    "plan": ["pick blue_cube_1", "place inside blue_box", "END"]}), encoding="utf-8")
        rows = {}
        for frames in (False, True):
            times, cpu = [], []
            for k in range(args.repeat):
                cmd = [sys.executable, "-m", "gsr_sym", "sim", "run", str(plan), "--out", str(Path(tmp) / f"run{k}")]
                if not frames:
                    cmd.append("--no-frames")
                t0 = time.perf_counter()
                c0 = resource.getrusage(resource.RUSAGE_CHILDREN)
                r = subprocess.run(cmd, capture_output=True, text=True)
                c1 = resource.getrusage(resource.RUSAGE_CHILDREN)
                times.append(time.perf_counter() - t0)
                cpu.append(c1.ru_utime - c0.ru_utime + c1.ru_stime - c0.ru_stime)
                if r.returncode != 0:
                    print(r.stdout, r.stderr)
                    return 1
            rows["with frames" if frames else "--no-frames"] = (min(times), statistics.median(times),
                                                                 statistics.median(cpu))
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores")
    print("| sim run, pick-and-place | best wall s | median wall s | median CPU s |\n|---|---:|---:|---:|")
    for k, (best, med, c) in rows.items():
        print(f"| {k} | {best:.2f} | {med:.2f} | {c:.2f} |")
    ok = rows["--no-frames"][1] < 2.0
    print(f"{'PASS' if ok else 'FAIL'} median --no-frames {rows['--no-frames'][1]:.2f} s < 2 s")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
