"""Stage 1: supervised fine-tuning with TRL's SFTTrainer over the data engine's chat samples.

Loss on the assistant turn only: with a chat template that has ``{% generation %}`` markers
(the scratch tokenizer's) through TRL's ``assistant_only_loss``; otherwise the samples become
prompt/completion pairs and TRL's ``completion_only_loss`` masks the prompt.  Sequences are
packed (best-fit decreasing, one position-id run per sample, so packed samples do not attend to
each other).  LoRA through peft when ``[lora]`` is given, else full fine-tuning.

Run folder ``out``::

    config.json        the config as run
    checkpoints/       TRL checkpoints (``train`` resumes from the last one)
    log.jsonl          one line per logging step (loss, learning rate, …)
    final/             the model (or LoRA adapter), the tokenizer and gsr_policy.json: ``hf:out/final``
"""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from gsr_sym._io import write_atomic
from gsr_sym.train.config import ModelSpec, SFTConfig, ScratchModel, to_dict
from gsr_sym.train.data import load_rows, prompt_completion_records, sft_records
from gsr_sym.train.errors import TrainError
from gsr_sym.train.model import build, n_params, write_policy_file

#: The tiny stand-in of a dry run: the config's architecture, a few hundred thousand parameters.
DRY_RUN_MODEL = ScratchModel(hidden_size=64, layers=2, heads=4, kv_heads=2, intermediate_size=128, vocab_size=512)


def _texts(rows: list[dict[str, Any]]) -> list[str]:
    return [m["content"] for r in rows for m in r["messages"]]


def last_checkpoint(folder: Path) -> str | None:
    if not folder.is_dir():
        return None
    from transformers.trainer_utils import get_last_checkpoint

    return get_last_checkpoint(str(folder))


def log_callback(path: Path) -> Any:
    """A TrainerCallback that appends every log line (with the step) to ``path``."""
    from transformers import TrainerCallback

    class _Log(TrainerCallback):
        def on_log(self, args, state, control, logs=None, **kwargs):  # noqa: ANN001 - TRL's signature
            if logs:
                with open(path, "a", encoding="utf-8") as f:
                    f.write(json.dumps({"step": state.global_step, "time": round(time.time(), 3), **logs}) + "\n")

    return _Log()


def run_sft(cfg: SFTConfig, *, dry_run: bool = False, max_steps: int | None = None) -> Path:
    """Train; return the ``final`` folder.  ``dry_run`` swaps the model for a tiny one of the same
    architecture and runs a few steps (the GPU recipe checked on this machine)."""
    import torch
    from datasets import Dataset
    from trl import SFTConfig as TrlSFTConfig
    from trl import SFTTrainer

    t = cfg.train
    if dry_run and not torch.cuda.is_available():  # the GPU recipe's precision and device, on a CPU
        import dataclasses

        t = dataclasses.replace(t, bf16=False, use_cpu=True, gradient_checkpointing=False, threads=1,
                                max_length=min(t.max_length, 1024))
    torch.set_num_threads(max(1, t.threads))
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / "config.json", json.dumps(to_dict(cfg) | {"dry_run": dry_run}, indent=1) + "\n")
    from gsr_sym.errors import LMError
    from gsr_sym.prompt import load_template

    try:
        load_template(cfg.template)
    except LMError as exc:
        raise TrainError(str(exc), where="template") from None
    rows = load_rows(cfg.data)
    spec = cfg.model
    if dry_run:
        arch = spec.scratch.architecture if spec.source == "scratch" else "qwen3"
        spec = ModelSpec(source="scratch", scratch=ScratchModel(**{**to_dict(DRY_RUN_MODEL), "architecture": arch}))
    model, tok = build(spec, texts=_texts(rows[:4000]), seed=t.seed)
    resume = last_checkpoint(out / "checkpoints")
    if resume and spec.source == "scratch" and (Path(resume) / "tokenizer.json").is_file():
        from transformers import AutoTokenizer

        tok = AutoTokenizer.from_pretrained(resume)  # the run's own tokenizer, not a retrained one
    peft_config = None
    if cfg.lora is not None and spec.source == "scratch" and not dry_run:
        raise TrainError("LoRA needs pretrained weights; train a scratch model fully (leave [lora] out)",
                         where="lora")
    if cfg.lora is not None:
        from peft import LoraConfig

        peft_config = LoraConfig(r=cfg.lora.r, lora_alpha=cfg.lora.alpha, lora_dropout=cfg.lora.dropout,
                                 target_modules=cfg.lora.target_modules, task_type="CAUSAL_LM")
    markers = "{% generation %}" in (tok.chat_template or "")
    if t.loss not in ("assistant", "all"):
        raise TrainError(f"loss must be 'assistant' or 'all', got '{t.loss}'", where="train.loss")
    if t.loss == "assistant" and not markers:
        records = prompt_completion_records(rows)  # completion_only_loss masks the prompt
    else:
        records = sft_records(rows)
    steps = max_steps if max_steps is not None else (2 if dry_run else t.max_steps)
    args = TrlSFTConfig(
        output_dir=str(out / "checkpoints"), learning_rate=t.learning_rate, lr_scheduler_type=t.lr_scheduler,
        warmup_steps=t.warmup_ratio, num_train_epochs=t.epochs, max_steps=steps,
        per_device_train_batch_size=t.batch_size, gradient_accumulation_steps=t.grad_accum,
        max_length=t.max_length, packing=t.packing, packing_strategy="bfd",
        assistant_only_loss=t.loss == "assistant" and markers, completion_only_loss=t.loss == "assistant",
        logging_steps=t.logging_steps, save_steps=t.save_steps, save_total_limit=t.save_total_limit,
        seed=t.seed, data_seed=t.seed, use_cpu=t.use_cpu, bf16=t.bf16, weight_decay=t.weight_decay,
        **({'gradient_checkpointing': True} if t.gradient_checkpointing else {}), report_to="none", disable_tqdm=True,
        dataloader_num_workers=0, dataset_num_proc=None, pad_to_multiple_of=None)
    trainer = SFTTrainer(model=model, args=args, train_dataset=Dataset.from_list(records), processing_class=tok,
                         peft_config=peft_config, callbacks=[log_callback(out / "log.jsonl")])
    t0 = time.perf_counter()
    result = trainer.train(resume_from_checkpoint=resume)
    final = out / "final"
    trainer.save_model(str(final))
    tok.save_pretrained(str(final))
    write_policy_file(final, template=cfg.template, stage="sft", params=n_params(trainer.model),
                      base=spec.source, lora=cfg.lora is not None)
    summary = {"train_seconds": round(time.perf_counter() - t0, 1), "resumed_from": resume,
               "samples": len(records), "params": n_params(trainer.model), "global_step": result.global_step,
               "train_loss": result.training_loss}
    write_atomic(out / "summary.json", json.dumps(summary, indent=1) + "\n")
    return final
