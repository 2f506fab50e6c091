"""The worked examples of problems/examples, with the verdict each must get."""

import subprocess
import sys

import pytest

from gsr_sym.examples import example_names, load_example
from gsr_sym.verify import ErrorKind, Verifier

E = ErrorKind
EXPECTED = {
    # name: (success, errors per step)
    "stack_chairs": (True, [None, None, None, None, None]),
    "stack_chairs_wrong_1": (False, [None, None, None, None, E.PREMATURE_END]),
    "stack_chairs_wrong_2": (False, [None, None, E.WRONG_ORDER, E.MISSING_STEP, E.PREMATURE_END]),
    "closed_box": (False, [None, E.MISSING_STEP, E.WRONG_ORDER, E.WRONG_ORDER, E.PREMATURE_END]),
    "closed_box_fixed": (True, [None] * 8),
    "drawer_blocking": (False, [E.MISSING_STEP, None, E.WRONG_ORDER, E.MISSING_STEP, E.PREMATURE_END]),
    "drawer_blocking_fixed": (True, [None] * 5),
}


def test_every_example_has_an_expectation():
    assert sorted(EXPECTED) == example_names()


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_example_verdicts(name):
    pf = load_example(name)
    report = Verifier(pf.problem).verify(pf.plan, mode=pf.mode)
    success, errors = EXPECTED[name]
    assert report.success is success
    assert [s.error for s in report.steps] == errors


def test_wrong_stack_explains_in_scene_graph_words():
    pf = load_example("stack_chairs_wrong_2")
    step = Verifier(pf.problem).verify(pf.plan).steps[2]
    assert step.message == "yellow_chair is on top of blue_chair; pick needs nothing on it"


def test_cli_exit_codes_on_examples():
    ok = subprocess.run([sys.executable, "-m", "gsr_sym", "verify", "problems/examples/stack_chairs.json"],
                        capture_output=True, text=True)
    bad = subprocess.run([sys.executable, "-m", "gsr_sym", "verify", "problems/examples/drawer_blocking.json"],
                         capture_output=True, text=True)
    assert ok.returncode == 0 and "result: VALID" in ok.stdout
    assert bad.returncode == 1 and "blocks cabinet_1_drawer_middle" in bad.stdout


def test_verify_path_stays_light():
    """The CLI's verify path must not import unified-planning, torch or pybullet."""
    code = ("import sys; from gsr_sym.cli import main; main(['verify', '-q', 'problems/examples/stack_chairs.json']);"
            "heavy = [m for m in ('unified_planning', 'torch', 'pybullet', 'numpy', 'rich') if m in sys.modules];"
            "print('HEAVY', heavy)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True).stdout
    assert "HEAVY []" in out
