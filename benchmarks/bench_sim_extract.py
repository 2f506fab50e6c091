"""Algorithm 1 on all 180 frozen GSR-Bench scenes: build, settle, extract, compare with the source graph.

Target (issue 9): identical on all 180 (edges, states, gripper), every difference listed; also
that the settled scenes are collision-free (no contact deeper than 3 mm).  The test suite runs a
seeded subset of 60 (tests/test_sim_extract.py); this script runs them all.

Run: .venv/bin/python benchmarks/bench_sim_extract.py
"""

from __future__ import annotations

import sys
import time


def main() -> int:
    from gsr_sym.bench import task_ids
    from gsr_sym.tasks.freeze import load_task
    from gsr_sym.sim.extract import scene_check

    t0 = time.perf_counter()
    bad: dict[str, list[str]] = {}
    ids = task_ids()
    for tid in ids:
        diffs = scene_check(load_task(tid).graph, seed=0)
        if diffs:
            bad[tid] = diffs
    dt = time.perf_counter() - t0
    print(f"{len(ids) - len(bad)} of {len(ids)} scenes extract to their source graph ({dt:.0f} s, "
          f"{dt / len(ids) * 1000:.0f} ms a scene)")
    for tid, diffs in bad.items():
        print(f"  {tid}: " + "; ".join(diffs))
    print(f"{'PASS' if not bad else 'FAIL'} identical on all {len(ids)}")
    return 0 if not bad else 1


if __name__ == "__main__":
    sys.exit(main())
