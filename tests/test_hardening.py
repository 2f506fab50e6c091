"""Hostile input (issue 7): one regression test per class of failure seen, tried with fresh inputs.

Each class: reads that block or never end; super-linear text handling; uncapped goal grounding;
super-linear handling of valid scenes; exit 3 for bad input; validation holes; messages; two
verifier defects; rewards and the environment on any string; many plans in one process.

Nothing here times anything: a ``deadline`` only turns a hang (a quadratic pass over a megabyte
is hours) into a failure instead of a stuck suite.
"""

from __future__ import annotations

import contextlib
import dataclasses
import json
import os
import signal
import subprocess
import sys
from pathlib import Path

import jsonschema
import pytest

from gsr_sym._io import read_bytes, read_json
from gsr_sym.actions import ParseStatus, parse_reply
from gsr_sym.cli import main
from gsr_sym.compile import compile_graph
from gsr_sym.errors import GoalError, GsrError, PlanFormatError, SceneGraphError
from gsr_sym.resources import home
from gsr_sym.scene_graph import from_dict
from gsr_sym.verify import ErrorKind, Verifier

SCHEMA = json.loads((home() / "docs" / "verify-report.schema.json").read_text(encoding="utf-8"))
SCENE = {"nodes": [{"id": "table", "category": "table"}, {"id": "red_cube_1", "category": "cube",
                                                           "attributes": {"color": "red"}},
                   {"id": "red_box", "category": "box", "attributes": {"color": "red"}, "states": ["open"]}],
         "edges": [["red_cube_1", "ontop", "table"], ["red_box", "ontop", "table"]]}
PLAN = {"scene": SCENE, "goal": "(inside red_cube_1 red_box)", "plan": ["pick red_cube_1", "place inside red_box"]}


@contextlib.contextmanager
def deadline(seconds: int = 60):
    """Fail (instead of hanging the suite) if the block does not finish."""
    def boom(signum, frame):
        raise AssertionError(f"did not finish within {seconds} s: a hang or super-linear work")
    old = signal.signal(signal.SIGALRM, boom)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def run(capsys, *argv) -> tuple[int, str, str]:
    with deadline():
        rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def one_error(rc: int, err: str, *needles: str) -> str:
    assert rc == 2, err
    lines = err.strip("\n").split("\n")
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "internal error" not in err and "Traceback" not in err
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


def write_plan(tmp_path: Path, data, name: str = "plan.json") -> Path:
    p = tmp_path / name
    p.write_text(data if isinstance(data, str) else json.dumps(data), encoding="utf-8")
    return p


# -- 1. reads that block or never end ------------------------------------------------------------

@pytest.fixture
def fifo(tmp_path):
    p = tmp_path / "pipe.json"
    os.mkfifo(p)
    return p


@pytest.mark.parametrize("command", ["verify", "compile", "check", "render"])
def test_a_fifo_is_refused_without_blocking(capsys, fifo, command):
    rc, out, err = run(capsys, command, fifo)
    one_error(rc, err, "pipe.json", "FIFO", "not a regular file")
    assert out == ""


@pytest.mark.parametrize("target", ["/dev/zero", "/dev/urandom", "link"])
@pytest.mark.parametrize("command", ["verify", "compile"])
def test_a_device_or_a_link_to_one_is_refused_unread(capsys, tmp_path, target, command):
    path = Path(target)
    if target == "link":
        path = tmp_path / "scene.json"
        path.symlink_to("/dev/zero")
    rc, _, err = run(capsys, command, path)
    one_error(rc, err, "device", "not a regular file")


def test_a_fifo_or_device_as_the_scene_or_the_domain_of_a_plan(capsys, tmp_path, fifo):
    p = write_plan(tmp_path, {**PLAN, "scene": str(fifo)})
    one_error(*run(capsys, "verify", p)[::2], "FIFO")
    (tmp_path / "dom.pddl").symlink_to("/dev/zero")
    p = write_plan(tmp_path, {**PLAN, "domain": "dom.pddl"})
    one_error(*run(capsys, "verify", p)[::2], "dom.pddl", "device")


def test_the_size_cap_holds_for_scenes_plans_and_domains(capsys, tmp_path, monkeypatch):
    big = json.dumps({**SCENE, "meta": {"pad": "x" * 5000}})
    (tmp_path / "scene.json").write_text(big)
    p = write_plan(tmp_path, {**PLAN, "scene": "scene.json"})
    monkeypatch.setenv("GSR_SYM_MAX_BYTES", "4000")
    one_error(*run(capsys, "verify", p)[::2], "scene.json", "the limit is 4000 bytes", "GSR_SYM_MAX_BYTES")
    one_error(*run(capsys, "compile", tmp_path / "scene.json")[::2], "the limit is 4000 bytes")
    rc, _, err = run(capsys, "verify", "--max-bytes", "100", write_plan(tmp_path, PLAN, "inline.json"))
    one_error(rc, err, "inline.json", "the limit is 100 bytes")
    monkeypatch.setenv("GSR_SYM_MAX_BYTES", "100000")
    assert run(capsys, "verify", p)[0] == 0


def test_the_reader_never_reads_past_the_cap(tmp_path):
    p = tmp_path / "grows.json"
    p.write_bytes(b"x" * 10_000)
    with pytest.raises(SceneGraphError, match="the limit is 1000 bytes"):
        read_bytes(p, cap=1000, error=SceneGraphError)
    assert read_bytes(p, cap=10_000) == b"x" * 10_000


# -- 2. super-linear text handling ----------------------------------------------------------------

HOSTILE_TEXTS = {
    "spaces": "pick" + " " * 200_000 + "x",
    "spaces_then_separator": "pick a" + " " * 200_000 + "; place on b",
    "tabs_and_newlines": "place on" + "\t \n" * 70_000,
    "dots": "." * 100_000 + "x",
    "dots_and_bangs": ".!" * 100_000 + "pick a",
    "brackets": "[" * 200_000,
    "bracket_words": "[a" * 100_000,
    "the": "pick " + "the " * 50_000 + "x",
    "markers": "Action: " * 30_000,
    "next_spaces": ("next" + " " * 1000) * 200,
    "parens": "(" * 200_000,
    "pddl_words": "(pick " + "a " * 100_000,
    "and_then": "pick a and then " * 20_000,
    "binary": bytes(range(256)).decode("latin-1") * 800,
}


@pytest.mark.parametrize("case", sorted(HOSTILE_TEXTS))
def test_replies_parse_in_linear_time(case):
    ids = frozenset({"a", "b", "x", "red_box"})
    with deadline(30):
        for reply in (HOSTILE_TEXTS[case], HOSTILE_TEXTS[case] * 5):
            p = parse_reply(reply, ids)
            assert isinstance(p.status, ParseStatus)


def test_a_huge_step_is_verified_and_echoed_cut(capsys, tmp_path):
    p = write_plan(tmp_path, {**PLAN, "plan": ["pick" + " " * 1_000_000 + "red_cube_1", "x" * 1_000_000]})
    rc, out, err = run(capsys, "verify", p)
    assert rc == 1 and err == ""
    assert max(len(line) for line in out.splitlines()) < 1000


# -- 3. uncapped goal grounding -------------------------------------------------------------------

def test_a_goal_that_would_expand_without_bound_is_refused_with_its_size(capsys, tmp_path):
    goal = "(forall (?a ?b ?c ?d ?e ?f ?g ?h - object) (= ?a ?a))"
    rc, _, err = run(capsys, "verify", write_plan(tmp_path, {**PLAN, "goal": goal}))
    line = one_error(rc, err, "goal.pddl", "would expand to", "ground formulas", "the limit is 1,000,000")
    assert "GSR_SYM_MAX_GROUNDING" in line
    g = from_dict(SCENE)
    with pytest.raises(GoalError, match="would expand"):
        compile_graph(g, goal="(exists (?a ?b ?c ?d ?e ?f ?g ?h ?i ?j ?k ?l - object) (ontop ?a ?b))")


def test_the_grounding_budget_is_an_option(monkeypatch):
    g = from_dict(SCENE)
    goal = "(forall (?a ?b - object) (imply (ontop ?a ?b) (ontop ?a ?b)))"
    compile_graph(g, goal=goal)  # a few hundred: fine
    monkeypatch.setenv("GSR_SYM_MAX_GROUNDING", "10")
    with pytest.raises(GoalError, match="the limit is 10 "):
        compile_graph(g, goal=goal)


# -- 4. super-linear handling of valid scenes -----------------------------------------------------

def stack(n: int) -> dict:
    nodes = [{"id": "table", "category": "table"}] + [{"id": f"box_{i}", "category": "box"} for i in range(n)]
    edges = [["box_0", "ontop", "table"]] + [[f"box_{i}", "ontop", f"box_{i - 1}"] for i in range(1, n)]
    return {"nodes": nodes, "edges": edges}


def open_boxes(n: int) -> dict:
    return {"nodes": [{"id": "table", "category": "table"}]
            + [{"id": f"box_{i}", "category": "box", "states": ["open"]} for i in range(n)],
            "edges": [[f"box_{i}", "ontop", "table"] for i in range(n)]}


def test_a_tall_stack_and_many_open_boxes_compile_and_verify():
    with deadline(60):
        g = from_dict(stack(20_000))
        v = Verifier(compile_graph(g, goal="(holding box_19999)"))
        assert v.verify(["pick box_19999"]).success
        p = compile_graph(from_dict(open_boxes(20_000)))
        assert ("opened", "box_7") in p.init


def test_many_misspelt_ids_in_a_large_scene_are_listed_with_suggestions():
    scene = open_boxes(20_000)
    scene["edges"] += [[f"bx_{i}", "ontop", "table"] for i in range(200)]
    with deadline(60), pytest.raises(SceneGraphError) as e:
        from_dict(scene)
    msg = str(e.value)
    assert "200 problems" in msg and "… and 180 more" in msg
    assert "no node 'bx_0' (did you mean 'box_0'?)" in msg


def test_long_cycles_are_found_in_one_pass():
    scene = stack(5000)
    scene["edges"][0] = ["box_0", "ontop", "box_4999"]
    scene["edges"].append(["table", "ontop", "box_3"])
    with deadline(30), pytest.raises(SceneGraphError, match="ontop/inside cycle: box_0 -> box_4999 -> box_4998 .* -> box_1 -> box_0"):
        from_dict(scene)


# -- 5. exit 3 for bad input ---------------------------------------------------------------------

@pytest.mark.parametrize("path, needle", [("scene\x00.json", "not a usable file name"),
                                          ("sc\udc80ene.json", "cannot read")])
@pytest.mark.parametrize("command", ["verify", "compile", "check", "render"])
def test_unusable_file_names_are_input_errors(capsys, path, needle, command):
    line = one_error(*run(capsys, command, path)[::2], needle)
    assert line.isprintable()


@pytest.mark.parametrize("domain", ["dom\x00.pddl", "d\udc80m.pddl", "adir/", "latin1.pddl"])
def test_a_bad_domain_path_or_file_is_an_input_error(capsys, tmp_path, domain):
    (tmp_path / "adir").mkdir()
    (tmp_path / "latin1.pddl").write_bytes(b"(define (domain caf\xe9))")
    p = write_plan(tmp_path, {**PLAN, "domain": domain})
    rc, _, err = run(capsys, "verify", p)
    one_error(rc, err, "plan.json", "domain")


@pytest.mark.parametrize("text, needle", [
    ('{"scene": {"nodes": [], "meta": {"n": 1' + "0" * 5000 + '}}, "plan": []}', "an integer of 5001 digits"),
    ('{"scene": {"nodes": [{"id": "t", "category": "table", "pose": {"position": [1' + "0" * 400
     + ', 0, 0]}}]}, "plan": []}', "an integer of 401 digits"),
    ('{"scene": {"nodes": [{"id": "t", "category": "table", "pose": {"position": [1e400, 0, 0]}}]}, "plan": []}',
     "too large"),
    ('{"scene": {"nodes": []}, "plan": [], "name": NaN}', "NaN"),
])
def test_absurd_numbers_are_refused_with_their_path(capsys, tmp_path, text, needle):
    one_error(*run(capsys, "verify", write_plan(tmp_path, text))[::2], "plan.json", needle)


@pytest.mark.parametrize("depth", [450, 10_000])
def test_deep_goals_are_refused_not_recursed(capsys, tmp_path, depth):
    goal = "(and " * depth + "(holding red_cube_1)" + ")" * depth
    rc, _, err = run(capsys, "verify", write_plan(tmp_path, {**PLAN, "goal": goal}))
    one_error(rc, err, "goal", "nested more than 100 levels deep")
    goal = "(not " * 50 + "(holding red_cube_1)" + ")" * 50  # within the limit: fine
    assert run(capsys, "verify", write_plan(tmp_path, {**PLAN, "goal": goal}))[0] in (0, 1)


def test_deep_attribute_values_are_refused(capsys, tmp_path):
    deep = {"nodes": [{"id": "t", "category": "table", "attributes": {"x": json.loads("[" * 500 + "]" * 500)}}]}
    one_error(*run(capsys, "verify", write_plan(tmp_path, {**PLAN, "scene": deep}))[::2], "nested more than")


def test_a_real_bug_is_exit_3_naming_the_debug_variable(capsys, monkeypatch):
    def broken(args):
        raise KeyError("boom")
    monkeypatch.setitem(__import__("gsr_sym.cli", fromlist=["_COMMANDS"])._COMMANDS, "schema", broken)
    rc, out, err = run(capsys, "schema")
    assert rc == 3 and "internal error" in err and "GSR_SYM_DEBUG=1" in err and "bug in gsr-sym" in err


# -- 6. validation holes -------------------------------------------------------------------------

def test_duplicate_keys_are_refused_with_their_path(capsys, tmp_path):
    text = '{"scene": ' + json.dumps(SCENE) + ', "plan": ["pick red_cube_1"], "plan": []}'
    one_error(*run(capsys, "verify", write_plan(tmp_path, text))[::2], "plan.json: plan", "duplicate key 'plan'")
    text = json.dumps({**PLAN}).replace('"category": "cube"', '"category": "cube", "category": "box"')
    one_error(*run(capsys, "verify", write_plan(tmp_path, text))[::2], "scene.nodes[1].category", "duplicate key")
    with pytest.raises(SceneGraphError, match="duplicate key 'id'"):
        (tmp_path / "s.json").write_text('{"nodes": [{"id": "a", "id": "b", "category": "cube"}]}')
        read_json(tmp_path / "s.json", error=SceneGraphError)


@pytest.mark.parametrize("bad", ["box\n", "box\r\n", "box\u2028", "b" * 300])
def test_ids_are_matched_whole(bad):
    with pytest.raises(SceneGraphError):
        from_dict({"nodes": [{"id": bad, "category": "box"}]})


def test_a_parts_cycle_is_refused():
    scene = {"nodes": [{"id": "cab", "category": "cabinet", "parts": ["d1"]},
                       {"id": "d1", "category": "drawer", "parts": ["d2"]},
                       {"id": "d2", "category": "drawer", "parts": ["cab"]}]}
    with pytest.raises(SceneGraphError, match="parts cycle: cab -> d1 -> d2 -> cab"):
        from_dict(scene)


# -- 7. messages ---------------------------------------------------------------------------------

def test_echoed_input_is_cut_and_escaped(capsys, tmp_path):
    p = write_plan(tmp_path, {**PLAN, "x" * (1 << 20): 1})
    line = one_error(*run(capsys, "verify", p)[::2], "unknown field 'xxxx", "characters)")
    assert len(line) < 600
    scene = {"nodes": [{"id": "table", "category": "table"}], "edges": [["table", "ontop", "c\x1b[2Jube"]]}
    line = one_error(*run(capsys, "verify", write_plan(tmp_path, {**PLAN, "scene": scene}))[::2], "\\x1b[2J")
    assert "\x1b" not in line and line.isprintable()


def test_the_text_report_escapes_what_the_plan_file_says(capsys, tmp_path):
    doc = {**PLAN, "name": "n\x1b[2J", "goal": {"instruction": "put\x07 it\x1b]0;owned\x07", "pddl": PLAN["goal"]},
           "plan": ["pick red_cube_1\x1b[31m", "\x1b[2J" * 1000]}
    rc, out, err = run(capsys, "verify", write_plan(tmp_path, doc))
    assert rc == 1 and "\x1b" not in out and "\x07" not in out and "n\\x1b[2J" in out
    assert max(len(line) for line in out.splitlines()) < 1000


@pytest.mark.parametrize("node, needles", [
    ({"id": "ship", "category": "spaceship"}, ["unknown category 'spaceship'", "node 'ship'"]),
    ({"id": "c", "category": "cube", "attributes": {"color": "re d"}}, ["colour 're d'", "node 'c'"]),
    ({"id": "Table", "category": "table"}, ["same PDDL name"]),
])
def test_compile_errors_name_the_file_and_the_node(capsys, tmp_path, node, needles):
    scene = {**SCENE, "nodes": [*SCENE["nodes"], node]}
    (tmp_path / "scene.json").write_text(json.dumps(scene))
    for argv in (("compile", tmp_path / "scene.json"), ("check", tmp_path / "scene.json"),
                 ("verify", write_plan(tmp_path, {**PLAN, "scene": "scene.json"}))):
        one_error(*run(capsys, *argv)[::2], "scene.json", *needles)


def test_a_scene_graph_given_as_a_plan_file_says_so(capsys, tmp_path):
    one_error(*run(capsys, "verify", write_plan(tmp_path, SCENE))[::2], "a scene graph, not a plan file",
              "docs/plan-file.md")


# -- 8. two verifier defects ---------------------------------------------------------------------

def test_an_action_that_deletes_and_adds_an_atom_keeps_it(tmp_path):
    """(state − delete) ∪ add: PDDL's semantics (and VAL's and unified-planning's)."""
    domain = (home() / "domains" / "gsr.pddl").read_text(encoding="utf-8")
    # close also deletes and re-adds (handempty): a no-op on it that must leave it true
    domain = domain.replace("(:action close", "(:action close", 1)
    start = domain.index("(:action close")
    eff = domain.index(":effect", start)
    domain = domain[:eff] + ":effect (and (handempty) (not (handempty))" + domain[eff + len(":effect (and"):]
    (tmp_path / "d.pddl").write_text(domain)
    (tmp_path / "d.taxonomy.json").write_text((home() / "domains" / "gsr.taxonomy.json").read_text())
    pf = {**PLAN, "domain": "d.pddl", "goal": "(and (closed red_box) (handempty))", "plan": ["close red_box"]}
    from gsr_sym.plan_file import plan_from_dict

    plan = plan_from_dict(pf, base=tmp_path)
    r = Verifier(plan.problem).verify(plan.plan)
    assert r.success and ("handempty",) in r.final_state


def test_upper_case_ground_actions_are_read_as_pddl_does():
    v = Verifier(compile_graph(from_dict(SCENE), goal="(holding red_cube_1)"))
    r = v.verify(["(PICK RED_CUBE_1 TABLE_OBJ)"])
    assert r.success and r.steps[0].action == "(pick red_cube_1 table_obj)"
    r = v.verify(["(Pick Red_Cube_1 Table_Obj)", "(PLACE-INSIDE RED_CUBE_1 RED_BOX)"])
    assert r.valid


def test_place_with_an_empty_gripper_says_the_gripper_is_empty():
    v = Verifier(compile_graph(from_dict(SCENE)))
    s = v.verify(["place inside red_box"]).steps[0]
    assert s.error is ErrorKind.MISSING_STEP and "gripper is empty" in s.message and "?" not in s.message


def test_a_step_text_is_the_step_as_written():
    v = Verifier(compile_graph(from_dict(SCENE)))
    reply = "Thought: the cube first.\nAction: pick red_cube_1"
    s = v.verify([reply]).steps[0]
    assert s.text == reply and s.command == "pick red_cube_1"


# -- 9. rewards and the environment on any string -------------------------------------------------

JUNK = ["", " " * 1_000_000, "\x00\xff" * 10_000, "(" * 10_000 + ")" * 10_000, "(and " * 10_000,
        "Action: " + "pick " * 50_000, "\udc80" * 100, "[" * 100_000]


def test_reward_functions_return_a_number_for_any_completion():
    from gsr_sym import rewards

    scene = json.dumps(SCENE)
    funcs = [rewards.step_reward, rewards.grounding_reward, rewards.termination_reward, rewards.total_reward,
             rewards.progress_reward, rewards.quote_reward]
    with deadline(60):
        for f in funcs:
            out = f(None, JUNK + [[{"role": "assistant", "content": j} for j in JUNK[:2]], None, 5, {"x": 1}],
                    scene=[scene] * (len(JUNK) + 4), goal=["(inside red_cube_1 red_box)"] * (len(JUNK) + 4))
            assert len(out) == len(JUNK) + 4 and all(isinstance(x, float) for x in out)


def test_env_step_takes_any_string_as_an_invalid_step():
    from gsr_sym.bench import make

    env = make("sod-easy-00")
    env.reset(seed=0)
    with deadline(60):
        for junk in [*JUNK, {"action": ["x"]}, {"args": 3}, 7, None]:
            obs, reward, terminated, truncated, info = env.step(junk)
            assert info["valid"] is False and reward == 0.0 and not terminated


# -- 10. many plans in one process --------------------------------------------------------------

def test_several_plan_files_exit_with_the_worst_status(capsys, tmp_path):
    good = write_plan(tmp_path, PLAN, "good.json")
    bad_plan = write_plan(tmp_path, {**PLAN, "plan": ["place inside red_box"]}, "invalid.json")
    broken = write_plan(tmp_path, "{", "broken.json")
    rc, out, err = run(capsys, "verify", good, good)
    assert rc == 0 and out.count("result: VALID") == 2
    assert run(capsys, "verify", good, bad_plan)[0] == 1
    rc, out, err = run(capsys, "verify", "--json", good, broken, bad_plan)
    assert rc == 2 and err.count("error:") == 1 and "broken.json" in err
    rows = [json.loads(x) for x in out.splitlines()]
    for r in rows:
        jsonschema.Draft202012Validator(SCHEMA).validate(r)
    assert [r.get("success") for r in rows] == [True, None, False] and "error" in rows[1]
    assert [Path(r["file"]).name for r in rows] == ["good.json", "broken.json", "invalid.json"]


def test_jsonl_streams_one_report_per_line_in_the_schema(tmp_path):
    lines = [json.dumps(PLAN), "", "{not json", json.dumps({**PLAN, "plan": ["pick red_box_2"]}),
             json.dumps(SCENE), json.dumps({**PLAN, "name": "again"})]
    r = subprocess.run([sys.executable, "-m", "gsr_sym", "verify", "--jsonl", "-"], input="\n".join(lines) + "\n",
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    rows = [json.loads(x) for x in r.stdout.splitlines()]
    assert [x["line"] for x in rows] == [1, 3, 4, 5, 6]
    for x in rows:
        jsonschema.Draft202012Validator(SCHEMA).validate(x)
    assert rows[0]["success"] and rows[4]["success"] and rows[4]["name"] == "again"
    assert "error" in rows[1] and "invalid JSON" in rows[1]["error"]["message"]
    assert rows[2]["steps"][0]["error"] == "hallucination" and "did you mean 'red_box'" in rows[2]["steps"][0]["message"]
    assert "not a plan file" in rows[3]["error"]["message"]
    assert r.stderr.count("error:") == 2


def test_jsonl_output_is_the_json_report(capsys, tmp_path):
    """The fast writer gives what --json gives, field for field."""
    p = write_plan(tmp_path, {**PLAN, "plan": ["pick red_cube_1", "open red_box", "place inside red_box",
                                                "Action: pick x", "END"]})
    rc, out, _ = run(capsys, "verify", "--json", p)
    full = json.loads(out)
    f = tmp_path / "plans.jsonl"
    f.write_text(json.dumps(json.loads(p.read_text())) + "\n")
    rc2, out2, _ = run(capsys, "verify", "--jsonl", f)
    row = json.loads(out2)
    assert rc == rc2 == 1 and row.pop("line") == 1 and row == full


def test_an_oversized_jsonl_line_is_one_error(capsys, tmp_path, monkeypatch):
    f = tmp_path / "plans.jsonl"
    f.write_text(json.dumps({**PLAN, "description": "x" * 5000}) + "\n" + json.dumps(PLAN) + "\n")
    rc, out, err = run(capsys, "verify", "--jsonl", f, "--max-bytes", "2000")
    rows = [json.loads(x) for x in out.splitlines()]
    assert rc == 2 and "longer than the limit" in rows[0]["error"]["message"] and rows[1]["success"]


def test_verify_needs_files_or_a_stream(capsys, tmp_path):
    assert run(capsys, "verify")[0] == 2
    assert run(capsys, "verify", "--jsonl", "-", write_plan(tmp_path, PLAN))[0] == 2


def test_only_gsr_errors_escape_the_library(tmp_path):
    """Strict JSON and the reader raise the caller's GsrError subclass, nothing else."""
    (tmp_path / "x.json").write_bytes(b"\xff")
    for data in (b"\xff", b'{"a": 1, "a": 2}', b"[1e999]", b"[" * 100_000):
        (tmp_path / "x.json").write_bytes(data)
        with pytest.raises(PlanFormatError):
            read_json(tmp_path / "x.json", error=PlanFormatError)
    with pytest.raises(GsrError):
        read_json(tmp_path, error=GsrError)


@pytest.mark.parametrize("argv", [("render", "FIFO"), ("check", "/dev/zero"), ("import", "FIFO"), ("import", "/dev/zero"),
                                  ("sim", "run", "FIFO"), ("verify", "--jsonl", "/dev/zero"),
                                  ("datagen", "--check", "/dev/zero"), ("prompt", "no-such-task")])
def test_every_command_refuses_unreadable_input_with_exit_2(capsys, fifo, argv):
    argv = [str(fifo) if a == "FIFO" else a for a in argv]
    rc, _, err = run(capsys, *argv)
    one_error(rc, err)


def test_the_report_writer_is_byte_for_byte_the_json_report_on_many_plans():
    """ReportWriter memoises step bodies (valid steps by their ΔSG object) and final scene graphs;
    its lines must equal json.dumps of the report on plans that share tasks, commands and states."""
    from gsr_sym.batch import BatchVerifier, ReportWriter, dumps_line, outcome_dict
    from gsr_sym.random_scenes import random_goal, random_plan, random_scene

    batch, writer = BatchVerifier(), ReportWriter()
    for t in range(6):
        graph = random_scene(900 + t, 10 + 7 * t)
        goal = random_goal(graph, t)
        problem = compile_graph(graph, goal=goal)
        for j in range(12):
            plan = random_plan(problem, t * 100 + j % 5, 30, p_valid=(0.6, 0.9, 1.0)[j % 3])
            o = batch.obj({"name": f"p{t}-{j}", "scene": graph.to_dict(), "goal": goal, "plan": plan},
                          source=f"t{t}", line=j)
            assert o.error is None
            assert writer.line(o, key="line", value=j) == dumps_line(outcome_dict(o, key="line", value=j))


def test_the_report_writer_falls_back_to_to_graph_when_its_fast_graph_text_differs(monkeypatch):
    """The writer's straight-from-the-state graph text is checked against to_graph on a problem's
    first graphs; a difference (a problem type whose to_graph does more) means the slow way for good."""
    import gsr_sym.batch as batch_mod
    from gsr_sym.batch import BatchVerifier, ReportWriter, dumps_line, outcome_dict
    from gsr_sym.random_scenes import random_goal, random_plan, random_scene

    monkeypatch.setattr(batch_mod._GraphText, "__call__", lambda self, state: '{"nodes":[]}')
    batch, writer = BatchVerifier(), ReportWriter()
    graph = random_scene(77, 20)
    goal = random_goal(graph, 77)
    problem = compile_graph(graph, goal=goal)
    for j in range(8):
        o = batch.obj({"scene": graph.to_dict(), "goal": goal, "plan": random_plan(problem, j, 20)}, source="x")
        assert writer.line(o) == dumps_line(outcome_dict(o))


def _stream_lines(batch, text: bytes) -> list[str]:
    import io

    from gsr_sym.batch import dumps_line, outcome_dict

    return [dumps_line(outcome_dict(o, key="line", value=o.line)) for o in batch.jsonl(io.BytesIO(text))]


def test_the_stream_reader_gives_what_the_full_parse_gives_on_tricky_lines(monkeypatch):
    """The line reader takes a recurring inline scene from its cache of scene texts; every line
    must come out as it does when each line is parsed whole (errors included): a scene that
    shares a cached scene's first 256 characters but differs after, whitespace around the scene,
    a duplicate key inside a scene (first seen) or at the top level, a NaN in the plan, a line
    that is not UTF-8, a truncated line, trailing data, a scene that is not an object."""
    import gsr_sym.batch as batch_mod
    from gsr_sym.batch import BatchVerifier
    from gsr_sym.random_scenes import random_goal, random_plan, random_scene

    scenes = []
    for t in range(3):
        graph = random_scene(300 + t, 25)
        goal = random_goal(graph, t)
        scenes.append((graph, goal, compile_graph(graph, goal=goal)))
    graph, goal, problem = scenes[0]
    other = graph.to_dict()
    other["nodes"][-1] = {**other["nodes"][-1], "attributes": {**other["nodes"][-1].get("attributes", {}), "x": 1}}
    lines = []
    for j in range(30):
        g, gl, pr = scenes[j % 3]
        lines.append(json.dumps({"name": f"p{j}", "scene": g.to_dict(), "goal": gl,
                                 "plan": random_plan(pr, j, 12, p_valid=0.8)}))
    scene_text = json.dumps(graph.to_dict())
    assert scene_text in lines[0]
    plan_text = json.dumps(random_plan(problem, 5, 8))
    k = max(i for i, c in enumerate(scene_text) if c.isdigit())
    same_length = scene_text[:k] + str((int(scene_text[k]) + 1) % 10) + scene_text[k + 1:]
    lines += [
        json.dumps({"scene": other, "goal": goal, "plan": ["pick x"]}),           # differs after the prefix
        '{"scene": ' + same_length + ', "plan": ' + plan_text + "}",             # and of the same length
        '{ "scene" :\t' + scene_text + ' , "plan": ' + plan_text + " }  ",       # whitespace
        '{"scene": ' + scene_text[:-1] + ', "nodes": []}, "plan": []}',          # duplicate key in the scene
        '{"scene": ' + scene_text + ', "plan": [], "plan": ' + plan_text + "}",  # duplicate top-level key
        '{"scene": ' + scene_text + ', "plan": [NaN]}',
        '{"scene": ' + scene_text + ', "plan": ' + plan_text,                    # truncated
        '{"scene": ' + scene_text + ', "plan": []} []',                          # trailing data
        '{"scene": ' + scene_text + ', "plan": [1' + "0" * 5000 + "]}",          # a huge integer
        '{"scene": [' + scene_text + '], "plan": []}',
        '{"scene": "no-such-file.json", "plan": []}',
        "[]", "{}", '"text"',
    ]
    data = ("\n".join(lines) + "\n").encode() + b'{"scene": \xff}\n' + lines[0].encode()
    got = _stream_lines(BatchVerifier(), data)
    monkeypatch.setattr(batch_mod._LineReader, "read", lambda self, line: None)  # every line parsed whole
    want = _stream_lines(BatchVerifier(), data)
    assert got == want
    assert sum('"error"' in line for line in got) >= 10


def test_the_stream_reader_reuses_a_recurring_scene():
    from gsr_sym.batch import _LineReader
    from gsr_sym.random_scenes import random_scene

    text = json.dumps(random_scene(1, 30).to_dict())
    reader = _LineReader()
    a = reader.read(('{"scene": ' + text + ', "plan": ["END"]}\n').encode())
    b = reader.read(('{"plan": ["END"], "scene": ' + text + "}\n").encode())
    assert a is not None and b is not None and a[0]["scene"] is b[0]["scene"] and a[1] == b[1]
    assert a[0]["plan"] == b[0]["plan"] == ["END"]


def test_a_stream_restores_the_collectors_threshold():
    import gc
    import io

    from gsr_sym.batch import BatchVerifier

    before = gc.get_threshold()
    stream = BatchVerifier().jsonl(io.BytesIO(b'{"plan": []}\n{"scene": "x.json", "plan": []}\n'))
    first = next(stream)
    assert first.error is not None and gc.get_threshold()[0] >= BatchVerifier.GC_THRESHOLD
    assert len(list(stream)) == 1 and gc.get_threshold() == before


def test_the_graph_text_from_the_difference_is_to_graphs_json_on_every_state():
    """The writer writes a final scene graph from what differs from the initial state; on every
    state of random plans (beside edges, opened lids, a held object, objects moved back home)
    it must be json.dumps of to_graph's dict."""
    from gsr_sym.batch import _GraphText, dumps_line
    from gsr_sym.random_scenes import random_goal, random_plan, random_scene

    checked = 0
    for t in range(8):
        graph = random_scene(500 + t, 15 + 5 * t)
        problem = compile_graph(graph, goal=random_goal(graph, t))
        text = _GraphText(problem)
        v = Verifier(problem)
        states = [v.initial]
        for j in range(3):
            state = v.initial
            for cmd in random_plan(problem, 31 * t + j, 25, p_valid=0.95):
                state = v.step(state, cmd).state
                states.append(state)
        for state in states:
            want = dumps_line(problem.to_graph(state).to_dict())[:-1]
            assert text(frozenset(state)) == want
            checked += 1
        # a problem whose initial state is not its graph's (objects already moved: extra edges)
        moved = dataclasses.replace(problem, init=frozenset(states[-1]))
        text = _GraphText(moved)
        for state in states[::-1]:
            assert text(frozenset(state)) == dumps_line(moved.to_graph(state).to_dict())[:-1]
            checked += 1
    assert checked > 1000


def test_a_large_build_leaves_nothing_frozen_and_cycles_collectable():
    import gc

    from gsr_sym._io import paused_gc

    class Node:
        pass

    with paused_gc(10**6):
        a, b = Node(), Node()
        a.other, b.other = b, a  # a cycle built while the collector is paused
    assert gc.get_freeze_count() == 0 and gc.isenabled()
    del a, b
    assert gc.collect() >= 2


def test_goal_ids_in_any_case_still_name_the_object():
    graph = from_dict({"nodes": [{"id": "table", "category": "table"}, {"id": "Red_Cube_1", "category": "cube"}],
                       "edges": [["Red_Cube_1", "ontop", "table"]]})
    for goal in ("(holding red_cube_1)", "(holding RED_CUBE_1)", "(holding Red_Cube_1)"):
        assert compile_graph(graph, goal=goal).goal is not None
    v = Verifier(compile_graph(graph, goal="(holding red_cube_1)"))
    assert v.verify(["pick Red_Cube_1"]).goal_satisfied


def test_the_compilers_index_is_what_a_scan_of_the_state_finds():
    """The verifier takes the held object, each object's location and the guards from the
    compiler instead of scanning every atom; on random scenes (drawers, lids, a held object)
    they must be what the scan finds, and a problem whose state was replaced is scanned."""
    from gsr_sym.random_scenes import random_plan, random_scene
    from gsr_sym.verify import _Where

    for t in range(12):
        problem = compile_graph(random_scene(700 + t, 10 + 4 * t))
        ix = problem._indexed
        assert ix is not None and ix.fits(problem)
        scan = _Where.of(problem.init)
        assert (ix.held, dict(ix.loc)) == (scan.held, scan.loc)
        guards: dict[str, str] = {}
        for a in problem.static:
            if a[0] == "guard" and (a[2] not in guards or a[1] != a[2]):
                guards[a[2]] = a[1]
        openables = {a[2] for a in problem.static if a[0] == "guard"}
        for v_guard in (ix.guard, Verifier(problem)._guard):
            assert {x: v_guard.get(x, x) for x in openables} == guards
        v = Verifier(problem)
        state = v.initial
        for cmd in random_plan(problem, t, 12, p_valid=0.9):
            state = v.step(state, cmd).state
        moved = dataclasses.replace(problem, init=frozenset(state))
        assert not moved._indexed.fits(moved)
        plan = random_plan(moved, t + 1, 12, p_valid=0.9)
        got = Verifier(moved).verify(plan)
        assert got.final_state == Verifier(problem).verify(plan, state=state).final_state


def test_a_layered_where_index_behaves_as_a_dict():
    import random

    from gsr_sym.verify import _MISSING, _Layered

    rng = random.Random(0)
    for _ in range(200):
        base = {f"o{i}": ("ontop", f"o{i}", "t") for i in range(rng.randrange(8))}
        d, lay = dict(base), _Layered(dict(base))
        frozen = dict(base)
        for _ in range(30):
            k = f"o{rng.randrange(10)}"
            op = rng.randrange(6)
            if op == 0:
                d[k] = lay[k] = ("inside", k, "b")
            elif op == 1:
                assert d.pop(k, None) == lay.pop(k, None)
            elif op == 2:
                if k in d:
                    del d[k]
                    del lay[k]
                else:
                    with pytest.raises(KeyError):
                        del lay[k]
            elif op == 3:
                assert d.get(k, _MISSING) is lay.get(k, _MISSING) or d.get(k) == lay.get(k)
                assert (k in d) == (k in lay)
            elif op == 4:
                copy = lay.copy()
                copy[k] = ("ontop", k, "x")
                assert lay.get(k) == d.get(k)
            else:
                if k in d:
                    assert lay[k] == d[k]
                else:
                    with pytest.raises(KeyError):
                        lay[k]
        assert lay.base == frozen  # the shared index is never written
        assert {k: lay.get(k) for k in [f"o{i}" for i in range(10)]} == {k: d.get(k) for k in [f"o{i}" for i in range(10)]}


def test_plans_on_a_layered_where_index_give_the_same_reports(monkeypatch):
    """A large scene's plan layers its changes over the initial where-index; forced on small
    scenes, every report must be the one the copied index gives."""
    import gsr_sym.verify as verify_mod
    from gsr_sym.random_scenes import random_goal, random_plan, random_scene

    for t in range(10):
        graph = random_scene(800 + t, 12 + 3 * t)
        problem = compile_graph(graph, goal=random_goal(graph, t))
        plans = [random_plan(problem, 17 * t + j, 30, p_valid=0.9) for j in range(3)]
        monkeypatch.setattr(verify_mod, "LAYER_AT", 10**9)
        want = [Verifier(problem).verify(p) for p in plans]
        monkeypatch.setattr(verify_mod, "LAYER_AT", 0)
        got = [Verifier(problem).verify(p) for p in plans]
        for a, b in zip(want, got):
            assert a.steps == b.steps and a.final_state == b.final_state


def test_static_facts_without_a_pass_over_every_atom_are_the_scans(monkeypatch):
    """On random scenes (fixed states such as full or folded among them), the static facts taken
    from what compile put among them equal a scan of every atom; a domain where that shortcut
    would not hold (a fluent predicate made static) gets the scan."""
    import gsr_sym.compile as compile_mod
    from gsr_sym.random_scenes import random_scene

    for t in range(10):
        p = compile_graph(random_scene(900 + t, 20 + 5 * t))
        assert p.static == frozenset(a for a in p.init if a[0] in p.domain.static_predicates)
    graph = from_dict({"nodes": [{"id": "table", "category": "table"}, {"id": "cup_1", "category": "mug",
                                                                          "states": ["full"]}],
                       "edges": [["cup_1", "ontop", "table"]]})
    p = compile_graph(graph)
    assert ("full", "cup_1") in p.static and ("ontop", "cup_1", "table") not in p.static
    monkeypatch.setattr(compile_mod, "_FLUENT_ADDS", frozenset({"ontop"}) | p.domain.static_predicates)
    assert compile_graph(graph).static == p.static  # through the scan, the same facts


def test_plans_on_a_layered_state_give_the_same_reports(monkeypatch):
    """A plan on a large state works on the start state and the atoms it toggled; forced on small
    scenes (every kind of step: valid, unmet preconditions, hallucinated, END), every report and
    the final state must be the ones a copied state gives."""
    import gsr_sym.verify as verify_mod
    from gsr_sym.random_scenes import random_goal, random_plan, random_scene

    checked = 0
    for t in range(12):
        graph = random_scene(950 + t, 12 + 3 * t)
        problem = compile_graph(graph, goal=random_goal(graph, t))
        plans = [random_plan(problem, 23 * t + j, 30, p_valid=0.8) for j in range(3)]
        for mode in ("continue", "stop"):
            monkeypatch.setattr(verify_mod, "LAYER_ATOMS", 10**9)
            want = [Verifier(problem).verify(p, mode=mode) for p in plans]
            monkeypatch.setattr(verify_mod, "LAYER_ATOMS", 0)
            got = [Verifier(problem).verify(p, mode=mode) for p in plans]
            for a, b in zip(want, got):
                assert a.steps == b.steps and a.final_state == b.final_state
                assert type(b.final_state) is frozenset
                checked += len(a.steps)
    assert checked > 1000


def test_a_layered_state_is_a_set_for_the_plan_loop():
    import random

    from gsr_sym.verify import _LayeredState

    rng = random.Random(1)
    for _ in range(200):
        start = frozenset(("p", str(i)) for i in range(rng.randrange(10)))
        real, lay = set(start), _LayeredState(start)
        for _ in range(20):
            atoms = {("p", str(rng.randrange(12))) for _ in range(rng.randrange(4))}
            if rng.random() < 0.5:
                real.difference_update(atoms)
                lay.difference_update(atoms)
            else:
                real.update(atoms)
                lay.update(atoms)
            probe = frozenset(("p", str(rng.randrange(12))) for _ in range(3))
            assert (probe <= real) == (probe <= lay) and real.isdisjoint(probe) == lay.isdisjoint(probe)
            assert probe - real == probe - lay and probe & real == probe & lay
            assert len(real) == len(lay) and set(lay) == real == lay.frozen()
        assert lay.start == start


def test_a_held_object_that_also_stands_somewhere_is_named_with_its_place():
    with pytest.raises(SceneGraphError, match="holds 'cube_1', which is also ontop table"):
        from_dict({"nodes": [{"id": "table", "category": "table"}, {"id": "cube_1", "category": "cube"}],
                   "edges": [["cube_1", "ontop", "table"]], "robot": {"holding": "cube_1"}})


def test_many_objects_with_two_places_are_listed_in_linear_time():
    n = 20_000
    nodes = [{"id": "table", "category": "table"}] + [{"id": f"cube_{i}", "category": "cube"} for i in range(n)]
    edges = [[f"cube_{i}", "ontop", "table"] for i in range(n)] + [[f"cube_{i}", "ontop", "cube_0"] for i in range(1, n)]
    with deadline(20), pytest.raises(SceneGraphError, match="on top of 2 objects"):
        from_dict({"nodes": nodes, "edges": edges})
