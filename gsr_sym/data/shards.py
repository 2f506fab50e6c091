"""Shards: the plan of a set, writing each shard atomically, resuming, the manifest.

Layout of an output folder::

    DIR/config.json                     samples, seed, samples per scene, generator version
    DIR/shards/part-00000.jsonl         one sample per line (chat ``messages`` + columns)
    DIR/shards/part-00000.meta.json     its counts, ids, scenes and sha256 (written after the shard)
    DIR/manifest.json                   counts per kind / cell / split, seeds, content hash
    DIR/.plans/                         the Fast Downward plan cache (by problem text)

A shard is ``SCENES_PER_SHARD`` consecutive scenes and depends only on (seed, shard index,
set size): any machine can make any shard, and a shard whose meta file exists and whose
hash matches is done (a rerun skips it).  The split (90/5/5) is by scene content hash, so
one scene's samples are all in one split.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import time
from collections import Counter
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from gsr_sym._io import write_atomic
from gsr_sym.data.augment import END_STATES, GROUNDING_TEMPLATES, NAMINGS, PHRASINGS, SHUFFLES
from gsr_sym.data.generate import FACTORS, GENERATOR_VERSION, SAMPLES_PER_SCENE, SHARES, scene_samples
from gsr_sym.data.trajectories import FIRST_SEED, ORDERS, SEED_STRIDE, PlanCache
from gsr_sym.errors import GsrError, shown

SCENES_PER_SHARD = 8


class DataError(GsrError):
    pass


@dataclass(frozen=True, slots=True)
class SetPlan:
    """What a set is: ``samples`` in total from dataset seed ``seed``."""

    samples: int
    seed: int = 0
    per_scene: int = SAMPLES_PER_SCENE
    scenes_per_shard: int = SCENES_PER_SHARD
    intermediate: bool = True
    version: str = GENERATOR_VERSION
    #: only these sample kinds (empty: all six, in their shares)
    kinds: tuple[str, ...] = ()
    #: augmentation variants per base sample (0: all of the paper's factors)
    variants: int = 0
    #: planning samples in a policy template's form ("compact"; "": the engine's own prompt)
    prompt: str = ""
    #: scenes of these GSR-Bench cells only, in turn (empty: all nine)
    cells: tuple[str, ...] = ()
    #: how a plan's other orders are found: "swaps" (two blocks of an accepted order swapped) or
    #: "shuffled" (its runs of pick/place pairs in random orders first: docs/data.md#trajectories)
    orders: str = "swaps"
    #: at most this many other orders of each plan
    reorders: int = 3

    def __post_init__(self) -> None:
        for name, lo, hi in (("samples", 1, 10**10), ("seed", -2**62, 2**62), ("per_scene", 1, 10**7),
                             ("scenes_per_shard", 1, 10**7), ("variants", 0, 10**4), ("reorders", 0, 64)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                raise DataError(f"{name} must be a whole number from {lo} to {hi}, got {shown(repr(v), 60)}",
                                where=name)
        if not isinstance(self.intermediate, bool):
            raise DataError(f"intermediate must be true or false, got {shown(repr(self.intermediate), 60)}",
                            where="intermediate")
        for name in ("version", "prompt", "orders"):
            if not isinstance(getattr(self, name), str):
                raise DataError(f"{name} must be a string, got {shown(repr(getattr(self, name)), 60)}", where=name)
        for name in ("kinds", "cells"):
            v = getattr(self, name)
            if isinstance(v, str) or not isinstance(v, (list, tuple)) or not all(isinstance(x, str) for x in v):
                raise DataError(f"{name} must be a list of names, got {shown(repr(v), 60)}", where=name)
        object.__setattr__(self, "kinds", tuple(self.kinds))
        object.__setattr__(self, "cells", tuple(self.cells))
        from gsr_sym.tasks.generate import CELLS
        from gsr_sym.data.samples import KINDS

        unknown = [c for c in self.cells if c not in CELLS]
        if unknown:
            raise DataError(f"unknown cell '{unknown[0]}'; known: {', '.join(CELLS)}", where="cells")

        bad = [k for k in self.kinds if k not in KINDS]
        if bad:
            raise DataError(f"unknown sample kind '{bad[0]}'; known: {', '.join(KINDS)}", where="kinds")
        if self.variants < 0:
            raise DataError("variants must be >= 0", where="variants")
        if not 0 <= self.reorders <= 64:
            raise DataError(f"reorders must be 0 … 64, got {self.reorders}", where="reorders")
        if self.orders not in ORDERS:
            raise DataError(f"orders must be one of {', '.join(ORDERS)}, got '{shown(str(self.orders))}'",
                            where="orders")
        if self.prompt:  # an unknown template is refused here, before any folder is made
            from gsr_sym.data.samples import LabelError, prompt_template

            try:
                prompt_template(self.prompt)
            except LabelError as exc:
                raise DataError(exc.message.removeprefix("template: "), where="prompt") from None

    def to_dict(self) -> dict[str, Any]:
        """The plan as config.json holds it; the options added later appear only when set, so an
        existing set's config.json (and manifest) stays byte-identical."""
        d = asdict(self)
        for key, default in (("kinds", ()), ("variants", 0), ("prompt", ""), ("cells", ()), ("orders", "swaps"),
                             ("reorders", 3)):
            if d[key] == default:
                del d[key]
        for key in ("kinds", "cells"):
            if key in d:
                d[key] = list(d[key])
        return d

    @property
    def scenes(self) -> int:
        return max(1, math.ceil(self.samples / self.per_scene))

    @property
    def shards(self) -> int:
        return math.ceil(self.scenes / self.scenes_per_shard)

    def quota(self, scene: int) -> int:
        return self.per_scene if scene < self.scenes - 1 else self.samples - self.per_scene * (self.scenes - 1)

    def scene_range(self, shard: int) -> range:
        return range(shard * self.scenes_per_shard, min((shard + 1) * self.scenes_per_shard, self.scenes))


def shard_path(out: Path, i: int) -> Path:
    return out / "shards" / f"part-{i:05d}.jsonl"


def meta_path(out: Path, i: int) -> Path:
    return out / "shards" / f"part-{i:05d}.meta.json"


def prepare(out: str | Path, plan: SetPlan) -> Path:
    """Create ``out`` with its config, or check that an existing one is the same set (resume)."""
    out = Path(out)
    cfg = out / "config.json"
    text = json.dumps(plan.to_dict(), indent=1, sort_keys=True) + "\n"
    if os.path.lexists(cfg):
        from gsr_sym._io import read_json

        old = read_json(cfg, cap=1 << 20, error=DataError)
        if old != plan.to_dict():
            raise DataError(f"{out} holds another set ({old}); use a new folder or the same options",
                            where=str(cfg))
    else:
        write_atomic(cfg, text)
    return out


def load_plan(out: str | Path) -> SetPlan:
    cfg = Path(out) / "config.json"
    if not cfg.is_file():
        raise DataError("not a datagen folder (no config.json)", where=str(out))
    from gsr_sym._io import read_json

    data = read_json(cfg, cap=1 << 20, error=DataError)
    if not isinstance(data, dict):
        raise DataError(f"malformed config: expected a JSON object, got {type(data).__name__}", where=shown(str(cfg)))
    try:
        return SetPlan(**data)
    except TypeError as exc:
        raise DataError(f"malformed config: {shown(str(exc))}", where=shown(str(cfg))) from None
    except DataError as exc:
        raise DataError(f"malformed config: {exc.message}", where=f"{shown(str(cfg))}: {exc.where}") from None


def _sha(path: Path) -> str:
    h = hashlib.sha256()
    with path.open("rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()


def shard_done(out: Path, i: int) -> bool:
    m, s = meta_path(out, i), shard_path(out, i)
    if not (m.is_file() and s.is_file()):
        return False
    from gsr_sym._io import read_json

    try:
        return read_json(m, cap=64 << 20, error=DataError)["sha256"] == _sha(s)
    except (DataError, ValueError, KeyError, TypeError):
        return False


def make_shard(out: str | Path, plan: SetPlan, i: int) -> dict[str, Any]:
    """Generate shard ``i`` and write it (data first, then its meta file; both atomically)."""
    out = Path(out)
    t0 = time.perf_counter()
    cache = PlanCache(out / ".plans")
    lines: list[str] = []
    ids: list[str] = []
    seen: set[str] = set()
    scenes = []
    for s in plan.scene_range(i):
        rows, stats = scene_samples(plan.seed, s, cache, quota=plan.quota(s), intermediate=plan.intermediate,
                                    kinds=plan.kinds, variants=plan.variants, prompt=plan.prompt,
                                    cells=plan.cells, orders=plan.orders,
                                    reorders=plan.reorders)
        for r in rows:
            if r["id"] in seen:
                continue
            seen.add(r["id"])
            ids.append(r["id"])
            lines.append(json.dumps(r, ensure_ascii=False, separators=(",", ":")))
        scenes.append(asdict(stats))
    data = ("\n".join(lines) + "\n").encode() if lines else b""
    write_atomic(shard_path(out, i), data)
    counts = Counter(json.loads(x)["kind"] for x in lines)
    meta = {"shard": i, "samples": len(lines), "sha256": hashlib.sha256(data).hexdigest(), "ids": ids,
            "kinds": dict(sorted(counts.items())), "scenes": scenes, "planner_calls": cache.calls,
            "planner_seconds": round(cache.seconds, 3), "seconds": round(time.perf_counter() - t0, 3)}
    write_atomic(meta_path(out, i), json.dumps(meta) + "\n")
    return meta


def _row_counts(path: Path) -> tuple[Counter, Counter, Counter]:
    kinds, cells, splits = Counter(), Counter(), Counter()
    with path.open(encoding="utf-8") as fh:
        for line in fh:
            r = json.loads(line)
            kinds[r["kind"]] += 1
            cells[r["cell"]] += 1
            splits[r["split"]] += 1
    return kinds, cells, splits


def finalize(out: str | Path) -> dict[str, Any] | None:
    """Write ``manifest.json`` once every shard is done (None while some are missing).
    Cross-shard exact duplicates (same messages) are dropped from the later shard."""
    out = Path(out)
    plan = load_plan(out)
    if not all(shard_done(out, i) for i in range(plan.shards)):
        return None
    seen: set[str] = set()
    for i in range(plan.shards):
        meta = json.loads(meta_path(out, i).read_text(encoding="utf-8"))
        dups = [x for x in meta["ids"] if x in seen]
        if dups:  # rare: two seeds gave the same scene content and the same draws
            drop = set(dups)
            keep = [ln for ln in shard_path(out, i).read_text(encoding="utf-8").splitlines()
                    if json.loads(ln)["id"] not in drop]
            data = ("\n".join(keep) + "\n").encode() if keep else b""
            write_atomic(shard_path(out, i), data)
            meta.update(ids=[x for x in meta["ids"] if x not in drop], samples=len(keep),
                        sha256=hashlib.sha256(data).hexdigest(), duplicates_dropped=len(drop))
            write_atomic(meta_path(out, i), json.dumps(meta) + "\n")
        seen.update(meta["ids"])
    kinds, cells, splits = Counter(), Counter(), Counter()
    hashes, tasks, planner, planner_s, seconds, skipped = [], [], 0, 0.0, 0.0, []
    for i in range(plan.shards):
        meta = json.loads(meta_path(out, i).read_text(encoding="utf-8"))
        k, c, s = _row_counts(shard_path(out, i))
        kinds += k
        cells += c
        splits += s
        hashes.append(meta["sha256"])
        tasks += [sc["task"] for sc in meta["scenes"]]
        skipped += [sc["task"] for sc in meta["scenes"] if sc["skipped"]]
        planner += meta["planner_calls"]
        planner_s += meta["planner_seconds"]
        seconds += meta["seconds"]
    manifest = {
        "generator_version": plan.version, "config": plan.to_dict(), "samples": sum(kinds.values()),
        "kinds": dict(sorted(kinds.items())), "cells": dict(sorted(cells.items())),
        "splits": dict(sorted(splits.items())), "shards": plan.shards, "scenes": len(tasks),
        "scenes_skipped": skipped,
        "seeds": {"first": FIRST_SEED + plan.seed * SEED_STRIDE, "stride_per_dataset_seed": SEED_STRIDE,
                  "tasks": tasks},
        "augmentation": {"shuffles": SHUFFLES, "namings": NAMINGS, "phrasings": PHRASINGS,
                         "end_states": list(END_STATES), "grounding_templates": GROUNDING_TEMPLATES,
                         "variants_per_base": FACTORS, "shares": SHARES},
        "content_hash": hashlib.sha256("".join(hashes).encode()).hexdigest(),
        "shard_sha256": hashes, "planner_calls": planner, "planner_seconds": round(planner_s, 3),
        "worker_seconds": round(seconds, 3),
    }
    write_atomic(out / "manifest.json", json.dumps(manifest, indent=1) + "\n")
    return manifest


def pending(out: str | Path, plan: SetPlan, shard: tuple[int, int] | None = None) -> list[int]:
    """The shards still to make (of ``shard`` = (i, n): only those with index % n == i)."""
    out = Path(out)
    todo = range(plan.shards) if shard is None else range(shard[0], plan.shards, shard[1])
    return [i for i in todo if not shard_done(out, i)]


def _work(args: tuple[str, SetPlan, int]) -> dict[str, Any]:
    out, plan, i = args
    return make_shard(out, plan, i)


def run(out: str | Path, plan: SetPlan, *, workers: int = 1, shard: tuple[int, int] | None = None,
        progress: bool = False) -> dict[str, Any] | None:
    """Make the missing shards with ``workers`` processes; write the manifest when all are done."""
    out = prepare(out, plan)
    todo = pending(out, plan, shard)
    total = sum(plan.quota(s) for i in todo for s in plan.scene_range(i))
    jobs = [(str(out), plan, i) for i in todo]
    bar = None
    if progress:
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, \
            TimeRemainingColumn

        bar = Progress(TextColumn("datagen"), BarColumn(), MofNCompleteColumn(), TextColumn("samples"),
                       TimeElapsedColumn(), TimeRemainingColumn())
        bar.start()
        task = bar.add_task("samples", total=total)
    try:
        if workers > 1 and len(jobs) > 1:
            import multiprocessing as mp

            ctx = mp.get_context("fork" if os.name == "posix" else "spawn")
            with ctx.Pool(min(workers, len(jobs)), maxtasksperchild=8) as pool:
                for meta in pool.imap_unordered(_work, jobs):
                    if bar is not None:
                        bar.advance(task, meta["samples"])
        else:
            for job in jobs:
                meta = _work(job)
                if bar is not None:
                    bar.advance(task, meta["samples"])
    finally:
        if bar is not None:
            bar.stop()
    return finalize(out)
