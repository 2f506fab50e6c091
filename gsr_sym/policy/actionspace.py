"""The actions of one decision: every command over the scene's ids, the ones the verifier can
execute from the observed scene, and the action grammar (EBNF) for constrained decoding.

The observed scene graph (``info["graph"]``, repaired when noise made it inconsistent) is
compiled with the task's goal; the verifier then says which commands apply.  Rank decoding
scores those (END when the verifier accepts it, i.e. the goal holds, as in SayCan's affordances); feedback decoding asks the verifier about a proposed action before the
policy commits to it.
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from gsr_sym.errors import GsrError


@dataclass(frozen=True, slots=True)
class Check:
    """The verifier's verdict on a proposed action from the observed scene."""

    valid: bool
    message: str


@dataclass(eq=False)
class ActionSpace:
    """The command space of one observation, with its verifier."""

    ids: tuple[str, ...]
    commands: tuple[str, ...]
    _verifier: Any
    _state: Any

    def executable(self) -> list[str]:
        """The commands the verifier executes without error from this state, END among them only
        when the verifier accepts it (the goal holds: it rejects a premature END); END alone when
        nothing else applies."""
        if self._verifier is None:
            return [*self.commands, "END"]
        return self._verifier.executable(self._state, self.commands, end=True)

    def check(self, reply: str) -> Check:
        if self._verifier is None:
            return Check(True, "")
        r = self._verifier.step(self._state, reply).report
        ok = r.valid and r.error is None
        return Check(ok, "" if ok else r.message)


def grounded_goal(task: Any, info: dict[str, Any]) -> str:
    """The task's goal grounded once on the first observation (``initially`` and the roles keep
    their meaning at later steps), as PDDL over the ids; the task's own goal if it does not compile."""
    from gsr_sym.env.noise import observed_graph
    from gsr_sym.compile import compile_graph
    from gsr_sym.pddl.formula import to_pddl
    from gsr_sym.resources import resolve_domain

    try:
        domain = getattr(task, "domain", "gsr")  # GSR-Bench tasks have none: gsr
        graph = observed_graph(info, resolve_domain(domain).taxonomy)
        p0 = compile_graph(graph, domain, goal=task.goal, name=task.id)
    except GsrError:
        return task.goal
    return to_pddl(p0.goal) if p0.goal is not None else "(and)"


def action_space(task: Any, info: dict[str, Any], goal: str | None = None) -> ActionSpace:
    """The action space of the observation in ``info`` for GSR-Bench task ``task``; ``goal``: the
    goal grounded on the first observation (:func:`grounded_goal`), else the task's own."""
    from gsr_sym.env.noise import observed_graph
    from gsr_sym.compile import compile_graph
    from gsr_sym.resources import resolve_domain
    from gsr_sym.verify import Verifier

    domain = getattr(task, "domain", "gsr")
    graph = observed_graph(info, resolve_domain(domain).taxonomy)
    ids = tuple(n.id for n in graph.nodes)
    try:
        problem = compile_graph(graph, domain, goal=goal or task.goal, name=task.id)
    except GsrError:
        return ActionSpace(ids, tuple(f"pick {i}" for i in ids), None, None)
    verifier = Verifier(problem)
    return ActionSpace(ids, tuple(verifier.commands()), verifier, problem.init)


def grammar(ids: Sequence[str], answer: str = "{action}", answer_end: str = "Action: END") -> str:
    """The action grammar over ``ids`` in EBNF (GBNF, as xgrammar reads it): one command, or END.

    For a template whose reply quotes a scene line before the action (``answer`` with ``{line}``,
    e.g. the grounded ``{line}\nAction: {action}``), the quote is any one line of text (at most 80
    characters, no newline) and the command after it comes from the grammar: the grammar
    constrains the syntax and the scene's ids only, never what the quote says (80 characters is twice
    the longest line of the 180 GSR-Bench scenes).  A model that writes past ``max_new_tokens`` gives an
    unfinished reply, which the verifier refuses as unreadable."""
    alts = " | ".join(json.dumps(i) for i in sorted(set(ids)))
    body = ("verb ::= \"pick\" | \"place on\" | \"place inside\" | \"open\" | \"close\" | \"turn on\" | \"turn off\"\n"
            f"obj ::= {alts}\n")
    if answer == "{action}":
        return "root ::= verb \" \" obj | \"END\"\n" + body
    if "{line}" not in answer or "{action}" not in answer or answer.index("{line}") > answer.index("{action}"):
        raise ValueError("a reply form for the grammar has {line} before {action}")
    pre, rest = answer.split("{line}", 1)
    mid, post = rest.split("{action}", 1)
    lit = [json.dumps(x) for x in (pre, mid, post)]
    return (f"root ::= {lit[0]} line {lit[1]} verb \" \" obj {lit[2]} | {json.dumps(answer_end)}\n"
            "line ::= [^\\n]{1,80}\n" + body)
