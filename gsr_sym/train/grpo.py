"""Stage 2: GRPO with TRL's GRPOTrainer on the verifier's rewards (gsr_sym/rewards.py).

Prompts are decision points of training scenes (data-engine ``planning`` rows, which include
intermediate states); their ``scene`` (SG_t) and ``goal`` columns feed the reward functions.
Each reward is its own function, so TRL logs every component per step
(``rewards/step_reward/mean`` …); ``[rewards]`` gives their weights (TRL's ``reward_weights``),
and ``total`` with weights 1 is the paper's R_total.

Before and after training, the mean R_total of sampled replies on held-out (validation-split)
prompts is measured and written to ``eval.json``.
"""

from __future__ import annotations

import inspect
import json
import os
import statistics
import time
from pathlib import Path
from typing import Any

from gsr_sym._io import write_atomic
from gsr_sym.train.config import GRPOConfig, to_dict
from gsr_sym.train.data import grpo_records, load_rows
from gsr_sym.train.errors import TrainError
from gsr_sym.train.model import n_params, write_policy_file
from gsr_sym.train.sft import last_checkpoint, log_callback

#: config name -> function name in gsr_sym.rewards
REWARDS = {"step": "step_reward", "grounding": "grounding_reward", "termination": "termination_reward",
           "total": "total_reward", "progress": "progress_reward", "quote": "quote_reward",
           "distance": "distance_reward"}


def reward_functions(weights: dict[str, float], options: dict[str, float]) -> tuple[list[Any], list[float]]:
    """The configured reward functions and their weights, in the config's order."""
    from gsr_sym import rewards
    from gsr_sym._suggest import did_you_mean

    funcs, ws = [], []
    for name, w in weights.items():
        if name not in REWARDS:
            raise TrainError(f"unknown reward '{name}'{did_you_mean(name, REWARDS)}; known: {', '.join(REWARDS)}",
                             where="rewards")
        f = getattr(rewards, REWARDS[name])
        accepted = set(inspect.signature(f).parameters)
        opts = {k: v for k, v in options.items() if k in accepted}
        funcs.append(rewards.configure(f, **opts) if opts else f)
        ws.append(float(w))
    unused = set(options) - {p for n in weights for p in inspect.signature(getattr(rewards, REWARDS[n])).parameters}
    if unused:
        raise TrainError(f"reward option '{sorted(unused)[0]}' is used by none of the rewards", where="reward_options")
    return funcs, ws


def mean_total_reward(model: Any, records: list[dict[str, Any]], *, samples: int = 4, temperature: float = 1.0,
                      max_new_tokens: int = 16, seed: int = 0) -> dict[str, float]:
    """Mean R_total (and R_S, R_G, R_T) of sampled replies and of the greedy reply on ``records``."""
    from gsr_sym.rewards import grounding_reward, step_reward, termination_reward, total_reward

    sampled: list[str] = []
    greedy: list[str] = []
    for i, r in enumerate(records):
        greedy.append(model.generate(r["prompt"], max_new_tokens=max_new_tokens))
        for j in range(samples):
            sampled.append(model.generate(r["prompt"], max_new_tokens=max_new_tokens, temperature=temperature,
                                          seed=seed * 1_000_003 + i * samples + j))
    many = {"scene": [r["scene"] for r in records for _ in range(samples)],
            "goal": [r["goal"] for r in records for _ in range(samples)]}
    one = {"scene": [r["scene"] for r in records], "goal": [r["goal"] for r in records]}
    out = {}
    for label, comps, c in (("sampled", sampled, many), ("greedy", greedy, one)):
        for name, f in (("total", total_reward), ("step", step_reward), ("grounding", grounding_reward),
                        ("termination", termination_reward)):
            out[f"{label}_{name}"] = round(statistics.fmean(f(None, comps, **c)), 4)
        out[f"{label}_exact"] = round(statistics.fmean(
            1.0 if x.strip() == r["answer"] else 0.0
            for x, r in zip(comps, [r for r in records for _ in range(samples if label == "sampled" else 1)])), 4)
    return out


def run_grpo(cfg: GRPOConfig, *, max_steps: int | None = None, evaluate: bool = True) -> Path:
    """Train from ``cfg.init``; return the ``final`` folder."""
    import torch
    from datasets import Dataset
    from trl import GRPOConfig as TrlGRPOConfig
    from trl import GRPOTrainer

    from gsr_sym.policy.hf import load

    t = cfg.train
    torch.set_num_threads(max(1, t.threads))
    out = Path(cfg.out)
    out.mkdir(parents=True, exist_ok=True)
    write_atomic(out / "config.json", json.dumps(to_dict(cfg), indent=1) + "\n")
    train = grpo_records(load_rows(cfg.data, kinds=("planning",)))
    held = grpo_records(load_rows(cfg.data, split=cfg.eval_split, kinds=("planning",), limit=cfg.eval_samples))
    funcs, weights = reward_functions(cfg.rewards, cfg.reward_options)
    init = load(cfg.init)
    evals: dict[str, Any] = {}
    eval_path = out / "eval.json"
    if os.path.lexists(eval_path):  # a resumed run's: bounded and strict, an object
        from gsr_sym._io import read_json

        evals = read_json(eval_path, cap=1 << 20, error=TrainError)
        if not isinstance(evals, dict):
            raise TrainError("expected a JSON object (delete it to evaluate again)", where=str(eval_path))
    if evaluate and "before" not in evals:
        evals["before"] = mean_total_reward(init, held, seed=t.seed, max_new_tokens=t.max_completion_length)
        write_atomic(eval_path, json.dumps(evals, indent=1) + "\n")
    peft_config = None
    if cfg.lora is not None:
        from peft import LoraConfig

        peft_config = LoraConfig(r=cfg.lora.r, lora_alpha=cfg.lora.alpha, lora_dropout=cfg.lora.dropout,
                                 target_modules=cfg.lora.target_modules, task_type="CAUSAL_LM")
    if t.batch_size % t.num_generations:
        raise TrainError(f"batch_size ({t.batch_size}) must be a multiple of num_generations ({t.num_generations})",
                         where="train")
    steps = max_steps if max_steps is not None else t.max_steps
    args = TrlGRPOConfig(
        output_dir=str(out / "checkpoints"), learning_rate=t.learning_rate, lr_scheduler_type=t.lr_scheduler,
        warmup_steps=t.warmup_ratio, max_steps=steps, per_device_train_batch_size=t.batch_size,
        gradient_accumulation_steps=t.grad_accum, num_generations=t.num_generations,
        max_completion_length=t.max_completion_length, temperature=t.temperature, beta=t.beta,
        reward_weights=weights, logging_steps=t.logging_steps, save_steps=t.save_steps,
        save_total_limit=t.save_total_limit, seed=t.seed, data_seed=t.seed, use_cpu=t.use_cpu, bf16=t.bf16,
        report_to="none", disable_tqdm=True, dataloader_num_workers=0, log_completions=False)
    trainer = GRPOTrainer(model=init.model, reward_funcs=funcs, args=args, train_dataset=Dataset.from_list(train),
                          processing_class=init.tokenizer, peft_config=peft_config,
                          callbacks=[log_callback(out / "log.jsonl")])
    resume = last_checkpoint(out / "checkpoints")
    t0 = time.perf_counter()
    result = trainer.train(resume_from_checkpoint=resume)
    final = out / "final"
    model = trainer.model
    if cfg.lora is not None:
        model = model.merge_and_unload()
    model.save_pretrained(str(final))
    init.tokenizer.padding_side = "right"
    init.tokenizer.save_pretrained(str(final))
    write_policy_file(final, template=init.template or "engine", stage="grpo", params=n_params(model),
                      base=cfg.init)
    if evaluate:
        evals["after"] = mean_total_reward(load(final), held, seed=t.seed, max_new_tokens=t.max_completion_length)
        write_atomic(eval_path, json.dumps(evals, indent=1) + "\n")
    summary = {"train_seconds": round(time.perf_counter() - t0, 1), "resumed_from": resume, "prompts": len(train),
               "global_step": result.global_step, "train_loss": result.training_loss}
    write_atomic(out / "summary.json", json.dumps(summary, indent=1) + "\n")
    return final
