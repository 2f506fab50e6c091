"""Many plans in one process: ``gsr-sym verify --jsonl`` throughput against one process per plan.

The workload: ``--tasks`` random 60-object scenes (gsr_sym.random_scenes, fixed seeds), each with a
random goal, and ``--plans`` lines of 50-step plans (``p_valid=0.9``) spread over them, every line a
whole plan object with its scene inline (what an evaluation harness streams).  Timed as whole
processes, best of ``--repeat``:

- the same stream in process (``BatchVerifier.jsonl`` + ``ReportWriter``, exactly what the command
  runs), timed in chunks of ``--chunk`` lines after a warm-up chunk that compiles the tasks (the
  timed chunks are plans the warm-up has not seen); the best chunk gives the rate of one core, as
  ``bench_verify.py`` takes the best of runs (on a shared 2-core machine the slower chunks measure
  the neighbours);
- ``gsr-sym verify --jsonl FILE`` (start-up included; output to /dev/null): plans per second;
- ``gsr-sym verify plan.json``, one process per plan, on a sample of the same plans: seconds per plan
  (the start-up a harness pays without the stream);
- VAL's ``validate`` on one plan, when a binary is on PATH.

Bars (issue 7): at least 1,000 fifty-step plans per second on one core; per-plan process start-up at
most 0.5 s.  Prints PASS/FAIL per bar; exit 1 when a bar fails.

    python benchmarks/bench_batch.py [--plans 5000] [--tasks 20] [--repeat 3]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from gsr_sym.compile import compile_graph
from gsr_sym.random_scenes import random_goal, random_plan, random_scene

CLI = [sys.executable, "-m", "gsr_sym"]


def workload(plans: int, tasks: int, steps: int) -> list[dict]:
    scenes = []
    for t in range(tasks):
        graph = random_scene(1000 + t, 60)
        goal = random_goal(graph, 1000 + t)
        scenes.append((graph, goal, compile_graph(graph, goal=goal)))
    out = []
    for i in range(plans):
        graph, goal, problem = scenes[i % tasks]
        out.append({"name": f"p{i}", "scene": graph.to_dict(), "goal": goal,
                    "plan": random_plan(problem, 7 * i + 1, steps, p_valid=0.9)})
    return out


def timed(cmd: list[str], *, stdin=None, repeat: int) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run(cmd, stdin=stdin, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False)
        best = min(best, time.perf_counter() - t0)
    return best


def in_process(data: bytes, chunk: int) -> tuple[float, float]:
    """(best chunk's plans/s, median chunk's plans/s) of the stream verified and written in process."""
    import io

    from gsr_sym.batch import BatchVerifier, ReportWriter

    lines = data.splitlines(keepends=True)
    batch, writer, sink = BatchVerifier(), ReportWriter(), io.StringIO()
    for o in batch.jsonl(io.BytesIO(b"".join(lines[:chunk]))):  # warm-up: compile the tasks once
        sink.write(writer.line(o, key="line", value=1))
    rates = []
    for start in range(chunk, len(lines), chunk):  # only plans the warm-up has not seen
        part = io.BytesIO(b"".join(lines[start:start + chunk]))
        t0 = time.perf_counter()
        n = 0
        for o in batch.jsonl(part):
            sink.write(writer.line(o, key="line", value=n))
            n += 1
        rates.append(n / (time.perf_counter() - t0))
        sink.seek(0)
        sink.truncate()
    return max(rates), statistics.median(rates)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--plans", type=int, default=5000)
    ap.add_argument("--tasks", type=int, default=20)
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--sample", type=int, default=10, help="plans timed one process each")
    ap.add_argument("--chunk", type=int, default=250, help="lines per timed chunk in process")
    args = ap.parse_args()
    lines = workload(args.plans, args.tasks, args.steps)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "plans.jsonl"
        path.write_text("".join(json.dumps(x) + "\n" for x in lines), encoding="utf-8")
        size = path.stat().st_size
        best_rate, median_rate = in_process(path.read_bytes(), args.chunk)
        taskset = ["taskset", "-c", "0"] if shutil.which("taskset") else []
        t_stream = timed([*taskset, *CLI, "verify", "--jsonl", str(path)], repeat=args.repeat)
        singles = []
        for i in range(args.sample):
            p = Path(tmp) / f"plan{i}.json"
            p.write_text(json.dumps(lines[i]), encoding="utf-8")
            singles.append(timed([*CLI, "verify", str(p)], repeat=1))
        per_process = statistics.median(singles)
        val = shutil.which("validate") or shutil.which("Validate")
    rate = args.plans / t_stream  # the whole process, start-up and neighbours included
    print(f"workload: {args.plans} plans of {args.steps} steps over {args.tasks} scenes of 60 objects "
          f"({size / 1e6:.1f} MB of JSON Lines)")
    print(f"{'in process, best chunk of ' + str(args.chunk) + ' (one core)':<52} {'':>10} {best_rate:8.0f} plans/s")
    print(f"{'in process, median chunk':<52} {'':>10} {median_rate:8.0f} plans/s")
    print(f"{'gsr-sym verify --jsonl FILE (whole process)':<52} {t_stream:8.2f} s  {rate:8.0f} plans/s")
    print(f"{'gsr-sym verify plan.json (one process per plan)':<52} {per_process:8.3f} s/plan "
          f"{1 / per_process:8.1f} plans/s")
    print(f"{'stream (whole process) vs one process per plan':<52} {rate * per_process:8.0f}x")
    print("VAL: " + (f"found at {val} (time it on the same plan with the domain and problem files)" if val
                     else "no validate binary on PATH; not timed"))
    ok = True
    for label, passed in ((f"--jsonl >= 1000 plans/s on one core (best chunk {best_rate:.0f})", best_rate >= 1000),
                          (f"per-plan process <= 0.5 s (got {per_process:.3f} s)", per_process <= 0.5)):
        print(("PASS " if passed else "FAIL ") + label)
        ok &= passed
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
