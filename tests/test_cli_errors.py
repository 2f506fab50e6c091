"""Malformed input through the CLI: every one exits 2 with a single ``error:`` line that
names the field, node, edge or line; never a traceback; never a partial output file.
Also the success/failure exit codes of ``verify`` and its ``--json`` schema."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import jsonschema
import pytest

from gsr_sym.cli import main
from gsr_sym.examples import example_names
from gsr_sym.resources import home

EXAMPLES = home() / "problems" / "examples"
SCHEMA = json.loads((home() / "docs" / "verify-report.schema.json").read_text(encoding="utf-8"))

GOOD_SCENE = {"nodes": [{"id": "table_1", "category": "table"}, {"id": "red_cube", "category": "cube"},
                        {"id": "red_box", "category": "box", "states": ["closed"]}],
              "edges": [["red_cube", "ontop", "table_1"], ["red_box", "ontop", "table_1"]]}


@pytest.fixture(autouse=True)
def _no_debug(monkeypatch):
    monkeypatch.delenv("GSR_SYM_DEBUG", raising=False)
    monkeypatch.setenv("NO_COLOR", "1")


def run(capsys, *argv: str) -> tuple[int, str, str]:
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def assert_input_error(rc: int, err: str, *needles: str) -> str:
    """Exit 2, exactly one line on stderr, starting 'error:', naming every needle."""
    assert rc == 2, err
    assert "Traceback" not in err and "internal error" not in err, err
    lines = err.strip("\n").split("\n")
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    for n in needles:
        assert n in lines[0], (n, err)
    return lines[0]


def write(tmp_path: Path, name: str, content) -> Path:
    p = tmp_path / name
    if isinstance(content, bytes):
        p.write_bytes(content)
    elif isinstance(content, str):
        p.write_text(content, encoding="utf-8")
    else:
        p.write_text(json.dumps(content), encoding="utf-8")
    return p


def deep(depth: int = 100_000) -> str:
    return "[" * depth + "]" * depth


# -- scene-graph files: compile, render, check ------------------------------------------------

SCENE_CASES = {
    "bad_json": ('{"nodes": [\n  {"id": "a", "category": "table"},\n  {"id": "b" "category": "cube"}\n]}',
                 ["invalid JSON", "line 3, column 14"]),
    "empty_file": ("", ["invalid JSON", "line 1, column 1"]),
    "not_an_object": ("[1, 2]", ["object", "'nodes'"]),
    "missing_nodes": ({"edges": []}, ["'nodes'"]),
    "edges_not_a_list": ({"nodes": [], "edges": 5}, ["'edges' must be a list"]),
    "edges_an_object": ({"nodes": [], "edges": {"a": 1}}, ["'edges' must be a list"]),
    "node_not_an_object": ({"nodes": [1]}, ["nodes[0]", "must be an object"]),
    "id_not_a_string": ({"nodes": [{"id": ["x"], "category": "table"}]}, ["nodes[0]", "'id' must be"]),
    "bad_edge": ({**GOOD_SCENE, "edges": [["red_cube", "ontop"]]}, ["edges[0]", "an edge is"]),
    "missing_id": ({"nodes": [{"category": "table"}]}, ["nodes[0]", "missing field 'id'"]),
    "missing_category": ({"nodes": [{"id": "t"}]}, ["nodes[0]", "missing field 'category'"]),
    "unknown_field": ({"nodes": [{"id": "t", "category": "table"}], "edgez": []},
                      ["unknown field 'edgez'", "did you mean 'edges'"]),
    "unknown_node_field": ({"nodes": [{"id": "t", "catgory": "table"}]},
                           ["nodes[0]", "unknown field 'catgory'", "did you mean 'category'"]),
    "unknown_relation": ({**GOOD_SCENE, "edges": [["red_cube", "ontopp", "table_1"]]},
                         ["edge 'red_cube ontopp table_1'", "unknown relation 'ontopp'", "did you mean 'ontop'"]),
    "cycle": ({**GOOD_SCENE, "edges": [["red_cube", "ontop", "red_box"], ["red_box", "ontop", "red_cube"]]},
              ["cycle", "red_cube", "red_box"]),
    "inside_two": ({**GOOD_SCENE, "nodes": GOOD_SCENE["nodes"] + [{"id": "bowl_1", "category": "bowl"}],
                    "edges": [["red_cube", "inside", "red_box"], ["red_cube", "inside", "bowl_1"]]},
                   ["node 'red_cube'", "inside 2 containers"]),
    "dangling": ({**GOOD_SCENE, "edges": [["red_cub", "ontop", "table_1"]]},
                 ["no node 'red_cub'", "did you mean 'red_cube'"]),
    "two_held": ({**GOOD_SCENE, "edges": [], "robot": {"holding": ["red_cube", "red_box"]}},
                 ["robot", "holds 2 things"]),
    "contradictory": ({"nodes": [{"id": "box_1", "category": "box", "states": ["open", "closed"]}]},
                      ["node 'box_1'", "contradict"]),
    "id_with_space": ({"nodes": [{"id": "red box", "category": "box"}]}, ["nodes[0]", "'red box'", "not a valid name"]),
    "id_with_parens": ({"nodes": [{"id": "box(1)", "category": "box"}]}, ["nodes[0]", "'box(1)'", "not a valid name"]),
    "bad_pose": ({"nodes": [{"id": "t", "category": "table", "pose": {"position": [0, "x", 0]}}]},
                 ["nodes[0]", "pose.position"]),
    "non_utf8": (b'\xff\xfe{"nodes": []}', ["not UTF-8 text"]),
    "deeply_nested": (deep(), ["nested too deeply"]),
    "deeply_nested_nodes": ('{"nodes": ' + deep() + "}", ["nested too deeply"]),
}


@pytest.mark.parametrize("command", ["compile", "render", "check"])
@pytest.mark.parametrize("case", sorted(SCENE_CASES))
def test_malformed_scene_files(capsys, tmp_path, command, case):
    content, needles = SCENE_CASES[case]
    scene = write(tmp_path, "scene.json", content)
    rc, out, err = run(capsys, command, scene)
    if command == "check" and case == "dangling":  # check cleans: it drops the edge and says so
        assert rc == 1 and err == "" and "edges naming undeclared nodes (dropped): red_cub ontop table_1" in out
        return
    assert_input_error(rc, err, "scene.json", *needles)
    if command != "check":
        assert out == ""


@pytest.mark.parametrize("case", sorted(SCENE_CASES))
def test_compile_writes_no_output_file_on_bad_input(capsys, tmp_path, case):
    content, needles = SCENE_CASES[case]
    scene = write(tmp_path, "scene.json", content)
    out_file = tmp_path / "out" / "out.pddl"
    rc, out, err = run(capsys, "compile", scene, "-o", out_file)
    assert_input_error(rc, err, *needles)
    assert not out_file.exists()
    assert not out_file.parent.exists() or not any(out_file.parent.iterdir())
    assert sorted(p.name for p in tmp_path.iterdir()) in (["scene.json"], ["out", "scene.json"])


def test_compile_leaves_an_existing_output_file_alone_on_bad_input(capsys, tmp_path):
    scene = write(tmp_path, "scene.json", SCENE_CASES["cycle"][0])
    out_file = write(tmp_path, "out.pddl", "old contents\n")
    rc, _, err = run(capsys, "compile", scene, "-o", out_file)
    assert_input_error(rc, err, "cycle")
    assert out_file.read_text() == "old contents\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.pddl", "scene.json"]


@pytest.mark.parametrize("command", ["compile", "render", "check", "verify"])
def test_a_directory_or_a_missing_file(capsys, tmp_path, command):
    (tmp_path / "adir").mkdir()
    rc, out, err = run(capsys, command, tmp_path / "adir")
    assert_input_error(rc, err, "adir", "is a directory")
    rc, out, err = run(capsys, command, tmp_path / "nothere.json")
    assert_input_error(rc, err, "nothere.json", "cannot read")


@pytest.mark.parametrize("command", ["compile", "check"])
def test_unknown_category_has_a_suggestion(capsys, tmp_path, command):
    scene = write(tmp_path, "scene.json", {"nodes": [{"id": "t1", "category": "tabel"}]})
    rc, _, err = run(capsys, command, scene)
    assert_input_error(rc, err, "node 't1'", "unknown category 'tabel'", "did you mean 'table'")


@pytest.mark.parametrize("command", ["compile", "check"])
def test_unknown_domain(capsys, tmp_path, command):
    scene = write(tmp_path, "scene.json", GOOD_SCENE)
    rc, _, err = run(capsys, command, scene, "--domain", "gsrr")
    assert_input_error(rc, err, "unknown domain 'gsrr'", "did you mean 'gsr'")
    rc, _, err = run(capsys, command, scene, "--domain", tmp_path / "nope.pddl")
    assert_input_error(rc, err, "nope.pddl")


def test_compile_refuses_what_the_domain_cannot_represent(capsys, tmp_path):
    scene = write(tmp_path, "scene.json", {**GOOD_SCENE, "nodes": GOOD_SCENE["nodes"] + [
        {"id": "mug_1", "category": "mug"}], "edges": [["red_cube", "inside", "red_box"], ["mug_1", "ontop", "red_cube"]]})
    out_file = tmp_path / "out.pddl"
    rc, _, err = run(capsys, "compile", scene, "-o", out_file)
    assert_input_error(rc, err, "mug_1 ontop red_cube")
    assert not out_file.exists()


@pytest.mark.parametrize("goal, needles", [
    ("(ontopp red_cube red_box)", ["unknown predicate 'ontopp'", "did you mean 'ontop'"]),
    ("(ontop red_cub red_box)", ["unknown object 'red_cub'", "did you mean 'red_cube'"]),
    ("(ontop ?x red_box)", ["?x", "not bound"]),
    ("(ontop red_cube)", ["takes 2 argument"]),
    ("(and (ontop red_cube red_box)", ["unclosed '('"]),
    ("ontop red_cube red_box", ["goal"]),
])
def test_compile_bad_goal(capsys, tmp_path, goal, needles):
    scene = write(tmp_path, "scene.json", GOOD_SCENE)
    out_file = tmp_path / "out.pddl"
    rc, out, err = run(capsys, "compile", scene, "--goal", goal, "-o", out_file)
    assert_input_error(rc, err, *needles)
    assert not out_file.exists() and out == ""


def test_compile_to_a_directory_is_an_input_error(capsys, tmp_path):
    scene = write(tmp_path, "scene.json", GOOD_SCENE)
    (tmp_path / "adir").mkdir()
    rc, _, err = run(capsys, "compile", scene, "-o", tmp_path / "adir")
    assert_input_error(rc, err, "adir", "cannot write")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["adir", "scene.json"]  # no temporary file left


def test_compile_success_writes_the_whole_file_atomically(capsys, tmp_path):
    scene = write(tmp_path, "scene.json", GOOD_SCENE)
    out_file = tmp_path / "sub" / "out.pddl"
    rc, out, err = run(capsys, "compile", scene, "--goal", "(ontop red_cube red_box)", "-o", out_file)
    assert rc == 0 and err == "" and out == ""
    rc2, printed, _ = run(capsys, "compile", scene, "--goal", "(ontop red_cube red_box)")
    assert rc2 == 0 and out_file.read_text() == printed
    assert [p.name for p in out_file.parent.iterdir()] == ["out.pddl"]


# -- plan files: verify ------------------------------------------------------------------------

def plan(tmp_path: Path, data, name: str = "plan.json") -> Path:
    shutil.copy(EXAMPLES / "stack_chairs.scene.json", tmp_path / "scene.json")
    return write(tmp_path, name, data)


BASE = {"scene": "scene.json", "goal": "(ontop yellow_chair purple_chair)",
        "plan": ["pick yellow_chair", "place on purple_chair", "END"]}

PLAN_CASES = {
    "bad_json": ('{"scene": "scene.json",\n "plan": [\n  "pick yellow_chair"\n  "END"]}',
                 ["plan.json", "invalid JSON", "line 4, column 3"]),
    "not_an_object": ("[]", ["plan.json", "a plan file is a JSON object"]),
    "missing_scene": ({"plan": []}, ["plan.json", "missing field 'scene'"]),
    "missing_plan": ({"scene": "scene.json"}, ["plan.json", "missing field 'plan'"]),
    "unknown_field": ({**BASE, "plna": []}, ["plan.json", "unknown field 'plna'", "did you mean 'plan'"]),
    "unknown_goal_field": ({**BASE, "goal": {"pdl": "(handempty)"}},
                           ["goal", "unknown field 'pdl'", "did you mean 'pddl'"]),
    "unknown_domain": ({**BASE, "domain": "gsrr"}, ["unknown domain 'gsrr'", "did you mean 'gsr'"]),
    "plan_not_a_list": ({**BASE, "plan": "pick yellow_chair"}, ["plan.json", "plan", "must be a list"]),
    "bad_step": ({**BASE, "plan": ["pick yellow_chair", 7]}, ["plan.json", "plan[1]"]),
    "bad_mode": ({**BASE, "mode": "fast"}, ["plan.json", "mode", "'fast'"]),
    "inline_scene_missing_id": ({**BASE, "scene": {"nodes": [{"category": "table"}]}},
                                ["plan.json", "scene", "nodes[0]", "missing field 'id'"]),
    "inline_scene_bad_id": ({**BASE, "scene": {"nodes": [{"id": "yellow chair", "category": "chair"}]}},
                            ["plan.json", "scene", "'yellow chair'"]),
    "inline_scene_unknown_relation": (
        {**BASE, "scene": {"nodes": [{"id": "floor_1", "category": "floor"}, {"id": "c", "category": "chair"}],
                           "edges": [["c", "besides", "floor_1"]]}},
        ["edge 'c besides floor_1'", "did you mean 'beside'"]),
    "inline_scene_cycle": (
        {**BASE, "scene": {"nodes": [{"id": "a", "category": "chair"}, {"id": "b", "category": "chair"}],
                           "edges": [["a", "ontop", "b"], ["b", "ontop", "a"]]}},
        ["plan.json", "cycle"]),
    "inline_scene_unknown_category": ({**BASE, "scene": {"nodes": [{"id": "c", "category": "chiar"}]}},
                                      ["node 'c'", "unknown category 'chiar'", "did you mean 'chair'"]),
    "scene_file_missing": ({**BASE, "scene": "nothere.json"}, ["nothere.json", "cannot read"]),
    "goal_unknown_predicate": ({**BASE, "goal": "(ontopp yellow_chair purple_chair)"},
                               ["goal", "unknown predicate 'ontopp'", "did you mean 'ontop'"]),
    "goal_unknown_object": ({**BASE, "goal": {"pddl": "(ontop yelow_chair purple_chair)"}},
                            ["goal.pddl", "unknown object 'yelow_chair'", "did you mean 'yellow_chair'"]),
    "goal_unbound_variable": ({**BASE, "goal": "(ontop ?c purple_chair)"}, ["goal", "?c", "not bound"]),
    "goal_unbalanced": ({**BASE, "goal": "(and (ontop yellow_chair purple_chair)"}, ["goal", "unclosed"]),
    "goal_not_text": ({**BASE, "goal": {"pddl": 3}}, ["goal.pddl"]),
    "non_utf8": (b'{"scene": "scene.json", "plan": ["pick \xe9"]}', ["plan.json", "UTF-8"]),
    "deeply_nested": ('{"scene": "scene.json", "plan": ' + deep() + "}", ["plan.json", "nested too deeply"]),
}


@pytest.mark.parametrize("case", sorted(PLAN_CASES))
@pytest.mark.parametrize("as_json", [False, True])
def test_malformed_plan_files(capsys, tmp_path, case, as_json):
    content, needles = PLAN_CASES[case]
    p = plan(tmp_path, content)
    rc, out, err = run(capsys, "verify", p, *(["--json"] if as_json else []))
    line = assert_input_error(rc, err, *needles)
    if not as_json:
        assert out == ""  # no partial report
        return
    obj = json.loads(out)  # --json: the error as a JSON object on stdout, in the schema
    jsonschema.Draft202012Validator(SCHEMA).validate(obj)
    assert set(obj) == {"error"} and obj["error"]["exit_code"] == 2
    assert line == f"error: {obj['error']['where']}: {obj['error']['message']}"


def test_a_scene_file_with_errors_is_named(capsys, tmp_path):
    write(tmp_path, "bad.scene.json", SCENE_CASES["bad_json"][0])
    p = plan(tmp_path, {**BASE, "scene": "bad.scene.json"})
    rc, _, err = run(capsys, "verify", p)
    assert_input_error(rc, err, "bad.scene.json", "line 3, column 14")


def test_ten_megabytes_of_garbage(capsys, tmp_path):
    size = 10 * 1024 * 1024
    rng = __import__("random").Random(0)
    p = write(tmp_path, "binary.json", bytes(rng.getrandbits(8) for _ in range(4096)) * (size // 4096))
    rc, _, err = run(capsys, "verify", p)
    assert_input_error(rc, err, "binary.json", "UTF-8")
    text = ("garbage " * 16 + "\n") * (size // 129)
    p = write(tmp_path, "text.json", text)
    rc, _, err = run(capsys, "verify", p)
    assert_input_error(rc, err, "text.json", "invalid JSON", "line 1, column 1")
    p = write(tmp_path, "tail.json", '{"scene": "scene.json", "plan": [' + '"pick yellow_chair", ' * (size // 21) + "x]}")
    rc, _, err = run(capsys, "verify", p)
    assert_input_error(rc, err, "tail.json", "invalid JSON", "line 1, column")


def test_more_steps_than_max_steps(capsys, tmp_path):
    p = plan(tmp_path, {**BASE, "plan": ["pick yellow_chair", "place on purple_chair"] * 10})
    rc, out, err = run(capsys, "verify", p, "--max-steps", "5")
    assert_input_error(rc, err, "plan.json", "plan", "20 steps", "limit is 5")
    assert out == ""
    rc, out, err = run(capsys, "verify", p, "--max-steps", "20", "-q")
    assert rc in (0, 1) and err == ""


def test_a_ten_megabyte_plan_over_the_default_limit(capsys, tmp_path):
    steps = ["pick yellow_chair " + "x" * 32] * 200_000
    p = plan(tmp_path, {**BASE, "plan": steps})
    assert p.stat().st_size > 10_000_000
    rc, out, err = run(capsys, "verify", p)
    assert_input_error(rc, err, "plan.json", "200000 steps", "limit is 100000")
    assert out == ""


# -- verify's exit codes and --json schema -------------------------------------------------------

def test_verify_exit_codes_of_the_examples(capsys):
    rc, out, err = run(capsys, "verify", EXAMPLES / "stack_chairs.json")
    assert rc == 0 and err == "" and "VALID" in out
    rc, out, err = run(capsys, "verify", EXAMPLES / "stack_chairs_wrong_2.json")
    assert rc == 1 and err == "" and "INVALID" in out
    rc, out, err = run(capsys, "verify", EXAMPLES / "stack_chairs_wrong_2.json", "-q")
    assert rc == 1 and out.count("\n") == 1 and out.startswith("result:")


def test_the_schema_is_valid_and_printed_by_the_schema_command(capsys):
    jsonschema.Draft202012Validator.check_schema(SCHEMA)
    rc, out, _ = run(capsys, "schema")
    assert rc == 0 and json.loads(out) == SCHEMA


@pytest.mark.parametrize("name", example_names())
@pytest.mark.parametrize("mode", ["continue", "stop"])
def test_verify_json_validates_against_the_schema(capsys, name, mode):
    rc, out, err = run(capsys, "verify", EXAMPLES / f"{name}.json", "--json", "--mode", mode)
    assert rc in (0, 1) and err == ""
    report = json.loads(out)
    jsonschema.Draft202012Validator(SCHEMA).validate(report)
    assert report["success"] == (rc == 0) and report["mode"] == mode and report["name"]


def test_verify_json_of_a_bad_plan_validates(capsys, tmp_path):
    p = plan(tmp_path, {**BASE, "plan": ["pick yelow_chair", "dance", "place on", {"action": "pick", "args": []},
                                         "pick yellow_chair and place on purple_chair", "(pick yellow_chair floor)",
                                         "END", "pick blue_chair"]})
    rc, out, err = run(capsys, "verify", p, "--json")
    assert rc == 1 and err == ""
    report = json.loads(out)
    jsonschema.Draft202012Validator(SCHEMA).validate(report)
    assert report["first_failure"] == 0 and report["steps"][0]["suggestion"] == "yellow_chair"


# -- the same through a real process --------------------------------------------------------------

def cli(tmp_path: Path, *argv) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "GSR_SYM_DEBUG"}
    return subprocess.run([sys.executable, "-m", "gsr_sym", *map(str, argv)], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("case", ["bad_json", "deeply_nested", "non_utf8", "cycle"])
def test_subprocess_compile_bad_scene(tmp_path, case):
    content, needles = SCENE_CASES[case]
    write(tmp_path, "scene.json", content)
    r = cli(tmp_path, "compile", "scene.json", "-o", "out.pddl")
    assert_input_error(r.returncode, r.stderr, "scene.json", *needles)
    assert r.stdout == "" and not (tmp_path / "out.pddl").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.json"]


@pytest.mark.parametrize("case", ["bad_json", "unknown_field", "goal_unknown_object", "deeply_nested"])
def test_subprocess_verify_bad_plan(tmp_path, case):
    content, needles = PLAN_CASES[case]
    plan(tmp_path, content)
    r = cli(tmp_path, "verify", "plan.json", "--json")
    assert_input_error(r.returncode, r.stderr, *needles)
    obj = json.loads(r.stdout)  # the error object, and nothing of a report
    jsonschema.Draft202012Validator(SCHEMA).validate(obj)
    assert set(obj) == {"error"}
    r = cli(tmp_path, "verify", "plan.json")
    assert_input_error(r.returncode, r.stderr, *needles)
    assert r.stdout == ""


def test_subprocess_verify_examples_and_check(tmp_path):
    r = cli(tmp_path, "verify", EXAMPLES / "stack_chairs.json")
    assert r.returncode == 0 and r.stderr == ""
    r = cli(tmp_path, "verify", EXAMPLES / "stack_chairs_wrong_2.json", "--json")
    assert r.returncode == 1 and r.stderr == ""
    jsonschema.Draft202012Validator(SCHEMA).validate(json.loads(r.stdout))
    # check: a graph that cleaning changes exits 1, and names what it changed
    r = cli(tmp_path, "check", EXAMPLES / "stack_chairs.scene.json")
    assert r.returncode == 1 and "flipped" in r.stdout and "floor under blue_chair" in r.stdout
