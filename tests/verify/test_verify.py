"""ldips verify: proofs, counterexamples replayed through the evaluator, dead branches,
transitions, ranges, the over-approximations' soundness, exit statuses."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from conftest import ROOT, SKETCHES, run_cli
from ldips import api
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.source import SourceFile
from ldips.verify.check import CHECKS, verify
from ldips.verify.domain import domain_of

DEMOS = ROOT / "demos"


def _checked(text: str):
    diags = Diagnostics()
    checked = api.check_source(SourceFile("p.asp", text), diags)
    assert checked is not None, [d.message for d in diags.items]
    return checked


def _report(path_or_text: str | Path, *asserts: str, demos: Path | None = None, checks=CHECKS, widen: float = 0.0):
    diags = Diagnostics()
    if isinstance(path_or_text, Path):
        checked = api.load_program(path_or_text, diags)
    else:
        checked = _checked(path_or_text)
    assert checked is not None
    props = api.parse_properties(checked, api.assertion_sources(asserts), diags, "p.asp")
    assert props is not None, [d.message for d in diags.items]
    table = None
    if demos is not None:
        table, _ = api.load_demos_for(checked.header, demos, diags)
    return checked, api.verify(checked, props, ranges_from=table, widen=widen, checks=checks)


def _status(report, label: str) -> str:
    return next(a.status for a in report.answers if a.label == label)


# -- properties of the bundled references ---------------------------------------------------------
@pytest.mark.parametrize("program, prop, expected", [
    ("attacker_ref.asp", "start == Goto && dist(p_r, p_b) > 1 => next != Kick", "proved"),
    ("attacker_ref.asp", "next == Kick => dist(p_r, p_b) < 0.45", "proved"),
    ("attacker_ref.asp", "next == Kick => dist(p_r, p_b) < 0.3", "counterexample"),
    ("attacker_ref.asp", "next == Kick => norm(v_b) < 0.5", "counterexample"),
    ("deflector_ref.asp", "start == Kick => next == Kick", "proved"),
    ("deflector_ref.asp", "next == Wait => norm(v_b) <= 0.3", "proved"),
    ("deflector_ref.asp", "next == Setup => dist(p_r, p_b) >= 0.6", "proved"),
    ("deflector_ref.asp", "next == Setup => norm(v_b) > 1", "counterexample"),
    ("kick_program.asp", "start == Kick => next == Kick", "proved"),
    ("passer_ref.asp", "left && gap_front / v_ego < 2 => next != Pass", "proved"),
    ("passer_ref.asp", "!left && next == Pass => gap_adj_front > 15 && gap_adj_rear > 10", "proved"),
    ("passer_ref.asp", "!left && next == Pass => gap_adj_front > 20", "counterexample"),
])
def test_properties_of_the_references(program: str, prop: str, expected: str) -> None:
    checked, report = _report(SKETCHES / program, prop, checks=("asserts",))
    (answer,) = report.answers
    assert answer.status == expected, answer
    if expected == "counterexample":
        # The state refutes the property in the evaluator, in doubles.
        from ldips.verify.check import holds

        decl = next(p.decl for p in api.parse_properties(checked, api.assertion_sources([prop]), Diagnostics(), "x"))
        assert answer.state is not None
        assert (decl.premise is None or holds(decl.premise, checked, answer.state))
        assert not holds(decl.conclusion, checked, answer.state)


def test_a_counterexample_replays_through_ldips_eval(tmp_path: Path) -> None:
    """The one-row CSV of a counterexample: `ldips eval` decides there what verify says,
    and the state breaks the property (computed here from the CSV with numpy)."""
    result = run_cli("verify", str(SKETCHES / "attacker_ref.asp"), "--check", "asserts",
                     "--assert", "next == Kick => norm(v_b) < 0.5", "--format", "json")
    assert result.exit_code == 1
    obj = json.loads(result.stdout)
    (answer,) = obj["assertions"]
    assert answer["status"] == "counterexample"
    row = tmp_path / "cex.csv"
    row.write_text(answer["csv"])
    pred = tmp_path / "pred.csv"
    ev = run_cli("eval", str(SKETCHES / "attacker_ref.asp"), str(row), "--predictions", str(pred))
    assert ev.exit_code == 0, ev.output
    import csv

    (rec,) = list(csv.DictReader(pred.open()))
    assert rec["predicted"] == "Kick" == answer["state"]["next"]
    assert math.hypot(float(rec["v_b.x[m/s]"]), float(rec["v_b.y[m/s]"])) >= 0.5


def test_a_false_property_turns_true_when_the_threshold_is_tightened() -> None:
    text = (SKETCHES / "attacker_ref.asp").read_text()
    prop = "next == Kick => dist(p_r, p_b) < 0.45"
    assert _status(_report(text, prop, checks=("asserts",))[1], "--assert 1") == "proved"
    looser = text.replace("dist(p_r, p_b) < 0.45", "dist(p_r, p_b) < 0.46")
    assert _status(_report(looser, prop, checks=("asserts",))[1], "--assert 1") == "counterexample"


def test_assert_lines_of_the_file_are_checked_with_their_place() -> None:
    text = (SKETCHES / "attacker_ref.asp").read_text() + "assert next == Inter => norm(v_b) > 0.8\n"
    _, report = _report(text, checks=("asserts",))
    (answer,) = report.answers
    assert answer.label == f"p.asp:{text.count(chr(10))}" and answer.status == "proved"


# -- branches -------------------------------------------------------------------------------------
DEAD = """\
actions A, B, C
input d : num m
input e : num m
if d < 5: A
elif d < 3: B
elif d > 7: C
elif e > 1 && d > 6: B
elif d < 6: B
elif d >= 6: C
elif d > 100: A
else: C
"""


def test_dead_branches_say_what_shadows_them() -> None:
    _, report = _report(DEAD, checks=("branches",))
    got = {a.label: (a.status, a.detail) for a in report.answers}
    assert got["branch 1"][0] == "reachable"
    assert got["branch 2"] == ("dead", "dead: shadowed by branch 1")
    assert got["branch 3"][0] == "reachable"
    assert got["branch 4"][0] == "reachable"
    assert got["branch 5"][0] == "reachable"  # 5 <= d < 6
    assert got["branch 6"][0] == "reachable"  # 6 <= d <= 7
    assert got["branch 7"] == ("dead", "dead: shadowed by branches 1, 3, 5, 6 together") or \
        got["branch 7"][1].startswith("dead: shadowed by branch")
    assert got["else"][0] == "dead"
    # Every witness fires its branch in the evaluator.
    for i, a in enumerate(report.answers):
        if a.status == "reachable":
            assert a.state is not None and a.state.branch == i


def test_a_branch_dead_because_of_the_domain() -> None:
    text = "actions A, B\ninput d : num m in [0, 10]\nif d > 20: A\nelse: B\n"
    _, report = _report(text, checks=("branches",))
    assert [(a.status, a.detail) for a in report.answers][0] == \
        ("dead", "dead: its condition never holds in the input domain")
    free = text.replace(" in [0, 10]", "")
    assert _report(free, checks=("branches",))[1].answers[0].status == "reachable"


def test_every_branch_of_the_references_is_reachable() -> None:
    for name in ("attacker_ref.asp", "deflector_ref.asp", "passer_ref.asp", "passer_twoway_ref.asp", "kick_program.asp"):
        _, report = _report(SKETCHES / name, checks=("branches",))
        assert all(a.status == "reachable" for a in report.answers), (name, report.answers)
        assert report.exit_code == 0


# -- transitions ----------------------------------------------------------------------------------
def test_transitions_of_the_kick_program() -> None:
    _, report = _report(SKETCHES / "kick_program.asp", checks=("transitions",))
    pairs = {a.label: a.status for a in report.answers}
    assert pairs["Kick -> Goto"] == pairs["Kick -> Inter"] == "never"
    assert pairs["Kick -> Kick"] == pairs["Goto -> Kick"] == pairs["Inter -> Goto"] == "possible"
    assert report.reachable["Kick"] == ("Kick",)
    assert report.reachable["Goto"] == ("Goto", "Inter", "Kick")
    for a in report.answers:
        if a.status == "possible":
            s, nxt = a.label.split(" -> ")
            assert a.state is not None and (a.state.start, a.state.next) == (s, nxt)


# -- ranges ---------------------------------------------------------------------------------------
def test_header_ranges_and_observed_ranges_decide_the_answer() -> None:
    text = "actions A, B\ninput d : num m\ninput v : num m/s\nif d / v > 2: A\nelse: B\n"
    prop = "next == A => d > 1"
    assert _status(_report(text, prop, checks=("asserts",))[1], "--assert 1") == "counterexample"
    bounded = text.replace("input v : num m/s", "input v : num m/s in [0, 0.5]")
    assert _status(_report(bounded, prop, checks=("asserts",))[1], "--assert 1") == "counterexample"
    bounded = bounded.replace("input d : num m", "input d : num m in [0, 10]")
    # d / v > 2 with 0 < v <= 0.5 allows d = 0.5, so still refuted; with d >= 1 it is proved.
    proved = bounded.replace("in [0, 10]", "in [1.5, 10]")
    assert _status(_report(proved, prop, checks=("asserts",))[1], "--assert 1") == "proved"


def test_ranges_from_demonstrations_widened(tmp_path: Path) -> None:
    text = "actions A, B\ninput d : num m\nif d > 5: A\nelse: B\n"
    csv = tmp_path / "d.csv"
    csv.write_text("start,next,d[m]\nA,B,1\nB,B,4\n")
    checked = _checked(text)
    table, _ = api.load_demos_for(checked.header, csv, Diagnostics())
    dom = domain_of(checked, table, 0.0)
    assert dom.ranges["d"].components[0].lo == 1.0 and dom.ranges["d"].components[0].hi == 4.0
    props = api.parse_properties(checked, api.assertion_sources(["next == B"]), Diagnostics(), "p")
    assert verify(checked, dom, props, checks=("asserts",)).answers[0].status == "proved"
    wide = domain_of(checked, table, 0.5)  # [1 - 1.5, 4 + 1.5]
    assert wide.ranges["d"].components[0].hi == 5.5
    assert verify(checked, wide, props, checks=("asserts",)).answers[0].status == "counterexample"


def test_division_by_zero_never_fires_a_branch() -> None:
    text = "actions A, B\ninput d : num m\ninput v : num m/s\nif d / v > 2 || d / v <= 2: A\nelse: B\n"
    # True everywhere except where v = 0: then neither comparison holds (d / v is not finite).
    _, report = _report(text, "next == A", checks=("asserts",))
    (a,) = report.answers
    assert a.status == "counterexample" and a.state is not None and a.state.inputs["v"] == 0.0


# -- over-approximations --------------------------------------------------------------------------
def test_angle_is_refined_until_the_evaluator_agrees() -> None:
    text = ("actions A, B, C\ninput v : vec m/s\ninput d : num m in [0, 10]\n"
            "if d < 5: A\nelif angle(v) > 3.1 && norm(v) > 1: C\nelse: B\n")
    _, report = _report(text, "angle(v) > 3 && norm(v) > 2 && d > 6 => next == C", checks=("asserts",))
    (a,) = report.answers
    assert a.status == "counterexample"
    v = a.state.inputs["v"]
    assert 3 < math.atan2(v[1], v[0]) <= 3.1


def test_a_property_the_sine_bounds_cannot_prove_is_unknown_with_the_reason() -> None:
    text = "actions A, B\ninput d : num 1 in [0, 3]\nif sin(d) > 0.9: A\nelse: B\n"
    _, report = _report(text, "next == A => d < 2.1", checks=("asserts",))
    (a,) = report.answers
    assert a.status == "unknown" and "over-approximation of sin" in a.detail
    assert report.exit_code == 3
    # What the bounds can prove, they prove.
    _, report = _report(text, "next == A => d > 0.89", checks=("asserts",))
    assert report.answers[0].status == "proved"


_ANGLES: dict[int, tuple] = {}


def _angle_encoding(sectors: int) -> tuple:
    """An encoder's angle(v) term, v's components and the constraints on them, as one conjunction."""
    if sectors not in _ANGLES:
        import z3

        from ldips.lang import nodes as n
        from ldips.verify.encode import Encoder

        checked = _checked("actions A, B\ninput v : vec m\nif angle(v) > 0: A\nelse: B\n")
        enc = Encoder(checked.header, domain_of(checked), sectors=sectors)
        before = len(enc.constraints)
        a = enc.scalar(n.Call("angle", (n.Name("v"),))).value
        _ANGLES[sectors] = (enc, a, *enc.inputs["v"], z3.And(enc.constraints[before:]))
    return _ANGLES[sectors]


@settings(max_examples=150, deadline=None)
@given(st.floats(-1e3, 1e3) | st.sampled_from([0.0, -0.0, 1e-300, -1e-300]),
       st.floats(-1e3, 1e3) | st.sampled_from([0.0, -0.0, 1e-300, -1e-300]), st.sampled_from([64, 256]))
def test_the_angle_encoding_admits_the_true_angle(x: float, y: float, sectors: int) -> None:
    """Soundness: the sector constraints hold at (v, atan2(v)) for every vector, signed zeros included."""
    import z3

    enc, a, vx, vy, constraints = _angle_encoding(sectors)
    sub = [(vx, enc.real(x)), (vy, enc.real(y)), (a, enc.real(float(np.arctan2(y, x))))]
    assert z3.is_true(z3.simplify(z3.substitute(constraints, *sub))), (x, y)


_TRIG: list[tuple] = []


@settings(max_examples=150, deadline=None)
@given(st.floats(-20, 20) | st.sampled_from([0.0, -0.0, 1e-11, -1e-11, math.pi]))
def test_the_sine_and_cosine_bounds_admit_the_true_values(t: float) -> None:
    """Soundness: the bounds on sin(d) and cos(d) (with the unit circle) hold at the evaluator's values."""
    import z3

    from ldips.lang import nodes as n
    from ldips.verify.encode import Encoder

    if not _TRIG:
        checked = _checked("actions A, B\ninput d : num 1\nif sin(d) > 0: A\nelse: B\n")
        enc = Encoder(checked.header, domain_of(checked))
        s = enc.scalar(n.Call("sin", (n.Name("d"),))).value
        c = enc.scalar(n.Call("cos", (n.Name("d"),))).value
        _TRIG.append((enc, s, c, enc.inputs["d"], z3.And(enc.constraints[1:])))
    enc, s, c, d, constraints = _TRIG[0]
    sub = [(d, enc.real(t)), (s, enc.real(float(np.sin(t)))), (c, enc.real(float(np.cos(t))))]
    assert z3.is_true(z3.simplify(z3.substitute(constraints, *sub))), t


# -- the command line -----------------------------------------------------------------------------
def test_exit_statuses(tmp_path: Path) -> None:
    ok = run_cli("verify", str(SKETCHES / "deflector_ref.asp"), "--assert", "start == Kick => next == Kick")
    assert ok.exit_code == 0, ok.output
    assert "proved" in ok.stdout and "result:" in ok.stdout
    bad = tmp_path / "dead.asp"
    bad.write_text(DEAD)
    assert run_cli("verify", str(bad), "--check", "branches").exit_code == 1
    sin = tmp_path / "sin.asp"
    sin.write_text("actions A, B\ninput d : num 1 in [0, 3]\nassert next == A => d < 2.1\nif sin(d) > 0.9: A\nelse: B\n")
    assert run_cli("verify", str(sin), "--check", "asserts").exit_code == 3
    typo = run_cli("verify", str(SKETCHES / "deflector_ref.asp"), "--assert", "next == Kik")
    assert typo.exit_code == 1 and "--assert 1:1:16: error[E208]" in typo.output
    holes = run_cli("verify", str(SKETCHES / "deflector.asp"))
    assert holes.exit_code == 1 and "E304" in holes.output
    assert run_cli("verify", str(tmp_path / "missing.asp")).exit_code == 2


def test_states_csv_scores_one_in_eval(tmp_path: Path) -> None:
    states = tmp_path / "states.csv"
    result = run_cli("verify", str(SKETCHES / "passer_ref.asp"), "--ranges-from", str(DEMOS / "passer.csv"),
                     "--states", str(states))
    assert result.exit_code == 0, result.output
    ev = run_cli("eval", str(SKETCHES / "passer_ref.asp"), str(states), "--format", "json")
    obj = json.loads(ev.stdout)
    assert obj["accuracy"] == 1.0 and obj["rows"] == 8 + 16  # 8 branch witnesses, 16 possible pairs
