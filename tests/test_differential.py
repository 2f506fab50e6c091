"""Differential test: our verifier against unified-planning on random scenes and plans.

For each of :data:`N_SCENES` random scenes (:mod:`gsr_sym.random_scenes`) we
compile the graph with a random goal, write the problem with
``Problem.to_pddl()`` and read ``domains/gsr.pddl`` + that text back with
unified-planning's ``PDDLReader``.  Then, for :data:`PLANS_PER_SCENE` random
plans (valid and invalid steps mixed):

* step by step against UP's ``SequentialSimulator`` in ``continue``
  semantics (an inapplicable step leaves the state unchanged): our verdict
  equals ``is_applicable`` of the ground action our ``StepReport.action``
  names; the whole state (UP's true fluents as atoms) equals ours after every
  step; goal satisfaction equals ``is_goal`` after every step.  A step whose
  action has ``?`` placeholders must be inapplicable under every binding of
  the placeholders UP accepts; a step with no action (parse, hallucination,
  unknown action, arity) or whose arguments do not fit the action's types
  (no UP action instance can be formed) is invalid for us and counted.  A
  language command we find invalid must also be inapplicable under every
  grounding of every schema its verb can mean (any support, guard or held
  object), so the grounding we chose is not the reason;
* the whole plan against UP's ``sequential_plan_validator``, as ``stop``
  mode sees it: the prefix up to our first failure is VALID for UP exactly
  when our goal holds after it (and UP's final trace state equals ours), and
  that prefix plus the failing step is INVALID because of that step.

Both sides read the same ``domains/gsr.pddl`` and the same compiled
``:init``, so this tests our reader, grounding, verifier and ``to_pddl``
against UP's reading of them -- not whether the domain models the world well.

UP is slow, so the domain's PDDL is parsed once (the problem text of each
scene is parsed on its own) and one UP problem serves several plans.
"""

from __future__ import annotations

import itertools
import random
from collections import Counter
from pathlib import Path

import pytest

up = pytest.importorskip("unified_planning")
import unified_planning.shortcuts as ups  # noqa: E402
from unified_planning.engines import FailedValidationReason, ValidationResultStatus  # noqa: E402
from unified_planning.exceptions import UPTypeError  # noqa: E402
from unified_planning.io import PDDLReader  # noqa: E402
from unified_planning.plans import ActionInstance, SequentialPlan  # noqa: E402

from gsr_sym.actions import Command  # noqa: E402
from gsr_sym.compile import Problem, compile_graph  # noqa: E402
from gsr_sym.pddl.formula import holds  # noqa: E402
from gsr_sym.random_scenes import random_goal, random_plan, random_scene  # noqa: E402
from gsr_sym.resources import resolve_domain  # noqa: E402
from gsr_sym.verify import Verifier  # noqa: E402

#: Random scenes checked (each with PLANS_PER_SCENE plans).
N_SCENES = 500
PLANS_PER_SCENE = 3
PLAN_LENGTH = 12
#: Scenes whose cached-domain parse is compared with a plain PDDLReader parse.
PARSE_CHECKS = 3

ups.get_environment().credits_stream = None
STATS: Counter[str] = Counter()


def test_scene_count() -> None:
    assert N_SCENES >= 500


class CachedReader:
    """A PDDLReader that parses the (fixed) domain text once.

    ``PDDLReader.parse_problem_string`` parses domain and problem each time;
    the domain's pyparsing pass is most of the cost.  This keeps its result
    and runs only the problem's parse and the model building; it falls back
    to the public API when the reader's internals are not as expected.
    """

    def __init__(self, domain_path: Path) -> None:
        self.reader = PDDLReader()
        self.domain_text = domain_path.read_text(encoding="utf-8")
        self._dom = self.domain_text.replace("\t", " ").lower()
        try:
            from unified_planning.io.pddl_reader import parse_string

            self._parse_string = parse_string
            self._dom_res = parse_string(self.reader._pp_domain, self._dom, parse_all=True)
        except (ImportError, AttributeError):  # pragma: no cover - another UP version
            self._dom_res = None

    def parse(self, problem_text: str) -> "up.model.Problem":
        if self._dom_res is None:  # pragma: no cover
            return self.reader.parse_problem_string(self.domain_text, problem_text)
        text = problem_text.replace("\t", " ").lower()
        res = self._parse_string(self.reader._pp_problem, text, parse_all=True)
        return self.reader._parse_problem(self._dom_res, self._dom, res, text)


@pytest.fixture(scope="module")
def reader() -> CachedReader:
    return CachedReader(resolve_domain("gsr").path)


@pytest.fixture(scope="module")
def validator():
    with ups.PlanValidator(name="sequential_plan_validator") as v:
        # the gsr domain is typed STRIPS, which the validator supports (test_validator_supports_gsr);
        # skipping the per-call check spares one computation of problem.kind, UP's slowest part here
        v.skip_checks = True
        yield v


def up_atoms(state) -> frozenset[tuple[str, ...]]:
    """The true fluents of a UP state as our atoms (UP stores only values that differ
    from the default, false, and chains a state to the one it was made from)."""
    values: dict = {}
    cur = state
    while cur is not None:
        for k, v in cur._values.items():
            values.setdefault(k, v)
        cur = cur._father
    return frozenset((fe.fluent().name, *(str(a.object().name) for a in fe.args))
                     for fe, v in values.items() if v.is_true())


class UPSide:
    """The UP problem of one compiled scene, with its simulator."""

    def __init__(self, problem: Problem, reader: CachedReader) -> None:
        self.problem = problem
        self.up = reader.parse(problem.to_pddl())
        self.sim = ups.SequentialSimulator(self.up, name="sequential_simulator")
        self.objects = {o.name: o for o in self.up.all_objects}

    def holds_all(self, state, atoms: frozenset[tuple[str, ...]]) -> bool:
        """Whether UP's public ``get_value`` says every atom in ``atoms`` is true in ``state``
        (a check on :func:`up_atoms`, which reads UP's internals)."""
        return all(state.get_value(self.up.fluent(a[0])(*(self.objects[x] for x in a[1:]))).is_true()
                   for a in atoms)

    def instance(self, action: str | None) -> tuple[str, ActionInstance | None]:
        """('ok', instance), ('placeholder', None), ('type', None) or ('none', None)."""
        if action is None:
            return "none", None
        name, *args = action.strip("()").split()
        if any(a.startswith("?") for a in args):
            return "placeholder", None
        act = self.up.action(name)
        try:
            return "ok", ActionInstance(act, [self.objects[a] for a in args])
        except UPTypeError:
            return "type", None

    def bindings(self, action: str) -> list[ActionInstance]:
        """Every instance UP accepts with the ``?`` placeholders of ``action`` bound."""
        name, *args = action.strip("()").split()
        act = self.up.action(name)
        pools = []
        for a, p in zip(args, act.parameters):
            if a.startswith("?"):
                pools.append([o for o in self.objects.values() if p.type.is_compatible(o.type)])
            else:
                o = self.objects[a]
                if not p.type.is_compatible(o.type):
                    return []
                pools.append([o])
        return [ActionInstance(act, combo) for combo in itertools.product(*pools)]


    def command_bindings(self, cmd: Command) -> list[ActionInstance]:
        """Every instance UP accepts of every schema a language command can mean, with the
        command's object in its place (and the named held object, if any, as ``?o``);
        the other arguments (the support, the guard, the held object) range freely."""
        target = self.problem.ids[cmd.args[0]]
        held = self.problem.ids[cmd.held] if cmd.held else None
        out: list[ActionInstance] = []
        for name, pos in VERB_SCHEMAS[cmd.verb]:
            act = self.up.action(name)
            pools = []
            for k, p in enumerate(act.parameters):
                fixed = target if k == pos else (held if k == 0 and held and pos != 0 else None)
                objs = [self.objects[fixed]] if fixed else list(self.objects.values())
                pools.append([o for o in objs if p.type.is_compatible(o.type)])
            out += [ActionInstance(act, combo) for combo in itertools.product(*pools)]
        return out


#: The schemas a language verb can ground to, with the position of the command's object.
VERB_SCHEMAS = {"pick": (("pick", 0), ("pick-out", 0)),
                "place_on": (("place-on-surface", 1), ("place-on", 1), ("place-on-box", 1)),
                "place_inside": (("place-inside", 1),), "open": (("open", 0),), "close": (("close", 0),),
                "turn_on": (("turn-on", 0),), "turn_off": (("turn-off", 0),)}


def _where(seed: int, j: int, i: int, text: str, rep) -> str:
    return (f"scene seed {seed}, plan {j}, step {i} {text!r}: ours valid={rep.valid} "
            f"error={rep.error.value if rep.error else None} action={rep.action}")


def as_ground_actions(problem: Problem, plan: list[str], seed: int) -> list[str]:
    """The plan with every step our verifier grounds fully written as its ground PDDL action, in
    upper or mixed case (PDDL is case-insensitive); the other steps unchanged."""
    v, state, out = Verifier(problem), problem.init, []
    rng = random.Random(seed)
    for text in plan:
        res = v.step(state, text)
        a = res.report.action
        out.append(text if a is None or "?" in a else a.upper() if rng.random() < 0.5 else a.title())
        state = res.state
    return out


def check_scene(seed: int, reader: CachedReader, validator, *, sizes: tuple[int, int] = (3, 16),
                length: int = PLAN_LENGTH, bundle=None, ground_actions: bool = False) -> None:
    """Compare ours and UP on the scene of ``seed`` (its size drawn from ``sizes``) and its plans.

    ``bundle`` is another domain (read by both sides); ``ground_actions`` rewrites each plan as
    upper/mixed-case ground PDDL actions first."""
    rng = random.Random(seed)
    graph = random_scene(seed, n_objects=rng.randint(*sizes))
    problem = compile_graph(graph, bundle or "gsr", goal=random_goal(graph, seed))
    side = UPSide(problem, reader)
    if seed < PARSE_CHECKS:
        plain = PDDLReader().parse_problem_string(reader.domain_text, problem.to_pddl())
        assert plain == side.up, f"scene seed {seed}: the cached domain parse differs from a plain parse"
    v = Verifier(problem)
    init_up = side.sim.get_initial_state()
    assert up_atoms(init_up) == v.initial, f"scene seed {seed}: initial states differ"
    STATS["scenes"] += 1
    for j in range(PLANS_PER_SCENE):
        plan = random_plan(problem, seed * 1000 + j, length, p_valid=(0.3, 0.6, 0.9)[j % 3])
        if ground_actions:
            plan = as_ground_actions(problem, plan, seed * 1000 + j)
            STATS["ground_action_steps"] += sum(1 for t in plan if t.startswith("("))
        report = v.verify(plan, mode="continue")
        state, seen = v.initial, set(v.initial)
        ups_ = init_up
        first_failure = None
        prefix: list[ActionInstance] = []
        failing: ActionInstance | None = None
        for i, text in enumerate(plan):
            res = v.step(state, text, index=i, seen=seen)
            rep = res.report
            assert (rep.valid, rep.action, rep.error) == (report.steps[i].valid, report.steps[i].action,
                                                          report.steps[i].error), \
                _where(seed, j, i, text, rep) + f"; verify() says {report.steps[i]}"
            kind, ai = side.instance(rep.action)
            STATS[f"steps_{kind}"] += 1
            where = _where(seed, j, i, text, rep)
            if ai is not None:
                applicable = side.sim.is_applicable(ups_, ai)
                assert applicable == rep.valid, where + f"; UP is_applicable={applicable}"
                STATS["applicable" if applicable else "inapplicable"] += 1
                if applicable:
                    ups_ = side.sim.apply(ups_, ai)
            elif kind == "placeholder":
                assert not rep.valid, where
                for b in side.bindings(rep.action):
                    STATS["placeholder_bindings"] += 1
                    assert not side.sim.is_applicable(ups_, b), where + f"; UP finds {b} applicable"
            else:
                assert not rep.valid, where
            cmd = v.parse(text).command
            if not rep.valid and rep.action is not None and isinstance(cmd, Command) and cmd.verb in VERB_SCHEMAS:
                # an invalid command is inapplicable under every grounding, not just the one we chose
                for b in side.command_bindings(cmd):
                    STATS["command_bindings"] += 1
                    assert not side.sim.is_applicable(ups_, b), where + f"; UP finds {b} applicable"
            if rep.valid and first_failure is None:
                assert ai is not None, where
                prefix.append(ai)
            elif not rep.valid and first_failure is None:
                first_failure, failing = i, ai
            if res.state is not state:
                seen |= res.state
            state = res.state
            assert up_atoms(ups_) == state, where + "; states differ: ours-UP " \
                f"{sorted(state - up_atoms(ups_))}, UP-ours {sorted(up_atoms(ups_) - state)}"
            up_goal = side.sim.is_goal(ups_)
            assert up_goal == rep.satisfied, where + f"; goal: ours {rep.satisfied}, UP {up_goal}"
        assert state == report.final_state
        assert side.holds_all(ups_, state), f"scene seed {seed}, plan {j}: UP's get_value disagrees with up_atoms"
        assert report.goal_satisfied == side.sim.is_goal(ups_) == holds(problem.goal, state)
        STATS["goal_true" if report.goal_satisfied else "goal_false"] += 1

        # the whole plan, as stop mode and VAL see it
        stop = v.verify(plan, mode="stop")
        assert stop.first_failure == first_failure == report.first_failure
        if first_failure is not None:
            assert not any(st.checked for st in stop.steps[first_failure + 1:])
        result = validator.validate(side.up, SequentialPlan(prefix))
        assert (result.status == ValidationResultStatus.VALID) == bool(stop.goal_satisfied), \
            f"scene seed {seed}, plan {j}: prefix of {len(prefix)} steps: UP {result.status.name}, " \
            f"ours goal_satisfied={stop.goal_satisfied}"
        assert up_atoms(result.trace[-1]) == stop.final_state
        STATS["validated_prefixes"] += 1
        if failing is not None:
            bad = validator.validate(side.up, SequentialPlan([*prefix, failing]))
            assert bad.status == ValidationResultStatus.INVALID, \
                f"scene seed {seed}, plan {j}: step {first_failure} fails for us, UP validates the prefix with it"
            assert bad.reason == FailedValidationReason.INAPPLICABLE_ACTION
            assert str(bad.inapplicable_action) == str(failing)
            STATS["validated_failures"] += 1


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(N_SCENES))
def test_against_unified_planning(seed: int, reader: CachedReader, validator) -> None:
    check_scene(seed, reader, validator)


@pytest.fixture(scope="module")
def delete_add(tmp_path_factory):
    """The gsr domain with every action also deleting each atom it adds: under PDDL's
    ``(state − delete) ∪ add`` (UP's and VAL's) the adds win, so states must not change."""
    from dataclasses import replace

    from gsr_sym.pddl.format import domain_to_pddl

    base = resolve_domain("gsr")
    dom = base.domain
    schemas = {n: replace(sc, delete=tuple(dict.fromkeys((*sc.delete, *sc.add)))) for n, sc in dom.schemas.items()}
    folder = tmp_path_factory.mktemp("delete-add")
    path = folder / "gsr-delete-add.pddl"
    path.write_text(domain_to_pddl(replace(dom, schemas=schemas)), encoding="utf-8")
    (folder / "gsr-delete-add.taxonomy.json").write_text(
        base.path.with_name("gsr.taxonomy.json").read_text(encoding="utf-8"), encoding="utf-8")
    bundle = resolve_domain(path)
    assert all(set(sc.add) <= set(sc.delete) for sc in bundle.domain.schemas.values())
    return bundle, CachedReader(path)


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(40))
def test_delete_and_add_of_one_atom_against_unified_planning(seed: int, delete_add, validator) -> None:
    bundle, reader = delete_add
    check_scene(10_000 + seed, reader, validator, bundle=bundle)


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(40))
def test_upper_case_ground_actions_against_unified_planning(seed: int, reader: CachedReader, validator) -> None:
    check_scene(20_000 + seed, reader, validator, ground_actions=True)


def test_validator_supports_gsr(reader: CachedReader) -> None:
    graph = random_scene(0, 16)
    kind = reader.parse(compile_graph(graph, "gsr").to_pddl()).kind
    with ups.PlanValidator(name="sequential_plan_validator") as v:
        assert v.supports(kind)


def test_coverage() -> None:
    """Runs last: the random plans exercised every kind of step (when all scenes ran)."""
    if STATS["scenes"] < N_SCENES:
        pytest.skip("not every scene ran")
    assert STATS["applicable"] > 3 * N_SCENES
    assert STATS["inapplicable"] > N_SCENES
    for kind in ("steps_placeholder", "steps_type", "steps_none", "placeholder_bindings", "command_bindings",
                 "validated_failures",
                 "goal_true", "goal_false"):
        assert STATS[kind] > 50, (kind, dict(STATS))
    print(dict(STATS))


def test_generator_is_deterministic() -> None:
    g1, g2 = random_scene(42, 20), random_scene(42, 20)
    assert g1 == g2 and g1.to_json() == g2.to_json()
    assert random_scene(43, 20) != g1
    assert len(g1.nodes) == 20
    p = compile_graph(g1, "gsr", goal=random_goal(g1, 42))
    assert random_goal(g1, 42) == random_goal(g2, 42)
    assert random_plan(p, 7, 30) == random_plan(p, 7, 30)
