"""The symbolic verifier: check each proposed action, say why it fails, predict ΔSG, score the goal.

For every step: parse the command, ground it on the current state (the held
object and the support an object is taken from are implied), check the
preconditions (``pre ⊆ state``), apply the effects (``(state − delete) ∪ add``),
and report ΔSG and task progress.  Unmet preconditions come as PDDL atoms and
as sentences in scene-graph words.

Error taxonomy of a failed step (after the Embodied Agent Interface):

=================  =========================================================
``parse``          no action could be read
``unknown_action`` a verb the domain does not have
``hallucination``  an object id that is not in the scene graph
``arity``          the wrong number of objects
``multi_action``   several actions in one reply
``affordance``     the action does not apply to that kind of object (a type
                   mismatch or an unmet static precondition)
``additional_step`` every effect of the action already holds
``wrong_order``    an unmet precondition held earlier in the trajectory
``missing_step``   an unmet precondition that some action could make true
``premature_end``  END while the goal does not hold
``after_end``      a step after END (not checked)
``not_checked``    a step after the first failure in ``stop`` mode
=================  =========================================================

A failed step leaves the state unchanged.  In ``continue`` mode (the default)
later steps are still checked; in ``stop`` mode, as VAL does, checking stops
at the first failure.
"""

from __future__ import annotations

import enum
import itertools
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

from gsr_sym._suggest import Keys, Pool
from gsr_sym.actions import SUBSTANCE_VERBS, VERB_TEXT, Command, Parsed, ParseStatus, PDDLCall, parse_reply
from gsr_sym.compile import PREDICATE_RELATIONS, PREDICATE_STATES, Problem, _beside_edge
from gsr_sym._grounder import grounder_of
from gsr_sym._plan_loop import (_FIXED, _MISSING, _PICK, _PLACE, EMPTY, LAYER_AT, LAYER_ATOMS, _Applied, _Fast,
                               _Layered, _LayeredState, _Seen, _Where)
from gsr_sym.delta import Delta, StateChange
from gsr_sym.explain import a_noun as _a
from gsr_sym.explain import blocked_by, explain
from gsr_sym.pddl.domain import Atom, Schema
from gsr_sym.pddl.formula import All, Lit, counts, holds
from gsr_sym.scene_graph import Edge, SceneGraph

State = frozenset[Atom]


class ErrorKind(str, enum.Enum):
    PARSE = "parse"
    UNKNOWN_ACTION = "unknown_action"
    HALLUCINATION = "hallucination"
    ARITY = "arity"
    MULTI_ACTION = "multi_action"
    AFFORDANCE = "affordance"
    ADDITIONAL_STEP = "additional_step"
    WRONG_ORDER = "wrong_order"
    MISSING_STEP = "missing_step"
    PREMATURE_END = "premature_end"
    AFTER_END = "after_end"
    NOT_CHECKED = "not_checked"


_PARSE_KIND = {ParseStatus.UNPARSEABLE: ErrorKind.PARSE, ParseStatus.UNKNOWN_ACTION: ErrorKind.UNKNOWN_ACTION,
               ParseStatus.HALLUCINATION: ErrorKind.HALLUCINATION, ParseStatus.ARITY: ErrorKind.ARITY,
               ParseStatus.MULTI_ACTION: ErrorKind.MULTI_ACTION}


@dataclass(frozen=True, slots=True)
class Unmet:
    """One unmet precondition: the PDDL atom, a sentence in scene-graph words, and its kind."""

    atom: str
    sentence: str
    kind: ErrorKind


class StepReport(NamedTuple):
    """The verdict on one step.  ``progress``/``satisfied`` are measured after the step.

    A named tuple rather than a frozen dataclass: one is built per checked step,
    and a tuple builds several times faster (the verifier's hot path)."""

    index: int
    text: str
    command: str | None
    action: str | None
    valid: bool
    checked: bool
    error: ErrorKind | None
    message: str
    unmet: tuple[Unmet, ...]
    delta: Delta
    progress: float
    satisfied: bool
    suggestion: str | None = None

    def to_dict(self) -> dict[str, Any]:
        return {"index": self.index, "text": self.text, "command": self.command, "action": self.action,
                "valid": self.valid, "checked": self.checked, "error": self.error.value if self.error else None,
                "message": self.message, "suggestion": self.suggestion,
                "unmet": [{"atom": u.atom, "sentence": u.sentence, "kind": u.kind.value} for u in self.unmet],
                "delta": self.delta.to_dict(), "progress": self.progress, "satisfied": self.satisfied}


@dataclass(frozen=True, eq=False)
class PlanReport:
    """The verdict on a whole plan.  ``final_state`` is the state after the last step (on a large
    scene, made from the start state and the atoms the plan changed when first read)."""

    problem: Problem
    steps: tuple[StepReport, ...]
    _final: "State | _LayeredState"
    mode: str
    initial_progress: float
    ended: bool

    @property
    def final_state(self) -> State:
        f = self._final
        if type(f) is not frozenset:
            f = f.frozen() if type(f) is _LayeredState else frozenset(f)
            object.__setattr__(self, "_final", f)
        return f

    @property
    def valid(self) -> bool:
        """Every step was checked and is valid."""
        return all(s.valid for s in self.steps)

    @property
    def goal_satisfied(self) -> bool | None:
        g = self.problem.goal
        return None if g is None else holds(g, self._final)  # membership only: nothing is copied

    @property
    def progress(self) -> float:
        return self.steps[-1].progress if self.steps else self.initial_progress

    @property
    def first_failure(self) -> int | None:
        return next((s.index for s in self.steps if not s.valid), None)

    @property
    def success(self) -> bool:
        """Every step valid and the goal holds (exit code 0 of ``gsr-sym verify``)."""
        return self.valid and self.goal_satisfied is not False

    @property
    def final_graph(self) -> SceneGraph:
        # reached by the domain's own actions from the problem's checked scene: consistent by construction
        return self.problem.to_graph(self.final_state, check=False)

    def to_dict(self) -> dict[str, Any]:
        return {"valid": self.valid, "goal_satisfied": self.goal_satisfied, "success": self.success,
                "progress": self.progress, "initial_progress": self.initial_progress,
                "first_failure": self.first_failure, "ended": self.ended, "mode": self.mode,
                "goal": self.problem.goal_formula.text if self.problem.goal_formula else None,
                "instruction": self.problem.instruction,
                "steps": [s.to_dict() for s in self.steps],
                "final_scene_graph": self.final_graph.to_dict()}


@dataclass(frozen=True, slots=True)
class Grounded:
    """A command bound to a PDDL action.  Arguments the state could not supply are
    placeholders (``?o``); ``type_error`` is set when an argument's type does not fit."""

    schema: Schema | None
    args: tuple[str, ...]
    pre: frozenset[Atom]
    add: frozenset[Atom]
    delete: frozenset[Atom]
    type_error: str | None = None
    #: some argument is a placeholder (``?o``): the state could not supply it
    placeholders: bool = field(init=False)
    #: the ground action as PDDL text, e.g. ``(pick red_cube_1 table_obj)``
    text: str | None = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "placeholders", any(a.startswith("?") for a in self.args))
        object.__setattr__(self, "text", None if self.schema is None else
                           f"({' '.join((self.schema.name, *self.args))})")


class StepResult(NamedTuple):
    report: StepReport
    state: State
    where: "_Where | None" = None
    added: frozenset[Atom] = frozenset()  # atoms the step made true (for wrong-order bookkeeping)


_PARSE_MEMO = 1 << 16
_MEMO_TEXT = 4096  # longer replies are parsed each time rather than kept


class Verifier:
    """Checks actions on a compiled :class:`Problem`.  Build once, call many times.

    >>> from gsr_sym.examples import load_example
    >>> v = Verifier(load_example("stack_chairs").problem)
    >>> r = v.verify(["pick yellow_chair", "place on purple_chair"])
    >>> r.valid, r.steps[1].delta.added_edges[0]
    (True, Edge(source='yellow_chair', relation='ontop', target='purple_chair'))
    """

    def __init__(self, problem: Problem) -> None:
        self.problem = problem
        d = problem.domain
        self._schemas = d.schemas
        self._statics = d.static_predicates
        self._adders = d.adders
        self._ids = problem.ids
        self._names = problem.names
        # pools that keep their own "did you mean" index: one verifier per scene never rebuilds one
        self._id_set = Keys(problem.ids)
        self._all_names: Pool | None = None  # built by the first ground PDDL action that needs it
        self._types = problem.objects
        indexed = problem._indexed if problem._indexed is not None and problem._indexed.fits(problem) else None
        self._indexed = indexed
        #: an openable's guard (open X grounds to (open x guard)): the drawer above it, else itself
        self._guard: Mapping[str, str] = indexed.guard if indexed is not None else {}
        if indexed is None:
            scanned: dict[str, str] = {}
            for a in problem.static:
                if a[0] == "guard" and (a[2] not in scanned or a[1] != a[2]):
                    scanned[a[2]] = a[1]
            self._guard = scanned
        self._grounded_cache: dict[tuple[str, tuple[str, ...]], Grounded] = {}
        self._grounders: dict[str, Any] = {}
        self._parsed: dict[str, Parsed] = {}
        self._edge_cache: dict[tuple[frozenset, frozenset], tuple] = {}
        self._beside: dict[str, list[Edge]] = {}
        for e in problem.graph.edges:
            if e.relation == "beside":
                for end in (e.source, e.target):
                    self._beside.setdefault(self._ids[end], []).append(e)
        self.initial: State = problem.init
        self._goal_literals: tuple[tuple[Atom, bool], ...] | None = None
        goal = problem.goal
        if isinstance(goal, Lit):
            self._goal_literals = ((goal.atom, goal.positive),)
        elif isinstance(goal, All) and all(isinstance(c, Lit) for c in goal.children):
            self._goal_literals = tuple((c.atom, c.positive) for c in goal.children)  # type: ignore[union-attr]
        #: for a literal goal: each goal atom's effect on the satisfied count when it becomes true
        self._goal_sign: dict[Atom, int] = {}
        for atom, pos in self._goal_literals or ():
            self._goal_sign[atom] = self._goal_sign.get(atom, 0) + (1 if pos else -1)
        self._fast: dict[str, _Fast | None] = {}
        self._initial_where: _Where | None = None  # built by the first verify()
        # household: supports with counted room (a tray holds 3) and objects placed next to each
        # other; their commands ground to schemas with parameters the command does not name
        self._counted = frozenset(a[1] for a in problem.static if a[0] == "room-for") \
            if "room-for" in d.predicates else frozenset()
        #: household: containers with counted room inside (a bowl holds 3)
        self._capped = frozenset(a[1] for a in problem.static if a[0] == "inner-within") \
            if "inner-within" in d.predicates else frozenset()
        self._pairs = "pick-beside" in self._schemas
        #: household: substances (covered, filled, contains, saturated) are edges of the scene graph
        self._substances = "covered" in d.predicates
        self._by_type: dict[str, tuple[str, ...]] = {}

    # -- grounding ------------------------------------------------------------
    def _grounded(self, name: str, args: tuple[str, ...]) -> Grounded:
        key = (name, args)
        hit = self._grounded_cache.get(key)
        if hit is None:
            hit = self._grounded_cache[key] = self._ground_new(name, args)
        return hit

    def _ground_new(self, name: str, args: tuple[str, ...]) -> Grounded:
        schema = self._schemas[name]
        grounder = self._grounders.get(name)
        if grounder is None:
            grounder = self._grounders[name] = grounder_of(schema)
        # once per (schema, args): _grounded caches the result
        pre, add, delete = grounder(args) if len(args) == schema.arity else schema.ground(args)
        # (state − delete) ∪ add: an atom an action both deletes and adds stays true
        delete = delete - add
        d = self.problem.domain
        for a, (_, t) in zip(args, schema.params):
            if not a.startswith("?") and not d.is_subtype(self._types.get(a, "object"), t):
                typ = self._types.get(a, "object")
                kind = next((k for k in d.ancestors(typ)[1:] if k not in ("physical", "object")), typ)
                return Grounded(schema, args, pre, add, delete, f"{self._word(a)} is {_a(typ)} ({kind}); "
                                f"{name} needs {_a(t)} object there")
        return Grounded(schema, args, pre, add, delete)

    def _pick(self, x: str, loc: Atom | None, state: "State | set[Atom] | None" = None) -> Grounded:
        """``pick X`` where X's ontop/inside atom is ``loc``: out of its container, or off its support
        (household, with ``state``: off a support of counted room, or apart from what it was placed
        next to)."""
        if loc is not None and loc[0] == "inside":
            if loc[2] in self._capped and state is not None:
                return self._fill((("pick-out-counted", (x, loc[2], None, None)),), state)
            return self._grounded("pick-out", (x, loc[2]))
        if loc is not None and state is not None:
            s = loc[2]
            paired = self._pairs and ("apart", x) not in state
            if s in self._counted:
                if paired:
                    return self._fill((("pick-beside-counted", (x, s, None, None, None)),), state)
                return self._fill((("pick-counted", (x, s, None, None)), ("pick-last", (x, s, None, None))), state)
            if paired:
                return self._fill((("pick-beside", (x, s, None)),), state)
        return self._grounded("pick", (x, loc[2] if loc else "?s"))

    def _typed(self, t: str) -> tuple[str, ...]:
        """The problem's objects of type ``t`` (its subtypes included), in the problem's order."""
        hit = self._by_type.get(t)
        if hit is None:
            d = self.problem.domain
            hit = self._by_type[t] = tuple(x for x, xt in self._types.items() if d.is_subtype(xt, t))
        return hit

    def _fill(self, options: Sequence[tuple[str, tuple[str | None, ...]]], state: "State | set[Atom]") -> Grounded:
        """The first of ``options`` (schema name, arguments with None for each parameter the
        command does not name) whose parameters can be filled so that every precondition holds,
        filled with the first objects (in the problem's order) that do.  When none can, the
        filling with the fewest unmet static preconditions, then the fewest unmet ones, so that
        the report says what the state lacks (a full tray) rather than that the kind is wrong."""
        statics = self._statics
        tried = []
        for name, args in options:
            schema = self._schemas[name]
            free = [i for i, a in enumerate(args) if a is None]
            binding = {pv: args[k] for k, (pv, _) in enumerate(schema.params) if args[k] is not None}
            pools, narrowed = [], []
            for i in free:
                var, typ = schema.params[i]
                pool = near = self._typed(typ)
                # a precondition on this parameter alone (the others bound) keeps what holds now
                for a in schema.pre:
                    if var in a[1:] and all(v == var or not v.startswith("?") or v in binding for v in a[1:]):
                        near = tuple(c for c in near if (a[0], *(c if v == var else binding.get(v, v)
                                                                 for v in a[1:])) in state)
                pools.append(pool)
                narrowed.append(near)
            for combo in itertools.product(*narrowed):
                g = self._grounded(name, _with(args, free, combo))
                if g.type_error is None and g.pre <= state:
                    return g
            tried.append((name, args, free, pools, narrowed))
        best: tuple[tuple[int, int], Grounded] | None = None
        for name, args, free, pools, narrowed in tried:  # nothing fits: the nearest miss, what holds now first
            ordered = [(*near, *(c for c in pool if c not in near)) for pool, near in zip(pools, narrowed)]
            for combo in itertools.product(*ordered):
                g = self._grounded(name, _with(args, free, combo))
                unmet = [a for a in g.pre if a not in state]
                score = (sum(1 for a in unmet if a[0] in statics), len(unmet))
                if best is None or score < best[0]:
                    best = (score, g)
                    if score == (0, 1):  # one fluent precondition short: none can be nearer
                        return g
        if best is None:  # a parameter no object fits (no count objects): the placeholders say so
            name, args = options[0]
            schema = self._schemas[name]
            return self._grounded(name, tuple(a if a is not None else schema.params[i][0] for i, a in enumerate(args)))
        return best[1]

    def _holding_change(self, before: str | None, after: str | None) -> tuple[str | None, str | None] | None:
        """ΔSG's gripper change in graph ids, None when the gripper holds the same."""
        if before == after:
            return None
        w = self._word
        return (w(before) if before else None, w(after) if after else None)

    def _word(self, name: str) -> str:
        return self._names.get(name, name)

    def ground(self, cmd: Command | PDDLCall, state: State, where: "_Where | None" = None) -> Grounded:
        """Bind a command to a PDDL action in ``state`` (implied arguments filled in)."""
        where = where or _Where.of(state)
        if isinstance(cmd, PDDLCall):
            args = tuple(self._ids.get(a, a.lower()) for a in cmd.args)
            return self._grounded(cmd.name, args)
        verb = cmd.verb
        x = self._ids[cmd.args[0]]
        d = self.problem.domain
        t = self._types[x]
        if verb == "pick":
            return self._pick(x, where.loc.get(x), state)
        if verb == "place_next_to":
            o = (self._ids.get(cmd.held) if cmd.held is not None else None) or where.held or "?o"
            loc = where.loc.get(x)
            # next to X: onto the support X stands on
            s = loc[2] if loc and loc[0] == "ontop" else "?s"
            if s in self._counted:
                return self._fill((("place-next-to-counted", (o, x, s, None, None)),), state)
            return self._grounded("place-next-to", (o, x, s))
        if verb in ("place_on", "place_inside"):
            # "place X on Y" names the object to place: the action is about X even when
            # the gripper holds something else (step() then reports (holding x) unmet)
            o = (self._ids.get(cmd.held) if cmd.held is not None else None) or where.held or "?o"
            if verb == "place_inside":
                if x in self._capped:
                    return self._fill((("place-inside-counted", (o, x, None, None)),), state)
                return self._grounded("place-inside", (o, x))
            if d.is_subtype(t, "furniture"):
                if x in self._counted:
                    return self._fill((("place-on-surface-counted", (o, x, None, None)),), state)
                return self._grounded("place-on-surface", (o, x))
            if d.is_subtype(t, "box"):
                return self._grounded("place-on-box", (o, x))
            if x in self._counted:
                return self._fill((("place-on-counted", (o, x, None, None)),), state)
            return self._grounded("place-on", (o, x))
        if verb in SUBSTANCE_VERBS and verb not in _HEAT_SCHEMAS:
            o = where.held or "?o"
            sub = self._ids.get(cmd.substance) if cmd.substance is not None else None
            return self._fill(tuple((name, args(o, x, sub)) for name, args in _SUBSTANCE_SCHEMAS[verb]), state)
        if verb in ("attach", "drape", "overlay"):  # the held X (or the one named) onto Y
            o = (self._ids.get(cmd.held) if cmd.held is not None else None) or where.held or "?o"
            return self._grounded(verb, (o, x))
        if verb == "detach":
            return self._fill((("detach", (x, None)),), state)
        if verb in _HEAT_SCHEMAS:  # cook / freeze X: the source (and a vessel between) filled from the state
            sub = self._ids.get(cmd.substance) if cmd.substance is not None else None
            things = () if sub is not None else tuple((name, (x, *(None,) * (self._schemas[name].arity - 1)))
                                                      for name in _HEAT_SCHEMAS[verb])
            held = tuple((name, (x, None, sub, None)) for name in _CONTENTS_SCHEMAS if name in self._schemas) \
                if verb == "cook" else ()
            return self._fill(things + held, state)
        if verb == "open":
            return self._grounded("open", (x, self._guard.get(x, x)))
        if verb == "close":
            return self._grounded("close", (x,))
        return self._grounded(verb.replace("_", "-"), (x,))

    def _fast_entry(self, text: str) -> "_Fast | None":
        """What the plan loop's fast path needs to ground ``text`` without re-reading it: None
        for anything but a well-formed command other than END (those take the general path)."""
        parsed = self.parse(text)
        cmd = parsed.command
        if not parsed.ok or not isinstance(cmd, Command) or cmd.verb == "end":
            return None
        x = self._ids[cmd.args[0]]
        held = self._ids.get(cmd.held) if cmd.held is not None else None
        if cmd.held is not None and held is None:
            return None
        verb = cmd.verb
        if (verb == "pick" and (self._counted or self._capped or self._pairs)) or x in self._counted \
                or x in self._capped:
            return None  # its grounding depends on level or beside atoms: the general path
        if verb == "pick":
            kind = _PICK
            name = "pick"
        elif verb in ("place_on", "place_inside"):
            kind = _PLACE
            d, t = self.problem.domain, self._types[x]
            name = ("place-inside" if verb == "place_inside" else "place-on-surface" if d.is_subtype(t, "furniture")
                    else "place-on-box" if d.is_subtype(t, "box") else "place-on")
        elif verb in ("open", "close", "turn_on", "turn_off"):
            kind = _FIXED
            name = ""
        else:  # place next to (its support depends on the state): the general path
            return None
        entry = _Fast(kind, x, name, held, str(cmd))
        if kind == _FIXED:
            entry.fixed = self.ground(cmd, self.initial, _Where(None, {}))
        return entry

    def _record(self, f: "_Fast", at: Any, held: str | None) -> "_Applied":
        """The grounding of fast-path entry ``f`` when the gripper holds ``held`` and ``at`` is
        what the grounding depends on (the object's ontop/inside atom for pick, the object to
        place for place, None otherwise), with everything its full application (every add new,
        every delete true) does, computed once."""
        if f.kind == _PICK:
            g = self._pick(f.x, at)
        elif f.kind == _PLACE:
            g = self._grounded(f.name, (at, f.x))
        else:
            g = f.fixed
        rec = f.by[(at, held)] = _Applied(g, held, self)
        return rec

    # -- explanations ---------------------------------------------------------
    def explain(self, atom: Atom, state: State, verb: str) -> str:
        """An unmet precondition as a sentence in scene-graph words (see :mod:`gsr_sym.explain`)."""
        return explain(atom, state, verb, names=self._names, types=self._types)

    def score(self, state: State | set[Atom]) -> tuple[float, bool]:
        """(task progress, goal satisfied) of ``state``."""
        lits = self._goal_literals
        if lits is not None:  # a conjunction of literals: count them directly
            sat = sum(1 for atom, pos in lits if (atom in state) is pos)
            return (sat / len(lits) if lits else 1.0), sat == len(lits)
        goal = self.problem.goal
        if goal is None:
            return 0.0, False
        s_, t_ = counts(goal, state)
        # a goal holds exactly when its best alternative is complete (see pddl.formula)
        return (s_ / t_ if t_ else 1.0), s_ == t_

    # -- the executable actions ---------------------------------------------------
    def commands(self) -> list[str]:
        """Every command that names one object of the scene, in the scene's order: pick, place on,
        place inside; open/close where the category opens, turn on/off where it switches.  The
        verifier judges which of them apply (:meth:`executable`)."""
        out: list[str] = []
        category, names = self.problem.category, self._ids
        for i in self.problem.graph.ids:
            cat = category(names[i])
            out += [f"pick {i}", f"place on {i}", f"place inside {i}"]
            if cat.openable:
                out += [f"open {i}", f"close {i}"]
            if cat.switchable:
                out += [f"turn on {i}", f"turn off {i}"]
        return out

    def executable(self, state: State, commands: Iterable[str] | None = None, *, end: bool = False) -> list[str]:
        """The commands (default: :meth:`commands`) that execute from ``state`` without error, in
        their order; with ``end``, END too when the verifier accepts it (the goal holds), and END
        alone when nothing else applies.  The rank policy, the data engine and the model-free
        floors all choose among these."""
        out = [c for c in (self.commands() if commands is None else commands)
               if (r := self.step(state, c).report).valid and r.error is None]
        if end:
            r = self.step(state, "END").report
            if r.valid and r.error is None:
                out.append("END")
            return out or ["END"]
        return out

    # -- one step ---------------------------------------------------------------
    def step(self, state: State, proposal: str | Mapping[str, Any] | Parsed, *, index: int = 0,
             seen: "set[Atom] | frozenset[Atom] | _Seen" = frozenset()) -> StepResult:
        """Check and apply one proposed action.

        Args:
            state: the current state.
            proposal: a command, a whole LLM reply, a structured action or a :class:`Parsed`.
            index: the step's position (for the report).
            seen: every atom that held at an earlier state of the trajectory
                (for ``wrong_order``); the verifier's :meth:`verify` keeps it.
        """
        return self._step(state, proposal, index=index, seen=seen, where=None)

    def _step(self, state: State, proposal: str | Mapping[str, Any] | Parsed, *, index: int,
              seen: "set[Atom] | frozenset[Atom] | _Seen", where: "_Where | None", in_place: bool = False) -> StepResult:
        """The reference path of one step: parse → refuse what is not an action of this scene →
        ground → check the preconditions → apply (ΔSG) or explain what is unmet → score.  With
        ``in_place`` (the plan loop), ``state`` is a set and ``where`` an index that are both
        updated in place instead of copied."""
        parsed = proposal if isinstance(proposal, Parsed) else self.parse(proposal)
        # the step as written (a whole reply stays whole; the command read from it is ``command``)
        text = proposal if isinstance(proposal, str) else parsed.text
        if where is None:
            where = _Where.of(state)
        refused = self._refusal(parsed, state)
        if refused is not None:
            valid, err, msg, command, suggestion = refused
            return self._result(index, text, state, where, valid, err, msg, command=command, suggestion=suggestion)
        cmd = parsed.command
        g = self.ground(cmd, state, where)  # type: ignore[arg-type]
        verb = VERB_TEXT[cmd.verb] if isinstance(cmd, Command) else cmd.name  # type: ignore[union-attr]
        command = str(cmd)
        if isinstance(cmd, Command) and cmd.held is not None and where.held != self._ids.get(cmd.held):
            a = ("holding", self._ids[cmd.held])  # "place X on Y" names X: the gripper must hold it
            kind = ErrorKind.MISSING_STEP if a not in seen else ErrorKind.WRONG_ORDER
            sentence = self.explain(a, state, verb)
            return self._result(index, text, state, where, False, kind, sentence, command=command, action=g.text,
                                unmet=(Unmet(_atom_text(a), sentence, kind),))
        if g.type_error is not None:
            return self._result(index, text, state, where, False, ErrorKind.AFFORDANCE, g.type_error,
                                command=command, action=g.text)
        if g.pre <= state and not g.placeholders:
            return self._apply(index, text, command, g, state, where, in_place)
        err, unmet = self._failure(g, state, seen, verb)
        return self._result(index, text, state, where, False, err, "; ".join(u.sentence for u in unmet),
                            command=command, action=g.text, unmet=unmet)

    def _result(self, index: int, text: str, state: "State | set[Atom]", where: _Where, valid: bool,
                err: ErrorKind | None, msg: str, *, command: str | None = None, action: str | None = None,
                unmet: tuple[Unmet, ...] = (), suggestion: str | None = None) -> StepResult:
        """A step that changes nothing: its report, scored on the unchanged state."""
        prog, sat = self.score(state)
        return StepResult(StepReport(index, text, command, action, valid, True, err, msg, unmet, EMPTY, prog, sat,
                                     suggestion), state, where, frozenset())

    def _refusal(self, parsed: Parsed, state: "State | set[Atom]"
                 ) -> tuple[bool, ErrorKind | None, str, str | None, str | None] | None:
        """(valid, error, message, command, suggestion) of a step that is settled before grounding —
        unreadable, END, an unknown PDDL action or arity, a verb the domain lacks — else None."""
        if not parsed.ok:
            cmd_text = str(parsed.command) if parsed.command is not None else None
            return False, _PARSE_KIND[parsed.status], parsed.message, cmd_text, parsed.suggestion
        cmd = parsed.command
        if isinstance(cmd, Command) and cmd.verb == "end":
            goal = self.problem.goal
            ok = goal is None or holds(goal, state)
            return (ok, None if ok else ErrorKind.PREMATURE_END,
                    "END: the goal holds" if ok else "END, but the goal does not hold yet", "END", None)
        if isinstance(cmd, PDDLCall):
            schema = self._schemas.get(cmd.name)
            if schema is None:
                from gsr_sym._suggest import did_you_mean

                return (False, ErrorKind.UNKNOWN_ACTION,
                        f"unknown action '{cmd.name}'{did_you_mean(cmd.name, self._schemas)}", None, None)
            if len(cmd.args) != schema.arity:
                return (False, ErrorKind.ARITY, f"{cmd.name} takes {schema.arity} argument(s), got {len(cmd.args)}",
                        None, None)
        if isinstance(cmd, Command) and cmd.verb == "place_next_to" and "place-next-to" not in self._schemas:
            return (False, ErrorKind.UNKNOWN_ACTION, f"the {self.problem.domain.name} domain has no "
                    "'place next to'; use place on", str(cmd), None)
        if isinstance(cmd, Command) and cmd.verb in ("fold", "unfold", "cook", "freeze", "attach", "detach", "drape",
                                                     "overlay") and \
                (_HEAT_SCHEMAS[cmd.verb][0] if cmd.verb in _HEAT_SCHEMAS else cmd.verb) not in self._schemas:
            return (False, ErrorKind.UNKNOWN_ACTION, f"the {self.problem.domain.name} domain has no "
                    f"'{cmd.verb}'", str(cmd), None)
        if isinstance(cmd, Command) and cmd.verb in SUBSTANCE_VERBS and \
                _SUBSTANCE_SCHEMAS[cmd.verb][0][0] not in self._schemas:
            return (False, ErrorKind.UNKNOWN_ACTION, f"the {self.problem.domain.name} domain has no "
                    f"'{VERB_TEXT[cmd.verb]}' (no substances)", str(cmd), None)
        return None

    def _apply(self, index: int, text: str, command: str, g: Grounded, state: "State | set[Atom]", where: _Where,
               in_place: bool) -> StepResult:
        """An applicable step: ``(state − delete) ∪ add``, its ΔSG and the new score (an
        ``additional_step`` when every effect already holds)."""
        add = g.add - state
        removed = g.delete & state
        if not add and not removed:
            return self._result(index, text, state, where, True, ErrorKind.ADDITIONAL_STEP,
                                "every effect already holds", command=command, action=g.text)
        moved = {a[1]: where.loc.get(a[1]) for a in (*add, *removed) if a[0] in ("ontop", "inside")}
        held_before = where.held
        after = where.after(add, removed, in_place=in_place)
        delta = self._delta(add, removed, held_before, moved, after)
        if in_place:
            state.difference_update(removed)  # type: ignore[union-attr]
            state.update(add)  # type: ignore[union-attr]
            new = state
        else:
            new = (state - removed) | add
        prog, sat = self.score(new)
        return StepResult(StepReport(index, text, command, g.text, True, True, None, "ok", (), delta, prog, sat),
                          new, after, add)  # type: ignore[arg-type]

    def _failure(self, g: Grounded, state: "State | set[Atom]", seen: "set[Atom] | frozenset[Atom] | _Seen",
                 verb: str) -> tuple[ErrorKind, tuple[Unmet, ...]]:
        """Why an inapplicable step fails: its unmet preconditions in scene-graph words, each with
        its kind (affordance, wrong order, missing step), and the step's error kind."""
        unmet_atoms = [a for a in g.pre if a not in state or any(x.startswith("?") for x in a[1:])]
        target = g.args[0] if g.args else ""
        if g.placeholders:  # what the state could not supply (nothing held, nowhere it stands) says it all
            unmet_atoms = [a for a in unmet_atoms if a[0] not in self._statics or not _has_var(a)] or unmet_atoms
        static_unmet = [a for a in unmet_atoms if a[0] in self._statics]
        if static_unmet:  # the kind of object is wrong: the fluent conditions say nothing more
            unmet_atoms = [a for a in static_unmet if a[0] != "guard"] or static_unmet
        unmet: list[Unmet] = []
        for a in sorted(unmet_atoms, key=_unmet_order):
            if a[0] in self._statics:
                kind = ErrorKind.AFFORDANCE
            elif a in seen:
                kind = ErrorKind.WRONG_ORDER
            else:
                kind = ErrorKind.MISSING_STEP
            if a[0] == "closed" and g.schema is not None and g.schema.name == "open" and a[1] != target:
                sentence = blocked_by(a[1], target, names=self._names)
            else:
                sentence = self.explain(a, state, verb)  # type: ignore[arg-type]
            unmet.append(Unmet(_atom_text(a), sentence, kind))
        placeholders = any(x.startswith("?") for a in (*g.add, *g.delete) for x in a[1:])
        if any(u.kind is ErrorKind.AFFORDANCE for u in unmet):
            err = ErrorKind.AFFORDANCE
        elif (not placeholders and g.add <= state and not (g.delete & state)) or (
                g.schema is not None and g.schema.name == "pick" and ("holding", target) in state):
            err = ErrorKind.ADDITIONAL_STEP
        elif any(u.kind is ErrorKind.WRONG_ORDER for u in unmet):
            err = ErrorKind.WRONG_ORDER
        else:
            err = ErrorKind.MISSING_STEP
        return err, tuple(unmet)

    def parse(self, proposal: str | Mapping[str, Any]) -> Parsed:
        """Read a proposal against this scene's ids (a ground PDDL action may use PDDL names).

        Text proposals are memoised per verifier: the same commands recur across the plans
        and completions checked on one problem.
        """
        if isinstance(proposal, str):
            hit = self._parsed.get(proposal)
            if hit is None:
                hit = self._parse(proposal)
                if len(self._parsed) < _PARSE_MEMO and len(proposal) <= _MEMO_TEXT:  # bounded memory
                    self._parsed[proposal] = hit
            return hit
        return self._parse(proposal)

    def _parse(self, proposal: str | Mapping[str, Any]) -> Parsed:
        if not isinstance(proposal, (str, Mapping)):
            return Parsed(ParseStatus.UNPARSEABLE, repr(proposal)[:200], count=0,
                          message=f"a proposal is text or {{'action', 'args'}}, got {type(proposal).__name__}")
        parsed = parse_reply(proposal, self._id_set)
        if parsed.status is ParseStatus.HALLUCINATION and isinstance(parsed.command, PDDLCall):
            from gsr_sym.actions import _check_ids

            parsed = _check_ids(parsed.text, parsed.command, self._pddl_names())
        return parsed

    def _pddl_names(self) -> Pool:
        """Every name a ground PDDL action may use: node ids, PDDL names and (household) the count
        objects of a tray's level, never a command's."""
        if self._all_names is None:
            p = self.problem
            names = set(p.ids) | set(p.names)
            if "level" in p.domain.predicates:
                names |= {x for x, t in p.objects.items() if t == "count"}
            self._all_names = Pool(names)
        return self._all_names

    def _delta(self, add: frozenset[Atom], removed: frozenset[Atom], held_before: str | None,
               moved: dict[str, Atom | None], after: _Where) -> Delta:
        """ΔSG of a step in scene-graph words.  ``moved`` maps each object whose ontop/inside
        atom changed to where it was before; ``after`` indexes the new state."""
        key = (add, removed)
        hit = self._edge_cache.get(key)
        if hit is None:
            hit = self._edge_cache[key] = self._edges_and_states(add, removed)
        added_edges, removed_edges, states = hit
        if moved and self._beside:
            gained, lost = self._beside_change(moved, after)
            if gained or lost:
                added_edges = (*added_edges, *sorted(gained))
                removed_edges = (*removed_edges, *sorted(lost))
        return Delta(tuple(added_edges), tuple(removed_edges), states, self._holding_change(held_before, after.held))

    def _edges_and_states(self, add: frozenset[Atom], removed: frozenset[Atom]) -> tuple:
        w = self._word
        added_edges = tuple(sorted(Edge(w(a[1]), a[0], w(a[2])) for a in add if a[0] in ("ontop", "inside")))
        removed_edges = tuple(sorted(Edge(w(a[1]), a[0], w(a[2])) for a in removed if a[0] in ("ontop", "inside")))
        if self._substances:  # substances (household): covered, filled, holds, saturated edges
            rel = PREDICATE_RELATIONS
            more_add = [Edge(w(a[1]), rel[a[0]], w(a[2])) for a in add if a[0] in rel]
            more_del = [Edge(w(a[1]), rel[a[0]], w(a[2])) for a in removed if a[0] in rel]
            if more_add or more_del:
                added_edges = tuple(sorted((*added_edges, *more_add)))
                removed_edges = tuple(sorted((*removed_edges, *more_del)))
        if self._pairs:  # placed next to each other (household): the beside edge, once per pair
            added_edges = tuple(sorted({*added_edges, *(_beside_edge(w(a[1]), w(a[2])) for a in add
                                                        if a[0] == "beside")}))
            removed_edges = tuple(sorted({*removed_edges, *(_beside_edge(w(a[1]), w(a[2])) for a in removed
                                                            if a[0] == "beside")}))
        changes: dict[str, tuple[list[str], list[str]]] = {}
        for a in removed:
            word = PREDICATE_STATES.get(a[0])
            if word:
                changes.setdefault(w(a[1]), ([], []))[0].append(word)
        for a in add:
            word = PREDICATE_STATES.get(a[0])
            if word:
                changes.setdefault(w(a[1]), ([], []))[1].append(word)
        states = tuple(StateChange(n, tuple(sorted(r)), tuple(sorted(ad))) for n, (r, ad) in sorted(changes.items()))
        return added_edges, removed_edges, states

    def _beside_change(self, moved: dict[str, Atom | None], after: _Where) -> tuple[set[Edge], set[Edge]]:
        """(gained, lost) beside edges of a step.  An edge is alive while both ends are where they
        started, so it can change only when a moved end went home or left it; the other moved
        objects (most moves: from the gripper to a new place) are skipped without a look at
        their edges."""
        home = self.problem._home
        beside = self._beside
        gained: set[Edge] = set()
        lost: set[Edge] = set()
        for x, before in moved.items():
            edges = beside.get(x)
            if not edges:
                continue
            h = home.get(x)
            if (before == h) == (after.loc.get(x) == h):
                continue  # its home status is unchanged: its edges change only through the other end
            for e in edges:
                s, t = self._ids[e.source], self._ids[e.target]
                was = (moved[s] if s in moved else after.loc.get(s)) == home.get(s) and \
                    (moved[t] if t in moved else after.loc.get(t)) == home.get(t)
                now = after.loc.get(s) == home.get(s) and after.loc.get(t) == home.get(t)
                if now and not was:
                    gained.add(e)
                elif was and not now:
                    lost.add(e)
        return gained, lost

    # -- whole plans ------------------------------------------------------------
    def verify(self, plan: Iterable[str | Mapping[str, Any]], *, mode: str = "continue",
               state: State | None = None) -> PlanReport:
        """Check a whole plan from ``state`` (the initial state by default).

        Args:
            plan: commands, whole replies or structured actions.
            mode: ``continue`` (check every step; a failed step changes nothing)
                or ``stop`` (stop at the first failure, like VAL).
        """
        if mode not in ("continue", "stop"):
            raise ValueError(f"mode must be 'continue' or 'stop', got {mode!r}")
        if state is None:
            w0 = self._initial_where
            if w0 is None:
                ix = self._indexed
                # the compiler's index when it has one: no scan of every atom of the state
                w0 = self._initial_where = _Where.of(self.initial) if ix is None else _Where(ix.held, ix.loc)
        else:
            w0 = _Where.of(state)
        start = self.initial if state is None else frozenset(state)
        # updated in place step by step
        state: set[Atom] | _LayeredState = set(start) if len(start) <= LAYER_ATOMS else _LayeredState(start)
        init_prog = self.score(state)[0]
        seen = _Seen(start)
        seen_new = seen.new
        # a copy of a small index; over a large one (or the compiler's map over a large scene) a layer
        where = _Where(w0.held, dict(w0.loc) if type(w0.loc) is dict and len(w0.loc) <= LAYER_AT
                       else _Layered(w0.loc))
        steps: list[StepReport] = []
        halted: ErrorKind | None = None
        ended = False
        fast = self._fast
        lits = self._goal_literals
        n_goal = len(lits) if lits is not None else 0
        n_sat = sum(1 for atom, pos in lits if (atom in state) is pos) if lits is not None else 0
        new_step = tuple.__new__
        for i, item in enumerate(plan):
            if halted is not None:
                text = item if isinstance(item, str) else str(dict(item)) if isinstance(item, Mapping) \
                    else repr(item)[:200]
                prog = steps[-1].progress if steps else init_prog
                sat = steps[-1].satisfied if steps else False
                msg = "after END: not checked" if halted is ErrorKind.AFTER_END else "not checked (stop mode)"
                steps.append(StepReport(i, text, None, None, False, False, halted, msg, (), EMPTY, prog, sat))
                continue
            if lits is not None and type(item) is str:
                # the fast path: a well-formed command whose preconditions hold and whose effects
                # all change the state (what a valid plan is made of); anything else is _step's
                f = fast.get(item, _MISSING)
                if f is _MISSING:
                    f = self._fast_entry(item)
                    if len(fast) < _PARSE_MEMO and len(item) <= _MEMO_TEXT:
                        fast[item] = f
                if f is not None:
                    held = where.held
                    if f.held is None or f.held == held:
                        kind = f.kind
                        at = where.loc.get(f.x) if kind == _PICK else (f.held or held or "?o") \
                            if kind == _PLACE else None
                        rec = f.by.get((at, held))
                        if rec is None:
                            rec = self._record(f, at, held)
                        if rec.ok and rec.pre <= state and state.isdisjoint(rec.fresh) and rec.delete <= state:
                            state.difference_update(rec.delete)
                            state.update(rec.add)
                            seen_new.update(rec.add)
                            loc = where.loc
                            before = {o: loc.get(o) for o in rec.moved} if rec.moved else None
                            for o in rec.loc_del:
                                loc.pop(o, None)
                            for o, atom in rec.loc_set:
                                loc[o] = atom
                            where.held = rec.held_after
                            delta = rec.delta
                            if before is not None:
                                gained, lost = self._beside_change(before, where)
                                if gained or lost:
                                    delta = delta._replace(added_edges=(*delta.added_edges, *sorted(gained)),
                                                           removed_edges=(*delta.removed_edges, *sorted(lost)))
                            n_sat += rec.net_sat
                            steps.append(new_step(StepReport, (
                                i, item, f.command, rec.text, True, True, None, "ok", (), delta,
                                n_sat / n_goal if n_goal else 1.0, n_sat == n_goal, None)))
                            continue
            res = self._step(state, item, index=i, seen=seen, where=where, in_place=True)
            steps.append(res.report)
            seen_new.update(res.added)
            state, where = res.state, res.where or where
            if lits is not None:
                n_sat = sum(1 for atom, pos in lits if (atom in state) is pos)
            if res.report.command == "END" and res.report.error in (None, ErrorKind.PREMATURE_END):
                ended = True
                halted = ErrorKind.AFTER_END
            elif not res.report.valid and mode == "stop":
                halted = ErrorKind.NOT_CHECKED
        final = state if type(state) is _LayeredState else frozenset(state)
        return PlanReport(self.problem, tuple(steps), final, mode, init_prog, ended)


#: the substance verbs' schemas (household), tried in order, each with its arguments from (held, X,
#: substance or None); a None is filled from the state (Verifier._fill)
_SUBSTANCE_SCHEMAS = {
    "clean": (("clean", lambda o, x, s: (x, o, s)), ("clean-soaked", lambda o, x, s: (x, o, s, None))),
    "soak": (("soak", lambda o, x, s: (o, x, s)), ("soak-switched", lambda o, x, s: (o, x, s)),
             ("soak-in", lambda o, x, s: (o, x, s))),
    "fill": (("fill", lambda o, x, s: (o, x, s)), ("fill-switched", lambda o, x, s: (o, x, s))),
    "pour": (("pour-full", lambda o, x, s: (o, x, s)), ("pour", lambda o, x, s: (o, x, s))),
    "apply": (("apply", lambda o, x, s: (o, x, s)), ("apply-poured", lambda o, x, s: (o, x, s))),
}


#: cook / freeze X (household): the schemas, tried in order (X first; the source and a vessel filled in)
_HEAT_SCHEMAS = {
    "cook": ("cook-on", "cook-in-vessel-on", "cook-on-vessel-on", "cook-in", "cook-in-in-vessel", "cook-in-on-vessel",
             "cook-shut", "cook-shut-in-vessel", "cook-shut-on-vessel"),
    "freeze": ("freeze-in", "freeze-in-in-vessel", "freeze-in-on-vessel", "freeze-shut", "freeze-shut-in-vessel",
               "freeze-shut-on-vessel"),
}


#: cook X for a container X: what it is filled with or holds becomes what it cooks into (household)
_CONTENTS_SCHEMAS = ("cook-filled-on", "cook-contents-on", "cook-filled-in", "cook-contents-in", "cook-filled-shut",
                     "cook-contents-shut")


def _with(args: tuple[str | None, ...], free: list[int], combo: tuple[str, ...]) -> tuple[str, ...]:
    """``args`` with ``combo`` at the ``free`` positions."""
    full = list(args)
    for i, c in zip(free, combo):
        full[i] = c
    return tuple(full)  # type: ignore[arg-type]


_ORDER = {"packable": 0, "support": 0, "container": 0, "openable": 0, "holding": 1, "handempty": 1}


def _unmet_order(a: Atom) -> tuple[int, Atom]:
    return (_ORDER.get(a[0], 2), a)


def _has_var(a: Atom) -> bool:
    return any(x.startswith("?") for x in a[1:])


def _atom_text(a: Atom) -> str:
    return f"({' '.join(a)})"


def verify_plan(graph: SceneGraph, plan: Sequence[str | Mapping[str, Any]], *, goal: str | None = None,
                domain: str = "gsr", mode: str = "continue", instruction: str | None = None) -> PlanReport:
    """Compile ``graph`` (and ``goal``) and verify ``plan`` on it in one call."""
    from gsr_sym.compile import compile_graph

    return Verifier(compile_graph(graph, domain, goal=goal, instruction=instruction)).verify(plan, mode=mode)


__all__ = ["ErrorKind", "Grounded", "PlanReport", "StepReport", "StepResult", "Unmet", "Verifier", "verify_plan"]
