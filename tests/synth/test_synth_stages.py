"""The synthesis stages read and tested alone, and what
their reports carry: every filled threshold with its unit, its place and its
interval."""

from __future__ import annotations

import json

import numpy as np
from click.testing import CliRunner

from conftest import ROOT
from ldips.lang import nodes as n
from ldips.lang.thresholds import dim_of
from ldips.synth.l1.atoms import solve_condition
from ldips.synth.budget import Budget
from ldips.cli import main
from ldips.lang.dims import LENGTH, Dim
from ldips.synth.options import Options
from ldips.lang.parser import parse_text
from ldips.data.demos import Demos
from ldips.synth.l2.bank import FeatureBank
from ldips.lang.header import Header
from ldips.synth.l3.predicates import Candidates, Literal, learn, solve_shape, to_expr
from ldips.lang.types import Num


def test_a_condition_s_thresholds_alone():
    cond = parse_text("actions A, B\ninput gap : num m\n\nif gap < ?x: A\nelse: B\n").policy.branches[0].cond
    gap = np.array([0.5, 1.0, 1.5, 3.0, 3.5, 4.0])
    want = gap < 2
    f = solve_condition(cond, {"gap": gap}, np.zeros(6, dtype=np.int64), ("A", "B"), want, np.ones(6), Options())
    assert f.score == 6
    (t,) = f.thresholds
    assert t.hole == ("x", "#0") and t.value == 2 and t.interval == (1.5, 3.0)
    assert (t.span.line, t.span.column) == (4, 10)


def test_a_shape_of_two_atoms_solved_jointly_alone():
    header, inputs = _two_inputs(200, 0)
    x, y = inputs["x"], inputs["y"]
    target = (x < 1.5) & (y > 2.5)
    demos = Demos("<t>", header.actions, inputs, np.zeros(200, dtype=np.int64), target.astype(np.int64))
    c = Candidates.build(FeatureBank(header, inputs, depth=1), demos, header, np.ones(200, dtype=bool),
                         [(target, np.ones(200))])
    xi, yi = (list(c.exprs).index(n.Name(k)) for k in ("x", "y"))
    shape = ((Literal(True, xi, True), Literal(True, yi, False)),)
    everything = np.ones(200, dtype=bool)
    # far-off starting thresholds: the joint solve moves both
    solved = solve_shape(c, shape, [3.5, 0.5], target, np.ones(200), everything, Options(), Budget.start(60))
    assert solved.correct == 200 and solved.thresholds == (1.5, 2.5)
    expr, records = to_expr(c, solved)
    assert [r.node for r in records] == [expr.left.right, expr.right.right]


def _two_inputs(rows: int, seed: int):
    rng = np.random.default_rng(seed)
    x, y = rng.uniform(0, 4, rows), rng.uniform(0, 4, rows)
    header = Header(("A", "B"), (("x", Num(LENGTH)), ("y", Num(LENGTH))), ops=())
    return header, {"x": x, "y": y}


def test_a_predicate_search_alone():
    header, inputs = _two_inputs(300, 1)
    target = (inputs["x"] < 1.5) | (inputs["y"] > 3)
    demos = Demos("<t>", header.actions, inputs, np.zeros(300, dtype=np.int64), target.astype(np.int64))
    bank = FeatureBank(header, inputs, depth=1)
    c = Candidates.build(bank, demos, header, np.ones(300, dtype=bool), [(target, np.ones(300))])
    learned = learn(c, np.ones(c.count, dtype=bool), target, Options(), Budget.start(60))
    found = learned.found(c)
    assert found.correct == 300
    assert {t.value for t in found.thresholds} == {1.5, 3}


def test_dimensions_of_expressions():
    types = {"gap": Num(LENGTH), "v": Num(Dim(1, -1, 0))}
    assert dim_of(parse_text("actions A\ninput gap : num m\ninput v : num m/s\n\nif gap / v < 1: A\nelse: A\n")
                  .policy.branches[0].cond.left, types) == Dim(0, 1, 0)


def _synth_json(*args: str) -> dict:
    res = CliRunner().invoke(main, ["synth", *args, "--format", "json"])
    assert res.exit_code in (0, 3), res.output
    return json.loads(res.stdout)


def test_sketch_thresholds_carry_unit_place_and_interval(monkeypatch):
    monkeypatch.chdir(ROOT)
    obj = _synth_json("sketches/kick.asp", "demos/kick.csv")
    got = {(t["line"], t["column"]): t for t in obj["thresholds"]}
    assert set(got) == {(10, 39), (10, 63), (11, 11)}  # the three ?x of sketches/kick.asp
    assert got[(10, 39)]["unit"] == "m" and got[(10, 39)]["value"] == 0.2
    assert got[(10, 63)]["unit"] == "m/s" and got[(11, 11)]["unit"] == "m/s"  # ?e > ?x: the feature's unit
    for t in obj["thresholds"]:
        lo, hi = t["interval"]
        assert lo < t["value"] < hi
        assert t["hole"] is not None  # a hole of the sketch


def test_header_only_thresholds_point_into_the_written_program(monkeypatch):
    monkeypatch.chdir(ROOT)
    obj = _synth_json("sketches/kick_header.asp", "demos/kick.csv")
    lines = obj["program"].splitlines()
    assert obj["thresholds"]
    for t in obj["thresholds"]:
        assert t["hole"] is None and t["unit"] in ("m", "m/s")  # a number of the written program
        at = lines[t["line"] - 1][t["column"] - 1:]
        assert at.startswith(t["text"])
        assert lines[t["line"] - 1][: t["column"] - 1].rstrip().endswith(t["comparison"].rsplit(" ", 1)[0])


def test_layer_times_add_up_to_no_more_than_the_total(monkeypatch):
    monkeypatch.chdir(ROOT)
    obj = _synth_json("sketches/kick_header.asp", "demos/kick.csv")
    assert sum(obj["seconds"].values()) <= obj["seconds_total"] + 1e-6


def test_the_summary_gives_units_and_places(monkeypatch):
    monkeypatch.chdir(ROOT)
    res = CliRunner().invoke(main, ["synth", "sketches/kick.asp", "demos/kick.csv"])
    assert res.exit_code == 0
    assert "?x@10:39 = 0.2 m in (" in res.stderr
