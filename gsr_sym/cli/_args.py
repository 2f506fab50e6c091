"""Argument types the sub-commands share (checked before any work; a bad value is exit 2)."""

from __future__ import annotations

import argparse
import math

from gsr_sym.errors import shown


def seconds(text: str) -> float:
    """A time limit: a finite number of seconds above 0 (at most a week)."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number of seconds, got {shown(repr(text), 80)}") from None
    if not math.isfinite(value) or not 0 < value <= 604_800:
        raise argparse.ArgumentTypeError(f"must be a finite number of seconds above 0 (at most 604800), "
                                         f"got {shown(repr(text), 80)}")
    return value
