"""``make experiment``: the paper's recipe end to end on this machine, resumable, with the results table.

Stages (each skipped when its output exists, each resumable inside):

1. ``data``: the data engine's planning samples of 1,000 training scenes of all nine cells (seed 0)
   and of 400 more of the bar's two cells, sod-easy and sas-simple (seed 1): every decision point of
   every trajectory (the plan's pick/place pairs in shuffled orders among them), one augmented copy
   each, in the grounded template (:func:`data_plan`, :func:`focus_plan`; folders ``data`` and
   ``data-focus``);
2. ``sft``: configs/cpu-sft.toml (a scratch Qwen3-architecture decoder on those samples, weighted by
   cell, answer and distance to the goal);
3. ``grpo``: configs/cpu-grpo.toml (from the SFT checkpoint, the verifier's rewards);
4. ``eval``: GSR-Bench runs, one folder each under ``bench/``: random and the planner on all 180
   tasks, SmolLM2 zero-shot (free, rank, feedback) on the first 5 tasks of every cell with a short
   budget, the trained model after GRPO rank-decoded on all 180 tasks, and after SFT (free, rank)
   and after GRPO (free) on the first 10 tasks of every cell (the CPU time of the 2-core machine);
5. ``table``: ``table.md`` and ``results.json``: TP, success and invalid-action rate per cell beside
   the paper's GSR-8B TP.

``python -m gsr_sym.train.experiment [--out DIR] [--only STAGE …] [--workers N]``.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gsr_sym._io import write_atomic

#: GSR-8B's Task Progress per cell, noise 0 (the paper's table "Analysis of GSR to Scene Graph Noise").
PAPER_GSR8B = {"sod-easy": 1.000, "sod-general": 0.980, "sod-complex": 0.969, "sas-simple": 0.975,
               "sas-general": 0.980, "sas-complex": 0.940, "gcg-simple": 0.917, "gcg-general": 0.367,
               "gcg-complex": 0.250}
STAGES = ("data", "sft", "grpo", "eval", "table")
ZERO_SHOT_TASKS = 5
ZERO_SHOT_STEPS = 6
#: SmolLM2 takes 5-15 s a step here (rank: one prompt pass and the candidates; feedback: up to two
#: generations), so these rows get shorter budgets to fit the experiment's time
RANK_STEPS = 3
FEEDBACK_STEPS = 2


@dataclass(frozen=True, slots=True)
class Run:
    name: str
    policy: str
    tasks: str  # "all", "half" (the first 10 tasks of every cell) or "zero-shot" (the first ZERO_SHOT_TASKS)
    max_steps: int | None = None
    workers: int = 1


def runs(out: Path) -> list[Run]:
    sft, grpo = out / "sft" / "final", out / "grpo" / "final"
    return [
        Run("random", "random", "all"),
        Run("planner", "planner:fast-downward", "all", workers=2),
        Run("smollm2-free", "smollm2?mode=free&max_new_tokens=20", "zero-shot", ZERO_SHOT_STEPS, workers=2),
        Run("smollm2-rank", "smollm2?mode=rank&score=mean", "zero-shot", RANK_STEPS, workers=2),
        Run("smollm2-feedback", "smollm2?mode=feedback&k=1&max_new_tokens=16", "zero-shot", FEEDBACK_STEPS, workers=2),
        Run("sft-free", f"hf:{sft}?mode=free&max_new_tokens=40", "half", workers=2),
        Run("sft-rank", f"hf:{sft}?mode=rank", "half", workers=2),
        Run("grpo-free", f"hf:{grpo}?mode=free&max_new_tokens=40", "half", workers=2),
        Run("grpo-rank", f"hf:{grpo}?mode=rank", "all", workers=2),
    ]


def _tasks(which: str) -> list[str]:
    from gsr_sym import bench
    from gsr_sym.tasks.generate import CELLS

    if which == "all":
        return list(bench.task_ids())
    n = 10 if which == "half" else ZERO_SHOT_TASKS
    return [t for cell in CELLS for t in bench.task_ids(*cell.split("-", 1))[:n]]


def _log(msg: str) -> None:
    print(f"[{time.strftime('%H:%M:%S')}] {msg}", flush=True)


#: the training set: planning samples only, every decision point of every trajectory (plan, up to
#: REORDERS orders of its pick/place pairs, each run of pairs shuffled, and a plan from an
#: intermediate state) of DATA_SCENES training scenes, one augmented copy each, in the grounded
#: template's form (the reply quotes the named object's scene line, then the action)
DATA_SCENES = 1000
DATA_PER_SCENE = 80
REORDERS = 8
TEMPLATE = "grounded"


#: a second set of FOCUS_SCENES scenes of the bar's two cells only (dataset seed 1, so none is a scene
#: of the first set), the same samples otherwise: SFT weights the cells and answers (configs/cpu-sft.toml)
FOCUS_SCENES = 400
FOCUS_CELLS = ("sod-easy", "sas-simple")


def data_plan() -> "Any":
    from gsr_sym.data import SetPlan

    return SetPlan(samples=DATA_SCENES * DATA_PER_SCENE, seed=0, per_scene=DATA_PER_SCENE, kinds=("planning",),
                   variants=1, prompt=TEMPLATE, orders="shuffled", reorders=REORDERS)


def focus_plan() -> "Any":
    from gsr_sym.data import SetPlan

    return SetPlan(samples=FOCUS_SCENES * DATA_PER_SCENE, seed=1, per_scene=DATA_PER_SCENE, kinds=("planning",),
                   variants=1, prompt=TEMPLATE, cells=FOCUS_CELLS, orders="shuffled", reorders=REORDERS)


#: the data folders of a run, by plan
DATA_FOLDERS = {"data": data_plan, "data-focus": focus_plan}


def stage_data(out: Path, workers: int = 2) -> None:
    from gsr_sym.data import run

    for name, plan in DATA_FOLDERS.items():
        run(out / name, plan(), workers=workers, progress=False)


def _folders(out: Path) -> tuple[str, ...]:
    return tuple(str(out / name) for name in DATA_FOLDERS)


def stage_sft(out: Path, config: str) -> None:
    from gsr_sym.train.config import load_sft
    from gsr_sym.train.sft import run_sft

    if not (out / "sft" / "final" / "gsr_policy.json").is_file():
        cfg = load_sft(config, out=str(out / "sft"))
        run_sft(dataclasses.replace(cfg, data=dataclasses.replace(cfg.data, folders=_folders(out))))


def stage_grpo(out: Path, config: str) -> None:
    from gsr_sym.train.config import load_grpo
    from gsr_sym.train.grpo import run_grpo

    if not (out / "grpo" / "final" / "gsr_policy.json").is_file():
        cfg = load_grpo(config, out=str(out / "grpo"), init=str(out / "sft" / "final"))
        run_grpo(dataclasses.replace(cfg, data=dataclasses.replace(cfg.data, folders=_folders(out))))


def stage_eval(out: Path, only: Sequence[str] = (), max_workers: int | None = None) -> None:
    from gsr_sym.policy.registry import make_policy
    from gsr_sym.bench.runner import run_bench

    for r in runs(out):
        if only and r.name not in only:
            continue
        folder = out / "bench" / r.name
        if (folder / "summary.json").is_file():
            continue
        _log(f"eval {r.name}: {r.policy}")
        t0 = time.perf_counter()
        folder.mkdir(parents=True, exist_ok=True)
        pol = make_policy(r.policy)
        settings = pol.settings() if hasattr(pol, "settings") else {"spec": r.policy}
        write_atomic(folder / "generation.json", json.dumps(
            settings | {"base_seed": 0, "tasks": r.tasks, "max_steps": r.max_steps}, indent=1) + "\n")
        workers = min(r.workers, max_workers) if max_workers else r.workers
        run_bench(r.policy, _tasks(r.tasks), out=folder, workers=workers, progress=False, max_steps=r.max_steps)
        write_atomic(folder / "time.json", json.dumps({"seconds": round(time.perf_counter() - t0, 1)}) + "\n")


def cell_stats(folder: Path) -> dict[str, dict[str, float]]:
    """Per cell: TP, success, invalid-action rate (rejected steps / steps) and episodes of a bench folder."""
    from gsr_sym.tasks.generate import CELLS

    eps = [json.loads(line) for line in (folder / "episodes.jsonl").read_text(encoding="utf-8").splitlines()]
    out = {}
    for cell in CELLS:
        es = [e for e in eps if e["cell"] == cell]
        if not es:
            continue
        steps = [rep for e in es for rep in e["reports"]]
        out[cell] = {"tp": statistics.fmean(e["progress"] for e in es),
                     "success": statistics.fmean(1.0 if e["success"] else 0.0 for e in es),
                     "invalid": statistics.fmean(0.0 if s["valid"] else 1.0 for s in steps) if steps else 0.0,
                     "episodes": len(es)}
    return out


def stage_table(out: Path) -> str:
    from gsr_sym.tasks.generate import CELLS

    results: dict[str, Any] = {}
    for r in runs(out):
        folder = out / "bench" / r.name
        if (folder / "episodes.jsonl").is_file():
            results[r.name] = {"policy": r.policy, "tasks": r.tasks, "max_steps": r.max_steps,
                               "cells": cell_stats(folder)}
    names = list(results)
    lines = ["# GSR-Bench: the trained model beside the baselines and the paper's GSR-8B", "",
             "TP per cell (success rate / invalid-action rate in brackets). SmolLM2 zero-shot rows: the first "
             f"{ZERO_SHOT_TASKS} tasks of every cell with a step budget of {ZERO_SHOT_STEPS} (free), {RANK_STEPS} "
             f"(rank) and {FEEDBACK_STEPS} (feedback); sft-free, sft-rank and grpo-free: the first 10 tasks of every cell; random, planner and "
             "grpo-rank: all 180 tasks; all but SmolLM2 with the standard budget (2 x optimal + 10).", "",
             "| suite | level | " + " | ".join(names) + " | GSR-8B (paper) |",
             "|---|---|" + "---:|" * (len(names) + 1)]
    for cell in CELLS:
        suite, level = cell.split("-", 1)
        row = []
        for n in names:
            c = results[n]["cells"].get(cell)
            row.append(f"{c['tp']:.3f} ({c['success']:.2f}/{c['invalid']:.2f})" if c else "–")
        lines.append(f"| {suite.upper()} | {level} | " + " | ".join(row) + f" | {PAPER_GSR8B[cell]:.3f} |")
    best = "grpo-rank" if "grpo-rank" in results else None
    if best:
        lines += ["", f"Gap of {best} to GSR-8B (TP, negative = below the paper):", "",
                  "| cell | " + best + " | GSR-8B | gap |", "|---|---:|---:|---:|"]
        for cell in CELLS:
            c = results[best]["cells"].get(cell)
            if c:
                lines.append(f"| {cell} | {c['tp']:.3f} | {PAPER_GSR8B[cell]:.3f} | {c['tp'] - PAPER_GSR8B[cell]:+.3f} |")
    grpo_eval = out / "grpo" / "eval.json"
    if grpo_eval.is_file():
        ev = json.loads(grpo_eval.read_text(encoding="utf-8"))
        if "before" in ev and "after" in ev:
            lines += ["", "Mean R_total on held-out prompts (sampled at temperature 1 / greedy):", "",
                      "| checkpoint | sampled R_total | greedy R_total | sampled exact |", "|---|---:|---:|---:|",
                      f"| SFT | {ev['before']['sampled_total']:.3f} | {ev['before']['greedy_total']:.3f} | "
                      f"{ev['before']['sampled_exact']:.3f} |",
                      f"| SFT + GRPO | {ev['after']['sampled_total']:.3f} | {ev['after']['greedy_total']:.3f} | "
                      f"{ev['after']['sampled_exact']:.3f} |"]
    text = "\n".join(lines) + "\n"
    from gsr_sym.train.plots import plot_grpo, plot_sft

    if (out / "sft" / "log.jsonl").is_file():
        plot_sft(out / "sft", out / "training-sft.png")
    if (out / "grpo" / "log.jsonl").is_file():
        plot_grpo(out / "grpo", out / "training-grpo.png")
    write_atomic(out / "table.md", text)
    write_atomic(out / "results.json", json.dumps({"runs": results, "paper_gsr8b": PAPER_GSR8B}, indent=1) + "\n")
    return text


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m gsr_sym.train.experiment", description=__doc__.splitlines()[0])
    p.add_argument("--out", default="results/experiment")
    p.add_argument("--only", nargs="*", default=(), help=f"stages ({', '.join(STAGES)}) or eval run names")
    p.add_argument("--sft-config", default="configs/cpu-sft.toml")
    p.add_argument("--grpo-config", default="configs/cpu-grpo.toml")
    p.add_argument("--workers", type=int, default=None,
                   help="at most this many processes per stage (data and GSR-Bench runs; default: each its own)")
    args = p.parse_args(argv)
    out = Path(args.out)
    only = set(args.only)
    run_names = {r.name for r in runs(out)}
    evals = sorted(only & run_names)
    stages = [s for s in STAGES if not only or s in only or (s == "eval" and evals)]
    t0 = time.perf_counter()
    for s in stages:
        _log(f"stage {s}")
        if s == "data":
            stage_data(out, **({"workers": args.workers} if args.workers else {}))
        elif s == "sft":
            stage_sft(out, args.sft_config)
        elif s == "grpo":
            stage_grpo(out, args.grpo_config)
        elif s == "eval":
            stage_eval(out, evals, args.workers)
        else:
            print(stage_table(out))
    _log(f"done in {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
