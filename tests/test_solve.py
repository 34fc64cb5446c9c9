"""The threshold engines agree with each other (issue 3, L1)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from ldips.solve import Atom, Problem, SortedColumns, best_single_cuts, shortest_decimal, solve


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 100_000), upper=st.booleans())
def test_sorted_columns_match_the_direct_search(seed, upper):
    rng = np.random.default_rng(seed)
    m, n = 30, 50
    v = np.round(rng.normal(size=(m, n)), 1)
    v[rng.random((m, n)) < 0.05] = np.nan
    v[5] = v[3] ** 3  # a monotone transform shares its ordering
    v[6] = -v[3]
    want = rng.random(n) < 0.4
    w = rng.integers(1, 3, n).astype(float)
    cols = SortedColumns(v)
    direct = best_single_cuts(v, want, w, upper)[0]
    assert np.allclose(cols.best_cut(want, w, upper)[0], direct)
    assert np.allclose(cols.best(want, w, upper), direct)
    live = rng.random(n) < 0.7
    assert np.allclose(cols.best(want, w, upper, live), best_single_cuts(v[:, live], want[live], w[live], upper)[0])


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 100_000), mode=st.sampled_from(["and", "or"]))
def test_three_atom_exact_search_matches_z3(seed, mode):
    rng = np.random.default_rng(seed)
    rows = 24
    atoms = tuple(Atom(("x", f"#{i}"), rng.choice(["<", ">"]), np.round(rng.uniform(0, 5, rows), 1)) for i in range(3))
    formula = (mode, (mode, ("atom", 0), ("atom", 1)), ("atom", 2))
    want = rng.random(rows) < 0.5
    w = np.ones(rows)
    problem = Problem(formula, atoms, want, w)
    assert solve(problem, engine="exact").score == solve(problem, engine="z3").score


def test_thresholds_sit_mid_gap_as_short_decimals():
    v = np.array([0.1, 0.5, 1.9, 2.3, 3.0])
    want = v < 2
    sol = solve(Problem(("atom", 0), (Atom(("x", "#0"), "<", v),), want, np.ones(5)))
    assert sol.thresholds[("x", "#0")] == 2.0
    assert sol.intervals[("x", "#0")] == (1.9, 2.3)


def test_shortest_decimal():
    assert shortest_decimal(0.183, 0.217, 0.2) == 0.2
    assert shortest_decimal(1234.5, 1290.0, 1260.0) == 1260.0  # no multiple of 100 fits; of 10, nearest the middle
    assert shortest_decimal(0.00101, 0.00109, 0.00105) == 0.00105
