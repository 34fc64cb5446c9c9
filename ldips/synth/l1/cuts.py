"""Single-threshold scoring: how well ``feature < x`` or ``feature > x`` decides a goal.

Takes: feature values (one row of a matrix per feature, one column per
training row), a goal as a per-row *gain* (``+weight`` where the atom
should hold, ``-weight`` where it should not, ``0`` for rows outside the
goal) and the goal's *base* (the weight of its rows that should not hold:
the score of an atom that holds nowhere).
Returns: per feature and direction the best score — the weighted number
of goal rows decided as wanted by the best threshold — and, for one
feature, the threshold interval achieving it.

An atom is false wherever the value is not finite (ASP_LANGUAGE.md
section 3), so non-finite values are never on an atom's true side: they
sort last and count no gain. A cut never separates equal values. Scores
are float64 sums; rankings compare them rounded to :data:`DIGITS`
decimals, so that sums of the same rows in another order tie.

:class:`SortedFeatures` sorts kept features once and then scores any goal
in ``O(features x rows)`` without sorting again (the inner loop of the
predicate search); :func:`score_block` sorts as it goes, for candidates
scored once.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Scores are compared after rounding to this many decimals (ties).
DIGITS = 9
#: Temporary arrays of one scoring pass stay below this many float64 elements.
BLOCK_ELEMENTS = 2_000_000


def goal_gain(n_rows: int, rows: np.ndarray, want: np.ndarray, weight: np.ndarray) -> tuple[np.ndarray, float]:
    """(gain over all ``n_rows`` rows, base) of a goal given on ``rows``.

    A row listed twice counts twice (its weights add)."""
    gain = np.zeros(n_rows, dtype=np.float64)
    np.add.at(gain, rows, np.where(want, weight, -weight).astype(np.float64))
    base = float(np.asarray(weight, dtype=np.float64)[~want].sum())
    return gain, base


def _best(g: np.ndarray, ties: np.ndarray, base: float) -> tuple[np.ndarray, np.ndarray]:
    """Best (upper, lower) scores from gains in ascending value order.

    ``g`` (m, n): the gains of each feature's rows sorted by value (zero for
    non-finite rows, which come last); ``ties``: flat indices into the
    (m, n + 1) cut positions that would separate equal values. A cut at
    ``c`` puts the first ``c`` sorted rows on the lower side."""
    m, n = g.shape
    csum = np.empty((m, n + 1), dtype=np.float64)
    csum[:, 0] = 0.0
    np.cumsum(g, axis=1, out=csum[:, 1:])
    total = csum[:, n].copy()  # the gain of every finite row
    flat = csum.reshape(-1)
    if ties.size:
        flat[ties] = -np.inf
    upper = csum.max(axis=1) + base  # feature < x: the lower c rows hold
    if ties.size:
        flat[ties] = np.inf
    lower = total - csum.min(axis=1) + base  # feature > x: the finite rows from c on hold
    return upper, lower


def _sort(values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(order with non-finite rows as ``n``, tie flags (m, n + 1), finite counts) of a block."""
    m, n = values.shape
    finite = np.isfinite(values)
    key = np.where(finite, values, np.inf)
    order = np.argsort(key, axis=1)
    sv = np.take_along_axis(key, order, axis=1)
    fc = finite.sum(axis=1)
    pos = np.arange(n)[None, :]
    order = np.where(pos < fc[:, None], order, n)
    tie = np.zeros((m, n + 1), dtype=bool)
    if n > 1:
        tie[:, 1:n] = (sv[:, 1:] == sv[:, :-1]) & (pos[:, 1:] < fc[:, None])
    return order, tie, fc


def score_block(values: np.ndarray, gain: np.ndarray, base: float) -> tuple[np.ndarray, np.ndarray]:
    """Best (upper, lower) scores of each row of ``values`` (m, n), sorting them.

    ``gain`` (n,) as from :func:`goal_gain`, on the same columns."""
    m, n = values.shape
    up = np.empty(m)
    lo = np.empty(m)
    ext = np.append(np.asarray(gain, dtype=np.float64), 0.0)
    step = max(1, BLOCK_ELEMENTS // max(n, 1))
    for s in range(0, m, step):
        order, tie, _ = _sort(values[s : s + step])
        up[s : s + step], lo[s : s + step] = _best(ext[order], np.flatnonzero(tie), base)
    return up, lo


@dataclass(frozen=True, eq=False)
class SortedFeatures:
    """Kept features' row orders, sorted once: int32 orders (non-finite rows
    as ``n``) and, per feature, the cut positions between equal values."""

    order: np.ndarray  # int32 (m, n)
    tie_ptr: np.ndarray  # int64 (m + 1,): feature i's tie positions are tie_pos[tie_ptr[i]:tie_ptr[i + 1]]
    tie_pos: np.ndarray  # int32

    @staticmethod
    def build(values: np.ndarray) -> SortedFeatures:
        m, n = values.shape
        orders, ptrs, poss = [], [np.zeros(1, dtype=np.int64)], []
        step = max(1, BLOCK_ELEMENTS // max(n, 1))
        done = 0
        for s in range(0, m, step):
            order, tie, _ = _sort(values[s : s + step])
            orders.append(order.astype(np.int32))
            r, c = np.nonzero(tie)
            counts = np.bincount(r, minlength=tie.shape[0])
            ptrs.append(done + np.cumsum(counts))
            poss.append(c.astype(np.int32))
            done += int(counts.sum())
        return SortedFeatures(
            np.concatenate(orders) if orders else np.zeros((0, n), dtype=np.int32),
            np.concatenate(ptrs), np.concatenate(poss) if poss else np.zeros(0, dtype=np.int32))

    @property
    def nbytes(self) -> int:
        return int(self.order.nbytes + self.tie_ptr.nbytes + self.tie_pos.nbytes)

    def scores(self, gain: np.ndarray, base: float, which: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Best (upper, lower) scores of the features ``which`` (all when None)."""
        idx = np.arange(self.order.shape[0]) if which is None else np.asarray(which, dtype=np.int64)
        m, n = len(idx), self.order.shape[1]
        up = np.empty(m)
        lo = np.empty(m)
        ext = np.append(np.asarray(gain, dtype=np.float64), 0.0)
        step = max(1, BLOCK_ELEMENTS // max(n, 1))
        for s in range(0, m, step):
            part = idx[s : s + step]
            starts, ends = self.tie_ptr[part], self.tie_ptr[part + 1]
            counts = ends - starts
            total = int(counts.sum())
            if total:
                offsets = np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts)
                src = np.repeat(starts, counts) + offsets
                ties = self.tie_pos[src].astype(np.int64) + np.repeat(np.arange(len(part)) * (n + 1), counts)
            else:
                ties = np.zeros(0, dtype=np.int64)
            up[s : s + step], lo[s : s + step] = _best(ext[self.order[part]], ties, base)
        return up, lo


def cut_detail(values: np.ndarray, want: np.ndarray, weight: np.ndarray, upper: bool) -> tuple[float, float, float]:
    """(score, lo, hi) of the best threshold for one feature on a goal's own rows.

    ``lo`` and ``hi`` are the values of the two rows around the cut (``-inf``
    or ``inf`` where the cut is at an end): ``feature < x`` (upper) decides
    the rows as scored for every ``x`` in ``(lo, hi]``, ``feature > x`` for
    every ``x`` in ``[lo, hi)``. Among cuts of equal score the widest gap
    wins (max margin), then the first in ascending value order."""
    v = np.asarray(values, dtype=np.float64)
    finite = np.isfinite(v)
    key = np.where(finite, v, np.inf)
    order = np.argsort(key, kind="stable")
    sv = key[order]
    fc = int(finite.sum())
    gain = np.where(want, weight, -weight).astype(np.float64)[order]
    gain[fc:] = 0.0
    csum = np.zeros(len(v) + 1)
    np.cumsum(gain, out=csum[1:])
    base = float(np.asarray(weight, dtype=np.float64)[~want].sum())
    ok = np.zeros(len(v) + 1, dtype=bool)
    ok[: fc + 1] = True
    if fc > 1:
        ok[1:fc] = sv[1:fc] != sv[: fc - 1]
    side = csum if upper else csum[fc] - csum
    side = np.where(ok, side, -np.inf)
    best = side.max()
    cands = np.flatnonzero(np.round(side, DIGITS) >= np.round(best, DIGITS))
    padded = np.concatenate([[-np.inf], sv[:fc], [np.inf]])  # padded[c]: the value below cut c; padded[c + 1]: above
    gaps = padded[cands + 1] - padded[cands]
    pick = int(cands[int(np.argmax(gaps))])
    return float(best + base), float(padded[pick]), float(padded[pick + 1])
