"""Decision-level evaluation of a policy that writes its own action: at every state of the planner's
plan for each task of a set, the policy's reply, scored by the verifier and the planner.

An episode's TP says how far a policy got; this says *which decision* it gets wrong, on the same
states for every model (the states of Fast Downward's plan, so no error compounds):

==========  ==============================================================================
column      the share of decisions where
==========  ==============================================================================
valid       the verifier accepts the reply's action from the state (END only when the goal holds)
useful      the action shortens Fast Downward's plan to the goal (:func:`~gsr_sym.rewards.distance_reward` = 1),
            or is END when the goal holds
quote       the quoted scene line is the named object's (grounded replies; :func:`~gsr_sym.rewards.quote_reward`)
==========  ==============================================================================

``python -m gsr_sym.train.decisions "hf:DIR?mode=free" --set dev [--per-cell N]`` prints a table per
cell and the most common wrong replies.  Only a policy that generates (free, grammar) is meant here:
rank and feedback consult the verifier.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter, defaultdict
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True, slots=True)
class Decision:
    task: str
    cell: str
    step: int
    reply: str
    valid: bool
    useful: bool
    quote: bool
    best: str  # the planner's action here


def decisions(spec: str, task_ids: Sequence[str], *, progress: bool = False) -> list[Decision]:
    """The policy's reply at each state of the planner's plan of each task (greedy where the spec says)."""
    from gsr_sym.data.trajectories import ids_goal
    from gsr_sym.env import make
    from gsr_sym.planning import solve_with_driver
    from gsr_sym.policy.registry import make_policy
    from gsr_sym.policy.actionspace import action_space, grounded_goal
    from gsr_sym.rewards import distance_reward, quote_reward
    from gsr_sym.tasks import load_task

    pol = make_policy(spec)
    out: list[Decision] = []
    for n, tid in enumerate(task_ids):
        task = load_task(tid)
        plan = solve_with_driver(task.problem(), timeout=60.0)
        if not plan.solved:
            continue
        env = make(tid)
        obs, info = env.reset(seed=0)
        pol.reset(env.task, obs, info)
        goal = ids_goal(task.problem())
        grounded = grounded_goal(env.task, info)
        for i, best in enumerate([*plan.commands, "END"]):
            scene = json.dumps(info["graph"])
            reply = pol.act(obs, info)
            kw = {"scene": [scene], "goal": [goal]}
            valid = action_space(env.task, info, grounded).check(reply).valid
            useful = valid and (best == "END" or distance_reward(None, [reply], **kw)[0] == 1.0)
            quote = quote_reward(None, [reply], scene=[scene])[0] == 1.0
            out.append(Decision(tid, task.cell, i, reply, valid, useful, quote, best))
            if best == "END":
                break
            obs, _, terminated, truncated, info = env.step(best)
            if hasattr(pol, "_history"):
                pol._history[-1:] = [best]  # the history is the plan's, as the states are
        if progress:
            print(f"\r{n + 1}/{len(task_ids)} {tid}", end="", file=sys.stderr, flush=True)
    if progress:
        print(file=sys.stderr)
    return out


def table(ds: Sequence[Decision]) -> str:
    by: dict[str, list[Decision]] = defaultdict(list)
    for d in ds:
        by[d.cell].append(d)
    lines = ["| cell | decisions | valid | useful | quote |", "|---|---:|---:|---:|---:|"]
    for cell, xs in by.items():
        n = len(xs)
        lines.append(f"| {cell} | {n} | {sum(d.valid for d in xs) / n:.2f} | {sum(d.useful for d in xs) / n:.2f} "
                     f"| {sum(d.quote for d in xs) / n:.2f} |")
    return "\n".join(lines) + "\n"


def main(argv: Sequence[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m gsr_sym.train.decisions", description=__doc__.splitlines()[0])
    p.add_argument("policy", help='a policy spec, e.g. "hf:results/experiment/sft/final?mode=free"')
    p.add_argument("--set", default="dev", help="frozen, dev or test2 (gsr_sym/train/splits.py)")
    p.add_argument("--per-cell", type=int, default=5, help="tasks per cell (default 5)")
    p.add_argument("--out", default=None, help="write every decision as JSON lines here")
    args = p.parse_args(argv)
    from gsr_sym.tasks import CELLS
    from gsr_sym.train.splits import split_ids

    ids = split_ids(args.set)
    ids = [t for c in CELLS for t in [i for i in ids if i.rsplit("-", 1)[0] == c][:args.per_cell]]
    ds = decisions(args.policy, ids, progress=True)
    print(table(ds), end="")
    wrong = Counter((d.cell, d.best.split(" ")[0], "invalid" if not d.valid else "useless")
                    for d in ds if not d.useful)
    print("\nwrong decisions by (cell, the planner's verb, kind):")
    for k, v in wrong.most_common(15):
        print(f"  {v:4d}  {k}")
    if args.out:
        from dataclasses import asdict

        from gsr_sym._io import write_atomic

        write_atomic(args.out, "".join(json.dumps(asdict(d)) + "\n" for d in ds))
    return 0


if __name__ == "__main__":
    sys.exit(main())
