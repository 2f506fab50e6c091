"""Task families: the declarative goal verifiers of ``verifiers/*.toml``."""

from __future__ import annotations

import functools
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path

from gsr_sym._suggest import did_you_mean
from gsr_sym.errors import GoalError
from gsr_sym.resources import verifiers_dir

_KEYS = {"family", "suite", "suite_name", "cells", "instruction", "paraphrases", "roles", "goal", "progress", "notes"}
_ROLE = re.compile(r"\{([a-z_][a-z0-9_]*)\}")


@dataclass(frozen=True, slots=True)
class Family:
    """One task family: its instruction(s), roles and formal goal template."""

    family: str
    suite: str
    suite_name: str
    cells: tuple[str, ...]
    instruction: str
    paraphrases: tuple[str, ...]
    roles: tuple[str, ...]
    goal: str
    progress: str
    notes: str
    path: Path

    def goal_for(self, roles: dict[str, str]) -> str:
        """The goal with each ``{role}`` replaced by its node id.

        Raises:
            GoalError: a role the scene does not name.
        """
        def sub(m: re.Match) -> str:
            key = m.group(1)
            if key not in roles:
                raise GoalError(f"the scene names no role '{key}'{did_you_mean(key, roles)}",
                                where=f"{self.path.name}: goal")
            return roles[key]

        return " ".join(_ROLE.sub(sub, self.goal).split())


def _load(path: Path) -> Family:
    from gsr_sym._io import read_text

    text = read_text(path, error=GoalError)
    try:
        data = tomllib.loads(text)  # refuses duplicate keys itself
    except tomllib.TOMLDecodeError as exc:
        raise GoalError(f"cannot read the task family: {exc}", where=str(path)) from None
    for k in data:
        if k not in _KEYS:
            raise GoalError(f"unknown key '{k}'{did_you_mean(k, _KEYS)}", where=str(path))
    for k in ("family", "suite", "cells", "instruction", "goal"):
        if k not in data:
            raise GoalError(f"missing key '{k}'", where=str(path))
    if data.get("progress", "literals") != "literals":
        raise GoalError(f"unknown progress rule {data['progress']!r} (known: 'literals')", where=str(path))
    used = set(_ROLE.findall(data["goal"]))
    roles = tuple(data.get("roles", ()))
    if used - set(roles):
        raise GoalError(f"the goal uses undeclared role(s) {sorted(used - set(roles))}", where=str(path))
    return Family(data["family"], data["suite"], data.get("suite_name", data["suite"]), tuple(data["cells"]),
                  data["instruction"], tuple(data.get("paraphrases", ())), roles, data["goal"],
                  data.get("progress", "literals"), data.get("notes", ""), path)


@functools.lru_cache(maxsize=4)
def load_families(folder: str | None = None) -> dict[str, Family]:
    """Every family file of ``folder`` (default ``verifiers/``), by family name."""
    root = Path(folder) if folder else verifiers_dir()
    out: dict[str, Family] = {}
    for path in sorted(root.glob("*.toml")):
        fam = _load(path)
        if fam.family in out:
            raise GoalError(f"family '{fam.family}' is defined twice", where=str(path))
        out[fam.family] = fam
    return out


def family_for_cell(cell: str) -> Family:
    for fam in load_families().values():
        if cell in fam.cells:
            return fam
    cells = [c for f in load_families().values() for c in f.cells]
    raise GoalError(f"no task family scores cell '{cell}'{did_you_mean(cell, cells)}")
