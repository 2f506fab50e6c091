"""The mapping table: BDDL categories and fixture sites onto a domain's taxonomy (``<domain>.bddl.json``)."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from gsr_sym.bddl.sexpr import BddlError
from gsr_sym.resources import DomainBundle
from gsr_sym.taxonomy import Category

if TYPE_CHECKING:
    from gsr_sym.bddl.knowledge import Synset

ROLES = ("drawer", "self", "area", "region", "compartment")
_SYNSET = re.compile(r"\.n\.\d+$")


@dataclass(frozen=True, slots=True)
class Entry:
    """What one BDDL category becomes: a taxonomy category, a colour, and a role per site pattern."""

    category: str
    color: str | None = None
    sites: tuple[tuple[str, str], ...] = ()  # (pattern, role); a role is a ROLES word or "surface:CATEGORY"
    # region and compartment need a taxonomy with a 'region' / 'compartment' category (household)

    def site(self, region: str) -> str | None:
        """The role of ``region`` on a target of this category: exact name, then ``*SUFFIX``, then ``*``."""
        for pat, role in self.sites:
            if pat == region:
                return role
        for pat, role in self.sites:
            if pat.startswith("*") and len(pat) > 1 and region.endswith(pat[1:]):
                return role
        for pat, role in self.sites:
            if pat == "*":
                return role
        return None


@dataclass(frozen=True, eq=False)
class BddlMap:
    """The table for one domain, checked against its taxonomy."""

    entries: dict[str, Entry]
    bundle: DomainBundle
    source: str

    def resolve(self, bddl_category: str, *, moved: bool = False) -> tuple[Entry, str] | None:
        """(entry, how it was found) for a BDDL category, or None when nothing fits.

        ``how`` is ``mapping table``, ``same name``, ``last words`` or ``a word``.
        """
        c = _SYNSET.sub("", bddl_category).lower()
        tax = self.bundle.taxonomy.categories
        if _SYNSET.search(bddl_category.lower()):
            from gsr_sym.bddl.knowledge import knowledge

            kb = knowledge()
            syn = kb.get(bddl_category) if kb is not None else None
            found = self.by_knowledge(syn, moved=moved) if syn is not None else None
            if found is not None:
                return found  # else (a taxonomy without the generic categories: gsr) the name rules below
        if c in self.entries:
            return self.entries[c], "mapping table"
        if c in tax:
            return Entry(c), "same name"
        words = [w for w in re.split(r"[_\-.]", c) if w]
        for i in range(1, len(words)):
            tail = "_".join(words[i:])
            if tail in self.entries:
                return self.entries[tail], "last words"
            if tail in tax:
                return Entry(tail), "last words"
        for w in reversed(words):
            if w in self.entries:
                return self.entries[w], "a word"
            if w in tax:
                return Entry(w), "a word"
        if _SYNSET.search(bddl_category.lower()) and "thing" in tax:
            return Entry("thing"), "not in BEHAVIOR's knowledge base: a graspable thing"
        return None

    def by_knowledge(self, syn: "Synset", *, moved: bool = False) -> tuple[Entry, str] | None:
        """A synset of BEHAVIOR's knowledge base: the table's entry or the taxonomy's category of its own
        name, then of its nearest hypernym whose category affords what the synset's abilities say
        (fixed or graspable, fillable, openable, toggleable), then the generic category of those
        abilities (a household ``thing``, ``vessel``, ``surface``, ``cupboard`` …); substances are
        ``substance``.  None only when the taxonomy has no such category (the gsr domain).

        The table is read by the synset's own name (or, for an entry keyed by a whole synset such as
        ``dish.n.02``, by that synset, so one word's other senses do not match); hypernyms match
        taxonomy categories by name.  ``moved``: the goal places it, so a ``sceneObject`` that a goal
        moves (a lawn chair carried into the garden) is taken as graspable."""
        from gsr_sym.bddl.knowledge import lemma

        tax = self.bundle.taxonomy.categories
        if syn.substance:
            return (Entry("substance"), "knowledge base: a substance") if "substance" in tax else None
        fixed = syn.fixed and not moved
        note = " (fixed in BEHAVIOR's scenes, but the goal moves it)" if syn.fixed and moved else ""
        for i, name in enumerate((syn.name, *syn.hypernyms)):
            word = lemma(name)
            entry = self.entries.get(name) or (self.entries.get(word) if i == 0 else None)
            if entry is not None and _agrees(syn, tax[entry.category], fixed):
                return entry, ("mapping table" if i == 0 else f"mapping table, hypernym {name}") + note
            if word in tax and _agrees(syn, tax[word], fixed):
                return Entry(word), ("same name" if i == 0 else f"hypernym {name}") + note
        key = ("fillable" in syn.abilities, "openable" in syn.abilities, "toggleable" in syn.abilities)
        generic = (_FIXED if fixed else _MOVABLE)[key]
        if generic not in tax:
            return None
        said = ", ".join(("fixed" if a == "sceneObject" else a) for a in syn.profile()
                         if a != "sceneObject" or fixed) or "graspable, nothing else"
        return Entry(generic), f"knowledge base abilities ({said}){note}"

    @property
    def name(self) -> str:
        """The table's file name, for messages (``gsr.bddl.json``)."""
        return Path(self.source).name

    def category(self, name: str) -> Category:
        return self.bundle.taxonomy.categories[name]


#: the generic categories of a synset no category fits, by (fillable, openable, toggleable)
_FIXED = {(False, False, False): "surface", (True, False, False): "receptacle", (True, True, False): "cupboard",
          (False, True, False): "hatch", (False, False, True): "fixed_appliance", (True, False, True): "basin",
          (False, True, True): "hatch_appliance", (True, True, True): "cupboard_appliance"}
_MOVABLE = {(False, False, False): "thing", (True, False, False): "vessel", (True, True, False): "lidded_vessel",
            (False, True, False): "openable_thing", (False, False, True): "appliance",
            (True, False, True): "vessel_appliance", (False, True, True): "openable_appliance",
            (True, True, True): "lidded_appliance"}
#: categories the importer makes itself (parts, regions): never a synset's
_MADE = frozenset({"region", "compartment", "drawer", "lid", "substance"})


def _agrees(syn: "Synset", cat: Category, fixed: bool) -> bool:
    """Whether a taxonomy category affords what the synset's abilities say: fixed things are not
    graspable (and graspable ones are), fillable is a container, openable opens, toggleable switches."""
    if cat.name in _MADE or cat.kind == "part":
        return False
    ab = syn.abilities
    return (fixed != cat.movable and ("fillable" in ab) == cat.container and ("openable" in ab) == cat.openable
            and ("toggleable" in ab) == cat.switchable)


def load_map(bundle: DomainBundle) -> BddlMap:
    """The table beside the domain file (``domains/gsr.bddl.json`` for ``gsr``).

    Raises:
        BddlError: no table, or an entry naming a category the taxonomy lacks or an unknown role.
    """
    from gsr_sym._io import read_json

    path = Path(bundle.path).with_name(Path(bundle.path).stem + ".bddl.json")
    if not path.is_file():
        raise BddlError(f"no BDDL mapping table beside the domain (expected {path.name})", where=str(bundle.path))
    data = read_json(path, error=BddlError)
    if not isinstance(data, dict) or not isinstance(data.get("categories"), dict):
        raise BddlError("expected an object with a 'categories' object", where=str(path))
    tax = bundle.taxonomy.categories
    entries: dict[str, Entry] = {}
    for key, raw in data["categories"].items():
        where = f"{path}: categories.{key}"
        if isinstance(raw, str):
            raw = {"category": raw}
        if not isinstance(raw, dict) or not isinstance(raw.get("category"), str) \
                or not set(raw) <= {"category", "color", "sites"}:
            raise BddlError("expected a category name or {category, color, sites}", where=where)
        if raw["category"] not in tax:
            from gsr_sym._suggest import did_you_mean

            raise BddlError(f"the taxonomy has no category '{raw['category']}'{did_you_mean(raw['category'], tax)}",
                            where=where)
        color = raw.get("color")
        if color is not None and color not in bundle.taxonomy.colors:
            raise BddlError(f"'{color}' is not a colour of the palette", where=where)
        sites = []
        for pat, role in (raw.get("sites") or {}).items():
            if isinstance(role, dict) and set(role) == {"surface"} and role["surface"] in tax:
                role = f"surface:{role['surface']}"
            elif role not in ROLES:
                raise BddlError(f"site '{pat}': a role is one of {list(ROLES)} or {{\"surface\": CATEGORY}}",
                                where=where)
            need = {"region": "region", "compartment": "compartment"}.get(role)
            if need is not None and need not in tax:
                raise BddlError(f"site '{pat}': the role '{role}' needs a '{need}' category in the taxonomy",
                                where=where)
            sites.append((pat, role))
        entries[key] = Entry(raw["category"], color, tuple(sites))
    return BddlMap(entries, bundle, str(path))
