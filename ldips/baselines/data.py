"""Demonstrations as learning data: flat input columns, episodes, a held-out split.

Stage: baselines, shared data preparation (numpy only).
Takes: a :class:`~ldips.lang.checker.Header` (typed inputs and actions) and
:class:`~ldips.data.demos.Demos` read against it, or a policy's ``inputs``
mapping at run time.
Returns: float64 matrices whose columns are the inputs flattened (a
``vec`` input gives its ``.x`` and ``.y`` components, a ``bool`` 0 or 1),
optionally followed by the current action one-hot; the rows of each
episode in time order; and a seeded split of whole episodes.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from ldips.lang.header import Header
from ldips.data.demos import Demos
from ldips.lang.types import Bool, Num, Vec


@dataclass(frozen=True, slots=True)
class Column:
    """One flat input column: an input, and its component for a vector."""

    name: str
    component: int | None  # 0 (.x) or 1 (.y) for a vec input; None for num and bool

    @property
    def label(self) -> str:
        return self.name if self.component is None else f"{self.name}.{'xy'[self.component]}"

    def values(self, inputs: Mapping[str, np.ndarray]) -> np.ndarray:
        v = np.asarray(inputs[self.name])
        if self.component is not None:
            v = v[:, self.component]
        return v.astype(np.float64)


@dataclass(frozen=True, slots=True)
class Encoding:
    """How a header's inputs become columns (the same at training and run time)."""

    actions: tuple[str, ...]
    columns: tuple[Column, ...]

    @property
    def labels(self) -> tuple[str, ...]:
        return tuple(c.label for c in self.columns)

    @property
    def width(self) -> int:
        """Columns of :meth:`with_start`: the inputs, then one per action."""
        return len(self.columns) + len(self.actions)

    def inputs_matrix(self, inputs: Mapping[str, np.ndarray]) -> np.ndarray:
        """float64 (n, len(columns))."""
        if not self.columns:
            return np.zeros((0, 0))
        return np.column_stack([c.values(inputs) for c in self.columns])

    def with_start(self, start: np.ndarray, inputs: Mapping[str, np.ndarray]) -> np.ndarray:
        """float64 (n, width): the inputs, then the current action one-hot."""
        return np.hstack([self.inputs_matrix(inputs), one_hot(start, len(self.actions))])


def one_hot(codes: np.ndarray, k: int) -> np.ndarray:
    codes = np.asarray(codes, dtype=np.int64)
    out = np.zeros((codes.shape[0], k))
    out[np.arange(codes.shape[0]), codes] = 1.0
    return out


def encoding_for(header: Header) -> Encoding:
    """Every input of ``header``: num and bool one column each, vec two."""
    cols: list[Column] = []
    for name, typ in header.inputs:
        if isinstance(typ, Vec):
            cols += [Column(name, 0), Column(name, 1)]
        elif isinstance(typ, (Num, Bool)):
            cols.append(Column(name, None))
    return Encoding(tuple(header.actions), tuple(cols))


def check_demos(demos: Demos, header: Header) -> None:
    """ValueError unless ``demos`` were read against ``header`` (same actions, every input)."""
    if tuple(demos.actions) != tuple(header.actions):
        raise ValueError(f"the demonstrations' actions are {', '.join(demos.actions)}; "
                         f"the header's are {', '.join(header.actions)}")
    missing = [name for name, _ in header.inputs if name not in demos.inputs]
    if missing:
        raise ValueError(f"the demonstrations have no column for {', '.join(missing)}")


def episode_rows(demos: Demos) -> list[np.ndarray]:
    """Row indices of each episode (ascending episode number), in time order.

    Rows are ordered by the ``t`` column where there is one (a stable sort, so
    equal times keep file order), else by their order in the file.
    """
    if demos.episode is None:
        raise ValueError("the demonstrations have no episode column: sequences need one")
    keys = (demos.episode,) if demos.t is None else (demos.t, demos.episode)
    order = np.lexsort(keys)  # last key is primary: episode, then t
    ep = demos.episode[order]
    cut = np.flatnonzero(np.diff(ep)) + 1
    return [np.ascontiguousarray(part) for part in np.split(order, cut)]


def split_episodes(count: int, holdout: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """(training, held-out) episode indices: ``holdout`` of ``count`` episodes,
    at least one each way, drawn with ``seed``; both sorted."""
    if count < 2:
        raise ValueError(f"a held-out split needs at least 2 episodes; the demonstrations have {count}")
    k = min(count - 1, max(1, int(round(count * holdout))))
    perm = np.random.default_rng(seed).permutation(count)
    return np.sort(perm[k:]), np.sort(perm[:k])


def rows_of(episodes: Sequence[np.ndarray], which: np.ndarray) -> np.ndarray:
    """The demonstration rows of the chosen episodes, concatenated."""
    if len(which) == 0:
        return np.zeros(0, dtype=np.int64)
    return np.concatenate([episodes[i] for i in which])


@dataclass(frozen=True)
class Accuracy:
    """Next-action agreement of predictions with demonstrations."""

    rows: int
    accuracy: float
    balanced_accuracy: float
    #: rows where the demonstrator changed action (next != start), and the share predicted
    changes: int
    change_recall: float
    #: the mean over transitions (start -> next pairs that occur) of the share predicted: every
    #: kind of switch counts as much as every kind of keeping an action (the change-aware score
    #: the baselines are selected on)
    transition_balanced: float = 1.0

    def as_json(self) -> dict[str, float | int]:
        return {"rows": self.rows, "accuracy": self.accuracy, "balanced_accuracy": self.balanced_accuracy,
                "changes": self.changes, "change_recall": self.change_recall,
                "transition_balanced": self.transition_balanced}


def accuracy(predicted: np.ndarray, start: np.ndarray, nxt: np.ndarray) -> Accuracy:
    right = predicted == nxt
    n = int(nxt.shape[0])
    classes = np.unique(nxt)
    balanced = float(np.mean([right[nxt == c].mean() for c in classes])) if n else 1.0
    change = nxt != start
    pairs = np.asarray(start, dtype=np.int64) * 1024 + np.asarray(nxt, dtype=np.int64)
    transitions = float(np.mean([right[pairs == p].mean() for p in np.unique(pairs)])) if n else 1.0
    return Accuracy(n, float(right.mean()) if n else 1.0, balanced,
                    int(change.sum()), float(right[change].mean()) if change.any() else 1.0, transitions)


def change_weights(start: np.ndarray, nxt: np.ndarray, cap: float = 100.0) -> np.ndarray:
    """Per-row weights that give the action changes (next != start) as much total weight as the
    rows that keep the action (each change row ``stays / changes``, at most ``cap``; 1 elsewhere):
    demonstrations are mostly "keep doing the same", and a learner fitted to rows unweighted
    can score well by never switching."""
    change = np.asarray(nxt) != np.asarray(start)
    k = int(change.sum())
    w = np.ones(change.shape[0])
    if 0 < k < change.shape[0]:
        w[change] = min(cap, (change.shape[0] - k) / k)
    return w
