"""S-expressions with line numbers, for PDDL domains, problems and goals."""

from __future__ import annotations

import re
from dataclasses import dataclass

from gsr_sym.errors import PDDLError

#: Deepest nesting of parentheses accepted (goals and domains are a few levels deep; the
#: formula code recurses once per level, so this keeps it far from Python's stack limit).
MAX_DEPTH = 100

_TOKEN = re.compile(r"(\s+)|(;[^\n]*)|(\()|(\))|([^\s();]+)")


@dataclass(frozen=True, slots=True)
class SExpr:
    """A list node: ``items`` are SExpr or lowercase atom strings."""

    items: tuple["SExpr | str", ...]
    line: int

    def head(self) -> str | None:
        first = self.items[0] if self.items else None
        return first if isinstance(first, str) else None


def parse_sexprs(text: str, *, source: str = "<string>", max_depth: int = MAX_DEPTH) -> list[SExpr | str]:
    """Parse ``text`` into top-level s-expressions; names are lowercased (PDDL is case-insensitive).

    One pass, no recursion: linear in the length of ``text``.

    Raises:
        PDDLError: on unbalanced parentheses or nesting deeper than ``max_depth``, naming the line.
    """
    stack: list[tuple[list, int]] = []
    top: list[SExpr | str] = []
    line = 1
    for m in _TOKEN.finditer(text):
        space, comment, opened, closed, atom = m.groups()
        if space:
            line += space.count("\n")
        elif opened:
            if len(stack) >= max_depth:
                raise PDDLError(f"nested more than {max_depth} levels deep (the limit of gsr-sym's reader)",
                                where=f"{source}:{line}")
            stack.append(([], line))
        elif closed:
            if not stack:
                raise PDDLError("unexpected ')'", where=f"{source}:{line}")
            items, start = stack.pop()
            (stack[-1][0] if stack else top).append(SExpr(tuple(items), start))
        elif atom:
            (stack[-1][0] if stack else top).append(atom.lower())
        del comment
    if stack:
        raise PDDLError("unclosed '(' (missing ')')", where=f"{source}:{stack[-1][1]}")
    return top
