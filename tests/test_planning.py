"""Classical planners: through unified-planning, through Fast Downward's driver, and non-STRIPS goals."""

import pytest

from gsr_sym.compile import compile_graph
from gsr_sym.examples import load_example
from gsr_sym.planning import PlanningError, solve, solve_with_driver, strips_task, to_command
from gsr_sym.verify import Verifier


@pytest.mark.parametrize("planner", ["fast-downward", "fast-downward-opt", "pyperplan"])
def test_planners_solve_the_examples_and_the_plans_verify(planner):
    for name in ("closed_box_fixed", "drawer_blocking_fixed", "stack_chairs"):
        p = load_example(name).problem
        r = solve(p, planner)
        assert r.solved, (name, r.status)
        assert Verifier(p).verify([*r.commands, "END"]).success


def test_the_driver_path_gives_a_verified_plan_of_the_same_length():
    p = load_example("closed_box_fixed").problem
    a, b = solve(p, "fast-downward-opt"), solve_with_driver(p, alias="seq-opt-lmcut")
    assert b.solved and b.length == a.length == 7
    assert Verifier(p).verify([*b.commands, "END"]).success


def test_assignment_goals_are_compiled_to_strips():
    g = load_example("drawer_blocking").graph
    p = compile_graph(g, goal="(exists (?d - drawer) (and (inside milk_1 ?d) (not (opened ?d))))")
    dom, prob = strips_task(p)
    assert dom.count("(:action reach-goal-") == 3 and "(:goal (and (goal-reached)))" in prob
    for r in (solve(p, "pyperplan"), solve_with_driver(p)):
        assert r.solved and not any("reach-goal" in a for a in r.actions)
        assert Verifier(p).verify([*r.commands, "END"]).success


def test_goals_that_cannot_be_strips_are_refused():
    g = load_example("drawer_blocking").graph
    with pytest.raises(PlanningError, match="no complementary fluent"):
        strips_task(compile_graph(g, goal="(not (ontop milk_1 table))"))
    with pytest.raises(PlanningError, match="unknown planner 'fast-downwrd'.*did you mean 'fast-downward'"):
        solve(compile_graph(g, goal="(inside milk_1 cabinet_1_drawer_top)"), "fast-downwrd")


def test_unsolvable_tasks_say_so():
    g = load_example("drawer_blocking").graph
    p = compile_graph(g, goal="(inside cabinet_1 cabinet_1_drawer_top)")  # a cabinet is not packable
    assert solve(p, "fast-downward").status == "unsolvable"
    assert solve_with_driver(p).status == "unsolvable"


def test_ground_actions_read_back_as_commands():
    p = load_example("drawer_blocking").problem
    assert to_command(p, "(open cabinet_1_drawer_middle cabinet_1_drawer_top)") == "open cabinet_1_drawer_middle"
    assert to_command(p, "(place-on-surface milk_1 table_obj)") == "place on table"
    assert to_command(p, "(pick-out milk_1 cabinet_1_drawer_top)") == "pick milk_1"


def test_solve_within_bounds_the_whole_call_grounding_included():
    from gsr_sym.planning import solve_within
    from gsr_sym.tasks import load_task

    problem = load_task("sod-easy-00").problem()
    late = solve_within(problem, "pyperplan", timeout=0.001)  # not even unified-planning's import fits
    assert late.status == "timeout" and not late.solved and "0.001 s" in late.message
    done = solve_within(problem, "pyperplan", timeout=120)
    assert done.solved and done.commands
