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

#: GSR-8B's Task Progress per cell, noise 0 (the paper's table "Analysis of GSR to Scene Graph Noise"),
#: by the paper's level names as gsr-sym names its cells.  For GCG the paper's two descriptions
#: disagree (docs/gsr-bench.md): its text makes Simple "the milk, the popcorn and the book into
#: different drawer layers" (gsr-sym's gcg-simple) and General the sorting into coloured boxes; its
#: instruction table swaps the two.  :data:`GCG_MAPPINGS` gives GSR-8B's TP for gsr-sym's cells under each.
PAPER_GSR8B = {"sod-easy": 1.000, "sod-general": 0.980, "sod-complex": 0.969, "sas-simple": 0.975,
               "sas-general": 0.980, "sas-complex": 0.940, "gcg-simple": 0.917, "gcg-general": 0.367,
               "gcg-complex": 0.250}
#: GSR-8B's GCG TP for gsr-sym's cells: "table" (the instruction table's mapping, used: the paper's
#: remark that Goal-Easy tasks "do not involve operations on stacked containers or articulated
#: objects" fits sorting into open boxes, not filling a cabinet's drawers) and "text" (its prose's)
GCG_MAPPINGS = {"table": {"gcg-simple": 0.367, "gcg-general": 0.917, "gcg-complex": 0.250},
                "text": {"gcg-simple": 0.917, "gcg-general": 0.367, "gcg-complex": 0.250}}
GCG_MAPPING = "table"


def paper(cell: str, mapping: str = GCG_MAPPING) -> float:
    """GSR-8B's TP for a gsr-sym cell under a GCG mapping."""
    return GCG_MAPPINGS[mapping].get(cell, PAPER_GSR8B[cell])


STAGES = ("data", "sft", "grpo", "eval", "table")
#: the kinds of rows, in the table's order: only the model-alone rows stand beside GSR-8B
KINDS = {"model": "the model alone (writes its own action; stands beside GSR-8B)",
         "verifier": "the model with the verifier (rank: among the verifier's executable actions; feedback: "
                     "the verifier's refusals put back into the prompt)",
         "floor": "no model (random over the full command space; random and 1-/2-step verifier-progress "
                  "lookahead over the rank candidates; Fast Downward's plan)"}
#: trials of a sampled row (seeded random choices); greedy decoding and the planner are deterministic
SAMPLED_TRIALS = 3


@dataclass(frozen=True, slots=True)
class Run:
    name: str
    policy: str
    kind: str  # a key of KINDS
    #: the evaluation set: "frozen" (the 180), "dev" or "test2" (gsr_sym/train/splits.py)
    tasks: str = "frozen"
    trials: int = 1
    workers: int = 1


def runs(out: Path) -> list[Run]:
    """Every row of the table, on the frozen 180 with the bench's own budget (2 x optimal + 10);
    the model-alone rows also on the second test set, and the recipe's choices on the dev set."""
    sft, grpo = out / "sft" / "final", out / "grpo" / "final"
    free, grammar = "mode=free&max_new_tokens=40", "mode=grammar&max_new_tokens=40"
    rows = [
        Run("random", "random", "floor", trials=SAMPLED_TRIALS),
        Run("random-rank", "random-rank", "floor", trials=SAMPLED_TRIALS),
        Run("lookahead-1", "lookahead:1", "floor", trials=SAMPLED_TRIALS, workers=2),
        Run("lookahead-2", "lookahead:2", "floor", trials=SAMPLED_TRIALS, workers=2),
        Run("planner", "planner:fast-downward", "floor", workers=2),
        Run("sft-free", f"hf:{sft}?{free}", "model", workers=2),
        Run("sft-grammar", f"hf:{sft}?{grammar}", "model", workers=2),
        Run("grpo-free", f"hf:{grpo}?{free}", "model", workers=2),
        Run("grpo-grammar", f"hf:{grpo}?{grammar}", "model", workers=2),
        Run("sft-rank", f"hf:{sft}?mode=rank", "verifier", workers=2),
        Run("grpo-rank", f"hf:{grpo}?mode=rank", "verifier", workers=2),
        Run("grpo-feedback", f"hf:{grpo}?mode=feedback&k=3&max_new_tokens=40", "verifier", workers=2),
    ]
    for name in ("sft-free", "grpo-free", "grpo-grammar"):
        base = next(r for r in rows if r.name == name)
        rows.append(dataclasses.replace(base, name=f"{name}@test2", tasks="test2"))
    for name in ("sft-free", "grpo-free"):
        base = next(r for r in rows if r.name == name)
        rows.append(dataclasses.replace(base, name=f"{name}@dev", tasks="dev"))
    return rows


#: SmolLM2-135M zero-shot (make experiment-smollm2): 3-15 s a step here, so a separate target, on all
#: 180 tasks with the same budget as every row
def smollm2_runs() -> list[Run]:
    return [Run("smollm2-free", "smollm2?mode=free&max_new_tokens=20", "model", workers=2),
            Run("smollm2-grammar", "smollm2?mode=grammar&max_new_tokens=20", "model", workers=2),
            Run("smollm2-rank", "smollm2?mode=rank&score=mean", "verifier", workers=2)]


#: at most this many tasks per cell (tests: the pipeline in miniature); None: every task of the set
TASKS_PER_CELL: int | None = None


def _tasks(which: str) -> list[str]:
    from gsr_sym.tasks.generate import CELLS
    from gsr_sym.train.splits import split_ids

    ids = split_ids(which)
    if TASKS_PER_CELL is None:
        return ids
    return [t for cell in CELLS for t in [i for i in ids if i.rsplit("-", 1)[0] == cell][:TASKS_PER_CELL]]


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


def data_plan(template: str = TEMPLATE) -> "Any":
    from gsr_sym.data import SetPlan

    return SetPlan(samples=DATA_SCENES * DATA_PER_SCENE, seed=0, per_scene=DATA_PER_SCENE, kinds=("planning",),
                   variants=1, prompt=template, orders="shuffled", reorders=REORDERS)


def focus_plan(template: str = TEMPLATE) -> "Any":
    from gsr_sym.data import SetPlan

    return SetPlan(samples=FOCUS_SCENES * DATA_PER_SCENE, seed=1, per_scene=DATA_PER_SCENE, kinds=("planning",),
                   variants=1, prompt=template, cells=FOCUS_CELLS, orders="shuffled", reorders=REORDERS)


#: the data folders of a run, by plan
DATA_FOLDERS = {"data": data_plan, "data-focus": focus_plan}


def stage_data(out: Path, workers: int = 2, template: str = TEMPLATE) -> None:
    from gsr_sym.data import run

    for name, plan in DATA_FOLDERS.items():
        run(out / name, plan(template), workers=workers, progress=False)


def _folders(out: Path) -> tuple[str, ...]:
    return tuple(str(out / name) for name in DATA_FOLDERS)


def stage_sft(out: Path, config: str, template: str | None = None) -> None:
    from gsr_sym.train.config import load_sft
    from gsr_sym.train.sft import run_sft

    if not (out / "sft" / "final" / "gsr_policy.json").is_file():
        cfg = load_sft(config, out=str(out / "sft"))
        cfg = dataclasses.replace(cfg, data=dataclasses.replace(cfg.data, folders=_folders(out)))
        run_sft(dataclasses.replace(cfg, template=template) if template else cfg)


def stage_grpo(out: Path, config: str) -> None:
    from gsr_sym.train.config import load_grpo
    from gsr_sym.train.grpo import run_grpo

    if not (out / "grpo" / "final" / "gsr_policy.json").is_file():
        cfg = load_grpo(config, out=str(out / "grpo"), init=str(out / "sft" / "final"))
        run_grpo(dataclasses.replace(cfg, data=dataclasses.replace(cfg.data, folders=_folders(out))))


def stage_eval(out: Path, only: Sequence[str] = (), max_workers: int | None = None,
               extra: Sequence[Run] = ()) -> None:
    from gsr_sym.policy.registry import make_policy
    from gsr_sym.bench.runner import run_bench

    for r in [*runs(out), *extra]:
        if only and r.name not in only:
            continue
        folder = out / "bench" / r.name
        if (folder / "summary.json").is_file():
            continue
        _log(f"eval {r.name}: {r.policy} on {r.tasks} × {r.trials}")
        t0 = time.perf_counter()
        folder.mkdir(parents=True, exist_ok=True)
        pol = make_policy(r.policy)
        settings = pol.settings() if hasattr(pol, "settings") else {"spec": r.policy}
        write_atomic(folder / "generation.json", json.dumps(
            settings | {"base_seed": 0, "tasks": r.tasks, "trials": r.trials, "kind": r.kind}, indent=1) + "\n")
        workers = min(r.workers, max_workers) if max_workers else r.workers
        run_bench(r.policy, _tasks(r.tasks), trials=r.trials, out=folder, workers=workers, progress=False)
        write_atomic(folder / "time.json", json.dumps({"seconds": round(time.perf_counter() - t0, 1)}) + "\n")


def _interval(xs: Sequence[float]) -> float:
    """1.96 standard errors of the mean (0 for fewer than two values)."""
    return 1.96 * statistics.stdev(xs) / len(xs) ** 0.5 if len(xs) > 1 else 0.0


def cell_stats(folder: Path) -> dict[str, dict[str, float]]:
    """Per cell: TP and its 95 % interval over the episodes, success, invalid-action rate (rejected
    steps / steps), episodes and tasks of a bench folder."""
    from gsr_sym.tasks.generate import CELLS

    eps = [json.loads(line) for line in (folder / "episodes.jsonl").read_text(encoding="utf-8").splitlines()]
    out = {}
    for cell in CELLS:
        es = [e for e in eps if e["cell"] == cell]
        if not es:
            continue
        steps = [rep for e in es for rep in e["reports"]]
        tps = [e["progress"] for e in es]
        out[cell] = {"tp": statistics.fmean(tps), "ci": _interval(tps),
                     "success": statistics.fmean(1.0 if e["success"] else 0.0 for e in es),
                     "invalid": statistics.fmean(0.0 if s["valid"] else 1.0 for s in steps) if steps else 0.0,
                     "episodes": len(es), "tasks": len({e["task"] for e in es})}
    return out


# -- provenance: the commit, each stage's time and the checkpoints' hashes ----------------------------

def _commit() -> dict[str, Any]:
    import subprocess

    root = Path(__file__).resolve().parents[2]
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=root, capture_output=True, text=True, timeout=10)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                               capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return {"commit": None, "dirty": None}
    return {"commit": head.stdout.strip() or None, "dirty": bool(dirty.stdout.strip()) if dirty.returncode == 0 else None}


def checkpoint_hash(folder: Path) -> str | None:
    """sha256 over a checkpoint folder's files (names and bytes, sorted), or None when absent."""
    import hashlib

    if not folder.is_dir():
        return None
    h = hashlib.sha256()
    for f in sorted(p for p in folder.rglob("*") if p.is_file()):
        h.update(str(f.relative_to(folder)).encode() + b"\0")
        with open(f, "rb") as fh:
            for chunk in iter(lambda: fh.read(1 << 20), b""):
                h.update(chunk)
    return h.hexdigest()


def _provenance_path(out: Path) -> Path:
    return out / "provenance.json"


def read_provenance(out: Path) -> dict[str, Any]:
    p = _provenance_path(out)
    return json.loads(p.read_text(encoding="utf-8")) if p.is_file() else {"stages": {}}


def record_stage(out: Path, stage: str, seconds: float, *, skipped: bool) -> None:
    """Add a stage's time (or that it was found done) to ``provenance.json``, with the commit it ran at."""
    prov = read_provenance(out)
    entry = prov["stages"].setdefault(stage, {"seconds": 0.0, "runs": []})
    entry["seconds"] = round(entry["seconds"] + seconds, 1)
    entry["runs"].append({**_commit(), "seconds": round(seconds, 1), "skipped": skipped,
                          "at": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())})
    prov["checkpoints"] = {name: checkpoint_hash(out / name / "final") for name in ("sft", "grpo")}
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(_provenance_path(out), json.dumps(prov, indent=1) + "\n")


def _stage_done(out: Path, stage: str) -> bool:
    if stage == "data":
        return all((out / n / "manifest.json").is_file() for n in DATA_FOLDERS)
    if stage in ("sft", "grpo"):
        return (out / stage / "final" / "gsr_policy.json").is_file()
    return False


# -- the table ------------------------------------------------------------------------------------

def _row(name: str, res: dict[str, Any], cells: Sequence[str]) -> str:
    cs = res["cells"]
    vals = [f"{cs[c]['tp']:.2f} ± {cs[c]['ci']:.2f}" if c in cs else "–" for c in cells]
    n = sum(c["tasks"] for c in cs.values())
    return f"| {name} | {res['trials']} | {n} | " + " | ".join(vals) + " |"


def stage_table(out: Path, extra: Sequence[Run] = ()) -> str:
    from gsr_sym.tasks.generate import CELLS

    results: dict[str, Any] = {}
    for r in [*runs(out), *extra]:
        folder = out / "bench" / r.name
        if (folder / "episodes.jsonl").is_file():
            results[r.name] = {"policy": r.policy, "kind": r.kind, "tasks": r.tasks, "trials": r.trials,
                               "cells": cell_stats(folder)}
    head = "| row | trials | tasks | " + " | ".join(CELLS) + " |"
    rule = "|---|---:|---:|" + "---:|" * len(CELLS)
    prov = read_provenance(out)
    commits = sorted({x.get("commit") or "?" for st in prov["stages"].values() for x in st["runs"]})
    lines = ["# GSR-Bench: the trained model, the model-free floors and the paper's GSR-8B", "",
             "TP per cell ± the 95 % interval over the episodes (1.96 standard errors), every row with the bench's "
             "step budget (2 × the task's optimal plan length + 10). Greedy decoding and the planner are "
             f"deterministic (1 trial); sampled rows: {SAMPLED_TRIALS} seeds.", ""]
    for kind, what in KINDS.items():
        for tasks in ("frozen", "test2", "dev"):
            names = [n for n, v in results.items() if v["kind"] == kind and v["tasks"] == tasks]
            if not names:
                continue
            label = {"frozen": "the frozen 180", "test2": "the second test set (generated seeds 200+)",
                     "dev": "the dev set (generated seeds 100+; the recipe's choices)"}[tasks]
            lines += [f"## {what[0].upper() + what[1:]}: {label}", "", head, rule]
            lines += [_row(n.split("@")[0], results[n], CELLS) for n in names]
            if kind == "model" and tasks == "frozen":
                for m in ("table", "text"):
                    used = " (used)" if m == GCG_MAPPING else ""
                    lines.append(f"| GSR-8B (paper), GCG by the {m} mapping{used} | | | "
                                 + " | ".join(f"{paper(c, m):.3f}" for c in CELLS) + " |")
            lines.append("")
    model_rows = [n for n, v in results.items() if v["kind"] == "model" and v["tasks"] == "frozen"]
    if model_rows:
        lines += [f"Gap of the model-alone rows to GSR-8B (TP, negative = below; GCG by the {GCG_MAPPING} "
                  "mapping, the other in brackets):", "", "| cell | " + " | ".join(model_rows) + " |",
                  "|---|" + "---:|" * len(model_rows)]
        for cell in CELLS:
            vals = []
            for n in model_rows:
                c = results[n]["cells"].get(cell)
                if c is None:
                    vals.append("–")
                    continue
                gap = f"{c['tp'] - paper(cell):+.3f}"
                if cell.startswith("gcg-"):
                    other = "text" if GCG_MAPPING == "table" else "table"
                    gap += f" ({c['tp'] - paper(cell, other):+.3f})"
                vals.append(gap)
            lines.append(f"| {cell} | " + " | ".join(vals) + " |")
        lines.append("")
    grpo_eval = out / "grpo" / "eval.json"
    if grpo_eval.is_file():
        ev = json.loads(grpo_eval.read_text(encoding="utf-8"))
        if "before" in ev and "after" in ev:
            lines += ["Mean R_total on held-out prompts (sampled at temperature 1 / greedy):", "",
                      "| checkpoint | sampled R_total | greedy R_total | sampled exact |", "|---|---:|---:|---:|",
                      f"| SFT | {ev['before']['sampled_total']:.3f} | {ev['before']['greedy_total']:.3f} | "
                      f"{ev['before']['sampled_exact']:.3f} |",
                      f"| SFT + GRPO | {ev['after']['sampled_total']:.3f} | {ev['after']['greedy_total']:.3f} | "
                      f"{ev['after']['sampled_exact']:.3f} |", ""]
    lines += ["## Provenance", "", f"- commit(s): {', '.join(commits) or 'unknown'}"
              + (" (a stage ran with uncommitted changes)" if any(x.get("dirty") for st in prov["stages"].values()
                                                                     for x in st["runs"]) else ""),
              *(f"- checkpoint {k}: sha256 {v}" for k, v in prov.get("checkpoints", {}).items() if v)]
    for st, e in prov["stages"].items():
        reused = [x for x in e["runs"] if x["skipped"]]
        lines.append(f"- stage {st}: {e['seconds']:.0f} s" + (" (found done in a later invocation)" if reused else ""))
    text = "\n".join(lines) + "\n"
    from gsr_sym.train.plots import plot_grpo, plot_sft

    if (out / "sft" / "log.jsonl").is_file():
        plot_sft(out / "sft", out / "training-sft.png")
    if (out / "grpo" / "log.jsonl").is_file():
        plot_grpo(out / "grpo", out / "training-grpo.png")
    write_atomic(out / "table.md", text)
    write_atomic(out / "results.json", json.dumps({"runs": results, "paper_gsr8b": PAPER_GSR8B,
                                                   "gcg_mappings": GCG_MAPPINGS, "gcg_mapping": GCG_MAPPING,
                                                   "provenance": prov}, indent=1) + "\n")
    return text


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m gsr_sym.train.experiment", description=__doc__.splitlines()[0])
    p.add_argument("--out", default="results/experiment")
    p.add_argument("--only", nargs="*", default=(), help=f"stages ({', '.join(STAGES)}) or eval run names")
    p.add_argument("--sft-config", default="configs/cpu-sft.toml")
    p.add_argument("--grpo-config", default="configs/cpu-grpo.toml")
    p.add_argument("--workers", type=int, default=None,
                   help="at most this many processes per stage (data and GSR-Bench runs; default: each its own)")
    p.add_argument("--template", default=TEMPLATE,
                   help=f"the samples' and the model's prompt template (default {TEMPLATE}; an ablation: fused)")
    p.add_argument("--smollm2", action="store_true", help="also the SmolLM2-135M zero-shot rows (slow: make experiment-smollm2)")
    args = p.parse_args(argv)
    out = Path(args.out)
    only = set(args.only)
    extra = smollm2_runs() if args.smollm2 else []
    run_names = {r.name for r in [*runs(out), *extra]}
    evals = sorted(only & run_names)
    if args.smollm2 and not only:
        evals = [r.name for r in extra]
        only = set(evals) | {"table"}
    stages = [s for s in STAGES if not only or s in only or (s == "eval" and evals)]
    t0 = time.perf_counter()
    for s in stages:
        _log(f"stage {s}")
        t = time.perf_counter()
        done = _stage_done(out, s)
        if s == "data":
            stage_data(out, **({"workers": args.workers} if args.workers else {}), template=args.template)
        elif s == "sft":
            stage_sft(out, args.sft_config, args.template)
        elif s == "grpo":
            stage_grpo(out, args.grpo_config)
        elif s == "eval":
            stage_eval(out, evals, args.workers, extra)
        if s != "table":
            record_stage(out, s, time.perf_counter() - t, skipped=done)
        else:
            print(stage_table(out, extra))
    _log(f"done in {time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
