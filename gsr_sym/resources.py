"""Where the repository's data lives: ``domains/`` (PDDL + taxonomy), ``problems/``, ``verifiers/``.

In a source checkout (and an editable install) these are the top-level
folders; a wheel carries copies under ``gsr_sym/_data``.  ``GSR_SYM_HOME``
overrides both.
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass
from pathlib import Path

from gsr_sym._suggest import did_you_mean
from gsr_sym.errors import PDDLError
from gsr_sym.pddl.domain import Domain, load_domain
from gsr_sym.taxonomy import Taxonomy, load_taxonomy


@functools.lru_cache(maxsize=1)
def home() -> Path:
    """The folder holding ``domains/``, ``problems/`` and ``verifiers/``."""
    env = os.environ.get("GSR_SYM_HOME")
    if env:
        return Path(env)
    here = Path(__file__).resolve().parent
    for cand in (here / "_data", here.parent):
        if (cand / "domains").is_dir():
            return cand
    return here.parent


def domains_dir() -> Path:
    return home() / "domains"


def problems_dir() -> Path:
    return home() / "problems"


def verifiers_dir() -> Path:
    return home() / "verifiers"


@dataclass(frozen=True, eq=False)
class DomainBundle:
    """A PDDL domain with the category taxonomy that maps scene graphs onto it."""

    domain: Domain
    taxonomy: Taxonomy
    path: Path


def domain_names() -> list[str]:
    return sorted(p.stem for p in domains_dir().glob("*.pddl"))


def resolve_domain(name_or_path: str | Path, *, base: Path | None = None) -> DomainBundle:
    """A domain by name (a file in ``domains/``) or by path.

    The taxonomy is the file beside it named ``<stem>.taxonomy.json``.

    Raises:
        PDDLError: for an unknown name (with a suggestion) or an unreadable file.
    """
    text = str(name_or_path)
    path = Path(text)
    if not (text.endswith(".pddl") or os.sep in text or "/" in text):
        path = domains_dir() / f"{text}.pddl"
        if not path.is_file():
            raise PDDLError(f"unknown domain '{text}'{did_you_mean(text, domain_names())}; "
                            f"known: {', '.join(domain_names())}")
    elif not path.is_absolute() and base is not None:
        path = base / path
    domain = load_domain(path)
    tax_path = path.with_name(path.stem + ".taxonomy.json")
    if not tax_path.is_file():
        raise PDDLError(f"no taxonomy beside the domain (expected {tax_path.name})", where=str(path))
    return DomainBundle(domain, load_taxonomy(tax_path, domain), path)
