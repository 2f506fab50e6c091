"""The GSR-Bench asset catalogue (``domains/gsr.assets.json``): 63 object types in five groups."""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass

from gsr_sym.errors import TaxonomyError
from gsr_sym.resources import domains_dir


@dataclass(frozen=True, slots=True)
class Asset:
    name: str
    group: str
    category: str
    color: str | None
    graspable: bool
    container: bool
    articulated: bool
    appliance: bool
    size: tuple[float, float, float]
    drawers: int = 0


@functools.lru_cache(maxsize=1)
def catalogue() -> dict[str, Asset]:
    """Every asset by name, in file order."""
    path = domains_dir() / "gsr.assets.json"
    from gsr_sym._io import read_json

    data = read_json(path, error=TaxonomyError)
    out: dict[str, Asset] = {}
    for i, a in enumerate(data["assets"]):
        try:
            out[a["name"]] = Asset(a["name"], a["group"], a["category"], a.get("color"), bool(a["graspable"]),
                                   bool(a["container"]), bool(a["articulated"]), bool(a["appliance"]),
                                   tuple(float(x) for x in a["size"]), int(a.get("drawers", 0)))  # type: ignore[arg-type]
        except (KeyError, TypeError, ValueError) as exc:
            raise TaxonomyError(f"malformed asset: {exc}", where=f"{path}: assets[{i}]") from None
    return out


def groups() -> dict[str, str]:
    data = json.loads((domains_dir() / "gsr.assets.json").read_text(encoding="utf-8"))
    return dict(data["groups"])
