"""The documentation's examples run and show real output.

Every ```python block in docs/*.md is executed (cwd = the repository root). In every ```console
block, each ``$ gsr-sym …`` command is run (``gsr-sym`` becomes ``python -m gsr_sym``, through the
shell so that ``; echo "exit $?"`` works) and the output lines shown under it must appear in its real
output (stdout and stderr, one stream), in order, with whitespace normalised. A line ``…`` (or ``...``) stands for
lines left out; a line ending in ``…`` matches any line that begins with the text before it.
Relative links between the pages must resolve, and the index must link every page.
"""

from __future__ import annotations

import contextlib
import io
import os
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
DOCS = ROOT / "docs"
PAGES = sorted(DOCS.glob("*.md"))
ELLIPSES = ("…", "...")


@dataclass(frozen=True)
class Block:
    page: str
    line: int  # 1-based line of the opening fence
    lang: str
    text: str

    @property
    def id(self) -> str:
        return f"{self.page}:{self.line}"


def _blocks(path: Path) -> list[Block]:
    out: list[Block] = []
    lang, start, body = None, 0, []
    for i, line in enumerate(path.read_text(encoding="utf-8").splitlines(), 1):
        fence = re.match(r"^\s*```+\s*([\w+-]*)", line)
        if lang is None:
            if fence:
                lang, start, body = fence.group(1).lower(), i, []
        elif re.match(r"^\s*```+\s*$", line):
            out.append(Block(path.name, start, lang, "\n".join(body) + "\n"))
            lang = None
        else:
            body.append(line)
    assert lang is None, f"{path.name}:{start}: unclosed code fence"
    return out


ALL = [b for p in PAGES for b in _blocks(p)]
PYTHON = [b for b in ALL if b.lang in ("python", "py")]
CONSOLE = [b for b in ALL if b.lang == "console"]


def _norm(line: str) -> str:
    return " ".join(line.split())


def _commands(block: Block) -> list[tuple[str, list[str]]]:
    """(command, expected output lines) for each ``$ `` line of a console block."""
    out: list[tuple[str, list[str]]] = []
    for line in block.text.splitlines():
        if line.startswith("$ "):
            out.append((line[2:].strip(), []))
        elif out:
            out[-1][1].append(line)
        elif line.strip():
            pytest.fail(f"{block.id}: output before the first '$ ' command: {line!r}")
    return out


_GSR = re.compile(r"(^|[;&|(]\s*)gsr-sym(?=\s|$)")


def _shell(command: str) -> str:
    python = f"{shlex.quote(sys.executable)} -m gsr_sym"
    return _GSR.sub(lambda m: m.group(1) + python, command)


def _matches(expected: str, actual: str) -> bool:
    if expected == actual:
        return True
    for e in ELLIPSES:
        if expected.endswith(e) and expected != e:
            return actual.startswith(expected[: -len(e)].rstrip())
    return False


def check_output(expected_lines: list[str], output: str) -> str | None:
    """None when every shown line appears in ``output`` in order, else what is missing."""
    actual = [_norm(a) for a in output.splitlines()]
    pos = 0
    for raw in expected_lines:
        exp = _norm(raw)
        if not exp or exp in ELLIPSES:
            continue
        for j in range(pos, len(actual)):
            if _matches(exp, actual[j]):
                pos = j + 1
                break
        else:
            return f"line not found (in order): {raw!r}"
    return None


def test_the_docs_have_examples():
    assert PAGES, "no docs/*.md"
    for page in PAGES:
        blocks = [b for b in ALL if b.page == page.name and b.lang in ("python", "py", "console")]
        assert blocks, f"{page.name} has no runnable example"


@pytest.mark.parametrize("block", PYTHON, ids=[b.id for b in PYTHON])
def test_python_example(block: Block, monkeypatch):
    monkeypatch.chdir(ROOT)
    code = compile(block.text, f"docs/{block.id}", "exec")
    with contextlib.redirect_stdout(io.StringIO()):
        exec(code, {"__name__": "__docs__"})


@pytest.mark.parametrize("block", CONSOLE, ids=[b.id for b in CONSOLE])
def test_console_example(block: Block):
    commands = _commands(block)
    assert commands, f"{block.id}: a console block without a '$ ' command"
    env = {**os.environ, "NO_COLOR": "1", "PYTHONIOENCODING": "utf-8"}
    env.pop("GSR_SYM_HOME", None)
    for command, expected in commands:
        assert command.startswith("gsr-sym"), f"{block.id}: only '$ gsr-sym …' commands are run: {command!r}"
        run = subprocess.run(_shell(command), shell=True, cwd=ROOT, env=env, stdout=subprocess.PIPE,
                             stderr=subprocess.STDOUT, text=True, encoding="utf-8", timeout=120)
        output = run.stdout
        assert "Traceback" not in output and "internal error" not in output, f"{block.id}: {command}\n{output}"
        problem = check_output(expected, output)
        assert problem is None, f"{block.id}: $ {command}\n{problem}\n--- real output ---\n{output}"


def test_the_matcher():
    out = "a  b\nresult: VALID · goal\nlast line here\n"
    assert check_output(["a b", "…", "last line…"], out) is None
    assert check_output(["result: VALID · goal", "a b"], out) is not None   # order matters
    assert check_output(["last line"], out) is not None                     # whole lines, unless elided


_LINK = re.compile(r"\]\(([^)\s]+)\)")


@pytest.mark.parametrize("page", PAGES, ids=[p.name for p in PAGES])
def test_relative_links_resolve(page: Path):
    text = page.read_text(encoding="utf-8")
    text = re.sub(r"```.*?```", "", text, flags=re.S)
    for target in _LINK.findall(text):
        if re.match(r"^[a-z]+:", target):
            continue
        path, _, anchor = target.partition("#")
        dest = (page.parent / path).resolve() if path else page
        assert dest.exists(), f"{page.name}: broken link {target}"
        if anchor and dest.suffix == ".md":
            assert anchor in _anchors(dest), f"{page.name}: no heading for #{anchor} in {dest.name}"


def _anchors(page: Path) -> set[str]:
    """GitHub-style heading anchors."""
    out = set()
    for line in page.read_text(encoding="utf-8").splitlines():
        m = re.match(r"^#{1,6}\s+(.*)$", line)
        if m:
            slug = re.sub(r"[^\w\- ]", "", m.group(1).strip().lower().replace("`", ""))
            out.add(slug.replace(" ", "-"))
    return out


def test_the_index_links_every_page():
    index = (DOCS / "index.md").read_text(encoding="utf-8")
    for page in PAGES:
        if page.name != "index.md":
            assert f"]({page.name})" in index, f"index.md does not link {page.name}"
