"""Read a BDDL problem (LIBERO's or BEHAVIOR's) into a typed, immutable task; no mapping to a domain yet."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from gsr_sym.bddl.sexpr import MAX_DEPTH, BddlError, Expr, Sym, at, describe, parse

#: The size cap of a BDDL file: BEHAVIOR-1K's largest problem is 7.5 kB, LIBERO's a few kB.
MAX_BDDL_BYTES = 1_000_000
#: Sections a problem may have; anything else is an error naming it.
_SECTIONS = {":domain", ":language", ":regions", ":fixtures", ":objects", ":obj_of_interest", ":init", ":goal",
             ":demonstration"}


@dataclass(frozen=True, slots=True)
class Region:
    """A LIBERO region: ``name`` of ``target`` (a fixture or object); ``ranges`` are (x0, y0, x1, y1) boxes."""

    name: str
    target: str
    ranges: tuple[tuple[float, float, float, float], ...]
    line: int
    col: int

    @property
    def full_name(self) -> str:
        """How init and goal name it: ``<target>_<name>`` (``main_table_plate_region``)."""
        return f"{self.target}_{self.name}"


@dataclass(frozen=True, slots=True)
class Declared:
    """An object or fixture: its name and BDDL category, where it was declared."""

    name: str
    category: str
    fixture: bool
    line: int
    col: int


@dataclass(frozen=True, eq=False)
class BddlTask:
    """A BDDL problem as written: ``dialect`` is ``libero`` (has ``:regions`` or ``:fixtures``) or ``behavior``."""

    name: str
    domain: str
    language: str
    objects: tuple[Declared, ...]
    regions: tuple[Region, ...]
    init: tuple[Expr, ...]
    goal: Expr | None
    dialect: str
    source: str
    text: str  # the source text, for messages that echo a node

    def where(self, node: Expr | Sym) -> str:
        return at(self.source, node)

    def echo(self, node: Expr | Sym) -> str:
        return describe(node, self.text)


def read_bddl(path: str | Path, *, max_bytes: int | None = None) -> BddlTask:
    """Read a BDDL file (bounded — at most ``MAX_BDDL_BYTES``, or ``GSR_SYM_MAX_BYTES`` when lower —,
    regular files only).

    Raises:
        BddlError: unreadable file or malformed problem, naming file, line and column.
    """
    from gsr_sym._io import max_bytes as default_cap, read_text

    text = read_text(path, cap=max_bytes if max_bytes is not None else min(default_cap(), MAX_BDDL_BYTES),
                     error=BddlError)
    return parse_bddl(text, source=str(path))


def parse_bddl(text: str, *, source: str = "<string>", max_depth: int = MAX_DEPTH) -> BddlTask:
    """Parse BDDL text; linear in its length.

    Raises:
        BddlError: naming ``source:line:col`` of the first problem.
    """
    top = parse(text, source=source, max_depth=max_depth, single=True)
    if not top:
        raise BddlError("empty file; expected (define (problem …) …)", where=f"{source}:1:1")
    if len(top) > 1:
        raise BddlError("text after the problem's closing ')'", where=at(source, top[1]))
    root = top[0]
    if not isinstance(root, Expr) or root.head != "define":
        raise BddlError("expected (define (problem NAME) …)", where=at(source, root))
    if len(root.items) < 2 or not isinstance(root.items[1], Expr) or root.items[1].head != "problem" \
            or len(root.items[1].items) != 2 or not isinstance(root.items[1].items[1], Sym):
        raise BddlError("expected (problem NAME) after define", where=at(source, root.items[1] if len(root.items) > 1
                                                                         else root))
    name = root.items[1].items[1].text  # type: ignore[union-attr]
    seen: dict[str, Expr] = {}
    for sec in root.items[2:]:
        if not isinstance(sec, Expr) or sec.head is None:
            raise BddlError("expected a section such as (:objects …)", where=at(source, sec))
        key = sec.head
        if key not in _SECTIONS:
            from gsr_sym._suggest import did_you_mean

            raise BddlError(f"unknown section '{describe(sec.items[0], text)}'{did_you_mean(key, _SECTIONS)}",
                            where=at(source, sec))
        if key in seen:
            raise BddlError(f"section {key} given twice (first at line {seen[key].line})", where=at(source, sec))
        seen[key] = sec
    domain = _one_name(seen.get(":domain"), source, text) or ""
    language = ""
    if ":language" in seen:
        sec = seen[":language"]
        inner = text[sec.start + 1:sec.end - 1].strip()
        language = " ".join(inner[len(":language"):].split())
    objects: list[Declared] = []
    if ":fixtures" in seen:
        objects += _typed(seen[":fixtures"], source, text, fixture=True)
    if ":objects" in seen:
        objects += _typed(seen[":objects"], source, text, fixture=False)
    names: dict[str, Declared] = {}
    for d in objects:
        if d.name in names:
            first = names[d.name]
            raise BddlError(f"'{d.name}' declared twice (first at line {first.line}, column {first.col})",
                            where=f"{source}:{d.line}:{d.col}")
        names[d.name] = d
    regions = _regions(seen[":regions"], source, text) if ":regions" in seen else ()
    init: list[Expr] = []
    if ":init" in seen:
        for lit in seen[":init"].items[1:]:
            if not isinstance(lit, Expr):
                raise BddlError(f"expected a literal such as (On a b), got '{describe(lit, text)}'",
                                where=at(source, lit))
            init.append(lit)
    goal = None
    if ":goal" in seen:
        body = seen[":goal"].items[1:]
        if not body:
            raise BddlError("expected a formula in (:goal …)", where=at(source, seen[":goal"]))
        for f in body:
            if not isinstance(f, Expr):
                raise BddlError(f"expected a formula such as (On a b), got '{describe(f, text)}'", where=at(source, f))
        # several formulas are a conjunction: BEHAVIOR's tools keep a goal as a list of conditions, all of
        # which must hold (its parser takes the conjuncts of the first; gsr-sym never keeps less)
        sec = seen[":goal"]
        parts = [x for f in body for x in (f.items[1:] if isinstance(f, Expr) and f.head == "and" else (f,))]
        goal = body[0] if len(body) == 1 else Expr((Sym("and", sec.line, sec.col), *parts), sec.line, sec.col,
                                                   sec.start, sec.end)
    dialect = "libero" if (":regions" in seen or ":fixtures" in seen or domain.lower() == "robosuite") else "behavior"
    return BddlTask(name, domain, language, tuple(objects), regions, tuple(init), goal, dialect, source, text)


def _one_name(sec: Expr | None, source: str, text: str) -> str | None:
    if sec is None:
        return None
    if len(sec.items) != 2 or not isinstance(sec.items[1], Sym):
        raise BddlError("expected (:domain NAME)", where=at(source, sec))
    return sec.items[1].text


def _typed(sec: Expr, source: str, text: str, *, fixture: bool) -> list[Declared]:
    """``a b - cat c - cat2`` (a name without a category is refused: BDDL always types)."""
    out: list[Declared] = []
    pending: list[Sym] = []
    items = sec.items[1:]
    i = 0
    while i < len(items):
        it = items[i]
        if not isinstance(it, Sym):
            raise BddlError(f"expected a name, got '{describe(it, text)}'", where=at(source, it))
        if it.text == "-":
            if i + 1 >= len(items) or not isinstance(items[i + 1], Sym):
                raise BddlError("expected a category after '-'", where=at(source, it))
            if not pending:
                raise BddlError("a category with no names before it", where=at(source, it))
            cat = items[i + 1].text  # type: ignore[union-attr]
            out += [Declared(p.text, cat, fixture, p.line, p.col) for p in pending]
            pending = []
            i += 2
            continue
        pending.append(it)
        i += 1
    if pending:
        raise BddlError(f"'{pending[0].text}' has no category (write NAME - CATEGORY)", where=at(source, pending[0]))
    return out


def _regions(sec: Expr, source: str, text: str) -> tuple[Region, ...]:
    out: list[Region] = []
    for reg in sec.items[1:]:
        if not isinstance(reg, Expr) or not reg.items or not isinstance(reg.items[0], Sym):
            raise BddlError("expected (NAME (:target X) …)", where=at(source, reg))
        target: str | None = None
        ranges: list[tuple[float, float, float, float]] = []
        for prop in reg.items[1:]:
            if not isinstance(prop, Expr) or prop.head is None:
                raise BddlError(f"expected a region property such as (:target X), got '{describe(prop, text)}'",
                                where=at(source, prop))
            if prop.head == ":target":
                if len(prop.items) != 2 or not isinstance(prop.items[1], Sym):
                    raise BddlError("expected (:target NAME)", where=at(source, prop))
                target = prop.items[1].text
            elif prop.head == ":ranges":
                ranges = _ranges(prop, source, text)
            # :yaw_rotation, :rgba and the like say nothing the scene graph keeps
        if target is None:
            raise BddlError(f"region '{reg.items[0].text}' has no (:target …)", where=at(source, reg))
        out.append(Region(reg.items[0].text, target, tuple(ranges), reg.line, reg.col))
    return tuple(out)


def _ranges(prop: Expr, source: str, text: str) -> list[tuple[float, float, float, float]]:
    if len(prop.items) != 2 or not isinstance(prop.items[1], Expr):
        raise BddlError("expected (:ranges ((x0 y0 x1 y1) …))", where=at(source, prop))
    out = []
    for box in prop.items[1].items:
        if not isinstance(box, Expr) or len(box.items) != 4 or not all(isinstance(v, Sym) for v in box.items):
            raise BddlError("expected a range of four numbers (x0 y0 x1 y1)", where=at(source, box))
        try:
            vals = tuple(float(v.text) for v in box.items)  # type: ignore[union-attr]
        except ValueError:
            raise BddlError(f"not a number in '{describe(box, text)}'", where=at(source, box)) from None
        if not all(abs(v) < 1e6 for v in vals):
            raise BddlError(f"range out of bounds in '{describe(box, text)}'", where=at(source, box))
        out.append(vals)  # type: ignore[arg-type]
    return out
