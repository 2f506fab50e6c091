"""Training configs: TOML files read into frozen dataclasses, unknown keys refused.

An SFT config (``gsr-sym train sft --config C``)::

    out = "results/sft"
    [model]            # source = "scratch" (built from [model.scratch]), "smollm2", "hf:<dir>" or a hub name
    source = "scratch"
    [model.scratch]
    architecture = "qwen3"
    hidden_size = 128
    [lora]             # leave the table out for full fine-tuning
    r = 8
    alpha = 32
    [data]
    folders = ["results/experiment/data"]
    kinds = ["planning"]
    [train]
    learning_rate = 1e-4
    ...

A GRPO config (``gsr-sym train grpo --config C``) names the SFT checkpoint in ``init`` and the
rewards with their weights in ``[rewards]``.  See ``configs/`` and docs/training.md.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from gsr_sym._suggest import did_you_mean
from gsr_sym.train.errors import TrainError


@dataclass(frozen=True, slots=True)
class ScratchModel:
    """A small decoder built from a config, with a tokenizer trained on the run's data."""

    architecture: str = "qwen3"  # "qwen3" or "llama"
    hidden_size: int = 128
    layers: int = 4
    heads: int = 4
    kv_heads: int = 2
    intermediate_size: int = 384
    vocab_size: int = 1024
    max_position: int = 2048
    #: the tokenizer's pre-tokenizer: "bytelevel" or "ids" (gsr_sym/train/tokenizer.py)
    pretokenizer: str = "bytelevel"


@dataclass(frozen=True, slots=True)
class ModelSpec:
    source: str = "scratch"
    scratch: ScratchModel = field(default_factory=ScratchModel)
    #: "float32" on CPU; "bfloat16" on a GPU (the paper's precision)
    dtype: str = "float32"


@dataclass(frozen=True, slots=True)
class LoraSpec:
    r: int = 8
    alpha: int = 32
    dropout: float = 0.05
    target_modules: str = "all-linear"


@dataclass(frozen=True, slots=True)
class DataSpec:
    #: data-engine folders (``gsr-sym datagen --out``); their ``shards/*.jsonl`` are read
    folders: tuple[str, ...] = ()
    #: sample kinds to train on (docs/data.md); GRPO uses ``planning`` rows only
    kinds: tuple[str, ...] = ("planning",)
    split: str = "train"
    max_samples: int | None = None
    seed: int = 0
    #: how often a training row is taken, by GSR-Bench cell (``{"sod-easy": 4.0}``; 1 where not named):
    #: 2.5 takes a row twice and a seeded half of the rows a third time, 0.25 a seeded quarter of them
    cell_weights: dict[str, float] = field(default_factory=dict)
    #: the same by the answer's first word (``pick``, ``place``, ``open``, ``close``, ``END`` …); the two multiply
    action_weights: dict[str, float] = field(default_factory=dict)
    #: 0 (off) to 1: a row's weight is also divided by ``k ** depth_balance``, where ``k`` is the number
    #: of rows of its scene at the same distance to the goal (``len(actions)``), then all are scaled
    #: back to the same total.  Orders of a plan share their first steps (one row) and differ later
    #: (many rows); at 1 every distance of a scene counts alike
    depth_balance: float = 0.0


@dataclass(frozen=True, slots=True)
class TrainSpec:
    learning_rate: float = 1e-4
    lr_scheduler: str = "cosine"
    warmup_ratio: float = 0.05
    epochs: float = 1.0
    max_steps: int = -1
    batch_size: int = 4
    grad_accum: int = 1
    max_length: int = 2048
    packing: bool = True
    #: "assistant" (TRL's assistant_only_loss over the chat template's generation markers) or "all"
    loss: str = "assistant"
    weight_decay: float = 0.0
    seed: int = 0
    logging_steps: int = 10
    save_steps: int = 200
    save_total_limit: int = 2
    threads: int = 1
    use_cpu: bool = True
    bf16: bool = False
    gradient_checkpointing: bool = False


@dataclass(frozen=True, slots=True)
class SFTConfig:
    out: str = "results/sft"
    model: ModelSpec = field(default_factory=ModelSpec)
    lora: LoraSpec | None = None
    data: DataSpec = field(default_factory=DataSpec)
    train: TrainSpec = field(default_factory=TrainSpec)
    #: an ``accelerate launch`` config for multi-GPU runs (docs only: the launcher reads it)
    accelerate_config: str | None = None
    #: the prompt template the samples are written in (gsr_sym/templates), recorded in
    #: final/gsr_policy.json so the policy prompts the model the same way: "engine" (the data
    #: engine's prompt) or "compact" (samples made with the engine's compact prompt option)
    template: str = "engine"


@dataclass(frozen=True, slots=True)
class GRPOSpec:
    learning_rate: float = 1e-5
    lr_scheduler: str = "constant"
    warmup_ratio: float = 0.0
    max_steps: int = 100
    batch_size: int = 8
    grad_accum: int = 1
    num_generations: int = 8
    max_prompt_length: int = 2048
    max_completion_length: int = 16
    temperature: float = 1.0
    #: the KL coefficient (TRL's ``beta``); 0 leaves the reference model out
    beta: float = 0.0
    seed: int = 0
    logging_steps: int = 1
    save_steps: int = 50
    save_total_limit: int = 2
    threads: int = 1
    use_cpu: bool = True
    bf16: bool = False


@dataclass(frozen=True, slots=True)
class GRPOConfig:
    out: str = "results/grpo"
    #: the SFT result to start from (a folder that ``hf:<dir>`` loads)
    init: str = "results/sft/final"
    data: DataSpec = field(default_factory=DataSpec)
    #: reward name -> weight; names from gsr_sym.rewards (step, grounding, termination, total, progress)
    rewards: dict[str, float] = field(default_factory=lambda: {"step": 1.0, "grounding": 1.0, "termination": 1.0})
    #: options of the reward functions (alpha, beta, penalty)
    reward_options: dict[str, float] = field(default_factory=dict)
    #: LoRA on top of the SFT weights (leave out to update all weights)
    lora: LoraSpec | None = None
    train: GRPOSpec = field(default_factory=GRPOSpec)
    #: held-out planning rows scored before and after (mean total reward), from this split
    eval_samples: int = 64
    eval_split: str = "validation"


T = TypeVar("T")


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _check_value(kind: str, value: Any, where: str) -> Any:
    """``value`` checked against a field's annotation (as written: ``int``, ``float | None``,
    ``tuple[str, ...]``, ``dict[str, float]`` …): the right type, finite; lists become tuples."""
    from gsr_sym.errors import shown

    def bad(what: str) -> TrainError:
        return TrainError(f"expected {what}, got {shown(repr(value), 80)}", where=where)

    kind = kind.replace(" ", "")
    if kind.endswith("|None"):
        if value is None:
            return None
        kind = kind[:-5]
    if kind == "str":
        if not isinstance(value, str):
            raise bad("a string")
        return value
    if kind == "bool":
        if not isinstance(value, bool):
            raise bad("true or false")
        return value
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise bad("a whole number")
        if abs(value) > 10**15:
            raise bad("a whole number of at most 15 digits")
        return value
    if kind == "float":
        if not _is_number(value):
            raise bad("a finite number")
        return float(value)
    if kind == "tuple[str,...]":
        if not isinstance(value, list) or not all(isinstance(x, str) for x in value):
            raise bad("a list of strings")
        return tuple(value)
    if kind == "dict[str,float]":
        if not isinstance(value, dict) or not all(_is_number(x) for x in value.values()):
            raise bad("a table of finite numbers")
        return {k: float(x) for k, x in value.items()}
    return value


#: (dataclass, field) -> (low, high) bounds a number must lie within (both included)
_RANGES: dict[tuple[str, str], tuple[float, float]] = {
    **{(c, k): (1, 10**9) for c in ("TrainSpec", "GRPOSpec") for k in
       ("batch_size", "grad_accum", "logging_steps", "save_steps", "save_total_limit", "threads")},
    ("TrainSpec", "max_length"): (1, 10**7), ("TrainSpec", "epochs"): (0, 10**6),
    **{(c, k): (0, 1) for c in ("TrainSpec", "GRPOSpec") for k in ("warmup_ratio",)},
    **{(c, k): (0, 10) for c in ("TrainSpec", "GRPOSpec") for k in ("learning_rate",)},
    ("TrainSpec", "weight_decay"): (0, 10), ("GRPOSpec", "max_steps"): (1, 10**9),
    ("GRPOSpec", "num_generations"): (1, 10**6), ("GRPOSpec", "max_prompt_length"): (1, 10**7),
    ("GRPOSpec", "max_completion_length"): (1, 10**7), ("GRPOSpec", "temperature"): (0, 100),
    ("GRPOSpec", "beta"): (0, 10**6),
    **{("ScratchModel", k): (1, 10**6) for k in ("hidden_size", "layers", "heads", "kv_heads", "intermediate_size",
                                               "vocab_size", "max_position")},
    ("LoraSpec", "r"): (1, 10**5), ("LoraSpec", "alpha"): (0, 10**6), ("LoraSpec", "dropout"): (0, 1),
    ("DataSpec", "max_samples"): (1, 10**12), ("GRPOConfig", "eval_samples"): (0, 10**9),
    **{(c, "seed"): (0, 2**32 - 1) for c in ("TrainSpec", "GRPOSpec", "DataSpec")},
}


def _build(cls: type[T], table: Any, where: str) -> T:
    from gsr_sym.errors import shown

    if not isinstance(table, dict):
        raise TrainError(f"expected a table, got {type(table).__name__}", where=where.removesuffix(": "))
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    kwargs: dict[str, Any] = {}
    for key, value in table.items():
        if key not in fields:
            raise TrainError(f"unknown key '{shown(key, 60)}'{did_you_mean(key, fields)}; known: {', '.join(fields)}",
                             where=where.removesuffix(": "))
        f = fields[key]
        sub = _NESTED.get((cls, key))
        here = f"{where}{key}" if where.endswith(": ") else f"{where}.{key}"
        if sub is not None:
            if value is None and "None" in str(f.type):
                kwargs[key] = None
            else:
                kwargs[key] = _build(sub, value, here)
            continue
        if key == "target_modules" and isinstance(value, list):  # peft takes a list of module names too
            value = _check_value("tuple[str, ...]", value, here)
        else:
            value = _check_value(str(f.type), value, here)
        bounds = _RANGES.get((cls.__name__, key))
        if bounds is not None and value is not None and not bounds[0] <= value <= bounds[1]:
            raise TrainError(f"must be from {bounds[0]:g} to {bounds[1]:g}, got {value!r}", where=here)
        if (cls.__name__, key) == ("TrainSpec", "max_steps") and not (value == -1 or 1 <= value <= 10**9):
            raise TrainError(f"must be -1 (train for 'epochs') or from 1 to 1e9, got {value!r}", where=here)
        kwargs[key] = value
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as exc:
        raise TrainError(shown(str(exc)), where=where.removesuffix(": ")) from None


_NESTED: dict[tuple[type, str], type] = {
    (SFTConfig, "model"): ModelSpec, (SFTConfig, "lora"): LoraSpec, (SFTConfig, "data"): DataSpec,
    (SFTConfig, "train"): TrainSpec, (ModelSpec, "scratch"): ScratchModel,
    (GRPOConfig, "data"): DataSpec, (GRPOConfig, "lora"): LoraSpec, (GRPOConfig, "train"): GRPOSpec,
}


#: the largest config file read (bytes)
MAX_CONFIG_BYTES = 1 << 20


def _read(path: str | Path) -> dict[str, Any]:
    """The table of a config file: through the bounded reader (regular files only, 1 MB), UTF-8, TOML."""
    from gsr_sym._io import read_toml

    try:
        return read_toml(path, cap=MAX_CONFIG_BYTES, error=TrainError)
    except TrainError as exc:
        if exc.message.startswith("cannot read: "):
            raise TrainError("cannot read the config: " + exc.message.removeprefix("cannot read: "),
                             where=exc.where) from None
        raise


def load_sft(path: str | Path, **overrides: Any) -> SFTConfig:
    """The SFT config of a TOML file; ``overrides`` replace top-level keys (``out=…``)."""
    from gsr_sym.errors import shown

    table = _read(path) | overrides
    return _build(SFTConfig, table, shown(str(path)) + ": ")


def load_grpo(path: str | Path, **overrides: Any) -> GRPOConfig:
    """The GRPO config of a TOML file; ``overrides`` replace top-level keys."""
    from gsr_sym.errors import shown

    table = _read(path) | overrides
    where = shown(str(path)) + ": "
    cfg = _build(GRPOConfig, table, where)
    t = cfg.train
    if t.batch_size % t.num_generations:  # TRL's GRPO groups each batch by prompt
        raise TrainError(f"batch_size ({t.batch_size}) must be a multiple of num_generations ({t.num_generations})",
                         where=where + "train")
    return cfg


def to_dict(cfg: Any) -> dict[str, Any]:
    """A config as plain data (for the run folder)."""
    return dataclasses.asdict(cfg)
