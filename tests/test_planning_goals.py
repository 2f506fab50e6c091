"""Goals beyond STRIPS: negated relations, big disjunctions and quantifiers go to Fast Downward's translator."""

import pytest

from gsr_sym import scene_graph
from gsr_sym.compile import compile_graph
from gsr_sym.examples import load_example
from gsr_sym.planning import MAX_DISJUNCTS, PlanningError, native_task, solve, solve_with_driver, strips_task
from gsr_sym.verify import Verifier


def _verified(problem, result) -> bool:
    return result.solved and Verifier(problem).verify([*result.commands, "END"]).success


def _cubes_and_bowls(n: int):
    nodes = [{"id": "table", "category": "table"}, {"id": "bowl_1", "category": "bowl"},
             {"id": "bowl_2", "category": "bowl"}] + [{"id": f"cube_{i}", "category": "cube"} for i in range(n)]
    edges = [[n_["id"], "ontop", "table"] for n_ in nodes[1:]]
    return scene_graph.from_dict({"nodes": nodes, "edges": edges})


def test_a_negated_relation_goal_plans_with_fast_downward_and_verifies():
    g = load_example("drawer_blocking").graph
    p = compile_graph(g, goal="(and (not (inside milk_1 cabinet_1_drawer_top)) (not (ontop milk_1 table)) "
                              "(not (holding milk_1)))")
    with pytest.raises(PlanningError, match="no complementary fluent"):
        strips_task(p)                                   # the STRIPS compilation still refuses it
    for r in (solve(p, "fast-downward"), solve(p, "fast-downward-opt"), solve_with_driver(p)):
        assert r.goal_route == "native" and _verified(p, r), r
    assert solve(p, "fast-downward-opt").length == 2     # pick milk_1, place on cabinet_1


def test_not_inside_a_container_plans():
    g = scene_graph.from_dict({"nodes": [{"id": "table", "category": "table"}, {"id": "bowl_1", "category": "bowl"},
                                         {"id": "cube_1", "category": "cube"}],
                               "edges": [["bowl_1", "ontop", "table"], ["cube_1", "inside", "bowl_1"]]})
    p = compile_graph(g, goal="(and (not (inside cube_1 bowl_1)) (handempty))")
    r = solve(p, "fast-downward")
    assert _verified(p, r) and r.commands == ("pick cube_1", "place on table")


def test_a_goal_with_more_alternatives_than_the_dnf_limit_plans():
    g = _cubes_and_bowls(13)
    p = compile_graph(g, goal="(forall (?x - cube) (exists (?b - bowl) (inside ?x ?b)))")   # 2**13 alternatives
    assert 2 ** 13 > MAX_DISJUNCTS
    with pytest.raises(PlanningError, match="more than 4096 alternatives"):
        strips_task(p)
    r = solve(p, "fast-downward")
    assert r.goal_route == "native" and _verified(p, r) and r.length == 26
    dom, prob = native_task(p)
    # one derived predicate per and/or node: linear in the goal, where DNF would be 2**13
    assert "(:derived (goal-reached-1) (or (inside cube_0 bowl_1) (inside cube_0 bowl_2)))" in dom
    assert dom.count("(:derived ") == 14 and "(:goal (goal-reached-0))" in prob


def test_forall_and_exists_goals_with_negation_plan_optimally():
    g = _cubes_and_bowls(3)
    goal = "(and (forall (?x - cube) (not (ontop ?x table))) (exists (?b - bowl) (not (ontop ?b table))))"
    p = compile_graph(g, goal=goal)
    r = solve(p, "fast-downward-opt")                   # or + negation: A* with the blind heuristic
    assert r.goal_route == "native" and _verified(p, r)
    assert r.length == 7                                # 3 cubes into bowl_1, then bowl_2 (or bowl_1) moved


def test_pyperplan_says_when_a_goal_is_beyond_it():
    p = compile_graph(load_example("drawer_blocking").graph, goal="(not (ontop milk_1 table))")
    with pytest.raises(PlanningError, match="pyperplan reads only STRIPS goals: plan with fast-downward"):
        solve(p, "pyperplan")


def test_strips_goals_keep_the_strips_route():
    p = load_example("drawer_blocking_fixed").problem
    assert solve_with_driver(p).goal_route == "strips"


def test_a_contradictory_native_goal_is_unsolvable():
    p = compile_graph(load_example("drawer_blocking").graph, goal="(and (holding milk_1) (not (holding milk_1)))")
    r = solve(p, "fast-downward")
    assert r.goal_route == "native" and r.status == "unsolvable"


def test_a_timed_out_search_does_not_outlive_the_driver(monkeypatch):
    import os
    import subprocess
    import sys

    from gsr_sym import planning

    seen = {}
    real = subprocess.Popen

    def popen(cmd, **kw):  # a "driver" whose child sleeps on, as downward's search does
        proc = real([sys.executable, "-c", "import subprocess, sys, time; "
                     "c = subprocess.Popen([sys.executable, '-c', 'import time; time.sleep(60)']); "
                     "print(c.pid, flush=True); time.sleep(60)"], **kw)
        seen["proc"] = proc
        return proc

    monkeypatch.setattr(subprocess, "Popen", popen)
    with pytest.raises(subprocess.TimeoutExpired):
        planning._run_group(["ignored"], ".", 1.0)
    proc = seen["proc"]
    assert proc.poll() is not None                      # the driver is gone …
    import time

    time.sleep(0.2)
    running = []                                        # … and so is its whole group (zombies aside)
    for stat in os.listdir("/proc"):
        if stat.isdigit():
            try:
                fields = open(f"/proc/{stat}/stat").read().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[2]) == proc.pid and fields[0] != "Z":
                running.append(stat)
    assert running == []
