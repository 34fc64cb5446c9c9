"""The questions ``ldips verify`` asks of a program, and their answers.

Takes: a checked program, its :class:`~ldips.verify.domain.Domain`, the
properties to prove (``assert`` lines of the file and ``--assert`` texts,
checked against the header) and which checks to run.
Returns: :class:`Report` — one :class:`Answer` per property (*proved*, a
*counterexample* state, or *unknown* with the reason), per branch (*reachable*
with a witness state, or *dead* with what shadows it) and per pair of actions
(*possible* with a witness, or *never*), and the actions reachable from each
action over any number of decisions.

Every state Z3 finds is replayed through the evaluator (in doubles): a
counterexample is reported only when the evaluator agrees. A state on a
threshold's boundary, where rounding decides, is searched again with every
comparison at least a small margin from its boundary; a state the
over-approximation of ``angle`` admits but the evaluator refutes makes the
angle's sectors finer (64, 256, 1024) before the answer is *unknown*.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ldips.lang import nodes as n
from ldips.lang.checker import Checked
from ldips.lang.header import Header
from ldips.lang.scaled import assertion_written, expr_written
from ldips.lang.pretty import expr as pretty
from ldips.lang.thresholds import unit_text
from ldips.lang.types import Num, Vec
from ldips.verify.domain import Domain
from ldips.verify.encode import Encoder, Term, state_values

#: Answers that refute (exit 1), and those that leave the question open (exit 3).
REFUTED = ("counterexample", "dead")
OPEN = ("unknown",)
CHECKS = ("asserts", "branches", "transitions")
_SECTORS = (64, 256, 1024)
_MARGINS = (1e-6, 1e-9)

Value = float | tuple[float, float] | bool


@dataclass(frozen=True)
class Property:
    """An ``assert`` to prove: where it was written and what it says."""

    label: str  # "attacker.asp:14" or "--assert 1"
    decl: n.AssertDecl  # its numbers in SI (ldips.lang.scaled)
    file: str = ""
    written: n.AssertDecl | None = None  # as written, where its numbers are in declared units

    @property
    def text(self) -> str:
        from ldips.lang.pretty import decl

        return decl(self.written or self.decl)[len("assert "):]


@dataclass(frozen=True)
class State:
    """A concrete state: the inputs, the action executed (``start``), and what the
    evaluator decides there (``next``, by ``branch``: 0-based, ``len(branches)``: else)."""

    inputs: Mapping[str, Value]
    start: str
    next: str
    branch: int

    def text(self, header: Header) -> str:
        """``p_r = (0.1, -0.2) m, ok = true, start = Goto -> next = Kick``."""
        parts = []
        for name, typ in header.inputs:
            v = self.inputs[name]
            unit = unit_text(typ.dim) if isinstance(typ, (Num, Vec)) else ""
            unit = "" if unit in ("1", "?", "") else f" {unit}"
            if isinstance(v, tuple):
                parts.append(f"{name} = ({_num(v[0])}, {_num(v[1])}){unit}")
            elif isinstance(v, bool):
                parts.append(f"{name} = {'true' if v else 'false'}")
            else:
                parts.append(f"{name} = {_num(v)}{unit}")
        return ", ".join(parts + [f"start = {self.start} -> next = {self.next}"])

    def as_json(self) -> dict[str, object]:
        return {"inputs": {k: list(v) if isinstance(v, tuple) else v for k, v in self.inputs.items()},
                "start": self.start, "next": self.next, "branch": self.branch + 1}


def _num(x: float) -> str:
    return f"{x:.6g}"


@dataclass(frozen=True)
class Answer:
    kind: str  # "assert" | "branch" | "transition"
    label: str  # "--assert 1", "branch 2", "Goto -> Kick"
    text: str  # the property, the branch as written, the pair
    status: str  # proved | counterexample | unknown | reachable | dead | possible | never
    state: State | None = None
    detail: str = ""  # why unknown, what shadows a dead branch
    seconds: float = 0.0

    def as_json(self, header: Header) -> dict[str, object]:
        return {"kind": self.kind, "label": self.label, "text": self.text, "status": self.status,
                "state": None if self.state is None else self.state.as_json(),
                "state_text": None if self.state is None else self.state.text(header),
                "csv": None if self.state is None else states_csv(header, [self.state]),
                "detail": self.detail, "seconds": self.seconds}


@dataclass(frozen=True)
class Report:
    domain: Domain
    answers: tuple[Answer, ...]
    approximated: tuple[str, ...] = ()
    #: action -> the actions that can follow it after one or more decisions
    reachable: Mapping[str, tuple[str, ...]] = field(default_factory=dict)

    @property
    def exit_code(self) -> int:
        """0 every answer definite and nothing refuted; 1 a counterexample or a dead branch; 3 something unknown."""
        if any(a.status in REFUTED for a in self.answers):
            return 1
        if any(a.status in OPEN for a in self.answers):
            return 3
        return 0

    def states(self) -> list[tuple[Answer, State]]:
        return [(a, a.state) for a in self.answers if a.state is not None]


def states_csv(header: Header, states: Sequence[State], episodes: Sequence[int] | None = None) -> str:
    """States as demonstration rows (``start``, ``next`` as the program decides), which
    ``ldips eval PROGRAM.asp`` scores 1.0: the program decides there as stated."""
    from ldips.data.demos import to_csv

    rows = len(states)
    inputs = {}
    for name, typ in header.inputs:
        vals = [s.inputs[name] for s in states]
        inputs[name] = np.array(vals, dtype=bool if not isinstance(typ, (Num, Vec)) else np.float64).reshape(
            (rows, 2) if isinstance(typ, Vec) else (rows,))
    start = np.array([header.actions.index(s.start) for s in states], dtype=np.int64)
    nxt = np.array([header.actions.index(s.next) for s in states], dtype=np.int64)
    eps = np.array(list(episodes) if episodes is not None else range(rows), dtype=np.int64)
    return to_csv(header, start, nxt, inputs, eps, np.zeros(rows))


# -- replaying a state through the evaluator ---------------------------------------------------
def _env(header: Header, inputs: Mapping[str, Value]) -> dict[str, np.ndarray]:
    env = {}
    for name, typ in header.inputs:
        v = inputs[name]
        if isinstance(typ, Vec):
            env[name] = np.array([v], dtype=np.float64).reshape(1, 2)
        elif isinstance(typ, Num):
            env[name] = np.array([v], dtype=np.float64)
        else:
            env[name] = np.array([bool(v)])
    return env


def replay(checked: Checked, inputs: Mapping[str, Value], start: int) -> State:
    """What the evaluator decides in a state (the branch that fires and its action)."""
    from ldips.lang.interp import values

    policy = checked.file.policy
    assert policy is not None
    actions = checked.header.actions
    env = _env(checked.header, inputs)
    st = np.array([start], dtype=np.int64)
    with np.errstate(all="ignore"):
        fired = next((i for i, b in enumerate(policy.branches) if bool(values(b.cond, env, st, actions)[0])),
                     len(policy.branches))
    action = policy.branches[fired].action if fired < len(policy.branches) else policy.default
    return State(dict(inputs), actions[start], action, fired)


def holds(e: n.Expr, checked: Checked, state: State) -> bool:
    """An assert's condition in a state, by the evaluator (``next`` is the state's decision)."""
    from ldips.lang.interp import values

    actions = checked.header.actions
    match e:
        case n.Not(operand=o):
            return not holds(o, checked, state)
        case n.Logic(op=op, left=l, right=r):
            a, b = holds(l, checked, state), holds(r, checked, state)
            return (a and b) if op == "&&" else (a or b)
        case n.Compare(op=op, left=l, right=r) if op in n.EQ_OPS and isinstance(r, n.Name):
            who = state.start if isinstance(l, n.Start) else state.next
            return (who == r.name) == (op == "==")
        case _:
            env = _env(checked.header, state.inputs)
            with np.errstate(all="ignore"):
                return bool(values(e, env, np.array([actions.index(state.start)]), actions)[0])


def _refutes(prop: n.AssertDecl, checked: Checked, state: State) -> bool:
    premise = True if prop.premise is None else holds(prop.premise, checked, state)
    return premise and not holds(prop.conclusion, checked, state)


# -- asking Z3 ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Found:
    status: str  # "sat" | "unsat" | "unknown"
    state: State | None = None
    reason: str = ""


def _solver(enc: Encoder, timeout_ms: int) -> Any:
    s = enc.z3.SolverFor("QF_NRA", ctx=enc.ctx)
    s.set("timeout", int(timeout_ms))
    return s


def _check(enc: Encoder, goal: Sequence[Term], timeout_ms: int) -> tuple[str, Any, str]:
    z3 = enc.z3
    s = _solver(enc, timeout_ms)
    s.add(*enc.constraints)
    s.add(*goal)
    r = s.check()
    if r == z3.unsat:
        return "unsat", None, ""
    if r == z3.sat:
        return "sat", s.model(), ""
    return "unknown", None, _why(s.reason_unknown(), timeout_ms)


def _why(reason: str, timeout_ms: int) -> str:
    if "timeout" in reason or "canceled" in reason:
        return f"Z3 gave no answer within {timeout_ms / 1000:g} s (raise --timeout)"
    return f"Z3 cannot decide it ({reason})"


def _margins(enc: Encoder, model: Any, delta: float) -> list[Term]:
    """Every comparison on the side the model puts it, at least ``delta`` from its boundary."""
    z3 = enc.z3
    d = enc.real(delta)
    out = []
    for atom in enc.atoms:
        if not z3.is_true(model.eval(atom.finite, model_completion=True)):
            out.append(z3.Not(atom.finite))
            continue
        truth = {"<": atom.left < atom.right, ">": atom.left > atom.right,
                 "<=": atom.left <= atom.right, ">=": atom.left >= atom.right}[atom.op]
        is_true = z3.is_true(model.eval(truth, model_completion=True))
        below = atom.op in ("<", "<=")
        left_low = is_true == below  # the model has left below right
        out += [atom.finite, atom.left <= atom.right - d if left_low else atom.left >= atom.right + d]
    return out


def find(checked: Checked, domain: Domain, goal: Callable[[Encoder], list[Term]],
         accept: Callable[[State], bool], timeout_ms: int) -> _Found:
    """A state satisfying ``goal`` (built on a fresh encoder) that the evaluator
    ``accept``s, or proof that none exists, or the reason neither was found."""
    z3 = None
    last_reason = ""
    for sectors in _SECTORS:
        enc = Encoder(checked.header, domain, sectors=sectors)
        z3 = enc.z3
        terms = goal(enc)
        status, model, reason = _check(enc, terms, timeout_ms)
        if status != "sat":
            return _Found(status, None, reason)
        tries = [model]
        for delta in _MARGINS:
            status, robust, _ = _check(enc, terms + _margins(enc, model, delta), timeout_ms)
            if status == "sat":
                tries.append(robust)
        for m in tries:
            inputs, start = state_values(z3, m, enc)
            state = replay(checked, inputs, start)
            if accept(state):
                return _Found("sat", state)
        if not enc.approximated:
            last_reason = ("the state Z3 found over the reals lies on a threshold's boundary, where the "
                           "evaluator's double rounding decides otherwise, and none a little inside was found")
            break
        last_reason = (f"the states found rely on the over-approximation of {', '.join(sorted(enc.approximated))}"
                       + (f" ({sectors} angle sectors)" if "angle" in enc.approximated else "")
                       + " and the evaluator refutes them: the property may hold, but it is not proved")
        if "angle" not in enc.approximated:
            break  # only angle's approximation gets finer
    return _Found("unknown", None, last_reason)


# -- the checks ---------------------------------------------------------------------------------
def verify(checked: Checked, domain: Domain, properties: Sequence[Property] = (), *,
           checks: Sequence[str] = CHECKS, timeout_ms: int = 10_000) -> Report:
    """Answer every question of ``checks`` about the program ``checked``."""
    policy = checked.file.policy
    assert policy is not None, "verify takes programs"
    answers: list[Answer] = []
    if "asserts" in checks:
        answers += [_assertion(checked, domain, p, timeout_ms) for p in properties]
    if "branches" in checks:
        answers += _branches(checked, domain, policy, timeout_ms)
    reachable: dict[str, tuple[str, ...]] = {}
    if "transitions" in checks:
        pairs = _transitions(checked, domain, policy, timeout_ms)
        answers += pairs
        reachable = _closure(checked.header.actions, pairs)
    approximated = tuple(sorted({f for f in ("angle", "sin", "cos")
                                 if any(isinstance(x, n.Call) and x.func == f
                                        for c in policy.conditions() for x in n.walk(c))
                                 or any(isinstance(x, n.Call) and x.func == f for p in properties
                                        for side in (p.decl.premise, p.decl.conclusion) if side is not None
                                        for x in n.walk(side))}))
    return Report(domain, tuple(answers), approximated, reachable)


def _assertion(checked: Checked, domain: Domain, prop: Property, timeout_ms: int) -> Answer:
    policy = checked.file.policy
    assert policy is not None

    def goal(enc: Encoder) -> list[Term]:
        nxt = enc.decision(policy)
        out = [enc.z3.Not(enc.condition(prop.decl.conclusion, nxt))]
        if prop.decl.premise is not None:
            out.append(enc.condition(prop.decl.premise, nxt))
        return out

    t0 = time.perf_counter()
    found = find(checked, domain, goal, lambda s: _refutes(prop.decl, checked, s), timeout_ms)
    status = {"unsat": "proved", "sat": "counterexample", "unknown": "unknown"}[found.status]
    return Answer("assert", prop.label, prop.text, status, found.state, found.reason, time.perf_counter() - t0)


def _branches(checked: Checked, domain: Domain, policy: n.Policy, timeout_ms: int) -> list[Answer]:
    k = len(policy.branches)
    out = []
    for i in range(k + 1):
        def goal(enc: Encoder, i: int = i) -> list[Term]:
            conds = [enc.condition(b.cond) for b in policy.branches]
            return [enc.z3.Not(c) for c in conds[:i]] + ([conds[i]] if i < k else [])

        t0 = time.perf_counter()
        found = find(checked, domain, goal, _fires(i), timeout_ms)
        label = f"branch {i + 1}" if i < k else "else"
        action = policy.branches[i].action if i < k else policy.default
        text = (f"{'if' if i == 0 else 'elif'} {pretty(expr_written(policy.branches[i].cond, checked.header))}: "
                f"{action}" if i < k
                else f"else: {action}")
        if found.status == "sat":
            out.append(Answer("branch", label, text, "reachable", found.state, seconds=time.perf_counter() - t0))
        elif found.status == "unknown":
            out.append(Answer("branch", label, text, "unknown", None, found.reason, time.perf_counter() - t0))
        else:
            why = _shadow(checked, domain, policy, i, timeout_ms)
            out.append(Answer("branch", label, text, "dead", None, why, time.perf_counter() - t0))
    return out


def _fires(i: int) -> Callable[[State], bool]:
    return lambda state: state.branch == i


def _makes(start: str, nxt: str) -> Callable[[State], bool]:
    return lambda state: state.start == start and state.next == nxt


def _shadow(checked: Checked, domain: Domain, policy: n.Policy, i: int, timeout_ms: int) -> str:
    """Why branch ``i`` can never fire: its condition is unsatisfiable, one earlier
    branch covers it, or a (small) set of earlier branches does together."""
    k = len(policy.branches)
    enc = Encoder(checked.header, domain)
    z3 = enc.z3
    conds = [enc.condition(b.cond) for b in policy.branches]
    own = [conds[i]] if i < k else []
    if own and _check(enc, own, timeout_ms)[0] == "unsat":
        return "dead: its condition never holds" + (" in the input domain" if domain.ranges else "")
    for j in range(i):
        if _check(enc, own + [z3.Not(conds[j])], timeout_ms)[0] == "unsat":
            return f"dead: shadowed by branch {j + 1}"
    # A smallest set found by deletion: drop each earlier branch that is not needed.
    needed = list(range(i))
    for j in list(needed):
        trial = [m for m in needed if m != j]
        if _check(enc, own + [z3.Not(conds[m]) for m in trial], timeout_ms)[0] == "unsat":
            needed = trial
    names = ", ".join(str(j + 1) for j in needed)
    return f"dead: shadowed by branches {names} together"


def _transitions(checked: Checked, domain: Domain, policy: n.Policy, timeout_ms: int) -> list[Answer]:
    actions = checked.header.actions
    out = []
    for s in actions:
        for a in actions:
            def goal(enc: Encoder, s: str = s, a: str = a) -> list[Term]:
                return [enc.start == enc.code(s), enc.decision(policy) == enc.code(a)]

            t0 = time.perf_counter()
            found = find(checked, domain, goal, _makes(s, a), timeout_ms)
            status = {"sat": "possible", "unsat": "never", "unknown": "unknown"}[found.status]
            out.append(Answer("transition", f"{s} -> {a}", f"start == {s} && next == {a}", status, found.state,
                              found.reason, time.perf_counter() - t0))
    return out


def _closure(actions: tuple[str, ...], pairs: Sequence[Answer]) -> dict[str, tuple[str, ...]]:
    """Actions reachable from each action in one or more decisions (unknown pairs count as possible)."""
    step = {a: {p.label.split(" -> ")[1] for p in pairs if p.label.startswith(f"{a} -> ") and p.status != "never"}
            for a in actions}
    out = {}
    for a in actions:
        seen: set[str] = set()
        todo = list(step[a])
        while todo:
            b = todo.pop()
            if b not in seen:
                seen.add(b)
                todo += list(step[b])
        out[a] = tuple(x for x in actions if x in seen)
    return out


def properties_of(checked: Checked, filename: str) -> list[Property]:
    """The ``assert`` lines of the file, labelled by their place."""
    return [Property(f"{filename}:{a.span.line}", a, filename, assertion_written(a, checked.header))
            for a in checked.file.assertions]



# -- the report as text ---------------------------------------------------------------------------
def render_text(report: Report, checked: Checked, program: str, *, witnesses: bool = False) -> str:
    """``ldips verify``'s report: the domain, then each answer (counterexamples and
    branch witnesses with their state; ``witnesses``: every state), the transition
    table and the closing count."""
    header = checked.header
    lines = [f"ldips verify {program}", "domain:"]
    lines += [f"  {line}" for line in report.domain.lines(checked)]
    width = max([len(a.label) for a in report.answers] + [8])

    def row(a: Answer) -> list[str]:
        out = [f"  {a.status:<14} {a.label:<{width}}  {a.text}  ({a.seconds:.2f} s)"]
        if a.detail:
            out.append(f"  {'':<14} {'':<{width}}  {a.detail}")
        if a.state is not None and (witnesses or a.status == "counterexample" or a.kind == "branch"):
            what = "counterexample" if a.status == "counterexample" else "witness"
            out.append(f"  {'':<14} {'':<{width}}  {what}: {a.state.text(header)}")
        return out

    for kind, title in (("assert", "properties:"), ("branch", "branches:")):
        chosen = [a for a in report.answers if a.kind == kind]
        if chosen:
            lines.append(title)
            for a in chosen:
                lines += row(a)
    pairs = {a.label: a for a in report.answers if a.kind == "transition"}
    if pairs:
        actions = header.actions
        w = max(len(x) for x in (*actions, "start \\ next", "possible", "unknown"))
        lines.append("transitions (the next action after each start; never: no state in the domain decides it):")
        lines.append("  " + "  ".join(f"{x:<{w}}" for x in ("start \\ next", *actions)))
        for s in actions:
            lines.append("  " + "  ".join(f"{x:<{w}}" for x in (s, *(pairs[f'{s} -> {a}'].status for a in actions))))
        if witnesses:
            for a in pairs.values():
                lines += row(a)
        lines.append("  over several decisions: " + "; ".join(
            f"{s} -> {', '.join(r) if r else 'nothing'}" for s, r in report.reachable.items()))
        for a in pairs.values():
            if a.status == "unknown":
                lines.append(f"  {a.label}: unknown: {a.detail}")
    if report.approximated:
        lines.append(f"note: {', '.join(report.approximated)} over-approximated (sound): a proof holds for the "
                     "exact operator; a counterexample is reported only when the evaluator confirms it")
    counts = {s: sum(a.status == s for a in report.answers) for s in
              ("proved", "counterexample", "reachable", "dead", "possible", "never", "unknown")}
    said = ", ".join(f"{k} {s}" for s, k in counts.items() if k)
    lines.append(f"result: {said}; exit {report.exit_code}")
    return "\n".join(lines)


def report_json(report: Report, checked: Checked) -> dict[str, object]:
    header = checked.header
    return {
        "domain": report.domain.as_json(),
        "assertions": [a.as_json(header) for a in report.answers if a.kind == "assert"],
        "branches": [a.as_json(header) for a in report.answers if a.kind == "branch"],
        "transitions": [a.as_json(header) for a in report.answers if a.kind == "transition"],
        "reachable": {k: list(v) for k, v in report.reachable.items()},
        "approximated": list(report.approximated),
        "exit_code": report.exit_code,
    }
