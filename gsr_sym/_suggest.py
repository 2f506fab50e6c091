"""'Did you mean …?' suggestions for unknown names (ids, actions, predicates)."""

from __future__ import annotations

import difflib
from collections.abc import Iterable


def closest(name: str, candidates: Iterable[str]) -> str | None:
    """Return the candidate most like ``name``, or None when none is close.

    Besides edit similarity, a candidate that extends ``name`` with a suffix
    (``apple`` -> ``apple_01``) or that ``name`` abbreviates counts as close:
    that is the typical LLM grounding slip.
    """
    pool = sorted(set(candidates))
    if not pool:
        return None
    low = name.lower()
    prefixed = [c for c in pool if c.lower().startswith(low) or low.startswith(c.lower())]
    if prefixed:
        return min(prefixed, key=lambda c: (abs(len(c) - len(name)), c))
    hits = difflib.get_close_matches(name, pool, n=1, cutoff=0.6)
    if hits:
        return hits[0]
    lowered = {c.lower(): c for c in pool}
    hits = difflib.get_close_matches(low.replace(" ", "_"), list(lowered), n=1, cutoff=0.6)
    return lowered[hits[0]] if hits else None


def did_you_mean(name: str, candidates: Iterable[str]) -> str:
    """Return `` (did you mean 'x'?)`` or an empty string."""
    hit = closest(name, candidates)
    return f" (did you mean '{hit}'?)" if hit else ""
