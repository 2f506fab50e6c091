"""Growth under hostile and large input: time against input size (issue 7's linear-time bars).

Rows (each the best of ``--repeat`` runs):

- replies of 10 KB, 100 KB and 1 MB of several hostile shapes (runs of spaces, dots, brackets,
  repeated markers, random printable characters), verified as one step on a small scene;
- scene graphs of 1k, 10k and 100k nodes: a single tall stack, many open boxes on a table, and a
  scene whose edges name 1 % misspelt ids (refused with suggestions): read from JSON, compiled
  and, for the valid ones, verified with a short plan.

For each shape the script prints the time at each size and the ratio of successive sizes
(×10 in size); the bar is a ratio of at most ~12, and a 100k-node scene verifying within 5 s.
Prints PASS/FAIL per bar; exit 1 when one fails.

Times are CPU time (``time.process_time``): the work is single-threaded, and on a shared 2-core
machine the wall clock of one run also holds whatever else ran.  Replies are timed in this
process, the best of ``--repeat`` runs (at least five for inputs under 0.2 s).

A scene row times each run in a fresh child process, as ``gsr-sym verify`` meets a scene: the
child builds the scene's text, warms up on a three-node scene (and, for the misspelt row, a small
refused one: the domain read, the caches filled, numpy imported; constant costs left out), then
reads, compiles and verifies the scene once, with one BLAS thread (the worker threads numpy's
import starts slow the first runs after it by up to x2); the row is the best of ``--repeat``
children per size, the sizes in turn round after round.  Beside it, the same work run over and
over in this one process (``in-process``), the sizes in turn (:func:`interleaved`).  The growth
bar is on both.  The two differ by the heap a run meets: in one process a 10k-node scene reuses
memory an earlier run left warm; in a fresh one every run takes new pages.  Either way a
10k-node scene's hash tables (70k atoms) nearly fit a core's L2 cache (2 MiB here) and a
100k-node scene's (700k atoms: a 32 MB set) do not.  The 5 s bar is on the wall clock.

With ``--instructions`` (needs ``valgrind`` on PATH) each scene row is also counted in executed
instructions (cachegrind without its cache model: the same count on every run), which separates
the work done from the memory hierarchy: a linear-time pipeline runs ×10 the instructions per ×10
in size, while its time grows faster once a scene's hash tables (a 100k-node scene holds 700k
atoms) outgrow the processor's caches.

    python benchmarks/bench_growth.py [--repeat 5] [--max-nodes 100000] [--instructions]
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import random
import re
import shutil
import string
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable

from gsr_sym.compile import compile_graph
from gsr_sym.errors import GsrError
from gsr_sym.scene_graph import from_dict
from gsr_sym.verify import Verifier

SMALL = {"nodes": [{"id": "table", "category": "table"}, {"id": "red_cube_1", "category": "cube"},
                   {"id": "red_box", "category": "box", "states": ["open"]}],
         "edges": [["red_cube_1", "ontop", "table"], ["red_box", "ontop", "table"]]}


def reply(shape: str, size: int) -> str:
    rng = random.Random(size)
    unit = {"spaces": lambda: "pick" + " " * (size - 10) + "red_cube_1",
            "dots": lambda: "." * size,
            "brackets": lambda: "[" * size,
            "markers": lambda: "Action: pick " * (size // 13),
            "and_then": lambda: "pick red_cube_1 and then " * (size // 25),
            "random": lambda: "".join(rng.choice(string.printable) for _ in range(size))}[shape]
    return unit()


def stack(n: int) -> dict:
    nodes = [{"id": "table", "category": "table"}] + [{"id": f"box_{i}", "category": "box"} for i in range(n - 1)]
    edges = [["box_0", "ontop", "table"]] + [[f"box_{i}", "ontop", f"box_{i - 1}"] for i in range(1, n - 1)]
    return {"nodes": nodes, "edges": edges}


def open_boxes(n: int) -> dict:
    return {"nodes": [{"id": "table", "category": "table"}]
            + [{"id": f"box_{i}", "category": "box", "states": ["open"]} for i in range(n - 1)],
            "edges": [[f"box_{i}", "ontop", "table"] for i in range(n - 1)]}


def misspelt(n: int) -> dict:
    d = open_boxes(n)
    d["edges"] += [[f"bx_{i}", "ontop", "table"] for i in range(max(1, n // 100))]
    return d


def best(f: Callable[[], object], repeat: int) -> float:
    """The least CPU time of ``repeat`` runs (at least 5 when a run takes under 0.2 s)."""
    return interleaved([f], repeat)[1][0]


def interleaved(works: list[Callable[[], object]], repeat: int) -> tuple[list[float], list[float]]:
    """(least wall, least CPU time) of each work over ``repeat`` rounds that run every work once in
    turn (at least 5 rounds while the smallest takes under 0.2 s): whatever else the machine runs
    meanwhile weighs on every size alike, not on the size measured when it ran."""
    cpu = [float("inf")] * len(works)
    wall = [float("inf")] * len(works)
    rounds = 0
    while rounds < repeat or (rounds < 5 and cpu[0] < 0.2):
        for i, f in enumerate(works):
            w0, t0 = time.perf_counter(), time.process_time()
            f()
            cpu[i] = min(cpu[i], time.process_time() - t0)
            wall[i] = min(wall[i], time.perf_counter() - w0)
        rounds += 1
    return wall, cpu


def scene_work(kind: str, n: int) -> Callable[[], object]:
    text = json.dumps({"stack": stack, "open_boxes": open_boxes, "misspelt": misspelt}[kind](n))
    top = f"box_{n - 2}"

    def run() -> object:
        from gsr_sym._io import loads_json

        try:
            g = from_dict(loads_json(text, where="scene"))
        except GsrError:
            return None  # the misspelt scene: refused, with suggestions for the listed problems
        p = compile_graph(g, goal=f"(holding {top})")
        return Verifier(p).verify([f"pick {top}", "place on table", "END"])

    return run


def cold(kind: str, n: int) -> tuple[float, float]:
    """(wall, CPU) seconds of one read-compile-verify of a ``kind`` scene of ``n`` nodes in a fresh
    child process (see the module's docstring)."""
    # one BLAS thread: the work is single-threaded, and the worker threads numpy's import starts
    # (the suggestions use numpy) slow the first runs after it in a fresh process by up to x2
    done = subprocess.run([sys.executable, __file__, "--child-time", kind, str(n)], capture_output=True, text=True,
                          check=True, env={**os.environ, "OPENBLAS_NUM_THREADS": "1"})
    out = json.loads(done.stdout)
    return out["wall"], out["cpu"]


def cold_rows(kind: str, sizes: list[int], repeat: int) -> tuple[list[float], list[float]]:
    """(least wall, least CPU) of ``repeat`` children per size, the sizes in turn each round."""
    wall, cpu = [float("inf")] * len(sizes), [float("inf")] * len(sizes)
    for _ in range(repeat):
        for i, n in enumerate(sizes):
            w, c = cold(kind, n)
            wall[i], cpu[i] = min(wall[i], w), min(cpu[i], c)
    return wall, cpu


def instructions(kind: str, n: int) -> int:
    """The instructions one read-compile-verify of a ``kind`` scene of ``n`` nodes executes: a child
    process under cachegrind running it once and twice, the difference of the two counts (start-up,
    imports and building the input cancel out)."""
    counts = []
    for runs in (1, 2):
        with tempfile.TemporaryDirectory() as tmp:
            done = subprocess.run(["valgrind", "--tool=cachegrind", "--cache-sim=no", f"--cachegrind-out-file={tmp}/cg",
                                   sys.executable, __file__, "--child", kind, str(n), str(runs)],
                                  capture_output=True, text=True, check=True,
                                  # one string hash seed: set orders (and so the suggestions' search) alike
                                  env={**os.environ, "PYTHONHASHSEED": "0", "OPENBLAS_NUM_THREADS": "1"})
        m = re.search(r"I\s+refs:\s+([\d,]+)", done.stderr)
        if m is None:
            raise RuntimeError(f"no instruction count in cachegrind's output:\n{done.stderr[-500:]}")
        counts.append(int(m.group(1).replace(",", "")))
    return counts[1] - counts[0]


def main() -> int:
    if sys.argv[1:2] == ["--child-time"]:  # a fresh process: warm up, then time one run of the row
        work = scene_work(sys.argv[2], int(sys.argv[3]))
        Verifier(compile_graph(from_dict(SMALL), goal="(holding red_cube_1)")).verify(["pick red_cube_1", "END"])
        if sys.argv[2] == "misspelt":
            scene_work("misspelt", 300)()  # the suggestion path's first use (numpy's import), too
        gc.collect()  # the timed run starts with the collector's counts at zero, as a fresh process's
        w0, t0 = time.perf_counter(), time.process_time()
        work()
        print(json.dumps({"cpu": time.process_time() - t0, "wall": time.perf_counter() - w0}))
        return 0
    if sys.argv[1:2] == ["--child"]:  # under cachegrind: the work of one scene row, `runs` times
        kind, n, runs = sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
        work = scene_work(kind, n)
        for _ in range(runs):
            work()
        return 0
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--max-nodes", type=int, default=100_000)
    ap.add_argument("--instructions", action="store_true",
                    help="also count each scene row's instructions under cachegrind (valgrind on PATH)")
    args = ap.parse_args()
    if args.instructions and shutil.which("valgrind") is None:
        ap.error("--instructions needs valgrind on PATH")
    ok = True
    v = Verifier(compile_graph(from_dict(SMALL)))
    print(f"{'reply shape':<12} {'10 KB':>9} {'100 KB':>9} {'1 MB':>9}   ratios (x10 in size)")
    for shape in ("spaces", "dots", "brackets", "markers", "and_then", "random"):
        times = []
        for size in (10_000, 100_000, 1_000_000):
            text = reply(shape, size)
            times.append(best(lambda: Verifier.verify(v, [text]), args.repeat))
        ratios = [b / a for a, b in zip(times, times[1:])]
        print(f"{shape:<12} " + " ".join(f"{t * 1e3:7.1f}ms" for t in times) + "   "
              + " ".join(f"{r:5.1f}" for r in ratios))
        ok &= _bar(f"reply '{shape}' grows at most ~x12 per x10", max(ratios) <= 12 or times[-1] < 0.05)
    sizes = [s for s in (1_000, 10_000, 100_000) if s <= args.max_nodes]
    print(f"\n{'scene':<12} " + " ".join(f"{s // 1000:>7}k" for s in sizes)
          + "   ratios   (a fresh process per run; in-process beside)")
    big = 0.0
    for kind in ("stack", "open_boxes", "misspelt"):
        walls, times = cold_rows(kind, sizes, args.repeat)
        ratios = [b / a for a, b in zip(times, times[1:])]
        _, warm = interleaved([scene_work(kind, n) for n in sizes], args.repeat)
        warm_ratios = [b / a for a, b in zip(warm, warm[1:])]
        print(f"{kind:<12} " + " ".join(f"{t:7.3f}s" for t in times) + "   " + " ".join(f"{r:5.1f}" for r in ratios)
              + f"   (wall {walls[-1]:.3f} s; in-process " + " ".join(f"{t:.3f}" for t in warm) + " s, ratios "
              + " ".join(f"{r:.1f}" for r in warm_ratios) + ")")
        ok &= _bar(f"scene '{kind}' grows at most ~x12 per x10 (a fresh process per run)", max(ratios, default=0) <= 12)
        ok &= _bar(f"scene '{kind}' grows at most ~x12 per x10 (in-process)", max(warm_ratios, default=0) <= 12)
        if kind != "misspelt" and sizes[-1] == 100_000:
            big = max(big, walls[-1])
    if sizes and sizes[-1] == 100_000:
        ok &= _bar(f"a 100k-node scene reads, compiles and verifies within 5 s (slowest {big:.2f} s)", big <= 5)
    if args.instructions:
        print(f"\n{'instructions':<12} " + " ".join(f"{s // 1000:>7}k" for s in sizes) + "   ratios (cachegrind)")
        for kind in ("stack", "open_boxes", "misspelt"):
            counts = [instructions(kind, n) for n in sizes]
            ratios = [b / a for a, b in zip(counts, counts[1:])]
            print(f"{kind:<12} " + " ".join(f"{c / 1e6:7.0f}M" for c in counts) + "   "
                  + " ".join(f"{r:5.2f}" for r in ratios))
            ok &= _bar(f"scene '{kind}': instructions grow at most ~x11 per x10", max(ratios, default=0) <= 11)
    return 0 if ok else 1


def _bar(label: str, passed: bool) -> bool:
    print(("PASS " if passed else "FAIL ") + label)
    return passed


if __name__ == "__main__":
    sys.exit(main())
