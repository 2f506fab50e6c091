"""The GSR-Bench runner: run a policy on tasks x trials x noise rates, in worker processes.

Writes a results folder::

    episodes.jsonl   one line per episode, every step's verifier report (sorted by noise, task, trial)
    summary.json     per cell and noise: Task Progress, success rate, mean steps; the run's settings
    table.md         TP, success rate and mean steps per cell (suite x level), one table per noise rate;
                     with several noise rates also the paper's robustness table (suite x noise x level)
    tp.png           a bar chart of TP per cell (one bar group per suite, one bar per level)

An episode runs ``env.reset(seed=base_seed + trial)`` and the policy until
END or the step budget.  Task Progress of an episode is its progress when it
ends; success means the goal holds then.  Re-running with the same seeds
gives the same numbers.  Finished episodes are appended to
``episodes.partial.jsonl`` as they come, so an interrupted run resumes where
it stopped (``resume=True``, the default); a finished run removes it (its episodes are all in
``episodes.jsonl``, which a rerun with the same settings resumes from).  Every file read back
(settings, episodes) goes through the bounded reader, and a line that does not read back (cut
by an interrupt, or edited) is run again.
"""

from __future__ import annotations

import json
import os
import statistics
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gsr_sym._io import write_atomic
from gsr_sym.tasks.generate import CELLS, LEVELS, SUITES

_SUITE_TITLE = {"sod": "Task-SOD", "sas": "Task-SAS", "gcg": "Task-GCG"}


@dataclass(frozen=True, slots=True)
class Episode:
    task: str
    cell: str
    trial: int
    noise: float
    policy: str
    progress: float
    success: bool
    steps: int
    ended: bool
    replans: int | None
    reports: tuple[dict, ...]

    def key(self) -> tuple[float, str, int]:
        return (self.noise, self.task, self.trial)

    def to_dict(self) -> dict[str, Any]:
        return {"task": self.task, "cell": self.cell, "trial": self.trial, "noise": self.noise, "policy": self.policy,
                "progress": self.progress, "success": self.success, "steps": self.steps, "ended": self.ended,
                "replans": self.replans, "reports": list(self.reports)}

    @staticmethod
    def from_dict(d: dict[str, Any]) -> "Episode":
        return Episode(d["task"], d["cell"], d["trial"], d["noise"], d["policy"], d["progress"], d["success"],
                       d["steps"], d["ended"], d.get("replans"), tuple(d.get("reports", ())))


def run_episode(task: str, trial: int, noise: float, policy: str, base_seed: int = 0,
                max_steps: int | None = None, physics: bool = False) -> Episode:
    """One episode of ``policy`` on ``task`` (a frozen task id); ``physics=True`` executes each
    valid step in pybullet (the sim extra) and the policy observes the re-extracted graph."""
    from gsr_sym.bench import make

    if physics:
        from gsr_sym.bench import optimal_lengths
        from gsr_sym.tasks.freeze import load_task

        t = load_task(task)
        return run_physics_task(t, policy, trial=trial, noise=noise, base_seed=base_seed, max_steps=max_steps,
                                optimal_length=optimal_lengths().get(t.id))
    env = make(task, noise=noise, max_steps=max_steps)
    return _loop(env, task, policy, trial, noise, base_seed)


def run_physics_task(task: Any, policy: str, *, trial: int = 0, noise: float = 0.0, base_seed: int = 0,
                     max_steps: int | None = None, optimal_length: int | None = None) -> Episode:
    """One episode of ``policy`` on a task object (a GSR-Bench task, a LIBERO import) with every
    valid step executed in pybullet; the policy observes the re-extracted graph."""
    from gsr_sym.env.gym_env import GSREnv

    from gsr_sym.sim.errors import SimError, SimUnavailable

    env = GSREnv(task, noise=noise, max_steps=max_steps, optimal_length=optimal_length, physics=True)
    try:
        return _loop(env, task.id, policy, trial, noise, base_seed)
    except SimUnavailable:
        raise
    except SimError as exc:  # the scene has no physics model (a caddy's compartments): a failed episode
        if env._sim is not None:
            raise
        return Episode(task.id, task.cell, trial, noise, policy, 0.0, False, 0, False, None,
                       ({"physics_error": str(exc)},))
    finally:
        env.close()


def _loop(env: Any, task_id: str, policy: str, trial: int, noise: float, base_seed: int) -> Episode:
    from gsr_sym.policy.registry import make_policy

    pol = make_policy(policy, seed=base_seed + trial)
    obs, info = env.reset(seed=base_seed + trial)
    pol.reset(env.task, obs, info)
    reports = []
    ended = False
    while True:
        action = pol.act(obs, info)
        obs, _, terminated, truncated, info = env.step(action)
        reports.append(info["report"])
        if terminated or truncated:
            ended = terminated
            break
    return Episode(task_id, env.task.cell, trial, noise, policy, info["progress"], info["success"], info["steps"],
                   ended, getattr(pol, "replans", None), tuple(reports))


def _work(args: tuple) -> dict:
    return run_episode(*args).to_dict()


def run_bench(policy: str, tasks: Sequence[str], *, trials: int = 1, noise: Sequence[float] = (0.0,),
              out: str | Path = "results", workers: int | None = None, base_seed: int = 0,
              resume: bool = True, progress: bool = True, max_steps: int | None = None,
              physics: bool = False) -> dict[str, Any]:
    """Run every (noise, task, trial) episode and write the results folder; returns the summary.

    ``physics=True`` runs each episode in pybullet (see :func:`run_episode`); the settings and the
    tables say so."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    partial = out / "episodes.partial.jsonl"
    done: dict[tuple, Episode] = {}
    settings = {"policy": policy, "trials": trials, "noise": list(noise), "base_seed": base_seed,
                "tasks": len(tasks), "max_steps": max_steps}
    if physics:
        settings["physics"] = True
    settings_path = out / "settings.json"
    final = out / "episodes.jsonl"
    if os.path.lexists(partial) and (partial.is_symlink() or not partial.is_file()):
        from gsr_sym.errors import GsrError, shown

        raise GsrError("is not a regular file (a link, a FIFO or a device); remove it or use another --out",
                       where=shown(str(partial)))
    if resume and _same_settings(settings_path, settings):
        for source in (final, partial):
            for ep in _read_episodes(source):
                done[ep.key()] = ep
    with open(partial, "w", encoding="utf-8") as log:  # what is done so far, then each episode as it ends
        for ep in done.values():
            log.write(json.dumps(ep.to_dict()) + "\n")
    write_atomic(settings_path, json.dumps(settings, indent=1) + "\n")
    todo = [(t, k, r, policy, base_seed, max_steps) + ((True,) if physics else ()) for r in noise for t in tasks
            for k in range(trials) if (r, t, k) not in done]
    workers = workers or min(len(todo) or 1, os.cpu_count() or 1)
    bar = _Progress(len(todo) + len(done), len(done), enabled=progress, label=policy)
    with open(partial, "a", encoding="utf-8") as log:
        if workers <= 1:
            for args in todo:
                ep = Episode.from_dict(_work(args))
                done[ep.key()] = ep
                log.write(json.dumps(ep.to_dict()) + "\n")
                log.flush()
                bar.advance()
        else:
            with ProcessPoolExecutor(max_workers=workers) as pool:
                futures = [pool.submit(_work, a) for a in todo]
                try:
                    for f in as_completed(futures):
                        ep = Episode.from_dict(f.result())
                        done[ep.key()] = ep
                        log.write(json.dumps(ep.to_dict()) + "\n")
                        log.flush()
                        bar.advance()
                except KeyboardInterrupt:
                    for f in futures:
                        f.cancel()
                    raise
    bar.close()
    episodes = [done[k] for k in sorted(done)]
    write_atomic(final, "".join(json.dumps(e.to_dict()) + "\n" for e in episodes))
    summary = summarize(episodes, settings)
    write_atomic(out / "summary.json", json.dumps(summary, indent=1) + "\n")
    write_atomic(out / "table.md", markdown_tables(summary))
    try:
        bar_chart(summary, out / "tp.png")
    except ImportError:
        pass
    partial.unlink(missing_ok=True)  # every episode is in episodes.jsonl now
    return summary


def _same_settings(path: Path, settings: dict[str, Any]) -> bool:
    from gsr_sym._io import read_json
    from gsr_sym.errors import GsrError

    try:
        return os.path.lexists(path) and read_json(path, cap=1 << 20) == settings
    except GsrError:
        return False


def _read_episodes(path: Path) -> list[Episode]:
    """The episodes of a results file that read back whole (bounded reads; others are skipped)."""
    from gsr_sym._io import decode, iter_lines, loads_json
    from gsr_sym.errors import GsrError

    if not path.is_file():
        return []
    out = []
    try:
        for _, line in iter_lines(path):
            try:
                ep = Episode.from_dict(loads_json(decode(line, where=""), where=""))
            except (GsrError, KeyError, TypeError, ValueError, AttributeError, IndexError):
                continue  # a line cut by an interrupt
            out.append(ep)
    except GsrError:
        return out
    return out


def summarize(episodes: Sequence[Episode], settings: dict[str, Any]) -> dict[str, Any]:
    cells: dict[str, dict[str, Any]] = {}
    for noise in sorted({e.noise for e in episodes}):
        for cell in CELLS:
            eps = [e for e in episodes if e.cell == cell and e.noise == noise]
            if not eps:
                continue
            cells[f"{cell}@{noise:g}"] = {
                "cell": cell, "noise": noise, "episodes": len(eps),
                "tp": round(statistics.fmean(e.progress for e in eps), 6),
                "success_rate": round(statistics.fmean(1.0 if e.success else 0.0 for e in eps), 6),
                "mean_steps": round(statistics.fmean(e.steps for e in eps), 6),
            }
    out = {"settings": settings, "cells": cells}
    if settings.get("physics"):
        out["physics"] = physics_summary(episodes)
    return out


def physics_summary(episodes: Sequence[Episode]) -> dict[str, Any]:
    """Per cell and per failure cause: executed actions, how many succeeded, and ΔSG agreement
    (None where no step was executed)."""
    cells: dict[str, dict[str, Any]] = {}
    causes: dict[str, dict[str, Any]] = {}
    for e in episodes:
        c = cells.setdefault(e.cell, {"executed": 0, "succeeded": 0, "agreed": 0, "not_built": 0})
        for rep in e.reports:
            if isinstance(rep, dict) and rep.get("physics_error"):
                c["not_built"] += 1
                k = causes.setdefault("no_model", {"count": 0, "agreed": 0, "skills": {}})
                k["count"] += 1
                k["skills"]["build"] = k["skills"].get("build", 0) + 1
                continue
            phys = rep.get("physics") if isinstance(rep, dict) else None
            if not phys:
                continue
            ex = phys.get("execution") or {}
            c["executed"] += 1
            c["succeeded"] += bool(ex.get("success"))
            c["agreed"] += bool(phys.get("agree"))
            if not ex.get("success"):
                k = causes.setdefault(str(ex.get("cause")), {"count": 0, "agreed": 0, "skills": {}})
                k["count"] += 1
                k["agreed"] += bool(phys.get("agree"))
                sk = str(ex.get("skill"))
                k["skills"][sk] = k["skills"].get(sk, 0) + 1
    for c in cells.values():
        n = c["executed"]
        c["success_rate"] = round(c["succeeded"] / n, 6) if n else None
        c["agreement"] = round(c["agreed"] / n, 6) if n else None
    return {"cells": cells, "causes": dict(sorted(causes.items(), key=lambda kv: -kv[1]["count"]))}


def _physics_tables(phys: dict[str, Any]) -> list[str]:
    pct = lambda v: "–" if v is None else f"{v:.1%}"  # noqa: E731
    lines = ["## Physics: executed actions per cell", "",
             "| cell | executed | succeeded | ΔSG agreement | scenes not built |", "|---|---:|---:|---:|---:|"]
    order = [c for c in CELLS if c in phys["cells"]] + sorted(c for c in phys["cells"] if c not in CELLS)
    for cell in order:
        c = phys["cells"].get(cell)
        if c:
            lines.append(f"| {cell} | {c['executed']} | {pct(c['success_rate'])} | {pct(c['agreement'])} | "
                         f"{c.get('not_built', 0)} |")
    lines += ["", "## Physics: failed actions by cause", ""]
    if not phys["causes"]:
        return lines + ["No executed action failed.", ""]
    lines += ["| cause | failed actions | of which ΔSG still agreed | skills |", "|---|---:|---:|---|"]
    for cause, k in phys["causes"].items():
        sk = ", ".join(f"{s} {n}" for s, n in sorted(k["skills"].items()))
        lines.append(f"| {cause} | {k['count']} | {k['agreed']} | {sk} |")
    return lines + [""]


def markdown_tables(summary: dict[str, Any]) -> str:
    s = summary["settings"]
    cells = summary["cells"]
    noises = sorted({c["noise"] for c in cells.values()})
    lines = [f"# GSR-Bench: {s['policy']}" + (" (physics: pybullet)" if s.get("physics") else ""), "",
             f"{s['tasks']} tasks × {s['trials']} trial(s), base seed {s['base_seed']}.", ""]
    for noise in noises:
        lines += [f"## Noise {noise:g}", "", "| suite | level | TP | success | mean steps | episodes |",
                  "|---|---|---:|---:|---:|---:|"]
        for cell in CELLS:
            c = cells.get(f"{cell}@{noise:g}")
            if c:
                suite, level = cell.split("-", 1)
                lines.append(f"| {suite.upper()} | {level} | {c['tp']:.3f} | {c['success_rate']:.3f} | "
                             f"{c['mean_steps']:.1f} | {c['episodes']} |")
        lines.append("")
    if len(noises) > 1:
        lines += ["## Robustness to perceptual noise (TP)", "", "| task type | noise | level 1 | level 2 | level 3 |",
                  "|---|---:|---:|---:|---:|"]
        for suite in SUITES:
            for noise in noises:
                vals = [cells.get(f"{suite}-{lvl}@{noise:g}") for lvl in LEVELS[suite]]
                if any(vals):
                    row = " | ".join(f"{v['tp']:.3f}" if v else "–" for v in vals)
                    lines.append(f"| {_SUITE_TITLE[suite]} | {noise:.0%} | {row} |")
        lines.append("")
    if summary.get("physics"):
        lines += _physics_tables(summary["physics"])
    return "\n".join(lines)


def bar_chart(summary: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cells = summary["cells"]
    noise = min(c["noise"] for c in cells.values())
    fig, ax = plt.subplots(figsize=(7, 3.2), dpi=120)
    width = 0.26
    for k in range(3):
        xs, ys = [], []
        for i, suite in enumerate(SUITES):
            c = cells.get(f"{suite}-{LEVELS[suite][k]}@{noise:g}")
            xs.append(i + (k - 1) * width)
            ys.append(c["tp"] if c else 0.0)
        ax.bar(xs, ys, width, label=("easy/simple", "general", "complex")[k])
    ax.set_xticks(range(3), [_SUITE_TITLE[s] for s in SUITES])
    ax.set_ylim(0, 1.3)
    ax.set_yticks([0, 0.2, 0.4, 0.6, 0.8, 1.0])
    ax.set_ylabel("Task Progress")
    ax.set_title(f"GSR-Bench — {summary['settings']['policy']} (noise {noise:g})")
    ax.legend(loc="upper center", fontsize=8, ncol=3, frameon=False)
    fig.tight_layout()
    fig.savefig(path, metadata={"Software": None})
    plt.close(fig)


class _Progress:
    """A rich progress bar when the terminal has one (and rich is installed), else silence."""

    def __init__(self, total: int, completed: int, *, enabled: bool, label: str) -> None:
        self._bar = None
        if not enabled:
            return
        try:
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TimeElapsedColumn, TimeRemainingColumn
        except ImportError:
            return
        self._bar = Progress("[bold]{task.description}", BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                             TimeRemainingColumn(), transient=False)
        self._bar.start()
        self._task = self._bar.add_task(label, total=total, completed=completed)

    def advance(self) -> None:
        if self._bar is not None:
            self._bar.advance(self._task)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.stop()
