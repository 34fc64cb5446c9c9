"""Thresholds as maximum-likelihood boundaries, for demonstrators that switch near a boundary, not on it.

Takes: a threshold problem (:class:`ldips.synth.l1.solve.Problem`) and
thresholds solved for it (the most rows decided as wanted, centred).
Returns: the thresholds with each one that its rows cannot place exactly
moved to the boundary of a logistic fit, and the intervals that keep the
training decisions at the new values.

A person (or a noisy robot) switches with a probability that rises as the
deciding quantity crosses its boundary: rows just past it still stay, rows
just before it already switch. Counting rows decided as wanted then puts a
threshold where the rarer class's stragglers happen to be (early, when
switches are weighted up); the boundary of ``P(switch) = sigmoid(s (x - f))``
fitted by maximum likelihood to the rows the threshold decides is where the
demonstrator switches half the time — the rule it follows, made
deterministic. Where the rows are separated exactly (an exact recording) no
finite fit exists and the centred threshold is kept, so exact
demonstrations give what they gave before.
"""

from __future__ import annotations

import math

import numpy as np

from ldips.lang.nodes import HoleKey
from ldips.synth.l1.solve import Problem, feasible_interval, forced, shortest_decimal

#: Fewer rows on either side than this: too few to fit a boundary to.
MIN_EACH = 2


def logistic_boundaries(problem: Problem, thresholds: dict[HoleKey, float],
                        intervals: dict[HoleKey, tuple[float, float]]) -> tuple[dict[HoleKey, float],
                                                                                 dict[HoleKey, tuple[float, float]]]:
    """``thresholds`` with each hole used by one atom moved to its fitted boundary where
    the rows that atom decides overlap (see the module docstring); intervals recomputed."""
    out = dict(thresholds)
    moved = dict(intervals)
    for h in problem.holes:
        mine = [i for i, a in enumerate(problem.atoms) if a.hole == h]
        if len(mine) != 1:
            continue
        i = mine[0]
        atom = problem.atoms[i]
        hold_t, hold_f = forced(problem, out, i)
        # every row the atom decides, weighted or not: the rows just before a switch (weightless when
        # they are ignored for placing cuts) are what tells where the boundary is
        sensitive = (hold_t != hold_f) & np.isfinite(atom.values)
        if sensitive.sum() < 2 * MIN_EACH:
            continue
        # where the atom holding makes the condition take the wanted value
        y = problem.want[sensitive] == hold_t[sensitive]
        fit = boundary(atom.values[sensitive], y, atom.upper)
        if fit is None:
            continue
        x, slope = fit
        lo, hi = x - 0.1 / slope, x + 0.1 / slope
        out[h] = shortest_decimal(lo, hi, x)
        moved[h] = feasible_interval(problem, out, h)
    return out, moved


def boundary(f: np.ndarray, y: np.ndarray, upper: bool) -> tuple[float, float] | None:
    """The maximum-likelihood ``(x, s)`` of ``P(y) = sigmoid(s (x - f))`` (``upper``: y
    holds below x) or ``sigmoid(s (f - x))``, ``s > 0``; None where the rows are
    separated (no finite maximum), too few, or the fit runs the wrong way."""
    f = np.asarray(f, dtype=np.float64)
    y = np.asarray(y, dtype=bool)
    if y.sum() < MIN_EACH or (~y).sum() < MIN_EACH:
        return None
    if upper:
        if f[y].max() < f[~y].min():
            return None  # separated: every holding row below every other
    elif f[y].min() > f[~y].max():
        return None
    mu, sd = float(f.mean()), float(f.std())
    if not sd > 0:
        return None
    z = (f - mu) / sd
    t = y.astype(np.float64)
    a, b = 0.0, 0.0  # P = sigmoid(a z + b)
    for _ in range(100):
        eta = np.clip(a * z + b, -30.0, 30.0)
        p = 1.0 / (1.0 + np.exp(-eta))
        w = p * (1 - p) + 1e-12
        ga, gb = float(((t - p) * z).sum()), float((t - p).sum())
        haa, hab, hbb = float((w * z * z).sum()), float((w * z).sum()), float(w.sum())
        det = haa * hbb - hab * hab
        if det <= 1e-300:
            return None
        da = (hbb * ga - hab * gb) / det
        db = (haa * gb - hab * ga) / det
        a, b = a + da, b + db
        if abs(da) + abs(db) < 1e-10:
            break
    if not (math.isfinite(a) and math.isfinite(b)) or abs(a) > 1e6:
        return None
    if (upper and a >= 0) or (not upper and a <= 0):
        return None  # holding rows are not on the atom's side
    x = mu - b * sd / a
    slope = abs(a) / sd
    if not (math.isfinite(x) and slope > 0):
        return None
    return x, slope
