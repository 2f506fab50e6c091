"""'Did you mean …?' suggestions for unknown names (ids, actions, predicates).

A pool of candidates is indexed once (a sorted list for prefix search and, for
large pools, a trigram index that shortlists candidates for :mod:`difflib`), so a
suggestion costs about the same in a scene of 100,000 ids as in one of 10.  On
pools of up to :data:`SMALL` names the answer is exactly difflib's over the whole
pool; above that, difflib ranks the :data:`SHORTLIST` candidates that share the
most rare trigrams with the name.
"""

from __future__ import annotations

import bisect
import difflib
from collections import Counter
from collections.abc import Iterable, Iterator

#: Pools up to this size are searched exhaustively.
SMALL = 2000
#: Candidates difflib ranks in a large pool.
SHORTLIST = 64
#: Trigrams shared by more candidates than this say little and are skipped.
_COMMON = 4000
#: Longer names get no suggestion (they are not a slip of a real id).
MAX_NAME = 256


class Pool(frozenset):
    """A frozenset of names that keeps its :class:`Suggester` (built on the first suggestion)."""

    __slots__ = ("_index",)

    def index(self) -> "Suggester":
        try:
            return self._index
        except AttributeError:
            self._index = Suggester(self)
            return self._index


class Keys:
    """The keys of a mapping as a pool of names: membership is the mapping's, and the
    :class:`Suggester` is built on the first suggestion and kept, like a :class:`Pool`'s.  A
    verifier on a 100k-node scene builds no set of its ids to check a command's."""

    __slots__ = ("_map", "_index")

    def __init__(self, mapping: dict[str, object]) -> None:
        self._map = mapping

    def __contains__(self, name: object) -> bool:
        return name in self._map

    def __iter__(self) -> Iterator[str]:
        return iter(self._map)

    def __len__(self) -> int:
        return len(self._map)

    def index(self) -> "Suggester":
        try:
            return self._index
        except AttributeError:
            self._index = Suggester(self._map)
            return self._index


class Suggester:
    """An index over a pool of names; :meth:`closest` answers like :func:`closest`."""

    __slots__ = ("pool", "_lower", "_by_lower", "_grams", "_memo", "_bounds")

    def __init__(self, candidates: Iterable[str]) -> None:
        self.pool: list[str] = sorted(set(candidates))
        self._lower = sorted((c.lower(), c) for c in self.pool)
        self._by_lower: dict[str, list[str]] = {}
        for low, c in self._lower:
            self._by_lower.setdefault(low, []).append(c)
        self._grams: dict[str, list[int]] | None = None
        self._memo: dict[str, str | None] = {}
        self._bounds: dict[str, _Bounded] = {}

    def closest(self, name: str) -> str | None:
        hit = self._memo.get(name, ...)
        if hit is ...:
            hit = self._closest(name) if len(name) <= MAX_NAME else None
            if len(self._memo) < 4096:
                self._memo[name] = hit
        return hit  # type: ignore[return-value]

    def _closest(self, name: str) -> str | None:
        if not self.pool:
            return None
        low = name.lower()
        prefixed = self._prefixed(low)
        if prefixed:
            return min(prefixed, key=lambda c: (abs(len(c) - len(name)), c))
        if len(self.pool) <= SMALL:
            hit = self._bounded("pool").best(name)
            if hit is not None:
                return hit
            lowered = self._bounded("lower")
            hit = lowered.best(low.replace(" ", "_"))
            return lowered.original[hit] if hit is not None else None
        pool = self._shortlist(name)
        hit = best_match(name, pool)
        if hit is not None:
            return hit
        lowered_map = {c.lower(): c for c in pool}
        hit = best_match(low.replace(" ", "_"), list(lowered_map))
        return lowered_map[hit] if hit is not None else None

    def _bounded(self, which: str) -> "_Bounded":
        b = self._bounds.get(which)
        if b is None:
            if which == "pool":
                b = _Bounded(self.pool)
            else:  # the lowered pool, the last original of each lowered name (as the dict below keeps)
                lowered: dict[str, str] = {}
                for c in self.pool:
                    lowered[c.lower()] = c
                b = _Bounded(list(lowered), lowered)
            self._bounds[which] = b
        return b

    def _prefixed(self, low: str) -> list[str]:
        """Candidates that extend ``low`` or that ``low`` extends (case-insensitively)."""
        out: list[str] = []
        i = bisect.bisect_left(self._lower, (low, ""))
        # in a huge pool a short prefix matches thousands: the nearest in length are among the first few
        stop = min(len(self._lower), i + (len(self._lower) if len(self._lower) <= SMALL else SMALL))
        while i < stop and self._lower[i][0].startswith(low):
            out.append(self._lower[i][1])
            i += 1
        for k in range(1, len(low)):
            out.extend(self._by_lower.get(low[:k], ()))
        return out

    def _shortlist(self, name: str) -> list[str]:
        if self._grams is None:
            grams: dict[str, list[int]] = {}
            for i, c in enumerate(self.pool):
                for g in _trigrams(c):
                    grams.setdefault(g, []).append(i)
            self._grams = grams
        score: Counter[int] = Counter()
        for g in _trigrams(name):
            post = self._grams.get(g, ())
            if len(post) <= _COMMON:
                score.update(post)
        best = sorted(score.items(), key=lambda kv: (-kv[1], kv[0]))[:SHORTLIST]
        return sorted(self.pool[i] for i, _ in best)


def best_match(word: str, pool: list[str], cutoff: float = 0.6) -> str | None:
    """``difflib.get_close_matches(word, pool, n=1, cutoff=cutoff)``, exactly (the highest ratio,
    ties to the larger string), faster: once a match is found, a candidate must reach its score,
    so the cheap upper bounds (``real_quick_ratio``, ``quick_ratio``) discard most of the rest."""
    s = difflib.SequenceMatcher()
    s.set_seq2(word)
    best: tuple[float, str] | None = None
    n = len(word)
    for x in sorted(pool, key=lambda c: abs(len(c) - n)):  # likely winners first: the bar rises early
        s.set_seq1(x)
        lim = cutoff if best is None else best[0]
        if s.real_quick_ratio() >= lim and s.quick_ratio() >= lim:
            r = s.ratio()
            if r >= lim and (best is None or (r, x) > best):
                best = (r, x)
    return None if best is None else best[1]


class _Bounded:
    """:func:`best_match` over a fixed pool, exactly, with the pool's ``quick_ratio`` bounds
    computed at once (numpy, from per-candidate character counts): candidates are tried best bound
    first and the search stops at the first bound below the best ratio found (or the cutoff)."""

    __slots__ = ("pool", "original", "_cols", "_counts", "_lens")

    def __init__(self, pool: list[str], original: dict[str, str] | None = None) -> None:
        import numpy as np

        self.pool = list(pool)
        self.original = original or {}
        cols: dict[str, int] = {}
        for c in self.pool:
            for ch in c:
                if ch not in cols:
                    cols[ch] = len(cols)
        counts = np.zeros((len(self.pool), len(cols) + 1), dtype=np.int64)
        for i, c in enumerate(self.pool):
            for ch in c:
                counts[i, cols[ch]] += 1
        self._cols, self._counts = cols, counts
        self._lens = np.fromiter((len(c) for c in self.pool), dtype=np.int64, count=len(self.pool))

    def best(self, word: str, cutoff: float = 0.6) -> str | None:
        if not self.pool:
            return None
        import numpy as np

        want = np.zeros(self._counts.shape[1], dtype=np.int64)
        cols = self._cols
        for ch in word:
            j = cols.get(ch)
            if j is not None:
                want[j] += 1
        total = self._lens + len(word)
        # difflib's quick_ratio, 2.0 * matches / length (1.0 for two empty strings), >= ratio()
        bound = np.where(total > 0, 2.0 * np.minimum(self._counts, want).sum(axis=1) / np.maximum(total, 1), 1.0)
        order = np.argsort(-bound, kind="stable")
        s = difflib.SequenceMatcher()
        s.set_seq2(word)
        best: tuple[float, str] | None = None
        lim = cutoff
        for i, q in zip(order.tolist(), bound[order].tolist()):
            if q < lim:
                break
            x = self.pool[i]
            s.set_seq1(x)
            r = s.ratio()
            if r >= lim and (best is None or (r, x) > best):
                best = (r, x)
                lim = r
        return None if best is None else best[1]


def _trigrams(text: str) -> set[str]:
    t = f"^{text.lower()}$"
    return {t[i:i + 3] for i in range(len(t) - 2)}


# Pools are indexed once: a few recent ones are kept by identity (with a strong reference, so
# an id cannot be reused while cached).  Pools are dicts, sets and tuples that are not changed after
# they are built (a node index, a verifier's id set, a domain's predicates).
_RECENT: dict[int, tuple[object, int, Suggester]] = {}


def suggester(candidates: Iterable[str]) -> Suggester:
    """The index of ``candidates`` (cached for collections that are reused)."""
    if isinstance(candidates, Suggester):
        return candidates
    if type(candidates) is Pool or type(candidates) is Keys:
        return candidates.index()
    if not hasattr(candidates, "__len__"):
        return Suggester(candidates)
    key = id(candidates)
    hit = _RECENT.get(key)
    if hit is not None and hit[0] is candidates and hit[1] == len(candidates):  # type: ignore[arg-type]
        return hit[2]
    s = Suggester(candidates)
    if len(_RECENT) >= 8:
        _RECENT.pop(next(iter(_RECENT)))
    _RECENT[key] = (candidates, len(candidates), s)  # type: ignore[arg-type]
    return s


def closest(name: str, candidates: Iterable[str] | Suggester) -> str | None:
    """Return the candidate most like ``name``, or None when none is close.

    Besides edit similarity, a candidate that extends ``name`` with a suffix
    (``apple`` -> ``apple_01``) or that ``name`` abbreviates counts as close:
    that is the typical LLM grounding slip.
    """
    return suggester(candidates).closest(name)


def did_you_mean(name: str, candidates: Iterable[str] | Suggester) -> str:
    """Return `` (did you mean 'x'?)`` or an empty string."""
    hit = closest(name, candidates)
    return f" (did you mean '{hit}'?)" if hit else ""
