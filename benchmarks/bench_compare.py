#!/usr/bin/env python
"""The verifier's hot paths in two versions of the code, side by side in one run.

For a refactor that must not slow anything (issue 19: bench_verify and bench_batch within 5 %),
this runs the same workloads on an earlier revision (``--rev``, exported with ``git archive``) and
on this tree, and prints new/base for each:

- ``verify``: bench_verify's workload (a random 60-object scene, a 50-step plan, 90 % valid),
  ``Verifier.verify`` once;
- ``step``: the same plan's steps, each checked alone from the initial state (the reference path);
- ``compile``: ``compile_graph`` of that scene and goal;
- ``batch``: bench_batch's stream (20 scenes, 50-step plans), verified and written in process
  (``BatchVerifier.jsonl`` + ``ReportWriter``), per plan.

Two measures: executed instructions under cachegrind without its cache model (the same count on
every run, so a loaded machine does not blur it: the count of 2k repetitions minus that of k, so
start-up and warm-up cancel), and, with ``--wall``, best-of wall time with the two versions'
processes interleaved.  Needs ``valgrind`` on PATH for the counts.

    python benchmarks/bench_compare.py --rev 905e2c6 [--wall]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
WORK = {"verify": 100, "step": 20, "compile": 20, "batch": 200}


def child(tree: str, what: str, k: int, stream: str) -> None:
    """Run workload ``what`` k times (after one warm-up) with ``tree``'s gsr_sym; print the wall time."""
    sys.path[:0] = [tree, f"{tree}/benchmarks"]
    from gsr_sym.compile import compile_graph
    from gsr_sym.random_scenes import random_goal, random_plan, random_scene
    from gsr_sym.verify import Verifier

    graph = random_scene(2024, 60)
    goal = random_goal(graph, 2024)
    problem = compile_graph(graph, "gsr", goal=goal)
    plan = random_plan(problem, 2024, 50, p_valid=0.9)
    v = Verifier(problem)
    if what == "batch":
        import io

        from gsr_sym.batch import BatchVerifier, ReportWriter

        lines = Path(stream).read_text(encoding="utf-8").splitlines(keepends=True)
        batch, writer, sink = BatchVerifier(), ReportWriter(), io.StringIO()
        for o in batch.jsonl(io.BytesIO("".join(lines[:20]).encode())):  # compiles the 20 scenes
            sink.write(writer.line(o, key="line", value=1))
        part = "".join(lines[20:20 + k]).encode()
        t = time.perf_counter()
        for o in batch.jsonl(io.BytesIO(part)):
            sink.write(writer.line(o, key="line", value=1))
        print(time.perf_counter() - t)
        return
    run = {"verify": lambda: v.verify(plan), "step": lambda: [v.step(v.initial, c) for c in plan],
           "compile": lambda: compile_graph(graph, "gsr", goal=goal)}[what]
    run()
    best = float("inf")
    for _ in range(k):
        t = time.perf_counter()
        run()
        best = min(best, time.perf_counter() - t)
    print(best * k)


def _env() -> dict[str, str]:
    return {**os.environ, "PYTHONHASHSEED": "0", "OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"}


def instructions(tree: str, what: str, k: int, stream: str) -> int:
    def once(n: int) -> int:
        with tempfile.TemporaryDirectory() as tmp:
            subprocess.run(["valgrind", "--tool=cachegrind", "--cache-sim=no", f"--cachegrind-out-file={tmp}/cg",
                            sys.executable, __file__, "--child", tree, what, str(n), stream],
                           check=True, capture_output=True, env=_env())
            for line in Path(f"{tmp}/cg").read_text().splitlines():
                if line.startswith("summary:"):
                    return int(line.split()[1])
        raise RuntimeError("cachegrind wrote no summary")

    return once(2 * k) - once(k)


def wall(tree: str, what: str, k: int, stream: str) -> float:
    out = subprocess.run([sys.executable, __file__, "--child", tree, what, str(k), stream], check=True,
                         capture_output=True, text=True, env=_env()).stdout
    return float(out.split()[-1]) / k


def main() -> int:
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        child(sys.argv[2], sys.argv[3], int(sys.argv[4]), sys.argv[5])
        return 0
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--rev", required=True, help="the earlier revision (any git revision of this repository)")
    ap.add_argument("--wall", action="store_true", help="also best-of wall times, the versions interleaved")
    ap.add_argument("--rounds", type=int, default=5, help="interleaved rounds of the wall times")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp) / "base"
        base.mkdir()
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", args.rev], check=True, capture_output=True).stdout
        subprocess.run(["tar", "-x", "-C", str(base)], input=archive, check=True)
        sys.path[:0] = [str(ROOT), str(ROOT / "benchmarks")]
        import bench_batch

        stream = Path(tmp) / "stream.jsonl"
        stream.write_text("".join(json.dumps(o) + "\n" for o in bench_batch.workload(20 + 2 * WORK["batch"], 20, 50)),
                          encoding="utf-8")
        trees = {"base": str(base), "new": str(ROOT)}
        print(f"base: {args.rev}; new: this tree")
        if shutil.which("valgrind"):
            for what, k in WORK.items():
                n = {name: instructions(t, what, k, str(stream)) / k for name, t in trees.items()}
                print(f"instructions  {what:8s} base {n['base']:14,.0f}  new {n['new']:14,.0f}  "
                      f"new/base {n['new'] / n['base']:.4f}", flush=True)
        else:
            print("instructions: no valgrind on PATH; not counted")
        if args.wall:
            for what, k in WORK.items():
                best = {name: float("inf") for name in trees}
                for _ in range(args.rounds):
                    for name, t in trees.items():
                        best[name] = min(best[name], wall(t, what, k, str(stream)))
                print(f"wall time     {what:8s} base {best['base'] * 1e6:11.1f} µs  new {best['new'] * 1e6:11.1f} µs  "
                      f"new/base {best['new'] / best['base']:.4f}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
