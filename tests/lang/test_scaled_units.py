"""Units as people write them (ldips/lang/units.py): what they read as, that the
factors are pint's, that unknown ones are E110 with a "did you mean", that
dimension checking is unchanged, and that values and numbers are read into SI."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

from conftest import run_cli as run
from ldips.lang.dims import DIMENSIONLESS, LENGTH, MASS, TIME, Dim, UnitError
from ldips.lang.units import PREFIXES, SYMBOLS, read_unit

VELOCITY = LENGTH / TIME


@pytest.mark.parametrize("text, scale, dim", [
    ("m", 1.0, LENGTH), ("m/s^2", 1.0, Dim(1, -2, 0)), ("rad", 1.0, DIMENSIONLESS), ("[1,-1,0]", 1.0, VELOCITY),
    ("cm", 0.01, LENGTH), ("mm", 1e-3, LENGTH), ("km", 1e3, LENGTH), ("um", 1e-6, LENGTH), ("µm", 1e-6, LENGTH),
    ("ms", 1e-3, TIME), ("min", 60.0, TIME), ("h", 3600.0, TIME), ("g", 1e-3, MASS), ("kg", 1.0, MASS),
    ("km/h", 1 / 3.6, VELOCITY), ("km / h", 1 / 3.6, VELOCITY), ("cm/s^2", 0.01, Dim(1, -2, 0)),
    ("deg", math.pi / 180, DIMENSIONLESS), ("deg/s", math.pi / 180, TIME.inverse()), ("mrad", 1e-3, DIMENSIONLESS),
    ("1/min", 1 / 60, TIME.inverse()), ("g*cm/s^2", 1e-5, Dim(1, -2, 1)), ("m/ms", 1e3, VELOCITY),
    ("mph", 0.44704, VELOCITY), ("kph", 1 / 3.6, VELOCITY),
])
def test_a_unit_reads_as_its_factor_to_si_and_dimension(text: str, scale: float, dim: Dim) -> None:
    u = read_unit(text)
    assert u.dim == dim and u.scale == pytest.approx(scale, rel=1e-15) and u.text == text.strip()
    assert u.is_si == (scale == 1.0)


def test_every_factor_is_pints() -> None:
    pint = pytest.importorskip("pint")
    ureg = pint.UnitRegistry()
    names = {"h": "hour", "°": "degree", "kn": "knot", "kph": "kilometer/hour", "in": "inch", "mi": "mile"}
    texts = list(SYMBOLS) + [p + b for p in PREFIXES for b in ("m", "s", "g", "rad") if p != "µ"]
    for text in texts:
        ours = read_unit(text)
        theirs = ureg.Quantity(1, ureg.parse_units(names.get(text, text))).to_base_units()
        assert ours.scale == pytest.approx(float(theirs.magnitude), rel=1e-12), text
        dims = {k.strip("[]"): int(v) for k, v in theirs.dimensionality.items()}
        assert Dim(dims.get("length", 0), dims.get("time", 0), dims.get("mass", 0)) == ours.dim, text


@pytest.mark.parametrize("text, message, offset", [
    ("kmph", "unknown unit 'kmph': did you mean 'mph', 'kph' or 'km/h'?", 0),
    ("m/sec", "unknown unit 'sec': did you mean 's'?", 2),
    ("parsec", "unknown unit 'parsec': units are built from m, s, kg", 0),  # the contract's bad_unit case
    ("m s", "unexpected 's' in unit; join units with * and /", 2),  # juxtaposition is no product
    ("K", "unknown unit 'K'", 0),
    ("km/h^x", "unexpected '^'", 4),
])
def test_an_unknown_unit_is_located_with_a_hint(text: str, message: str, offset: int) -> None:
    with pytest.raises(UnitError) as e:
        read_unit(text)
    assert e.value.message.startswith(message) and e.value.offset == offset


def test_an_unknown_unit_in_a_declaration_is_e110_at_the_unit(tmp_path) -> None:  # noqa: ANN001
    p = tmp_path / "u.asp"
    p.write_text("actions Wait, Go\ninput v : num kmph\n")
    r = run("check", str(p))
    assert r.exit_code == 1
    assert "u.asp:2:15: error[E110]: unknown unit 'kmph': did you mean 'mph', 'kph' or 'km/h'?" in r.output


def test_an_unknown_unit_in_a_csv_header_is_located_with_the_hint(tmp_path) -> None:  # noqa: ANN001
    p, d = tmp_path / "u.asp", tmp_path / "d.csv"
    p.write_text("actions Wait, Go\ninput v : num km/h\nif v > 3: Go\nelse: Wait\n")
    d.write_text("start,next,v[kmh]\nWait,Go,4\n")
    r = run("check", str(p), str(d))
    assert r.exit_code == 1 and "d.csv:1:" in r.output and "did you mean 'km/h'" in r.output


@pytest.mark.parametrize("body, ok", [
    ("if speed > 50: Go", True),
    ("if speed - v > 1: Go", True),  # km/h and m/s: both velocities
    ("if speed > gap: Go", False),  # a velocity is not a length
    ("if speed * t > gap: Go", True),  # km/h * ms is a length
    ("if sin(heading) > 0.5: Go", True),  # deg is dimensionless, as rad is
    ("if heading + angle(p) > 1: Go", True),
    ("if sin(gap) > 0.5: Go", False),
])
def test_dimension_checking_is_unchanged(tmp_path, body: str, ok: bool) -> None:  # noqa: ANN001
    p = tmp_path / "u.asp"
    p.write_text("actions Wait, Go\ninput speed : num km/h\ninput v : num m/s\ninput gap : num cm\n"
                 "input t : num ms\ninput heading : num deg\ninput p : vec cm\n" + body + "\nelse: Wait\n")
    r = run("check", str(p))
    assert (r.exit_code == 0) == ok, r.output


def test_values_and_numbers_are_read_into_si(tmp_path) -> None:  # noqa: ANN001
    from ldips.api import check_source, load_demos
    from ldips.lang.diagnostics import Diagnostics
    from ldips.lang.source import SourceFile

    text = "actions Wait, Go\ninput speed : num km/h\ninput heading : num deg\nif speed > 36 && heading < 90: Go\nelse: Wait\n"
    diags = Diagnostics()
    checked = check_source(SourceFile("u.asp", text), diags)
    assert checked is not None, diags
    cond = checked.file.policy.branches[0].cond
    assert cond.left.right.value == pytest.approx(10.0) and cond.right.right.value == pytest.approx(math.pi / 2)
    # a column without a unit is in the declared one; a column's own unit wins
    demos, _ = load_demos(SourceFile("d.csv", "start,next,speed,heading[rad],t[ms]\nWait,Go,72,1.5,250\n"),
                          checked.header, diags)
    assert demos is not None, diags
    assert demos.inputs["speed"][0] == pytest.approx(20.0) and demos.inputs["heading"][0] == 1.5
    assert np.allclose(demos.t, [0.25])


def _slowing(columns: str, seed: int) -> str:
    """200 rows of a driver who slows above 50 km/h closer than 300 cm (speed in km/h, gap in cm)."""
    rng = np.random.default_rng(seed)
    speed, gap = rng.uniform(0, 100, 200), rng.uniform(0, 1000, 200)
    rows = [f"Cruise,{'Slow' if v > 50 and g < 300 else 'Cruise'},{v:.3f},{g:.2f}" for v, g in zip(speed, gap)]
    return f"start,next,{columns}\n" + "\n".join(rows) + "\n"


def test_a_sketch_without_inputs_declares_the_csv_headers_units(tmp_path) -> None:  # noqa: ANN001
    s, d = tmp_path / "h.asp", tmp_path / "d.csv"
    s.write_text("actions Cruise, Slow\n")
    d.write_text(_slowing("speed[km/h],gap[cm]", 3))
    r = run("synth", str(s), str(d))
    assert r.exit_code == 0, r.output
    assert "input speed : num km/h  # from the demonstrations' header" in r.stdout
    assert "input gap : num cm  # from the demonstrations' header" in r.stdout
    assert "gap < 300" in r.stdout and "speed > 50" in r.stdout


def test_verify_reads_ranges_and_asserts_in_declared_units(tmp_path) -> None:  # noqa: ANN001
    p = tmp_path / "v.asp"
    p.write_text("actions Cruise, Slow\ninput speed : num km/h in [0, 130]\ninput gap : num cm\n"
                 "if speed > 50 && gap < 300: Slow\nelse: Cruise\nassert speed > 100 => next == Cruise\n")
    r = run("verify", str(p), "--assert", "speed > 40 => next == Slow", "--assert", "speed > 60 && gap < 250 => next == Slow")
    out = r.output
    assert "speed in [0, 36.1111] m/s (header)" in out  # 130 km/h
    assert re.search(r"proved +--assert 2 +speed > 60 && gap < 250 => next == Slow", out)
    assert re.search(r"counterexample +--assert 1 +speed > 40 => next == Slow", out)  # 40 < speed <= 50 km/h
    # 100 km/h is inside the range (read as 100 m/s it would be outside, and the assert vacuously proved)
    assert re.search(r"counterexample +\S+v.asp:6 +speed > 100 => next == Cruise", out)
    assert "if speed > 50 && gap < 300: Slow" in out


def test_a_predicate_hole_is_reported_as_written(tmp_path) -> None:  # noqa: ANN001
    import json

    s, d = tmp_path / "b.asp", tmp_path / "d.csv"
    s.write_text("actions Cruise, Slow\ninput speed : num km/h\ninput gap : num cm\n\nif ?b: Slow\nelse: Cruise\n")
    d.write_text(_slowing("speed,gap", 4))
    r = run("synth", str(s), str(d), "--format", "json")
    assert r.exit_code == 0, r.output
    got = json.loads(r.stdout)
    assert "if gap < 300 && speed > 50: Slow" in got["program"]
    branch = got["branches"][0]
    assert branch["condition"] == "gap < 300 && speed > 50" and branch["holes"][0]["value"] == branch["condition"]
    assert [(t["text"], t["unit"]) for t in got["thresholds"]] == [("300", "cm"), ("50", "km/h")]
