"""LIBERO's 130 BDDL files over the household domain: all import, plan and verify, goals as written.

LIBERO's files are not part of the repository. Point ``GSR_LIBERO_BDDL`` at LIBERO's
``libero/libero/bddl_files`` folder to run this (about two minutes on two cores); it is skipped otherwise.
"""

import importlib.util
import os
from pathlib import Path

import pytest

FOLDER = os.environ.get("GSR_LIBERO_BDDL")
pytestmark = pytest.mark.skipif(not FOLDER, reason="set GSR_LIBERO_BDDL to LIBERO's bddl_files folder")


def test_every_libero_task_plans_and_verifies_with_its_goal_as_written(tmp_path):
    spec = importlib.util.spec_from_file_location("libero_import", Path("benchmarks/libero_import.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    rows = mod.measure(Path(FOLDER), tmp_path, "household")
    assert len(rows) == 130
    failed = [(r["task"], r["reason"]) for r in rows if not r["verified"]]
    assert failed == []
    assert [r["task"] for r in rows if r["weakened"]] == []


def test_realistic_wrong_plans_on_libero_tasks():
    from gsr_sym import Verifier, compile_graph
    from gsr_sym.bddl import import_task, read_bddl
    from gsr_sym.scene_graph import from_dict

    def verifier(name: str) -> Verifier:
        im = import_task(read_bddl(next(Path(FOLDER).rglob(f"{name}.bddl"))))
        return Verifier(compile_graph(from_dict(im.scene), "household", goal=im.goal))

    v = verifier("open_the_top_drawer_and_put_the_bowl_inside")
    step = v.verify(["pick akita_black_bowl_1", "place inside wooden_cabinet_1_top_region"]).steps[1]
    assert step.error.value == "missing_step"
    assert step.message == "wooden_cabinet_1_top_region is closed; place inside needs it open"
    v = verifier("KITCHEN_SCENE7_put_the_white_bowl_to_the_right_of_the_plate")
    step = v.verify(["pick white_bowl_1", "place on kitchen_table_plate_left_region"]).steps[1]
    assert step.error.value == "hallucination" and step.suggestion
    assert v.verify(["pick white_bowl_1", "place on kitchen_table_plate_right_region", "END"]).success
    v = verifier("KITCHEN_SCENE3_turn_on_the_stove_and_put_the_frying_pan_on_it")
    report = v.verify(["pick chefmate_8_frypan_1", "place on flat_stove_1", "END"])
    assert report.steps[2].error.value == "premature_end"          # the stove is still off
