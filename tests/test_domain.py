"""The PDDL reader and the gsr domain."""

import pytest

from gsr_sym.errors import PDDLError
from gsr_sym.pddl.domain import parse_domain
from gsr_sym.resources import resolve_domain

MINI = """(define (domain d) (:requirements :strips :typing)
  (:types block - object)
  (:predicates (on ?a - block ?b - block) (clear ?a - block))
  (:action move :parameters (?a - block ?b - block)
     :precondition (and (clear ?a) (clear ?b))
     :effect (and (on ?a ?b) (not (clear ?b)))))"""


def test_reads_a_typed_strips_domain():
    d = parse_domain(MINI)
    s = d.schemas["move"]
    assert s.params == (("?a", "block"), ("?b", "block"))
    pre, add, delete = s.ground(("x", "y"))
    assert pre == {("clear", "x"), ("clear", "y")}
    assert add == {("on", "x", "y")} and delete == {("clear", "y")}


def test_static_predicates_are_those_no_action_changes():
    d = resolve_domain("gsr").domain
    assert {"support", "container", "openable", "packable", "guard", "has-color", "part-of"} <= d.static_predicates
    assert "clear" not in d.static_predicates and "opened" not in d.static_predicates


@pytest.mark.parametrize("bad, needle", [
    (MINI.replace("(clear ?a) (clear ?b)", "(clear ?a) (not (clear ?b))"), "complementary predicate"),
    (MINI.replace("(and (clear ?a) (clear ?b))", "(and (clear ?a) (clera ?b))"), "did you mean 'clear'"),
    (MINI.replace(":typing", ":typing :negative-preconditions"), "unsupported requirement"),
    (MINI.replace("(clear ?a) (clear ?b)", "(clear ?a) (clear ?c)"), "variable ?c"),
    (MINI.replace("(on ?a ?b)", "(on ?a)"), "takes 2 argument"),
    (MINI[:-3], "unclosed"),
    (MINI.replace("?b - block)\n", "?b - blok)\n", 1), "unknown type 'blok'"),
])
def test_refuses_what_planners_cannot_read_and_names_the_line(bad, needle):
    with pytest.raises(PDDLError) as exc:
        parse_domain(bad, source="d.pddl")
    assert needle in str(exc.value)
    assert "d.pddl:" in str(exc.value)


def test_line_numbers_point_at_the_construct():
    bad = MINI.replace("(clear ?a) (clear ?b)", "(clear ?a) (clera ?b)")
    with pytest.raises(PDDLError) as exc:
        parse_domain(bad, source="d.pddl")
    assert exc.value.where == "d.pddl:5"


def test_taxonomy_categories_are_domain_types():
    b = resolve_domain("gsr")
    for name, cat in b.taxonomy.categories.items():
        assert name in b.domain.types
        assert cat.movable == b.domain.is_subtype(name, "movable")
    assert b.taxonomy.categories["box"].openable and b.taxonomy.categories["bowl"].lidless
    assert not b.taxonomy.categories["table"].movable


def test_unknown_domain_suggests():
    with pytest.raises(PDDLError, match="did you mean 'gsr'"):
        resolve_domain("gsrr")


def test_every_planner_reads_the_domain(box_problem, tmp_path):
    """pyperplan (STRIPS only) and unified-planning parse the domain and a compiled problem as they are."""
    from pyperplan.pddl.parser import Parser
    from unified_planning.io import PDDLReader

    dom = resolve_domain("gsr").path
    prob = tmp_path / "p.pddl"
    prob.write_text(box_problem.to_pddl())
    parser = Parser(str(dom), str(prob))
    domain = parser.parse_domain()
    task = parser.parse_problem(domain)
    assert len(task.objects) == len(box_problem.objects)
    up = PDDLReader().parse_problem(str(dom), str(prob))
    assert len(up.actions) == len(resolve_domain("gsr").domain.schemas)
