"""Scoring: predicted next actions against demonstrated ones.

Takes: predicted action codes and a :class:`ldips.data.demos.Demos` table.
Returns: :class:`Score` — accuracy, balanced accuracy (mean recall over the
demonstrated next actions) and a per-transition table ``start -> next``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ldips.data.demos import Demos


@dataclass(frozen=True, slots=True)
class Transition:
    start: str
    next: str
    n: int
    correct: int

    def as_json(self) -> dict[str, object]:
        return {"start": self.start, "next": self.next, "n": self.n, "correct": self.correct}


@dataclass(frozen=True, slots=True)
class Score:
    rows: int
    correct: int
    accuracy: float
    balanced_accuracy: float
    transitions: tuple[Transition, ...]

    def as_json(self) -> dict[str, object]:
        return {
            "rows": self.rows,
            "correct": self.correct,
            "accuracy": self.accuracy,
            "balanced_accuracy": self.balanced_accuracy,
            "transitions": [t.as_json() for t in self.transitions],
        }

    def measure(self, balanced: bool) -> float:
        """The accuracy a target (``--min-accuracy``) is measured in: class-balanced or plain."""
        return self.balanced_accuracy if balanced else self.accuracy

    def meets(self, target: float | None, balanced: bool) -> bool:
        """Whether :meth:`measure` reaches ``target`` (a rounding error short counts); None: nothing
        was asked, which is always met."""
        return target is None or self.measure(balanced) >= target - 1e-12


def score(predicted: np.ndarray, demos: Demos) -> Score:
    right = predicted == demos.next
    rows = demos.n
    k = len(demos.actions)
    # Counts per (start, next) pair in one pass: index = start * k + next.
    pair = demos.start * k + demos.next
    n_pair = np.bincount(pair, minlength=k * k)
    c_pair = np.bincount(pair, weights=right, minlength=k * k).astype(np.int64)
    transitions = tuple(
        Transition(demos.actions[i // k], demos.actions[i % k], int(n_pair[i]), int(c_pair[i]))
        for i in np.flatnonzero(n_pair)
    )
    n_next = np.bincount(demos.next, minlength=k)
    c_next = np.bincount(demos.next, weights=right, minlength=k)
    present = n_next > 0
    balanced = float(np.mean(c_next[present] / n_next[present])) if present.any() else 0.0
    correct = int(right.sum())
    return Score(rows, correct, correct / rows if rows else 0.0, balanced, transitions)


#: Rows by which a predicted switch may precede or follow a demonstrated one and still find it.
CHANGE_WINDOW = 2


@dataclass(frozen=True, slots=True)
class Changes:
    """How a program's switches line up with the demonstrated ones (open loop, on the
    demonstrated start actions): a demonstrated change ``start -> next`` is *found*
    when the program switches to ``next`` at most ``window`` rows before or after it in
    the same episode; a *false alarm* is a row where the program switches and no
    demonstrated change to the same action lies that close."""

    decisions: int
    changes: int
    found: int
    false_alarms: int
    window: int = CHANGE_WINDOW

    @property
    def found_rate(self) -> float:
        return self.found / self.changes if self.changes else 1.0

    @property
    def false_alarms_per_1000(self) -> float:
        return 1000.0 * self.false_alarms / self.decisions if self.decisions else 0.0

    def as_json(self) -> dict[str, object]:
        return {"decisions": self.decisions, "changes": self.changes, "found": self.found,
                "false_alarms": self.false_alarms, "window": self.window, "found_rate": self.found_rate,
                "false_alarms_per_1000": self.false_alarms_per_1000}


def changes(predicted: np.ndarray, demos: Demos, window: int = CHANGE_WINDOW) -> Changes:
    """:class:`Changes` of ``predicted`` on ``demos`` (rows in time order within each
    episode; without an episode column the table is one episode)."""
    n = demos.n
    episode = np.zeros(n, dtype=np.int64) if demos.episode is None else np.asarray(demos.episode, dtype=np.int64)
    predicted = np.asarray(predicted, dtype=np.int64)
    changed = demos.next != demos.start
    switched = predicted != demos.start
    found = np.zeros(n, dtype=bool)
    matched = np.zeros(n, dtype=bool)
    for lag in range(-window, window + 1):
        # row i against row j = i + lag of the same episode
        lo, hi = max(0, -lag), min(n, n - lag)
        if hi <= lo:
            continue
        i = np.arange(lo, hi)
        j = i + lag
        same = (episode[i] == episode[j]) & (predicted[j] == demos.next[i])
        found[i] |= changed[i] & switched[j] & same
        matched[j] |= changed[i] & switched[j] & same
    return Changes(n, int(changed.sum()), int(found.sum()), int((switched & ~matched).sum()), window)
