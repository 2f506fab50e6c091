"""BEHAVIOR-1K's knowledge base, read from the ``bddl`` package's data at run time (never copied).

The ``bddl`` package (BEHAVIOR's BDDL library, ``pip install bddl``) ships
``generated_data/output_hierarchy_properties.json``: the WordNet hierarchy of every synset BEHAVIOR
uses, each node with its abilities (``openable``, ``fillable``, ``toggleable``, ``sceneObject`` — a
fixed part of the scene —, ``liquid``, ``visualSubstance`` …), and ``activity_definitions/<activity>/
problemN.bddl``, the activities themselves.  This module finds the package's folder without importing
it (its ``__init__`` pulls ``future`` and ``nltk``), parses the hierarchy once and answers:

- :func:`knowledge` — the :class:`Knowledge` (abilities and hypernym chain of each synset), or None
  when the package is not installed;
- :func:`activity_files` — every activity's problem files, sorted;
- :func:`remover` — what a synset wipes off things and on what condition (BEHAVIOR's
  ``particleRemover``, from ``generated_data/propagated_annots_params.json``).

Nothing here reaches the network: the data is the installed package's.
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

#: abilities that make a synset a substance (not a scene-graph object that can be placed)
SUBSTANCE = frozenset({"substance", "liquid", "visualSubstance", "physicalSubstance", "macroPhysicalSubstance",
                       "microPhysicalSubstance"})
#: the abilities the household mapping reads (the rest — dustyable, stainable … — are states the
#: domain has no words for)
READ = ("sceneObject", "fillable", "openable", "toggleable")


@dataclass(frozen=True, slots=True)
class Synset:
    """One synset of the hierarchy: its abilities and its hypernyms, nearest first."""

    name: str
    abilities: frozenset[str]
    hypernyms: tuple[str, ...]

    @property
    def fixed(self) -> bool:
        """A fixed part of the scene (BEHAVIOR's ``sceneObject``: a cabinet, a countertop, a lawn)."""
        return "sceneObject" in self.abilities

    @property
    def substance(self) -> bool:
        return bool(self.abilities & SUBSTANCE) and "nonSubstance" not in self.abilities

    def profile(self) -> tuple[str, ...]:
        """The abilities the mapping reads, in a fixed order (``("sceneObject", "fillable")``)."""
        return tuple(a for a in READ if a in self.abilities)


@dataclass(frozen=True, eq=False)
class Knowledge:
    synsets: dict[str, Synset]
    root: Path  # the package's folder
    version: str

    def get(self, name: str) -> Synset | None:
        return self.synsets.get(name.lower())


def package_root() -> Path | None:
    """The installed ``bddl`` package's folder, or None (found without importing it)."""
    try:
        spec = importlib.util.find_spec("bddl")
    except (ImportError, ValueError):
        return None
    if spec is None or not spec.submodule_search_locations:
        return None
    root = Path(next(iter(spec.submodule_search_locations)))
    return root if (root / "generated_data" / "output_hierarchy_properties.json").is_file() else None


def _version(root: Path) -> str:
    from importlib import metadata

    try:
        return metadata.version("bddl")
    except metadata.PackageNotFoundError:
        return "unknown"


@lru_cache(maxsize=1)
def knowledge() -> Knowledge | None:
    """The knowledge base of the installed ``bddl`` package, parsed once; None without the package."""
    root = package_root()
    if root is None:
        return None
    import json

    with open(root / "generated_data" / "output_hierarchy_properties.json", encoding="utf-8") as fh:
        tree = json.load(fh)
    parents: dict[str, list[str]] = {}
    abilities: dict[str, frozenset[str]] = {}
    stack: list[tuple[dict, str | None]] = [(tree, None)]
    while stack:  # a synset may sit under several parents (an apple is a pome and an edible fruit)
        node, up = stack.pop()
        name = str(node.get("name", "")).lower()
        ups = parents.setdefault(name, [])
        if up is not None and up not in ups:
            ups.append(up)
        if name not in abilities:
            abilities[name] = frozenset((node.get("abilities") or {}).keys())
        stack.extend((c, name) for c in reversed(node.get("children") or ()))
    synsets = {}
    for name, ab in abilities.items():
        # hypernyms nearest first: breadth first over every parent, in file order
        chain: list[str] = []
        seen, frontier = {name}, [name]
        while frontier:
            nxt = []
            for s in frontier:
                for up in parents.get(s, ()):
                    if up not in seen:
                        seen.add(up)
                        chain.append(up)
                        nxt.append(up)
            frontier = nxt
        synsets[name] = Synset(name, ab, tuple(chain))
    return Knowledge(synsets, root, _version(root))


@lru_cache(maxsize=1)
def _params() -> dict:
    root = package_root()
    path = root / "generated_data" / "propagated_annots_params.json" if root is not None else None
    if path is None or not path.is_file():
        return {}
    import json

    with open(path, encoding="utf-8") as fh:
        return json.load(fh)


def params(synset: str) -> dict:
    """Every annotation of ``synset`` with its parameters (``{"heatSource": {"requires_inside": 1.0,
    …}, "cookable": {…}, …}``), from ``propagated_annots_params.json``; empty when unknown."""
    entry = _params().get(synset.lower())
    return entry if isinstance(entry, dict) else {}


def remover(synset: str) -> dict[str, tuple[tuple[str, str], ...] | None] | None:
    """BEHAVIOR's ``particleRemover`` annotation of ``synset``: each substance synset it names, with the
    conditions (``(("saturated", "water.n.06"),)``: only while soaked with water; empty: always; None: it
    cannot remove that substance), and under the keys ``*visual``, ``*fluid``, ``*non_fluid`` its
    defaults for the substances it does not name (by kind: a visual substance such as dust, a liquid,
    any other physical substance such as crumbs); None when the synset removes nothing (or the package is not
    installed)."""
    entry = _params().get(synset.lower())
    raw = entry.get("particleRemover") if isinstance(entry, dict) else None
    if not isinstance(raw, dict):
        return None

    def read(conds: object) -> tuple[tuple[str, str], ...] | None:
        if isinstance(conds, list) and all(isinstance(c, list) and len(c) == 2 for c in conds):
            return tuple((str(c[0]), str(c[1]).lower()) for c in conds)
        return None

    conditions = raw.get("conditions", raw)
    out: dict[str, tuple[tuple[str, str], ...] | None] = {
        str(sub).lower(): read(conds) for sub, conds in conditions.items() if isinstance(conds, (list, type(None)))}
    for kind in ("visual", "fluid", "non_fluid"):
        out[f"*{kind}"] = read(raw.get(f"default_{kind}_conditions"))
    return out


def substance_kind(synset: str) -> str | None:
    """``visual`` (dust, a stain), ``fluid`` (a liquid) or ``non_fluid`` (another physical substance:
    crumbs): which default conditions of a remover apply to it; None for what is no substance."""
    kb = knowledge()
    syn = kb.get(synset) if kb is not None else None
    if syn is None or not syn.substance:
        return None
    if "visualSubstance" in syn.abilities:
        return "visual"
    return "fluid" if "liquid" in syn.abilities else "non_fluid"


def activity_files(problems: str = "problem0.bddl") -> list[Path]:
    """Every activity's problem file of the installed package (``problem0.bddl`` of each, or ``*`` for
    all instances), sorted by activity; empty without the package."""
    root = package_root()
    if root is None:
        return []
    return sorted((root / "activity_definitions").glob(f"*/{problems}"))


def lemma(synset: str) -> str:
    """``bottle__of__apple_juice.n.01`` → ``bottle__of__apple_juice``; ``table.n.02`` → ``table``."""
    head, sep, _ = synset.lower().partition(".n.")
    return head if sep else synset.lower()


__all__ = ["Knowledge", "SUBSTANCE", "Synset", "activity_files", "knowledge", "lemma", "package_root", "params", "remover", "substance_kind"]
