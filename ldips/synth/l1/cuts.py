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

import hashlib
import math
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


# -- the one way rows are sorted and cut -----------------------------------------------------
def sorted_rows(values: np.ndarray, *, stable: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(order, sorted values, finite counts) of each row of ``values`` (m, n): ascending,
    non-finite values last (as +inf). ``stable``: equal values keep their order (for
    searches whose sums must not depend on the sort; the scores' blocks sort faster
    without)."""
    finite = np.isfinite(values)
    key = np.where(finite, values, np.inf)
    order = np.argsort(key, axis=1, kind="stable" if stable else None)
    return order, np.take_along_axis(key, order, axis=1), finite.sum(axis=1)


def allowed_cuts(sorted_vals: np.ndarray, finite: np.ndarray) -> np.ndarray:
    """bool (m, n + 1): the cut positions of each sorted row (``c``: the first ``c``
    values on the lower side) that separate no equal values and keep every
    non-finite value on the upper side (the side no atom holds on)."""
    m, n = sorted_vals.shape
    ok = np.ones((m, n + 1), dtype=bool)
    if n > 1:
        ok[:, 1:n] = sorted_vals[:, 1:] != sorted_vals[:, :-1]
    return ok & (np.arange(n + 1)[None, :] <= finite[:, None])


def _reversed_finite(n: int, finite: np.ndarray) -> np.ndarray:
    """Positions that reverse each row's first ``finite`` values and keep the rest."""
    j = np.arange(n)[None, :]
    return np.where(j < finite[:, None], finite[:, None] - 1 - j, j)


def foil_gain(tp: np.ndarray | float, fp: np.ndarray | float, p0: float, n0: float) -> np.ndarray:
    """Quinlan's FOIL gain of keeping ``tp`` wanted and ``fp`` unwanted rows (weights) of
    ``p0`` and ``n0``: ``tp * (log p' - log p)``, with Laplace-corrected precisions."""
    prior = math.log((p0 + 1.0) / (p0 + n0 + 2.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        return tp * (np.log((np.asarray(tp) + 1.0) / (np.asarray(tp) + np.asarray(fp) + 2.0)) - prior)


def _sort(values: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(order with non-finite rows as ``n``, tie flags (m, n + 1), finite counts) of a block:
    the tie flags mark the cuts inside the finite values that :func:`allowed_cuts` refuses."""
    n = values.shape[1]
    order, sv, fc = sorted_rows(values, stable=False)
    order = np.where(np.arange(n)[None, :] < fc[:, None], order, n)
    tie = ~allowed_cuts(sv, fc) & (np.arange(n + 1)[None, :] < fc[:, None])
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
    orders, svs, fcs = sorted_rows(v[None, :], stable=True)
    order, sv, fc = orders[0], svs[0], int(fcs[0])
    gain = np.where(want, weight, -weight).astype(np.float64)[order]
    gain[fc:] = 0.0
    csum = np.zeros(len(v) + 1)
    np.cumsum(gain, out=csum[1:])
    base = float(np.asarray(weight, dtype=np.float64)[~want].sum())
    ok = allowed_cuts(sv[None, :], fcs)[0]
    side = csum if upper else csum[fc] - csum
    side = np.where(ok, side, -np.inf)
    best = side.max()
    cands = np.flatnonzero(np.round(side, DIGITS) >= np.round(best, DIGITS))
    padded = np.concatenate([[-np.inf], sv[:fc], [np.inf]])  # padded[c]: the value below cut c; padded[c + 1]: above
    gaps = padded[cands + 1] - padded[cands]
    pick = int(cands[int(np.argmax(gaps))])
    return float(best + base), float(padded[pick]), float(padded[pick + 1])


def mask_key(mask: np.ndarray) -> bytes:
    """A short digest of a bool mask, to key caches of work on the rows it selects
    (masks of one length: the bits alone, padded by ``packbits``, tell them apart)."""
    return hashlib.blake2b(np.packbits(mask).tobytes(), digest_size=16).digest()


def _ranks(ok: np.ndarray, by: np.ndarray) -> np.ndarray:
    """Ranks of the counted rows in the order ``by`` (per feature, (m, k)) among each
    feature's own pairs (``ok``): a pair left out lowers the rank of every row after it."""
    k = ok.shape[1]
    dropped = ~np.take_along_axis(ok, by, axis=1)
    r = np.empty(ok.shape)
    np.put_along_axis(r, by, np.arange(k, dtype=np.float64)[None, :] - (np.cumsum(dropped, axis=1) - dropped), axis=1)
    return r


class SortedColumns:
    """Many features' values, sorted once, for repeated single-cut searches
    over the same rows with different weights (zero: a row not counted) —
    the inner loop of L3, where sorting would otherwise dominate.

    Features that order the rows alike (monotone transforms of each other,
    ties included) score alike in every such search, so only one
    representative of each is searched; scores are mapped back to all.
    """

    def __init__(self, values: np.ndarray) -> None:
        self.values = values
        m, rows = values.shape
        asc, sorted_asc, finite_count = sorted_rows(values, stable=True)  # finite ascending, then the rest
        # Descending: the finite part reversed, non-finite rows still last
        # (they are never on an atom's true side).
        flip = _reversed_finite(rows, finite_count)
        desc = np.take_along_axis(asc, flip, axis=1)
        sorted_desc = np.take_along_axis(sorted_asc, flip, axis=1)
        ok_asc = allowed_cuts(sorted_asc, finite_count)
        # One representative per ordering, found by two random 64-bit
        # fingerprints of the order and its ties (collisions ~ m^2 / 2^128).
        rng = np.random.default_rng(0x5EED)
        with np.errstate(over="ignore"):
            prints = [
                (asc.astype(np.int64) * rng.integers(1, 2**62, rows)).sum(axis=1)
                + (ok_asc.astype(np.int64) * rng.integers(1, 2**62, rows + 1)).sum(axis=1)
                for _ in range(2)
            ]
        _, first, inverse = np.unique(np.stack(prints, axis=1), axis=0, return_index=True, return_inverse=True)
        self._first = first
        self._inverse = inverse.reshape(-1)
        self._by_dir = {
            True: (asc[first], ok_asc[first]),
            False: (desc[first], allowed_cuts(sorted_desc, finite_count)[first]),
        }
        # the representatives' values in each order (non-finite: +inf, last), to
        # find the allowed cuts among a subset of the rows
        self._sorted_vals = {True: sorted_asc[first], False: sorted_desc[first]}
        self._cache: dict[bytes, dict[bool, tuple[np.ndarray, np.ndarray]]] = {}

    def _counted(self, counted: np.ndarray, upper: bool, always: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """The representatives' orders restricted to the ``counted`` rows, and the
        cuts allowed between them (between distinct values, not past the finite
        ones); all rows where nearly all are counted, unless ``always``."""
        order, ok = self._by_dir[upper]
        m, rows = order.shape
        k = int(counted.sum())
        if k > 0.8 * rows and not always:  # not worth compressing: the uncounted rows add zeros
            return order, ok
        # One search step asks for the same rows several times (both directions,
        # correlations): compress once, ascending, and keep the last few.
        key = mask_key(counted)
        hit = self._cache.get(key)
        if hit is None:
            asc = self._by_dir[True][0]
            keep = counted[asc]
            sub = asc[keep].reshape(m, k)
            vals = self._sorted_vals[True][keep].reshape(m, k)
            finite = np.isfinite(vals).sum(axis=1)
            # descending: the finite part reversed, non-finite rows still last
            flip = _reversed_finite(k, finite)
            hit = {}
            for up, (o, v) in ((True, (sub, vals)), (False, (np.take_along_axis(sub, flip, axis=1),
                                                                 np.take_along_axis(vals, flip, axis=1)))):
                hit[up] = (o, allowed_cuts(v, finite))
            if len(self._cache) >= 4:
                self._cache.pop(next(iter(self._cache)))
            self._cache[key] = hit
        return hit[upper]

    def correlations(self, counted: np.ndarray, us: np.ndarray) -> np.ndarray:
        """Per input (rows of ``us``, (inputs, rows)) and feature, Spearman's rank
        correlation over the ``counted`` rows (ranks among those rows; pairs with a
        non-finite value left out; 0 where it is undefined): (inputs, features).

        The features' ranks are found once for every input finite on the counted
        rows, and a feature finite on all of them ranks an input's rows as every
        such feature does; the sums are those of one input alone, so the numbers
        are the same bit for bit however many inputs are asked at once."""
        out = np.zeros((us.shape[0], self.values.shape[0]))
        # Features of one ordering (ties and non-finite rows included) rank the rows
        # alike, so each representative's correlation is its group's.
        order, _ = self._counted(counted, True, always=True)
        m, k = order.shape
        if k < 2 or not us.shape[0]:
            return out
        where = np.full(self.values.shape[1], -1, dtype=np.int64)
        cols = np.flatnonzero(counted)
        where[cols] = np.arange(k)
        finite = np.isfinite(self.values[self._first][:, cols])
        by_feature = where[order]
        shared: tuple[np.ndarray, np.ndarray] | None = None  # a's centred ranks and count, for inputs finite throughout
        for i in range(us.shape[0]):
            uc = us[i, cols]
            u_finite = np.isfinite(uc)
            ok = finite if u_finite.all() else finite & u_finite[None, :]
            if shared is None or ok is not finite:
                a = _ranks(ok, by_feature)
                cnt = np.maximum(ok.sum(axis=1), 1)
                ma = np.where(ok, a, 0.0).sum(axis=1) / cnt
                da = np.where(ok, a - ma[:, None], 0.0)
                if ok is finite:
                    shared = (da, cnt)
            else:
                da, cnt = shared
            by_u = np.argsort(np.where(u_finite, uc, np.inf), kind="stable")
            # a feature with every pair kept ranks u's rows by position alone
            plain = ok.all(axis=1)
            ru = np.empty(ok.shape)
            position = np.empty(k)
            position[by_u] = np.arange(k, dtype=np.float64)
            ru[plain] = position
            if not plain.all():
                ru[~plain] = _ranks(ok[~plain], np.broadcast_to(by_u, (int((~plain).sum()), k)))
            mb = np.where(ok, ru, 0.0).sum(axis=1) / cnt
            db = np.where(ok, ru - mb[:, None], 0.0)
            with np.errstate(invalid="ignore", divide="ignore"):
                rho = (da * db).sum(axis=1) / np.sqrt((da * da).sum(axis=1) * (db * db).sum(axis=1))
            out[i] = np.where(np.isfinite(rho), rho, 0.0)[self._inverse]
        return out

    def foil(self, pos: np.ndarray, neg: np.ndarray, upper: bool):  # noqa: ANN201
        """Per feature, the cut of ``feature < x`` (upper) or ``feature > x`` with
        the best FOIL gain over rows weighted ``pos`` (where the atom should
        hold) and ``neg`` (where it should not; zero weight: not counted):
        ``tp * (log p' - log p)``, ``p'`` the Laplace precision of the rows the
        atom keeps and ``p`` that of all counted rows. Returns (gain, tp, fp,
        value of the last row kept, value of the first row dropped; NaN where
        there is none) — a rule learner's measure (Quinlan's FOIL), which grows
        a conjunction towards precision without giving up coverage."""
        # Only rows of nonzero weight matter; with few of them (a conjunction's
        # later atoms) scoring the compressed orders is much cheaper.
        order, ok = self._counted((pos > 0) | (neg > 0), upper)
        m, rows = order.shape
        tp = np.zeros((m, rows + 1))
        fp = np.zeros((m, rows + 1))
        np.cumsum(pos[order], axis=1, out=tp[:, 1:])
        np.cumsum(neg[order], axis=1, out=fp[:, 1:])
        gain = foil_gain(tp, fp, float(pos.sum()), float(neg.sum()))
        gain[~ok | (tp <= 0)] = -np.inf
        idx = np.argmax(gain, axis=1)
        r = np.arange(m)
        best, tp_b, fp_b = gain[r, idx], tp[r, idx], fp[r, idx]
        last_row = np.where(idx > 0, order[r, np.maximum(idx - 1, 0)], -1)[self._inverse]
        next_row = np.where(idx < rows, order[r, np.minimum(idx, rows - 1)], -1)[self._inverse]
        feats = np.arange(self.values.shape[0])
        inc = np.where(last_row >= 0, self.values[feats, np.maximum(last_row, 0)], np.nan)
        exc = np.where(next_row >= 0, self.values[feats, np.maximum(next_row, 0)], np.nan)
        exc = np.where(np.isfinite(exc), exc, np.nan)
        inv = self._inverse
        return best[inv], tp_b[inv], fp_b[inv], inc, exc

