"""The category taxonomy: what each scene-graph category is in PDDL and affords."""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass
from pathlib import Path

from gsr_sym._suggest import did_you_mean
from gsr_sym.errors import TaxonomyError, shown
from gsr_sym.pddl.domain import Domain

_FLAGS = ("support", "container", "openable", "packable")


@dataclass(frozen=True, slots=True)
class Category:
    """A scene-graph category; ``type`` is its PDDL type (the category's own name)."""

    name: str
    type: str
    kind: str  # nearest of furniture / item / box / part / appliance
    movable: bool
    support: bool
    container: bool
    openable: bool
    packable: bool
    switchable: bool

    @property
    def lidless(self) -> bool:
        """A container without lid or door: always open."""
        return self.container and not self.openable


@dataclass(frozen=True, eq=False)
class Taxonomy:
    categories: dict[str, Category]
    colors: tuple[str, ...]
    source: str = "<string>"

    def get(self, name: str, *, where: str | None = None) -> Category:
        cat = self.categories.get(name)
        if cat is None:
            raise TaxonomyError(f"unknown category '{shown(name)}'{did_you_mean(name, self.categories)}",
                                where=where)
        return cat


_KINDS = ("box", "drawer", "item", "furniture", "appliance", "part", "movable")


def taxonomy_from_dict(data: dict, domain: Domain, *, source: str = "<string>") -> Taxonomy:
    """Build a taxonomy and check it against ``domain``'s types.

    Raises:
        TaxonomyError: naming the category whose entry is malformed or whose
            type the domain does not declare.
    """
    if not isinstance(data, dict) or not isinstance(data.get("categories"), dict):
        raise TaxonomyError("expected an object with a 'categories' object", where=source)
    colors = data.get("colors", [])
    if not isinstance(colors, list) or not all(isinstance(c, str) for c in colors):
        raise TaxonomyError("'colors' must be a list of names", where=source)
    cats: dict[str, Category] = {}
    for name, entry in data["categories"].items():
        where = f"{source}: categories.{name}"
        if not isinstance(entry, dict):
            raise TaxonomyError("must be an object of flags", where=where)
        unknown = set(entry) - set(_FLAGS)
        if unknown:
            raise TaxonomyError(f"unknown flag(s) {sorted(unknown)}; known: {list(_FLAGS)}", where=where)
        if name not in domain.types:
            raise TaxonomyError(f"domain '{domain.name}' has no type '{name}'", where=where)
        anc = domain.ancestors(name)
        kind = next((k for k in _KINDS if k in anc), "physical")
        flags = {f: bool(entry.get(f, False)) for f in _FLAGS}
        cats[name] = Category(name=name, type=name, kind=kind, movable="movable" in anc,
                              switchable="appliance" in anc, **flags)
    return Taxonomy(cats, tuple(colors), source)


@functools.lru_cache(maxsize=16)
def _load(path: str, mtime_ns: int, domain: Domain) -> Taxonomy:
    from gsr_sym._io import read_json

    return taxonomy_from_dict(read_json(path, error=TaxonomyError), domain, source=path)


def load_taxonomy(path: str | Path, domain: Domain) -> Taxonomy:
    p = Path(path)
    try:
        mtime = os.stat(p).st_mtime_ns
    except (ValueError, UnicodeEncodeError):
        raise TaxonomyError("not a usable file name", where=shown(str(p))) from None
    except OSError as exc:
        raise TaxonomyError(f"cannot read taxonomy: {exc.strerror}", where=str(p)) from None
    return _load(str(p), mtime, domain)
