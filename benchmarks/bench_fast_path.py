#!/usr/bin/env python
"""What the verifier's plan-loop fast path saves (docs/architecture.md).

On bench_verify's workload (random 60-object scenes, 50-step plans, 90 % valid) it times
``Verifier.verify(plan)`` — known commands grounded once per place, sets and ΔSG reused — against
the reference path alone: the same plan checked with ``Verifier.step`` one step at a time (the
state and the earlier atoms carried by hand).  Both give the same reports
(tests/test_verify.py).  Best of ``--repeat`` runs after a warm-up; prints the ratio.

    python benchmarks/bench_fast_path.py [--scenes 5] [--repeat 200]
"""

from __future__ import annotations

import argparse

from bench_verify import median_time as best  # best of N after a warm-up, as bench_verify times

from gsr_sym.compile import compile_graph
from gsr_sym.random_scenes import random_goal, random_plan, random_scene
from gsr_sym.verify import Verifier


def reference(verifier: Verifier, plan: list[str]) -> list:
    state, seen, reports = verifier.initial, set(verifier.initial), []
    for i, cmd in enumerate(plan):
        r = verifier.step(state, cmd, index=i, seen=seen)
        reports.append(r.report)
        state = r.state
        seen |= r.added
        if r.report.command == "END":
            break
    return reports


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scenes", type=int, default=5)
    ap.add_argument("--repeat", type=int, default=200)
    args = ap.parse_args()
    fast_total = ref_total = 0.0
    print(f"{'scene':>6} {'verify (fast path)':>20} {'step by step':>14} {'ratio':>7}")
    for seed in range(2024, 2024 + args.scenes):
        graph = random_scene(seed, 60)
        problem = compile_graph(graph, goal=random_goal(graph, seed))
        plan = random_plan(problem, seed, 50, p_valid=0.9)
        v = Verifier(problem)
        fast = best(lambda: v.verify(plan), args.repeat)
        ref = best(lambda: reference(v, plan), args.repeat)
        fast_total += fast
        ref_total += ref
        print(f"{seed:>6} {fast * 1e6:>17.1f} µs {ref * 1e6:>11.1f} µs {ref / fast:>6.2f}x")
    print(f"all    {fast_total * 1e6:>17.1f} µs {ref_total * 1e6:>11.1f} µs {ref_total / fast_total:>6.2f}x")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
