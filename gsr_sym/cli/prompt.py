"""``gsr-sym prompt TASK``: the prompt a language-model policy sees at the start of a GSR-Bench task.

Exit codes: 0 printed, 2 an unknown task or template (one ``error:`` line).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence

from gsr_sym.errors import GsrError


def _parser() -> argparse.ArgumentParser:
    from gsr_sym.cli import Parser

    p = Parser(prog="gsr-sym prompt", description="print the policy prompt of a GSR-Bench task")
    p.add_argument("task", help="a frozen task id, e.g. sod-easy-00")
    p.add_argument("--template", default="gsr", help="gsr (the paper's prompt), engine (the data engine's), compact, grounded (the CPU recipe's) "
                   "or a .toml")
    p.add_argument("--history", action="append", default=[], metavar="ACTION",
                   help="execute ACTION first and show it in the history (repeatable)")
    p.add_argument("--candidates", action="store_true",
                   help="also list the actions rank decoding scores (in the template's reply form, one line each)")
    p.add_argument("--json", action="store_true", help="print the chat messages as JSON")
    return p


def main(argv: Sequence[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        from gsr_sym import bench
        from gsr_sym.policy.actionspace import action_space
        from gsr_sym.prompt import load_template

        template = load_template(args.template)
        if args.task not in bench.task_ids():
            from gsr_sym._suggest import did_you_mean

            raise GsrError(f"unknown task '{args.task}'{did_you_mean(args.task, bench.task_ids())}; "
                           "the 180 frozen tasks are <suite>-<level>-00 … -19", where="prompt")
        env = bench.make(args.task)
        obs, info = env.reset(seed=0)
        from gsr_sym.policy.actionspace import grounded_goal

        goal = grounded_goal(env.task, info)
        for a in args.history:
            obs, _, _, _, info = env.step(a)
        messages = template.messages(scene=template.scene_text(obs, info), instruction=obs["instruction"], history=args.history,
                                     objects=obs["objects"])
        if args.json:
            print(json.dumps(messages, indent=1))
        else:
            for m in messages:
                print(f"[{m['role']}]\n{m['content']}\n")
        if args.candidates:
            cands = action_space(env.task, info, goal).executable()
            if template.answer != "{action}":  # each in the reply form rank decoding scores
                from gsr_sym.prompt import object_lines

                lines = object_lines(template.lines(info["graph"]))
                cands = [template.answer_text(c, lines).replace("\n", " | ") for c in cands]
            print("[candidates]\n" + "\n".join(cands))
    except GsrError as exc:
        from gsr_sym.cli import _safe

        print(f"error: {_safe(str(exc))}", file=sys.stderr)
        return exc.exit_code
    return 0


if __name__ == "__main__":
    sys.exit(main())
