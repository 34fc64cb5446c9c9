"""Filling one condition of a sketch: its ``?x``, ``?e`` or ``?b`` holes.

Takes: a branch's condition, the rows that reach the branch and the value
the condition should take on each, the named holes earlier branches filled,
and the run's :class:`Context`.
Returns: :class:`FilledCondition` — the condition without holes, the
holes' fills (thresholds with their records, features, predicates), the
named holes it filled (for later branches that share them), and the
weighted rows decided as wanted.

* ``?x`` only: one threshold problem over all of them (:mod:`ldips.synth.l1.atoms`).
* ``?e`` (with ``?x``): candidate features in order of size; for the
  common ``?e op ?x`` every candidate is scored at once (one vectorised
  sort per feature) instead of one solver call each.
* ``?b``: a predicate per hole (:mod:`ldips.synth.l3.predicates`) on the rows where
  that hole decides the condition.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING

import numpy as np

from ldips.lang import nodes as n
from ldips.synth.l1.atoms import Filled, Fitted, class_weights, condition_formula, solve_condition
from ldips.synth.budget import Budget
from ldips.lang.checker import Checked
from ldips.data.demos import Demos
from ldips.lang.diagnostics import Diagnostics
from ldips.synth.l2.bank import Feature, FeatureBank, Goal
from ldips.lang.interp import values as eval_values
from ldips.errors import SynthesisError
from ldips.synth.options import Options
from ldips.synth.l3.predicates import SHORTLIST, Candidates, learn
from ldips.lang.pretty import expr as pretty_expr
from ldips.lang.thresholds import FLIP
from ldips.synth.l1.solve import Atom, evaluate as eval_formula
from ldips.synth.report import HoleFill
from ldips.lang.dims import Dim

if TYPE_CHECKING:
    from ldips.infra.executor import Executor


@dataclass(frozen=True, eq=False)
class Context:
    """What every stage of one run reads: the sketch, the rows, the settings,
    the budget, the feature bank (built on first use), the episode folds
    (None: no cross-validation), the diagnostics collector and who runs
    independent searches (None: this process; the result is the same)."""

    sketch: Checked
    demos: Demos
    options: Options
    budget: Budget
    bank: Callable[[], FeatureBank]
    folds: np.ndarray | None
    diags: Diagnostics
    executor: Executor | None = None

    @property
    def actions(self) -> tuple[str, ...]:
        return self.sketch.header.actions

    def weights(self, want: np.ndarray) -> np.ndarray:
        return class_weights(want, self.options.balanced)

    def candidates(self, rows: np.ndarray, goals: list[tuple[np.ndarray, np.ndarray]]) -> Candidates:
        """The features short-listed for ``goals`` on ``rows`` (none once time is up)."""
        expired = self.budget.expired()
        bank = None if expired else self.bank()
        k = None if self.options.exhaustive else SHORTLIST
        with self.budget.layer("L3"):
            return Candidates.build(bank, self.demos, self.sketch.header, rows, goals, k)

    def fold_of(self, c: Candidates) -> np.ndarray | None:
        return None if self.folds is None else self.folds[c.rows]


@dataclass(frozen=True, eq=False)
class Reaching:
    """The rows that reach a branch and what its condition should do on them: the
    inputs and start actions on those rows, where it should hold (``want``), each
    row's weight, and the rows' indices in the whole table."""

    env: Mapping[str, np.ndarray]
    start: np.ndarray
    want: np.ndarray
    weight: np.ndarray
    rows: np.ndarray


@dataclass(frozen=True)
class Searched:
    """What a hole kind's search gives back: the condition without those holes, their
    fills and the numbers it wrote, the named holes filled (for later branches that
    share them), the weighted rows decided as wanted and the candidates tried."""

    cond: n.Expr
    fills: tuple[HoleFill, ...]
    thresholds: tuple[Fitted, ...]
    named: Mapping[n.HoleKey, n.Expr]
    correct: float
    tried: int


@dataclass(frozen=True)
class FilledCondition:
    """A branch's condition filled: the search's result, the layer that found it, and
    the weight and counts of the rows reaching the branch."""

    searched: Searched
    layer: str  # "L1" | "L2" | "L3"
    weight: float  # total weight of the rows reaching the branch
    positives: int
    negatives: int


def _threshold_fills(records: tuple[Fitted, ...]) -> tuple[HoleFill, ...]:
    return tuple(HoleFill.of(t) for t in records if t.hole is not None)


def fill_condition(cond: n.Expr, reach: np.ndarray, want: np.ndarray, index: int, action: str,
                   filled: Mapping[n.HoleKey, n.Expr], ctx: Context) -> FilledCondition:
    """Fill the holes of one branch's condition; ``reach`` (bool, all rows) are
    the rows reaching the branch, ``want`` (on those rows) where it should fire."""
    occurrences = n.holes(cond)
    keys = [h.key for h in occurrences]
    weight = ctx.weights(want)
    d = ctx.demos
    rows = Reaching(env={k: v[reach] for k, v in d.inputs.items()}, start=d.start[reach], want=want, weight=weight,
                    rows=np.flatnonzero(reach))
    pos, neg = int(want.sum()), int((~want).sum())
    if reach.sum() == 0:
        ctx.diags.add("W501", d.name, message=(
            f"no demonstration reaches branch {index + 1} ({action}); its holes are set arbitrarily"))
    # holes already filled in an earlier branch (named holes) are constants now
    cond = n.map_holes(cond, filled)
    occurrences = [h for h in occurrences if h.key not in filled]
    kinds = {k[0] for k in keys if k not in filled}
    layer = "L3" if "b" in kinds else "L2" if "e" in kinds else "L1"
    if "b" in kinds:
        if kinds - {"b"}:
            raise SynthesisError(
                f"branch {index + 1} mixes ?b with ?x/?e holes; write the comparison inside the ?b "
                "or fill one kind at a time", span=next(h.span for h in occurrences if h.kind == "b"))
        out = fill_predicates(cond, occurrences, rows, ctx)
    elif "e" in kinds:
        with ctx.budget.layer("L2"):
            out = fill_features(cond, occurrences, rows, ctx)
    else:
        with ctx.budget.layer("L1"):
            out = fill_thresholds(cond, occurrences, rows, ctx)
    return FilledCondition(out, layer, float(weight.sum()), pos, neg)


def _note(notes: tuple[str, ...], ctx: Context) -> None:
    for note in notes:
        ctx.diags.add("W501", ctx.demos.name, message=note)


def _thresholds(cond: n.Expr, rows: Reaching, ctx: Context) -> Filled:
    with ctx.budget.layer("L1"):
        f = solve_condition(cond, rows.env, rows.start, ctx.actions, rows.want, rows.weight, ctx.options,
                            ctx.budget.solver_ms(ctx.options.solver_timeout_ms))
    _note(f.notes, ctx)
    return f


# ?x -------------------------------------------------------------------------------------------
def fill_thresholds(cond: n.Expr, occurrences: list[n.Hole], rows: Reaching, ctx: Context) -> Searched:
    """Every ``?x`` of ``cond`` at once: one threshold problem."""
    f = _thresholds(cond, rows, ctx)
    return Searched(f.cond, _threshold_fills(f.thresholds), f.thresholds, f.named, f.score, 1)


# ?e -------------------------------------------------------------------------------------------
def fill_features(cond: n.Expr, occurrences: list[n.Hole], rows: Reaching, ctx: Context) -> Searched:
    """Features for the ``?e`` holes of ``cond`` (and its ``?x`` thresholds with them):
    for one ``?e op ?x`` every candidate scored at once, else combinations in order
    of size, one threshold problem each, until one reaches ``--min-accuracy``."""
    opt = ctx.options
    bank = ctx.bank()
    e_keys = list(dict.fromkeys(h.key for h in occurrences if h.kind == "e"))
    first = {h.key: h.span for h in reversed(occurrences)}  # where each hole is first written
    dims = [ctx.sketch.hole_dims.get(k) if opt.dim_pruning else None for k in e_keys]
    pools = [[bank.feature(i) for i in bank.ids(dm)] for dm in dims]
    for k, pool, dm in zip(e_keys, pools, dims):
        if not pool:
            raise SynthesisError(
                f"no feature of dimension {dm.describe() if dm else 'any'} can be built for {n.key_text(k)} "
                f"from the inputs at depth {opt.depth}; raise --depth or check the sketch", span=first[k])
    total = float(rows.weight.sum())
    target = opt.min_accuracy * total
    if len(e_keys) == 1:
        best_one = _best_single_feature(cond, occurrences, dims[0], rows, ctx)
        if best_one is not None:
            feature, tried = best_one
            substituted = n.map_holes(cond, {e_keys[0]: feature.expr})
            f = _thresholds(substituted, rows, ctx)
            named = {**f.named, **{k: feature.expr for k in e_keys if not k[1].startswith("#")}}
            efill = HoleFill(e_keys[0], feature.text, first[e_keys[0]], engine="enumerated")
            return Searched(f.cond, (efill, *_threshold_fills(f.thresholds)), f.thresholds, named, f.score, tried)
    # General case: combinations in order of total size, one threshold problem each.
    best: tuple[Filled, dict[n.HoleKey, n.Expr]] | None = None
    tried = 0
    combos = sorted(itertools.product(*[range(len(p)) for p in pools]),
                    key=lambda idx: (sum(pools[j][i].size for j, i in enumerate(idx)), idx))
    for idx in combos:
        if ctx.budget.expired():
            break
        chosen = {k: pools[j][i].expr for j, (k, i) in enumerate(zip(e_keys, idx))}
        substituted = n.map_holes(cond, chosen)
        try:
            f = _thresholds(substituted, rows, ctx)
        except SynthesisError:
            continue
        tried += 1
        if best is None or f.score > best[0].score + 1e-9:
            best = (f, chosen)
        if f.score >= target - 1e-9:
            break
    if best is None:
        raise SynthesisError("no candidate feature gives a condition that can be evaluated")
    f, chosen = best
    named = {**f.named, **{k: v for k, v in chosen.items() if not k[1].startswith("#")}}
    efills = [HoleFill(k, pretty_expr(chosen[k]), first[k], engine="enumerated") for k in e_keys]
    return Searched(f.cond, (*efills, *_threshold_fills(f.thresholds)), f.thresholds, named, f.score, tried)


@dataclass(frozen=True)
class _FeatureCut:
    """The one comparison ``?e op ?x`` of a condition, read with the ``?e`` on the left."""

    e: n.Hole
    x: n.Hole
    op: str


def _find_cmp(e: n.Expr) -> _FeatureCut | None:
    """The single comparison ``?e op ?x`` (either order) in a condition."""
    found = []
    for node in n.walk(e):
        if isinstance(node, n.Compare) and node.op in n.CMP_OPS:
            l, r = node.left, node.right
            if isinstance(l, n.Hole) and l.kind == "e" and isinstance(r, n.Hole) and r.kind == "x":
                found.append(_FeatureCut(l, r, node.op))
            elif isinstance(r, n.Hole) and r.kind == "e" and isinstance(l, n.Hole) and l.kind == "x":
                found.append(_FeatureCut(r, l, FLIP[node.op]))
    return found[0] if len(found) == 1 else None


def _best_single_feature(cond: n.Expr, occurrences: list[n.Hole], dim: Dim | None, rows: Reaching,
                         ctx: Context) -> tuple[Feature, int] | None:
    """For a condition whose only holes are one ``?e op ?x`` comparison, ask the
    bank for the best feature of the hole's dimension, all scored at once.
    Returns (feature, candidates scored): the best (ties: the smaller
    feature, then the earlier), or None when the condition has another shape."""
    cmp = _find_cmp(cond)
    if cmp is None or len(occurrences) != 2:
        return None
    # Which rows the atom decides, and how, does not depend on the feature:
    # work it out once with a placeholder, then score all features in one pass.
    atoms: list[Atom] = []
    formula = condition_formula(n.map_holes(cond, {cmp.e.key: n.Number(0.0)}), rows.env, rows.start, ctx.actions,
                                atoms)
    if len(atoms) != 1:
        return None
    want, weight = rows.want, rows.weight
    count = want.shape[0]
    bank = ctx.bank()
    t_true = eval_formula(formula, [np.full(count, True)])
    t_false = eval_formula(formula, [np.full(count, False)])
    live = t_true != t_false
    ids = bank.ids(dim)
    if not live.any():
        return bank.feature(ids[0]), 1
    target_atom = np.where(live & t_false, ~want, want)  # rows where the atom is negated
    upper = atoms[0].op in ("<", "<=")
    goal = Goal(rows.rows[live].astype(np.int64), target_atom[live], np.asarray(weight[live], dtype=np.float64), dim)
    # The bank ranks both directions; the sketch fixes one, so ask until one of it comes.
    k = 64
    while True:
        answers = [a for a in bank.best_atoms(goal, k) if a.upper == upper]
        if answers or k >= 2 * len(ids):
            break
        k *= 8
    return (answers[0].feature, len(ids)) if answers else None


# ?b -------------------------------------------------------------------------------------------
def fill_predicates(cond: n.Expr, occurrences: list[n.Hole], rows: Reaching, ctx: Context) -> Searched:
    """A predicate per ``?b`` (L3), each on the rows where that hole decides the condition."""
    fills = []
    records: list[Fitted] = []
    named: dict[n.HoleKey, n.Expr] = {}
    tried = 0
    d = ctx.demos
    env, start, want, weight, reach_rows = rows.env, rows.start, rows.want, rows.weight, rows.rows
    first = {h.key: h for h in reversed(occurrences)}  # a named ?b used twice is one predicate
    for key in dict.fromkeys(h.key for h in occurrences):
        # The condition's value with this ?b true and false (the ?b holes
        # not filled yet count as false): where they differ, the ?b decides.
        others = n.map_holes(cond, {h.key: n.BoolLit(False) for h in n.holes(cond) if h.kind == "b" and h.key != key})
        t_true = eval_values(n.map_holes(others, {key: n.BoolLit(True)}), env, start, ctx.actions)
        t_false = eval_values(n.map_holes(others, {key: n.BoolLit(False)}), env, start, ctx.actions)
        live = t_true != t_false
        target = np.where(t_false & live, ~want, want)
        # The search works on whole-table rows; map the reaching rows back.
        full_rows = np.zeros(d.n, dtype=bool)
        full_rows[reach_rows[live]] = True
        full_target = np.zeros(d.n, dtype=bool)
        full_target[reach_rows] = target
        full_weight = np.zeros(d.n)
        full_weight[reach_rows] = weight
        c = ctx.candidates(full_rows, [(full_target, full_weight)])
        learned = learn(c, np.ones(c.count, dtype=bool), full_target[c.rows], ctx.options, ctx.budget, ctx.fold_of(c),
                        executor=ctx.executor)
        found = learned.found(c)
        tried += found.tried
        pred = found.expr
        cond = n.map_holes(cond, {key: pred})
        if not key[1].startswith("#"):
            named[key] = pred
        span = first[key].span
        records += [replace(t, hole=key, span=span) for t in found.thresholds]
        fills.append(HoleFill(key, pretty_expr(pred), span, engine="L3"))
    got = eval_values(cond, env, start, ctx.actions)
    return Searched(cond, tuple(fills), tuple(records), named, float(weight[got == want].sum()), tried)
