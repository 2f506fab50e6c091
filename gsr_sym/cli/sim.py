"""``gsr-sym sim``: execute plans in pybullet, or extract a scene graph from the physics.

    gsr-sym sim run PLAN.json|TASK-ID [--out DIR] [--seed N] [--no-frames] [--gui]
    gsr-sym sim extract SCENE.json|TASK-ID [--seed N]

``run`` verifies each step on the observed graph, executes the valid ones (Algorithm 2), settles,
re-extracts (Algorithm 1) and compares the observed ΔSG with the verifier's prediction.  A task id
(``sod-easy-00``) runs Fast Downward's stored plan for that GSR-Bench task.  The run folder holds
``log.json`` (per step: the verifier's verdict, predicted and observed ΔSG, the execution log),
``frames/step-NNN.png`` (320x240, TinyRenderer) and ``run.gif``.

Exit codes: 0 every executed action succeeded and agreed with its prediction and the goal holds;
1 otherwise (any failed action, even one whose ΔSG happened to agree); 2 bad input (an ``--out``
onto a file or under one included, checked before any work) or the sim extra is missing.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

from gsr_sym.sim.errors import SimError, require_sim


def _parser() -> argparse.ArgumentParser:
    from gsr_sym.cli import Parser  # one error line for a bad command line, exit 2

    ap = Parser(prog="gsr-sym sim", description="Physics execution in pybullet (IK, OMPL RRT*).")
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="verify and execute a plan file (or a GSR-Bench task's stored plan)")
    r.add_argument("plan", help="plan.json (the file gsr-sym verify reads) or a task id such as sod-easy-00")
    r.add_argument("--out", default=None, help="run folder (default: results/sim/<name>)")
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--no-frames", action="store_true", help="skip the PNG frames and the GIF")
    r.add_argument("--gui", action="store_true", help="open pybullet's viewer (needs a display)")
    e = sub.add_parser("extract", help="build a scene, settle, extract its graph and compare with the source")
    e.add_argument("scene", help="a scene-graph JSON file or a task id")
    e.add_argument("--seed", type=int, default=0)
    return ap


def _load(spec: str):
    """(name, problem, plan) from a plan file or a task id."""
    from gsr_sym.errors import GsrError

    path = Path(spec)
    if path.suffix == ".json" or path.exists():
        from gsr_sym.plan_file import load_plan

        pf = load_plan(path)
        return pf.name or path.stem, pf.problem, list(pf.plan)
    from gsr_sym.tasks.freeze import benchmark_dir, load_task
    from gsr_sym.tasks.generate import parse_task_id

    parse_task_id(spec)
    task = load_task(spec)
    data = json.loads((benchmark_dir() / "baselines.json").read_text(encoding="utf-8"))
    plan = next((r["plan"] for r in data["runs"] if r["task"] == spec and r["planner"] == "fast-downward"
                 and r.get("verified") and r.get("plan")), None)
    if plan is None:
        raise GsrError(f"no stored plan for task '{spec}'")
    return spec, task.problem(), list(plan) + ["END"]


def _check_out(out: Path) -> None:
    """The run folder must be a folder (or not exist yet) with no file on its way."""
    from gsr_sym.errors import GsrError

    if out.exists() and not out.is_dir():
        raise GsrError("is a file, not a folder", where=f"--out {out}")
    for parent in out.parents:
        if parent.exists() and not parent.is_dir():
            raise GsrError(f"{parent} is a file, so no folder can be made under it", where=f"--out {out}")
    if out.exists() and not os.access(out, os.W_OK | os.X_OK):
        raise GsrError("is not writable", where=f"--out {out}")


def _run(args: argparse.Namespace) -> int:
    from gsr_sym.sim.render import frame, save_gif
    from gsr_sym.sim.run import run_plan
    from gsr_sym.sim.world import build

    if args.gui and not os.environ.get("DISPLAY"):
        raise SimError("--gui needs a display (DISPLAY is not set); leave it out to run headless")
    if args.out is not None:
        _check_out(Path(args.out))
    name, problem, plan = _load(args.plan)
    out = Path(args.out or Path("results") / "sim" / name)
    _check_out(out)
    frames_dir = out / "frames"
    frames_dir.mkdir(parents=True, exist_ok=True)
    images = []

    def on_step(i: int, world) -> None:
        if args.no_frames:
            return
        img = frame(world)
        img.save(frames_dir / f"step-{i + 1:03d}.png")
        images.append(img)

    world = build(problem.graph, seed=args.seed, gui=args.gui)
    try:
        res = run_plan(problem, plan, seed=args.seed, world=world, on_step=on_step)
    finally:
        world.close()
    if images:
        save_gif(images, out / "run.gif")
    (out / "log.json").write_text(json.dumps({"name": name, "seed": args.seed, **res.to_dict()}, indent=1) + "\n",
                                  encoding="utf-8")
    for d in res.initial_differences:  # what the physics could not build as the scene says
        print(f"initial scene: {d}")
    for d in res.scene_notes:  # sizes the physics changed to build the scene (a box widened for its contents)
        print(f"scene: {d}")
    for s in res.steps:
        text = " ".join(s.command.split())
        text = text if len(text) <= 44 else text[:43] + "…"
        if not s.executed:
            print(f"{s.index:>3}  {text:<44} {'END' if s.command == 'END' else 'not executed: ' + s.message}")
            continue
        a = s.action
        status = "ok" if a and a.success else f"failed ({a.cause if a else '?'})"
        verdict = "agree" if s.agree else "DISAGREE: " + "; ".join(s.differences)
        print(f"{s.index:>3}  {text:<44} {status:<10} {a.seconds if a else 0:5.2f} s  {verdict}")
    done = [s for s in res.steps if s.executed]
    failed = res.failed_actions
    agreement = f"{sum(1 for s in done if s.agree)}/{len(done)} steps" if done else "undefined (no step executed)"
    print(f"agreement {agreement}; failed actions {len(failed)}"
          + (" (" + ", ".join(f"{s.index} {s.action.cause}" for s in failed) + ")" if failed else "")  # type: ignore[union-attr]
          + f"; goal {'satisfied' if res.goal_satisfied else 'not satisfied' if res.goal_satisfied is False else 'none'}; "
          f"{res.seconds:.1f} s")
    print(f"run folder: {out}/ (log.json{', frames/, run.gif' if images else ''})")
    ok = bool(done) and all(s.agree for s in done) and not failed and res.goal_satisfied is not False
    return 0 if ok else 1


def _extract(args: argparse.Namespace) -> int:
    from gsr_sym.sim.extract import extract, symbolic_difference
    from gsr_sym.sim.world import build

    path = Path(args.scene)
    if path.suffix == ".json" or path.exists():
        from gsr_sym.scene_graph import load

        graph = load(path)
    else:
        from gsr_sym.tasks.freeze import load_task

        graph = load_task(args.scene).graph
    with build(graph, seed=args.seed) as world:
        observed = extract(world)
    diffs = symbolic_difference(graph, observed)
    print(observed.to_json())
    if diffs:
        print("differences from the source graph:\n  " + "\n  ".join(diffs))
        return 1
    print("identical to the source graph (edges, states, gripper)")
    return 0


def main(argv: list[str]) -> int:
    """Entry point of ``gsr-sym sim`` (the top-level CLI maps GsrError to exit 2)."""
    args = _parser().parse_args(argv)
    require_sim()
    return {"run": _run, "extract": _extract}[args.cmd](args)
