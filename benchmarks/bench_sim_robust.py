"""Robustness of the physical skills to pose error and to mass/friction variation, seeded.

For every trial the engine grounds its waypoints on the poses it sees; the target object is then
moved by a Gaussian error of σ in x and y (σ = 0, 1, 2 cm: the robot's estimate is off by that
much, as with a noisy perception), and its mass (× U(0.5, 2)) and friction (U(0.5, 1.0)) are
drawn anew.  Skills: pick-and-place of an item (the same scenes as bench_sim_skills.py) and a
drawer opened by the arm (the handle's pose error).  Success per skill and σ, and the failure
causes.

Run: .venv/bin/python benchmarks/bench_sim_robust.py [--trials 20] [--sigmas 0,0.01,0.02] [--out results/sim-robust]
"""

from __future__ import annotations

import argparse
import json
import random
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import bench_sim_skills as skills_bench  # noqa: E402


def _perturb(world, node: str, sigma: float, rng: random.Random, *, link: bool = False) -> None:
    """Move ``node`` by N(0, sigma) in x and y (a drawer: along its slide), vary mass and friction."""
    p = world.p
    body = world.bodies[node]
    if link:
        art = world.joints[node]
        q = world.joint_value(node)
        p.resetJointState(art.body, art.joint, max(0.0, q + abs(rng.gauss(0.0, sigma))))
        return
    pos, orn = p.getBasePositionAndOrientation(body)
    p.resetBasePositionAndOrientation(body, (pos[0] + rng.gauss(0.0, sigma), pos[1] + rng.gauss(0.0, sigma), pos[2]),
                                      orn)
    mass = p.getDynamicsInfo(body, -1)[0]
    p.changeDynamics(body, -1, mass=mass * rng.uniform(0.5, 2.0), lateralFriction=rng.uniform(0.5, 1.0))


def _with_error(engine, node: str, sigma: float, rng: random.Random, *, link: bool = False):
    """Ground the waypoints on the seen poses, then put the thing where it really is."""
    real = engine.waypoints

    def waypoints(schema, args):
        wps = real(schema, args)
        _perturb(engine.world, node, sigma, rng, link=link)
        engine.world.step(10)
        return wps

    engine.waypoints = waypoints


def pick_place(k: int, sigma: float) -> dict:
    from gsr_sym.sim.engine import Engine
    from gsr_sym.sim.extract import extract
    from gsr_sym.sim.world import build

    rng = random.Random(f"sim-skills/pick-place/{k}")
    graph, asset, kind, dest = skills_bench._pick_place_scene(rng)
    noise = random.Random(f"sim-robust/{k}/{sigma}")
    with build(graph, seed=k) as world:
        skills_bench._randomise_pose(world, "target_1", rng)
        eng = Engine(world, seed=k)
        _with_error(eng, "target_1", sigma, noise)
        a = eng.execute("pick", ("target_1", "table"))
        eng.waypoints = Engine.waypoints.__get__(eng)
        b = eng.execute("place-inside" if kind == "inside" else "place-on", ("target_1", dest)) if a.success else None
        g = extract(world)
        rel = "inside" if kind == "inside" else "ontop"
        ok = bool(a.success and b and b.success and str(g.support_of("target_1")) == f"target_1 {rel} {dest}")
        return {"skill": "pick-and-place", "trial": k, "sigma": sigma, "ok": ok,
                "cause": a.cause if not a.success else (b.cause if b and not b.success else None)}


def drawer(k: int, sigma: float) -> dict:
    from gsr_sym.scene_graph import from_dict
    from gsr_sym.sim.engine import Engine
    from gsr_sym.sim.extract import extract
    from gsr_sym.sim.world import build

    rng = random.Random(f"sim-skills/drawer/{k}")
    nodes = [{"id": "floor", "category": "floor"}, {"id": "table", "category": "table"},
             skills_bench._node("cabinet_1", "cabinet_three_drawer")]
    parts = [f"cabinet_1_drawer_{t}" for t in ("top", "middle", "bottom")]
    nodes[2]["parts"] = parts
    nodes += [{"id": p, "category": "drawer", "states": ["closed"]} for p in parts]
    graph = from_dict({"nodes": nodes, "edges": [["table", "ontop", "floor"], ["cabinet_1", "ontop", "floor"]]})
    target = rng.choice(parts)
    noise = random.Random(f"sim-robust/drawer/{k}/{sigma}")
    with build(graph, seed=k) as world:
        eng = Engine(world, seed=k)
        _with_error(eng, target, sigma, noise, link=True)
        a = eng.execute("open", (target, target))
        ok = bool(a.success and "open" in extract(world).node(target).states)
        return {"skill": "drawer open", "trial": k, "sigma": sigma, "ok": ok, "cause": a.cause}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--sigmas", default="0,0.01,0.02")
    ap.add_argument("--out", default="results/sim-robust")
    args = ap.parse_args()
    sigmas = [float(s) for s in args.sigmas.split(",")]
    t0 = time.perf_counter()
    rows = [f(k, s) for s in sigmas for f in (pick_place, drawer) for k in range(args.trials)]
    lines = ["# Skill robustness (pose error σ, mass × U(0.5, 2), friction U(0.5, 1))", "",
             f"{args.trials} trials per skill and σ, {time.perf_counter() - t0:.0f} s", "",
             "| skill | σ | success | failure causes |", "|---|---:|---:|---|"]
    for skill in ("pick-and-place", "drawer open"):
        for s in sigmas:
            rs = [r for r in rows if r["skill"] == skill and r["sigma"] == s]
            causes: dict[str, int] = {}
            for r in rs:
                if not r["ok"]:
                    c = str(r["cause"] or "relation not observed")
                    causes[c] = causes.get(c, 0) + 1
            rate = sum(r["ok"] for r in rs) / len(rs) if rs else 0.0
            lines.append(f"| {skill} | {s * 100:g} cm | {rate:.1%} | "
                         + (", ".join(f"{c} {n}" for c, n in sorted(causes.items())) or "–") + " |")
    text = "\n".join(lines) + "\n"
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "robust.md").write_text(text, encoding="utf-8")
    (out / "robust.json").write_text(json.dumps(rows, indent=1) + "\n", encoding="utf-8")
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
