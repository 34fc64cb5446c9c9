"""Predicate search (LDIPS-L3): a condition over features that decides a target.

Takes: a :class:`Candidates` table — the features (and boolean inputs) a
predicate may test, on the rows of one start action or one ``?b``,
short-listed from the :class:`~ldips.synth.l2.bank.FeatureBank` — the rows a
predicate decides, the value it should take on each (``target``), the
run's :class:`~ldips.synth.options.Options` and :class:`~ldips.synth.budget.Budget`,
and the episode folds (:mod:`ldips.data.folds`) when cross-validating.
Returns: :class:`Learned` — the predicate (``true``/``false``, one
comparison, or a disjunction of conjunctions of comparisons and boolean
inputs) with its thresholds' records, the weighted rows it decides as
wanted, the candidates it scored, the configuration chosen, and its
held-out decisions.

A rule learner's sequential covering, sized by held-out F1 so that noise
stays out of programs: how it grows and how big it gets is :func:`learn`'s.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import TYPE_CHECKING

import numpy as np

from ldips.lang import nodes as n
from ldips.synth.l1.atoms import Fitted, class_weights
from ldips.synth.budget import Budget
from ldips.data.demos import Demos
from ldips.lang.dims import Dim
from ldips.synth.l2.bank import FeatureBank, Goal
from ldips.synth.l2.frames import frame, invariant, probe
from ldips.lang.header import Header
from ldips.synth.options import Options
from ldips.synth.l1.cuts import SortedColumns, foil_gain
from ldips.synth.l1.logistic import logistic_boundaries
from ldips.synth.l1.solve import And, Atom, AtomIs, Fixed, Formula, Or, Problem, centre, solve
from ldips.lang.types import Bool, Num
from ldips.data.folds import Tally, lead_in, successors

if TYPE_CHECKING:
    from ldips.infra.executor import Executor

#: Atoms asked of the bank per goal when short-listing a start action's features.
SHORTLIST = 512
#: The name of a flag that is the test ``start == A`` (not an identifier: it cannot be an input's).
START_FLAG = "start=="
#: Weight multiplier of the rows a first atom should keep (conjunction seeds).
KEEP = 20.0
#: Candidate tables smaller than this (features x rows) grow their paths in
#: this process even when an executor is given: shipping the table to the
#: workers and back costs more than the search (measured: benchmarks/bench_scale_out.py).
PARALLEL_CELLS = 200_000


# -- what a predicate is built from ------------------------------------------------------------
@dataclass(frozen=True)
class Literal:
    """One atom: ``feature < x`` / ``feature > x`` (``cut``), or a boolean input / its negation."""

    cut: bool
    index: int  # into Candidates.exprs (cut) or Candidates.flag_names
    upper: bool  # cut: feature < x (False: >); flag: the input itself (False: its negation)


#: A disjunction of conjunctions of literals.
Shape = tuple[tuple[Literal, ...], ...]


@dataclass(frozen=True, eq=False)
class Candidates:
    """The features and boolean inputs a predicate may test, on ``rows`` (global row indices)."""

    rows: np.ndarray
    ids: np.ndarray  # the features' bank ids
    exprs: tuple[n.Expr, ...]
    dims: tuple[Dim, ...]
    sizes: np.ndarray
    depths: np.ndarray
    values: np.ndarray  # (features, len(rows))
    sorted: SortedColumns
    spread: np.ndarray  # per feature: the standard deviation of its finite values (margins)
    flag_names: tuple[str, ...]
    flags: np.ndarray  # bool (flags, len(rows))
    #: the scalar inputs on these rows (inputs, len(rows)): the terms' monotonicity is checked against them
    inputs: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    #: each row's next decision of the same episode among these rows (-1: none), for held-out judging
    after: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))

    @property
    def count(self) -> int:
        return int(self.rows.shape[0])

    @staticmethod
    def build(bank: FeatureBank | None, demos: Demos, header: Header, rows: np.ndarray,
              goals: Sequence[tuple[np.ndarray, np.ndarray]], k: int | None = SHORTLIST,
              starts: bool = False) -> Candidates:
        """Short-list the bank's features for ``goals`` (whole-table (want, weight)
        pairs, asked on ``rows``, a mask): the ``k`` best atoms of each goal with
        plain weights and with its positives weighted :data:`KEEP` times (the
        first atoms of conjunctions). ``k`` of None: every feature. ``starts``:
        the tests ``start == A`` (for each action A on the rows) are literals too,
        for a predicate over rows of several start actions."""
        idx = np.flatnonzero(rows)
        chosen: set[int] = set()
        if bank is not None and len(bank) and idx.size:
            for want, weight in goals:
                w = weight[idx]
                y = want[idx]
                for wv in (w, np.where(y, w * KEEP, w)):
                    if bank.complete and (k is None or k >= 2 * len(bank)):
                        chosen.update(range(len(bank)))
                        break
                    # A bank that grows deeper features per goal must be asked (k None: all it has for it).
                    goal = Goal(idx.astype(np.int64), y, wv.astype(np.float64))
                    chosen.update(a.feature_id for a in bank.best_atoms(goal, k if k is not None else 1 << 30))
        positions = frame(header, demos.inputs)
        if positions and bank is not None and chosen:
            # conditions on positions mean something only relative to each other (frames.py)
            base, moved = probe(demos.inputs, positions, idx)
            chosen = {i for i in chosen if invariant(bank.feature(i).expr, base, moved)}
        ids = np.array(bank.sort_ids(chosen) if bank is not None else [], dtype=np.int64)  # the bank's fixed order
        feats = [bank.feature(int(i)) for i in ids] if bank is not None else []
        values = (np.stack([bank.values(int(i), idx) for i in ids]) if bank is not None and feats
                  else np.zeros((0, idx.size)))
        values = np.ascontiguousarray(values, dtype=np.float64)
        flag_names = tuple(name for name, typ in header.inputs if isinstance(typ, Bool) and name in demos.inputs)
        columns = [np.asarray(demos.inputs[f], dtype=bool)[idx] for f in flag_names]
        if starts:
            present = np.unique(demos.start[idx])
            if len(present) > 1:
                flag_names += tuple(START_FLAG + demos.actions[int(a)] for a in present)
                columns += [demos.start[idx] == a for a in present]
        flags = np.stack(columns) if columns else np.zeros((0, idx.size), dtype=bool)
        scalars = [name for name, typ in header.inputs if isinstance(typ, Num) and name in demos.inputs]
        inputs = (np.stack([np.asarray(demos.inputs[k], dtype=np.float64)[idx] for k in scalars])
                  if scalars else np.zeros((0, idx.size)))
        return Candidates(idx, ids, tuple(f.expr for f in feats), tuple(f.dim for f in feats),
                          np.array([f.size for f in feats], dtype=np.int64),
                          np.array([f.depth for f in feats], dtype=np.int64),
                          values, SortedColumns(values), _spread(values), flag_names, flags, inputs,
                          successors(idx, demos))

    def truth(self, lit: Literal, x: float | None) -> np.ndarray:
        if not lit.cut:
            v = self.flags[lit.index]
            return v if lit.upper else ~v
        col = self.values[lit.index]
        with np.errstate(invalid="ignore"):
            r = col < x if lit.upper else col > x
        return r & np.isfinite(col)

    def expr(self, lit: Literal, x: float | None) -> tuple[n.Expr, n.Number | None]:
        if not lit.cut:
            flag = self.flag_names[lit.index]
            if flag.startswith(START_FLAG):
                test = n.Compare("==" if lit.upper else "!=", n.Start(), n.Name(flag[len(START_FLAG):]))
                return test, None
            name = n.Name(flag)
            return (name if lit.upper else n.Not(name)), None
        node = n.Number(float(x))  # type: ignore[arg-type]
        return n.Compare("<" if lit.upper else ">", self.exprs[lit.index], node), node


# -- a solved shape ------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Solved:
    """A shape with its thresholds (one per literal, None for boolean inputs), solved on training rows."""

    shape: Shape
    thresholds: tuple[float | None, ...]  # in reading order
    intervals: tuple[tuple[float, float] | None, ...]
    engine: str
    correct: float  # weighted training rows decided as wanted
    truth: np.ndarray  # bool over Candidates.rows

    @property
    def atoms(self) -> int:
        return sum(len(t) for t in self.shape)

    @property
    def literals(self) -> list[Literal]:
        return [lit for term in self.shape for lit in term]


def _constant(value: bool, c: Candidates, y: np.ndarray, w: np.ndarray, train: np.ndarray) -> Solved:
    truth = np.full(c.count, value)
    return Solved((((),) if value else ()), (), (), "none", float(w[train & (truth == y)].sum()), truth)


def _formula(c: Candidates, shape: Shape, cols: np.ndarray) -> tuple[Formula, list[Atom]]:
    """``shape`` as a :mod:`ldips.synth.l1.solve` formula over the rows ``cols``: a hole per cut literal."""
    atoms: list[Atom] = []
    terms: list[Formula] = []
    pos = 0
    for term in shape:
        parts: list[Formula] = []
        for lit in term:
            if lit.cut:
                atoms.append(Atom(("x", f"#p{pos}"), "<" if lit.upper else ">", c.values[lit.index][cols]))
                parts.append(AtomIs(len(atoms) - 1))
            else:
                parts.append(Fixed(c.truth(lit, None)[cols]))
            pos += 1
        f: Formula = parts[0] if parts else Fixed(np.ones(cols.size, dtype=bool))
        for p in parts[1:]:
            f = And(f, p)
        terms.append(f)
    formula: Formula = terms[0] if terms else Fixed(np.zeros(cols.size, dtype=bool))
    for t in terms[1:]:
        formula = Or(formula, t)
    return formula, atoms


def _truth(c: Candidates, shape: Shape, thresholds: Sequence[float | None]) -> np.ndarray:
    out = np.zeros(c.count, dtype=bool)
    pos = 0
    for term in shape:
        t = np.ones(c.count, dtype=bool)
        for lit in term:
            t &= c.truth(lit, thresholds[pos])
            pos += 1
        out |= t
    return out


def solve_shape(c: Candidates, shape: Shape, start: Sequence[float | None], y: np.ndarray, w: np.ndarray,
                train: np.ndarray, options: Options, budget: Budget, logistic: bool = False) -> Solved:
    """Thresholds of every atom of ``shape`` jointly, for the weighted rows of
    ``train`` decided as ``y``; atoms true wherever the rest of their term is
    dropped, terms true nowhere dropped; then centred (max margin) and rounded."""
    cols = np.flatnonzero(train)
    with budget.layer("L1"):
        formula, atoms = _formula(c, shape, cols)
        problem = Problem(formula, tuple(atoms), y[cols], w[cols])
        keys = [a.hole for a in atoms]
        seed = {}
        pos = 0
        for term in shape:
            for lit in term:
                if lit.cut and start[pos] is not None:
                    seed[("x", f"#p{pos}")] = float(start[pos])  # type: ignore[arg-type]
                pos += 1
        engine = "z3" if options.engine == "z3" else "fast"
        sol = solve(problem, engine=engine, timeout_ms=budget.solver_ms(options.solver_timeout_ms), centred=False,
                    start={k: v for k, v in seed.items() if k in keys})
        values: list[float | None] = []
        pos = 0
        for term in shape:
            for lit in term:
                values.append(sol.thresholds[("x", f"#p{pos}")] if lit.cut else None)
                pos += 1
        shape, values = _simplify(c, shape, values, train)
        formula, atoms = _formula(c, shape, cols)
        problem = Problem(formula, tuple(atoms), y[cols], w[cols])
        by_key = {}
        pos = 0
        for term in shape:
            for lit in term:
                if lit.cut:
                    by_key[("x", f"#p{pos}")] = values[pos]
                pos += 1
        thresholds, intervals = centre(problem, by_key) if by_key else ({}, {})  # type: ignore[arg-type]
        if problem.score(thresholds) < problem.score(by_key) - 1e-9:  # type: ignore[arg-type]
            thresholds, intervals = dict(by_key), {h: (v, v) for h, v in by_key.items()}
        if logistic:
            thresholds, intervals = logistic_boundaries(problem, thresholds, intervals)
        final: list[float | None] = []
        spans: list[tuple[float, float] | None] = []
        pos = 0
        for term in shape:
            for lit in term:
                key = ("x", f"#p{pos}")
                final.append(thresholds[key] if lit.cut else None)
                spans.append(intervals.get(key) if lit.cut else None)
                pos += 1
    truth = _truth(c, shape, final)
    return Solved(shape, tuple(final), tuple(spans), sol.engine, float(w[train & (truth == y)].sum()), truth)


def _simplify(c: Candidates, shape: Shape, values: list[float | None],
              train: np.ndarray) -> tuple[Shape, list[float | None]]:
    """Drop what decides no training row: an atom true wherever the rest of its
    term holds, a term true nowhere."""
    out_terms: list[tuple[Literal, ...]] = []
    out_values: list[float | None] = []
    pos = 0
    for term in shape:
        lits = list(term)
        vals = values[pos : pos + len(term)]
        pos += len(term)
        changed = True
        while changed and len(lits) > 1:
            changed = False
            for i in range(len(lits)):
                rest = np.ones(c.count, dtype=bool) & train
                for j, (lit, x) in enumerate(zip(lits, vals)):
                    if j != i:
                        rest &= c.truth(lit, x)
                if np.all(c.truth(lits[i], vals[i])[rest]):
                    del lits[i], vals[i]
                    changed = True
                    break
        t = train.copy()
        for lit, x in zip(lits, vals):
            t &= c.truth(lit, x)
        if not t.any():
            continue
        out_terms.append(tuple(lits))
        out_values += vals
    return tuple(out_terms), out_values


# -- growing a path -----------------------------------------------------------------------------
#: Class weightings compared by cross-validation: the exponent of
#: :func:`ldips.synth.l1.atoms.class_weights` — plain, between, balanced.
WEIGHTINGS = (0.0, 0.5, 1.0)
WEIGHTING_NAMES = {0.0: "plain", 0.5: "intermediate", 1.0: "balanced"}


@dataclass(frozen=True)
class Config:
    weighting: float  # the class-weight exponent (0 plain, 1 balanced)
    depth: int  # features up to this depth
    #: the rows just before each demonstrated switch (:func:`ldips.data.folds.lead_in`) weigh nothing:
    #: thresholds are placed between the clear "stay" rows and the switch, not hard against the switch
    early: bool = False
    #: thresholds at the maximum-likelihood boundary of a logistic switch probability where their rows
    #: overlap (:mod:`ldips.synth.l1.logistic`): for demonstrators who switch near a boundary, not on it
    logistic: bool = False

    @property
    def weights_name(self) -> str:
        name = WEIGHTING_NAMES.get(self.weighting, f"exponent {self.weighting:g}")
        return name + (", lead-in rows ignored" if self.early else "") + (", logistic boundaries" if self.logistic else "")


def ranked_literals(c: Candidates, pos: np.ndarray, neg: np.ndarray, allowed: np.ndarray,
                    used: Sequence[Literal], width: int = 1,
                    fold: np.ndarray | None = None) -> list[tuple[Literal, float | None, float]]:
    """Literals by FOIL gain over rows weighted ``pos``/``neg`` (best first; only
    positive gains): the ``width`` best, then — so that small and boolean
    atoms get a chance against large features that fit by accident — the best
    boolean input and the best feature of each depth not among them.

    Order among equal gains: boolean inputs, then smaller features, then the
    wider gap between the classes relative to the feature's spread, then the
    earlier feature. Returns (literal, threshold (None for an input), gain)."""
    p0, n0 = float(pos.sum()), float(neg.sum())
    if p0 <= 0:
        return []
    scored: list[tuple[tuple, Literal, float | None, float, int]] = []  # (key, literal, x, gain, depth)
    taken_flags = {lit.index for lit in used if not lit.cut}
    for i in range(len(c.flag_names)):
        if i in taken_flags:
            continue
        for upper in (True, False):
            t = c.flags[i] if upper else ~c.flags[i]
            tp, fp = float(pos[t].sum()), float(neg[t].sum())
            if tp <= 0:
                continue
            g = float(foil_gain(tp, fp, p0, n0))
            if g > 1e-12:
                scored.append(((-round(g, 9), 0, 0, 0.0, i, not upper), Literal(False, i, upper), None, g, 0))
    if len(c.exprs):
        # A term is monotone in each input: demonstrations show a switch the
        # moment a condition starts to hold, so the rows past it are never seen
        # in the old action, and a second bound closing an input from the other
        # side — the same feature, or another that moves against it — would only
        # fence in the switching rows. So: one bound per feature and term, and
        # no atom pulling an input the other way than the term's atoms so far.
        # Trends are measured on the rows the term still keeps: a feature may rise
        # with an input there and not over all rows (400 / x across x = 0).
        counted = (pos > 0) | (neg > 0)
        pull = np.zeros(c.inputs.shape[0], dtype=np.int64)
        trends: dict[int, np.ndarray] = {}
        for lit in used:
            if lit.cut:
                rho = _rank_correlations(c.values[lit.index][counted], c.inputs[:, counted])
                pull += np.array([_sign(r) for r in rho], dtype=np.int64) * (-1 if lit.upper else 1)
        pulled = np.flatnonzero(pull)
        if pulled.size:
            for k, rho in zip(pulled, c.sorted.correlations(counted, c.inputs[pulled])):
                trends[int(k)] = np.where(rho > MONOTONE, 1, np.where(rho < -MONOTONE, -1, 0))
        for upper in (True, False):
            gain, _tp, _fp, inc, exc = c.sorted.foil(pos, neg, upper)
            gain = np.where(allowed, gain, -np.inf)
            for lit in used:
                if lit.cut:
                    gain[lit.index] = -np.inf
            for i, trend in trends.items():
                mine = trend * (-1 if upper else 1)  # the way each candidate atom pulls input i
                gain = np.where(mine * np.sign(pull[i]) < 0, -np.inf, gain)
            # a few per depth suffice: the best of each, and the overall best `width`
            keep: set[int] = set()
            rounded = np.round(gain, 9)
            for d in np.unique(c.depths):
                at = np.flatnonzero((c.depths == d) & np.isfinite(gain) & (gain > 1e-12))
                if at.size:
                    top = rounded[at].max()
                    keep.update(int(j) for j in at[rounded[at] >= top][:64])
            order = np.argsort(-rounded, kind="stable")
            keep.update(int(j) for j in order[: 4 * width] if np.isfinite(gain[j]) and gain[j] > 1e-12)
            for j in keep:
                gap = abs(exc[j] - inc[j]) / c.spread[j] if np.isfinite(exc[j] - inc[j]) else 0.0
                # the middle of the gap; past the last row kept when every finite row is
                x = (inc[j] + exc[j]) / 2 if np.isfinite(exc[j]) else np.nextafter(inc[j], np.inf if upper else -np.inf)
                key = (-float(rounded[j]), 1, int(c.sizes[j]), -gap, int(j), not upper)
                scored.append((key, Literal(True, j, upper), float(x), float(gain[j]), int(c.depths[j])))
    scored.sort(key=lambda t: t[0])
    if fold is not None:
        scored = _cross_validated(c, scored, pos, neg, fold)
    out = scored[:width]
    chosen = {id(t) for t in out}
    firsts: dict[int, tuple] = {}
    for t in scored:
        firsts.setdefault(t[4], t)  # the best boolean input (depth 0) and the best of each depth
    for t in sorted(firsts.values(), key=lambda t: t[4]):
        if id(t) not in chosen:
            out.append(t)
            chosen.add(id(t))
    return [(lit, x, g) for _, lit, x, g, _ in out]


#: Literals (by FOIL gain on the training rows) whose held-out decisions are compared.
CV_LITERALS = 32


def _cross_validated(c: Candidates, scored: list, pos: np.ndarray, neg: np.ndarray, fold: np.ndarray) -> list:
    """``scored`` (sorted by training gain) re-ranked by how each literal decides rows
    it was not cut on: per fold, the literal's FOIL-best cut on the other folds'
    rows, and its FOIL gain on the fold's own rows with that cut, summed over the
    folds. Among literals within one standard error of the best sum (the spread of
    the folds' gains), the simplest comes first (Occam: lower depth, fewer inputs,
    smaller), then the higher training gain; the rest by held-out gain. Only the
    :data:`CV_LITERALS` best by training gain are re-ranked; unchanged where the
    counted rows span fewer than two folds."""
    counted = (pos > 0) | (neg > 0)
    folds = np.unique(fold[counted])
    if len(folds) < 2 or not scored:
        return scored
    head, tail = scored[:CV_LITERALS], scored[CV_LITERALS:]
    rows = np.flatnonzero(counted)
    fr = fold[rows]
    p_w, n_w = pos[rows], neg[rows]
    held = np.stack([fr == f for f in folds])  # (folds, rows)
    truth = np.zeros((len(head), len(folds), len(rows)), dtype=bool)
    cuts = [i for i, t in enumerate(head) if t[1].cut]
    if cuts:
        lits = [head[i][1] for i in cuts]
        v = c.values[np.array([lit.index for lit in lits])][:, rows]
        sign = np.array([1.0 if lit.upper else -1.0 for lit in lits])[:, None]
        truth[np.array(cuts)] = _held_out_cuts(v * sign, p_w, n_w, held)
    for i, t in enumerate(head):
        if not t[1].cut:
            truth[i] = c.truth(t[1], None)[rows][None, :]
    inside = truth & held[None, :, :]
    tp = inside @ p_w  # (literals, folds)
    fp = inside @ n_w
    hp, hn = held @ p_w, held @ n_w  # the folds' own positive and negative weight
    with np.errstate(divide="ignore", invalid="ignore"):
        gains = tp * (np.log((tp + 1.0) / (tp + fp + 2.0)) - np.log((hp + 1.0) / (hp + hn + 2.0))[None, :])
    gains = np.where(tp > 0, gains, 0.0)
    total = gains.sum(axis=1)
    se = gains.std(axis=1) * math.sqrt(len(folds))
    best = int(np.lexsort((se, -total))[0])
    bar = total[best] - se[best]
    near = [i for i in range(len(head)) if total[i] >= bar - 1e-12]
    rest = [i for i in range(len(head)) if total[i] < bar - 1e-12]
    near.sort(key=lambda i: (_complexity(c, head[i][1]), i))
    rest.sort(key=lambda i: (-round(float(total[i]), 9), i))
    return [head[i] for i in near + rest] + tail


def _held_out_cuts(key: np.ndarray, pos: np.ndarray, neg: np.ndarray, held: np.ndarray) -> np.ndarray:
    """Per feature (rows of ``key``, each oriented so that its literal holds below the
    cut) and fold (rows of ``held``): where the literal holds with the FOIL-best cut
    on the other folds' rows, bool (features, folds, rows); non-finite values never hold."""
    m, k = key.shape
    finite = np.isfinite(key)
    key = np.where(finite, key, np.inf)
    order = np.argsort(key, axis=1, kind="stable")
    sv = np.take_along_axis(key, order, axis=1)
    fc = finite.sum(axis=1)
    ok = np.zeros((m, k + 1), dtype=bool)
    ok[:, 1:] = np.arange(1, k + 1)[None, :] <= fc[:, None]
    if k > 1:
        ok[:, 1:k] &= sv[:, 1:] != sv[:, :-1]
    rank = np.empty_like(order)
    np.put_along_axis(rank, order, np.arange(k)[None, :].repeat(m, axis=0), axis=1)
    out = np.zeros((m, held.shape[0], k), dtype=bool)
    pos_o, neg_o = pos[order], neg[order]
    for i in range(held.shape[0]):
        train = ~held[i][order]
        tp = np.zeros((m, k + 1))
        fp = np.zeros((m, k + 1))
        np.cumsum(np.where(train, pos_o, 0.0), axis=1, out=tp[:, 1:])
        np.cumsum(np.where(train, neg_o, 0.0), axis=1, out=fp[:, 1:])
        p0, n0 = tp[:, -1:], fp[:, -1:]
        with np.errstate(divide="ignore", invalid="ignore"):
            gain = tp * (np.log((tp + 1.0) / (tp + fp + 2.0)) - np.log((p0 + 1.0) / (p0 + n0 + 2.0)))
        gain[~ok | (tp <= 0)] = -np.inf
        cut = np.argmax(gain, axis=1)
        valid = np.isfinite(gain[np.arange(m), cut])
        out[:, i, :] = (rank < cut[:, None]) & finite & valid[:, None]
    return out


def _complexity(c: Candidates, lit: Literal) -> tuple[int, int, int]:
    """(depth, inputs, size) of a literal's feature; boolean inputs are the simplest."""
    if not lit.cut:
        return (0, 1, 1)
    e = c.exprs[lit.index]
    names = {x.name for x in n.walk(e) if isinstance(x, n.Name)}
    return (int(c.depths[lit.index]), len(names), int(c.sizes[lit.index]))


def best_literal(c: Candidates, pos: np.ndarray, neg: np.ndarray, allowed: np.ndarray,
                 used: Sequence[Literal], fold: np.ndarray | None = None) -> tuple[Literal, float | None, float] | None:
    """The literal with the best FOIL gain (see :func:`ranked_literals`)."""
    ranked = ranked_literals(c, pos, neg, allowed, used, 1, fold)
    return ranked[0] if ranked else None


def literal_size(c: Candidates, lit: Literal) -> int:
    return int(c.sizes[lit.index]) if lit.cut else 1


def _grow_term(c: Candidates, first: tuple[Literal, float | None], pos: np.ndarray, neg: np.ndarray,
               open_rows: np.ndarray, allowed: np.ndarray, room: int,
               fold: np.ndarray | None = None) -> tuple[list[Literal], list[float | None]]:
    """A conjunction from its first literal: FOIL-best literals on the rows it
    still keeps, until it keeps no row it should not, nothing gains, or ``room`` is used."""
    lit, x = first
    term, xs = [lit], [x]
    live = open_rows & c.truth(lit, x)
    while len(term) < room and (neg * live).sum() > 0:
        found = best_literal(c, pos * live, neg * live, allowed, term, fold)
        if found is None:
            break
        lit, x, _ = found
        term.append(lit)
        xs.append(x)
        live &= c.truth(lit, x)
    return term, xs


def grow(c: Candidates, train: np.ndarray, y: np.ndarray, w: np.ndarray, config: Config, max_atoms: int,
         options: Options, budget: Budget, fold: np.ndarray | None = None) -> list[Solved]:
    """The path: the predicate after each atom added (see the module docstring).

    Each term is chosen among terms grown from several first literals
    (:func:`ranked_literals`, ``options.beam`` of them by gain plus the best
    boolean input and the best feature of each depth): the one deciding most
    training rows as wanted, and among those within ``min_gain`` of the best,
    the smallest (Occam: a large feature that fits by accident loses to a
    boolean input and a small feature that fit as well)."""
    allowed = c.depths <= config.depth
    path: list[Solved] = []
    terms: list[tuple[Literal, ...]] = []
    covered = np.zeros(c.count, dtype=bool)
    total = float(w[train].sum())
    goal = options.goal * total - 1e-9
    tolerance = options.min_gain * total
    atoms = 0
    last: list[float | None] = []
    while atoms < max_atoms and not budget.expired():
        open_rows = train & ~covered
        pos = np.where(open_rows & y, w, 0.0)
        neg = np.where(open_rows & ~y, w, 0.0)
        if pos.sum() <= 0:
            break
        grown = []
        for order, (lit, x, _g) in enumerate(ranked_literals(c, pos, neg, allowed, (), max(1, options.beam), fold)):
            if budget.expired():
                break
            term, xs = _grow_term(c, (lit, x), pos, neg, open_rows, allowed, max_atoms - atoms, fold)
            kept = _truth(c, (tuple(term),), xs)
            value = float(w[train & ((covered | kept) == y)].sum())
            grown.append((value, sum(literal_size(c, t) for t in term), order, term, xs, kept))
        if not grown:
            break
        top = max(g[0] for g in grown)
        value, _size, _order, term, xs, kept = min((g for g in grown if g[0] >= top - tolerance),
                                                   key=lambda g: (g[1], -g[0], g[2]))
        done = False
        for k in range(1, len(term) + 1):
            shape = (*terms, tuple(term[:k]))
            start = (last + [None] * len(shape))[: sum(len(t) for t in shape)]
            start[-1] = xs[k - 1]
            step = solve_shape(c, shape, start, y, w, train, options, budget, config.logistic)
            path.append(step)
            atoms += 1
            last = _aligned(step, shape)
            if step.correct >= goal:
                done = True
                break
        if done:
            break
        terms.append(tuple(term))
        if not (kept & open_rows & y).any():
            break
        covered |= kept & train
    return path


def _aligned(step: Solved, shape: Shape) -> list[float | None]:
    """The solved thresholds placed on ``shape``'s literals (simplification may have dropped some)."""
    solved: dict[Literal, float | None] = {}
    pos = 0
    for term in step.shape:
        for lit in term:
            solved.setdefault(lit, step.thresholds[pos])
            pos += 1
    return [solved.get(lit) for term in shape for lit in term]


# -- choosing among paths ------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Learned:
    """A branch's predicate, how it was chosen, and its held-out decisions."""

    solved: Solved
    config: Config
    tried: int
    #: held-out F1 and decisions of the chosen configuration and size (None without folds)
    cv: Tally | None = None
    held_out: np.ndarray | None = None  # bool over Candidates.rows: each row decided by a predicate not fitted to it
    paths: int = 0
    #: Occam's choice: the held-out F1 of the best choice with more atoms than the chosen
    #: (None: none was judged), for the summary and --report
    larger_f1: float | None = None

    def found(self, c: Candidates) -> Found:
        expr, records = to_expr(c, self.solved)
        return Found(expr, self.solved.correct, self.tried, records)


@dataclass(frozen=True)
class Found:
    expr: n.Expr
    correct: float  # weighted rows decided as wanted
    tried: int  # candidates scored
    thresholds: tuple[Fitted, ...] = ()


def to_expr(c: Candidates, s: Solved) -> tuple[n.Expr, tuple[Fitted, ...]]:
    """The predicate as a tree, and its thresholds' records."""
    if not s.shape:
        return n.BoolLit(False), ()
    records: list[Fitted] = []
    terms: list[n.Expr] = []
    pos = 0
    for term in s.shape:
        parts = []
        for lit in term:
            e, node = c.expr(lit, s.thresholds[pos])
            if node is not None:
                records.append(Fitted(node=node, interval=s.intervals[pos], engine=s.engine))
            parts.append(e)
            pos += 1
        if not parts:
            return n.BoolLit(True), ()
        t = parts[0]
        for p in parts[1:]:
            t = n.Logic("&&", t, p)
        terms.append(t)
    out = terms[0]
    for t in terms[1:]:
        out = n.Logic("||", out, t)
    return out, tuple(records)


def _asked(options: Options) -> Config:
    return Config(1.0 if options.balanced else 0.0, options.depth)


def learn(c: Candidates, branch: np.ndarray, target: np.ndarray, options: Options, budget: Budget,
          fold: np.ndarray | None = None, quick: bool = False, executor: Executor | None = None) -> Learned:
    """The predicate for ``target`` on the ``branch`` rows (both bool over
    ``c.rows``); ``fold`` (fold number per candidate row) cross-validates.
    ``executor``: who grows the folds' paths (None: this process); the
    result is the same whoever grows them.

    How a predicate grows (a rule learner's *sequential covering*): a term —
    a conjunction — starts empty and takes, one at a time, the comparison or
    boolean input with the best FOIL gain on the rows it still keeps (towards
    precision, without giving up coverage); when it keeps no row it should
    not, or nothing improves it, the positives it covers are set aside and the
    next term starts; the predicate is the disjunction of its terms. After
    every atom the thresholds of all atoms so far are re-solved jointly for
    the objective (weighted rows decided as wanted): exactly up to three atoms
    of one connective (:mod:`ldips.synth.l1.solve`), by coordinate-wise exact updates
    beyond, Z3 when ``--engine z3``. Each atom added is one step of a *path*.

    How big it gets: with folds, the same path is grown on each fold's other
    episodes and every step judged on the fold's own rows (pooled F1 of the
    transition: hits against misses and false alarms, a switch predicted a few
    decisions early counting as found, :meth:`ldips.data.folds.Tally.near`), for class weights
    plain, balanced and in between, then for the best of them with features
    up to ``depth - 1``; the configuration and step with the best held-out F1
    are taken (ties: fewer atoms, plainer, shallower) from the path grown on
    all rows. Without folds,
    a larger predicate is kept only if it decides clearly more rows correctly
    (``min_gain`` of the rows it is about: twice the rarer side's, so that a
    rare switch is not held to a share of the rows it should leave alone),
    which keeps noise out of programs."""
    with budget.layer("L3"):
        return _learn(c, branch, target, options, budget, None if quick else fold, quick, executor)


def _learn(c: Candidates, branch: np.ndarray, y: np.ndarray, options: Options, budget: Budget,
           fold: np.ndarray | None, quick: bool, executor: Executor | None) -> Learned:
    y = y & branch
    max_atoms = min(2, options.predicate_depth) if quick else options.predicate_depth
    cross = fold is not None and len(np.unique(fold[branch])) >= 2
    asked = _asked(options)

    lead = lead_in(y, c.after) & branch

    def weights(cfg: Config) -> np.ndarray:
        w = np.zeros(c.count)
        w[branch] = class_weights(y[branch], cfg.weighting)
        if cfg.early:
            w[lead] = 0.0
        return w

    w0 = weights(asked)
    pos_w, neg_w = float(w0[y].sum()), float(w0[branch & ~y].sum())
    total = pos_w + neg_w
    if total == 0 or neg_w == 0:
        return Learned(_constant(True, c, y, w0, branch), asked, 0)
    if pos_w == 0:
        return Learned(_constant(False, c, y, w0, branch), asked, 0)
    constant = _constant(pos_w >= neg_w, c, y, w0, branch)
    if not len(c.exprs) and not len(c.flag_names):
        return Learned(constant, asked, 0)
    tried = 0
    per_step = len(c.exprs) * 2 + len(c.flag_names) * 2
    if not cross:
        path = grow(c, branch, y, w0, asked, max_atoms, options, budget)
        tried += per_step * len(path)
        best = constant
        # a share of the rows the predicate is about: for a rare switch its own
        # rows, twice over, not the many rows it should leave alone
        gain_needed = options.min_gain * min(total, 2.0 * min(pos_w, neg_w))
        for step in path:
            if step.correct > best.correct + gain_needed or (best is constant and step.correct > best.correct):
                best = step
        return Learned(best, asked, tried, paths=1)
    assert fold is not None
    folds = [int(f) for f in np.unique(fold[branch])]
    choices: list[_Choice] = []

    def judge(*cfgs: Config) -> None:
        """Grow each configuration's path on each fold's other episodes (the
        paths are independent: grown at once, by ``executor``); judge every
        size on the fold."""
        nonlocal tried
        jobs = [GrowJob(branch & (fold != f), y, weights(cfg), cfg, max_atoms, options, budget.wall_deadline(), fold)
                for cfg in cfgs for f in folds]
        grown = grow_all(c, jobs, budget, executor)
        for i, cfg in enumerate(cfgs):
            paths = [g.path for g in grown[i * len(folds) : (i + 1) * len(folds)]]
            if any(p is None for p in paths):
                continue  # time ran out before some fold: a configuration judged on some folds only is not comparable
            per_fold: list[list[Tally]] = [[] for _ in range(max_atoms)]
            held = [np.zeros(c.count, dtype=bool) for _ in range(max_atoms)]
            longest = 0
            for f, path in zip(folds, paths):
                assert path is not None
                out = branch & (fold == f)
                tried += per_step * len(path)
                longest = max(longest, len(path))
                for s in range(max_atoms):
                    truth = path[min(s, len(path) - 1)].truth if path else np.zeros(c.count, dtype=bool)
                    per_fold[s].append(Tally.near(truth, y, out, c.after))
                    # held-out decisions on every row of the fold, not only the branch's:
                    # the program's cross-validated decisions chain the branches
                    held[s] |= truth & (fold == f)
            for s in range(max(1, longest)):
                choices.append(_Choice(cfg, s, sum(per_fold[s], Tally()), tuple(t.f1 for t in per_fold[s]), held[s]))

    # Weightings first, at the full depth; then the best one a depth shallower.
    # Where the classes are about even the weightings barely differ: plain only.
    pos_n, neg_n = int(y.sum()), int((branch & ~y).sum())
    weightings = (1.0,) if options.balanced else WEIGHTINGS if neg_n >= 1.5 * pos_n else (0.0,)
    judge(*(Config(wt, options.depth) for wt in weightings))
    shallower = options.depth >= 2 and bool((c.depths < options.depth).any()) and bool((c.depths == options.depth).any())
    if choices and shallower:
        judge(Config(min(choices, key=_Choice.rank).config.weighting, options.depth - 1))
    # Then, where switches have rows just before them, the same with those rows
    # ignored in training (plain and the best weighting, at the best depth):
    # with noisy inputs the best fit hugs the switching rows and fires late.
    if choices and lead.any():
        leader = min(choices, key=_Choice.rank).config
        plain = 0.0 if not options.balanced else 1.0
        judge(*(Config(wt, leader.depth, True) for wt in sorted({plain, leader.weighting})))
    # Then the best so far with its thresholds at logistic boundaries: a demonstrator who
    # switches near a boundary rather than on it is fitted best there.
    if choices:
        judge(replace(min(choices, key=_Choice.rank).config, logistic=True))
    if not choices:
        return Learned(constant, asked, tried)
    chosen = occam(choices)
    cfg, s, tally, held_out = chosen.config, chosen.atoms, chosen.tally, chosen.held
    larger = [ch.f1 for ch in choices if ch.atoms > chosen.atoms]
    larger_f1 = max(larger) if larger else None
    full = grow(c, branch, y, weights(cfg), cfg, max_atoms, options, budget, fold)
    tried += per_step * len(full)
    if not full:
        return Learned(constant, cfg, tried, tally, held_out, len(choices), larger_f1)
    solved = full[min(s, len(full) - 1)]
    pruned = prune(c, solved, y, weights(cfg), branch, fold, cfg, options, budget)
    if pruned is not None:
        solved, tally, held_out = pruned
    return Learned(solved, cfg, tried, tally, held_out, len(choices), larger_f1)


def _refit(c: Candidates, shape: Shape, y: np.ndarray, w: np.ndarray, branch: np.ndarray, fold: np.ndarray,
           cfg: Config, options: Options, budget: Budget) -> tuple[Tally, np.ndarray]:
    """``shape``'s thresholds solved on each fold's other rows and judged on the fold:
    the pooled tally and the held-out decisions."""
    tally = Tally()
    held = np.zeros(c.count, dtype=bool)
    for f in np.unique(fold[branch]):
        train = branch & (fold != f)
        out = branch & (fold == f)
        step = solve_shape(c, shape, [None] * sum(len(t) for t in shape), y, w, train, options, budget,
                           cfg.logistic) if shape else _constant(False, c, y, w, train)
        tally = tally + Tally.near(step.truth, y, out, c.after)
        held |= step.truth & (fold == f)
    return tally, held


def prune(c: Candidates, solved: Solved, y: np.ndarray, w: np.ndarray, branch: np.ndarray, fold: np.ndarray,
          cfg: Config, options: Options, budget: Budget) -> tuple[Solved, Tally, np.ndarray] | None:
    """Occam's razor on the chosen predicate: drop, one at a time, any atom whose
    removal does not lower the held-out F1 (the shape's thresholds re-solved per fold
    with and without it). Returns the smaller predicate re-solved on every row, its
    tally and held-out decisions; None when no atom goes."""
    shape = solved.shape
    if sum(len(t) for t in shape) < 2:
        return None
    base, held = _refit(c, shape, y, w, branch, fold, cfg, options, budget)
    changed = False
    while sum(len(t) for t in shape) >= 2 and not budget.expired():
        best = None
        for ti, term in enumerate(shape):
            for li in range(len(term)):
                smaller = term[:li] + term[li + 1 :]
                trial = shape[:ti] + ((smaller,) if smaller else ()) + shape[ti + 1 :]
                tally, h = _refit(c, trial, y, w, branch, fold, cfg, options, budget)
                if tally.f1 >= base.f1 - 1e-12 and (best is None or tally.f1 > best[1].f1 + 1e-12):
                    best = (trial, tally, h)
        if best is None:
            break
        shape, base, held = best
        changed = True
    if not changed:
        return None
    whole = solve_shape(c, shape, [None] * sum(len(t) for t in shape), y, w, branch, options, budget, cfg.logistic)
    return whole, base, held


@dataclass(frozen=True, eq=False)
class _Choice:
    """One configuration's path at one size, judged on held-out folds."""

    config: Config
    atoms: int  # the step of the path: atoms - 1
    tally: Tally  # pooled over the folds
    fold_f1: tuple[float, ...]  # per fold
    held: np.ndarray  # held-out decisions

    @property
    def f1(self) -> float:
        return self.tally.f1

    @property
    def se(self) -> float:
        """The standard error of the held-out F1 over the folds."""
        k = len(self.fold_f1)
        return float(np.std(self.fold_f1) / math.sqrt(k)) if k > 1 else 0.0

    def rank(self) -> tuple:
        """Best held-out F1 first; ties: fewer atoms, the plainer weighting, shallower."""
        c = self.config
        return (-round(self.f1, 9), self.atoms, c.early, c.logistic, c.weighting, c.depth)


def occam(choices: Sequence[_Choice]) -> _Choice:
    """Occam's choice: among the choices whose held-out F1 is within one standard error
    of the best's, the simplest — fewest atoms, then shallowest features — and among
    equally simple ones the best."""
    best = min(choices, key=_Choice.rank)
    bar = best.f1 - best.se
    near = [ch for ch in choices if ch.f1 >= bar - 1e-12]
    return min(near, key=lambda ch: (ch.atoms, ch.config.depth) + ch.rank())


# -- growing paths in parallel ------------------------------------------------------------------
@dataclass(frozen=True)
class GrowJob:
    """One path to grow (:func:`grow`), small enough to ship to a worker; the
    candidate table travels once per worker as the map's shared object."""

    train: np.ndarray
    y: np.ndarray
    w: np.ndarray
    config: Config
    max_atoms: int
    options: Options
    #: the run's deadline in ``time.time()`` seconds: a worker on another machine shares no monotonic clock
    deadline: float
    #: the fold of each candidate row: literals are chosen by how they decide the folds they were not cut on
    fold: np.ndarray | None = None


@dataclass(frozen=True)
class Grown:
    path: list[Solved] | None  # None: time was up before it started
    exhausted: bool  # time ran out during or before it
    seconds: dict[str, float]  # the worker's time per layer


def grow_job(c: Candidates, job: GrowJob) -> Grown:
    """Grow one path with a budget of its own (executor unit: ``fn(shared, unit)``)."""
    budget = Budget.start(job.deadline - time.time())
    if budget.expired():
        return Grown(None, True, {})
    with budget.layer("L3"):
        path = grow(c, job.train, job.y, job.w, job.config, job.max_atoms, job.options, budget, job.fold)
    return Grown(path, budget.exhausted, dict(budget.seconds))


def grow_all(c: Candidates, jobs: list[GrowJob], budget: Budget, executor: Executor | None) -> list[Grown]:
    """:func:`grow_job` for every job, in order: on ``executor`` when the table
    is large enough to be worth shipping (:data:`PARALLEL_CELLS`), else here.
    The workers' time is charged to the run's layers in the shares they spent
    it (:meth:`Budget.absorb`), and running out of time in a worker is
    remembered by the run."""
    began = time.monotonic()
    if executor is None or executor.workers < 2 or len(jobs) < 2 or c.values.size < PARALLEL_CELLS:
        grown = [grow_job(c, j) for j in jobs]
    else:
        grown = executor.map(grow_job, jobs, shared=c)
    budget.absorb([g.seconds for g in grown], time.monotonic() - began)
    if any(g.exhausted for g in grown):
        budget.exhausted = True
    return grown


#: A feature follows an input (for the monotonicity of terms) beyond this rank correlation.
MONOTONE = 0.5


def _sign(rho: float) -> int:
    return 1 if rho > MONOTONE else -1 if rho < -MONOTONE else 0


def _rank_correlation(a: np.ndarray, b: np.ndarray) -> float:
    """Spearman's rank correlation where both are finite (0 where undefined)."""
    ok = np.isfinite(a) & np.isfinite(b)
    if ok.sum() < 3:
        return 0.0
    ra = np.argsort(np.argsort(a[ok], kind="stable"), kind="stable").astype(np.float64)
    rb = np.argsort(np.argsort(b[ok], kind="stable"), kind="stable").astype(np.float64)
    ra -= ra.mean()
    rb -= rb.mean()
    denominator = math.sqrt(float((ra * ra).sum() * (rb * rb).sum()))
    return float((ra * rb).sum() / denominator) if denominator else 0.0


def _rank_correlations(a: np.ndarray, inputs: np.ndarray) -> np.ndarray:
    """:func:`_rank_correlation` of ``a`` with each row of ``inputs``: ranked at once
    for the rows finite where ``a`` is (an L3 step asks it of every input)."""
    out = np.zeros(inputs.shape[0])
    if not inputs.shape[0]:
        return out
    fa = np.isfinite(a)
    same = np.all(np.isfinite(inputs[:, fa]), axis=1)
    for i in np.flatnonzero(~same):
        out[i] = _rank_correlation(a, inputs[i])
    rows = np.flatnonzero(same)
    if rows.size == 0 or fa.sum() < 3:
        return out
    ra = np.argsort(np.argsort(a[fa], kind="stable"), kind="stable").astype(np.float64)
    rb = np.argsort(np.argsort(inputs[rows][:, fa], axis=1, kind="stable"), axis=1, kind="stable").astype(np.float64)
    ra -= ra.mean()
    rb -= rb.mean(axis=1)[:, None]
    denominator = np.sqrt((ra * ra).sum() * (rb * rb).sum(axis=1))
    with np.errstate(invalid="ignore", divide="ignore"):
        rho = np.where(denominator > 0, (rb * ra[None, :]).sum(axis=1) / np.where(denominator > 0, denominator, 1.0), 0.0)
    out[rows] = rho
    return out


def _spread(mat: np.ndarray) -> np.ndarray:
    """A scale per feature row: the standard deviation of its finite values."""
    if mat.shape[0] == 0:
        return np.zeros(0)
    finite = np.isfinite(mat)
    count = np.maximum(finite.sum(axis=1), 1)
    clean = np.where(finite, mat, 0.0)
    mean = clean.sum(axis=1) / count
    var = (np.where(finite, clean - mean[:, None], 0.0) ** 2).sum(axis=1) / count
    sd = np.sqrt(var)
    return np.where(np.isfinite(sd) & (sd > 0), sd, 1.0)


__all__ = ["Candidates", "Config", "Found", "GrowJob", "Grown", "Learned", "Literal", "Solved", "best_literal",
           "grow", "grow_all", "learn", "solve_shape", "to_expr"]
