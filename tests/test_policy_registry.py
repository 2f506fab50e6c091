"""The policy registry (one place the bench looks policies up) and the model-free floors over the
rank candidates."""

from __future__ import annotations

import pytest

from gsr_sym.bench.episode import run_task
from gsr_sym.policy.floors import Lookahead, RandomRank
from gsr_sym.policy.registry import POLICIES, PolicyError, make_policy, register_policy
from gsr_sym.tasks import load_task


def test_every_built_in_kind_is_in_the_registry():
    assert {"planner", "random", "replay", "random-rank", "lookahead", "hf", "smollm2", "openai"} <= set(POLICIES)
    assert isinstance(make_policy("random-rank", seed=3), RandomRank)
    assert make_policy("lookahead:2").depth == 2


def test_an_unknown_kind_names_the_known_ones():
    with pytest.raises(PolicyError, match=r"unknown policy 'lookahed:2'.*did you mean 'lookahead'.*lookahead:1\|2"):
        make_policy("lookahed:2")
    with pytest.raises(Exception, match="depth of 1 or 2"):
        make_policy("lookahead:3")


def test_register_refuses_a_taken_or_odd_kind():
    with pytest.raises(PolicyError, match="taken"):
        register_policy("planner", lambda arg, seed: None)
    with pytest.raises(PolicyError, match="plain name"):
        register_policy("a b", lambda arg, seed: None)


def test_a_registered_kind_gets_its_argument_and_seed():
    got = []

    class Echo:
        def reset(self, task, observation, info):
            pass

        def act(self, observation, info):
            return "END"

    kind = "echo-test"
    try:
        register_policy(kind, lambda arg, seed: got.append((arg, seed)) or Echo())
        e = run_task(load_task("sod-easy-00"), f"{kind}:xyz", trial=2, base_seed=10)
        assert got == [("xyz", 12)] and e.steps == 1 and not e.success
    finally:
        POLICIES.pop(kind, None)


def test_the_floors_choose_only_among_rank_candidates():
    """Every step the floors take is one the verifier executes (no invalid step), and a
    two-step lookahead solves a task a one-step one cannot finish (sod-complex-03: the first
    step of the plan gains no progress)."""
    task = load_task("sod-complex-03")
    for spec in ("random-rank", "lookahead:1", "lookahead:2"):
        e = run_task(task, spec, max_steps=12)
        assert all(r["valid"] for r in e.reports), spec
    assert run_task(task, "lookahead:2", max_steps=12).success
    assert not run_task(task, "lookahead:1", max_steps=12).success


def test_random_rank_is_deterministic_per_seed():
    task = load_task("gcg-simple-00")
    a = run_task(task, "random-rank", trial=1, max_steps=10)
    b = run_task(task, "random-rank", trial=1, max_steps=10)
    assert [r["command"] for r in a.reports] == [r["command"] for r in b.reports]
    assert isinstance(Lookahead(1), Lookahead)
