"""Property tests over random valid scene graphs (tests/strategies.py): I/O round trips,
canonical form and cleaning, rendering, compile round trips, verifier effects vs the
compiler, ΔSG, and the consistency checks' messages."""

from __future__ import annotations

import json
import os
import re

import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from gsr_sym.compile import compile_graph
from gsr_sym.delta import diff
from gsr_sym.errors import CompileError, SceneGraphError, shown
from gsr_sym.render import render
from gsr_sym.scene_graph import canonical_edge, clean, from_dict
from gsr_sym.verify import Verifier

from strategies import scene_dicts

#: GSR_SYM_PROPERTY_SCALE=20 multiplies every example budget (a longer hunt; the default run takes a few seconds).
SCALE = max(1, int(os.environ.get("GSR_SYM_PROPERTY_SCALE", "1")))
SETTINGS = settings(max_examples=100 * SCALE, deadline=None, suppress_health_check=[HealthCheck.too_slow])
FEW = settings(max_examples=40 * SCALE, deadline=None, suppress_health_check=[HealthCheck.too_slow])

INVERT = {"ontop": "under", "inside": "contains"}
VERBS = ("pick {}", "place on {}", "place inside {}", "open {}", "close {}", "turn on {}", "turn off {}")


def _raise_message(data) -> str:
    with pytest.raises(SceneGraphError) as info:
        from_dict(data)
    return str(info.value)


# -- I/O ----------------------------------------------------------------------------------------

@SETTINGS
@given(scene_dicts())
def test_dict_round_trip_is_identity_and_json_is_deterministic(d):
    g = from_dict(d)
    g2 = from_dict(g.to_dict())
    assert g2 == g
    assert g2.to_dict() == g.to_dict()
    assert g.to_json() == g.to_json() == g2.to_json()
    assert from_dict(json.loads(g.to_json())) == g
    assert json.loads(g.to_json()) == g.to_dict()


# -- canonical form and cleaning --------------------------------------------------------------

def _inverse(e: list[str]) -> list[str]:
    s, r, t = e
    if r in INVERT:
        return [t, INVERT[r], s]
    return [t, r, s]  # beside is symmetric


@SETTINGS
@given(scene_dicts(), st.data())
def test_inverse_and_duplicate_edges_give_the_same_graph_and_clean_reports_each(d, data):
    g = from_dict(d)
    raw: list[list[str]] = []
    n_flipped = n_dups = 0
    for e in d["edges"]:
        how = data.draw(st.sampled_from(["as is", "inverse", "twice", "both ways"]))
        forms = {"as is": [e], "inverse": [_inverse(e)], "twice": [e, e],
                 "both ways": [e, _inverse(e)] if data.draw(st.booleans()) else [_inverse(e), e]}[how]
        raw += forms
        n_flipped += sum(1 for f in forms if f[1] in ("under", "contains"))
        n_dups += len(forms) - 1
    ghosts = data.draw(st.lists(st.sampled_from(["ghost_1", "ghost_2", "phantom"]), max_size=2, unique=True))
    ids = [n["id"] for n in d["nodes"]]
    dangling = []
    for i, ghost in enumerate(ghosts):
        e = [ghost, "ontop", ids[0]] if i % 2 == 0 else [ids[0], "inside", ghost]
        dangling.append(" ".join(e))
    data_canon = {**d, "edges": raw}
    assert from_dict(data_canon) == g
    assert set(from_dict(data_canon).edges) == {canonical_edge(*e) for e in d["edges"]}

    dirty = {**d, "edges": raw + [e.split() for e in dangling]}
    if dangling:
        msg = _raise_message(dirty)
        assert all(f"no node '{ghost}'" in msg for ghost in ghosts)
    cg, rep = clean(dirty)
    assert cg == g
    assert len(rep.flipped) == n_flipped
    for f in rep.flipped:
        before, after = f.split(" -> ")
        s, r, t = before.split()
        assert r in ("under", "contains") and after == str(canonical_edge(s, r, t))
    assert len(rep.duplicates) == n_dups
    assert sorted(rep.dangling) == sorted(dangling)
    assert rep.changed == bool(n_flipped or n_dups or dangling)


@SETTINGS
@given(scene_dicts())
def test_robot_holding_edge_reads_like_the_robot_field(d):
    g = from_dict(d)
    held = d["robot"]["holding"]
    alt = {"nodes": d["nodes"], "edges": d["edges"] + ([["robot", "holding", held]] if held else []),
           "robot": {"holding": None}}
    assert from_dict(alt) == g and from_dict(alt).holding == held


# -- rendering ----------------------------------------------------------------------------------

def _items(line: str) -> tuple[str, list[str]]:
    head, _, rest = line.partition(": ")
    return head, sorted(rest.split("; "))


@SETTINGS
@given(scene_dicts(), st.integers(0, 2**32))
def test_render_is_deterministic_and_a_seed_only_permutes(d, seed):
    g = from_dict(d)
    text = render(g)
    assert text == render(g) == render(from_dict(g.to_dict()))
    shuffled = render(g, seed=seed)
    assert shuffled == render(g, seed=seed) == render(from_dict(g.to_dict()), seed=seed)
    a, b = text.split("\n"), shuffled.split("\n")
    assert len(a) == len(b) == 3
    assert [x[:len("objects: ")] for x in a] == [x[:len("objects: ")] for x in b]
    assert _items(a[0]) == _items(b[0]) and _items(a[1]) == _items(b[1]) and a[2] == b[2]
    assert len(_items(a[0])[1]) == len(g.nodes)
    assert a[1] == "relations: none" if not g.edges else len(_items(a[1])[1]) == len(g.edges)


# -- compile round trip ------------------------------------------------------------------------

@SETTINGS
@given(scene_dicts())
def test_compile_of_to_graph_of_init_is_idempotent(d):
    g = from_dict(d)
    p = compile_graph(g, "gsr")
    g2 = p.to_graph(p.init)
    p2 = compile_graph(g2, "gsr")
    assert p2.init == p.init
    assert p2.objects == p.objects and p2.names == p.names
    assert p2.to_pddl() == p.to_pddl()
    assert set(g2.edges) == set(g.edges) and g2.holding == g.holding
    assert p.to_graph(p2.init) == g2


@SETTINGS
@given(scene_dicts(explicit_states=True))
def test_to_graph_of_init_is_the_graph_when_states_are_explicit(d):
    g = from_dict(d)
    p = compile_graph(g, "gsr")
    assert p.to_graph(p.init) == g


@FEW
@given(scene_dicts(), st.randoms(use_true_random=False))
def test_compile_ignores_node_and_edge_order(d, rnd):
    nodes, edges = list(d["nodes"]), list(d["edges"])
    rnd.shuffle(nodes)
    rnd.shuffle(edges)
    a = compile_graph(from_dict(d)).to_pddl()
    assert compile_graph(from_dict({**d, "nodes": nodes, "edges": edges})).to_pddl() == a


# -- the verifier's effects agree with the compiler --------------------------------------------

def _applicable(v: Verifier, state, ids):
    """Every command that applies in ``state`` and changes it, with its step result."""
    out = []
    for nid in ids:
        for verb in VERBS:
            res = v.step(state, verb.format(nid))
            if res.report.valid and res.report.error is None:
                out.append((verb.format(nid), res))
    return out


@settings(max_examples=200 * SCALE, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(scene_dicts(max_items=8), st.data())
def test_applied_actions_agree_with_the_compiler_and_with_diff(d, data):
    g = from_dict(d)
    p = compile_graph(g, "gsr")
    v = Verifier(p)
    state = p.init
    ids = sorted(g.ids)
    assert diff(g, g).empty and diff(p.to_graph(state), p.to_graph(state)).empty
    for _ in range(data.draw(st.integers(1, 12), label="steps")):
        options = _applicable(v, state, ids)
        if not options:
            break
        cmd, res = data.draw(st.sampled_from(options), label="command")
        new = res.state
        assert new != state
        before, after = p.to_graph(state), p.to_graph(new)
        # the compiler reads the new scene graph back into exactly the state the verifier computed
        assert compile_graph(after, "gsr").init == new, cmd
        # ΔSG of the two graphs is the step's predicted ΔSG
        delta, predicted = diff(before, after), res.report.delta
        assert set(delta.added_edges) == set(predicted.added_edges), cmd
        assert set(delta.removed_edges) == set(predicted.removed_edges), cmd
        assert {e for e in delta.added_edges if e.relation != "beside"} == \
               {e for e in predicted.added_edges if e.relation != "beside"}
        assert delta.states == predicted.states, cmd
        assert delta.holding == predicted.holding, cmd
        assert not delta.empty
        # the same command through verify() from this state agrees with step()
        rep = v.verify([cmd], state=state)
        assert rep.valid and rep.final_state == new
        state = new


# -- consistency checks name what is at fault --------------------------------------------------

def _located(d):
    return {e[0]: e for e in d["edges"] if e[1] in ("ontop", "inside")}


@FEW
@given(scene_dicts(), st.data())
def test_a_second_location_is_refused_naming_the_object(d, data):
    loc = _located(d)
    assume(loc)
    x = data.draw(st.sampled_from(sorted(loc)))
    others = [n["id"] for n in d["nodes"] if n["id"] not in (x, loc[x][2])]
    assume(others)
    c = data.draw(st.sampled_from(others))
    rel = data.draw(st.sampled_from(["inside", "ontop"]))
    msg = _raise_message({**d, "edges": d["edges"] + [[x, rel, c]]})
    assert f"'{x}'" in msg
    if rel == loc[x][1] == "inside":
        assert "inside 2 containers" in msg
    elif rel == loc[x][1] == "ontop":
        assert "on top of 2 objects" in msg
    else:
        assert "both inside" in msg


@FEW
@given(scene_dicts())
def test_a_support_cycle_is_refused_naming_its_nodes(d):
    loc = _located(d)
    assume(loc)
    x = sorted(loc)[0]
    chain = [x]
    while chain[-1] in loc:
        chain.append(loc[chain[-1]][2])
    root = chain[-1]
    msg = _raise_message({**d, "edges": d["edges"] + [[root, "ontop", x]]})
    assert "cycle" in msg
    m = re.search(r"ontop/inside cycle: (\S+(?: -> \S+)+)", msg)
    assert m and set(m.group(1).split(" -> ")) == set(chain)


@FEW
@given(scene_dicts())
def test_a_held_object_that_is_also_located_is_refused(d):
    loc = _located(d)
    assume(loc)
    x = sorted(loc)[-1]
    msg = _raise_message({**d, "robot": {"holding": x}})
    assert f"'{x}'" in msg and "robot" in msg


NODES = [{"id": "table_1", "category": "table"}, {"id": "red_box", "category": "box", "states": ["closed"]},
         {"id": "blue_box", "category": "box"}, {"id": "cube_1", "category": "cube"},
         {"id": "cube_2", "category": "cube"}]


def test_inside_two_containers():
    msg = _raise_message({"nodes": NODES, "edges": [["cube_1", "inside", "red_box"], ["cube_1", "inside", "blue_box"]]})
    assert "node 'cube_1'" in msg and "inside 2 containers" in msg and "red_box" in msg and "blue_box" in msg
    # the same through the inverse relation
    msg = _raise_message({"nodes": NODES, "edges": [["red_box", "contains", "cube_1"], ["blue_box", "contains", "cube_1"]]})
    assert "node 'cube_1'" in msg and "inside 2 containers" in msg


@pytest.mark.parametrize("edges, members", [
    ([["cube_1", "ontop", "cube_2"], ["cube_2", "ontop", "cube_1"]], {"cube_1", "cube_2"}),
    ([["cube_1", "inside", "red_box"], ["red_box", "inside", "cube_1"]], {"cube_1", "red_box"}),
    ([["cube_1", "ontop", "cube_2"], ["cube_2", "ontop", "red_box"], ["red_box", "ontop", "cube_1"]],
     {"cube_1", "cube_2", "red_box"}),
    ([["cube_1", "ontop", "cube_2"], ["cube_1", "under", "cube_2"]], {"cube_1", "cube_2"}),
])
def test_ontop_inside_cycles(edges, members):
    msg = _raise_message({"nodes": NODES, "edges": edges})
    m = re.search(r"ontop/inside cycle: (\S+(?: -> \S+)+)", msg)
    assert m, msg
    assert set(m.group(1).split(" -> ")) == members
    assert msg.count("cycle:") == 1  # one cycle is reported once


def test_self_relation():
    msg = _raise_message({"nodes": NODES, "edges": [["cube_1", "ontop", "cube_1"]]})
    assert "edge 'cube_1 ontop cube_1'" in msg and "itself" in msg


@pytest.mark.parametrize("data", [
    {"nodes": NODES, "robot": {"holding": ["cube_1", "cube_2"]}},
    {"nodes": NODES, "edges": [["robot", "holding", "cube_1"], ["robot", "holding", "cube_2"]]},
    {"nodes": NODES, "edges": [["robot", "holding", "cube_1"]], "robot": {"holding": "cube_2"}},
])
def test_two_things_held(data):
    msg = _raise_message(data)
    assert "robot" in msg and "holds 2 things" in msg and "cube_1" in msg and "cube_2" in msg


def test_holding_the_same_thing_twice_is_one_thing():
    g = from_dict({"nodes": NODES, "edges": [["robot", "holding", "cube_1"]], "robot": {"holding": ["cube_1"]}})
    assert g.holding == "cube_1"


def test_dangling_ids_are_named_with_a_suggestion():
    msg = _raise_message({"nodes": NODES, "edges": [["cube_3", "ontop", "table_1"]]})
    assert "edge 'cube_3 ontop table_1'" in msg and "no node 'cube_3'" in msg and "did you mean 'cube_" in msg
    msg = _raise_message({"nodes": NODES, "edges": [["cube_1", "ontop", "tabel_1"]]})
    assert "no node 'tabel_1'" in msg and "did you mean 'table_1'" in msg
    msg = _raise_message({"nodes": NODES, "robot": {"holding": "cube_9"}})
    assert "'cube_9'" in msg and "robot" in msg
    msg = _raise_message({"nodes": [*NODES, {"id": "cab", "category": "cabinet", "parts": ["drawer_x"]}]})
    assert "node 'cab'" in msg and "'drawer_x'" in msg


@pytest.mark.parametrize("states, words", [(["open", "closed"], ("closed", "open")), (["on", "off"], ("off", "on")),
                                           (["full", "empty"], ("empty", "full"))])
def test_contradictory_states(states, words):
    msg = _raise_message({"nodes": [{"id": "thing_1", "category": "microwave", "states": states}]})
    assert "node 'thing_1'" in msg and "contradict" in msg and all(f"'{w}'" in msg for w in words)


def test_unknown_state_has_a_suggestion():
    msg = _raise_message({"nodes": [{"id": "box_1", "category": "box", "states": ["opened"]}]})
    assert "node 'box_1'" in msg and "unknown state 'opened'" in msg and "did you mean 'open'" in msg


@pytest.mark.parametrize("rel, hint", [("ontopp", "ontop"), ("insde", "inside"), ("undr", "under"),
                                        ("contain", "contains"), ("on_top", "ontop")])
def test_unknown_relation_has_a_suggestion(rel, hint):
    msg = _raise_message({"nodes": NODES, "edges": [["cube_1", rel, "table_1"]]})
    assert f"edge 'cube_1 {rel} table_1'" in msg and f"unknown relation '{rel}'" in msg
    assert f"did you mean '{hint}'" in msg


@pytest.mark.parametrize("bad", ["red box", "box(1)", "(box)", "1box", "box 1)", "", "a\tb", "_x", "box\n",
                                 "box\x1b[2J", "a\u202eb"])
def test_invalid_ids_are_named(bad):
    msg = _raise_message({"nodes": [{"id": bad, "category": "box"}]})
    assert "nodes[0]" in msg
    if bad:  # named, with control and format characters escaped (nothing reaches the terminal raw)
        assert f"'{shown(bad)}'" in msg and "not a valid name" in msg and msg.isprintable()


def test_ids_used_twice_and_case_clashes():
    msg = _raise_message({"nodes": [NODES[0], NODES[0]]})
    assert "node 'table_1'" in msg and "twice" in msg
    g = from_dict({"nodes": [{"id": "Box_1", "category": "box"}, {"id": "box_1", "category": "box"}]})
    with pytest.raises(CompileError) as info:
        compile_graph(g)
    assert "'Box_1'" in str(info.value) and "'box_1'" in str(info.value)


def test_every_problem_is_listed_at_once():
    msg = _raise_message({"nodes": [{"id": "a", "category": "box", "states": ["open", "closed"]}, NODES[0]],
                          "edges": [["a", "ontopp", "table_1"], ["ghost", "ontop", "table_1"]]})
    assert "3 problems" in msg and "'a'" in msg and "ontopp" in msg and "'ghost'" in msg


def _reference_edges(raw: list[list[str]]) -> list[tuple[str, str, str]]:
    """The canonical edges as the plain algorithm finds them: every edge turned canonical, kept once,
    in first-seen order."""
    out: dict[tuple[str, str, str], None] = {}
    for s, r, t in raw:
        c = canonical_edge(s, r, t)
        out.setdefault((c.source, c.relation, c.target), None)
    return list(out)


@SETTINGS
@given(scene_dicts(), st.data())
def test_edges_are_kept_once_in_first_seen_order_and_extra_locations_named(d, data):
    """scene_graph keeps an object's first location in its support map and drops repeats of it
    there; the result (or the problems listed) is that of the plain dedupe by a set of keys."""
    ids = [n["id"] for n in d["nodes"]]
    raw = [list(e) for e in d["edges"]]
    for _ in range(data.draw(st.integers(0, 6))):
        how = data.draw(st.sampled_from(["repeat", "inverse", "new"]))
        if how != "new" and raw:
            e = data.draw(st.sampled_from(raw))
            raw.insert(data.draw(st.integers(0, len(raw))), e if how == "repeat" else _inverse(e))
        else:
            s, t = data.draw(st.sampled_from(ids)), data.draw(st.sampled_from(ids))
            assume(s != t)
            raw.append([s, data.draw(st.sampled_from(["ontop", "inside", "under", "contains", "beside"])), t])
    want = _reference_edges(raw)
    located: dict[str, list[tuple[str, str, str]]] = {}
    for e in want:
        if e[1] != "beside":
            located.setdefault(e[0], []).append(e)
    try:
        g = from_dict({**d, "edges": raw})
    except SceneGraphError as exc:
        multi = sorted(x for x, es in located.items() if len(es) > 1)
        assume(multi)  # refused for another reason (a cycle, a non-container): checked elsewhere
        assert f"node '{multi[0]}'" in str(exc) or len(multi) > 20
        return
    assert [(e.source, e.relation, e.target) for e in g.edges] == want
    assert all(len(es) == 1 for es in located.values())
    assert g.node(ids[0]).id == ids[0] and set(g.ids) == set(ids)


@pytest.mark.parametrize("large", [False, True])
def test_compile_reads_categories_and_names_alike_with_and_without_renamed_ids(monkeypatch, large):
    """compile maps ids and PDDL names with dicts, or for a large scene (forced here) with maps over
    its per-node lists; it looks a category up by id only where it is asked (inside edges'
    targets, parts, the held object).  Every path gives the same atoms and maps, and its errors
    name the node at fault."""
    import gsr_sym.compile as compile_module

    monkeypatch.setattr(compile_module, "LARGE", 0 if large else 10**9)
    nodes = [{"id": "table_1", "category": "table"}, {"id": "red_box", "category": "box", "states": ["open"]},
             {"id": "cube_1", "category": "cube"}, {"id": "cube_2", "category": "cube"},
             {"id": "cabinet_1", "category": "cabinet", "parts": ["cabinet_1_drawer_top", "cabinet_1_drawer_bottom"]},
             {"id": "cabinet_1_drawer_top", "category": "drawer"}, {"id": "cabinet_1_drawer_bottom", "category": "drawer"}]
    edges = [["red_box", "ontop", "table_1"], ["cube_1", "inside", "red_box"], ["cabinet_1", "ontop", "table_1"]]
    same = compile_graph(from_dict({"nodes": nodes, "edges": edges, "robot": {"holding": "cube_2"}}))
    assert isinstance(same.ids, dict) is not large
    assert dict(same.ids) == dict(same.names) == {n["id"]: n["id"] for n in nodes}
    upper = [dict(n, id=n["id"].replace("cube_1", "Cube_1")) for n in nodes] + [{"id": "table", "category": "table"}]
    renamed = compile_graph(from_dict({"nodes": upper, "robot": {"holding": "cube_2"},
                                       "edges": [[e[0].replace("cube_1", "Cube_1"), e[1], e[2]] for e in edges]}))
    assert renamed.names["cube_1"] == "Cube_1" and renamed.ids["Cube_1"] == "cube_1"
    assert renamed.ids["table"] == "table_obj" and renamed.names["table_obj"] == "table"
    assert "table" not in renamed.names and "cube_1" not in renamed.ids and "Cube_1" not in renamed.names
    assert list(renamed.names) == [renamed.ids[n["id"]] for n in upper] and len(renamed.names) == len(upper)
    assert list(renamed.ids.items()) == [(n["id"], renamed.ids[n["id"]]) for n in upper]
    assert renamed.objects["cube_1"] == "cube" and renamed.objects["table_obj"] == "table"
    assert renamed.objects["red"] == "color" and "table" not in renamed.objects
    assert dict(renamed._home) == {a[1]: a for a in renamed.init if a[0] in ("ontop", "inside")}
    assert {a for a in renamed.init if "table_obj" not in a} == same.init
    assert ("inside", "cube_1", "red_box") in same.init and ("holding", "cube_2") in same.init
    assert ("guard", "cabinet_1_drawer_top", "cabinet_1_drawer_bottom") in same.static
    with pytest.raises(CompileError, match="cube_2 is a cube, which cannot hold things inside"):
        compile_graph(from_dict({"nodes": nodes, "edges": [["red_box", "ontop", "table_1"], ["cube_1", "inside", "cube_2"]]}))
    with pytest.raises(CompileError, match="ids 'cube_2' and 'Cube_2' are the same PDDL name 'cube_2'"):
        compile_graph(from_dict({"nodes": nodes + [{"id": "Cube_2", "category": "cube"}], "edges": []}))
    with pytest.raises(CompileError, match="ids 'table' and 'table_obj' are the same PDDL name 'table_obj'"):
        compile_graph(from_dict({"nodes": nodes + [{"id": "table", "category": "table"},
                                                   {"id": "table_obj", "category": "table"}], "edges": []}))
    with pytest.raises(CompileError, match="holds table_1, a table that cannot be moved") as info:
        compile_graph(from_dict({"nodes": nodes, "edges": edges[:2], "robot": {"holding": "table_1"}}))
    assert info.value.where == "robot"


@given(scene_dicts(), st.integers(0, 2**16), st.sampled_from(["gsr", "household"]))
@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
def test_a_large_scene_compiles_and_verifies_as_a_small_one(data, seed, domain):
    """The maps compile makes for a large scene (forced here) over the graph's per-node lists
    hold what the dicts of a small one hold (ids, names, objects, locations), and a random plan
    verifies to the same report on either; a map pickles as the dict it stands for."""
    import pickle

    import gsr_sym.compile as compile_module
    from gsr_sym.random_scenes import random_plan

    g = from_dict(data)
    try:
        small = compile_graph(g, domain)
    except CompileError:
        return  # a scene the household domain refuses (a size that does not fit): checked elsewhere
    old = compile_module.LARGE
    compile_module.LARGE = 0
    try:
        large = compile_graph(from_dict(data), domain)
    finally:
        compile_module.LARGE = old
    assert not isinstance(large.ids, dict) and isinstance(small.ids, dict)
    for field in ("ids", "names", "objects", "_home"):
        a, b = getattr(small, field), getattr(large, field)
        assert list(a.items()) == list(b.items()) and len(a) == len(b), field
        assert pickle.loads(pickle.dumps(b)) == a
        for key in [*a, *small.ids, "nothing_here", *(k.upper() for k in a)]:
            assert (key in a) == (key in b) and a.get(key) == b.get(key), (field, key)
    assert large.init == small.init and large.static == small.static
    plan = random_plan(small, seed, 6)
    ra, rb = Verifier(small).verify(plan), Verifier(large).verify(plan)
    assert ra.to_dict() == rb.to_dict()
