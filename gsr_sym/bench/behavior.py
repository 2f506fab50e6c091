"""A BEHAVIOR suite for the bench: the activities of the installed ``bddl`` package
(:mod:`gsr_sym.tasks.behavior`) run by any bench policy, with LIBERO's tables.

- :func:`run_behavior` writes ``episodes.jsonl``, ``summary.json`` and ``table.md`` (the columns of
  :mod:`gsr_sym.bench.libero`: TP, success, mean steps per cell and noise), and ``refused.json``: every
  activity that is not a task, with the reason;
- :func:`measure` is the import figure of docs/import.md: per activity, imported with the goal as
  written, planned (Fast Downward) and verified, or the named reason it is not
  (``python -m gsr_sym.bench.behavior`` prints it).

Symbolic only: no simulator.  Each episode's seed is the instance's (:func:`~gsr_sym.tasks.behavior.instance_seed`)
plus the trial.
"""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path
from typing import Any, Sequence

from gsr_sym.bench.libero import summarize as _libero_summary
from gsr_sym.bench.libero import write_run
from gsr_sym.env import make_libero as make
from gsr_sym.tasks.behavior import BehaviorTask, Refused, load_tasks


def run_episode(task: BehaviorTask, trial: int, noise: float, policy: str, max_steps: int | None = None):
    """One episode of a bench policy on a BEHAVIOR task (seed: the instance's plus the trial)."""
    from gsr_sym.bench.episode import run_task

    return run_task(task, policy, trial=trial, noise=noise, base_seed=task.seed, max_steps=max_steps)


def summarize(episodes: Sequence[Any], settings: dict[str, Any]) -> dict[str, Any]:
    """Per (cell, noise): TP, success rate, mean steps (the LIBERO summary's keys)."""
    return _libero_summary(episodes, settings)


def markdown_table(summary: dict[str, Any]) -> str:
    s = summary["settings"]
    lines = [f"# BEHAVIOR-1K (symbolic, {s.get('domain', 'household')} domain): {s['policy']}", "",
             f"{s['tasks']} tasks × {s['trials']} trial(s), a seed per activity instance; "
             f"{s.get('refused', 0)} activit{'y' if s.get('refused', 0) == 1 else 'ies'} not a task "
             f"({', '.join(f'{k} {v}' for k, v in sorted(s.get('refused_by', {}).items())) or 'none'}; "
             "see refused.json).", "",
             "| level | noise | TP | success | mean steps | episodes |", "|---|---:|---:|---:|---:|---:|"]
    for c in summary["cells"].values():
        lines.append(f"| {c['cell'].upper()} | {c['noise']:g} | {c['tp']:.3f} | {c['success_rate']:.3f} "
                     f"| {c['mean_steps']:.1f} | {c['episodes']} |")
    return "\n".join(lines) + "\n"


def run_behavior(policy: str, *, trials: int = 1, noise: Sequence[float] = (0.0,), out: str | Path = "results/behavior",
                 max_steps: int | None = None, files: Sequence[str | Path] | None = None,
                 tasks: Sequence[BehaviorTask] | None = None, refused: Sequence[Refused] = ()) -> dict[str, Any]:
    """Run ``policy`` on every BEHAVIOR task (default: every activity's ``problem0.bddl``)."""
    from gsr_sym._io import write_atomic
    from gsr_sym.errors import InputError

    if tasks is None:
        todo, refused = load_tasks(list(files) if files is not None else None)
    else:
        todo = list(tasks)
    if not todo and not refused:
        raise InputError("no BEHAVIOR activities: install BEHAVIOR's BDDL library (pip install bddl)",
                         where="bench --suite behavior")
    by = Counter(r.kind for r in refused)
    settings = {"policy": policy, "suite": "behavior", "trials": trials, "noise": list(noise), "tasks": len(todo),
                "max_steps": max_steps, "refused": len(refused), "refused_by": dict(by), "domain": "household"}
    episodes = [run_episode(t, k, r, policy, max_steps) for r in noise for t in todo for k in range(trials)]
    summary = write_run(out, episodes, summarize(episodes, settings), markdown_table)
    write_atomic(Path(out) / "refused.json", json.dumps([{"file": r.file, "kind": r.kind, "why": r.why} for r in refused],
                                                  indent=1) + "\n")
    return summary


# -- the import figure ----------------------------------------------------------------------------


def check_file(path: str | Path, *, timeout: float = 60.0) -> dict[str, Any]:
    """One activity: ``status`` is ``ok`` (goal as written, planned, verified) or the stage that
    stopped it (``weakened``, ``empty``, ``error``, ``compile``, ``unsolvable``, ``timeout``, ``verify``)
    with ``why``."""
    from gsr_sym.diagnose import diagnose
    from gsr_sym.errors import GsrError
    from gsr_sym.planning import solve
    from gsr_sym.tasks.behavior import import_file
    from gsr_sym.verify import Verifier

    got = import_file(path)
    if isinstance(got, Refused):
        return {"file": str(path), "status": got.kind, "why": got.why}
    try:
        problem = got.problem()
    except GsrError as exc:
        return {"file": str(path), "status": "compile", "why": str(exc)}
    found = diagnose(problem)
    if found.unreachable:
        return {"file": str(path), "status": "unsolvable", "why": found.message}
    try:
        res = solve(problem, "fast-downward", timeout=timeout)
    except GsrError as exc:
        return {"file": str(path), "status": "unsolvable", "why": str(exc)}
    if not res.solved:
        return {"file": str(path), "status": "timeout" if res.status == "timeout" else "unsolvable",
                "why": found.message or res.message or res.status}
    report = Verifier(problem).verify([*res.commands, "END"])
    if not report.success:
        return {"file": str(path), "status": "verify", "why": "the planner's plan does not verify"}
    return {"file": str(path), "status": "ok", "why": "", "length": res.length}


def measure(files: Sequence[str | Path] | None = None, *, timeout: float = 60.0, progress=None) -> dict[str, Any]:
    """Every activity through :func:`check_file`; the counts by status (``progress(row)`` after each)."""
    from gsr_sym.bddl.knowledge import activity_files

    paths = list(files) if files is not None else activity_files()
    rows = []
    for p in paths:
        rows.append(check_file(p, timeout=timeout))
        if progress is not None:
            progress(rows[-1])
    counts = Counter(r["status"] for r in rows)
    return {"activities": len(rows), "ok": counts.get("ok", 0), "by_status": dict(sorted(counts.items())),
            "rows": rows}


def main(argv: Sequence[str] | None = None) -> int:  # pragma: no cover - the measurement of docs/import.md
    import argparse

    p = argparse.ArgumentParser(prog="python -m gsr_sym.bench.behavior",
                                description="import, plan and verify every BEHAVIOR-1K activity of the bddl package")
    p.add_argument("--timeout", type=float, default=60.0)
    p.add_argument("--out", help="write every row as JSON here")
    p.add_argument("--progress", action="store_true", help="print each activity's status on stderr")
    p.add_argument("files", nargs="*")
    args = p.parse_args(argv)
    import sys

    def show(row: dict[str, Any]) -> None:
        print(f"{Path(row['file']).parent.name}: {row['status']} {row['why'][:300]}", file=sys.stderr, flush=True)

    m = measure(args.files or None, timeout=args.timeout, progress=show if args.progress else None)
    if args.out:
        Path(args.out).write_text(json.dumps(m, indent=1) + "\n")
    n = m["activities"]
    print(f"{n} activities: {m['ok']} import with the goal as written, plan and verify "
          f"({100 * m['ok'] / max(n, 1):.1f} %)")
    for k, v in m["by_status"].items():
        print(f"  {k:<11} {v}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())


__all__ = ["check_file", "make", "markdown_table", "measure", "run_behavior", "run_episode", "summarize"]
