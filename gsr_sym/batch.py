"""Many plans in one process: plan files given together, or a stream of plan objects (JSON Lines).

A harness that verifies model output by the thousand pays the interpreter's
start-up once instead of once per plan, and tasks that recur (the same scene and
goal under many plans) are compiled once (:func:`gsr_sym.plan_file.plan_from_dict`'s
cache) and verified by one :class:`~gsr_sym.verify.Verifier`, whose parse and
grounding memos then serve every plan on that task.

Each input gives exactly one output: a report, or an error object
``{"error": {"type", "message", "where", "exit_code"}}`` (both in
``docs/verify-report.schema.json``).  The exit status summarises all inputs:
2 when any input was bad, else 1 when any plan is invalid or misses its goal,
else 0.
"""

from __future__ import annotations

import gc
import json
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import IO, Any

from gsr_sym._io import loads_json, max_bytes, strict_decoder
from gsr_sym.compile import _beside_edge
from gsr_sym.errors import GsrError, InputError, PlanFormatError, shown
from gsr_sym.plan_file import MAX_STEPS, PlanFile, inline_key, load_plan, plan_from_dict
from gsr_sym.scene_graph import Edge
from gsr_sym.scene_graph import _node_to_dict as _node_dict
from gsr_sym.verify import PlanReport, Verifier

EXIT_OK, EXIT_FAIL, EXIT_INPUT = 0, 1, 2


@dataclass(frozen=True, slots=True)
class Outcome:
    """One input's result: a report (with its plan file) or the error it raised."""

    source: str
    plan: PlanFile | None
    report: PlanReport | None
    error: GsrError | None
    line: int | None = None  # the input line (JSON Lines streams)

    @property
    def exit_code(self) -> int:
        if self.error is not None:
            return self.error.exit_code
        assert self.report is not None
        return EXIT_OK if self.report.success else EXIT_FAIL


def error_object(exc: GsrError) -> dict[str, Any]:
    """The JSON form of an error (``verify --json`` prints it on exit 2)."""
    return {"error": {"type": type(exc).__name__, "message": exc.message, "where": exc.where,
                      "exit_code": exc.exit_code}}


def summary_exit(codes: Iterable[int]) -> int:
    """2 if any input was bad, else 1 if any plan failed, else 0."""
    worst = EXIT_OK
    for c in codes:
        worst = worse(worst, c)
    return worst


def worse(a: int, b: int) -> int:
    """The exit status summarising two: bad input (2) over failure (1) over success (0)."""
    return EXIT_INPUT if EXIT_INPUT in (a, b) else max(a, b)


class BatchVerifier:
    """Verifies plan files and plan objects, reusing compiled tasks and their verifiers."""

    def __init__(self, *, mode: str | None = None, max_steps: int = MAX_STEPS, max_bytes: int | None = None) -> None:
        self.mode = mode
        self.max_steps = max_steps
        self.max_bytes = max_bytes
        self._problems: dict = {}
        self._verifiers: dict[int, tuple[Any, Verifier]] = {}
        self._reader = _LineReader()

    def _verifier(self, pf: PlanFile) -> Verifier:
        key = id(pf.problem)
        hit = self._verifiers.get(key)
        if hit is None or hit[0] is not pf.problem:
            if len(self._verifiers) >= 256:
                self._verifiers.pop(next(iter(self._verifiers)))
            hit = self._verifiers[key] = (pf.problem, Verifier(pf.problem))
        return hit[1]

    def _run(self, source: str, read, line: int | None = None) -> Outcome:
        try:
            pf = read()
            report = self._verifier(pf).verify(pf.plan, mode=self.mode or pf.mode)
        except GsrError as exc:
            return Outcome(source, None, None, exc, line)
        return Outcome(source, pf, report, None, line)

    def file(self, path: str | Path) -> Outcome:
        """Verify one plan file."""
        return self._run(shown(str(path)), lambda: load_plan(path, max_steps=self.max_steps, max_bytes=self.max_bytes))

    def obj(self, data: Any, *, source: str, base: Path | None = None, line: int | None = None,
            scene_key: Any = None) -> Outcome:
        """Verify one plan object (already parsed JSON)."""
        return self._run(source, lambda: plan_from_dict(data, base=base, source=source, max_steps=self.max_steps,
                                                        max_bytes=self.max_bytes, cache=self._problems,
                                                        scene_key=scene_key), line)

    #: the cyclic collector's first threshold while a stream runs (CPython's default is 700): each
    #: plan allocates thousands of short-lived acyclic objects that reference counting frees, and at
    #: the default the collector's passes over them took a fifth of the time; restored afterwards
    GC_THRESHOLD = 50_000

    def jsonl(self, stream: IO[bytes], *, name: str = "<stdin>", base: Path | None = None) -> Iterator[Outcome]:
        """Verify every line of a JSON Lines stream, yielding as each line is done (blank lines skipped)."""
        old = gc.get_threshold()
        gc.set_threshold(max(old[0], self.GC_THRESHOLD), *old[1:])
        try:
            yield from self._jsonl(stream, name, base)
        finally:
            gc.set_threshold(*old)

    def _jsonl(self, stream: IO[bytes], name: str, base: Path | None) -> Iterator[Outcome]:
        reader = self._reader
        for number, line in _lines(stream, self.max_bytes if self.max_bytes is not None else max_bytes()):
            source = f"{name}:{number}"
            if isinstance(line, GsrError):
                yield Outcome(source, None, None, line, number)
                continue
            if not line.strip():
                continue
            fast = reader.read(line)
            if fast is not None:
                yield self.obj(fast[0], source=source, base=base, line=number, scene_key=fast[1])
                continue
            try:
                data = loads_json(line, where=source, error=PlanFormatError)
            except GsrError as exc:
                yield Outcome(source, None, None, exc, number)
                continue
            yield self.obj(data, source=source, base=base, line=number)


_WS = json.decoder.WHITESPACE.match  # JSON's whitespace, [ \t\n\r]*
_scanstring = json.decoder.scanstring


class _LineReader:
    """Reads a plan object's line with the strict parser's C scanner, taking an inline scene from
    a cache of recent scene texts: a harness streams the same scene under many plans, and the
    scene is most of the line.  A JSON object's text ends where its braces close, so a cached
    scene text that the line holds at the scene's position is the whole value there (it was
    checked when it was first parsed).  Anything unusual (not UTF-8, a duplicate top-level key,
    a value the strict hooks refuse, a syntax error) returns None, and the caller's full parse
    reports it as before.  Scenes under :data:`_PREFIX` characters are not cached (their parse is
    cheap); at most :data:`_SCENES` are kept, the oldest dropped first."""

    _PREFIX = 256
    _SCENES = 64

    def __init__(self) -> None:
        decoder, self._bad = strict_decoder()
        self._scan = decoder.scan_once
        #: the first _PREFIX characters of a scene text -> [(text, value, cache key)]
        self._scenes: dict[str, list[tuple[str, dict, Any]]] = {}
        self._order: list[tuple[str, str]] = []

    def read(self, line: bytes) -> tuple[dict, Any] | None:
        """(the plan object, its inline scene's cache key or None), or None: parse it the usual way."""
        try:
            return self._read(line.decode("utf-8"))
        except (ValueError, IndexError, StopIteration, RecursionError):  # JSONDecodeError is a ValueError
            return None

    def _read(self, s: str) -> tuple[dict, Any] | None:
        scan, bad = self._scan, self._bad
        bad[0] = False
        i = _WS(s, 0).end()
        if s[i] != "{":
            return None
        i = _WS(s, i + 1).end()
        out: dict[str, Any] = {}
        key = None
        while True:
            if s[i] != '"':
                return None
            k, i = _scanstring(s, i + 1, True)
            i = _WS(s, i).end()
            if s[i] != ":" or k in out:
                return None
            i = _WS(s, i + 1).end()
            if k == "scene" and s[i] == "{":
                v, i, key = self._scene(s, i)
            else:
                v, i = scan(s, i)
            out[k] = v
            i = _WS(s, i).end()
            if s[i] == ",":
                i = _WS(s, i + 1).end()
            elif s[i] == "}":
                break
            else:
                return None
        if _WS(s, i + 1).end() != len(s) or bad[0]:
            return None
        return out, key

    def _scene(self, s: str, i: int) -> tuple[dict, int, Any]:
        prefix = s[i:i + self._PREFIX]
        for text, value, key in self._scenes.get(prefix, ()):
            if s.startswith(text, i):
                return value, i + len(text), key
        value, j = self._scan(s, i)
        if self._bad[0] or j - i < self._PREFIX:
            return value, j, None
        text = s[i:j]
        key = inline_key(value)
        self._scenes.setdefault(prefix, []).insert(0, (text, value, key))
        self._order.append((prefix, text))
        if len(self._order) > self._SCENES:
            old_prefix, old_text = self._order.pop(0)
            bucket = self._scenes[old_prefix]
            bucket[:] = [e for e in bucket if e[0] is not old_text]
            if not bucket:
                del self._scenes[old_prefix]
        return value, j, key


def _lines(stream: IO[bytes], cap: int) -> Iterator[tuple[int, bytes | GsrError]]:
    """Numbered lines of at most ``cap`` bytes; a longer line becomes an error and is skipped whole."""
    number = 0
    while True:
        line = stream.readline(cap + 1)
        if not line:
            return
        number += 1
        if len(line) > cap and not line.endswith(b"\n"):
            while True:  # skip the rest of the oversized line without holding it
                rest = stream.readline(1 << 20)
                if not rest or rest.endswith(b"\n"):
                    break
            yield number, InputError(f"the line is longer than the limit of {cap} bytes "
                                     "(raise it with GSR_SYM_MAX_BYTES)", where=f"line {number}")
            continue
        yield number, line


def outcome_dict(o: Outcome, *, key: str | None = None, value: Any = None) -> dict[str, Any]:
    """An outcome as the JSON object ``verify --json`` prints (a report or an error object)."""
    head = {key: value} if key is not None else {}
    if o.error is not None:
        return {**head, **error_object(o.error)}
    assert o.report is not None and o.plan is not None
    return {**head, "name": o.plan.name, **o.report.to_dict()}


def dumps_line(obj: dict[str, Any]) -> str:
    return json.dumps(obj, separators=(",", ":")) + "\n"


_encode = json.JSONEncoder(separators=(",", ":")).encode
_string = json.encoder.encode_basestring_ascii  # what the encoder uses for str (C)


def _dump(x: Any) -> str:
    """JSON of one value, as ``json.dumps`` writes it; scalars without the encoder's per-call cost."""
    t = type(x)
    if t is str:
        return _string(x)
    if t is float:
        return float.__repr__(x) if x == x and x not in (float("inf"), float("-inf")) else _encode(x)
    if x is None:
        return "null"
    if t is bool:
        return "true" if x else "false"
    if t is int:
        return int.__repr__(x)
    return _encode(x)


class ReportWriter:
    """Writes outcomes as compact JSON lines, byte for byte what :func:`dumps_line` of
    :func:`outcome_dict` gives, but fast: steps are formatted directly, with the JSON of each ΔSG
    and of each final scene graph memoised, since the plans of one task repeat both."""

    def __init__(self, limit: int = 1 << 14, graphs: int = 512) -> None:
        self._deltas: dict[int, tuple] = {}
        self._ok: dict[int, tuple] = {}
        self._texts: dict[int, tuple] = {}
        self._limit = limit
        self._graph_limit = graphs
        self._nodes: dict[int, tuple] = {}

    def line(self, o: Outcome, *, key: str | None = None, value: Any = None) -> str:
        head = f"{_dump(key)}:{_dump(value)}," if key is not None else ""
        if o.error is not None:
            return "{" + head + _dump(error_object(o.error))[1:] + "\n"
        r, pf = o.report, o.plan
        assert r is not None and pf is not None
        p = r.problem
        steps = ",".join(self._step(s) for s in r.steps)
        return ("{" + head + f'"name":{_dump(pf.name)},"valid":{_b(r.valid)},'
                f'"goal_satisfied":{_dump(r.goal_satisfied)},"success":{_b(r.success)},'
                f'"progress":{_dump(r.progress)},"initial_progress":{_dump(r.initial_progress)},'
                f'"first_failure":{_dump(r.first_failure)},"ended":{_b(r.ended)},"mode":{_dump(r.mode)},'
                f'"goal":{_dump(p.goal_formula.text if p.goal_formula else None)},'
                f'"instruction":{_dump(p.instruction)},"steps":[{steps}],'
                f'"final_scene_graph":{self._graph(r)}' + "}\n")

    def _step(self, s) -> str:
        """One step's JSON (the keys in ``StepReport.to_dict``'s order).  Its ΔSG's JSON is
        memoised by identity: the verifier reuses one ΔSG object per ground action."""
        delta = s.delta
        if s.valid and s.message == "ok" and s.error is None and s.suggestion is None and not s.unmet:
            # a valid step's body but its index and progress, memoised by its ΔSG (the fast path
            # reuses one ΔSG, command and action object per ground action)
            ok = self._ok.get(id(delta))
            t, cmd, act = s.text, s.command, s.action
            if ok is None or ok[0] is not delta or ok[1] is not cmd or ok[2] is not act or ok[3] != t:
                ok = (delta, cmd, act, t, self._body(s))
                if len(self._ok) < self._limit * 4:
                    self._ok[id(delta)] = ok
            prog = s.progress
            return (f'{{"index":{s.index},{ok[4]}'
                    f'"progress":{float.__repr__(prog) if type(prog) is float else _dump(prog)},'
                    f'"satisfied":{"true" if s.satisfied else "false"}}}')
        prog = s.progress
        return (f'{{"index":{s.index},{self._body(s)}'
                f'"progress":{float.__repr__(prog) if type(prog) is float else _dump(prog)},'
                f'"satisfied":{"true" if s.satisfied else "false"}}}')

    def _body(self, s) -> str:
        """A step's JSON from "text" to "delta" (with the comma after it)."""
        delta = s.delta
        hit = self._deltas.get(id(delta))
        if hit is None or hit[0] is not delta:
            hit = (delta, _encode(delta.to_dict()))
            if len(self._deltas) < self._limit * 4:
                self._deltas[id(delta)] = hit
        err, t, cmd, act, sug = s.error, s.text, s.command, s.action, s.suggestion
        unmet = _encode([{"atom": u.atom, "sentence": u.sentence, "kind": u.kind.value} for u in s.unmet]) \
            if s.unmet else "[]"
        js = _string  # the C encoder json.dumps uses for text; _dump for anything else
        return (f'"text":{js(t) if type(t) is str else _dump(t)},'
                f'"command":{"null" if cmd is None else js(cmd)},"action":{"null" if act is None else js(act)},'
                f'"valid":{"true" if s.valid else "false"},"checked":{"true" if s.checked else "false"},'
                f'"error":{"null" if err is None else js(err.value)},"message":{js(s.message)},'
                f'"suggestion":{"null" if sug is None else js(sug)},"unmet":{unmet},"delta":{hit[1]},')

    def _graph(self, r: PlanReport) -> str:
        p = r.problem
        hit = self._texts.get(id(p))
        if hit is None or hit[0] is not p:
            if len(self._texts) >= self._graph_limit:
                self._texts.pop(next(iter(self._texts)))
            hit = self._texts[id(p)] = (p, _GraphText(p))
        gt = hit[1]
        if gt.checks < _SELF_CHECKS:  # the first graphs of a problem are also written the slow way
            slow = self._graph_json(r.final_graph)
            fast = gt(r.final_state)
            gt.checks += 1
            if fast != slow:  # a problem type whose to_graph does more: always the slow way
                gt.checks = _SELF_CHECKS
                gt.trusted = False
            return slow
        return gt(r.final_state) if gt.trusted else self._graph_json(r.final_graph)

    def _graph_json(self, g) -> str:
        """``json.dumps(g.to_dict())``, compact, from memoised node texts (most nodes of a final
        graph are the problem's own node objects, unchanged)."""
        memo = self._nodes
        parts = []
        for n in g.nodes:
            hit = memo.get(id(n))
            if hit is None or hit[0] is not n:
                hit = (n, _encode(_node_dict(n)))
                if len(memo) < self._limit:
                    memo[id(n)] = hit
            parts.append(hit[1])
        meta = f',"meta":{_encode(dict(g.meta))}' if g.meta else ""
        return _graph_text(parts, [_edge_json(e) for e in g.edges], g.holding, meta)


_SELF_CHECKS = 3


def _graph_text(nodes: list[str], edges: list[str], holding: str | None, meta: str) -> str:
    """A scene graph's compact JSON from its node and edge texts (``SceneGraph.to_dict``'s keys)."""
    return (f'{{"nodes":[{",".join(nodes)}],"edges":[{",".join(edges)}],"robot":{{"holding":{_dump(holding)}}}'
            f"{meta}}}")


def _edge_json(e) -> str:
    return f'{{"source":{_string(e.source)},"relation":{_string(e.relation)},"target":{_string(e.target)}}}'


class _GraphText:
    """The compact JSON of ``problem.to_graph(state).to_dict()`` written straight from a state
    of one problem (:meth:`gsr_sym.compile.Problem.to_graph`'s rules: the original graph's
    edges while their atom holds, beside edges while both ends are home, the state's other
    ontop/inside atoms sorted after them, node states from the fluents), with each node's
    text memoised per set of states.  :class:`ReportWriter` checks it against the slow way on
    a problem's first graphs and falls back for good on any difference."""

    def __init__(self, problem) -> None:
        from gsr_sym.compile import PREDICATE_STATES, SG_RELATIONS

        self.checks = 0
        self.trusted = True
        self.words = PREDICATE_STATES
        self.relations = SG_RELATIONS
        ids, home = problem.ids, problem._home
        self.names = problem.names
        self.edges: list[tuple] = []
        for e in problem.graph.edges:
            s, t = ids[e.source], ids[e.target]
            if e.relation == "beside":
                self.edges.append((True, (s, home.get(s), t, home.get(t)), _edge_json(e)))
            else:
                self.edges.append((False, (e.relation, s, t), _edge_json(e)))
        self.nodes = []
        for n in problem.graph.nodes:
            x = ids[n.id]
            self.nodes.append((x, n, problem.category(x).openable, {n.states: _encode(_node_dict(n))}))
        self.extra: dict[tuple, tuple] = {}
        self.pairs = "beside" in problem.domain.predicates
        g = problem.graph
        self.meta = f',"meta":{_encode(dict(g.meta))}' if g.meta else ""
        # the initial state, to write a state as its difference from it (:meth:`__call__`)
        init = self.init = frozenset(problem.init)
        self.edge_atoms = frozenset(data for is_beside, data, _ in self.edges if not is_beside)
        located0: dict[str, tuple] = {}
        self.counts: dict[str, dict[str, int]] = {}  # node -> state word -> atoms giving it, initially
        self.holding0 = None
        for a in init:
            p = a[0]
            if p in self.relations:
                located0[a[1]] = a
            elif p == "holding":
                self.holding0 = a[1]
            else:
                word = self.words.get(p)
                if word is not None:
                    c = self.counts.setdefault(a[1], {})
                    c[word] = c.get(word, 0) + 1
        self.located0 = located0
        self.extras0 = frozenset(a for a in located0.values() if a not in self.edge_atoms)
        self.index = {x: i for i, (x, *_rest) in enumerate(self.nodes)}
        self.node_texts0 = [self._node_text(i, self._states(x, self.counts.get(x, {})))
                            for i, (x, *_rest) in enumerate(self.nodes)]
        self.text0 = None if self.pairs else self._full(init)

    def _states(self, x: str, counts: dict[str, int]) -> frozenset:
        st = frozenset(w for w, c in counts.items() if c > 0)
        return st if self.nodes[self.index[x]][2] else st - _LID

    def _node_text(self, i: int, st: frozenset) -> str:
        _, n, _, memo = self.nodes[i]
        text = memo.get(st)
        if text is None:
            text = memo[st] = _encode(_node_dict(replace(n, states=st)))
        return text

    def _extra(self, a: tuple) -> tuple:
        hit = self.extra.get(a)
        if hit is None:
            names = self.names
            e = Edge(names[a[1]], a[0], names[a[2]])
            hit = self.extra[a] = ((e.source, e.relation, e.target), _edge_json(e))
        return hit

    def __call__(self, state) -> str:
        """The graph text of ``state``, from what differs from the initial state: the nodes whose
        states changed, the edges whose atoms or ends changed (a plan changes a few atoms of
        hundreds).  Each object is in at most one place (ontop/inside), as the domains keep it."""
        if self.pairs:
            return self._full(state)
        changed = state ^ self.init
        if not changed:
            return self.text0  # type: ignore[return-value]
        relations, words = self.relations, self.words
        moved: dict[str, tuple | None] = {}
        counts: dict[str, dict[str, int]] = {}
        holding = self.holding0
        added_loc = []
        removed_loc = []
        for a in changed:
            p = a[0]
            now = a in state
            if p in relations:
                if now:
                    moved[a[1]] = a
                    added_loc.append(a)
                else:
                    moved.setdefault(a[1], None)
                    removed_loc.append(a)
            elif p == "holding":
                if now:
                    holding = a[1]
                elif holding == a[1]:
                    holding = None
            else:
                word = words.get(p)
                if word is not None:
                    c = counts.get(a[1])
                    if c is None:
                        c = counts[a[1]] = dict(self.counts.get(a[1], {}))
                    c[word] = c.get(word, 0) + (1 if now else -1)
        if holding is not None and ("holding", holding) not in state:
            holding = None
        nodes = self.node_texts0
        if counts:
            nodes = list(nodes)
            for x, c in counts.items():
                i = self.index[x]
                nodes[i] = self._node_text(i, self._states(x, c))
        located0 = self.located0
        parts = []
        for is_beside, data, text in self.edges:
            if is_beside:
                s, hs, t, ht = data
                ls = moved[s] if s in moved else located0.get(s)
                lt = moved[t] if t in moved else located0.get(t)
                if ls == hs and lt == ht:
                    parts.append(text)
            elif data in state:
                parts.append(text)
        edge_atoms = self.edge_atoms
        extras = set(self.extras0)
        extras.difference_update(removed_loc)
        extras.update(a for a in added_loc if a not in edge_atoms)
        if extras:
            parts.extend(t for _, t in sorted(map(self._extra, extras), key=_first))
        return _graph_text(nodes, parts, None if holding is None else self.names[holding], self.meta)

    def _full(self, state) -> str:
        """The graph text of ``state`` read whole (the domains with beside pairs)."""
        names, words, relations = self.names, self.words, self.relations
        located: dict[str, tuple] = {}
        fluents: dict[str, set[str]] = {}
        holding = None
        for a in state:
            p = a[0]
            if p in relations:
                located[a[1]] = a
            elif p == "holding":
                holding = names[a[1]]
            else:
                word = words.get(p)
                if word is not None:
                    fluents.setdefault(a[1], set()).add(word)
        parts = []
        keep = set()
        for is_beside, data, text in self.edges:
            if is_beside:
                s, hs, t, ht = data
                if located.get(s) == hs and located.get(t) == ht:
                    parts.append(text)
            elif data in state:
                parts.append(text)
                keep.add(data)
        extra = [self._extra(a) for a in located.values() if a not in keep]
        extra.sort(key=_first)
        parts.extend(t for _, t in extra)
        if self.pairs:  # placed next to each other (household): to_graph's beside edges, after the rest
            pairs = sorted({_beside_edge(names[a[1]], names[a[2]]) for a in state if a[0] == "beside"})
            if pairs:
                have = set(parts)
                parts.extend(t for t in map(_edge_json, pairs) if t not in have)
        nodes = []
        for x, n, openable, memo in self.nodes:
            st = frozenset(fluents.get(x, ()))
            if not openable:
                st -= _LID
            text = memo.get(st)
            if text is None:
                text = memo[st] = _encode(_node_dict(replace(n, states=st)))
            nodes.append(text)
        return _graph_text(nodes, parts, holding, self.meta)


_LID = frozenset({"open", "closed"})


def _first(pair: tuple) -> Any:
    return pair[0]


def _b(x: bool) -> str:
    return "true" if x else "false"


__all__ = ["BatchVerifier", "Outcome", "ReportWriter", "error_object", "outcome_dict", "summary_exit"]
