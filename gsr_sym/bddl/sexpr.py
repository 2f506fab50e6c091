"""S-expressions with line and column, case kept, for BDDL files (LIBERO and BEHAVIOR)."""

from __future__ import annotations

import re
from dataclasses import dataclass

from gsr_sym.errors import GsrError, shown

#: Deepest nesting accepted; a BDDL goal is a few levels deep, and the importer recurses once per level.
MAX_DEPTH = 100

_TOKEN = re.compile(r"(\s+)|(;[^\n]*)|(\()|(\))|([^\s();]+)")


class BddlError(GsrError):
    """A BDDL file cannot be read or imported (names the file, line and column)."""


@dataclass(frozen=True, slots=True)
class Sym:
    """An atom as written (case kept); ``key`` is its lowercase form for keyword matching."""

    text: str
    line: int
    col: int

    @property
    def key(self) -> str:
        return self.text.lower()


@dataclass(frozen=True, slots=True)
class Expr:
    """A parenthesised list; ``start``/``end`` are offsets into the source text (``end`` past ``)``)."""

    items: tuple["Expr | Sym", ...]
    line: int
    col: int
    start: int
    end: int

    @property
    def head(self) -> str | None:
        """The lowercase first atom, or None."""
        first = self.items[0] if self.items else None
        return first.key if isinstance(first, Sym) else None


def at(source: str, node: "Expr | Sym") -> str:
    """``file:line:col`` of a node, for error messages."""
    return f"{source}:{node.line}:{node.col}"


def parse(text: str, *, source: str = "<string>", max_depth: int = MAX_DEPTH,
          single: bool = False) -> list[Expr | Sym]:
    """Top-level s-expressions of ``text``; one pass, no recursion, linear in its length.

    With ``single``, text after the first top-level expression is refused as soon as it is met (the
    rest of the file is not tokenised).

    Raises:
        BddlError: on unbalanced parentheses or nesting deeper than ``max_depth``, naming line and column.
    """
    stack: list[tuple[list, int, int, int]] = []
    top: list[Expr | Sym] = []
    line, line_start = 1, 0
    for m in _TOKEN.finditer(text):
        space, _comment, opened, closed, atom = m.groups()
        col = m.start() - line_start + 1
        if space:
            n = space.count("\n")
            if n:
                line += n
                line_start = m.start() + space.rindex("\n") + 1
        elif single and top and not _comment:
            raise BddlError("unexpected ')'" if closed else "text after the problem's closing ')'",
                            where=f"{source}:{line}:{col}")
        elif opened:
            if len(stack) >= max_depth:
                raise BddlError(f"nested more than {max_depth} levels deep (the limit of gsr-sym's reader)",
                                where=f"{source}:{line}:{col}")
            stack.append(([], line, col, m.start()))
        elif closed:
            if not stack:
                raise BddlError("unexpected ')'", where=f"{source}:{line}:{col}")
            items, sl, sc, so = stack.pop()
            (stack[-1][0] if stack else top).append(Expr(tuple(items), sl, sc, so, m.end()))
        elif atom:
            (stack[-1][0] if stack else top).append(Sym(atom, line, col))
    if stack:
        _, sl, sc, _ = stack[-1]
        raise BddlError("unclosed '(' (missing ')')", where=f"{source}:{sl}:{sc}")
    return top


def describe(node: Expr | Sym, text: str, limit: int = 80) -> str:
    """A short echo of a node for messages (its source text, cut and escaped)."""
    if isinstance(node, Sym):
        return shown(node.text, limit)
    return shown(" ".join(text[node.start:node.end].split()), limit)
