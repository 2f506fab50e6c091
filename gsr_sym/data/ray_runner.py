"""Run ``gsr-sym datagen`` shards as Ray tasks (``pip install ray``).

Each shard is one Ray task.  A task makes its shard in a scratch folder on whatever node
runs it and returns the bytes; the driver writes them into ``out`` atomically, so the
cluster needs no shared file system.  Shards already done in ``out`` are skipped (resume),
and the manifest is written at the end, exactly as a local run writes it.

    import ray
    from gsr_sym.data import SetPlan
    from gsr_sym.data.ray_runner import run_on_ray

    ray.init(address="auto")               # or ray.init() for a local instance
    run_on_ray("data/manip-cognition", SetPlan(samples=1_600_000, seed=0))
"""

from __future__ import annotations

import json
import tempfile
from pathlib import Path
from typing import Any

from gsr_sym._io import write_atomic
from gsr_sym.data.shards import SetPlan, finalize, make_shard, meta_path, pending, prepare, shard_path


def _shard_bytes(plan: SetPlan, i: int) -> tuple[bytes, str]:
    with tempfile.TemporaryDirectory(prefix="gsr-sym-datagen-") as tmp:
        prepare(tmp, plan)
        make_shard(tmp, plan, i)
        return shard_path(Path(tmp), i).read_bytes(), meta_path(Path(tmp), i).read_text(encoding="utf-8")


def run_on_ray(out: str | Path, plan: SetPlan, *, num_cpus: float = 1.0) -> dict[str, Any] | None:
    """Make every missing shard of ``plan`` as a Ray task; returns the manifest."""
    import ray

    if not ray.is_initialized():
        ray.init()
    out = prepare(out, plan)
    remote = ray.remote(num_cpus=num_cpus)(_shard_bytes)
    refs = {remote.remote(plan, i): i for i in pending(out, plan)}
    while refs:
        done, _ = ray.wait(list(refs), num_returns=1)
        for ref in done:
            i = refs.pop(ref)
            data, meta = ray.get(ref)
            write_atomic(shard_path(out, i), data)
            json.loads(meta)
            write_atomic(meta_path(out, i), meta)
    return finalize(out)
