"""Property tests for hostile input (issue 7): mutated plan files, scene graphs, goals and replies
give a report or a :class:`~gsr_sym.errors.GsrError` -- never another exception, never exit 3."""

from __future__ import annotations

import json
import os
import tempfile

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from gsr_sym.actions import Parsed, parse_reply
from gsr_sym.cli import main
from gsr_sym.compile import compile_graph
from gsr_sym.errors import GsrError
from gsr_sym.scene_graph import from_dict
from gsr_sym.verify import Verifier

SCENE = {"nodes": [{"id": "table", "category": "table"},
                   {"id": "red_cube_1", "category": "cube", "attributes": {"color": "red"}},
                   {"id": "red_box", "category": "box", "attributes": {"color": "red"}, "states": ["closed"]},
                   {"id": "cab", "category": "cabinet", "parts": ["d1", "d2"]},
                   {"id": "d1", "category": "drawer", "states": ["open"]}, {"id": "d2", "category": "drawer"}],
         "edges": [["red_cube_1", "ontop", "table"], ["red_box", "ontop", "table"], ["cab", "ontop", "floor"]][:2],
         "robot": {"holding": None}}
PLAN = {"name": "p", "scene": SCENE, "goal": {"instruction": "cube in box", "pddl": "(inside red_cube_1 red_box)"},
        "plan": ["pick red_cube_1", "open red_box", {"action": "place_inside", "args": ["red_box"]}, "END"],
        "mode": "continue"}

PROFILE = settings(max_examples=int(os.environ.get("GSR_SYM_HYPOTHESIS_EXAMPLES", "150")), deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                           HealthCheck.function_scoped_fixture])

junk_text = st.one_of(st.text(max_size=60), st.sampled_from(
    ["", " ", "\x00", "\x1b[2J", "\udc80", "(", ")", "(and", "nodes", "plan", "pick", "1" * 30, "NaN", "?x",
     "red_cube_1\n", "RED_BOX", "-", "ontop", "inside", "open", "closed", "😀", "\u202e"]))
json_values = st.recursive(
    st.one_of(st.none(), st.booleans(), st.integers(-10**30, 10**30), st.floats(allow_nan=False), junk_text),
    lambda kids: st.one_of(st.lists(kids, max_size=4), st.dictionaries(junk_text, kids, max_size=4)),
    max_leaves=12)


@st.composite
def mutated(draw, base):
    """``base`` with a few random paths replaced, deleted or added."""
    data = json.loads(json.dumps(base))
    for _ in range(draw(st.integers(1, 4))):
        node, path = data, []
        while isinstance(node, (dict, list)) and node and draw(st.booleans()):
            key = draw(st.sampled_from(sorted(node) if isinstance(node, dict) else range(len(node))))
            path.append((node, key))
            node = node[key]
        if not path:
            if isinstance(data, dict):
                data[draw(junk_text)] = draw(json_values)
            continue
        parent, key = path[-1]
        action = draw(st.sampled_from(["replace", "delete", "add"]))
        if action == "replace":
            parent[key] = draw(json_values)
        elif action == "delete":
            del parent[key]
        elif isinstance(parent, dict):
            parent[draw(junk_text)] = draw(json_values)
        else:
            parent.append(draw(json_values))
    return data


def text_mutation(text: str, draw) -> str:
    kind = draw(st.sampled_from(["cut", "insert", "duplicate_key", "none"]))
    if kind == "cut":
        return text[:draw(st.integers(0, len(text)))]
    if kind == "insert":
        i = draw(st.integers(0, len(text)))
        return text[:i] + draw(st.sampled_from(['"', "{", "]", ",", "\\", "\x00", "1e999", "-", "\ud800"])) + text[i:]
    if kind == "duplicate_key" and text.startswith("{"):
        return '{"plan": [], ' + text[1:]
    return text


def run_cli(capsys, path) -> tuple[int, str]:
    rc = main(["verify", str(path)])
    _, err = capsys.readouterr()
    return rc, err


@PROFILE
@given(data=st.data())
def test_mutated_plan_files_give_a_report_or_one_error_line(capsys, data):
    doc = data.draw(mutated(PLAN))
    text = text_mutation(json.dumps(doc), data.draw)
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "plan.json")
        with open(path, "w", encoding="utf-8", errors="surrogatepass") as fh:
            fh.write(text)
        rc, err = run_cli(capsys, path)
    assert rc in (0, 1, 2), err
    if rc == 2:
        lines = err.strip().split("\n")
        assert len(lines) == 1 and lines[0].startswith("error: ") and lines[0].isprintable(), err
        assert len(lines[0]) < 2000
    else:
        assert err == ""


@PROFILE
@given(doc=mutated(SCENE))
def test_mutated_scene_graphs_compile_or_raise_a_gsr_error(doc):
    try:
        graph = from_dict(doc)
        problem = compile_graph(graph)
    except GsrError as exc:
        assert str(exc).isprintable() or "\n" in str(exc)
        return
    Verifier(problem).verify(["pick red_cube_1", "END"])


goal_tokens = st.sampled_from(["(", ")", "and", "or", "not", "imply", "forall", "exists", "=", "initially", "?x",
                               "?y", "-", "object", "cube", "box", "ontop", "inside", "opened", "holding",
                               "has-color", "red", "red_cube_1", "red_box", "table", "nosuch", "(?x", "?x)"])


@PROFILE
@given(tokens=st.lists(goal_tokens, max_size=40), wrap=st.integers(0, 120))
def test_random_goals_ground_or_raise_a_gsr_error(tokens, wrap):
    text = "(" * wrap + " ".join(tokens) + ")" * wrap
    problem = compile_graph(from_dict(SCENE))
    try:
        p = problem.with_goal(text)
    except GsrError:
        return
    v = Verifier(p)
    assert 0.0 <= v.verify(["pick red_cube_1"]).progress <= 1.0


@PROFILE
@given(reply=st.one_of(st.text(max_size=400), st.lists(st.sampled_from(
    ["Action:", "pick", "place", "on", "inside", "red_box", "red_cube_1", "(", ")", "then", "and", ",", ";", "\n",
     " " * 50, ".", "[", "]", "**", "`", "END", "the", "PICK", "(pick", "red_cube_1)"]), max_size=60).map("".join)))
def test_any_reply_gives_a_step_report(reply):
    v = Verifier(compile_graph(from_dict(SCENE)))
    parsed = parse_reply(reply, frozenset(v.problem.ids))
    assert isinstance(parsed, Parsed)
    r = v.step(v.initial, reply).report
    assert r.text == reply and isinstance(r.valid, bool)


@PROFILE
@given(word=st.text("abc_1", max_size=8), pool=st.lists(st.text("abc_1", min_size=1, max_size=8), max_size=40))
def test_best_match_is_difflibs_answer(word, pool):
    import difflib

    from gsr_sym._suggest import best_match

    hits = difflib.get_close_matches(word, pool, n=1, cutoff=0.6)
    assert best_match(word, pool) == (hits[0] if hits else None)


@PROFILE
@given(word=st.text("abcAB_1é", max_size=8), pool=st.lists(st.text("abcAB_1é", min_size=1, max_size=8), max_size=40))
def test_bounded_search_is_difflibs_answer(word, pool):
    """The pool-wide quick_ratio bounds prune exactly: the same answer as difflib over the pool
    (and over the lowered pool, mapped back to the original the Suggester keeps)."""
    import difflib

    from gsr_sym._suggest import _Bounded

    pool = sorted(set(pool))
    hits = difflib.get_close_matches(word, pool, n=1, cutoff=0.6)
    assert _Bounded(pool).best(word) == (hits[0] if hits else None)
    lowered = {c.lower(): c for c in pool}
    hits = difflib.get_close_matches(word.lower(), list(lowered), n=1, cutoff=0.6)
    b = _Bounded(list(lowered), lowered)
    got = b.best(word.lower())
    assert (b.original[got] if got else None) == (lowered[hits[0]] if hits else None)


def test_a_pool_keeps_its_suggester():
    from gsr_sym._suggest import Pool, closest, suggester

    pools = [Pool({f"red_cube_{i}", f"blue_box_{i}"}) for i in range(20)]
    first = [suggester(p) for p in pools]
    assert all(suggester(p) is s for p, s in zip(pools, first))  # 20 pools: none rebuilt
    assert closest("red_cub_3", pools[3]) == "red_cube_3"


@given(st.lists(st.integers(-1, 30), max_size=31))
@settings(max_examples=300, deadline=None)
def test_the_cycle_walk_finds_what_networkx_finds(up):
    """The cycles of a functional graph on positions (each node one parent, -1 for none), found by
    one walk per chain, are networkx's simple cycles of it."""
    import networkx as nx

    from gsr_sym.scene_graph import _cycles

    parent = {a: b for a, b in enumerate(up) if 0 <= b < len(up)}
    got = _cycles([parent.get(a, -1) for a in range(len(up))])
    want = list(nx.simple_cycles(nx.DiGraph(list(parent.items()))))
    assert sorted(sorted(c) for c in got) == sorted(sorted(c) for c in want)
    for c in got:  # each in walk order: every node's parent is the next
        assert all(parent[x] == c[(i + 1) % len(c)] for i, x in enumerate(c))
