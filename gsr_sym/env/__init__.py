"""The environment: what a policy observes and what a step does.

- :mod:`gsr_sym.env.noise` — the observation (perception noise on the true scene graph) and its
  repair into a consistent graph; :func:`observed_graph` turns a step's ``info`` into that graph;
- :mod:`gsr_sym.env.gym_env` — :class:`GSREnv`, the Gymnasium text environment (symbolic, or each
  step executed in pybullet through :mod:`gsr_sym.sim`).

>>> from gsr_sym import env
>>> e = env.make("sod-easy-00")
>>> obs, info = e.reset(seed=0)
>>> obs["instruction"]
'Pick up all cubes that have the same color as the box and put them inside the box.'

Gymnasium is imported only when an environment is made.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from gsr_sym.env.noise import Observation, observation_of, observe, observed_graph, repair

if TYPE_CHECKING:
    from gsr_sym.env.gym_env import GSREnv


def make(task: str, *, noise: float = 0.0, max_steps: int | None = None, render_mode: str | None = None,
         physics: bool = False) -> "GSREnv":
    """The environment of one frozen task, e.g. ``make("sod-easy-00")``; ``physics=True`` executes
    each step in pybullet (the sim extra, docs/physics.md)."""
    from gsr_sym.env.gym_env import GSREnv
    from gsr_sym.tasks import load_task, optimal_lengths

    t = load_task(task)
    extra = {"physics": True} if physics else {}
    return GSREnv(t, noise=noise, max_steps=max_steps, optimal_length=optimal_lengths().get(t.id),
                  render_mode=render_mode, **extra)


def make_all(suite: str | None = None, level: str | None = None, **kwargs: Any) -> list["GSREnv"]:
    """One environment per frozen task of a suite and/or level."""
    from gsr_sym.tasks import task_ids

    return [make(t, **kwargs) for t in task_ids(suite, level)]


def make_libero(task: Any, *, noise: float = 0.0, max_steps: int | None = None, physics: bool = False) -> "GSREnv":
    """The text environment of one imported LIBERO task (the GSR-Bench environment, unchanged)."""
    from gsr_sym.env.gym_env import GSREnv

    return GSREnv(task, noise=noise, max_steps=max_steps, physics=physics)


__all__ = ["Observation", "make", "make_all", "make_libero", "observation_of", "observe", "observed_graph", "repair"]
