"""Repair's promises as properties (issue 19): for random correction rows and
either comparison, a moved threshold lies inside the interval it reports,
every value of that interval decides the corrections as the repaired program
does, the repaired program decides as many rows as the best threshold can,
and a threshold no correction bounds on the far side goes just past the edge."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import checked, run_cli
from ldips.data.demos import Demos, to_csv
from ldips.lang.checker import Checked, check
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.interp import decide_all
from ldips.lang.parser import parse_text
from ldips.repair.fit import repair

HEADER = "actions A, B\ninput d : num m\n"
#: (op, number on the left): ``d < c``, ``c > d`` ... every way a threshold is written
FORMS = [(op, left) for op in ("<", ">", "<=", ">=") for left in (False, True)]


def program(op: str, left: bool, value: float) -> str:
    cmp = f"{value!r} {op} d" if left else f"d {op} {value!r}"
    return HEADER + f"\nif {cmp}: A\nelse: B\n"



def corrections(d: np.ndarray, fire: np.ndarray) -> Demos:
    n = d.shape[0]
    return Demos("<corrections>", ("A", "B"), {"d": d.astype(np.float64)}, np.zeros(n, dtype=np.int64),
                 np.where(fire, 0, 1).astype(np.int64), None, None)


def decisions(text: str, demos: Demos) -> np.ndarray:
    c = checked(text)
    assert c.file.policy is not None
    return decide_all(c.file.policy, c.header.actions, demos.inputs, demos.start)


def fires(op: str, left: bool, d: np.ndarray, x: float) -> np.ndarray:
    """Where ``program(op, left, x)`` takes its branch (``c > d`` is ``d < c``)."""
    if left:
        op = {"<": ">", ">": "<", "<=": ">=", ">=": "<="}[op]
    return {"<": d < x, ">": d > x, "<=": d <= x, ">=": d >= x}[op]


def best_correct(op: str, left: bool, d: np.ndarray, want: np.ndarray) -> int:
    """The most rows any value of the threshold decides as demonstrated (brute force)."""
    v = np.unique(d)
    cuts = np.concatenate([[v[0] - 1.0], v, (v[:-1] + v[1:]) / 2, [v[-1] + 1.0]])
    return max(int((fires(op, left, d, x) == want).sum()) for x in cuts)


values = st.floats(-10, 10, allow_nan=False).map(lambda x: round(x, 2))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(form=st.sampled_from(FORMS), old=values, rows=st.lists(st.tuples(values, st.booleans()), min_size=2, max_size=30))
def test_a_repaired_threshold_lies_in_its_interval_and_decides_what_repair_claims(form, old, rows):
    op, left = form
    d = np.array([r[0] for r in rows])
    want = np.array([r[1] for r in rows])
    demos = corrections(d, want)
    text = program(op, left, old)
    r = repair(checked(text), demos)
    got = decisions(r.text, demos)
    # the written program decides the rows the report says it does
    assert int((got == demos.next).sum()) == r.after.correct
    assert r.after.correct >= r.before.correct
    # first decide as many rows as any value of the threshold can
    assert r.after.correct == best_correct(op, left, d, want)
    if not r.changes:
        assert r.text == text
        return
    (change,) = r.changes
    lo, hi = change.interval
    assert lo < change.new < hi, change
    assert change.old == old and change.op == op and change.left == left
    # every value of the reported interval decides every row as the repaired program does
    if math.isfinite(lo) and math.isfinite(hi):
        inside = [lo + (hi - lo) * f for f in (0.001, 0.5, 0.999)]
    else:
        edge = lo if math.isfinite(lo) else hi
        toward = 1.0 if math.isfinite(lo) else -1.0
        inside = [edge + toward * 1e-6, edge + toward * 1e3] if math.isfinite(edge) else [-1e3, 0.0, 1e3]
        if math.isfinite(edge) and old != edge:
            # open on the far side: a tenth of the move past the edge (at most two tenths, as a shorter decimal)
            assert 0 < toward * (change.new - edge) <= 0.2 * abs(old - edge) + 1e-12, change
    for x in inside:
        assert np.array_equal(fires(op, left, d, x), fires(op, left, d, change.new)), (x, change)


@pytest.mark.parametrize("op,left,old,edge", [("<", False, 1.0, 5.0), (">", True, 1.0, 5.0),
                                              (">", False, 4.0, 0.5), ("<", True, 4.0, 0.5)],
                         ids=["d<1", "1>d", "d>4", "4<d"])
def test_a_threshold_no_correction_bounds_on_the_far_side_goes_just_past_the_last_one(tmp_path, op, left, old, edge):
    """Every correction row fires the branch (d from 0.5 to 5 m): the threshold
    moves past the farthest row by a tenth of its move, not anywhere beyond it."""
    d = np.linspace(0.5, 5.0, 40)
    demos = corrections(d, np.ones(40, dtype=bool))
    (tmp_path / "p.asp").write_text(program(op, left, old))
    (tmp_path / "c.csv").write_text(to_csv(checked(HEADER).header, demos.start, demos.next, demos.inputs))
    res = run_cli("repair", str(tmp_path / "p.asp"), str(tmp_path / "c.csv"), "--format", "json")
    assert res.exit_code == 0, res.output
    obj = json.loads(res.stdout)
    assert obj["after"]["accuracy"] == 1.0
    (change,) = obj["changes"]
    margin = 0.1 * abs(old - edge)
    toward = 1.0 if edge == 5.0 else -1.0
    assert 0 < toward * (change["new"] - edge) <= 2 * margin, change
    assert change["interval"] == ([edge, None] if toward > 0 else [None, edge])
    written = f"{old:g} {op} d" if left else f"d {op} {old:g}"
    assert (change["comparison"], change["old"], change["unit"]) == (written, old, "m")
    assert obj["thresholds"] == [{"line": 4, "column": 4 if left else 8, "branch": 1, "comparison": written, "feature": "d",
                                  "value": old, "unit": "m", "movable": True}]
    text = run_cli("repair", str(tmp_path / "p.asp"), str(tmp_path / "c.csv"), "-o", str(tmp_path / "out.asp"))
    assert text.exit_code == 0, text.output
    open_side = "(5 m, inf)" if toward > 0 else "(-inf, 0.5 m)"
    assert f"(any value in {open_side} decides the corrections alike)" in text.output, text.output
