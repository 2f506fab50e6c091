"""GSR-Bench with physics beside the symbolic run: the paper's RLBench/LIBERO-style success table.

Bars (issue 9, physics execution):
  - ``gsr-sym bench --physics --policy planner:fast-downward`` over all 180 tasks: success rate and
    TP per cell, with the symbolic run beside it;
  - the 180-task physics bench finishes within 30 minutes on 2 workers.

Run: .venv/bin/python benchmarks/bench_sim_gsr_bench.py [--workers 2] [--out results/sim-bench]
(the same as ``gsr-sym bench --physics --policy planner:fast-downward --workers 2`` and the run
without ``--physics``, then a side-by-side table).  Writes <out>/physics/, <out>/symbolic/ and
<out>/table.md; resumes an interrupted run.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--policy", default="planner:fast-downward")
    ap.add_argument("--out", default="results/sim-bench")
    ap.add_argument("--per-cell", type=int, default=0, help="only N tasks of every cell (0: all 180)")
    ap.add_argument("--skip", type=int, default=0, help="with --per-cell: skip the first K tasks of every cell")
    args = ap.parse_args()

    from gsr_sym.bench import CELLS, task_ids
    from gsr_sym.bench.runner import run_bench

    tasks = task_ids()
    if args.per_cell:
        tasks = [t for cell in CELLS
                 for t in [x for x in tasks if x.startswith(cell + "-")][args.skip:args.skip + args.per_cell]]
    out = Path(args.out)
    t0 = time.perf_counter()
    sym = run_bench(args.policy, tasks, out=out / "symbolic", workers=args.workers, progress=False)
    t_sym = time.perf_counter() - t0
    t0 = time.perf_counter()
    phys = run_bench(args.policy, tasks, out=out / "physics", workers=args.workers, progress=False, physics=True)
    t_phys = time.perf_counter() - t0
    lines = [f"# GSR-Bench, {args.policy}: physics (pybullet) beside symbolic", "",
             f"{len(tasks)} tasks, {args.workers} workers; symbolic {t_sym:.0f} s, physics {t_phys / 60:.1f} min "
             "(a resumed run counts only the rest).", "",
             "| suite | level | TP physics | success physics | TP symbolic | success symbolic | mean steps physics |",
             "|---|---|---:|---:|---:|---:|---:|"]
    for cell in CELLS:
        p, s = phys["cells"].get(f"{cell}@0"), sym["cells"].get(f"{cell}@0")
        if not p or not s:
            continue
        suite, level = cell.split("-", 1)
        lines.append(f"| {suite.upper()} | {level} | {p['tp']:.3f} | {p['success_rate']:.3f} | {s['tp']:.3f} | "
                     f"{s['success_rate']:.3f} | {p['mean_steps']:.1f} |")
    ps = [c for c in phys["cells"].values()]
    ss = [c for c in sym["cells"].values()]
    mean = lambda cs, k: sum(c[k] * c["episodes"] for c in cs) / sum(c["episodes"] for c in cs)  # noqa: E731
    lines.append(f"| all | | {mean(ps, 'tp'):.3f} | {mean(ps, 'success_rate'):.3f} | {mean(ss, 'tp'):.3f} | "
                 f"{mean(ss, 'success_rate'):.3f} | {mean(ps, 'mean_steps'):.1f} |")
    ph = phys.get("physics") or {}
    if ph:
        from gsr_sym.bench.runner import _physics_tables

        lines += [""] + _physics_tables(ph)
    text = "\n".join(lines) + "\n"
    (out / "table.md").write_text(text, encoding="utf-8")
    print(text)
    ok = t_phys <= 30 * 60
    print(f"{'PASS' if ok else 'FAIL'} physics bench {t_phys / 60:.1f} min <= 30 min on {args.workers} workers")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
