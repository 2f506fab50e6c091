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
#: Keys a data-driven taxonomy (the household domain's) may add; the gsr taxonomy uses none of them.
_EXTRA = ("graspable", "switchable", "size", "holds")
UNLIMITED = "unlimited"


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
    #: things it holds on top: None is unlimited (furniture), 1 or more an item support (a plate 1,
    #: a tray 3); 0 when no support
    capacity: int | None = 0
    #: how big it is (1 small ... 5 huge); 0 when the taxonomy does not say
    size: int = 0
    #: the largest size that fits inside it (containers); 0 when the taxonomy does not say
    holds: int = 0
    #: how many things fit inside (household: a bowl 3, a basket 6); None is any number (and for
    #: what is no container)
    inside_capacity: int | None = None

    @property
    def lidless(self) -> bool:
        """A container without lid or door: always open."""
        return self.container and not self.openable

    def fits_inside(self, container: "Category") -> bool:
        """Whether a thing of this category can be placed inside ``container``.

        With sizes (the household taxonomy): it is graspable and no bigger than what the container
        holds.  Without (the gsr taxonomy): it is packable."""
        if not (self.movable and container.container):
            return False
        if container.holds:
            return 0 < self.size <= container.holds
        return self.packable

    def bears(self, other: "Category") -> bool:
        """Whether this one-thing support takes ``other`` on top (household): it is no bigger.
        A support without a size (a fixture) takes anything graspable."""
        return self.support and other.movable and (not self.size or other.size <= self.size)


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
        unknown = set(entry) - set(_FLAGS) - set(_EXTRA)
        if unknown:
            raise TaxonomyError(f"unknown flag(s) {sorted(unknown)}; known: {list(_FLAGS + _EXTRA)}", where=where)
        if name not in domain.types:
            raise TaxonomyError(f"domain '{domain.name}' has no type '{name}'", where=where)
        anc = domain.ancestors(name)
        kind = next((k for k in _KINDS if k in anc), "physical")
        cats[name] = _category(name, entry, kind, anc, where, counts="level" in domain.predicates,
                               counts_inside="inner-level" in domain.predicates)
    return Taxonomy(cats, tuple(colors), source)


def _category(name: str, entry: dict, kind: str, anc: tuple[str, ...], where: str, *, counts: bool,
              counts_inside: bool = False) -> Category:
    """One entry.  The gsr taxonomy has only the four flags (the rest follows from the type); a
    household entry says what it affords (graspable, switchable, support capacity, sizes), and
    the type must agree, since the verifier picks the place action by type."""
    movable = "movable" in anc
    furniture = kind == "furniture"
    inside_capacity = _inside_capacity(entry.get("container", False), where, counts_inside)
    for key in ("openable", "packable", "graspable", "switchable"):
        if key in entry and not isinstance(entry[key], bool):
            raise TaxonomyError(f"'{key}' must be true or false", where=where)
    if "graspable" in entry and entry["graspable"] != movable:
        raise TaxonomyError(f"graspable is {str(entry['graspable']).lower()}, but its type is "
                            f"{'' if movable else 'not '}under 'movable'", where=where)
    switchable = entry["switchable"] if "switchable" in entry else "appliance" in anc
    sup = entry.get("support", False)
    if isinstance(sup, bool):
        capacity: int | None = (None if furniture else 1) if sup else 0
    elif sup == UNLIMITED:
        capacity = None
    elif isinstance(sup, int) and not isinstance(sup, bool) and sup >= 1:
        capacity = sup
    else:
        raise TaxonomyError(f"'support' is true, false, a capacity (1, 2, …) or '{UNLIMITED}'", where=where)
    if capacity is None and not furniture:
        raise TaxonomyError("a support with unlimited room must be a type under 'furniture'", where=where)
    if capacity and furniture and not counts:
        raise TaxonomyError("a type under 'furniture' has unlimited room on top; give support "
                            f"'{UNLIMITED}' or move the type", where=where)
    if capacity and capacity > 1 and not counts:
        raise TaxonomyError(f"a support capacity of {capacity}: this domain has no count of things on top "
                            f"(no 'level' predicate); give 1 or '{UNLIMITED}'", where=where)
    if capacity is not None and capacity > 9:
        raise TaxonomyError(f"a support capacity of {capacity}: a counted capacity is at most 9 "
                            f"(give '{UNLIMITED}' for more; docs/household.md#capacity)", where=where)
    if capacity is not None and capacity > 1 and kind == "box":
        raise TaxonomyError(f"a support capacity of {capacity}: a box (its lid) holds one thing on top "
                            "(docs/household.md#capacity)", where=where)
    sizes = {}
    for key in ("size", "holds"):
        v = entry.get(key, 0)
        if not isinstance(v, int) or isinstance(v, bool) or not 0 <= v <= 9:
            raise TaxonomyError(f"'{key}' must be a whole number from 0 to 9", where=where)
        sizes[key] = v
    container = entry.get("container", False) is not False
    if sizes["holds"] and not container:
        raise TaxonomyError("'holds' is for containers", where=where)
    if movable and container and sizes["holds"] and sizes["holds"] >= sizes["size"]:
        # strictly smaller contents: a chain of containers cannot close into a cycle
        raise TaxonomyError(f"a graspable container holds smaller things: holds {sizes['holds']} must be below "
                            f"its size {sizes['size']}", where=where)
    return Category(name=name, type=name, kind=kind, movable=movable, support=capacity != 0, container=container,
                    openable=bool(entry.get("openable", False)), packable=bool(entry.get("packable", False)),
                    switchable=switchable, capacity=capacity, inside_capacity=inside_capacity, **sizes)


def _inside_capacity(value: object, where: str, counts: bool) -> int | None:
    """A container entry: true or 'unlimited' (any number of things inside), false, or a counted
    capacity 1 … 9 (household: a bowl holds 3) in a domain that counts inside (inner-level)."""
    if isinstance(value, bool) or value == UNLIMITED:
        return None
    if not isinstance(value, int) or value < 1:
        raise TaxonomyError(f"'container' is true, false, a capacity (1, 2, …) or '{UNLIMITED}'", where=where)
    if not counts:
        raise TaxonomyError(f"a container capacity of {value}: this domain has no count of things inside "
                            "(no 'inner-level' predicate); give true", where=where)
    if value > 9:
        raise TaxonomyError(f"a container capacity of {value}: a counted capacity is at most 9 "
                            f"(give true for any number; docs/household.md#capacity)", where=where)
    return value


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
