"""The GSR paper's RFT rewards (R_S, R_G, R_T, R_total) and a dense progress reward, as TRL reward functions.

Each function has TRL's reward-function signature, ``f(prompts, completions, **kwargs) -> list``,
so it plugs into ``trl.GRPOTrainer(reward_funcs=[...])`` unchanged.  The task arrives in dataset
columns, passed as keyword lists aligned with ``completions``:

==========  ==================================================================
``scene``   the *current* scene graph SG_t: its JSON text, or the dict
``goal``    the PDDL goal formula over the scene's node ids
``domain``  optional; a domain name or path (``"gsr"`` when absent or None)
==========  ==================================================================

A completion is a string or TRL's conversational form (a list of messages; the
last assistant message is read).  The action is read from the whole reply as the
verifier reads it (:func:`gsr_sym.actions.parse_reply`).  Paper symbols to gsr-sym:

=============================  ===================================================
paper                          here
=============================  ===================================================
a_pred = END                   the reply parses (status ``ok``) to ``END``
N(A_pred) > 1                  status ``multi_action``; N is :attr:`Parsed.count`
obj_pred ∈ V_SG                every id the command names is a node id of ``scene``
Satisfied(S_env, G)            ``goal`` holds in ``scene`` (before the action)
=============================  ===================================================

The functions never raise on a bad completion (it scores like an unreadable
reply); a bad column (scene JSON, goal, domain, a length) raises a
:class:`~gsr_sym.errors.GsrError` naming the column and the row.  Compiled tasks
are cached per (domain, scene, goal), so the G completions of one prompt compile once.
Nothing here imports torch or TRL.
"""

from __future__ import annotations

import functools
import inspect
import json
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from gsr_sym.actions import Command, Parsed, ParseStatus
from gsr_sym.compile import Problem, compile_graph
from gsr_sym.errors import GoalError, GsrError, SceneGraphError
from gsr_sym.pddl.formula import holds, progress
from gsr_sym.resources import DomainBundle, resolve_domain
from gsr_sym.scene_graph import from_dict
from gsr_sym.verify import Verifier

DEFAULT_DOMAIN = "gsr"
_CACHE_SIZE = 1024


# -- the tasks of a batch (compiled once per distinct row) ------------------------------------------

@dataclass(frozen=True, eq=False)
class _Task:
    """One compiled row: the verifier on SG_t and what the rewards read from it."""

    verifier: Verifier
    satisfied: bool           # the goal holds in SG_t (False without a goal)
    progress: float           # Task Progress of SG_t (0.0 without a goal)
    ids: frozenset[str]       # node ids of SG_t (V_SG)
    names: frozenset[str]     # their PDDL names (a ground PDDL action may use them)


@functools.lru_cache(maxsize=16)
def _bundle(domain: str) -> DomainBundle:
    return resolve_domain(domain)


@functools.lru_cache(maxsize=_CACHE_SIZE)
def _scene(domain: str, scene_text: str) -> Problem:
    """The compiled scene, without a goal."""
    from gsr_sym._io import loads_json

    data = loads_json(scene_text, where="", error=SceneGraphError)
    return compile_graph(from_dict(data, source="scene graph"), _bundle(domain))


@functools.lru_cache(maxsize=_CACHE_SIZE)
def _task(domain: str, scene_text: str, goal: str | None) -> _Task:
    problem = _scene(domain, scene_text).with_goal(goal)
    g, state = problem.goal, problem.init
    return _Task(Verifier(problem), g is not None and holds(g, state), 0.0 if g is None else progress(g, state),
                 frozenset(problem.ids), frozenset(problem.names))


def _at(exc: GsrError, column: str, row: int) -> GsrError:
    """The same error, naming the dataset column and row it came from."""
    return type(exc)(str(exc), where=f"column '{column}', row {row}")


def _column(name: str, value: Any, n: int, *, required: bool) -> Sequence[Any]:
    if value is None:
        if required:
            raise GsrError(f"missing dataset column '{name}' (pass it as {name}=[...], one entry per completion)")
        return [None] * n
    if isinstance(value, (str, bytes, Mapping)) or not isinstance(value, Sequence):
        raise GsrError(f"a dataset column is a list with one entry per completion, got {type(value).__name__}",
                       where=f"column '{name}'")
    if len(value) != n:
        raise GsrError(f"{len(value)} entries for {n} completions", where=f"column '{name}'")
    return value


def _tasks(n: int, scene: Any, goal: Any, domain: Any, *, need_goal: bool) -> list[_Task]:
    scenes = _column("scene", scene, n, required=True)
    goals = _column("goal", goal, n, required=need_goal) if need_goal else [None] * n
    domains = _column("domain", domain, n, required=False)
    out: list[_Task] = []
    for i, (s, g, d) in enumerate(zip(scenes, goals, domains)):
        d = DEFAULT_DOMAIN if d is None else d
        if not isinstance(d, str) or not d:
            raise GsrError(f"a domain is a name or a path, got {d!r}", where=f"column 'domain', row {i}")
        try:
            _bundle(d)
        except GsrError as exc:
            raise _at(exc, "domain", i) from None
        if isinstance(s, str):
            text = s
        elif isinstance(s, Mapping):
            try:
                text = json.dumps(s, sort_keys=True)
            except (TypeError, ValueError, RecursionError) as exc:
                raise SceneGraphError(f"the scene graph is not JSON data: {exc}", where=f"column 'scene', row {i}") \
                    from None
        else:
            raise SceneGraphError(f"a scene is scene-graph JSON text or a dict, got {type(s).__name__}",
                                  where=f"column 'scene', row {i}")
        try:
            _scene(d, text)
        except GsrError as exc:
            raise _at(exc, "scene", i) from None
        if need_goal and not (isinstance(g, str) and g.strip()):
            raise GoalError(f"a goal is a PDDL formula, got {g!r}", where=f"column 'goal', row {i}")
        try:
            out.append(_task(d, text, g))
        except GsrError as exc:
            raise _at(exc, "goal", i) from None
    return out


# -- reading a completion ---------------------------------------------------------------------------

def _content(content: Any) -> str:
    if isinstance(content, str):
        return content
    if isinstance(content, Sequence) and not isinstance(content, (bytes, bytearray)):  # [{"type": "text", …}]
        parts = [p if isinstance(p, str) else p.get("text") if isinstance(p, Mapping) else None for p in content]
        return "\n".join(p for p in parts if isinstance(p, str))
    return ""


def completion_text(completion: Any) -> str:
    """The reply text of one completion: a string, or the last assistant message of a
    conversational completion (``[{"role": "assistant", "content": …}]``).  Anything
    else reads as an empty reply."""
    if isinstance(completion, str):
        return completion
    if isinstance(completion, Mapping):
        return _content(completion.get("content"))
    if isinstance(completion, Sequence) and not isinstance(completion, (bytes, bytearray)):
        messages = [m for m in completion if isinstance(m, Mapping)]
        assistant = [m for m in messages if m.get("role", "assistant") == "assistant"]
        if assistant or messages:
            return _content((assistant or messages)[-1].get("content"))
    return ""


def _parsed(task: _Task, completion: Any) -> Parsed:
    return task.verifier.parse(completion_text(completion))


def _is_end(p: Parsed) -> bool:
    return p.ok and isinstance(p.command, Command) and p.command.verb == "end"


def _written(obj: str, text: str) -> bool:
    # a multi_action reply keeps only its first command, not that command's status; an id the
    # reply never wrote as such ("red cube 1" read as red_cube_1) is not credited
    return re.search(rf"(?<![\w\-]){re.escape(obj)}(?![\w\-])", text) is not None


def _grounding(task: _Task, p: Parsed) -> float:
    if _is_end(p):
        return 1.0  # nothing to ground, nothing hallucinated
    if p.status is ParseStatus.OK:
        return 1.0  # the verifier checked every id against the scene
    if p.status is not ParseStatus.MULTI_ACTION or p.command is None:
        return 0.0  # hallucination, or no command to ground
    cmd = p.command
    if isinstance(cmd, Command):
        if cmd.verb == "end":
            return 1.0
        objs, known = [*cmd.args, *([cmd.held] if cmd.held else [])], task.ids
    else:
        objs, known = list(cmd.args), task.ids | task.names
    return 1.0 if all(o in known and _written(o, p.text) for o in objs) else 0.0


def _step(task: _Task, p: Parsed, alpha: float) -> float:
    if _is_end(p) and task.satisfied:
        return 1.0
    if p.status is ParseStatus.MULTI_ACTION and p.count > 1:
        return 0.0 - alpha  # not -alpha: no -0.0 when alpha is 0
    return 0.0


def _termination(task: _Task, p: Parsed, beta: float) -> float:
    if not _is_end(p):
        return 0.0
    return 1.0 if task.satisfied else 0.0 - beta


# -- the reward functions ---------------------------------------------------------------------------

def step_reward(prompts: Sequence[Any] | None, completions: Sequence[Any], *, scene: Sequence[Any] | None = None,
                goal: Sequence[str] | None = None, domain: Sequence[str | None] | None = None, alpha: float = 1.0,
                **kwargs: Any) -> list[float]:
    """The step-wise constraint reward R_S: 1 for END when the goal holds in ``scene``,
    ``-alpha`` for a reply with several actions, else 0.

    N(A_pred), "the number of executable action primitives", is :attr:`Parsed.count`
    of a ``multi_action`` reply: every piece of the action text that starts like a
    command counts, executable or not ("Pick A, then Place B" is 2).

    Args:
        prompts: unused (TRL passes them).
        completions: the replies, strings or conversational message lists.
        scene, goal, domain: dataset columns, one entry per completion.
        alpha: the multi-action penalty (not given by the paper).
        **kwargs: other columns and TRL's extras (``completion_ids``, ``trainer_state``), unused.

    >>> scene = {"nodes": [{"id": "table", "category": "table"}, {"id": "cube_1", "category": "cube"}],
    ...          "edges": [["cube_1", "ontop", "table"]]}
    >>> step_reward(None, ["pick cube_1", "pick cube_1, then place on table", "END"],
    ...             scene=[scene] * 3, goal=["(ontop cube_1 table)"] * 3, alpha=0.5)
    [0.0, -0.5, 1.0]
    """
    tasks = _tasks(len(completions), scene, goal, domain, need_goal=True)
    return [_step(t, _parsed(t, c), alpha) for t, c in zip(tasks, completions)]


def grounding_reward(prompts: Sequence[Any] | None, completions: Sequence[Any], *,
                     scene: Sequence[Any] | None = None, domain: Sequence[str | None] | None = None,
                     **kwargs: Any) -> list[float]:
    """The scene-graph grounding reward R_G: 1.0 when the reply's target object is a node of ``scene``.

    Every id the command names must be a node id, exactly (for ``place X on Y`` both
    X and Y; a ground PDDL action may use PDDL names).  ``END`` names no object and
    scores 1.0: nothing is hallucinated, and under TRL's weighted ``nansum`` a None
    would count as 0 and push the policy away from stopping.  A reply with several
    actions is judged on its first command; a reply with no command (unparseable,
    unknown verb, wrong arity) scores 0.0.  The ``goal`` column is not needed.

    >>> scene = {"nodes": [{"id": "table", "category": "table"}, {"id": "cube_1", "category": "cube"}],
    ...          "edges": [["cube_1", "ontop", "table"]]}
    >>> grounding_reward(None, ["pick cube_1", "pick cube", "END", "hello"], scene=[scene] * 4)
    [1.0, 0.0, 1.0, 0.0]
    """
    tasks = _tasks(len(completions), scene, None, domain, need_goal=False)
    return [_grounding(t, _parsed(t, c)) for t, c in zip(tasks, completions)]


def termination_reward(prompts: Sequence[Any] | None, completions: Sequence[Any], *,
                       scene: Sequence[Any] | None = None, goal: Sequence[str] | None = None,
                       domain: Sequence[str | None] | None = None, beta: float = 1.0,
                       **kwargs: Any) -> list[float]:
    """The termination reward R_T: 1 for END when the goal holds in ``scene``, ``-beta``
    for END when it does not, 0 for any other reply (``beta`` is not given by the paper).

    >>> scene = {"nodes": [{"id": "table", "category": "table"}, {"id": "cube_1", "category": "cube"}],
    ...          "edges": [["cube_1", "ontop", "table"]]}
    >>> termination_reward(None, ["END", "END", "pick cube_1"], scene=[scene] * 3,
    ...                    goal=["(ontop cube_1 table)", "(holding cube_1)", "(holding cube_1)"], beta=2.0)
    [1.0, -2.0, 0.0]
    """
    tasks = _tasks(len(completions), scene, goal, domain, need_goal=True)
    return [_termination(t, _parsed(t, c), beta) for t, c in zip(tasks, completions)]


def total_reward(prompts: Sequence[Any] | None, completions: Sequence[Any], *, scene: Sequence[Any] | None = None,
                 goal: Sequence[str] | None = None, domain: Sequence[str | None] | None = None,
                 l1: float = 1.0, l2: float = 1.0, l3: float = 1.0, alpha: float = 1.0, beta: float = 1.0,
                 **kwargs: Any) -> list[float]:
    """R_total = l1·R_S + l2·R_G + l3·R_T (the paper's λ1, λ2, λ3; it gives no values).

    The same as passing ``[step_reward, grounding_reward, termination_reward]`` with
    ``GRPOConfig(reward_weights=[l1, l2, l3])``, in one call and one parse per completion.

    >>> scene = {"nodes": [{"id": "table", "category": "table"}, {"id": "cube_1", "category": "cube"}],
    ...          "edges": [["cube_1", "ontop", "table"]]}
    >>> total_reward(None, ["pick cube_1", "END"], scene=[scene] * 2, goal=["(holding cube_1)"] * 2, l3=2.0)
    [1.0, -1.0]
    """
    tasks = _tasks(len(completions), scene, goal, domain, need_goal=True)
    out: list[float] = []
    for t, c in zip(tasks, completions):
        p = _parsed(t, c)
        out.append(l1 * _step(t, p, alpha) + l2 * _grounding(t, p) + l3 * _termination(t, p, beta))
    return out


def progress_reward(prompts: Sequence[Any] | None, completions: Sequence[Any], *,
                    scene: Sequence[Any] | None = None, goal: Sequence[str] | None = None,
                    domain: Sequence[str | None] | None = None, penalty: float = 0.0,
                    **kwargs: Any) -> list[float]:
    """A dense reward the paper lacks: the Task Progress gained by the proposed action.

    The verifier checks the action on ``scene``; a valid one scores its progress after
    minus before (negative when it undoes part of the goal; 0 for a correct END or a
    step that changes nothing).  A rejected one (unreadable, hallucinated, several
    actions, unmet preconditions, premature END) scores ``-penalty`` (0 by default).

    >>> scene = {"nodes": [{"id": "table", "category": "table"}, {"id": "cube_1", "category": "cube"}],
    ...          "edges": [["cube_1", "ontop", "table"]]}
    >>> progress_reward(None, ["pick cube_1", "place on table"], scene=[scene] * 2,
    ...                 goal=["(holding cube_1)"] * 2, penalty=0.1)
    [1.0, -0.1]
    """
    tasks = _tasks(len(completions), scene, goal, domain, need_goal=True)
    out: list[float] = []
    for t, c in zip(tasks, completions):
        r = t.verifier.step(t.verifier.initial, _parsed(t, c)).report
        out.append(r.progress - t.progress if r.valid else 0.0 - penalty)
    return out


def quote_reward(prompts: Sequence[Any] | None, completions: Sequence[Any], *,
                 scene: Sequence[Any] | None = None, domain: Sequence[str | None] | None = None,
                 **kwargs: Any) -> list[float]:
    r"""A reward the paper lacks, for replies in the grounded template's form (the scene line of the
    object the action names, then ``Action: <command>``): 1.0 when the quoted line is that
    object's line in ``scene`` as the compact form writes it (or the fused form: the two never write the
    same line), 0.0 otherwise (no quote, a line of
    another object or one the scene does not have, no command).  ``Action: END`` scores 1.0.

    The paper's R_G checks that the action's object is a node; this checks that what the reply says
    about it is the scene graph's.  Without it, GRPO on grounded replies collapsed to one fixed,
    always-valid quote.

    >>> scene = {"nodes": [{"id": "table", "category": "table"}, {"id": "cube_1", "category": "cube"}],
    ...          "edges": [["cube_1", "ontop", "table"]]}
    >>> quote_reward(None, ["on table: cube_1\nAction: pick cube_1", "in box: cube_1\nAction: pick cube_1",
    ...                     "pick cube_1", "Action: END"], scene=[scene] * 4)
    [1.0, 0.0, 0.0, 1.0]
    """
    from gsr_sym.prompt import command_object, compact_lines, object_lines

    tasks = _tasks(len(completions), scene, None, domain, need_goal=False)
    lines_of: dict[int, dict[str, dict[str, str]]] = {}
    out: list[float] = []
    for t, c in zip(tasks, completions):
        text = completion_text(c).strip()
        head, sep, action = text.rpartition("Action:")
        action, head = action.strip(), head.strip()
        if not sep:
            out.append(0.0)
            continue
        if action.upper() == "END":
            out.append(1.0 if not head else 0.0)
            continue
        obj = command_object(action)
        lines = lines_of.get(id(t))
        if lines is None:
            graph = t.verifier.problem.graph.to_dict()
            lines = lines_of[id(t)] = {"compact": object_lines(compact_lines(graph)),
                                       "fused": object_lines(compact_lines(graph, fused=True))}
        out.append(1.0 if obj is not None and head in (lines["compact"].get(obj), lines["fused"].get(obj)) else 0.0)
    return out


#: (PDDL text of a problem from a state) -> Fast Downward's plan length from it (None: no plan exists)
_DISTANCES: dict[str, int | None] = {}
_DISTANCE_CACHE = 1 << 16


def _distance(problem: Problem, state: Any, timeout: float) -> int | None | str:
    """The length of Fast Downward's plan (``lama-first``) from ``state`` to the problem's goal;
    None when none exists, ``"timeout"`` when the planner ran out of time.  Cached by PDDL text."""
    import dataclasses

    p = dataclasses.replace(problem, init=frozenset(state), _indexed=None)
    if p.goal is not None and holds(p.goal, p.init):
        return 0
    key = p.to_pddl()
    if key in _DISTANCES:
        return _DISTANCES[key]
    from gsr_sym.planning import solve_with_driver

    r = solve_with_driver(p, timeout=timeout)
    if r.status not in ("solved", "unsolvable"):
        return "timeout"
    if len(_DISTANCES) >= _DISTANCE_CACHE:
        _DISTANCES.clear()
    d = _DISTANCES[key] = r.length if r.solved else None
    return d


def distance_reward(prompts: Sequence[Any] | None, completions: Sequence[Any], *,
                    scene: Sequence[Any] | None = None, goal: Sequence[str] | None = None,
                    domain: Sequence[str | None] | None = None, penalty: float = 1.0, timeout: float = 20.0,
                    **kwargs: Any) -> list[float]:
    """A reward that tells a useful action from a useless one: the drop in the distance to the goal
    from SG_t to SG_t+1, the distance being the length of Fast Downward's plan (``lama-first``) from
    the state, clipped to [-1, 1].

    Picking a cube the goal needs shortens the plan by one (+1); picking one it does not need makes
    it longer by one, since the cube must be put down again (-1).  R_S, R_G and progress score both
    alike (valid, grounded, no goal literal changed).  A correct END scores 0, a step into a state
    from which the goal cannot be reached, a rejected action (unreadable, hallucinated, unmet
    preconditions, premature END) ``-penalty``; a planner time-out 0.  Plans are cached by state.

    >>> scene = {"nodes": [{"id": "table", "category": "table"}, {"id": "box", "category": "box", "states": ["open"]},
    ...                    {"id": "cube_1", "category": "cube"}, {"id": "cube_2", "category": "cube"}],
    ...          "edges": [["box", "ontop", "table"], ["cube_1", "ontop", "table"], ["cube_2", "ontop", "table"]]}
    >>> distance_reward(None, ["pick cube_1", "pick cube_2", "pick box", "END"], scene=[scene] * 4,
    ...                 goal=["(inside cube_1 box)"] * 4)
    [1.0, -1.0, -1.0, -1.0]
    """
    tasks = _tasks(len(completions), scene, goal, domain, need_goal=True)
    out: list[float] = []
    for t, c in zip(tasks, completions):
        v = t.verifier
        res = v.step(v.initial, _parsed(t, c))
        r = res.report
        if not r.valid or r.error is not None:
            out.append(-penalty)
            continue
        if _is_end(_parsed(t, c)):
            out.append(0.0)
            continue
        before = _distance(v.problem, v.initial, timeout)
        after = _distance(v.problem, res.state, timeout)
        if after is None:
            out.append(-penalty)
        elif before == "timeout" or after == "timeout" or before is None:
            out.append(0.0)
        else:
            out.append(float(max(-1, min(1, before - after))))
    return out


def configure(reward: Callable[..., list], /, *, name: str | None = None, **options: Any) -> Callable[..., list]:
    """``functools.partial(reward, **options)`` with a ``__name__``, so TRL can log it.

    TRL names each reward by ``reward_func.__name__``, which a bare partial lacks.
    The options must be keyword parameters of ``reward`` (a typo raises TypeError
    here rather than vanishing into ``**kwargs``); the name stays the reward's own
    unless ``name`` is given.

    >>> r = configure(step_reward, alpha=0.5)
    >>> r.__name__, r.keywords
    ('step_reward', {'alpha': 0.5})
    """
    params = inspect.signature(reward).parameters
    allowed = {k for k, p in params.items() if p.kind is inspect.Parameter.KEYWORD_ONLY}
    unknown = sorted(set(options) - allowed)
    if unknown:
        raise TypeError(f"{reward.__name__} has no option {', '.join(map(repr, unknown))}; "
                        f"options: {', '.join(sorted(allowed))}")
    out = functools.update_wrapper(functools.partial(reward, **options), reward)
    out.__name__ = out.__qualname__ = name or reward.__name__
    return out


__all__ = ["DEFAULT_DOMAIN", "completion_text", "configure", "distance_reward", "grounding_reward", "progress_reward", "quote_reward",
           "step_reward", "termination_reward", "total_reward"]
