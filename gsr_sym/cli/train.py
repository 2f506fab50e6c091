"""``gsr-sym train sft|grpo --config C``: the two training stages (docs/training.md).

Exit codes: 0 done, 2 a bad config or input (one ``error:`` line), 130 interrupted (rerun the same
command to resume from the last checkpoint).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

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


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        if args.stage == "sft":
            from gsr_sym.train.config import load_sft
            from gsr_sym.train.sft import run_sft

            cfg = load_sft(args.config, **({"out": args.out} if args.out else {}))
            _check_out(cfg.out)
            final = run_sft(cfg, dry_run=args.dry_run, max_steps=args.max_steps)
        else:
            from gsr_sym.train.config import load_grpo
            from gsr_sym.train.grpo import run_grpo

            over = {k: v for k, v in (("out", args.out), ("init", args.init)) if v}
            cfg = load_grpo(args.config, **over)
            _check_out(cfg.out)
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
