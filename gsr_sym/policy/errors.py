"""The language-model policy error (a bad spec, a missing model, a server that does not answer)."""

from __future__ import annotations

from gsr_sym.errors import GsrError


class LMError(GsrError):
    """A language-model policy cannot be built or cannot act (names the spec or the file)."""
