"""Reach on all 180 frozen scenes: every grasp and handle has a valid IK from the skill's base pose.

The physics keeps every target reachable with a mobile base: each action stands the Panda at a
base pose of its own (beside the nearer long edge of the table, in front of a cabinet or an
appliance), as a mobile manipulator would.  This checks it: for each scene, each movable thing's
pre-grasp and grasp and each lid/drawer/door/knob's pre-handle and handle.

Run: .venv/bin/python benchmarks/bench_sim_reach.py [--workers 2]
Prints the totals and every miss; PASS when every target is reached.
"""

from __future__ import annotations

import argparse
import sys
import time
from concurrent.futures import ProcessPoolExecutor


def _one(tid: str) -> tuple[str, int, int, tuple[str, ...]]:
    from gsr_sym.tasks.freeze import load_task
    from gsr_sym.sim.reach import check_reach
    from gsr_sym.sim.world import build

    with build(load_task(tid).graph, seed=0) as w:
        r = check_reach(w)
    return tid, r.targets, r.reached, r.missed


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    from gsr_sym.bench import task_ids

    t0 = time.perf_counter()
    with ProcessPoolExecutor(args.workers) as pool:
        rows = list(pool.map(_one, task_ids()))
    targets = sum(r[1] for r in rows)
    reached = sum(r[2] for r in rows)
    print(f"{len(rows)} scenes, {targets} targets (grasps and handles), {reached} reached "
          f"({reached / targets:.2%}), {time.perf_counter() - t0:.0f} s")
    for tid, _, _, missed in rows:
        for m in missed:
            print(f"  miss: {tid}: {m}")
    ok = reached == targets
    print(f"{'PASS' if ok else 'FAIL'} every target reachable")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
