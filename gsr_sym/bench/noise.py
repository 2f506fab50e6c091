"""Moved to :mod:`gsr_sym.env.noise` (docs/architecture.md); this name is kept for old imports."""

import sys

import gsr_sym.env.noise  # noqa: F401

# the module itself (an attribute of its package may be a function of the same name)
sys.modules[__name__] = sys.modules["gsr_sym.env.noise"]
