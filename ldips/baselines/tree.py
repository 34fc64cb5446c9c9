"""The decision-tree baselines: on the raw inputs, and on the feature bank LDIPS enumerates.

Stage: baselines. Takes :class:`~ldips.data.demos.Demos` (with an ``episode``
column), the :class:`~ldips.lang.checker.Header` they were read against, a
feature depth (``None``: raw inputs) and a :class:`TreeConfig`.
Returns: :class:`TreePolicy` — a stateless batch policy
``policy(start, inputs) -> next`` — and a :class:`TreeReport`.

Columns. *Raw*: the inputs flattened (vectors as components, booleans
0/1) and the current action one-hot. *Bank*: every scalar feature
:func:`ldips.synth.l2.bank.enumerate_features` yields for the header at that
depth (dimension and signature pruning on, as LDIPS enumerates them), the
boolean inputs 0/1, and the current action one-hot. A bank feature is
evaluated on new states with the evaluator (:func:`ldips.lang.interp.values`),
so the tree reads the same numbers a program would.

Training. scikit-learn's CART (Gini) for every pair of maximum depth and
minimum leaf size of the config, scored by K-fold cross-validation over
whole episodes (each episode is held out once; the folds are drawn with
the seed): the pair whose held-out predictions have the best balanced
accuracy wins (the demonstrations are mostly "keep doing the same", so
plain accuracy would crown a tree that never switches; ties: accuracy,
then fewer leaves, then shallower). The final tree is grown with that
pair on every episode. The fitted tree is kept as arrays and run
with numpy, bit for bit as scikit-learn predicts (float32 inputs, ``<=``
thresholds); non-finite feature values are read as ±1e30 (NaN as 0).
"""

from __future__ import annotations

import time
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field

import numpy as np

from ldips.lang import nodes as n
from ldips.baselines import require
from ldips.baselines.data import (
    Accuracy,
    Column,
    accuracy,
    change_weights,
    check_demos,
    encoding_for,
    episode_rows,
    rows_of,
)
from ldips.lang.header import Header
from ldips.data.demos import Demos
from ldips.lang.types import Bool

_BIG = 1e30


@dataclass(frozen=True)
class TreeConfig:
    max_depths: tuple[int | None, ...] = (1, 2, 3, 4, 5, 6, 8, 10, 12, None)
    min_leaves: tuple[int, ...] = (1, 2, 5, 10, 20, 50)
    folds: int = 5  # cross-validation folds over episodes (at most one per episode)
    seed: int = 0
    #: weight the rows where the demonstrator switched action so that they count as much, in
    #: total, as the rows where it kept its action (``ldips.baselines.data.change_weights``)
    change_weight: bool = True
    #: what the cross-validation selects on: "transitions" (held-out transition-balanced
    #: accuracy) or "balanced" (held-out balanced accuracy over the next action)
    select: str = "transitions"


@dataclass(frozen=True, slots=True)
class Start:
    """The column "the current action is ``code``" (1 or 0)."""

    code: int

    @property
    def label(self) -> str:
        return f"start=={self.code}"


@dataclass(frozen=True, slots=True)
class BankFeature:
    """An enumerated feature: an expression over the inputs."""

    expr: n.Expr
    text: str

    @property
    def label(self) -> str:
        return self.text


TreeColumn = Column | Start | BankFeature


def column_values(col: TreeColumn, start: np.ndarray, inputs: Mapping[str, np.ndarray],
                  actions: tuple[str, ...]) -> np.ndarray:
    """float64 (n,) values of one column."""
    match col:
        case Start(code=code):
            return (np.asarray(start) == code).astype(np.float64)
        case Column():
            return col.values(inputs)
        case BankFeature(expr=expr):
            from ldips.lang.interp import values

            return np.asarray(values(expr, inputs, np.asarray(start, dtype=np.int64), actions), dtype=np.float64)
    raise TypeError(f"not a tree column: {col!r}")


def _as_tree_input(x: np.ndarray) -> np.ndarray:
    """What the tree compares: finite float32 (scikit-learn fits on float32)."""
    return np.nan_to_num(x, nan=0.0, posinf=_BIG, neginf=-_BIG).astype(np.float32)


@dataclass(frozen=True, eq=False)
class TreePolicy:
    """A fitted tree as arrays; a picklable, stateless batch policy."""

    actions: tuple[str, ...]
    columns: tuple[TreeColumn, ...]  # only the columns the tree splits on
    feature: np.ndarray  # int64 (nodes,): index into columns; -1 at a leaf
    threshold: np.ndarray  # float64 (nodes,): go left when value <= threshold
    left: np.ndarray  # int64 (nodes,)
    right: np.ndarray  # int64 (nodes,)
    leaf_action: np.ndarray  # int64 (nodes,): action code decided at a leaf
    depth: int
    leaves: int

    def matrix(self, start: np.ndarray, inputs: Mapping[str, np.ndarray]) -> np.ndarray:
        cols = [column_values(c, start, inputs, self.actions) for c in self.columns]
        x = np.column_stack(cols) if cols else np.zeros((len(start), 0))
        return _as_tree_input(x)

    def decide(self, x: np.ndarray) -> np.ndarray:
        """Action codes for rows of :meth:`matrix` (float32 (n, columns))."""
        node = np.zeros(x.shape[0], dtype=np.int64)
        rows = np.arange(x.shape[0])
        for _ in range(self.depth):
            f = self.feature[node]
            inner = f >= 0
            if not inner.any():
                break
            r, nd = rows[inner], node[inner]
            go_left = x[r, self.feature[nd]].astype(np.float64) <= self.threshold[nd]
            node[inner] = np.where(go_left, self.left[nd], self.right[nd])
        return self.leaf_action[node]

    def __call__(self, start: np.ndarray, inputs: Mapping[str, np.ndarray]) -> np.ndarray:
        return self.decide(self.matrix(start, inputs))

    def describe(self) -> str:
        """The tree as indented text (``if``/``else`` on column labels)."""
        lines: list[str] = []

        def walk(node: int, indent: str) -> None:
            if self.feature[node] < 0:
                lines.append(f"{indent}{self.actions[int(self.leaf_action[node])]}")
                return
            label = self.columns[int(self.feature[node])].label
            lines.append(f"{indent}if {label} <= {float(self.threshold[node]):.6g}:")
            walk(int(self.left[node]), indent + "  ")
            lines.append(f"{indent}else:  # {label} > {float(self.threshold[node]):.6g}")
            walk(int(self.right[node]), indent + "  ")

        walk(0, "")
        return "\n".join(lines)


@dataclass(frozen=True)
class TreeReport:
    config: TreeConfig
    bank_depth: int | None
    columns: int  # columns offered to the tree
    episodes: int
    rows: int
    folds: int
    max_depth: int | None  # chosen
    min_leaf: int  # chosen
    heldout: Accuracy  # of the chosen pair: every row predicted by the fold that held its episode out
    training: Accuracy  # of the final tree, on every row
    depth: int
    leaves: int
    used: tuple[str, ...]  # labels of the columns the final tree splits on
    grid: tuple[dict[str, object], ...] = field(default=())  # held-out accuracy of every pair tried
    seconds: float = 0.0
    sklearn_version: str = ""

    def as_json(self) -> dict[str, object]:
        return {
            "config": asdict(self.config), "bank_depth": self.bank_depth, "columns": self.columns,
            "episodes": self.episodes, "rows": self.rows, "folds": self.folds,
            "max_depth": self.max_depth, "min_leaf": self.min_leaf, "heldout": self.heldout.as_json(),
            "training": self.training.as_json(), "depth": self.depth, "leaves": self.leaves,
            "used": list(self.used), "grid": list(self.grid), "seconds": self.seconds,
            "sklearn_version": self.sklearn_version,
        }


def tree_columns(header: Header, demos: Demos, bank_depth: int | None) -> tuple[list[TreeColumn], np.ndarray]:
    """The columns offered to the tree and their values on every demonstration row."""
    actions = tuple(header.actions)
    cols: list[TreeColumn]
    if bank_depth is None:
        raw = list(encoding_for(header).columns)
        cols = list(raw)
        values = [c.values(demos.inputs) for c in raw]
    else:
        from ldips.synth.l2.bank import enumerate_features

        fs = enumerate_features(header, demos.inputs, bank_depth)
        cols = [BankFeature(f.expr, f.text) for f in fs.scalars]
        values = [np.asarray(f.values, dtype=np.float64) for f in fs.scalars]
        bools = [Column(name, None) for name, typ in header.inputs if isinstance(typ, Bool)]
        cols += bools
        values += [c.values(demos.inputs) for c in bools]
    starts = [Start(k) for k in range(len(actions))]
    cols += starts
    values += [(demos.start == s.code).astype(np.float64) for s in starts]
    return cols, np.column_stack(values)


def train_tree(demos: Demos, header: Header, bank_depth: int | None = None,
               config: TreeConfig = TreeConfig()) -> tuple[TreePolicy, TreeReport]:
    """Fit the tree baseline; ``bank_depth`` None for raw inputs, else the feature depth."""
    require("tree")
    import sklearn
    from sklearn.tree import DecisionTreeClassifier

    t0 = time.perf_counter()
    check_demos(demos, header)
    episodes = episode_rows(demos)
    folds = episode_folds(len(episodes), config.folds, config.seed)
    cols, raw = tree_columns(header, demos, bank_depth)
    x = _as_tree_input(raw)
    y = demos.next.astype(np.int64)

    if config.select not in ("transitions", "balanced"):
        raise ValueError(f"TreeConfig.select must be 'transitions' or 'balanced', not {config.select!r}")

    def fit(rows: np.ndarray, depth: int | None, leaf: int) -> DecisionTreeClassifier:
        clf = DecisionTreeClassifier(max_depth=depth, min_samples_leaf=leaf, random_state=config.seed)
        w = change_weights(demos.start[rows], y[rows]) if config.change_weight else None
        return clf.fit(x[rows], y[rows], sample_weight=w)

    everything = np.arange(len(episodes))
    grid: list[dict[str, object]] = []
    best: tuple | None = None
    for depth in config.max_depths:
        for leaf in config.min_leaves:
            predicted = np.empty(demos.n, dtype=np.int64)
            leaves = []
            for held in folds:
                held_rows = rows_of(episodes, held)
                clf = fit(rows_of(episodes, np.setdiff1d(everything, held)), depth, leaf)
                predicted[held_rows] = clf.predict(x[held_rows])
                leaves.append(int(clf.get_n_leaves()))
            acc = accuracy(predicted, demos.start, y)
            mean_leaves = float(np.mean(leaves))
            grid.append({"max_depth": depth, "min_leaf": leaf, "heldout_balanced_accuracy": acc.balanced_accuracy,
                         "heldout_transition_balanced": acc.transition_balanced,
                         "heldout_accuracy": acc.accuracy, "mean_leaves": mean_leaves})
            first = acc.transition_balanced if config.select == "transitions" else acc.balanced_accuracy
            rank = (-first, -acc.accuracy, mean_leaves, depth if depth is not None else 1 << 30)
            if best is None or rank < best[0]:
                best = (rank, depth, leaf, acc)
    assert best is not None
    _, depth, leaf, heldout = best
    clf = fit(np.concatenate(episodes), depth, leaf)
    policy = _policy(clf, tuple(header.actions), cols)
    training = accuracy(policy.decide(policy.matrix(demos.start, demos.inputs)), demos.start, y)
    report = TreeReport(config, bank_depth, len(cols), len(episodes), demos.n, len(folds), depth, leaf, heldout,
                        training, policy.depth, policy.leaves, tuple(c.label for c in policy.columns),
                        tuple(grid), time.perf_counter() - t0, sklearn.__version__)
    return policy, report


def episode_folds(count: int, folds: int, seed: int) -> list[np.ndarray]:
    """Episode indices in ``min(folds, count)`` groups of near-equal size, shuffled by ``seed``."""
    if count < 2:
        raise ValueError(f"cross-validation needs at least 2 episodes; the demonstrations have {count}")
    k = max(2, min(folds, count))
    perm = np.random.default_rng(seed).permutation(count)
    return [np.sort(part) for part in np.array_split(perm, k)]


def _policy(clf, actions: tuple[str, ...], cols: list[TreeColumn]) -> TreePolicy:  # noqa: ANN001
    """The fitted tree as arrays over only the columns it uses."""
    t = clf.tree_
    feature = t.feature.astype(np.int64)
    leaf = t.children_left == -1
    used = sorted({int(f) for f in feature[~leaf]})
    remap = {f: k for k, f in enumerate(used)}
    feature = np.array([-1 if is_leaf else remap[int(f)] for f, is_leaf in zip(feature, leaf)], dtype=np.int64)
    classes = clf.classes_.astype(np.int64)
    leaf_action = classes[np.argmax(t.value[:, 0, :], axis=1)]
    return TreePolicy(actions, tuple(cols[f] for f in used), feature, t.threshold.astype(np.float64),
                      t.children_left.astype(np.int64), t.children_right.astype(np.int64), leaf_action,
                      int(clf.get_depth()), int(clf.get_n_leaves()))
