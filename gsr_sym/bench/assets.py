"""Moved to :mod:`gsr_sym.tasks.assets` (docs/architecture.md); this name is kept for old imports."""

import sys

import gsr_sym.tasks.assets  # noqa: F401

# the module itself (an attribute of its package may be a function of the same name)
sys.modules[__name__] = sys.modules["gsr_sym.tasks.assets"]
