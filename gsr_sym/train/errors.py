"""The training error: a bad config, a missing data folder, a model that cannot be built."""

from __future__ import annotations

from gsr_sym.errors import GsrError


class TrainError(GsrError):
    """A training run cannot start or go on (names the config key or the file)."""
