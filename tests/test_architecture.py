"""The import graph is one-way (docs/architecture.md): the layers contract in pyproject.toml
holds, no two modules import each other through any chain, and the core starts without the heavy
libraries."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent


def _graph():
    grimp = pytest.importorskip("grimp")
    return grimp.build_graph("gsr_sym")


def test_the_layers_contract_holds():
    """import-linter's layers contract, as `lint-imports` runs it (function-level imports count)."""
    from importlinter.cli import lint_imports

    assert lint_imports(config_filename=str(ROOT / "pyproject.toml"), no_cache=True, no_logo=True) == 0


def test_no_module_imports_itself_through_a_chain():
    nx = pytest.importorskip("networkx")
    graph = _graph()
    g = nx.DiGraph()
    for m in graph.modules:
        g.add_node(m)
        g.add_edges_from((m, i) for i in graph.find_modules_directly_imported_by(m))
    circles = [sorted(c) for c in nx.strongly_connected_components(g) if len(c) > 1]
    assert circles == []


def test_the_contract_catches_an_upward_import(tmp_path):
    """The contract is not vacuous: a lazy import of the bench inside a core module breaks it."""
    subprocess.run(["cp", "-r", str(ROOT / "gsr_sym"), str(ROOT / "pyproject.toml"), str(tmp_path)], check=True)
    with open(tmp_path / "gsr_sym" / "render.py", "a", encoding="utf-8") as f:
        f.write("\n\ndef _upward():\n    from gsr_sym.bench import runner  # noqa: F401\n")
    code = "from importlinter.cli import lint_imports; raise SystemExit(lint_imports(no_cache=True, no_logo=True))"
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, capture_output=True, text=True)
    assert r.returncode == 1, r.stdout + r.stderr
    assert "gsr_sym.render is not allowed to import gsr_sym.bench" in r.stdout


@pytest.mark.parametrize("module", ["gsr_sym", "gsr_sym.cli", "gsr_sym.verify", "gsr_sym.tasks", "gsr_sym.env",
                                    "gsr_sym.policy", "gsr_sym.bench"])
def test_heavy_libraries_load_lazily(module):
    code = (f"import sys, {module}; heavy = {{'torch', 'pybullet', 'unified_planning', 'transformers', 'gymnasium'}}; "
            "print(sorted(heavy & set(sys.modules)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_every_top_level_module_has_a_layer():
    """A new module cannot escape the contract by not being named in it."""
    import tomllib

    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    (contract,) = [c for c in config["tool"]["importlinter"]["contracts"] if c["type"] == "layers"]
    named = {m.strip() for layer in contract["layers"] for m in layer.replace(":", "|").split("|")}
    pkg = ROOT / "gsr_sym"
    present = {p.stem for p in pkg.glob("*.py") if p.stem != "__init__"}
    present |= {p.parent.name for p in pkg.glob("*/__init__.py")}
    assert sorted(present - named) == []
    assert sorted(named - present) == []


@pytest.mark.parametrize("old, new", [("gsr_sym.bench.generate", "gsr_sym.tasks.generate"),
                                      ("gsr_sym.bench.freeze", "gsr_sym.tasks.freeze"),
                                      ("gsr_sym.bench.families", "gsr_sym.tasks.families"),
                                      ("gsr_sym.bench.assets", "gsr_sym.tasks.assets"),
                                      ("gsr_sym.bench.env", "gsr_sym.env.gym_env"),
                                      ("gsr_sym.bench.noise", "gsr_sym.env.noise"),
                                      ("gsr_sym.bench.policies", "gsr_sym.policy.registry"),
                                      ("gsr_sym.policy.prompt", "gsr_sym.prompt")])
def test_moved_modules_keep_their_old_names(old, new):
    import importlib
    import sys

    moved = importlib.import_module(new)
    importlib.import_module(old)
    assert sys.modules[old] is moved
    name = moved.__all__[0] if hasattr(moved, "__all__") else next(k for k in vars(moved) if not k.startswith("_"))
    code = f"from {old} import {name} as a; from {new} import {name} as b; assert a is b"
    subprocess.run([sys.executable, "-c", code], check=True)
