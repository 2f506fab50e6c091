"""``gsr-sym train sft|grpo --config C``: the two training stages (docs/training.md).

Exit codes: 0 done, 2 a bad config or input (one ``error:`` line), 130 interrupted (rerun the same
command to resume from the last checkpoint).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path

from gsr_sym.errors import GsrError


def _parser() -> argparse.ArgumentParser:
    from gsr_sym.cli import Parser, _positive

    p = Parser(prog="gsr-sym train", description="SFT or GRPO training of a language-model policy")
    sub = p.add_subparsers(dest="stage", required=True)
    s = sub.add_parser("sft", help="supervised fine-tuning on data-engine samples (TRL SFTTrainer)")
    s.add_argument("--config", required=True, help="an SFT config (TOML), e.g. configs/cpu-sft.toml")
    s.add_argument("--out", help="the run folder (overrides the config's out)")
    s.add_argument("--dry-run", action="store_true",
                   help="a tiny model of the config's architecture, 2 steps: checks a GPU recipe on a CPU")
    s.add_argument("--max-steps", type=_positive, help="stop after N optimizer steps (at least 1)")
    g = sub.add_parser("grpo", help="GRPO on the verifier's rewards (TRL GRPOTrainer)")
    g.add_argument("--config", required=True, help="a GRPO config (TOML), e.g. configs/cpu-grpo.toml")
    g.add_argument("--out", help="the run folder (overrides the config's out)")
    g.add_argument("--init", help="the SFT checkpoint folder (overrides the config's init)")
    g.add_argument("--max-steps", type=_positive, help="stop after N optimizer steps (at least 1)")
    g.add_argument("--no-eval", action="store_true", help="skip the held-out reward before and after")
    return p


def _check_out(out: str) -> None:
    """The run folder must be a folder (or creatable), not a file or under one, and writable."""
    from gsr_sym._io import check_output
    from gsr_sym.train.errors import TrainError

    check_output(out, folder=True, error=TrainError, what="the run folder (out)")


def _check_template(name: str) -> None:
    """The SFT config's prompt template: a known name or a readable .toml (before any model library)."""
    from gsr_sym.errors import LMError
    from gsr_sym.prompt import load_template
    from gsr_sym.train.errors import TrainError

    try:
        load_template(name)
    except LMError as exc:
        raise TrainError(str(exc), where="template") from None


def _check_rewards(cfg, path: str) -> None:
    """GRPO's rewards and reward options: known names (gsr_sym.rewards; no torch needed), named with the config."""
    from gsr_sym.errors import shown
    from gsr_sym.train.errors import TrainError
    from gsr_sym.train.grpo import reward_functions

    try:
        reward_functions(cfg.rewards, cfg.reward_options)
    except TrainError as exc:
        raise TrainError(exc.message, where=f"{shown(str(path))}: {exc.where or 'rewards'}") from None


def _check_init(folder: str) -> None:
    """GRPO's ``init``: a model folder whose policy and config files are regular files holding JSON
    objects (what ``hf:`` reads, :func:`gsr_sym.policy.hf.load`), checked before torch loads."""
    import json

    from gsr_sym._io import read_json, read_text
    from gsr_sym.errors import LMError, shown

    path = Path(folder)
    try:
        is_dir = path.is_dir()
    except (OSError, ValueError):
        is_dir = False
    if not is_dir:
        raise LMError("no such model folder (init: the SFT run's final folder)", where=shown(folder))
    meta = path / "gsr_policy.json"
    if os.path.lexists(meta) and not isinstance(read_json(meta, cap=1 << 20, error=LMError), dict):
        raise LMError("expected a JSON object", where=shown(str(meta)))
    for name in ("config.json", "adapter_config.json", "tokenizer_config.json", "generation_config.json"):
        f = path / name
        if os.path.lexists(f):  # plain JSON, as transformers reads it (its configs hold 31-digit integers)
            try:
                data = json.loads(read_text(f, cap=16 << 20, error=LMError))
            except (ValueError, RecursionError) as exc:
                raise LMError(f"invalid JSON: {shown(str(exc), 120)}", where=shown(str(f))) from None
            if not isinstance(data, dict):
                raise LMError(f"expected a JSON object, got {type(data).__name__}", where=shown(str(f)))


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        # Everything a stage reads is checked before torch, transformers and TRL load (seconds of
        # start-up): the config, the run folder, every row of the data (a truncated shard is one
        # error naming the file and the line), the template, GRPO's init folder.
        from gsr_sym.train.data import check_data

        if args.stage == "sft":
            from gsr_sym.train.config import load_sft

            cfg = load_sft(args.config, **({"out": args.out} if args.out else {}))
            _check_out(cfg.out)
            _check_template(cfg.template)
            check_data(cfg.data)
            from gsr_sym.train.sft import run_sft

            final = run_sft(cfg, dry_run=args.dry_run, max_steps=args.max_steps)
        else:
            from gsr_sym.train.config import load_grpo

            over = {k: v for k, v in (("out", args.out), ("init", args.init)) if v}
            cfg = load_grpo(args.config, **over)
            _check_rewards(cfg, args.config)
            _check_out(cfg.out)
            check_data(cfg.data, grpo=True, eval_split=cfg.eval_split, eval_samples=cfg.eval_samples)
            _check_init(cfg.init)
            from gsr_sym.train.grpo import run_grpo

            final = run_grpo(cfg, max_steps=args.max_steps, evaluate=not args.no_eval)
    except GsrError as exc:
        from gsr_sym.cli import _safe

        print(f"error: {_safe(str(exc))}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("interrupted: rerun the same command to resume", file=sys.stderr)
        return 130
    print(f"model: {final} (use it as --policy hf:{final})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
