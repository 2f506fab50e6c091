"""The worked examples of ``problems/examples/``: named plan files shared by the tests and the docs."""

from __future__ import annotations

from gsr_sym.plan_file import PlanFile, load_plan
from gsr_sym.resources import problems_dir


def example_names() -> list[str]:
    """Every plan file in problems/examples (scene files excluded)."""
    folder = problems_dir() / "examples"
    return sorted(p.stem for p in folder.glob("*.json") if not p.name.endswith(".scene.json"))


def load_example(name: str) -> PlanFile:
    return load_plan(problems_dir() / "examples" / f"{name}.json")
