"""One episode of any policy on any task object (a GSR-Bench task, a LIBERO import, a
:class:`~gsr_sym.tasks.scene_task.SceneTask` from a task source of your own).

>>> from gsr_sym.bench.episode import run_task
>>> from gsr_sym.tasks import load_task
>>> e = run_task(load_task("sod-easy-00"), "planner:pyperplan")
>>> e.success, e.progress
(True, 1.0)
"""

from __future__ import annotations

from typing import Any

from gsr_sym.bench.runner import Episode


def run_task(task: Any, policy: str, *, trial: int = 0, noise: float = 0.0, base_seed: int = 0,
             max_steps: int | None = None, optimal_length: int | None = None) -> Episode:
    """Run the policy ``policy`` (a spec of :func:`gsr_sym.policy.registry.make_policy`) on
    ``task`` in the symbolic environment until it ends or runs out of steps."""
    from gsr_sym.env.gym_env import GSREnv
    from gsr_sym.policy.registry import make_policy

    env = GSREnv(task, noise=noise, max_steps=max_steps, optimal_length=optimal_length)
    pol = make_policy(policy, seed=base_seed + trial)
    obs, info = env.reset(seed=base_seed + trial)
    pol.reset(env.task, obs, info)
    reports = []
    while True:
        obs, _, terminated, truncated, info = env.step(pol.act(obs, info))
        reports.append(info["report"])
        if terminated or truncated:
            break
    return Episode(task.id, task.cell, trial, noise, policy, info["progress"], info["success"], info["steps"],
                   terminated, getattr(pol, "replans", None), tuple(reports))


__all__ = ["run_task"]
