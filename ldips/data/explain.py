"""Explanations: why a program decides as it does on demonstrations (``ldips explain``).

Takes: a checked, hole-free program and a demonstration table read
against its header.
Returns: :class:`Explanation` — per branch the rows it claims (it is the
first branch whose condition holds) and how many of them it decides as
demonstrated; the misclassified rows, each with its row number, episode,
time, the demonstrated and the predicted action, the branch that fired and
the value of both sides of every comparison of that branch (and of the
first branch of the demonstrated action, which did not fire or was
shadowed) with the margin to it; the confusion matrix; and, for
:func:`plot`, every comparison's feature values on the rows reaching its
branch. Pure: no printing, no files (the plot is drawn by :func:`plot`).

A comparison's *margin* is how far its left side is on the side of the
threshold that makes it true, in the comparison's unit: ``d < 0.2`` with
``d = 0.15`` has margin ``+0.05``, with ``d = 0.21`` margin ``-0.01``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ldips.lang import nodes as n
from ldips.lang.checker import Checked
from ldips.data.demos import Demos
from ldips.lang.interp import values as eval_values
from ldips.lang.pretty import expr as pretty
from ldips.lang.header import Header
from ldips.lang.scaled import expr_written, shown, written_value
from ldips.lang.thresholds import FLIP, dim_of, literal_value, unit_text


@dataclass(frozen=True)
class Comparison:
    """One ``<  >  <=  >=`` comparison of a branch's condition."""

    branch: int
    text: str  # "dist(p_r, p_b) < 0.2"
    left: str
    op: str
    right: str
    unit: str
    line: int
    column: int
    #: float64 (n,): each side's value on every row, and the margin (see the module docstring).
    left_values: np.ndarray = field(repr=False, compare=False)
    right_values: np.ndarray = field(repr=False, compare=False)

    @property
    def threshold(self) -> float | None:
        """The right side when it is a constant (a threshold), else None."""
        r = self.right_values
        return float(r[0]) if r.size and np.all(r == r[0]) else None

    def margin(self, row: int) -> float:
        a, b = float(self.left_values[row]), float(self.right_values[row])
        return b - a if self.op in ("<", "<=") else a - b


@dataclass(frozen=True)
class BranchStats:
    index: int  # 0-based; len(branches) is the `else`
    action: str
    condition: str  # "" for the else
    line: int
    claimed: int  # rows for which this branch decides
    correct: int  # of those, decided as demonstrated

    @property
    def label(self) -> str:
        return "else" if not self.condition else f"branch {self.index + 1}"

    def as_json(self) -> dict[str, object]:
        return {"branch": self.index + 1 if self.condition else "else", "action": self.action,
                "condition": self.condition or None, "line": self.line, "claimed": self.claimed,
                "correct": self.correct, "accuracy": self.correct / self.claimed if self.claimed else None}


@dataclass(frozen=True)
class Compared:
    """One comparison on one row."""

    text: str
    left: float
    right: float
    margin: float
    holds: bool
    unit: str
    left_text: str = ""
    op: str = ""
    right_text: str = ""
    right_constant: bool = False
    line: int = 0
    column: int = 0

    def as_json(self) -> dict[str, object]:
        return {"comparison": self.text, "left": _finite(self.left), "right": _finite(self.right),
                "margin": _finite(self.margin), "holds": self.holds, "unit": self.unit,
                "line": self.line, "column": self.column}


@dataclass(frozen=True)
class Miss:
    """A row the program decides differently from the demonstration."""

    index: int  # 0-based row of the table
    row: int  # its row number in the CSV (the header is row 1)
    episode: int | None
    t: float | None
    start: str
    expected: str
    predicted: str
    branch: BranchStats  # the branch that fired
    fired: tuple[Compared, ...]  # its comparisons
    wanted: BranchStats | None  # the first branch of the expected action, if another one
    wanted_compared: tuple[Compared, ...]

    def as_json(self) -> dict[str, object]:
        return {
            "row": self.row, "episode": self.episode, "t": self.t, "start": self.start,
            "expected": self.expected, "predicted": self.predicted,
            "branch": self.branch.index + 1 if self.branch.condition else "else",
            "branch_line": self.branch.line,
            "compared": [c.as_json() for c in self.fired],
            "expected_branch": None if self.wanted is None else self.wanted.index + 1,
            "expected_branch_compared": [c.as_json() for c in self.wanted_compared],
        }


@dataclass(frozen=True)
class Explanation:
    program: str
    demos: str
    actions: tuple[str, ...]
    rows: int
    correct: int
    branches: tuple[BranchStats, ...]
    misses: tuple[Miss, ...]
    #: (k, k) int64: confusion[i, j] rows demonstrated as action i and predicted as j.
    confusion: np.ndarray = field(repr=False)
    comparisons: tuple[Comparison, ...] = field(repr=False)
    #: int64 (n,): the branch that fired on each row (len(branches) - 1: the else).
    fired: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0, dtype=np.int64))
    #: int64 (n,): the demonstrated next action of each row.
    expected: np.ndarray = field(repr=False, default_factory=lambda: np.zeros(0, dtype=np.int64))

    @property
    def accuracy(self) -> float:
        return self.correct / self.rows if self.rows else 0.0

    def as_json(self, max_rows: int | None = None) -> dict[str, object]:
        shown = self.misses if not max_rows else self.misses[:max_rows]
        return {
            "program": self.program, "demos": self.demos, "rows": self.rows, "correct": self.correct,
            "accuracy": self.accuracy,
            "branches": [b.as_json() for b in self.branches],
            "misclassified": len(self.misses),
            "misclassified_rows": [m.as_json() for m in shown],
            "misclassified_not_shown": len(self.misses) - len(shown),
            "confusion": {"actions": list(self.actions), "rows_are": "demonstrated next action",
                          "columns_are": "predicted", "counts": self.confusion.tolist()},
        }


def _finite(x: float) -> float | None:
    return x if math.isfinite(x) else None


def fired_branches(policy: n.Policy, actions: tuple[str, ...], demos: Demos) -> np.ndarray:
    """int64 (n,): the index of the first branch whose condition holds on each row,
    ``len(policy.branches)`` where none does (the else decides)."""
    out = np.full(demos.n, len(policy.branches), dtype=np.int64)
    for i in reversed(range(len(policy.branches))):
        fire = eval_values(policy.branches[i].cond, demos.inputs, demos.start, actions)
        out[fire] = i
    return out


def _comparisons(policy: n.Policy, actions: tuple[str, ...], demos: Demos, header: Header) -> list[Comparison]:
    """Each comparison with both sides' values on every row; a number compared with a feature
    over inputs declared in units other than SI is shown, with its feature's values, in the
    unit it is written in (km/h)."""
    inputs = header.input_types
    out = []
    for i, b in enumerate(policy.branches):
        for node in n.walk(b.cond):
            if isinstance(node, n.Compare) and node.op in n.CMP_OPS:
                lv = np.asarray(eval_values(node.left, demos.inputs, demos.start, actions), dtype=np.float64)
                rv = np.asarray(eval_values(node.right, demos.inputs, demos.start, actions), dtype=np.float64)
                left, op, right = node.left, node.op, node.right
                if literal_value(left) is not None and literal_value(right) is None:
                    # `0.2 > d` is shown as `d < 0.2`: the feature on the left, the threshold on the right.
                    left, op, right, lv, rv = right, FLIP[op], left, rv, lv
                unit, right_text = unit_text(dim_of(left, inputs)), pretty(right)
                number = literal_value(right)
                written = None if number is None else shown(left, inputs, header.unit_of)
                if number is not None and written is not None and written.scale != 1.0:
                    unit, lv, rv = written.text, lv / written.scale, rv / written.scale
                    right_text = pretty(n.Number(written_value(number, written.scale)))
                out.append(Comparison(i, pretty(expr_written(node, header)), pretty(left), op, right_text,
                                      unit, node.span.line, node.span.column, lv, rv))
    return out


def explain(checked: Checked, demos: Demos, program_name: str = "") -> Explanation:
    """Explain ``checked`` (a program) on ``demos``."""
    policy = checked.file.policy
    assert policy is not None, "explain needs a program (require_program first)"
    actions = checked.header.actions
    code = {a: i for i, a in enumerate(actions)}
    with np.errstate(all="ignore"):
        fired = fired_branches(policy, actions, demos)
        comps = _comparisons(policy, actions, demos, checked.header)
    branch_action = np.array([code[b.action] for b in policy.branches] + [code[policy.default]], dtype=np.int64)
    predicted = branch_action[fired]
    right = predicted == demos.next
    k = len(policy.branches) + 1
    claimed = np.bincount(fired, minlength=k)
    correct = np.bincount(fired, weights=right, minlength=k).astype(np.int64)
    branches = tuple(
        BranchStats(i, b.action, pretty(expr_written(b.cond, checked.header)), b.span.line, int(claimed[i]),
                    int(correct[i]))
        for i, b in enumerate(policy.branches)
    ) + (BranchStats(k - 1, policy.default, "", policy.default_span.line, int(claimed[-1]), int(correct[-1])),)
    by_branch: dict[int, list[Comparison]] = {}
    for c in comps:
        by_branch.setdefault(c.branch, []).append(c)
    first_of: dict[int, int] = {}
    for i, b in enumerate(policy.branches):
        first_of.setdefault(code[b.action], i)
    misses = []
    for r in np.flatnonzero(~right).tolist():
        at = int(fired[r])
        want = first_of.get(int(demos.next[r]))
        wanted = branches[want] if want is not None and want != at else None
        misses.append(Miss(
            index=r, row=demos.row_number(r),
            episode=None if demos.episode is None else int(demos.episode[r]),
            t=None if demos.t is None else float(demos.t[r]),
            start=actions[int(demos.start[r])], expected=actions[int(demos.next[r])],
            predicted=actions[int(predicted[r])], branch=branches[at],
            fired=_on_row(by_branch.get(at, []), r),
            wanted=wanted, wanted_compared=_on_row(by_branch.get(want, []), r) if want is not None and wanted else (),
        ))
    confusion = np.zeros((len(actions), len(actions)), dtype=np.int64)
    np.add.at(confusion, (demos.next, predicted), 1)
    return Explanation(program_name, demos.name, actions, demos.n, int(right.sum()), branches, tuple(misses),
                       confusion, tuple(comps), fired, demos.next.copy())


def _on_row(comps: Sequence[Comparison], r: int) -> tuple[Compared, ...]:
    out = []
    for c in comps:
        a, b = float(c.left_values[r]), float(c.right_values[r])
        m = c.margin(r)
        holds = math.isfinite(a) and math.isfinite(b) and (m > 0 or (c.op in ("<=", ">=") and m == 0))
        out.append(Compared(c.text, a, b, m, bool(holds), c.unit, c.left, c.op, c.right, c.threshold is not None,
                            c.line, c.column))
    return tuple(out)


# -- text ----------------------------------------------------------------------------------
def _q(x: float, unit: str) -> str:
    if not math.isfinite(x):
        return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")
    text = f"{x:.4g}"
    return text if unit in ("1", "?") else f"{text} {unit}"


def _margin(x: float, unit: str) -> str:
    if not math.isfinite(x):
        return "n/a"
    return ("+" if x >= 0 else "") + _q(x, unit)


def render_compared(cs: Sequence[Compared]) -> str:
    """``dist(p_r, p_b) = 0.21 m < 0.2 m: false (margin -0.01 m)``, joined by ``; ``."""
    parts = []
    for c in cs:
        right = _q(c.right, c.unit) if c.right_constant else f"{c.right_text} = {_q(c.right, c.unit)}"
        parts.append(f"{c.left_text} = {_q(c.left, c.unit)} {c.op} {right}: {'true' if c.holds else 'false'} "
                     f"(margin {_margin(c.margin, c.unit)})")
    return "; ".join(parts)


def render_text(e: Explanation, max_rows: int | None = 20) -> str:
    lines = [f"{e.program} on {e.demos}: {e.correct} of {e.rows} rows decided as demonstrated "
             f"(accuracy {e.accuracy:.4f})", ""]
    width = max(len(f"{b.label} -> {b.action}") for b in e.branches)
    lines.append(f"{'branch':<{width}}  {'line':>5}  {'claims':>7}  {'right':>7}  {'accuracy':>8}  condition")
    for b in e.branches:
        acc = f"{b.correct / b.claimed:.4f}" if b.claimed else "-"
        lines.append(f"{b.label + ' -> ' + b.action:<{width}}  {b.line:>5}  {b.claimed:>7}  {b.correct:>7}  "
                     f"{acc:>8}  {b.condition or '(no branch above fired)'}")
    lines.append("(claims: rows for which the branch is the first whose condition holds; "
                 "right: of those, decided as demonstrated)")
    lines.append("")
    if not e.misses:
        lines.append("misclassified rows: none")
    else:
        shown = e.misses if not max_rows else e.misses[:max_rows]
        lines.append(f"misclassified rows: {len(e.misses)}")
        for m in shown:
            where = [f"row {m.row}"]
            if m.episode is not None:
                where.append(f"episode {m.episode}")
            if m.t is not None:
                where.append(f"t {m.t:g} s")
            lines.append(f"  {', '.join(where)}: start {m.start}, expected {m.expected}, predicted {m.predicted} "
                         f"by {m.branch.label} (line {m.branch.line})")
            if m.fired:
                lines.append(f"      {m.branch.label} fired: {render_compared(m.fired)}")
            if m.wanted is not None and m.wanted_compared:
                state = "did not fire" if m.wanted.index < m.branch.index else \
                    f"was not reached ({m.branch.label} fired first)"
                lines.append(f"      {m.wanted.label} ({m.wanted.action}) {state}: {render_compared(m.wanted_compared)}")
        if len(shown) < len(e.misses):
            lines.append(f"  and {len(e.misses) - len(shown)} more rows not shown (--max-rows N shows N, 0 shows all)")
    lines.append("")
    lines.append("confusion matrix (rows: demonstrated next action; columns: predicted)")
    w = max([len(a) for a in e.actions] + [6])
    lines.append(" " * w + "  " + "  ".join(f"{a:>{w}}" for a in e.actions))
    for i, a in enumerate(e.actions):
        lines.append(f"{a:<{w}}  " + "  ".join(f"{int(v):>{w}}" for v in e.confusion[i]))
    return "\n".join(lines)


# -- picture -------------------------------------------------------------------------------
def plot(e: Explanation, path: str) -> None:
    """For each comparison with a constant side (a threshold), the feature's values on
    the rows reaching its branch, one strip per demonstrated next action, against
    the threshold (a vertical line); drawn to ``path`` (PNG) with matplotlib's Agg
    backend. Raises ImportError when matplotlib is missing."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    comps = [c for c in e.comparisons if c.threshold is not None]
    rng = np.random.default_rng(0)  # jitter within a strip; fixed, so the picture is reproducible
    cols = min(max(len(comps), 1), 2)
    rows = max(1, -(-len(comps) // cols))
    fig, axes = plt.subplots(rows, cols, figsize=(6.4 * cols, 2.2 + 0.5 * len(e.actions) * rows), squeeze=False)
    colours = plt.get_cmap("tab10")
    for ax in axes.flat[len(comps):]:
        ax.set_visible(False)
    if not comps:
        axes[0, 0].set_visible(True)
        axes[0, 0].text(0.5, 0.5, "no comparison with a threshold in this program", ha="center", va="center")
        axes[0, 0].set_axis_off()
    for ax, c in zip(axes.flat, comps):
        reach = e.fired >= c.branch  # the rows no earlier branch took
        x = c.left_values[reach]
        y = e.expected[reach]
        ok = np.isfinite(x)
        for k, action in enumerate(e.actions):
            sel = ok & (y == k)
            if not sel.any():
                continue
            ax.scatter(x[sel], k + rng.uniform(-0.25, 0.25, int(sel.sum())), s=9, alpha=0.7,
                       color=colours(k % 10), label=f"{action} ({int(sel.sum())})")
        thr = c.threshold
        assert thr is not None
        ax.axvline(thr, color="black", linewidth=1.2)
        ax.set_yticks(range(len(e.actions)), e.actions)
        ax.set_ylim(-0.6, len(e.actions) - 0.4)
        unit = "" if c.unit in ("1", "?") else f" [{c.unit}]"
        ax.set_xlabel(c.left + unit)
        ax.set_ylabel("demonstrated next")
        ax.set_title(f"branch {c.branch + 1} -> {e.branches[c.branch].action} (line {c.line}): {c.text}", fontsize=9)
        ax.legend(fontsize=7, loc="best")
    fig.suptitle(f"{e.program} on {e.demos}: rows reaching each branch, coloured by demonstrated next action",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path, format="png", dpi=90, metadata={"Software": None})
    plt.close(fig)
