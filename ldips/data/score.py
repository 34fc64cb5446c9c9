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

    def meets(self, target: float, balanced: bool) -> bool:
        """Whether :meth:`measure` reaches ``target`` (a rounding error short counts)."""
        return self.measure(balanced) >= target - 1e-12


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
