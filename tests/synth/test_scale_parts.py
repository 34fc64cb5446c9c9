"""Pieces that make synthesis scale in rows, against slower references.

* The demonstration loader reads rows a chunk at a time: with tiny chunks it
  gives the same arrays and the same diagnostics (codes, messages, places) as
  with one chunk, bad cells and non-finite values included; ``raw_rows`` are
  the cells as written.
* The exact two-atom conjunction search (buckets and prefix sums) finds the
  best score a brute force over every pair of cuts finds.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from conftest import TESTS
from ldips.data import demos as demos_mod
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.header import Header
from ldips.synth.l1.solve import _and_few, _Literal
from ldips.lang.source import SourceFile
from ldips.lang.types import Bool, Num, Vec
from ldips.lang.dims import LENGTH

GOOD = """episode,start,next,gap[m],ok,p.x[m],p.y[m]
0,Wait,Go,1.5,true,0.1,0.2
0,Go,Go,2.5,false,0.3,0.4

0,Go,Wait,3.5,1,0.5,"0.6"
1,Wait,Wait,0.5,0,0.7,0.8
1,Wait,Go,4.5,TRUE,0.9,1.0
1,Go,Wait,5.5,False,1.1,1.2
2,Go,Go,6.5,0,1.3,1.4
"""
BAD = """episode,start,next,gap[m],ok,p.x[m],p.y[m]
0,Wait,Go,1.5,true,0.1,0.2
0,Go,Go,2.5,false,0.3,0.4
0,Go,Wait,3.5,1,0.5,0.6
1,Wait,Wait,abc,0,0.7
1,Wait,Run,4.5,maybe,0.9,1.0
1,Go,Wait,inf,False,1.1,1.2
2,Go,Go,6.5,2,nan,1.4
2,Go,Go,x1,0,1.0,1.4
"""
HEADER = Header(("Wait", "Go"), (("gap", Num(LENGTH)), ("ok", Bool()), ("p", Vec(LENGTH))))


def _load(text: str, header: Header | None, chunk: int, monkeypatch: pytest.MonkeyPatch):  # noqa: ANN202
    monkeypatch.setattr(demos_mod, "_CHUNK", chunk)
    diags = Diagnostics()
    got, head = demos_mod.load_demos(SourceFile("t.csv", text), header, diags)
    return got, head, [(d.code, d.message, d.span) for d in diags]


@pytest.mark.parametrize("text,header", [(GOOD, HEADER), (GOOD, None), (BAD, HEADER), (BAD, None),
                                         ((TESTS / "golden" / "demos_bad.csv").read_text(), None)])
def test_chunked_loading_matches_one_chunk(text: str, header: Header | None, monkeypatch: pytest.MonkeyPatch) -> None:
    one = _load(text, header, 1 << 20, monkeypatch)
    for chunk in (1, 2, 3):
        got = _load(text, header, chunk, monkeypatch)
        assert got[2] == one[2]
        assert got[1] == one[1]
        if one[0] is None:
            assert got[0] is None
            continue
        a, b = one[0], got[0]
        assert a.actions == b.actions and set(a.inputs) == set(b.inputs)
        for k in a.inputs:
            assert np.array_equal(a.inputs[k], b.inputs[k])
        assert np.array_equal(a.start, b.start) and np.array_equal(a.next, b.next)
        assert list(a.raw_rows) == list(b.raw_rows)


def test_bad_cells_are_reported_once_each(monkeypatch: pytest.MonkeyPatch) -> None:
    _, _, diags = _load(BAD, HEADER, 2, monkeypatch)
    codes = [c for c, _, _ in diags]
    assert codes.count("E406") == 1  # the short row
    assert ("E401", "column 'gap[m]': 'x1' is not a number") in [(c, m) for c, m, _ in diags]
    assert "E403" in codes and "E402" in codes


def test_raw_rows_are_the_cells_as_written(monkeypatch: pytest.MonkeyPatch) -> None:
    got, _, diags = _load(GOOD, HEADER, 2, monkeypatch)
    assert not [d for d in diags if d[0].startswith("E")]
    rows = list(got.raw_rows)
    assert len(rows) == len(got.raw_rows) == got.n == 7
    assert rows[2] == ("0", "Go", "Wait", "3.5", "1", "0.5", "0.6")  # the quoted cell unquoted
    assert got.raw_rows[2] == rows[2]
    half = got.subset(np.array([1, 3]))
    assert list(half.raw_rows) == [rows[1], rows[3]]
    assert list(got.inputs["ok"]) == [True, False, True, False, True, False, False]


def _truths(lit: _Literal) -> list[np.ndarray]:
    v = lit.values
    finite = np.isfinite(v)
    out = [np.zeros(len(v), dtype=bool)]
    for x in np.unique(v[finite]):
        out.append(((v <= x) if lit.ascending else (v >= x)) & finite)
    return [t | ~finite for t in out] if lit.nan_true else out


def _brute(lits: list[_Literal], want: np.ndarray, weight: np.ndarray) -> float:
    best = -np.inf
    for ts in itertools.product(*[_truths(x) for x in lits]):
        best = max(best, float(weight[np.logical_and.reduce(ts) == want].sum()))
    return best


def _score(cuts, lits: list[_Literal], want: np.ndarray, weight: np.ndarray) -> float:  # noqa: ANN001
    truth = []
    for (inc, _exc, _), lit in zip(cuts, lits):
        v = lit.values
        finite = np.isfinite(v)
        t = np.zeros(len(v), dtype=bool) if inc is None else ((v <= inc) if lit.ascending else (v >= inc)) & finite
        truth.append(t | (~finite if lit.nan_true else False))
    return float(weight[np.logical_and.reduce(truth) == want].sum())


@pytest.mark.parametrize("seed", range(16))
def test_two_and_three_atom_conjunction_search_is_exact(seed: int) -> None:
    rng = np.random.default_rng(seed)
    count = 2 + seed % 2
    rows = int(rng.integers(5, 40 if count == 2 else 18))
    cols = [rng.integers(0, 8, rows).astype(float), rng.normal(size=rows), rng.integers(0, 5, rows).astype(float)]
    cols[0][rng.random(rows) < 0.1] = np.nan  # never true (or, complemented, always)
    cols[1][rng.random(rows) < 0.1] = np.inf
    want = (cols[0] < 4) & (cols[1] > 0) & (cols[2] != 2)
    want ^= rng.random(rows) < 0.2
    weight = rng.choice([1.0, 0.5, 2.0], rows)
    nan_true = bool(seed % 4 < 2)
    lits = [_Literal(cols[i], bool((seed >> i) % 2), nan_true) for i in range(count)]
    cuts = _and_few(lits, want, weight)
    assert _score(cuts, lits, want, weight) == pytest.approx(_brute(lits, want, weight))
