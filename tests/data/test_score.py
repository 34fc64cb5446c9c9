"""Scoring as properties: for random demonstrations and predictions, the counts,
accuracy, balanced accuracy and per-transition table agree with a row-by-row
count, and the JSON the CLI prints says the same."""

from __future__ import annotations

import json

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from ldips.data.demos import Demos
from ldips.data.score import score

ACTIONS = ("A", "B", "C", "D")


@st.composite
def tables(draw: st.DrawFn) -> tuple[np.ndarray, Demos]:
    k = draw(st.integers(1, len(ACTIONS)))
    n = draw(st.integers(0, 40))
    codes = st.lists(st.integers(0, k - 1), min_size=n, max_size=n)
    start, nxt, predicted = (np.array(draw(codes), dtype=np.int64) for _ in range(3))
    return predicted, Demos("<t>", ACTIONS[:k], {}, start, nxt, None, None)


@given(tables())
def test_a_score_is_the_row_by_row_count(table):
    predicted, d = table
    s = score(predicted, d)
    right = [int(p == y) for p, y in zip(predicted.tolist(), d.next.tolist())]
    assert (s.rows, s.correct) == (d.n, sum(right))
    assert s.accuracy == (sum(right) / d.n if d.n else 0.0)
    recalls = [sum(r for r, y in zip(right, d.next.tolist()) if y == a) / int((d.next == a).sum())
               for a in range(len(d.actions)) if (d.next == a).any()]
    assert abs(s.balanced_accuracy - (sum(recalls) / len(recalls) if recalls else 0.0)) < 1e-12
    pairs = sorted({(a, b) for a, b in zip(d.start.tolist(), d.next.tolist())})
    assert [(t.start, t.next) for t in s.transitions] == [(d.actions[a], d.actions[b]) for a, b in pairs]
    for t, (a, b) in zip(s.transitions, pairs):
        rows = [i for i in range(d.n) if (d.start[i], d.next[i]) == (a, b)]
        assert (t.n, t.correct) == (len(rows), sum(right[i] for i in rows))
    obj = json.loads(json.dumps(s.as_json()))
    assert obj == {"rows": s.rows, "correct": s.correct, "accuracy": s.accuracy,
                   "balanced_accuracy": s.balanced_accuracy,
                   "transitions": [{"start": t.start, "next": t.next, "n": t.n, "correct": t.correct}
                                   for t in s.transitions]}
