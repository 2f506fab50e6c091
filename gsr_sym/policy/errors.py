"""The language-model policy error (a bad spec, a missing model, a server that does not answer).

It lives with the other errors in :mod:`gsr_sym.errors` (the prompt templates below the policy
layer raise it too); re-exported here.
"""

from __future__ import annotations

from gsr_sym.errors import LMError

__all__ = ["LMError"]
