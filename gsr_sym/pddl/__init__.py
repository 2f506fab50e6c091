"""A strict reader for the typed-STRIPS PDDL that gsr-sym's domains use."""

from gsr_sym.pddl.domain import Domain, Predicate, Schema, load_domain, parse_domain
from gsr_sym.pddl.sexpr import SExpr, parse_sexprs

__all__ = ["Domain", "Predicate", "SExpr", "Schema", "load_domain", "parse_domain", "parse_sexprs"]
