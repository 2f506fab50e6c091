"""Growth under hostile and large input: time against input size (issue 7's linear-time bars).

Rows (each the best of ``--repeat`` runs, in one process):

- replies of 10 KB, 100 KB and 1 MB of several hostile shapes (runs of spaces, dots, brackets,
  repeated markers, random printable characters), verified as one step on a small scene;
- scene graphs of 1k, 10k and 100k nodes: a single tall stack, many open boxes on a table, and a
  scene whose edges name 1 % misspelt ids (refused with suggestions): read from JSON, compiled
  and, for the valid ones, verified with a short plan.

For each shape the script prints the time at each size and the ratio of successive sizes
(×10 in size); the bar is a ratio of at most ~12, and a 100k-node scene verifying within 5 s.
Prints PASS/FAIL per bar; exit 1 when one fails.

Times are the process's CPU time (``time.process_time``), the best of ``--repeat`` runs and of at
least five for inputs that take under 0.2 s: the work is single-threaded, and on a shared 2-core
machine the wall clock of one run also holds whatever else ran.  The 5 s bar is on the wall clock.

    python benchmarks/bench_growth.py [--repeat 5] [--max-nodes 100000]
"""

from __future__ import annotations

import argparse
import json
import random
import string
import sys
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


def best(f: Callable[[], object], repeat: int, *, wall: list[float] | None = None) -> float:
    """The least CPU time of ``repeat`` runs (at least 5 when a run takes under 0.2 s); the least
    wall-clock time is appended to ``wall``."""
    t = w = float("inf")
    runs = 0
    while runs < repeat or (runs < 5 and t < 0.2):
        w0, t0 = time.perf_counter(), time.process_time()
        f()
        t, w = min(t, time.process_time() - t0), min(w, time.perf_counter() - w0)
        runs += 1
    if wall is not None:
        wall.append(w)
    return t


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


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--max-nodes", type=int, default=100_000)
    args = ap.parse_args()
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
    print(f"\n{'scene':<12} " + " ".join(f"{s // 1000:>7}k" for s in sizes) + "   ratios")
    big = 0.0
    for kind in ("stack", "open_boxes", "misspelt"):
        walls: list[float] = []
        times = [best(scene_work(kind, n), args.repeat, wall=walls) for n in sizes]
        ratios = [b / a for a, b in zip(times, times[1:])]
        print(f"{kind:<12} " + " ".join(f"{t:7.3f}s" for t in times) + "   " + " ".join(f"{r:5.1f}" for r in ratios)
              + f"   (wall {walls[-1]:.3f} s)")
        ok &= _bar(f"scene '{kind}' grows at most ~x12 per x10", max(ratios, default=0) <= 12)
        if kind != "misspelt" and sizes[-1] == 100_000:
            big = max(big, walls[-1])
    if sizes and sizes[-1] == 100_000:
        ok &= _bar(f"a 100k-node scene reads, compiles and verifies within 5 s (slowest {big:.2f} s)", big <= 5)
    return 0 if ok else 1


def _bar(label: str, passed: bool) -> bool:
    print(("PASS " if passed else "FAIL ") + label)
    return passed


if __name__ == "__main__":
    sys.exit(main())
