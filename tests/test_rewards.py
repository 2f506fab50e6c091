"""The RFT rewards: each case of R_S, R_G, R_T and R_total, the dense progress reward, TRL's calling
convention, and clear errors for bad dataset columns."""

from __future__ import annotations

import doctest
import functools
import inspect
import json
import subprocess
import sys
from pathlib import Path

import pytest

import gsr_sym.rewards as rewards
from gsr_sym import Verifier, compile_graph, scene_graph
from gsr_sym.errors import GoalError, GsrError, PDDLError, SceneGraphError, TaxonomyError
from gsr_sym.rewards import (completion_text, configure, grounding_reward, progress_reward, step_reward,
                             termination_reward, total_reward)

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "problems" / "examples"
SCENE = (EXAMPLES / "closed_box.scene.json").read_text(encoding="utf-8")
GOAL = json.loads((EXAMPLES / "closed_box.json").read_text(encoding="utf-8"))["goal"]["pddl"]
FIXED = json.loads((EXAMPLES / "closed_box_fixed.json").read_text(encoding="utf-8"))["plan"]
ALL = (step_reward, grounding_reward, termination_reward, total_reward, progress_reward)


def _after(plan: list[str]) -> dict:
    """The scene graph (as a dict) after a valid plan prefix on the closed-box scene."""
    problem = compile_graph(scene_graph.from_dict(json.loads(SCENE)), "gsr", goal=GOAL)
    report = Verifier(problem).verify(plan)
    assert report.valid, [s.message for s in report.steps if not s.valid]
    return problem.to_graph(report.final_state).to_dict()


DONE = _after(FIXED[:-1])                 # both red cubes inside the open box: the goal holds
HOLDING = _after(["open red_box", "pick red_cube_1"])   # box open, red_cube_1 in the gripper


def call(f, completions, scene=SCENE, goal=GOAL, **options):
    n = len(completions)
    return f(prompts=["p"] * n, completions=completions, scene=[scene] * n, goal=[goal] * n, **options)


# -- R_S ------------------------------------------------------------------------------------------

def test_step_reward_is_one_for_a_correct_end():
    assert call(step_reward, ["END"], scene=DONE) == [1.0]


def test_step_reward_is_minus_alpha_for_several_actions():
    assert call(step_reward, ["pick red_cube_1, then place inside red_box"]) == [-1.0]
    assert call(step_reward, ["pick red_cube_1, then place inside red_box"], alpha=0.25) == [-0.25]
    assert call(step_reward, ["Action: pick red_cube_1\nAction: open red_box"], alpha=2) == [-2.0]


def test_step_reward_counts_actions_that_are_not_executable():
    # N(A_pred) is Parsed.count: "Place red_box" has no on/inside but starts like an action
    assert call(step_reward, ["Pick red_cube_1, then Place red_box"]) == [-1.0]
    assert call(step_reward, ["END, then pick red_cube_1"], scene=DONE) == [-1.0]   # not an END: several actions


def test_step_reward_is_zero_otherwise():
    assert call(step_reward, ["open red_box", "END", "pick red_cube", "", "pour water"]) == [0.0] * 5
    assert call(step_reward, ["x, then y"], alpha=0.0) == [0.0]
    assert str(call(step_reward, ["pick red_cube_1, then open red_box"], alpha=0.0)[0]) == "0.0"   # not -0.0


# -- R_G ------------------------------------------------------------------------------------------

def test_grounding_reward_is_one_for_ids_of_the_scene():
    assert call(grounding_reward, ["pick red_cube_1", "place red_cube_1 on table", "(pick red_cube_1 table_obj)",
                                   "pick red_cube_2"]) == [1.0] * 4   # pick red_cube_2 is invalid, but grounded


def test_grounding_reward_is_zero_for_a_hallucinated_id():
    assert call(grounding_reward, ["pick red_cube", "pick red cube 1", "place green_cube on table",
                                   "(pick red_cube table)"]) == [0.0] * 4


def test_grounding_reward_for_end_is_one():
    assert call(grounding_reward, ["END", "Task End"]) == [1.0, 1.0]   # a premature END hallucinates nothing
    assert call(grounding_reward, ["END"], scene=DONE) == [1.0]


def test_grounding_reward_is_zero_without_a_command():
    assert call(grounding_reward, ["", "I am not sure.", "pour water", "pick", "pick red_cube_1 red_box"]) == [0.0] * 5


def test_grounding_reward_judges_several_actions_on_the_first():
    assert call(grounding_reward, ["pick red_cube_1, then place inside red_box",
                                   "pick red_cube, then place inside red_box",
                                   "Pick A, then Place B",
                                   "pick red cube 1, then open red_box"]) == [1.0, 0.0, 0.0, 0.0]


def test_grounding_reward_needs_no_goal():
    assert grounding_reward(None, ["pick red_cube_1"], scene=[SCENE]) == [1.0]


# -- R_T ------------------------------------------------------------------------------------------

def test_termination_reward_cases():
    assert call(termination_reward, ["END"], scene=DONE) == [1.0]
    assert call(termination_reward, ["END"]) == [-1.0]
    assert call(termination_reward, ["Thought: done.\nAction: Task End"], beta=0.5) == [-0.5]
    assert call(termination_reward, ["pick red_cube_1", "pick red_cube", ""], scene=DONE) == [0.0] * 3
    assert call(termination_reward, ["END, then pick red_cube_1"], scene=DONE) == [0.0]


# -- R_total ----------------------------------------------------------------------------------------

def test_total_reward_is_the_weighted_sum():
    w = dict(l1=2.0, l2=0.5, l3=3.0, alpha=0.25, beta=4.0)
    assert call(total_reward, ["END"], scene=DONE, **w) == [2.0 * 1 + 0.5 * 1 + 3.0 * 1]
    assert call(total_reward, ["END"], **w) == [0.5 * 1 + 3.0 * -4.0]
    assert call(total_reward, ["pick red_cube_1, then place inside red_box"], **w) == [2.0 * -0.25 + 0.5 * 1]
    assert call(total_reward, ["pick red_cube"], **w) == [0.0]
    assert call(total_reward, ["open red_box"], **w) == [0.5]


def test_total_reward_defaults_are_one():
    assert call(total_reward, ["END", "open red_box"], scene=DONE) == [3.0, 1.0]
    assert call(total_reward, ["END"]) == [0.0]


def test_total_reward_equals_the_three_with_reward_weights():
    completions = ["END", "open red_box", "pick red_cube", "Pick A, then Place B", "pick red_cube_1, then open x"]
    for scene in (SCENE, DONE, HOLDING):
        w = (0.3, 1.7, 2.5)
        parts = [call(f, completions, scene=scene, **kw) for f, kw in
                 ((step_reward, {"alpha": 0.5}), (grounding_reward, {}), (termination_reward, {"beta": 2.0}))]
        expected = [sum(wi * p[i] for wi, p in zip(w, parts)) for i in range(len(completions))]
        got = call(total_reward, completions, scene=scene, l1=w[0], l2=w[1], l3=w[2], alpha=0.5, beta=2.0)
        assert got == pytest.approx(expected)


# -- the dense progress reward ------------------------------------------------------------------------

def test_progress_reward_is_the_progress_gain():
    assert call(progress_reward, ["place inside red_box"], scene=HOLDING) == [0.5]
    assert call(progress_reward, ["open red_box"]) == [0.0]                 # valid, no goal literal changes
    assert call(progress_reward, ["pick red_cube_1"], scene=DONE) == [-0.5]  # undoes half the goal
    assert call(progress_reward, ["END"], scene=DONE) == [0.0]


def test_progress_reward_for_a_rejected_action():
    bad = ["pick red_cube_2", "pick red_cube", "END", "", "pick red_cube_1, then open red_box"]
    assert call(progress_reward, bad) == [0.0] * 5
    assert call(progress_reward, bad, penalty=0.1) == [-0.1] * 5
    assert call(progress_reward, ["place inside red_box"], scene=HOLDING, penalty=0.1) == [0.5]


# -- real completions on the closed-box scene ------------------------------------------------------------

def test_real_completions():
    completions = [
        "Thought: the box is closed, so its lid must be opened before anything goes inside.\nAction: open red_box",
        "Pick red_cube_1, then Place red_box",
        "pick red_cube_1, then place inside red_box",
        "Action: pick red_cube",
        "The red cubes are not inside yet, but I think we are done.\nAction: END",
        [{"role": "assistant", "content": "Thought: the lid is closed.\nAction: **open red_box**"}],
        [{"role": "assistant", "content": [{"type": "text", "text": "Action: pick red_cube"}]}],
    ]
    n = len(completions)
    cols = {"scene": [SCENE] * n, "goal": [GOAL] * n}
    assert step_reward(None, completions, **cols) == [0.0, -1.0, -1.0, 0.0, 0.0, 0.0, 0.0]
    assert grounding_reward(None, completions, **cols) == [1.0, 1.0, 1.0, 0.0, 1.0, 1.0, 0.0]
    assert termination_reward(None, completions, **cols) == [0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0]
    assert total_reward(None, completions, **cols) == [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0]
    assert progress_reward(None, completions, **cols) == [0.0] * n

    end = ["Thought: both red cubes are inside red_box.\nAction: END",
           [{"role": "assistant", "content": "Action: Task End"}]]
    cols = {"scene": [DONE, json.dumps(DONE)], "goal": [GOAL] * 2}
    assert step_reward(None, end, **cols) == [1.0, 1.0]
    assert grounding_reward(None, end, **cols) == [1.0, 1.0]
    assert termination_reward(None, end, **cols) == [1.0, 1.0]
    assert total_reward(None, end, **cols) == [3.0, 3.0]
    assert progress_reward(None, end, **cols) == [0.0, 0.0]


def test_completion_text():
    assert completion_text("pick x") == "pick x"
    assert completion_text([{"role": "assistant", "content": "a"}]) == "a"
    assert completion_text([{"role": "assistant", "content": "a"}, {"role": "tool", "content": "t"},
                            {"role": "assistant", "content": "b"}]) == "b"
    assert completion_text([{"role": "assistant", "content": [{"type": "text", "text": "c"}]}]) == "c"
    assert completion_text({"role": "assistant", "content": "d"}) == "d"
    assert completion_text([{"role": "assistant", "content": None}]) == ""
    assert completion_text(None) == "" and completion_text(7) == "" and completion_text([]) == ""


def test_bad_completions_never_raise():
    odd = [None, 3, [], [None], [{"role": "assistant"}], {"x": 1}, b"END", "(", "()", "(pick)", "\x00" * 50,
           "Action:", "Action: Action:", "place inside", "pick " + "a" * 5000, "END END", "🙂 pick red_cube_1"]
    for f in ALL:
        out = call(f, odd)
        assert len(out) == len(odd) and all(isinstance(x, float) for x in out), f.__name__


# -- TRL's calling convention -------------------------------------------------------------------------------

@pytest.mark.parametrize("f", ALL, ids=[f.__name__ for f in ALL])
def test_trl_signature(f):
    params = inspect.signature(f).parameters
    assert list(params)[:2] == ["prompts", "completions"]
    assert any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())
    assert f.__name__ == f.__qualname__ and f.__name__.endswith("_reward")
    # as GRPOTrainer calls it: keywords only, every column, plus TRL's own extras
    completions = [[{"role": "assistant", "content": "Action: open red_box"}], "END", "pick red_cube"]
    out = f(prompts=[[{"role": "user", "content": "…"}]] * 3, completions=completions, completion_ids=[[1], [2], [3]],
            trainer_state=object(), scene=[SCENE] * 3, goal=[GOAL] * 3, domain=[None, "gsr", None],
            instruction=["put the red cubes in the box"] * 3)
    assert len(out) == 3 and all(x is None or isinstance(x, float) for x in out)


def test_configure_names_a_partial_for_trl():
    r = configure(step_reward, alpha=0.5)
    assert isinstance(r, functools.partial) and r.__name__ == "step_reward"
    assert call(r, ["pick red_cube_1, then open red_box"]) == [-0.5]
    assert configure(total_reward, name="gsr_total", l2=0.0).__name__ == "gsr_total"
    assert not hasattr(functools.partial(step_reward, alpha=0.5), "__name__")   # why configure exists
    with pytest.raises(TypeError, match="step_reward has no option 'alhpa'"):
        configure(step_reward, alhpa=0.5)


def test_the_rewards_need_neither_trl_nor_torch():
    code = ("import sys, gsr_sym.rewards as r; "
            f"r.total_reward(None, ['END'], scene=[open({str(EXAMPLES / 'closed_box.scene.json')!r}).read()], "
            "goal=['(inside red_cube_1 red_box)']); "
            "bad = [m for m in ('trl', 'torch', 'transformers', 'unified_planning') if m in sys.modules]; "
            "assert not bad, bad")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr


def test_the_docstring_examples():
    assert doctest.testmod(rewards).failed == 0


# -- caching ------------------------------------------------------------------------------------------------

def test_a_group_of_completions_compiles_once():
    rewards._task.cache_clear()
    rewards._scene.cache_clear()
    scene = {"nodes": [{"id": "table", "category": "table"}, {"id": "cube_9", "category": "cube"}],
             "edges": [["cube_9", "ontop", "table"]]}
    g = 8
    for f in ALL:
        f(None, ["pick cube_9"] * g, scene=[dict(scene) for _ in range(g)], goal=["(holding cube_9)"] * g)
    assert rewards._scene.cache_info().misses == 1
    assert rewards._task.cache_info().misses == 2   # with the goal, and without it (for R_G)


# -- bad dataset columns -------------------------------------------------------------------------------------

@pytest.mark.parametrize("cols, kind, text", [
    ({"scene": ["{"], "goal": [GOAL]}, SceneGraphError, "column 'scene', row 0: invalid JSON"),
    ({"scene": [SCENE, "[]"], "goal": [GOAL] * 2}, SceneGraphError, "column 'scene', row 1: scene graph: expected"),
    ({"scene": [{"nodes": [{"id": "x", "category": "spaceship"}]}], "goal": [GOAL]}, TaxonomyError,
     "column 'scene', row 0: node 'x': unknown category 'spaceship'"),
    ({"scene": [3], "goal": [GOAL]}, SceneGraphError, "column 'scene', row 0: a scene is scene-graph JSON"),
    ({"scene": [SCENE], "goal": ["(inside red_cube red_box)"]}, GoalError,
     "column 'goal', row 0: goal: unknown object 'red_cube'"),
    ({"scene": [SCENE], "goal": [None]}, GoalError, "column 'goal', row 0: a goal is a PDDL formula"),
    ({"scene": [SCENE], "goal": [GOAL], "domain": ["gsx"]}, PDDLError, "column 'domain', row 0: unknown domain 'gsx'"),
    ({"goal": [GOAL]}, GsrError, "missing dataset column 'scene'"),
    ({"scene": [SCENE]}, GsrError, "missing dataset column 'goal'"),
    ({"scene": SCENE, "goal": [GOAL]}, GsrError, "column 'scene': a dataset column is a list"),
    ({"scene": [SCENE] * 2, "goal": [GOAL]}, GsrError, "column 'scene': 2 entries for 1 completions"),
])
def test_a_bad_column_names_the_column_and_row(cols, kind, text):
    n = 2 if cols.get("goal") and len(cols["goal"]) == 2 else 1
    with pytest.raises(kind) as info:
        step_reward(None, ["END"] * n, **cols)
    assert str(info.value).startswith(text), str(info.value)


def test_quote_reward_checks_the_quoted_line_against_the_scene():
    """A grounded reply's quote must be the named object's compact line in the scene: another
    object's line, an invented one, a missing quote or a reply with no command score 0; a bad
    completion never raises."""
    from gsr_sym.rewards import quote_reward

    scene = {"nodes": [{"id": "table", "category": "table"}, {"id": "red_box", "category": "box", "states": ["open"]},
                       {"id": "red_cube_1", "category": "cube"}, {"id": "red_cube_2", "category": "cube"}],
             "edges": [["red_box", "ontop", "table"], ["red_cube_1", "inside", "red_box"],
                       ["red_cube_2", "ontop", "table"]]}
    replies = ["on table: red_cube_2\nAction: pick red_cube_2",   # right
               "on table: red_cube_1\nAction: pick red_cube_1",   # red_cube_1 is in the box
               "in red_box: red_cube_1\nAction: pick red_cube_2",  # another object's line
               "open, on table: red_box\nAction: place inside red_box",
               "pick red_cube_2", "Action: END", "junk\nAction: END", "", "\x00" * 1000, [{"role": "assistant"}]]
    assert quote_reward(None, replies, scene=[scene] * len(replies)) == [1.0, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0]
