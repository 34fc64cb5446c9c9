"""The CSV reader's details that a summary hides: every bad column reported (not the
first only), each message at its own cell, the rows as read kept line for line, and
held-out splits made of whole episodes."""

from __future__ import annotations

import numpy as np
import pytest

from ldips.data.demos import RawRows, load_demos, split_holdout
from ldips.errors import UsageError
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.header import Header
from ldips.lang.source import SourceFile
from ldips.lang.types import Num, Vec


def _read(text: str):  # noqa: ANN202 - (demos, header, diagnostics) of a header-less read
    diags = Diagnostics()
    demos, header = load_demos(SourceFile("d.csv", text), None, diags)
    return demos, header, diags


def _at(diags: Diagnostics, code: str) -> list[tuple[int, int, str]]:
    return [(d.span.line, d.span.column, d.message) for d in diags if d.code == code]


def test_every_vector_with_mixed_units_is_reported_at_its_second_component() -> None:
    text = "start,next,a.x[m],a.y[s],b.x[m],b.y[kg]\nA,A,1,2,3,4\n"
    _, _, diags = _read(text)
    got = _at(diags, "E410")
    # one per vector, each at its .y column (the first mismatched component), line 1
    assert [(line, col) for line, col, _ in got] == [(1, text.index("a.y") + 1), (1, text.index("b.y") + 1)]
    assert "'a'" in got[0][2] and "'b'" in got[1][2]


def test_unitless_columns_are_warned_by_name_and_read_as_dimensionless() -> None:
    text = "start,next,d,v.x,v.y,w[m]\nA,B,1,2,3,4\nB,B,2,3,4,5\n"
    demos, header, diags = _read(text)
    assert demos is not None and header is not None and not diags.has_errors
    warned = _at(diags, "W413")
    assert [(line, col) for line, col, _ in warned] == [(1, text.index(",d,") + 2), (1, text.index("v.x") + 1)]
    assert "'d'" in warned[0][2] and "'v.x'" in warned[1][2]
    types = dict(header.inputs)
    assert types["d"] == Num(types["d"].dim) and types["d"].dim.is_dimensionless
    assert isinstance(types["v"], Vec) and types["v"].dim.is_dimensionless
    assert not types["w"].dim.is_dimensionless  # a unit given: no warning, not dimensionless


def test_a_non_finite_number_is_reported_at_its_cell() -> None:
    text = "start,next,d[m],s[m/s]\nA,A,1,2\nA,B,2,inf\nB,B,nan,4\n"
    demos, _, diags = _read(text)
    assert demos is None
    got = _at(diags, "E407")
    rows = text.splitlines()
    # at the cell itself: its line, and its column in that line
    assert sorted((line, col) for line, col, _ in got) == [(3, rows[2].index("inf") + 1), (4, rows[3].index("nan") + 1)]
    assert any("inf" in m for _, _, m in got) and any("nan" in m for _, _, m in got)


def test_raw_rows_keep_each_row_as_read_across_quoted_newlines() -> None:
    text = 'h1,h2\na,"two\nlines"\nb,c\nd,e\n'
    # rows start on lines 2, 4 and 5 (the quoted cell spans lines 2-3)
    rows = RawRows(text, np.array([2, 4, 5]))
    assert list(rows) == [("a", "two\nlines"), ("b", "c"), ("d", "e")]
    assert rows[1] == ("b", "c") and rows[-1] == ("d", "e") and len(rows) == 3
    some = rows.subset(np.array([0, 2]))
    assert list(some) == [("a", "two\nlines"), ("d", "e")] and some[1] == ("d", "e")
    assert list(RawRows(text, np.array([4]))) == [("b", "c")]
    assert list(RawRows(text, np.array([], dtype=np.int64))) == []


def test_the_rows_as_read_follow_the_table_through_a_subset() -> None:
    text = "episode,start,next,d[m]\n0,A,A,1.0\n0,A,B,2.50\n1,B,B,3\n"
    demos, _, diags = _read(text)
    assert demos is not None, list(diags)
    assert [tuple(r) for r in demos.raw_rows] == [("0", "A", "A", "1.0"), ("0", "A", "B", "2.50"), ("1", "B", "B", "3")]
    sub = demos.subset(np.array([False, True, True]))
    assert [tuple(r) for r in sub.raw_rows] == [("0", "A", "B", "2.50"), ("1", "B", "B", "3")]


def _episodes(n_episodes: int, rows_each: int):  # noqa: ANN202
    lines = ["episode,start,next,d[m]"]
    for e in range(n_episodes):
        lines += [f"{e},A,{'B' if r == rows_each - 1 else 'A'},{e * 10 + r}" for r in range(rows_each)]
    demos, _, diags = _read("\n".join(lines) + "\n")
    assert demos is not None, list(diags)
    return demos


def test_holdout_takes_whole_episodes_seeded() -> None:
    demos = _episodes(10, 4)
    train, held = split_holdout(demos, episodes=3, seed=5)
    assert held.episode is not None and train.episode is not None
    assert len(np.unique(held.episode)) == 3 and len(np.unique(train.episode)) == 7
    assert not set(held.episode.tolist()) & set(train.episode.tolist())
    assert held.n == 12 and train.n == 28  # whole episodes of 4 rows
    assert np.array_equal(held.inputs["d"], split_holdout(demos, episodes=3, seed=5)[1].inputs["d"])
    others = {tuple(np.unique(split_holdout(demos, episodes=3, seed=s)[1].episode).tolist()) for s in range(6)}
    assert len(others) > 1  # the seed chooses
    # a fraction of the episodes, rounded, at least one
    assert len(np.unique(split_holdout(demos, fraction=0.26, seed=0)[1].episode)) == 3
    assert len(np.unique(split_holdout(demos, fraction=0.01, seed=0)[1].episode)) == 1


def test_holdout_refuses_to_leave_nothing_to_train_on() -> None:
    demos = _episodes(3, 2)
    with pytest.raises(UsageError, match="3 of 3 episodes"):
        split_holdout(demos, episodes=3)
    assert len(np.unique(split_holdout(demos, episodes=2)[0].episode)) == 1


def test_holdout_without_episodes_takes_rows() -> None:
    demos, _, _ = _read("start,next,d[m]\n" + "".join(f"A,{'B' if i % 3 == 0 else 'A'},{i}\n" for i in range(10)))
    assert demos is not None and demos.episode is None
    train, held = split_holdout(demos, fraction=0.28, seed=1)  # 2.8 rows: rounded
    assert held.n == 3 and train.n == 7
    assert sorted(train.inputs["d"].tolist() + held.inputs["d"].tolist()) == list(range(10))
    with pytest.raises(UsageError, match="episode column"):
        split_holdout(demos, episodes=1)
    with pytest.raises(UsageError, match="10 of 10 rows"):
        split_holdout(demos, fraction=1.0)


def test_optional_labels_stand_in_for_missing_action_columns_only() -> None:
    """``labels="optional"`` (unlabeled rows, for EM): a missing ``next`` is ``start``'s
    codes, a missing ``start`` the first action; present columns are read as ever."""
    header = Header(("A", "B"), (("g", Num(None)),))
    cases = [("g,start\n1,B\n2,A\n", [1, 0], [1, 0]), ("g\n1\n2\n", [0, 0], [0, 0]),
             ("next,g\nB,1\nA,2\n", [0, 0], [1, 0])]
    for text, start, nxt in cases:
        diags = Diagnostics()
        demos, _ = load_demos(SourceFile("d.csv", text), header, diags, labels="optional")
        assert demos is not None and not diags.has_errors, text
        assert demos.start.tolist() == start and demos.next.tolist() == nxt
        assert demos.inputs["g"].tolist() == [1.0, 2.0]
    # the default still requires both, with the E404 as ever
    diags = Diagnostics()
    demos, _ = load_demos(SourceFile("d.csv", "g,start\n1,B\n"), header, diags)
    assert demos is None and [(d.code, d.span.line) for d in diags] == [("E404", 1)]
    # without a header there would be no actions to stand in with
    with pytest.raises(ValueError, match="needs a header"):
        load_demos(SourceFile("d.csv", "g\n1\n"), None, Diagnostics(), labels="optional")
