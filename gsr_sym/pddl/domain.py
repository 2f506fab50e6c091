"""Typed-STRIPS PDDL domains: an immutable model and a strict reader.

A ground atom is a tuple of lowercase names, ``("ontop", "red_cube_1", "table")``;
a state is a frozenset of ground atoms.  A schema's precondition, add and
delete lists are tuples of atom templates whose arguments are variables
(``?o``) or constants.  Only what every planner we use can read is accepted:
``:strips`` and ``:typing``, conjunctive positive preconditions, add and delete
effects.  Anything else is refused with the line at fault.
"""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass, field
from pathlib import Path

from gsr_sym._suggest import did_you_mean
from gsr_sym.errors import PDDLError, shown
from gsr_sym.pddl.sexpr import SExpr, parse_sexprs

Atom = tuple[str, ...]
SUPPORTED_REQUIREMENTS = frozenset({":strips", ":typing"})


@dataclass(frozen=True, slots=True)
class Predicate:
    name: str
    params: tuple[tuple[str, str], ...]  # (variable, type)

    @property
    def arity(self) -> int:
        return len(self.params)


@dataclass(frozen=True, slots=True)
class Schema:
    """An action schema: ``applicable = pre ⊆ state``; ``next = (state − delete) ∪ add``."""

    name: str
    params: tuple[tuple[str, str], ...]
    pre: tuple[Atom, ...]
    add: tuple[Atom, ...]
    delete: tuple[Atom, ...]

    @property
    def arity(self) -> int:
        return len(self.params)

    def ground(self, args: tuple[str, ...]) -> tuple[frozenset[Atom], frozenset[Atom], frozenset[Atom]]:
        """Substitute ``args`` for the parameters: (pre, add, delete) as ground atom sets."""
        binding = {var: arg for (var, _), arg in zip(self.params, args, strict=True)}

        def sub(atoms: tuple[Atom, ...]) -> frozenset[Atom]:
            return frozenset((a[0], *(binding.get(x, x) for x in a[1:])) for a in atoms)

        return sub(self.pre), sub(self.add), sub(self.delete)


@dataclass(frozen=True, eq=False)
class Domain:
    """A parsed domain.  ``types`` maps each type to its parent (``object`` has none)."""

    name: str
    types: dict[str, str | None]
    predicates: dict[str, Predicate]
    schemas: dict[str, Schema]
    constants: dict[str, str] = field(default_factory=dict)
    source: str = "<string>"
    text: str = ""

    @functools.cached_property
    def static_predicates(self) -> frozenset[str]:
        """Predicates no action adds or deletes: facts fixed by the problem."""
        changed = {a[0] for s in self.schemas.values() for a in (*s.add, *s.delete)}
        return frozenset(p for p in self.predicates if p not in changed)

    @functools.cached_property
    def _ancestors(self) -> dict[str, tuple[str, ...]]:
        out: dict[str, tuple[str, ...]] = {}
        for t in self.types:
            chain, cur = [], t
            while cur is not None and cur not in chain:
                chain.append(cur)
                cur = self.types.get(cur)
            out[t] = tuple(chain)
        return out

    def ancestors(self, type_name: str) -> tuple[str, ...]:
        """``type_name`` and every type above it, nearest first."""
        return self._ancestors.get(type_name, (type_name,))

    def is_subtype(self, type_name: str, parent: str) -> bool:
        return parent in self.ancestors(type_name)

    @functools.cached_property
    def leaf_types(self) -> frozenset[str]:
        parents = {p for p in self.types.values() if p is not None}
        return frozenset(t for t in self.types if t not in parents)

    @functools.cached_property
    def adders(self) -> dict[str, tuple[str, ...]]:
        """Predicate -> names of the schemas that add it (for 'missing step' diagnoses)."""
        out: dict[str, list[str]] = {}
        for s in self.schemas.values():
            for a in s.add:
                out.setdefault(a[0], []).append(s.name)
        return {k: tuple(dict.fromkeys(v)) for k, v in out.items()}


def _err(msg: str, source: str, node: SExpr | None) -> PDDLError:
    return PDDLError(msg, where=f"{source}:{node.line}" if node is not None else source)


def parse_typed_list(items: tuple, source: str, node: SExpr, *, default: str = "object") -> list[tuple[str, str]]:
    """Parse ``a b - t c`` into ``[(a, t), (b, t), (c, object)]``."""
    out: list[tuple[str, str]] = []
    pending: list[str] = []
    it = iter(items)
    for tok in it:
        if not isinstance(tok, str):
            raise _err("expected a name in a typed list, got a list", source, node)
        if tok == "-":
            parent = next(it, None)
            if not isinstance(parent, str):
                raise _err("'-' must be followed by a type name", source, node)
            if not pending:
                raise _err(f"'- {parent}' types nothing", source, node)
            out.extend((p, parent) for p in pending)
            pending = []
        else:
            pending.append(tok)
    out.extend((p, default) for p in pending)
    return out


def _atom_template(expr: SExpr | str, source: str, params: dict[str, str], preds: dict[str, Predicate],
                   constants: dict[str, str], where: SExpr) -> Atom:
    if not isinstance(expr, SExpr) or not expr.items or not isinstance(expr.items[0], str):
        raise _err(f"expected an atom like (pred ?x), got {expr!r}", source, where)
    name, *args = expr.items
    if name in ("not", "and", "or", "forall", "exists", "when", "imply", "="):
        raise _err(f"'{name}' is not supported here: the domain must be typed STRIPS "
                   "(use a complementary predicate instead of a negative precondition)", source, expr)
    pred = preds.get(name)
    if pred is None:
        raise _err(f"undeclared predicate '{name}'{did_you_mean(name, preds)}", source, expr)
    if len(args) != pred.arity:
        raise _err(f"predicate '{name}' takes {pred.arity} argument(s), got {len(args)}", source, expr)
    for a in args:
        if not isinstance(a, str):
            raise _err(f"argument of '{name}' must be a name", source, expr)
        if a.startswith("?") and a not in params:
            raise _err(f"variable {a} is not a parameter of this action", source, expr)
        if not a.startswith("?") and a not in constants:
            raise _err(f"unknown constant '{a}'", source, expr)
    return (name, *args)


def _conjunction(expr: SExpr | str | None, source: str, where: SExpr) -> list[SExpr]:
    if expr is None:
        return []
    if isinstance(expr, SExpr) and expr.head() == "and":
        return [e for e in expr.items[1:]]  # type: ignore[misc]
    if isinstance(expr, SExpr) and not expr.items:
        return []
    return [expr]  # type: ignore[list-item]


def _parse_action(node: SExpr, source: str, types: dict, preds: dict[str, Predicate],
                  constants: dict[str, str]) -> Schema:
    items = node.items
    if len(items) < 2 or not isinstance(items[1], str):
        raise _err(":action needs a name", source, node)
    name = items[1]
    fields: dict[str, SExpr | str] = {}
    rest = list(items[2:])
    while rest:
        key = rest.pop(0)
        if not isinstance(key, str) or not key.startswith(":") or not rest:
            raise _err(f"malformed :action {name}: expected ':key value' pairs", source, node)
        fields[key] = rest.pop(0)
    unknown = set(fields) - {":parameters", ":precondition", ":effect"}
    if unknown:
        raise _err(f"action {name}: unsupported field(s) {sorted(unknown)}", source, node)
    p = fields.get(":parameters", SExpr((), node.line))
    if not isinstance(p, SExpr):
        raise _err(f"action {name}: :parameters must be a list", source, node)
    params = parse_typed_list(p.items, source, p)
    for var, t in params:
        if not var.startswith("?"):
            raise _err(f"action {name}: parameter '{var}' must start with '?'", source, p)
        if t not in types:
            raise _err(f"action {name}: unknown type '{t}'{did_you_mean(t, types)}", source, p)
    pmap = dict(params)
    if len(pmap) != len(params):
        raise _err(f"action {name}: a parameter is declared twice", source, p)
    pre = tuple(_atom_template(e, source, pmap, preds, constants, node)
                for e in _conjunction(fields.get(":precondition"), source, node))
    add: list[Atom] = []
    delete: list[Atom] = []
    for e in _conjunction(fields.get(":effect"), source, node):
        if isinstance(e, SExpr) and e.head() == "not":
            if len(e.items) != 2:
                raise _err("(not …) takes one atom", source, e)
            delete.append(_atom_template(e.items[1], source, pmap, preds, constants, e))
        else:
            add.append(_atom_template(e, source, pmap, preds, constants, node))
    return Schema(name, tuple(params), pre, tuple(add), tuple(delete))


def parse_domain(text: str, *, source: str = "<string>") -> Domain:
    """Read a typed-STRIPS domain.

    Raises:
        PDDLError: naming the line of the first construct that is malformed,
            undeclared or outside typed STRIPS.
    """
    exprs = parse_sexprs(text, source=source)
    if len(exprs) != 1 or not isinstance(exprs[0], SExpr) or exprs[0].head() != "define":
        raise PDDLError("a domain file must hold exactly one (define (domain …) …)", where=source)
    root = exprs[0]
    header = root.items[1] if len(root.items) > 1 else None
    if not (isinstance(header, SExpr) and header.head() == "domain" and len(header.items) == 2):
        raise _err("expected (domain NAME) after define", source, root)
    name = header.items[1]
    types: dict[str, str | None] = {"object": None}
    preds: dict[str, Predicate] = {}
    constants: dict[str, str] = {}
    schemas: dict[str, Schema] = {}
    for sec in root.items[2:]:
        if not isinstance(sec, SExpr) or not sec.head():
            raise _err("expected a (:section …)", source, root)
        key = sec.head()
        if key == ":requirements":
            bad = [r for r in sec.items[1:] if r not in SUPPORTED_REQUIREMENTS]
            if bad:
                raise _err(f"unsupported requirement(s) {bad}: gsr-sym reads :strips and :typing", source, sec)
        elif key == ":types":
            for child, parent in parse_typed_list(sec.items[1:], source, sec):
                types[child] = parent
                types.setdefault(parent, "object" if parent != "object" else None)
            types["object"] = None
        elif key == ":constants":
            for c, t in parse_typed_list(sec.items[1:], source, sec):
                constants[c] = t
        elif key == ":predicates":
            for p in sec.items[1:]:
                if not isinstance(p, SExpr) or not p.head():
                    raise _err("a predicate declaration looks like (name ?x - type)", source, sec)
                pname = p.head()
                if pname in preds:
                    raise _err(f"predicate '{pname}' declared twice", source, p)
                params = tuple(parse_typed_list(p.items[1:], source, p))
                for _, t in params:
                    if t not in types:
                        raise _err(f"predicate '{pname}': unknown type '{t}'{did_you_mean(t, types)}", source, p)
                preds[pname] = Predicate(pname, params)
        elif key == ":action":
            schema = _parse_action(sec, source, types, preds, constants)
            if schema.name in schemas:
                raise _err(f"action '{schema.name}' defined twice", source, sec)
            if schema.name in preds:
                raise _err(f"action '{schema.name}' has the name of a predicate", source, sec)
            schemas[schema.name] = schema
        else:
            raise _err(f"unsupported domain section '{key}'", source, sec)
    for t, parent in types.items():
        if parent is not None and parent not in types:
            raise PDDLError(f"type '{t}' has an undeclared parent '{parent}'", where=source)
    return Domain(str(name), types, preds, schemas, constants, source, text)


@functools.lru_cache(maxsize=16)
def _load_cached(path: str, mtime_ns: int, size: int) -> Domain:
    from gsr_sym._io import read_text

    return parse_domain(read_text(path, error=PDDLError), source=shown(path))


def load_domain(path: str | Path) -> Domain:
    """Read a domain file (a bounded read of a regular file; parsed once per process and file version)."""
    p = Path(path)
    try:
        st = os.stat(p)
    except (ValueError, UnicodeEncodeError):
        raise PDDLError("not a usable file name (it holds a NUL byte or an undecodable character)",
                        where=shown(str(p))) from None
    except OSError as exc:
        raise PDDLError(f"cannot read domain file: {exc.strerror}", where=shown(str(p))) from None
    return _load_cached(str(p), st.st_mtime_ns, st.st_size)
