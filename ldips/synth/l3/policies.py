"""Policy assembly: branches filled top to bottom, or a whole policy written from a header (LDIPS-L3).

Takes: the run's :class:`~ldips.synth.context.RunContext` (sketch, demonstrations,
options, budget, features) and, for a sketch with a policy, that policy.
Returns: the completed :class:`ldips.lang.nodes.Policy` and one
:class:`BranchReport` per branch (or per transition for a header alone).

* A sketch's branches are filled in order. A branch's examples are the
  rows that reach it — rows no earlier branch of the composed program
  fires on — positive where the demonstrated next action is the branch's
  action. Sketches whose only holes are thresholds, some named one shared
  by several branches, are solved jointly instead (one MaxSMT problem).
* From a header alone: one branch per demonstrated transition
  ``start == A && P: B``, the predicates found by :mod:`ldips.synth.l3.predicates`
  (guarded by a boolean input's value where every demonstrated switch had it),
  a start action's branches in the order that decides most of its rows;
  then, for start actions whose most common next action is not the
  global default, ``start == A: stay``; the default is the stay action
  covering the most rows.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, replace

import numpy as np

from ldips.lang import nodes as n
from ldips.lang.holes import Role, kind_of
from ldips.synth.l1.atoms import class_weights, fill_from, hole_spans, policy_problem
from ldips.synth.context import RunContext
from ldips.synth.fill import fill_condition
from ldips.synth.report import BranchReport, HeldOut, HoleFill, JointThresholds, SketchBranch, TransitionBranch
from ldips.data.demos import Demos
from ldips.lang.interp import values as eval_values
from ldips.errors import SynthesisError
from ldips.synth.l3.predicates import START_FLAG, Candidates, Config, Found, Learned, Solved, to_expr
from ldips.synth.l3.simplify import simplify, split
from ldips.lang.types import Bool
from ldips.data.folds import Tally, successors
from ldips.lang.pretty import expr as pretty_expr
from ldips.lang.source import Span
from ldips.synth.l1.solve import solve


# -- sketches with a policy -------------------------------------------------------------------
def fill_policy(policy: n.Policy, ctx: RunContext) -> tuple[n.Policy, list[BranchReport]]:
    if _shared_thresholds_only(policy, ctx):
        return fill_policy_jointly(policy, ctx)
    d = ctx.demos
    claimed = np.zeros(d.n, dtype=bool)
    filled: dict[n.HoleKey, n.Expr] = {}
    branches = []
    reports: list[BranchReport] = []
    ctx.budget.expect(len(policy.branches))
    for i, b in enumerate(policy.branches):
        reach = ~claimed
        want = (d.next == ctx.actions.index(b.action))[reach]
        ctx.budget.say(f"branch {i + 1} of {len(policy.branches)}: {b.action}")
        f = fill_condition(b.cond, reach, want, i, b.action, filled, ctx)
        got = f.searched
        ctx.budget.tick()
        filled.update(got.named)
        branches.append(replace(b, cond=got.cond))
        reports.append(SketchBranch(
            index=i, action=b.action, condition=pretty_expr(got.cond), layer=f.layer, positives=f.positives,
            negatives=f.negatives, correct=got.correct, total=f.weight, fills=got.fills, tried=got.tried,
            thresholds=got.thresholds))
        claimed |= eval_values(got.cond, d.inputs, d.start, ctx.actions)
    return replace(policy, branches=tuple(branches)), reports


def _shared_thresholds_only(policy: n.Policy, ctx: RunContext) -> bool:
    """Only ``?x`` holes, and some named one used by two branches."""
    holes = ctx.sketch.file.all_holes()
    if not holes or any(kind_of(h.kind).role is not Role.THRESHOLD for h in holes):
        return False
    owners: dict[n.HoleKey, set[int]] = {}
    for i, b in enumerate(policy.branches):
        for h in n.holes(b.cond):
            if h.name is not None:
                owners.setdefault(h.key, set()).add(i)
    return any(len(v) > 1 for v in owners.values())


def fill_policy_jointly(policy: n.Policy, ctx: RunContext) -> tuple[n.Policy, list[BranchReport]]:
    """All thresholds at once (MaxSMT): a named hole shared by several
    branches must take one value, so branches cannot be filled in turn.
    The condition solved is "the composed program decides this row as
    demonstrated", built from every branch's formula."""
    d = ctx.demos
    opt = ctx.options
    with ctx.budget.layer("L1"):
        problem = policy_problem(policy, ctx.actions, d, opt.balanced)
        sol = solve(problem, engine="z3" if opt.engine == "z3" else "auto",
                    timeout_ms=ctx.budget.solver_ms(opt.solver_timeout_ms))
    for note in sol.notes:
        ctx.diags.add("W501", d.name, message=note)
    spans: dict[n.HoleKey, Span] = {}
    for b in policy.branches:
        for k, s in hole_spans(b.cond).items():
            spans.setdefault(k, s)
    values, records = fill_from(sol, spans)
    branches = tuple(replace(b, cond=n.map_holes(b.cond, values)) for b in policy.branches)
    report = JointThresholds(positives=int(d.n), negatives=0, correct=sol.score, total=float(problem.weight.sum()),
                             fills=tuple(HoleFill.of(t) for t in records), tried=1, thresholds=records)
    return replace(policy, branches=branches), [report]


# -- a header alone ----------------------------------------------------------------------------
#: A split by a boolean input is kept only if the start action's held-out macro F1 rises by this much.
SPLIT_GAIN = 0.005


@dataclass(frozen=True)
class Mode:
    """The rows one chain of branches decides: a start action and, when the
    policy splits it, one value of a boolean input (``left`` / ``!left``)."""

    start: int
    flag: str | None = None
    value: bool = True

    def rows(self, d: Demos) -> np.ndarray:
        rows = d.start == self.start
        if self.flag is not None:
            rows = rows & (np.asarray(d.inputs[self.flag], dtype=bool) == self.value)
        return rows

    def condition(self, actions: tuple[str, ...]) -> n.Expr:
        start_is: n.Expr = n.Compare("==", n.Start(), n.Name(actions[self.start]))
        if self.flag is None:
            return start_is
        flag: n.Expr = n.Name(self.flag) if self.value else n.Not(n.Name(self.flag))
        return n.Logic("&&", start_is, flag)

    @property
    def label(self) -> str | None:
        return None if self.flag is None else (self.flag if self.value else f"!{self.flag}")


@dataclass(frozen=True, eq=False)
class _Branch:
    """One transition's branch while a policy is written."""

    mode: Mode
    action: int
    learned: Learned
    found: Found
    truth: np.ndarray  # bool over the mode's rows: where the branch's predicate holds
    rows: np.ndarray  # bool over the mode's rows: the rows reaching it
    borrowed: str | None = None  # "Inter -> Kick": whose condition it took


@dataclass(frozen=True, eq=False)
class _Chain:
    """A mode's branches in order, its stay action, and its held-out decisions (next-action codes)."""

    mode: Mode
    stay: int
    cands: Candidates | None
    branches: list[_Branch]
    held_out: np.ndarray  # int64 over the mode's rows


@dataclass(frozen=True, eq=False)
class Written:
    """A policy written from a header, with its cross-validated decisions when there were folds."""

    policy: n.Policy
    reports: list[BranchReport]
    held_out: np.ndarray | None  # next-action codes, every row decided by predicates not fitted to its episode


def _held(cv: Tally, learned: Learned, own: bool) -> HeldOut:
    """A branch's held-out figures; with its own predicate (not borrowed), the atoms
    Occam's choice took and the best larger predicate's held-out F1."""
    if not own:
        return HeldOut(cv.recall, int(cv.fp), cv.f1)
    return HeldOut(cv.recall, int(cv.fp), cv.f1, learned.solved.atoms, learned.larger_f1)


def write_policy(ctx: RunContext) -> Written:
    """LDIPS-L3 for a header alone: one branch per demonstrated transition of
    each mode (a start action, split by a boolean input where that decides
    the held-out rows clearly better)."""
    d = ctx.demos
    actions = ctx.actions
    starts = [s for s in range(len(actions)) if (d.start == s).any()]
    if not starts:
        raise SynthesisError("the demonstrations have no rows")
    flags = [name for name, typ in ctx.sketch.header.inputs if isinstance(typ, Bool) and name in d.inputs]
    splits = {s: [f for f in flags if ctx.folds is not None and _splits(d, s, f)] for s in starts}
    ctx.budget.expect(sum(1 + 2 * len(v) for s, v in splits.items() if _transitions(d, Mode(s))[1]))
    chains: list[_Chain] = []
    for s in starts:
        whole = _learn_mode(Mode(s), ctx)
        best, best_score = [whole], _macro_f1([whole], d)
        for f in splits[s] if whole.branches else ():
            sides = [_learn_mode(Mode(s, f, v), ctx) for v in (True, False)]
            score = _macro_f1(sides, d)
            if score > best_score + SPLIT_GAIN:
                best, best_score = sides, score
        chains += best
    chains = _borrow(chains, ctx, _pooled(chains, ctx))
    reports: list[BranchReport] = []
    for ch in chains:
        t_all = d.next[ch.mode.rows(d)]
        for b in ch.branches:
            t = t_all == b.action
            reach = b.rows
            cv = b.learned.cv
            # the branch's training figures with the asked weighting, whatever the search chose
            w = class_weights(t[reach], ctx.options.balanced)
            reports.append(TransitionBranch(
                index=len(reports), start=actions[ch.mode.start], action=actions[b.action],
                condition=pretty_expr(b.found.expr), positives=int((t & reach).sum()),
                negatives=int((~t & reach).sum()), correct=float(w[(b.truth == t)[reach]].sum()),
                total=float(w.sum()), tried=b.found.tried, thresholds=b.found.thresholds,
                held_out=None if cv is None else _held(cv, b.learned, b.borrowed is None),
                weights=b.learned.config.weights_name, depth=b.learned.config.depth, borrowed=b.borrowed,
                mode=ch.mode.label))
    # Global default: the stay action covering the most rows.
    cover: dict[int, int] = {}
    for ch in chains:
        cover[ch.stay] = cover.get(ch.stay, 0) + int(ch.mode.rows(d).sum())
    default = max(cover, key=lambda a: (cover[a], -a))
    branches = []
    for ch in chains:
        guard = ch.mode.condition(actions)
        for b in ch.branches:
            pred = b.found.expr
            cond = guard if pred == n.BoolLit(True) else n.Logic("&&", guard, pred)
            branches.append(n.Branch(cond, actions[b.action]))
    for ch in chains:
        if ch.stay != default:
            branches.append(n.Branch(ch.mode.condition(actions), actions[ch.stay]))
    if not branches:
        # Every row goes to one action; the language wants an `if`, so say
        # "always" plainly rather than inventing a condition.
        branches.append(n.Branch(n.BoolLit(True), actions[default]))
    held = None
    if ctx.folds is not None:
        held = np.empty(d.n, dtype=np.int64)
        for ch in chains:
            held[ch.mode.rows(d)] = ch.held_out
    learned = n.Policy(tuple(branches), actions[default])
    policy = simplify(learned, actions, d.inputs, d.start)
    per_start = Written(policy, placed(reports, learned, policy, actions), held)
    # The start-independent list costs about as much again as the per-start search (45% of a
    # kick header's L3 time, measured with cProfile), and the pooled conditions with the
    # simplification already write one condition for every start where one serves: asked only.
    if ctx.folds is None or len(starts) < 2 or not ctx.options.decision_list:
        return per_start
    listed = _decision_list(ctx)
    if listed is None or listed.held_out is None or held is None:
        return per_start
    return _structure(per_start, listed, ctx)


# -- a decision list that ignores the start action ------------------------------------------------
def _decision_list(ctx: RunContext) -> Written | None:
    """A policy whose conditions do not test ``start`` (a demonstrator who decides from
    the state alone): ordered one-vs-rest rules over every row, each action's rule
    learned on the rows the earlier rules leave, the action whose rule is purest on
    them first (a quick pass), the last action the default."""
    d = ctx.demos
    actions = ctx.actions
    present = [int(a) for a in np.unique(d.next)]
    if len(present) < 2:
        return None
    ctx.budget.say("a decision list over every start")
    c = ctx.candidates(np.ones(d.n, dtype=bool), [(d.next == a, np.ones(d.n)) for a in present])
    nxt = d.next[c.rows]
    remaining = np.ones(c.count, dtype=bool)
    held_left = np.ones(c.count, dtype=bool)
    held = np.full(c.count, -1, dtype=np.int64)
    left = list(present)
    branches: list[n.Branch] = []
    reports: list[BranchReport] = []
    while len(left) > 1 and not ctx.budget.expired():
        quick = {}
        for a in left:
            q = ctx.learn(c, remaining, nxt == a, quick=True).solved.truth & remaining
            quick[a] = Tally.of(q, (nxt == a) & remaining).f1
        a = max(left, key=lambda b: (round(quick[b], 9), -int((nxt == b).sum())))
        learned = ctx.learn(c, remaining, nxt == a)
        found = learned.found(c)
        truth = learned.solved.truth & remaining
        out = (learned.held_out if learned.held_out is not None else learned.solved.truth) & held_left
        held[out] = a
        held_left &= ~out
        left.remove(a)
        if found.expr == n.BoolLit(False):
            continue
        y = (nxt == a) & remaining
        cv = learned.cv
        reports.append(TransitionBranch(
            index=len(branches), start="*", action=actions[a], condition=pretty_expr(found.expr),
            positives=int(y.sum()), negatives=int((remaining & ~y).sum()),
            correct=float((truth == y)[remaining].sum()), total=float(remaining.sum()), tried=found.tried,
            thresholds=found.thresholds, held_out=None if cv is None else _held(cv, learned, True),
            weights=learned.config.weights_name, depth=learned.config.depth, mode="any start"))
        branches.append(n.Branch(found.expr, actions[a]))
        remaining &= ~learned.solved.truth
    default = left[0] if len(left) == 1 else max(left, key=lambda b: int((nxt == b).sum()))
    held[held < 0] = default
    if not branches:
        branches.append(n.Branch(n.BoolLit(True), actions[default]))
    learned_list = n.Policy(tuple(branches), actions[default])
    policy = simplify(learned_list, actions, d.inputs, d.start)
    full = np.empty(d.n, dtype=np.int64)
    full[c.rows] = held
    return Written(policy, placed(reports, learned_list, policy, actions), full)


def placed(reports: list[BranchReport], learned: n.Policy, written: n.Policy,
           actions: tuple[str, ...]) -> list[BranchReport]:
    """The reports (``reports[i]`` of ``learned.branches[i]``) with the branch of the
    simplified policy ``written`` that holds each one's condition: the branch with the same
    action whose condition holds a node of it (the simplifier keeps what it does not
    rewrite, by identity), one whose start tests admit the report's start first (a
    condition borrowed by two transitions is one object); None where it was folded away."""
    holder: dict[int, list[int]] = {}
    for j, b in enumerate(written.branches):
        for e in n.walk(b.cond):
            holder.setdefault(id(e), []).append(j)
    out: list[BranchReport] = []
    for r, b in zip(reports, learned.branches):
        if not isinstance(r, TransitionBranch):
            out.append(r)
            continue
        pred = split(b.cond, actions)[1]  # the guard `start == A` is one object per mode, shared
        hits = sorted({j for e in n.walk(pred) for j in holder.get(id(e), ())
                       if written.branches[j].action == b.action})
        if not hits:  # a predicate `true` (the start test alone) is rebuilt: found by its form
            hits = [j for j, w in enumerate(written.branches)
                    if w.action == b.action and split(w.cond, actions)[1] == pred]
        admits = [j for j in hits if r.start in split(written.branches[j].cond, actions)[0]]
        out.append(replace(r, branch=(admits or hits)[0] if hits else None))
    return out + reports[len(learned.branches):]


def _structure(a: Written, b: Written, ctx: RunContext) -> Written:
    """The better of two policies by how their held-out decisions find the
    demonstrated switches (pooled F1 of switches to each action, a switch a few rows
    early counting as found, :meth:`Tally.near`; per fold, so that the spread tells
    what "better" can mean); within one standard error of the better, the one with
    fewer atoms (Occam)."""
    d = ctx.demos
    assert ctx.folds is not None and a.held_out is not None and b.held_out is not None
    folds = np.unique(ctx.folds)
    after = successors(np.arange(d.n), d)

    def per_fold(held: np.ndarray) -> np.ndarray:
        out = []
        for f in folds:
            rows = ctx.folds == f
            tally = Tally()
            for k in range(len(ctx.actions)):
                away = d.start != k
                tally = tally + Tally.near((held == k) & away, (d.next == k) & away, rows & away, after)
            out.append(tally.f1)
        return np.array(out)

    scores = {}
    for w in (a, b):
        assert w.held_out is not None
        f1s = per_fold(w.held_out)
        scores[id(w)] = (float(f1s.mean()), float(f1s.std() / np.sqrt(len(folds))), _atoms(w.policy))
    best = max((a, b), key=lambda w: (scores[id(w)][0], -scores[id(w)][2]))
    bar = scores[id(best)][0] - scores[id(best)][1]
    near = [w for w in (a, b) if scores[id(w)][0] >= bar - 1e-12]
    return min(near, key=lambda w: (scores[id(w)][2], -scores[id(w)][0]))


def _atoms(p: n.Policy) -> int:
    """Comparisons and boolean tests in a policy's conditions (start tests excepted)."""
    count = 0
    for b in p.branches:
        for e in n.walk(b.cond):
            if isinstance(e, n.Compare) and e.op in n.CMP_OPS:
                count += 1
    return count


def _splits(d: Demos, s: int, flag: str) -> bool:
    """Does ``flag`` take both values on the rows of start action ``s``?"""
    v = np.asarray(d.inputs[flag], dtype=bool)[d.start == s]
    return bool(v.any() and not v.all())


def _transitions(d: Demos, mode: Mode) -> tuple[int, list[int]]:
    """A mode's stay action (its most common next action; ties: the earlier) and its other transitions, commonest first."""
    counts = np.bincount(d.next[mode.rows(d)], minlength=len(d.actions))
    stay = int(np.argmax(counts))
    return stay, [int(f) for f in np.argsort(-counts, kind="stable") if f != stay and counts[f] > 0]


def _learn_mode(mode: Mode, ctx: RunContext, fixed: dict[int, tuple[Found, np.ndarray, str]] | None = None,
                cands: Candidates | None = None) -> _Chain:
    d = ctx.demos
    rows = mode.rows(d)
    stay, others = _transitions(d, mode)
    if not others:
        return _Chain(mode, stay, None, [], np.full(int(rows.sum()), stay, dtype=np.int64))
    where = ctx.actions[mode.start] + (f" ({mode.label})" if mode.label else "")
    if cands is None:
        ctx.budget.say(f"{where}: short-listing features for {len(others)} transition(s)")
        cands = ctx.candidates(rows, [(d.next == f, np.ones(d.n)) for f in others])
    branches = _chain(mode, others, cands, stay, ctx, fixed)
    held = np.full(cands.count, stay, dtype=np.int64)
    for b in reversed(branches):
        held[b.learned.held_out if b.learned.held_out is not None else b.truth] = b.action
    if not fixed:
        ctx.budget.tick()
    return _Chain(mode, stay, cands, branches, held)


def _macro_f1(chains: list[_Chain], d: Demos) -> float:
    """Mean F1 over the next actions of the chains' rows, of their held-out decisions."""
    rows = np.zeros(d.n, dtype=bool)
    pred = np.zeros(d.n, dtype=np.int64)
    for ch in chains:
        r = ch.mode.rows(d)
        rows |= r
        pred[r] = ch.held_out
    nxt = d.next[rows]
    got = pred[rows]
    return float(np.mean([Tally.of(got == a, nxt == a).f1 for a in np.unique(nxt)]))


def _chain(mode: Mode, others: list[int], c: Candidates, stay: int, ctx: RunContext,
           fixed: dict[int, tuple[Found, np.ndarray, str]] | None = None) -> list[_Branch]:
    """A mode's branches: ordered (a quick pass), then each learned on the rows
    the earlier ones leave. ``fixed``: branches whose predicate is given
    (borrowed): action -> (found, its truth on the mode's rows, donor)."""
    d = ctx.demos
    nxt = d.next[c.rows]
    everything = np.ones(c.count, dtype=bool)
    order = list(others)
    if len(others) > 1:
        # A quick pass (small predicates, no folds) to order the branches.
        fires = {}
        for f in others:
            if fixed and f in fixed:
                fires[f] = fixed[f][1]
            else:
                fires[f] = ctx.learn(c, everything, nxt == f, quick=True).solved.truth
        order = best_order(stay, fires, nxt)
    claimed = np.zeros(c.count, dtype=bool)
    chain = []
    for f in order:
        reach = ~claimed
        if fixed and f in fixed:
            given, truth, donor = fixed[f]
            w = class_weights((nxt == f)[reach], ctx.options.balanced)
            found = Found(given.expr, float(w[(truth == (nxt == f))[reach]].sum()), 0, given.thresholds)
            # its decisions here are held-out ones: the donor never saw these rows
            learned = Learned(_solved_of(truth, nxt == f, reach), learn_config(ctx), 0,
                              Tally.near(truth, nxt == f, reach, c.after), truth)
            chain.append(_Branch(mode, f, learned, found, truth, reach, donor))
        else:
            ctx.budget.say(f"{ctx.actions[mode.start]}{f' ({mode.label})' if mode.label else ''} -> {ctx.actions[f]}")
            guard, inside = _guard(c, reach, nxt == f)
            learned = ctx.learn(c, reach & inside, nxt == f)
            found = learned.found(c)
            if guard is not None:
                expr = guard if found.expr == n.BoolLit(True) else n.Logic("&&", guard, found.expr)
                found = Found(expr, found.correct, found.tried, found.thresholds)
                held = None if learned.held_out is None else learned.held_out & inside
                learned = Learned(learned.solved, learned.config, learned.tried, learned.cv, held, learned.paths)
            chain.append(_Branch(mode, f, learned, found, learned.solved.truth & inside, reach))
        claimed |= chain[-1].truth & reach
    return chain


def _guard(c: Candidates, reach: np.ndarray, y: np.ndarray) -> tuple[n.Expr | None, np.ndarray]:
    """A switch is not carried into a context it was never demonstrated in:
    where every row switching (``y`` on ``reach``) has one value of a boolean
    input that takes both values on the rows reaching the branch, the branch
    is guarded by that value (``left && ...``). Returns (the guard, where it holds)."""
    inside = np.ones(c.count, dtype=bool)
    parts: list[n.Expr] = []
    switching = reach & y
    for i, name in enumerate(c.flag_names):
        v = c.flags[i]
        if name.startswith(START_FLAG) or not switching.any() or v[reach].all() or not v[reach].any():
            continue
        for value in (True, False):
            if np.all(v[switching] == value):
                parts.append(n.Name(name) if value else n.Not(n.Name(name)))
                inside &= v == value
    if not parts:
        return None, inside
    guard = parts[0]
    for p in parts[1:]:
        guard = n.Logic("&&", guard, p)
    return guard, inside


def learn_config(ctx: RunContext) -> Config:
    return Config(1.0 if ctx.options.balanced else 0.0, ctx.options.depth)


def _solved_of(truth: np.ndarray, y: np.ndarray, rows: np.ndarray) -> Solved:
    return Solved((), (), (), "borrowed", float((truth == y)[rows].sum()), truth)


@dataclass(frozen=True, eq=False)
class _Pooled:
    """One condition for switching to ``action``, learned on the rows of every start
    action but ``action`` itself: each switch to it, from whichever start, is an
    example (a transition with six examples learns from all its switch's)."""

    action: int
    cands: Candidates
    learned: Learned
    found: Found
    positives: int

    def on(self, rows: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """(training truth, held-out truth) on ``rows`` (global indices); None when some of them
        are not among the pooled rows (a branch that keeps its own start action)."""
        at = np.searchsorted(self.cands.rows, rows)
        if at.size and (at[-1] >= self.cands.rows.shape[0] or not np.array_equal(self.cands.rows[at], rows)):
            return None
        held = self.learned.held_out if self.learned.held_out is not None else self.learned.solved.truth
        return self.learned.solved.truth[at], held[at]


#: A branch with fewer switches than this of its own takes the pooled condition when the two
#: tie held out (the issue's social-navigation transition had 6)
FEW_EXAMPLES = 10


def _pooled(chains: list[_Chain], ctx: RunContext) -> dict[int, _Pooled]:
    """A pooled condition (:class:`_Pooled`) for each action switched to from two or
    more modes, or from one mode when other start actions exist to judge it on."""
    d = ctx.demos
    modes: dict[int, int] = {}
    for ch in chains:
        for b in ch.branches:
            modes[b.action] = modes.get(b.action, 0) + 1
    out: dict[int, _Pooled] = {}
    if ctx.folds is None:
        return out  # pooled conditions are judged on held-out rows only
    for action in sorted(modes):
        rows = d.start != action
        y = d.next == action
        if len(np.unique(d.start[rows])) < 2:
            continue
        ctx.budget.say(f"* -> {ctx.actions[action]}: one condition for every start")
        c = ctx.candidates(rows, [(y, np.ones(d.n))], starts=True)
        learned = ctx.learn(c, np.ones(c.count, dtype=bool), y[c.rows])
        out[action] = _Pooled(action, c, learned, learned.found(c), int((rows & y).sum()))
    return out


def _borrow(chains: list[_Chain], ctx: RunContext, pooled: dict[int, _Pooled] | None = None) -> list[_Chain]:
    """A transition borrows before it invents: where a condition learned for the
    same next action in another mode, from more examples, decides this
    transition's rows at least as well (its F1 there — honest, since it never
    saw them — against this branch's own cross-validated F1, or its training
    F1 without folds), it is used instead."""
    d = ctx.demos
    actions = ctx.actions
    out = []
    for ch in chains:
        if ch.cands is None:
            out.append(ch)
            continue
        c = ch.cands
        nxt = d.next[c.rows]
        env = {k: v[c.rows] for k, v in d.inputs.items()}
        start = d.start[c.rows]
        fixed: dict[int, tuple[Found, np.ndarray, str]] = {}
        for b in ch.branches:
            y = nxt == b.action
            mine = b.learned.cv if b.learned.cv is not None else Tally.near(b.truth, y, b.rows, c.after)
            rows_mine = int((y & b.rows).sum())
            best = None
            for ch2 in chains:
                if ch2 is ch or ch2.cands is None:
                    continue
                nxt2 = d.next[ch2.cands.rows]
                for b2 in ch2.branches:
                    # a donor learned the same switch from more examples (so two
                    # transitions never swap their conditions)
                    if b2.action != b.action or int(((nxt2 == b2.action) & b2.rows).sum()) <= rows_mine:
                        continue
                    truth = eval_values(b2.found.expr, env, start, actions)
                    score = Tally.near(truth, y, b.rows, c.after).f1
                    if score > 0 and score >= mine.f1 - 1e-12 and (best is None or score > best[0] + 1e-12):
                        best = (score, ch2, b2, truth)
            shared = (pooled or {}).get(b.action)
            seen = None if shared is None or shared.positives <= rows_mine else shared.on(c.rows)
            if seen is not None and shared is not None:
                truth, held = seen
                score = Tally.near(held, y, b.rows, c.after).f1
                # The pooled condition must do better held out than the branch's own and than
                # any one donor, except for a branch with too few examples of its own to say
                # (then a tie goes to the condition learned from every switch): two modes with
                # two dozen switches each and different thresholds keep their own.
                beats = score > mine.f1 + 1e-12 or (rows_mine < FEW_EXAMPLES and score >= mine.f1 - 1e-12)
                if score > 0 and beats and (best is None or score > best[0] + 1e-12):
                    fixed[b.action] = (shared.found, truth, f"* -> {actions[b.action]}")
                    continue
            if best is not None:
                _, ch2, b2, truth = best
                assert ch2.cands is not None
                expr, records = to_expr(ch2.cands, b2.learned.solved)
                label = actions[ch2.mode.start] + (f" ({ch2.mode.label})" if ch2.mode.label else "")
                fixed[b.action] = (Found(expr, 0.0, 0, records), truth, f"{label} -> {actions[b2.action]}")
        out.append(_learn_mode(ch.mode, ctx, fixed, c) if fixed else ch)
    return out


def best_order(stay: int, fires: dict[int, np.ndarray], nxt: np.ndarray) -> list[int]:
    """The order of a mode's branches that decides most of its rows
    (``fires``: action -> where its predicate holds, on the mode's rows)."""
    keys = list(fires)
    if len(keys) <= 1:
        return keys
    # Ties go to the order taking the rarer switches first: a rare switch has
    # the more particular condition, and once it has claimed its rows the
    # commoner branches after it need not exclude them.
    count = {f: int((nxt == f).sum()) for f in keys}
    perms = itertools.permutations(keys) if len(keys) <= 5 else [tuple(sorted(keys, key=lambda f: count[f]))]
    best, best_key = keys, None
    for perm in perms:
        out = np.full(nxt.shape[0], stay)
        for f in reversed(perm):
            out[fires[f]] = f
        key = (float((out == nxt).sum()), tuple(-count[f] for f in perm))
        if best_key is None or key > best_key:
            best, best_key = list(perm), key
    return best
