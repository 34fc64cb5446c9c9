"""The threshold engines (L1) agree with each other."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import assume, example, given, settings
from hypothesis import strategies as st

from ldips.synth.l1.cuts import SortedColumns
from ldips.synth.l1.solve import And, Atom, AtomIs, Or, Problem, shortest_decimal, solve


def _foil_brute(v: np.ndarray, pos: np.ndarray, neg: np.ndarray, upper: bool) -> float:
    """Best FOIL gain of ``v < x`` (upper) or ``v > x`` over every threshold."""
    p0, n0 = pos.sum(), neg.sum()
    prior = np.log((p0 + 1) / (p0 + n0 + 2))
    finite = np.unique(v[np.isfinite(v)])
    best = -np.inf
    for x in np.concatenate([finite, [finite.max() + 1] if upper else [finite.min() - 1]]):
        with np.errstate(invalid="ignore"):
            t = (v < x if upper else v > x) & np.isfinite(v)
        tp, fp = pos[t].sum(), neg[t].sum()
        if tp > 0:
            best = max(best, tp * (np.log((tp + 1) / (tp + fp + 2)) - prior))
    return best


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 100_000), upper=st.booleans())
def test_sorted_columns_foil_matches_the_direct_search(seed, upper):
    rng = np.random.default_rng(seed)
    m, n = 12, 40
    v = np.round(rng.normal(size=(m, n)), 1)
    v[rng.random((m, n)) < 0.05] = np.nan
    v[5] = v[3] ** 3  # a monotone transform shares its ordering
    v[6] = -v[3]
    want = rng.random(n) < 0.4
    w = rng.integers(1, 3, n).astype(float)
    # rows of weight zero are not counted; few of them counted: the compressed path
    counted = rng.random(n) < (0.3 if seed % 2 else 0.9)
    pos, neg = np.where(want & counted, w, 0.0), np.where(~want & counted, w, 0.0)
    gain, tp, fp, inc, exc = SortedColumns(v).foil(pos, neg, upper)
    for j in range(m):
        assert np.isclose(gain[j], _foil_brute(v[j], pos, neg, upper))
        if np.isfinite(gain[j]):  # the reported cut achieves it
            x = (inc[j] + exc[j]) / 2 if np.isfinite(exc[j]) else inc[j] + (1 if upper else -1)
            t = (v[j] < x if upper else v[j] > x) & np.isfinite(v[j])
            assert (pos[t].sum(), neg[t].sum()) == (tp[j], fp[j])


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 100_000), mode=st.sampled_from(["and", "or"]))
def test_three_atom_exact_search_matches_z3(seed, mode):
    rng = np.random.default_rng(seed)
    rows = 24
    atoms = tuple(Atom(("x", f"#{i}"), rng.choice(["<", ">"]), np.round(rng.uniform(0, 5, rows), 1)) for i in range(3))
    join = And if mode == "and" else Or
    formula = join(join(AtomIs(0), AtomIs(1)), AtomIs(2))
    want = rng.random(rows) < 0.5
    w = np.ones(rows)
    problem = Problem(formula, atoms, want, w)
    assert solve(problem, engine="exact").score == solve(problem, engine="z3").score


def test_thresholds_sit_mid_gap_as_short_decimals():
    v = np.array([0.1, 0.5, 1.9, 2.3, 3.0])
    want = v < 2
    sol = solve(Problem(AtomIs(0), (Atom(("x", "#0"), "<", v),), want, np.ones(5)))
    assert sol.thresholds[("x", "#0")] == 2.0
    assert sol.intervals[("x", "#0")] == (1.9, 2.3)


def test_shortest_decimal():
    assert shortest_decimal(0.183, 0.217, 0.2) == 0.2
    assert shortest_decimal(1234.5, 1290.0, 1260.0) == 1260.0  # no multiple of 100 fits; of 10, nearest the middle
    assert shortest_decimal(0.00101, 0.00109, 0.00105) == 0.00105


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 100_000), share=st.sampled_from([0.3, 0.95]))
def test_rank_correlation_on_counted_rows(seed, share):
    """SortedColumns.correlations is Spearman's rho over the counted rows where both are finite
    (ranks among those pairs alone)."""
    rng = np.random.default_rng(seed)
    u = rng.normal(size=40)
    # exp(u) orders the rows as 2u does (one representative for both); 3 + u too, but for a NaN
    v = np.stack([2 * u, -(u ** 3), rng.normal(size=40), u + rng.normal(scale=0.5, size=40), np.exp(u), 3 + u])
    v[2, 3] = np.nan
    v[5, 7] = np.nan
    counted = rng.random(40) < share
    if seed % 2:
        u[5] = np.inf  # a non-finite value of u drops its row from every pair too
    got = SortedColumns(v).correlations(counted, u[None, :])[0]
    for j in range(len(v)):
        ok = counted & np.isfinite(v[j]) & np.isfinite(u)
        ra = np.argsort(np.argsort(v[j][ok])).astype(float)
        rb = np.argsort(np.argsort(u[ok])).astype(float)
        want = np.corrcoef(ra, rb)[0, 1] if ok.sum() > 2 else 0.0
        assert abs(got[j] - want) < 1e-9, (j, got[j], want)


# -- shortest_decimal: strictly inside, never an endpoint (a training value) ---------------------
# Decimals on a grid are where floating point bites: 0.3 / 0.1 is 2.9999999999999996,
# so the candidate k * step can round onto the interval's endpoint.
grid = st.integers(-100_000, 100_000)


@settings(max_examples=300, deadline=None)
@given(a=grid, width=st.integers(1, 60), scale=st.sampled_from([1, 10, 100, 1000]), t=st.floats(0.01, 0.99))
@example(a=30, width=5, scale=100, t=0.5)  # (0.3, 0.35): 0.3 fits "one digit" only by rounding error
@example(a=105, width=5, scale=100, t=0.5)  # (1.05, 1.1): 1.1 likewise, at the upper end
def test_shortest_decimal_is_strictly_inside_on_decimal_grids(a, width, scale, t):
    lo, hi = a / scale, (a + width) / scale
    value = shortest_decimal(lo, hi, lo + t * (hi - lo))
    assert lo < value < hi, (lo, hi, value)


@settings(max_examples=300, deadline=None)
@given(lo=st.floats(-1e12, 1e12, allow_nan=False), width=st.floats(1e-9, 1e6), t=st.floats(0.01, 0.99))
def test_shortest_decimal_is_strictly_inside(lo, width, t):
    # `mid` strictly inside, as every caller passes it (the interval's middle).
    hi = lo + width
    mid = lo + t * (hi - lo)
    assume(lo < mid < hi)  # not when the width is lost to rounding at this magnitude
    value = shortest_decimal(lo, hi, mid)
    assert lo < value < hi, (lo, hi, value)


@pytest.mark.parametrize("lo, hi, want", [
    (0.3, 0.35, 0.32), (1.05, 1.1, 1.08), (0.7, 0.75, 0.72), (-1.1, -1.05, -1.08), (0.29, 0.3, 0.295),
    (1.9, 2.3, 2.0), (0.183, 0.217, 0.2), (2.0, 3.0, 2.5), (99.0, 101.0, 100.0),
])
def test_shortest_decimal_examples(lo, hi, want):
    assert shortest_decimal(lo, hi, (lo + hi) / 2) == want


# -- thresholds of solved problems lie strictly inside their reported intervals -----------------
@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 100_000), k=st.integers(1, 2), mode=st.sampled_from(["and", "or"]),
       ops=st.lists(st.sampled_from(["<", ">", "<=", ">="]), min_size=2, max_size=2), noise=st.floats(0, 0.2))
def test_solved_thresholds_sit_strictly_inside_their_intervals(seed, k, mode, ops, noise):
    rng = np.random.default_rng(seed)
    rows = 40
    # Two-decimal values (a 0.01 grid): the intervals' endpoints are such decimals.
    values = [rng.integers(0, 200, rows) / 100 for _ in range(k)]
    atoms = tuple(Atom(("x", f"#{i}"), ops[i], values[i]) for i in range(k))
    formula = AtomIs(0) if k == 1 else (And if mode == "and" else Or)(AtomIs(0), AtomIs(1))
    cut = [rng.uniform(0.2, 1.8) for _ in range(k)]
    truth = [(v < c) if op in ("<", "<=") else (v > c) for v, c, op in zip(values, cut, ops)]
    want = truth[0] if k == 1 else ((truth[0] & truth[1]) if mode == "and" else (truth[0] | truth[1]))
    want = want ^ (rng.random(rows) < noise)
    problem = Problem(formula, atoms, want, np.ones(rows))
    sol = solve(problem)
    for hole, x in sol.thresholds.items():
        lo, hi = sol.intervals[hole]
        assert lo < x < hi, (hole, x, lo, hi)
    assert problem.score(sol.thresholds) == sol.score


@pytest.mark.parametrize("op, false_rows, true_rows, want", [
    # `x > ?x` false at 0.3, true at 0.35: 0.3 / 0.1 is 2.9999999999999996, so the
    # one-digit candidate is 0.3 itself; it decides every row alike, but it is a training value.
    (">", [0.1, 0.3], [0.35, 0.8], 0.32),
    # `x < ?x` true at 0.27, false at 0.28: the two-digit candidate is 0.28 itself.
    ("<", [0.28, 0.9], [0.05, 0.27], 0.275),
])
def test_a_threshold_is_never_a_training_value(op, false_rows, true_rows, want):
    v = np.array(false_rows + true_rows)
    wanted = np.array([False] * len(false_rows) + [True] * len(true_rows))
    sol = solve(Problem(AtomIs(0), (Atom(("x", "#0"), op, v),), wanted, np.ones(len(v))))
    assert sol.accuracy == 1.0
    assert sol.thresholds[("x", "#0")] == want
    assert want not in v


# -- SortedColumns.foil against a brute-force oracle, on ties and non-finite values -------------------
def _score_at(v, pos, neg, upper, x):
    finite = np.isfinite(v)
    with np.errstate(invalid="ignore"):
        atom = finite & ((v < x) if upper else (v > x))
    return float(pos[atom].sum()), float(neg[atom].sum())


def _inside(inc: float, exc: float, upper: bool) -> float:
    """A threshold strictly between the last value on the atom's true side and
    the first past it (NaN: no such value on that side)."""
    lo, hi = (inc, exc) if upper else (exc, inc)
    lo = -np.inf if np.isnan(lo) else lo
    hi = np.inf if np.isnan(hi) else hi
    assert lo < hi, (inc, exc, upper)
    if np.isfinite(lo) and np.isfinite(hi):
        return (lo + hi) / 2
    if np.isfinite(lo):
        return lo + 1.0
    return hi - 1.0 if np.isfinite(hi) else 0.0


cell = st.sampled_from([0.0, 1.0, 1.0, 2.0, 2.5, -1.0, 3.0, np.nan, np.inf, -np.inf])


@st.composite
def cut_problems(draw):
    rows = draw(st.integers(1, 9))
    m = draw(st.integers(1, 4))
    values = np.array(draw(st.lists(st.lists(cell, min_size=rows, max_size=rows), min_size=m, max_size=m)))
    want = np.array(draw(st.lists(st.booleans(), min_size=rows, max_size=rows)))
    weight = np.array(draw(st.lists(st.integers(1, 3), min_size=rows, max_size=rows)), dtype=float)
    return values, want, weight, draw(st.booleans())


@settings(max_examples=200, deadline=None)
@given(cut_problems())
@example((np.array([[1.0, 2.0, np.nan]]), np.array([True, True, False]), np.ones(3), True))  # cut after every finite row
@example((np.array([[1.0, 2.0, np.nan]]), np.array([True, True, False]), np.ones(3), False))
@example((np.array([[1.0, 2.0, 3.0]]), np.array([True, True, True]), np.ones(3), True))
@example((np.array([[1.0, 2.0, 3.0]]), np.array([False, True, True]), np.ones(3), False))
@example((np.array([[1.0, 1.0, 2.0, 2.0]]), np.array([True, False, False, False]), np.array([3.0, 1.0, 1.0, 1.0]), True))
def test_foil_cuts_match_a_brute_force_oracle(problem):
    values, want, weight, upper = problem
    pos, neg = np.where(want, weight, 0.0), np.where(~want, weight, 0.0)
    gain, tp, fp, inc, exc = SortedColumns(values).foil(pos, neg, upper)
    for i, v in enumerate(values):
        oracle = _foil_brute(v, pos, neg, upper) if np.isfinite(v).any() else -np.inf
        assert gain[i] == oracle or np.isclose(gain[i], oracle), (i, gain[i], oracle)
        if np.isfinite(gain[i]):  # the returned cut is where the gain is reached: any threshold between the two values
            assert _score_at(v, pos, neg, upper, _inside(inc[i], exc[i], upper)) == (tp[i], fp[i]), (i, inc[i], exc[i])


_SOLVE_TWICE = """
import json
import numpy as np
from ldips.synth.l1.solve import And, Atom, AtomIs, Or, Problem, solve
rng = np.random.default_rng(0)
rows = 200
vals = [np.round(rng.uniform(0, 10, rows), 1) for _ in range(7)]
atoms = tuple(Atom(("x", f"#{i}"), "<" if i % 2 else ">", vals[i]) for i in range(7))
chain = Or(AtomIs(4), Or(AtomIs(5), AtomIs(6)))
for i in (3, 2, 1, 0):
    chain = And(AtomIs(i), chain)
problem = Problem(chain, atoms, (vals[0] > 3) & (vals[1] < 8), np.ones(rows))
sols = [solve(problem, engine="z3") for _ in range(3)]
print(json.dumps([[s.score, sorted((k[1], v) for k, v in s.thresholds.items())] for s in sols]))
"""


def test_z3_thresholds_are_the_same_on_every_call():
    # A fresh interpreter: the calls before this one in the test process must not decide the outcome.
    proc = subprocess.run([sys.executable, "-c", _SOLVE_TWICE], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    first, *others = json.loads(proc.stdout)
    for again in others:
        assert again[0] == first[0]  # the same optimum ...
        assert again[1] == first[1]  # ... and the same thresholds


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 100_000), k=st.integers(0, 50))
def test_rank_correlations_of_many_inputs_at_once_are_each_pairs(seed, k):
    """L3's monotonicity check ranks every input at once: the same numbers, bit for bit, as
    one pair at a time (ties, non-finite values of either side, constant inputs)."""
    from ldips.synth.l3.predicates import _rank_correlation, _rank_correlations

    rng = np.random.default_rng(seed)
    a = rng.normal(size=k)
    x = rng.normal(size=(5, k))
    if k:
        a[rng.integers(0, k)] = np.nan if seed % 3 == 0 else a[0]
        x[1, rng.integers(0, k)] = np.inf
    x[2] = 1.0
    x[3] = np.round(x[3])
    got = _rank_correlations(a, x)
    assert np.array_equal(got, np.array([_rank_correlation(a, row) for row in x]))


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 100_000), share=st.sampled_from([0.3, 0.9, 1.0]))
def test_rank_correlations_with_many_inputs_are_each_inputs_alone(seed, share):
    """SortedColumns.correlations ranks the features once for all inputs: the numbers of
    asking input by input, bit for bit (non-finite values on either side)."""
    rng = np.random.default_rng(seed)
    rows = int(rng.integers(2, 80))
    base = rng.normal(size=(4, rows))
    v = np.concatenate([base, np.exp(base[:2]), np.round(base[2:3] * 2)])
    v[int(rng.integers(0, len(v))), int(rng.integers(0, rows))] = np.nan
    us = rng.normal(size=(3, rows))
    us[1, int(rng.integers(0, rows))] = np.inf
    us[2] = np.round(us[2])
    counted = rng.random(rows) < share
    cols = SortedColumns(v)
    together = cols.correlations(counted, us)
    for i in range(3):
        assert np.array_equal(together[i], SortedColumns(v).correlations(counted, us[i : i + 1])[0])
