"""One threshold is repaired by a scan over its places, not by Z3 (issue 22, item 12):
the scan's answer decides every row as Z3's does and moves as far, on random problems,
and whole repairs with one movable threshold are what they were with Z3."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import ldips.repair.fit as fit
from ldips.repair.fit import Limits, repair
from ldips.synth.l1.solve import And, Atom, AtomIs, Fixed, Not, Or, Problem, evaluate
from conftest import ROOT, checked

GOLDEN = ROOT / "tests" / "golden" / "repair"
HOLE = ("x", "r0")


def _formula(draw, atoms: int, rows: int, depth: int):  # noqa: ANN001, ANN202
    if depth == 0 or draw(st.booleans()):
        if draw(st.integers(0, 4)) == 0:
            return Fixed(np.array(draw(st.lists(st.booleans(), min_size=rows, max_size=rows))))
        return AtomIs(draw(st.integers(0, atoms - 1)))
    kind = draw(st.sampled_from(["and", "or", "not"]))
    if kind == "not":
        return Not(_formula(draw, atoms, rows, depth - 1))
    left, right = _formula(draw, atoms, rows, depth - 1), _formula(draw, atoms, rows, depth - 1)
    return And(left, right) if kind == "and" else Or(left, right)


@st.composite
def problems(draw):  # noqa: ANN001, ANN201
    rows = draw(st.integers(1, 25))
    atoms = draw(st.integers(1, 3))
    grid = st.sampled_from([-2.0, -1.0, -0.5, 0.0, 0.3, 0.5, 1.0, 1.5, 2.0, math.inf, math.nan])
    atom_list = tuple(Atom(HOLE, draw(st.sampled_from(["<", "<=", ">", ">="])),
                           np.array(draw(st.lists(grid, min_size=rows, max_size=rows))))
                      for _ in range(atoms))
    formula = _formula(draw, atoms, rows, 3)
    want = np.array(draw(st.lists(st.booleans(), min_size=rows, max_size=rows)))
    weight = np.array(draw(st.lists(st.integers(1, 3), min_size=rows, max_size=rows)), dtype=float)
    old = draw(st.sampled_from([-1.0, 0.0, 0.3, 0.4, 1.0, 1.7]))
    return Problem(formula, atom_list, want, weight), old


def _decide(problem: Problem, x: float) -> np.ndarray:
    return evaluate(problem.formula, [a.truth(x) for a in problem.atoms])


@settings(max_examples=250, deadline=None)
@given(problems())
def test_the_scan_decides_and_moves_as_z3(case) -> None:  # noqa: ANN001
    problem, old = case
    anchor = {HOLE: (old, 1.0)}
    scanned = fit._nearest_scan(problem, anchor, {})
    solved, engine, optimal = fit._nearest_z3(problem, anchor, {}, 10_000)
    assert optimal and solved is not None
    if scanned is None:  # two places equally near (Z3 picks one): left to Z3
        return
    got, want = scanned[HOLE], solved[HOLE]
    # The scan reaches the best score any threshold can (every place tried: each value
    # compared with, between two of them, beyond both ends).
    u = np.unique(np.concatenate([a.values[np.isfinite(a.values)] for a in problem.atoms] + [np.zeros(0)]))
    places = [*u, *((u[1:] + u[:-1]) / 2), *(u[:1] - 1), *(u[-1:] + 1), 0.0]
    assert problem.score({HOLE: got}) == max(problem.score({HOLE: float(x)}) for x in places)
    if problem.score({HOLE: want}) < problem.score({HOLE: got}):
        # Z3's value for a strict bound's open stretch can be its edge itself (x = 0.5 for
        # `not (v < x)` wanted true at v = 0.5 only beyond it): a worse score there, found
        # by this test; the scan is right, so it serves every single threshold.
        return
    assert problem.score({HOLE: got}) == problem.score({HOLE: want})
    assert np.array_equal(_decide(problem, got), _decide(problem, want)), (got, want)
    # The threshold written from the scan's answer decides as that answer does and moves
    # no further from the old value than the one written from Z3's. (Not always the same
    # number: Z3's value can sit elsewhere in the stretch, and the number is placed from
    # the value; other seeds found -1.25 vs -1.5, and 0.4 kept vs 1.3.)
    placed, _ = fit._place(problem, {HOLE: got}, HOLE, old, 1.0, None)
    placed_z3, _ = fit._place(problem, {HOLE: want}, HOLE, old, 1.0, None)
    assert np.array_equal(_decide(problem, placed), _decide(problem, got))
    assert abs(placed - old) <= abs(placed_z3 - old) + 1e-12


def test_the_scan_leaves_what_it_cannot_answer_to_z3() -> None:
    values = np.array([0.0, 1.0, 2.0])
    problem = Problem(AtomIs(0), (Atom(HOLE, "<", values),), np.array([True, False, True]), np.ones(3))
    assert fit._nearest_scan(problem, {HOLE: (0.5, 1.0)}, {HOLE: (0.0, 1.0)}) is None  # bounded
    halves = Problem(AtomIs(0), (Atom(HOLE, "<", values),), np.array([True, False, True]), np.full(3, 0.5))
    assert fit._nearest_scan(halves, {HOLE: (0.5, 1.0)}, {}) is None  # weights not whole
    two = Problem(And(AtomIs(0), AtomIs(1)), (Atom(HOLE, "<", values), Atom(("x", "r1"), ">", values)),
                  np.array([True, False, True]), np.ones(3))
    assert fit._nearest_scan(two, {HOLE: (0.5, 1.0), ("x", "r1"): (0.5, 1.0)}, {}) is None  # joint


@pytest.mark.parametrize("name", ["comments", "negative"])
def test_one_movable_threshold_repairs_as_with_z3(monkeypatch: pytest.MonkeyPatch, name: str) -> None:
    from ldips import api
    from ldips.lang.diagnostics import Diagnostics
    from ldips.lang.source import SourceFile

    program = checked((GOLDEN / f"{name}.asp").read_text(), f"{name}.asp")
    demos, _ = api.load_demos(SourceFile.read(GOLDEN / f"{name}.csv"), program.header, Diagnostics())
    assert demos is not None
    sites, _ = fit.find_sites(program.file.policy, program.header.input_types)
    for site in sites:
        only = Limits(only=(f"{site.span.line}:{site.span.column}",))
        scanned = repair(program, demos, limits=only)
        assert scanned.engine in ("scan", "none")
        with monkeypatch.context() as m:
            m.setattr(fit, "_nearest_scan", lambda *a: None)
            solved = repair(program, demos, limits=only)
        assert scanned.text == solved.text and scanned.after == solved.after, site.comparison
        assert [c.as_json() for c in scanned.changes] == [c.as_json() for c in solved.changes]

