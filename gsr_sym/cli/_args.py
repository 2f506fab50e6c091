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


def megabytes(text: str) -> int:
    """A memory cap: a whole number of megabytes in :data:`gsr_sym.planning.MEMORY_RANGE_MB`."""
    lo, hi = 256, 1 << 24  # gsr_sym.planning.MEMORY_RANGE_MB (not imported: the parser stays light)
    value = text.strip()
    if not (value.isascii() and value.isdigit()) or len(value) > 9 or not lo <= int(value) <= hi:
        raise argparse.ArgumentTypeError(f"must be a whole number of megabytes from {lo} to {hi}, "
                                         f"got {shown(repr(text), 80)}")
    return int(value)
