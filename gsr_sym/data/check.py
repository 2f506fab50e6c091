"""Re-verify a generated folder: every sample's label is recomputed from its own scene, goal
and actions by the verifier; ids must be unique and splits must not share a scene; no
training scene may equal a frozen evaluation scene."""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from gsr_sym.data.samples import recheck
from gsr_sym.errors import GsrError, shown
from gsr_sym.data.trajectories import content_hash, eval_hashes
from gsr_sym.scene_graph import from_dict


@dataclass
class CheckReport:
    samples: int = 0
    kinds: Counter = field(default_factory=Counter)
    failures: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return self.samples > 0 and not self.failures


def _check_file(path: str) -> tuple[int, Counter, list[str], list[tuple[str, str, str]]]:
    n, kinds, fails, keys = 0, Counter(), [], []
    from gsr_sym._io import decode, iter_lines, loads_json
    from gsr_sym.data.shards import DataError

    name = shown(str(path))
    for lineno, line in iter_lines(path, error=DataError):
        where = f"{name}:{lineno}"
        row = loads_json(decode(line, where=where, error=DataError), where=where, error=DataError)
        n += 1
        try:
            why = _shape(row)
            if why is None:
                kinds[row["kind"]] += 1
                why = recheck(row)
                keys.append((row["id"], row["scene_id"], row["split"]))
        except GsrError as exc:
            why = f"malformed sample: {exc}"
        except (KeyError, TypeError, ValueError, AttributeError, IndexError, RecursionError) as exc:
            why = f"malformed sample: {type(exc).__name__} {shown(str(exc), 80)}"
        if why:
            fails.append(f"{where} ({shown(str(row.get('kind')) if isinstance(row, dict) else '?', 40)}): {why}")
    return n, kinds, fails, keys


def _shape(row: object) -> str | None:
    """Why a row is not a sample in shape (None when it is): an object whose ``messages`` are
    ``{role, content}`` objects of strings and whose ``id``, ``kind``, ``scene_id`` and ``split`` are strings."""
    if not isinstance(row, dict):
        return f"malformed sample: a JSON {type(row).__name__}, not an object"
    for key in ("id", "kind", "scene_id", "split"):
        if not isinstance(row.get(key), str):
            return f"malformed sample: {key} is not a string"
    msgs = row.get("messages")
    if not isinstance(msgs, list) or not all(isinstance(m, dict) and isinstance(m.get("role"), str)
                                             and isinstance(m.get("content"), str) for m in msgs):
        return "malformed sample: messages must be a list of {role, content} objects with string values"
    return None


def check_folder(folder: str | Path, *, workers: int = 1, limit: int = 50) -> CheckReport:
    from gsr_sym.data.shards import DataError

    try:
        is_data = (Path(folder) / "shards").is_dir()
    except (OSError, ValueError):
        is_data = False
    if not is_data:
        raise DataError("not a datagen folder (no shards/ inside)", where=shown(str(folder)))
    files = sorted(str(p) for p in (Path(folder) / "shards").glob("part-*.jsonl"))
    rep = CheckReport()
    if workers > 1 and len(files) > 1:
        import multiprocessing as mp

        with mp.get_context("fork").Pool(min(workers, len(files))) as pool:
            results = pool.map(_check_file, files)
    else:
        results = [_check_file(f) for f in files]
    ids: set[str] = set()
    split_of: dict[str, str] = {}
    for n, kinds, fails, keys in results:
        rep.samples += n
        rep.kinds += kinds
        rep.failures += fails
        for sid, scene, split in keys:
            if sid in ids:
                rep.failures.append(f"duplicate sample id {sid}")
            ids.add(sid)
            if split_of.setdefault(scene, split) != split:
                rep.failures.append(f"scene {scene} is in two splits")
    if set(split_of) & eval_hashes():
        rep.failures.append("a training scene equals a frozen evaluation scene")
    rep.failures = rep.failures[:limit] + ([f"… and {len(rep.failures) - limit} more"]
                                           if len(rep.failures) > limit else [])
    return rep


def scene_is_eval(scene_json: str) -> bool:
    return content_hash(from_dict(json.loads(scene_json))) in eval_hashes()
