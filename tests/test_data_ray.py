"""The Ray runner against a local Ray instance (skipped when ray is not installed)."""

from __future__ import annotations

import json

import pytest

ray = pytest.importorskip("ray")

from gsr_sym.data import SetPlan, check_folder, run  # noqa: E402
from gsr_sym.data.ray_runner import run_on_ray  # noqa: E402
from gsr_sym.data.shards import shard_path  # noqa: E402


def test_ray_run_matches_a_local_run(tmp_path):
    plan = SetPlan(samples=240, seed=3, per_scene=120, scenes_per_shard=1)
    local = run(tmp_path / "local", plan)
    ray.init(num_cpus=2, include_dashboard=False, ignore_reinit_error=True)
    try:
        manifest = run_on_ray(tmp_path / "ray", plan)
    finally:
        ray.shutdown()
    assert manifest["content_hash"] == local["content_hash"]
    for i in range(plan.shards):
        assert shard_path(tmp_path / "ray", i).read_bytes() == shard_path(tmp_path / "local", i).read_bytes()
    assert check_folder(tmp_path / "ray").ok
    assert json.loads((tmp_path / "ray" / "manifest.json").read_text())["samples"] == 240
