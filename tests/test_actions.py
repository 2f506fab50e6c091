"""The action language and reply extraction."""

import pytest

from gsr_sym.actions import Command, ParseStatus, PDDLCall, extract, parse_reply, parse_structured

IDS = {"red_cube_1", "red_box", "apple_01", "cabinet_1_drawer_middle", "coffee"}


@pytest.mark.parametrize("text, verb, arg", [
    ("pick red_cube_1", "pick", "red_cube_1"),
    ("Pick up the red_cube_1.", "pick", "red_cube_1"),
    ("LLM: pick red_cube_1", "pick", "red_cube_1"),
    ("place on red_box", "place_on", "red_box"),
    ("put on red_box", "place_on", "red_box"),
    ("place on top of red_box", "place_on", "red_box"),
    ("place inside red_box", "place_inside", "red_box"),
    ("put in red_box", "place_inside", "red_box"),
    ("put into the red_box", "place_inside", "red_box"),
    ("open cabinet_1_drawer_middle", "open", "cabinet_1_drawer_middle"),
    ("close red_box", "close", "red_box"),
    ("turn on coffee", "turn_on", "coffee"),
    ("switch off coffee", "turn_off", "coffee"),
    ("`pick red_cube_1`", "pick", "red_cube_1"),
    ("**Action:** pick red_cube_1", "pick", "red_cube_1"),
])
def test_commands(text, verb, arg):
    p = parse_reply(text, IDS)
    assert p.ok, p.message
    assert p.command == Command(verb, (arg,))


@pytest.mark.parametrize("text", ["END", "Task End", "task end.", "done"])
def test_end(text):
    assert parse_reply(text, IDS).command == Command("end")


def test_place_with_named_held_object():
    p = parse_reply("place red_cube_1 in red_box", IDS)
    assert p.command == Command("place_inside", ("red_box",), held="red_cube_1")


def test_reply_with_reasoning_takes_the_action_marker():
    reply = "The box is closed, so I must open it first.\nThen I can pick the cube.\nAction: open red_box"
    assert extract(reply) == "open red_box"
    assert parse_reply(reply, IDS).command == Command("open", ("red_box",))


def test_reply_without_marker_takes_the_last_line():
    reply = "I see a red cube on the table.\n\npick red_cube_1\n"
    assert parse_reply(reply, IDS).command == Command("pick", ("red_cube_1",))


def test_several_actions_in_one_reply():
    p = parse_reply("Action: pick red_cube_1, then place inside red_box", IDS)
    assert p.status is ParseStatus.MULTI_ACTION and p.count == 2
    assert "2 actions" in p.message


def test_hallucinated_object_suggests_the_closest_id():
    p = parse_reply("pick apple", IDS)
    assert p.status is ParseStatus.HALLUCINATION
    assert p.suggestion == "apple_01" and "did you mean 'apple_01'" in p.message


def test_unknown_action():
    p = parse_reply("push red_box", IDS)
    assert p.status is ParseStatus.UNKNOWN_ACTION and "push" in p.message


@pytest.mark.parametrize("text", ["pick", "pick red_cube_1 red_box", "open"])
def test_wrong_arity(text):
    assert parse_reply(text, IDS).status is ParseStatus.ARITY


@pytest.mark.parametrize("text", ["", "   ", "I am not sure what to do here, sorry", "42"])
def test_unparseable(text):
    assert parse_reply(text, IDS).status is ParseStatus.UNPARSEABLE


def test_structured_form():
    assert parse_structured({"action": "place_on", "args": ["red_box"]}, IDS).command == Command("place_on", ("red_box",))
    assert parse_structured({"action": "Place On", "args": ["red_box"]}, IDS).ok
    assert parse_structured({"action": "pick", "args": []}, IDS).status is ParseStatus.ARITY
    assert parse_structured({"action": "pik", "args": ["red_box"]}, IDS).suggestion == "pick"
    assert parse_structured({"action": "pick", "args": ["red_box"], "extra": 1}, IDS).status is ParseStatus.UNPARSEABLE


def test_ground_pddl_form():
    p = parse_reply("(pick red_cube_1 red_box)", IDS)
    assert p.command == PDDLCall("pick", ("red_cube_1", "red_box"))


def test_place_next_to_is_read_and_only_the_household_domain_has_it():
    from gsr_sym.actions import VERBS, parse_reply
    from gsr_sym.examples import load_example
    from gsr_sym.verify import ErrorKind, Verifier

    ids = {"plate_1", "cup_1"}
    for text in ("place next to plate_1", "put beside plate_1", {"action": "place_next_to", "args": ["plate_1"]}):
        p = parse_reply(text, ids)
        assert p.ok and p.command.verb == "place_next_to" and str(p.command) == "place next to plate_1"
    assert str(parse_reply("put cup_1 next to plate_1", ids).command) == "place cup_1 next to plate_1"
    assert "place_next_to" not in VERBS  # GSR-Bench's action space is unchanged
    r = Verifier(load_example("stack_chairs").problem).verify(["pick yellow_chair", "place next to purple_chair"])
    assert r.steps[1].error is ErrorKind.UNKNOWN_ACTION and "no 'place next to'" in r.steps[1].message
