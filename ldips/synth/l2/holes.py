"""The ``?e`` search (LDIPS-L2 on a sketch's condition): features for its feature holes.

Takes: a condition with ``?e`` holes (and the ``?x`` compared with them),
the rows reaching its branch and the run's context (its feature bank).
Returns: :class:`~ldips.synth.fill.Searched`. For the common ``?e op ?x``
every candidate of the hole's dimension is scored at once by the bank (a
vectorised sort per feature, no solver call each); otherwise combinations
in order of total size, one threshold problem each, until one reaches
``--min-accuracy``.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ldips.errors import SynthesisError
from ldips.lang import nodes as n
from ldips.lang.dims import Dim
from ldips.lang.holes import Role, stands_for
from ldips.lang.pretty import expr as pretty_expr
from ldips.lang.thresholds import FLIP
from ldips.synth.fill import Reaching, Searched
from ldips.synth.l1.atoms import Filled, condition_formula
from ldips.synth.l1.holes import solve_thresholds, threshold_fills
from ldips.synth.l1.solve import Atom, evaluate as eval_formula
from ldips.synth.l2.bank import Feature, Goal
from ldips.synth.report import HoleFill

if TYPE_CHECKING:
    from ldips.synth.context import RunContext


def fill_features(cond: n.Expr, occurrences: list[n.Hole], rows: Reaching, ctx: RunContext) -> Searched:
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
            f = solve_thresholds(substituted, rows, ctx)
            named = {**f.named, **{k: feature.expr for k in e_keys if not k[1].startswith("#")}}
            efill = HoleFill(e_keys[0], feature.text, first[e_keys[0]], engine="enumerated")
            return Searched(f.cond, (efill, *threshold_fills(f.thresholds)), f.thresholds, named, f.score, tried)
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
            f = solve_thresholds(substituted, rows, ctx)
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
    return Searched(f.cond, (*efills, *threshold_fills(f.thresholds)), f.thresholds, named, f.score, tried)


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
            if isinstance(l, n.Hole) and l.kind == "e" and isinstance(r, n.Hole) and stands_for(r, Role.THRESHOLD):
                found.append(_FeatureCut(l, r, node.op))
            elif isinstance(r, n.Hole) and r.kind == "e" and isinstance(l, n.Hole) and stands_for(l, Role.THRESHOLD):
                found.append(_FeatureCut(r, l, FLIP[node.op]))
    return found[0] if len(found) == 1 else None


def _best_single_feature(cond: n.Expr, occurrences: list[n.Hole], dim: Dim | None, rows: Reaching,
                         ctx: RunContext) -> tuple[Feature, int] | None:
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
