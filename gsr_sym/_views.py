"""Read-only maps over a compiled scene's per-node lists, for large scenes.

A 100k-node scene would otherwise get four dicts of 100k entries (id -> PDDL name, name -> id,
name -> type, name -> ontop/inside atom), each built by hashing every node's id into a table
larger than the processor's L2 cache: a cache miss per entry, a time that grows faster than the
scene.  These maps read the graph's id -> position index and a list in node order instead;
building one costs nothing, a lookup one probe of that index.  The compiler makes them for
scenes of :data:`LARGE` nodes or more and plain dicts below (the verifier's lookups per step are
a little faster in a dict).

PDDL names differ from node ids only for the few ids that are not lower case or clash with the
domain's words (``table`` -> ``table_obj``): ``renamed`` maps those ids to their names and
``renamed_from`` back.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping, Sequence
from typing import Any, TypeVar

V = TypeVar("V")

#: The scene size (nodes) from which the compiler makes these maps rather than dicts.
LARGE = 2_000

_MISSING: Any = object()


class IdMap(Mapping[str, V]):
    """Node id -> ``values[position]`` (every node has a value)."""

    __slots__ = ("_index", "_values")

    def __init__(self, index: Mapping[str, int], values: Sequence[V]) -> None:
        self._index, self._values = index, values

    def get(self, key: str, default: Any = None) -> Any:
        i = self._index.get(key)
        return default if i is None else self._values[i]

    def __getitem__(self, key: str) -> V:
        return self._values[self._index[key]]

    def __contains__(self, key: object) -> bool:
        return key in self._index

    def __iter__(self) -> Iterator[str]:
        return iter(self._index)

    def __len__(self) -> int:
        return len(self._index)

    def __reduce__(self) -> tuple:
        return dict, (dict(self.items()),)


class NameMap(Mapping[str, V]):
    """PDDL name -> ``values[position]`` of the node of that name, where the value is not None,
    then the ``extra`` entries (names that are no node's: colours, count objects)."""

    __slots__ = ("_index", "_renamed", "_renamed_from", "_values", "_extra", "_len")

    def __init__(self, index: Mapping[str, int], renamed: Mapping[str, str], renamed_from: Mapping[str, str],
                 values: Sequence[V | None], extra: Mapping[str, V] | None = None) -> None:
        self._index, self._renamed, self._renamed_from = index, renamed, renamed_from
        self._values, self._extra = values, extra or {}
        self._len: int | None = None

    def get(self, key: str, default: Any = None) -> Any:
        nid = self._renamed_from.get(key)
        if nid is None:
            if key in self._renamed:  # an id that is not its own PDDL name
                return self._extra.get(key, default)
            nid = key
        i = self._index.get(nid)
        if i is None:
            return self._extra.get(key, default)
        v = self._values[i]
        return default if v is None else v

    def __getitem__(self, key: str) -> V:
        v = self.get(key, _MISSING)
        if v is _MISSING:
            raise KeyError(key)
        return v

    def __contains__(self, key: object) -> bool:
        return isinstance(key, str) and self.get(key, _MISSING) is not _MISSING

    def __iter__(self) -> Iterator[str]:
        values, renamed = self._values, self._renamed
        for nid, i in self._index.items():
            if values[i] is not None:
                yield renamed.get(nid, nid)
        yield from self._extra

    def __len__(self) -> int:
        if self._len is None:
            self._len = sum(1 for i in self._index.values() if self._values[i] is not None) + len(self._extra)
        return self._len

    def __reduce__(self) -> tuple:
        return dict, (dict(self.items()),)


__all__ = ["LARGE", "IdMap", "NameMap"]
