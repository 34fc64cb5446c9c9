"""The CSV writer and reader are inverses (issue 19, what mutmut found unchecked):
random demonstrations with a vector, a number and a boolean input, written
by ``to_csv`` and read back against the same header, are the same table."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from ldips.data.demos import load_demos, to_csv
from ldips.lang.checker import check
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.parser import parse_text
from ldips.lang.source import SourceFile

HEADER = check(parse_text("actions A, B, C\ninput p : vec m\ninput v : num m/s\ninput ok : bool\n"), "<h>",
               Diagnostics()).header
finite = st.floats(-1e6, 1e6, allow_nan=False)


@settings(max_examples=40, deadline=None)
@given(rows=st.lists(st.tuples(finite, finite, finite, st.booleans(), st.integers(0, 2), st.integers(0, 2)),
                     min_size=1, max_size=30), episodes=st.booleans())
def test_demonstrations_written_and_read_back_are_the_same(rows, episodes):
    n = len(rows)
    p = np.array([[r[0], r[1]] for r in rows])
    v = np.array([r[2] for r in rows])
    ok = np.array([r[3] for r in rows])
    start = np.array([r[4] for r in rows], dtype=np.int64)
    nxt = np.array([r[5] for r in rows], dtype=np.int64)
    episode = np.arange(n, dtype=np.int64) // 4 if episodes else None
    text = to_csv(HEADER, start, nxt, {"p": p, "v": v, "ok": ok}, episode)
    diags = Diagnostics()
    d, _ = load_demos(SourceFile("d.csv", text), HEADER, diags)
    assert d is not None and not diags.has_errors, [x.message for x in diags]
    assert d.name == "d.csv" and d.n == n and tuple(d.actions) == ("A", "B", "C")
    assert np.array_equal(d.start, start) and np.array_equal(d.next, nxt)
    assert np.array_equal(d.inputs["p"], p) and np.array_equal(d.inputs["v"], v)
    assert d.inputs["ok"].dtype == bool and np.array_equal(d.inputs["ok"], ok)
    assert (d.episode is None) == (episode is None) and (episode is None or np.array_equal(d.episode, episode))
