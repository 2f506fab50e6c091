"""Training rows from data-engine folders: chat samples for SFT, decision points for GRPO.

The data engine (docs/data.md) writes ``shards/part-*.jsonl``; each row has ``messages``
(system, user, assistant), ``kind``, ``split``, ``scene`` (SG_t as JSON) and ``goal``.
SFT trains on the messages as they are.  GRPO takes ``planning`` rows: the prompt is the
system and user turns, and ``scene`` and ``goal`` are the columns the reward functions read
(docs/rewards.md).
"""

from __future__ import annotations

import math
import os
import random
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from gsr_sym.train.config import DataSpec
from gsr_sym.train.errors import TrainError


#: the parsed rows of each data folder :func:`check_data` read, by its shards' (path, size, mtime,
#: inode): checking the data before the model libraries load and loading it afterwards read each
#: shard once
_PARSED: dict[tuple, list[dict[str, Any]]] = {}
_KEEP = [False]  # True while check_data reads


def _shards(root: Path) -> list[Path]:
    return sorted((root / "shards").glob("part-*.jsonl")) if (root / "shards").is_dir() else sorted(
        root.glob("*.jsonl"))


def _stamp(path: Path) -> tuple:
    st = os.stat(path)
    return str(path), st.st_size, st.st_mtime_ns, st.st_ino


def _rows(folder: str | Path) -> Iterator[dict[str, Any]]:
    root = Path(folder)
    shards = _shards(root)
    if not shards:
        raise TrainError("no data-engine shards here (run 'gsr-sym datagen --out DIR' first)", where=str(root))
    try:
        key = (str(root), tuple(_stamp(p) for p in shards))
    except OSError:
        key = None  # a shard went away: read it, and its error names it
    rows = _PARSED.get(key) if key is not None else None
    if rows is None:
        rows = list(_parse(shards))
        if key is not None and _KEEP[0]:
            _PARSED[key] = rows
    yield from rows


def _parse(shards: list[Path]) -> Iterator[dict[str, Any]]:
    """Each row of the shards, checked: strict JSON, a JSON object with ``{role, content}`` messages
    and a string id; an error names the shard and the line (``part-00000.jsonl:2``)."""
    from gsr_sym._io import decode, iter_lines, loads_json
    from gsr_sym.errors import shown

    for shard in shards:
        name = shown(str(shard))
        for lineno, line in iter_lines(shard, error=TrainError):
            if not line.strip():
                continue
            where = f"{name}:{lineno}"
            row = loads_json(decode(line, where=where, error=TrainError), where=where, error=TrainError)
            if not isinstance(row, dict):
                raise TrainError(f"a sample is a JSON object, got {type(row).__name__}", where=where)
            msgs = row.get("messages")
            if not isinstance(msgs, list) or len(msgs) < 2 or not all(isinstance(m, dict) and isinstance(m.get("role"), str)
                                                     and isinstance(m.get("content"), str) for m in msgs):
                raise TrainError("messages must be a list of two or more {role, content} objects with string values",
                                 where=f"{where}: messages")
            if not isinstance(row.get("id"), str):
                raise TrainError("a sample needs a string id", where=f"{where}: id")
            yield row


def check_data(spec: DataSpec, *, grpo: bool = False, eval_split: str = "validation",
               eval_samples: int | None = None) -> None:
    """Read and check every row a training stage will read, before torch and transformers load: a
    truncated or corrupt shard is one error naming the file and the line in a second, not after
    the model libraries' start-up.  The rows are kept, so the stage reads its shards once.

    ``grpo``: the rows GRPO reads (planning rows with their scene and goal, the training split and
    ``eval_split``'s first ``eval_samples``); else SFT's.

    Raises:
        TrainError: naming the folder, or the shard and its line, and what is wrong.
    """
    _KEEP[0] = True
    try:
        if grpo:
            grpo_records(load_rows(spec, kinds=("planning",)))
            grpo_records(load_rows(spec, split=eval_split, kinds=("planning",), limit=eval_samples))
        else:
            load_rows(spec)
    finally:
        _KEEP[0] = False


def load_rows(spec: DataSpec, *, split: str | None = None, kinds: tuple[str, ...] | None = None,
              limit: int | None = None) -> list[dict[str, Any]]:
    """The rows of ``spec``'s folders of the given split and kinds, shuffled with ``spec.seed``."""
    if not spec.folders:
        raise TrainError("data.folders is empty: name at least one data-engine folder", where="data")
    split = split or spec.split
    kinds = kinds or spec.kinds
    rows = [r for folder in spec.folders for r in _rows(folder)
            if r.get("split") == split and r.get("kind") in kinds]
    if not rows:
        raise TrainError(f"no rows of split '{split}' and kinds {list(kinds)}", where=", ".join(spec.folders))
    rows.sort(key=lambda r: r["id"])  # a stable order before the seeded shuffle: folders may be listed any way
    if split == spec.split and (spec.cell_weights or spec.action_weights or spec.depth_balance):
        check_weights(spec)
        rows = weighted(rows, spec)
    random.Random(spec.seed).shuffle(rows)
    limit = limit if limit is not None else spec.max_samples
    return rows[:limit] if limit else rows


def answer_word(row: dict[str, Any]) -> str:
    """The first word of a row's action (the assistant turn, after its last ``Action:`` when it
    has one, as a grounded reply does): ``pick``, ``place``, ``END`` …"""
    text = row["messages"][-1]["content"]
    if "Action:" in text:
        text = text.rsplit("Action:", 1)[1]
    words = text.split()
    return words[0] if words else ""


def _number(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def check_weights(spec: DataSpec) -> None:
    """Refuse a weight that is not a finite number ``>= 0`` and a ``depth_balance`` outside 0 … 1."""
    from gsr_sym.errors import shown

    if not _number(spec.depth_balance) or not 0 <= spec.depth_balance <= 1:
        raise TrainError(f"depth_balance is a number from 0 to 1, got {shown(repr(spec.depth_balance))}",
                         where="data.depth_balance")
    for name in ("cell_weights", "action_weights"):
        for key, w in getattr(spec, name).items():
            if not _number(w) or w < 0:
                raise TrainError(f"the weight of '{shown(str(key))}' must be a number >= 0, got {shown(repr(w))}",
                                 where=f"data.{name}")


def depth_key(row: dict[str, Any]) -> tuple[str, int]:
    """A row's scene and its distance to the goal (the length of the plan the row's answer starts)."""
    return row.get("scene_id", row["id"]), len(row.get("actions") or ())


def depth_weights(rows: list[dict[str, Any]], power: float) -> list[float]:
    """``1 / k ** power`` per row (``k``: the rows of the row's :func:`depth_key`), scaled to mean 1."""
    from collections import Counter

    keys = [depth_key(r) for r in rows]
    count = Counter(keys)
    w = [count[k] ** -power for k in keys]
    mean = sum(w) / len(w)
    return [x / mean for x in w]


def weighted(rows: list[dict[str, Any]], spec: DataSpec) -> list[dict[str, Any]]:
    """``rows`` with each row taken ``w = cell_weights[cell] * action_weights[answer word]`` times
    (1 for a name not given), times its :func:`depth_weights` when ``depth_balance`` is set:
    ``int(w)`` copies and one more with probability ``w - int(w)``, drawn from the row's id and the
    seed, so a weighted set is the same on every run."""
    out = []
    depth = depth_weights(rows, spec.depth_balance) if spec.depth_balance else [1.0] * len(rows)
    for r, d in zip(rows, depth):
        w = d * spec.cell_weights.get(r.get("cell", ""), 1.0) * spec.action_weights.get(answer_word(r), 1.0)
        n = int(w)
        if w - n > 0 and random.Random(f"{spec.seed}/{r['id']}").random() < w - n:
            n += 1
        out += [r] * n
    return out


def sft_records(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """``{"messages": [...]}`` per row (the conversational format SFTTrainer reads)."""
    return [{"messages": r["messages"]} for r in rows]


def prompt_completion_records(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """``{"prompt": [system, user], "completion": [assistant]}``: completion-only loss for a chat
    template without generation markers."""
    return [{"prompt": r["messages"][:-1], "completion": r["messages"][-1:]} for r in rows]


def grpo_records(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Decision points for GRPO: the prompt turns, and the reward columns ``scene`` and ``goal``."""
    out = []
    for r in rows:
        if r.get("kind") != "planning" or not r.get("goal"):
            continue
        if not isinstance(r.get("scene"), str) or not isinstance(r.get("goal"), str):
            raise TrainError("a planning row needs its scene (JSON text) and goal (a formula) as strings",
                             where=f"data: sample {str(r.get('id'))[:80]}")
        out.append({"prompt": r["messages"][:-1], "scene": r["scene"], "goal": r["goal"],
                    "answer": r["messages"][-1]["content"]})
    if not out:
        raise TrainError("no planning rows with a goal for GRPO", where="data")
    return out
