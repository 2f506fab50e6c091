"""Language-model policies for GSR-Bench: backends, prompts and decoding modes (docs/policies.md).

Importing this package is cheap: torch and transformers load only when a model does.
"""

from gsr_sym.errors import LMError
from gsr_sym.policy.lm import MODES, Decoding, LMPolicy
from gsr_sym.prompt import Template, load_template
from gsr_sym.policy.spec import BACKENDS, is_lm_spec, make_lm_policy, parse_spec

__all__ = ["BACKENDS", "MODES", "Decoding", "LMError", "LMPolicy", "Template", "is_lm_spec", "load_template",
           "make_lm_policy", "parse_spec"]
