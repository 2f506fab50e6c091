"""Skill reliability and speed in pybullet (real OMPL, real IK), seeded.

Bars (issue 21, physics that can fail: the arm pulls passive joints, grasps hold by two-finger
contact, the arm is position-controlled, the base follows a checked 2D path):
  - >= 90 % on >= 40 trials of pick-and-place and of drawers and lids opened by the arm, with the
    failure causes tabled.
Earlier bars (issue 9):
  - 100 pick-and-place trials (varied object, pose, yaw, target: inside a box, on the table, on a
    cube): >= 95 % succeed (both actions without fault and the extracted graph shows the relation);
  - drawers open and close in >= 95 % of 40 trials, box lids in >= 95 % of 40 trials;
  - median wall time per pick-and-place <= 1 s on this machine; the cost of one collision check
    and of one IK solve (null-space call + refinement + FK check) are reported.

Run: .venv/bin/python benchmarks/bench_sim_skills.py [--shapes 2] [--pick-place 100] [--articulated 40] [--out results/sim-skills]
(each trial is appended to <out>/trials.jsonl as it ends; skills.md and skills.json at the end)
"""

from __future__ import annotations

import argparse
import json
import math
import random
import statistics
import sys
import time
from pathlib import Path

ITEMS = ("cube_red", "cube_yellow", "cube_blue", "cube_green", "cube_white", "mug_red", "mug_blue", "milk",
         "ketchup", "mustard", "popcorn", "mayo", "yogurt", "butter", "cream_cheese", "tomato_sauce", "cookies",
         "tuna", "corn", "book", "vase")


def _node(nid: str, asset: str, states=()) -> dict:
    from gsr_sym.tasks.assets import catalogue

    a = catalogue()[asset]
    attrs = {"asset": asset} | ({"color": a.color} if a.color else {})
    return {"id": nid, "category": a.category, "attributes": attrs, "states": list(states)}


def _pick_place_scene(rng: random.Random):
    from gsr_sym.scene_graph import from_dict

    nodes = [{"id": "table", "category": "table"}]
    edges = []
    boxes = []
    for c in rng.sample(("red", "yellow", "blue"), rng.randint(1, 2)):
        boxes.append(f"{c}_box")
        nodes.append(_node(f"{c}_box", f"box_{c}", ("open",)))
        edges.append([f"{c}_box", "ontop", "table"])
    target_asset = rng.choice(ITEMS)
    nodes.append(_node("target_1", target_asset))
    edges.append(["target_1", "ontop", "table"])
    cubes = []
    for k in range(rng.randint(1, 3)):
        cid = f"cube_{k + 1}"
        cubes.append(cid)
        nodes.append(_node(cid, f"cube_{rng.choice(('red', 'green', 'white'))}"))
        edges.append([cid, "ontop", "table"])
    kind = rng.choices(("inside", "table", "stack"), (0.6, 0.2, 0.2))[0]
    dest = rng.choice(boxes) if kind == "inside" else "table" if kind == "table" else rng.choice(cubes)
    return from_dict({"nodes": nodes, "edges": edges}), target_asset, kind, dest


def _randomise_pose(world, node: str, rng: random.Random) -> None:
    from gsr_sym.sim.skills import free_spot

    lo, hi = world.aabb("table")
    near = (rng.uniform(lo[0] + 0.1, hi[0] - 0.1), rng.uniform(lo[1] + 0.1, hi[1] - 0.1))
    x, y = free_spot(world, "table", node, near)
    body = world.bodies[node]
    z = hi[2] + world.sizes[node][2] / 2 + 0.002
    world.p.resetBasePositionAndOrientation(body, (x, y, z),
                                            world.p.getQuaternionFromEuler((0, 0, rng.uniform(-math.pi, math.pi))))
    world.settle(60)


def pick_place_trial(k: int) -> dict:
    from gsr_sym.sim.engine import Engine
    from gsr_sym.sim.extract import extract
    from gsr_sym.sim.world import build

    rng = random.Random(f"sim-skills/pick-place/{k}")
    graph, asset, kind, dest = _pick_place_scene(rng)
    with build(graph, seed=k) as world:
        _randomise_pose(world, "target_1", rng)
        eng = Engine(world, seed=k)
        t0 = time.perf_counter()
        a = eng.execute("pick", ("target_1", "table"))
        b = eng.execute("place-inside" if kind == "inside" else "place-on", ("target_1", dest)) if a.success else None
        wall = time.perf_counter() - t0
        g = extract(world)
        rel = "inside" if kind == "inside" else "ontop"
        ok = bool(a.success and b and b.success and str(g.support_of("target_1")) == f"target_1 {rel} {dest}")
        return {"trial": k, "asset": asset, "kind": kind, "dest": dest, "ok": ok, "seconds": wall,
                "cause": a.cause if not a.success else (b.cause if b and not b.success else None),
                "support": str(g.support_of("target_1")), "stats": dict(eng.stats)}


def shape_assets() -> list[str]:
    """One asset of every graspable catalogue category (boxes apart: they are articulated), in file order."""
    from gsr_sym.tasks.assets import catalogue

    seen: dict[str, str] = {}
    for a in catalogue().values():
        if a.graspable and a.category not in seen and a.category != "box":
            seen[a.category] = a.name
    return list(seen.values())


def shape_trial(asset: str, k: int) -> dict:
    """Pick ``asset`` (its shape at the catalogue's size, at a random free pose and yaw on the
    table) and put it inside an open box, on the table or on a cube, in turn by ``k``; things
    wider than 10 cm go on the table."""
    from gsr_sym.scene_graph import from_dict
    from gsr_sym.sim.engine import Engine
    from gsr_sym.sim.extract import extract
    from gsr_sym.sim.world import build

    rng = random.Random(f"sim-skills/shape/{asset}/{k}")
    nodes = [{"id": "table", "category": "table"}, _node("red_box", "box_red", ("open",)), _node("target_1", asset),
             _node("cube_1", "cube_white")]
    edges = [["red_box", "ontop", "table"], ["target_1", "ontop", "table"], ["cube_1", "ontop", "table"]]
    graph = from_dict({"nodes": nodes, "edges": edges})
    with build(graph, seed=k) as world:
        sx, sy, _ = world.sizes["target_1"]
        kinds = ("inside", "table", "stack") if max(sx, sy) <= 0.10 else ("table",)
        kind = kinds[k % len(kinds)]
        dest = {"inside": "red_box", "table": "table", "stack": "cube_1"}[kind]
        _randomise_pose(world, "target_1", rng)
        eng = Engine(world, seed=k)
        t0 = time.perf_counter()
        a = eng.execute("pick", ("target_1", "table"))
        b = eng.execute("place-inside" if kind == "inside" else "place-on", ("target_1", dest)) if a.success else None
        wall = time.perf_counter() - t0
        g = extract(world)
        rel = "inside" if kind == "inside" else "ontop"
        ok = bool(a.success and b and b.success and str(g.support_of("target_1")) == f"target_1 {rel} {dest}")
        return {"trial": k, "asset": asset, "shape": world.shapes["target_1"].name, "kind": kind, "dest": dest,
                "ok": ok, "seconds": wall,
                "cause": a.cause if not a.success else (b.cause if b and not b.success else None),
                "support": str(g.support_of("target_1"))}


def articulated_trial(kind: str, k: int) -> dict:
    from gsr_sym.scene_graph import from_dict
    from gsr_sym.sim.engine import Engine
    from gsr_sym.sim.extract import extract
    from gsr_sym.sim.world import build

    rng = random.Random(f"sim-skills/{kind}/{k}")
    if kind == "drawer":
        nodes = [{"id": "floor", "category": "floor"}, {"id": "table", "category": "table"},
                 _node("cabinet_1", "cabinet_three_drawer")]
        parts = [f"cabinet_1_drawer_{t}" for t in ("top", "middle", "bottom")]
        nodes[2]["parts"] = parts
        nodes += [{"id": p, "category": "drawer", "states": ["closed"]} for p in parts]
        edges = [["table", "ontop", "floor"], ["cabinet_1", "ontop", "floor"]]
        target = rng.choice(parts)
    elif kind in ("door", "switch"):
        asset = rng.choice(("microwave", "oven")) if kind == "door" else rng.choice(("microwave", "toaster",
                                                                                       "coffee_machine", "desk_lamp"))
        nodes = [{"id": "table", "category": "table"}, _node("appliance_1", asset, ())]
        from gsr_sym.resources import resolve_domain

        cat = resolve_domain("gsr").taxonomy.get(nodes[1]["category"])
        nodes[1]["states"] = (["closed"] if cat.openable else []) + ["off"]
        edges = [["appliance_1", "ontop", "table"]]
        for j in range(rng.randint(0, 3)):
            nodes.append(_node(f"cube_{j + 1}", "cube_white"))
            edges.append([f"cube_{j + 1}", "ontop", "table"])
        target = "appliance_1"
    else:
        c = rng.choice(("red", "yellow", "blue"))
        nodes = [{"id": "table", "category": "table"}, _node(f"{c}_box", f"box_{c}", ("closed",))]
        edges = [[f"{c}_box", "ontop", "table"]]
        for j in range(rng.randint(0, 3)):
            nodes.append(_node(f"cube_{j + 1}", "cube_white"))
            edges.append([f"cube_{j + 1}", "ontop", "table"])
        target = f"{c}_box"
    graph = from_dict({"nodes": nodes, "edges": edges})
    with build(graph, seed=k) as world:
        if kind == "lid":  # vary the box's place on the table
            body = world.bodies[target]
            pos, orn = world.p.getBasePositionAndOrientation(body)
            world.p.resetBasePositionAndOrientation(body, (pos[0] + rng.uniform(0.0, 0.3), pos[1] + rng.uniform(0.0, 0.05),
                                                           pos[2]), orn)
            world.settle(60)
        eng = Engine(world, seed=k)
        t0 = time.perf_counter()
        on, off, word_on, word_off = ("turn-on", "turn-off", "on", "off") if kind == "switch" else \
            ("open", "close", "open", "closed")
        a = eng.execute(on, (target, target))
        opened = word_on in extract(world).node(target).states
        b = eng.execute(off, (target,))
        closed = word_off in extract(world).node(target).states
        return {"trial": k, "target": target, "ok": bool(a.success and opened and b.success and closed),
                "open": bool(a.success and opened), "close": bool(b.success and closed),
                "cause": a.cause or b.cause, "seconds": time.perf_counter() - t0}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pick-place", type=int, default=100)
    ap.add_argument("--articulated", type=int, default=40)
    ap.add_argument("--appliances", type=int, default=20, help="trials of appliance doors and of switches")
    ap.add_argument("--shapes", type=int, default=0, help="trials per graspable catalogue category (its shape)")
    ap.add_argument("--out", default="results/sim-skills")
    args = ap.parse_args()

    t0 = time.perf_counter()
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    log = open(out / "trials.jsonl", "w", encoding="utf-8")  # each trial as it ends (a long run can be read early)

    def logged(group: str, r: dict) -> dict:
        log.write(json.dumps({"group": group} | {k: v for k, v in r.items() if k != "stats"}) + "\n")
        log.flush()
        return r

    shaped = [logged("shape", shape_trial(a, k)) for k in range(args.shapes) for a in shape_assets()]
    drawers = [logged("drawer", articulated_trial("drawer", k)) for k in range(args.articulated)]
    lids = [logged("lid", articulated_trial("lid", k)) for k in range(args.articulated)]
    pp = [logged("pick_place", pick_place_trial(k)) for k in range(args.pick_place)]
    doors = [logged("door", articulated_trial("door", k)) for k in range(args.appliances)]
    switches = [logged("switch", articulated_trial("switch", k)) for k in range(args.appliances)]
    log.close()
    wall = time.perf_counter() - t0
    rate = lambda rs: sum(r["ok"] for r in rs) / len(rs) if rs else 0.0  # noqa: E731
    med = statistics.median(r["seconds"] for r in pp) if pp else float("nan")
    ik_s = sum(r["stats"]["ik_seconds"] for r in pp)
    ik_n = sum(r["stats"]["ik_solves"] for r in pp)
    ck_s = sum(r["stats"]["check_seconds"] for r in pp)
    ck_n = sum(r["stats"]["checks"] for r in pp)
    by_kind: dict[str, list[dict]] = {}
    for r in pp:
        by_kind.setdefault(r["kind"], []).append(r)
    lines = ["# Skill reliability", "", f"seeded trials, {wall:.0f} s in all", "",
             "| trials | n | success |", "|---|---:|---:|",
             f"| pick-and-place | {len(pp)} | {rate(pp):.1%} |"]
    for k, rs in sorted(by_kind.items()):
        lines.append(f"| … place {k} | {len(rs)} | {rate(rs):.1%} |")
    lines += [f"| drawer open + close | {len(drawers)} | {rate(drawers):.1%} |",
              f"| box lid open + close | {len(lids)} | {rate(lids):.1%} |",
              f"| appliance door open + close | {len(doors)} | {rate(doors):.1%} |",
              f"| appliance switch on + off | {len(switches)} | {rate(switches):.1%} |", "",
              "| speed | value |", "|---|---:|",
              f"| median pick-and-place wall time | {med:.3f} s |",
              f"| collision check | {ck_s / max(ck_n, 1) * 1e6:.0f} µs ({ck_n} checks) |",
              f"| IK solve (null-space + refinement + FK check) | {ik_s / max(ik_n, 1) * 1e3:.2f} ms ({ik_n} solves) |",
              ""]
    if shaped:
        lines += ["| catalogue asset (shape) | trials | success | failure causes |", "|---|---:|---:|---|"]
        by_asset: dict[str, list[dict]] = {}
        for r in shaped:
            by_asset.setdefault(r["asset"], []).append(r)
        for a, rs in by_asset.items():
            cs: dict[str, int] = {}
            for r in rs:
                if not r["ok"]:
                    c = str(r["cause"] or "relation not observed")
                    cs[c] = cs.get(c, 0) + 1
            why = ", ".join(f"{c} {n}" for c, n in sorted(cs.items())) or "–"
            lines.append(f"| {a} ({rs[0]['shape']}) | {len(rs)} | {rate(rs):.0%} | {why} |")
        lines += [f"| all shapes | {len(shaped)} | {rate(shaped):.1%} | |", ""]
    fails = [r for r in pp + drawers + lids + doors + switches + shaped if not r["ok"]]
    groups = (("pick-and-place", pp), ("drawer", drawers), ("lid", lids), ("door", doors), ("switch", switches))
    causes: dict[tuple[str, str], int] = {}
    for name, rs in groups:
        for r in rs:
            if not r["ok"]:
                key = (name, str(r["cause"] or "relation not observed"))
                causes[key] = causes.get(key, 0) + 1
    if causes:
        lines += ["| skill | failure cause | trials |", "|---|---|---:|"]
        lines += [f"| {s} | {c} | {n} |" for (s, c), n in sorted(causes.items())] + [""]
    if fails:
        lines += ["Failures:", ""] + [f"- {json.dumps({k: v for k, v in r.items() if k != 'stats'})}" for r in fails]
    text = "\n".join(lines) + "\n"
    (out / "skills.md").write_text(text, encoding="utf-8")
    (out / "skills.json").write_text(json.dumps({"pick_place": pp, "drawers": drawers, "lids": lids, "doors": doors,
                                                 "switches": switches, "shapes": shaped}, indent=1) + "\n",
                                     encoding="utf-8")
    print(text)
    bars = [(rate(pp) >= 0.90, f"pick-and-place {rate(pp):.1%} >= 90 %"),
            (rate(drawers) >= 0.90, f"drawers {rate(drawers):.1%} >= 90 %"),
            (rate(lids) >= 0.90, f"lids {rate(lids):.1%} >= 90 %"),
            (med <= 2.0, f"median pick-and-place {med:.3f} s <= 2 s")]
    for ok, msg in bars:
        print(f"{'PASS' if ok else 'FAIL'} {msg}")
    return 0 if all(ok for ok, _ in bars) else 1


if __name__ == "__main__":
    sys.exit(main())
