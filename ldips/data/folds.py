"""Cross-validation by episode: folds, the held-out measure, and the summary figures.

Takes: the demonstrations (their ``episode`` column; without one, every row
is its own episode), the number of folds asked for (``--cv K``; ``None``:
the default), a seed; later, held-out predictions.
Returns: a fold number per row (:func:`folds`), each row's next decision
among a set of rows (:func:`successors`) and the rows just before a
switch (:func:`lead_in`), the measure that compares
candidate predicates on rows they were not fitted to (:class:`Tally`:
pooled true/false positives and misses, F1), and :class:`CrossValidation`,
the cross-validated accuracy and per-transition recall the summary prints
beside the training figures.

A switch is judged as a change in time, not as one row: a predicted switch
up to :data:`EARLY` decisions before a demonstrated one (same episode, same
start action) finds it and is no false alarm (:meth:`Tally.near`) — with
noisy inputs the moment a condition starts to hold jitters by a row or two,
and a row-exact measure would prefer conditions that fire early and often.

Folds split *episodes*, never rows of one episode: consecutive rows of a
trajectory are nearly equal, so a row-wise split would let a predicate
be judged on near-copies of its training rows. Episodes are dealt to folds
round-robin in a seeded random order, so folds are as even as the episodes
allow and the same seed gives the same folds.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ldips.data.demos import Demos
from ldips.data.score import Score, score

#: Folds when --cv is not given, if the demonstrations have enough episodes.
DEFAULT_FOLDS = 5
#: Fewer episodes than this: no cross-validation by default. From 3 to 5 episodes each
#: fold holds one (leave one episode out): with a few demonstrations of a rare switch
#: that still finds far more of them in unseen episodes than fitting all rows does
#: (benchmarks/bench_rare.py with --train 3).
MIN_EPISODES = 3
#: A predicted switch this many decisions (rows) before a demonstrated one still finds it.
EARLY = 3


def successors(rows: np.ndarray, demos: Demos) -> np.ndarray:
    """For each of ``rows`` (ascending global row indices), the position in
    ``rows`` of the next decision of the same episode when it is among them,
    else -1 (rows of another start action break the chain)."""
    after = np.full(rows.shape[0], -1, dtype=np.int64)
    if rows.shape[0] > 1 and demos.episode is not None:
        ep = np.asarray(demos.episode)[rows]
        linked = (rows[1:] == rows[:-1] + 1) & (ep[1:] == ep[:-1])
        after[:-1][linked] = np.flatnonzero(linked) + 1
    return after


def episodes_of(demos: Demos) -> np.ndarray:
    """The episode of every row (every row its own when there is no episode column)."""
    if demos.episode is None:
        return np.arange(demos.n, dtype=np.int64)
    return np.asarray(demos.episode, dtype=np.int64)


def fold_count(demos: Demos, asked: int | None) -> int:
    """Folds to use: ``asked`` (0 or 1: none) capped by the episodes; by
    default :data:`DEFAULT_FOLDS` when there are at least :data:`MIN_EPISODES` episodes."""
    episodes = len(np.unique(episodes_of(demos))) if demos.n else 0
    if asked is None:
        return min(DEFAULT_FOLDS, episodes) if episodes >= MIN_EPISODES else 0
    return 0 if asked < 2 else min(asked, episodes) if episodes >= 2 else 0


def folds(demos: Demos, k: int, seed: int = 0) -> np.ndarray | None:
    """Fold number (0..k-1) of every row, by episode; None when ``k < 2``."""
    if k < 2:
        return None
    ep = episodes_of(demos)
    ids = np.unique(ep)
    order = np.random.default_rng(seed).permutation(len(ids))
    fold_of_episode = np.empty(len(ids), dtype=np.int64)
    fold_of_episode[order] = np.arange(len(ids)) % k
    return fold_of_episode[np.searchsorted(ids, ep)]


def _ahead(after: np.ndarray, early: int):  # noqa: ANN202 - an iterator of (bool, int64) arrays
    """For k = 1..early: (rows having a k-th next decision, its position)."""
    src = np.arange(after.shape[0])
    for _ in range(early):
        step = np.full(src.shape[0], -1, dtype=np.int64)
        valid = src >= 0
        step[valid] = after[src[valid]]
        src = step
        has = src >= 0
        if not has.any():
            return
        yield has, src


def lead_in(wanted: np.ndarray, after: np.ndarray, early: int = EARLY) -> np.ndarray:
    """The rows not wanted themselves with a wanted row at most ``early``
    decisions later (``after``: :func:`successors`): the moments just before a
    demonstrated switch, where switching is early, not wrong."""
    out = np.zeros(wanted.shape[0], dtype=bool)
    if after.shape[0] != wanted.shape[0]:
        return out
    for has, src in _ahead(after, early):
        out[has] |= wanted[src[has]]
    return out & ~wanted


@dataclass(frozen=True)
class Tally:
    """Held-out decisions of a predicate: weighted hits, false alarms, misses."""

    tp: float = 0.0
    fp: float = 0.0
    fn: float = 0.0

    @staticmethod
    def of(predicted: np.ndarray, wanted: np.ndarray) -> Tally:
        return Tally(float((predicted & wanted).sum()), float((predicted & ~wanted).sum()),
                     float((~predicted & wanted).sum()))

    @staticmethod
    def near(predicted: np.ndarray, wanted: np.ndarray, judged: np.ndarray, after: np.ndarray,
             early: int = EARLY) -> Tally:
        """Over the ``judged`` rows: a wanted row is a hit when the prediction
        holds there or at most ``early`` decisions before it (``after``: each
        row's next decision, :func:`successors`), else a miss; a predicted row
        not wanted is a false alarm unless a wanted row follows within
        ``early`` decisions. With no links (``after`` all -1) this is :meth:`of`."""
        p = predicted & judged
        y = wanted & judged
        if after.shape[0] != p.shape[0]:  # no links known: row by row
            return Tally.of(p, y)
        hit = p.copy()  # a wanted row with the prediction at or shortly before it
        soon = y.copy()  # a row with a wanted row at or shortly after it
        for has, src in _ahead(after, early):
            hit[src[has & p]] = True  # predicted at j, wanted k rows later: found
            soon[has] |= y[src[has]]
        tp = float((y & hit).sum())
        return Tally(tp, float((p & ~y & ~soon).sum()), float(y.sum()) - tp)

    def __add__(self, other: Tally) -> Tally:
        return Tally(self.tp + other.tp, self.fp + other.fp, self.fn + other.fn)

    @property
    def f1(self) -> float:
        """2 tp / (2 tp + fp + fn): a transition found, without flooding the rest
        with false alarms (1 when there is nothing to find and nothing is claimed)."""
        denominator = 2 * self.tp + self.fp + self.fn
        return 2 * self.tp / denominator if denominator else 1.0

    @property
    def recall(self) -> float:
        return self.tp / (self.tp + self.fn) if self.tp + self.fn else 1.0


@dataclass(frozen=True)
class CrossValidation:
    """The program's decisions on rows predicted by predicates fitted without their episodes."""

    folds: int
    score: Score  # accuracy, balanced accuracy and per transition, as for the training rows
    note: str = ""

    def as_json(self) -> dict[str, object]:
        return {"folds": self.folds, **self.score.as_json(), "note": self.note}


def cross_validation(predicted: np.ndarray, demos: Demos, k: int, note: str = "") -> CrossValidation:
    return CrossValidation(k, score(predicted, demos), note)
