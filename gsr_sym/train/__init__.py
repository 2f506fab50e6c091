"""SFT and GRPO training of a language-model policy with TRL (docs/training.md).

Importing this package is cheap: torch, transformers and TRL load inside the functions.
"""

from gsr_sym.train.config import GRPOConfig, SFTConfig, load_grpo, load_sft
from gsr_sym.train.errors import TrainError

__all__ = ["GRPOConfig", "SFTConfig", "TrainError", "load_grpo", "load_sft"]
