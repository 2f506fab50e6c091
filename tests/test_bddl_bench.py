"""The LIBERO suite of the bench: imported BDDL tasks in the GSR-Bench environment, run by a bench policy."""

import json
import shutil

from gsr_sym.bench.libero import load_tasks, make, run_libero


def test_tasks_from_a_folder_run_in_the_bench_environment(tmp_path):
    folder = tmp_path / "libero_goal"
    folder.mkdir()
    for name in ("libero_kitchen", "libero_regions"):
        shutil.copy(f"problems/bddl/{name}.bddl", folder)
    tasks = load_tasks(tmp_path)                               # over the household domain: goals as written
    assert [(t.id, t.cell, t.name, t.weakened, t.domain) for t in tasks] == [
        ("libero-goal-00", "libero-goal", "libero_kitchen", False, "household"),
        ("libero-goal-01", "libero-goal", "libero_regions", False, "household")]
    assert [t.weakened for t in load_tasks(tmp_path, domain="gsr")] == [False, True]   # gsr: no regions
    env = make(tasks[0])
    obs, info = env.reset(seed=0)
    assert obs["instruction"].startswith("put the cream cheese in the top drawer") and info["cell"] == "libero-goal"
    obs, reward, terminated, truncated, info = env.step("place inside wooden_cabinet_1_top_region")
    assert not info["valid"] and info["report"]["error"] == "missing_step"
    summary = run_libero("planner", tmp_path, out=tmp_path / "out", tasks=tasks)
    assert summary["cells"]["libero-goal@0"]["success_rate"] == 1.0
    assert "| GOAL | 0 | 1.000 | 1.000 |" in (tmp_path / "out" / "table.md").read_text()
    assert len((tmp_path / "out" / "episodes.jsonl").read_text().splitlines()) == 2
    settings = json.loads((tmp_path / "out" / "summary.json").read_text())["settings"]
    assert settings["weakened"] == 0 and settings["domain"] == "household"


def test_the_cli_runs_the_libero_suite(tmp_path, capsys):
    from gsr_sym.cli import main

    out = tmp_path / "lib"
    rc = main(["bench", "--suite", "libero", "--tasks", "problems/bddl", "--out", str(out)])
    text = capsys.readouterr().out
    assert rc == 0 and "| level |" in text and (out / "summary.json").is_file()
    assert main(["bench", "--tasks", "problems/bddl"]) == 2  # a folder needs --suite libero
    assert main(["bench", "--suite", "libero"]) == 2         # and the suite needs a folder


def test_the_behavior_suite_runs_the_activities_with_libero_tables(tmp_path, capsys):
    from gsr_sym.bddl.knowledge import activity_files, package_root
    from gsr_sym.cli import main

    if package_root() is None:
        import pytest

        pytest.skip("needs BEHAVIOR's BDDL library (pip install bddl)")
    folder = tmp_path / "acts"
    for name in ("bag_groceries", "fixing_broken_chair"):   # one imports as written, one is refused (broken)
        src = next(f for f in activity_files() if f.parent.name == name)
        (folder / name).mkdir(parents=True)
        shutil.copy(src, folder / name / "problem0.bddl")
    out = tmp_path / "res"
    rc = main(["bench", "--suite", "behavior", "--tasks", str(folder), "--policy", "planner", "--out", str(out)])
    text = capsys.readouterr().out
    assert rc == 0 and "| level | noise | TP | success | mean steps | episodes |" in text
    assert "| BEHAVIOR | 0 | 1.000 | 1.000 |" in text and "1 activity not a task (empty 1" in text
    refused = json.loads((out / "refused.json").read_text())
    assert [r["kind"] for r in refused] == ["empty"] and "unknown predicates: broken" in refused[0]["why"]
    episode = json.loads((out / "episodes.jsonl").read_text().splitlines()[0])
    assert episode["task"] == "behavior-bag_groceries-0"
    from gsr_sym.tasks.behavior import instance_seed

    assert instance_seed(folder / "bag_groceries" / "problem0.bddl") == instance_seed(src.parent.parent / "bag_groceries"
                                                                                       / "problem0.bddl")
