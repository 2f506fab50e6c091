"""Reach: can the mobile Panda get a valid IK at every grasp and handle of a scene?

For each movable thing the pick skill's base pose, pre-grasp and grasp (any of its symmetric
yaws); for each lid, drawer, door and knob the articulate skill's pre-handle and handle.  Used
by ``benchmarks/bench_sim_reach.py`` over the 180 frozen scenes.
"""

from __future__ import annotations

from dataclasses import dataclass

from gsr_sym.sim import motion, skills
from gsr_sym.sim.engine import _rest_for
from gsr_sym.sim.world import World


@dataclass(frozen=True, slots=True)
class ReachReport:
    targets: int
    reached: int
    missed: tuple[str, ...]


def _reach(world: World, wps: list[skills.Waypoint]) -> bool:
    base = next(w for w in wps if w.kind == "base")
    world.set_base(*base.base)  # type: ignore[misc]
    poses = [w for w in wps if w.kind in ("free", "cartesian") and w.pose is not None]
    if not poses:
        return False
    first = poses[0]
    yaws = first.yaws or (None,)
    for yaw in yaws:
        orn = skills.down(world.p, yaw) if yaw is not None else first.pose[1]  # type: ignore[index]
        q = None
        ok = True
        for w in poses[:2]:
            o = w.pose[1] if w.pose[1] is not None else orn  # type: ignore[index]
            if w is first:
                o = orn
            r = motion.solve_ik(world, w.pose[0], o, rest=q or _rest_for(world, o),  # type: ignore[index]
                                pos_tol=2e-3, rot_tol=0.02)
            if r.q is None:
                ok = False
                break
            q = r.q
        if ok:
            return True
    return False


def check_reach(world: World) -> ReachReport:
    """Reachability of every grasp and handle of ``world``'s scene (the world is left unchanged)."""
    saved_base, saved_arm = world.base_pose, world.arm()
    missed = []
    targets = 0
    g = world.graph
    for n in g.nodes:
        kind = world.kinds.get(n.id)
        if kind in ("item", "box", "container") and n.id in world.bodies:
            targets += 1
            sup = g.support_of(n.id)
            if not _reach(world, skills.pick(world, n.id, sup.target if sup else None)):
                missed.append(f"pick {n.id}")
        for knob, table in ((False, world.joints), (True, world.knobs)):
            if n.id in table:
                targets += 1
                art = table[n.id]
                if not _reach(world, skills.articulate(world, n.id, knob=knob, target=art.open_value)):
                    missed.append(f"{'switch' if knob else 'handle'} {n.id}")
    world.set_base(*saved_base)
    world.set_arm(saved_arm)
    return ReachReport(targets, targets - len(missed), tuple(missed))
