"""Thresholds in the units the user declared: a program over ``speed : num km/h``
is written ``speed > 50``, not ``13.89``, wherever it is written (synth, its JSON,
explain, repair), and the written program, read back and run on the table in
declared units, decides as the SI program does (a hypothesis property); the
kick sketch in cm and km/h synthesizes the SI golden's program in those units."""

from __future__ import annotations

import csv
import io
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings, strategies as st

from conftest import ROOT, SKETCHES, TESTS, UPDATE, run_cli as run
from ldips.api import check_source, load_demos
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.interp import decide_all, values
from ldips.lang.parser import parse_text
from ldips.lang.pretty import policy as pretty_policy
from ldips.lang.scaled import to_written
from ldips.lang.source import SourceFile
from ldips.lang.units import read_unit

GOLDEN = TESTS / "golden" / "units"
#: the kick sketch's inputs in cm and km/h (positions, velocities)
KICK_UNITS = {"p_r": "cm", "p_b": "cm", "v_r": "km/h", "v_b": "km/h"}


def _checked(text: str, name: str = "p.asp"):  # noqa: ANN202
    diags = Diagnostics()
    got = check_source(SourceFile(name, text), diags)
    assert got is not None, [d.message for d in diags.items]
    return got


def _in_units(csv_text: str, units: dict[str, str], bracket: set[str]) -> str:
    """The SI table ``csv_text`` with each input's columns in ``units`` (named in the
    column header for inputs in ``bracket``, else left to the declaration)."""
    rows = list(csv.reader(io.StringIO(csv_text)))
    head, out = rows[0], [list(r) for r in rows[1:]]
    for j, col in enumerate(head):
        base = col.split("[")[0]
        name = base.split(".")[0]
        if name not in units:
            continue
        scale = read_unit(units[name]).scale
        head[j] = f"{base}[{units[name]}]" if name in bracket else base
        for r in out:
            r[j] = repr(float(r[j]) / scale)
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows([head, *out])
    return buf.getvalue()


def _declared(sketch: str, units: dict[str, str]) -> str:
    lines = []
    for line in sketch.splitlines():
        for name, unit in units.items():
            for si in ("m/s", "m"):
                if line.startswith(f"input {name} : vec {si} "):
                    line = line.replace(f": vec {si} ", f": vec {unit} ", 1)
        lines.append(line)
    return "\n".join(lines) + "\n"


@pytest.fixture(scope="module")
def kick_units(tmp_path_factory) -> tuple[Path, Path]:  # noqa: ANN001
    d = tmp_path_factory.mktemp("kick_units")
    sketch, demos = d / "kick_units.asp", d / "kick_units.csv"
    sketch.write_text(_declared((SKETCHES / "kick.asp").read_text(), KICK_UNITS))
    demos.write_text(_in_units((ROOT / "demos" / "kick.csv").read_text(), KICK_UNITS, {"p_r", "v_r"}))
    return sketch, demos


@pytest.mark.parametrize("name, sketch", [("kick_units", "kick.asp"), ("kick_header_units", "kick_header.asp")])
def test_synthesis_writes_thresholds_in_declared_units(name: str, sketch: str, kick_units, tmp_path: Path,
                                                       monkeypatch: pytest.MonkeyPatch) -> None:  # noqa: ANN001
    _, demos = kick_units
    s = tmp_path / f"{name}.asp"
    s.write_text(_declared((SKETCHES / sketch).read_text(), KICK_UNITS))
    monkeypatch.chdir(tmp_path)
    r = run("synth", s.name, str(demos))
    assert r.exit_code == 0, r.output
    expected = GOLDEN / f"{name}.asp"
    if UPDATE:
        expected.write_text(r.stdout, encoding="utf-8")
    assert r.stdout == expected.read_text(encoding="utf-8")
    # the same decisions as the SI golden on the SI table
    si_golden = TESTS / "golden" / "synth" / f"{sketch}"
    si = _checked(si_golden.read_text())
    ours = _checked(r.stdout)
    si_demos, _ = load_demos(SourceFile("kick.csv", (ROOT / "demos" / "kick.csv").read_text()), si.header, Diagnostics())
    our_demos, _ = load_demos(SourceFile("u.csv", demos.read_text()), ours.header, Diagnostics())
    assert si_demos is not None and our_demos is not None
    assert np.array_equal(decide_all(si.file.policy, si.header.actions, si_demos.inputs, si_demos.start),
                          decide_all(ours.file.policy, ours.header.actions, our_demos.inputs, our_demos.start))


def test_the_kick_thresholds_are_the_si_ones_in_cm_and_km_h(kick_units) -> None:  # noqa: ANN001
    # the SI golden: dist(p_r, p_b) < 0.2 && norm(v_r - v_b) < 0.5 ... norm(v_b) > 1
    text = (GOLDEN / "kick_units.asp").read_text()
    assert "dist(p_r, p_b) < 20 && norm(v_r - v_b) < 1.8: Kick" in text and "elif norm(v_b) > 3.6: Inter" in text


def test_json_summary_explain_and_repair_speak_the_declared_units(kick_units, tmp_path: Path) -> None:  # noqa: ANN001
    sketch, demos = kick_units
    r = run("synth", str(sketch), str(demos), "--format", "json")
    assert r.exit_code == 0
    got = json.loads(r.stdout)
    t = got["thresholds"][0]
    assert (t["value"], t["text"], t["unit"], t["comparison"]) == (20.0, "20", "cm", "dist(p_r, p_b) < 20")
    assert t["si"]["value"] == pytest.approx(0.2) and t["si"]["unit"] == "m"
    lo, hi = t["interval"]
    assert lo < 20 < hi and t["si"]["interval"][0] == pytest.approx(lo / 100)
    assert [x["unit"] for x in got["thresholds"]] == ["cm", "km/h", "km/h"]
    branch = got["branches"][0]
    assert [h["value"] for h in branch["holes"]] == ["20", "1.8"] and branch["thresholds"][1]["unit"] == "km/h"
    summary = run("synth", str(sketch), str(demos)).stderr
    assert "?x@10:39 = 20 cm in (" in summary and "?x@11:11 = 3.6 km/h in (" in summary
    program = tmp_path / "p.asp"
    program.write_text(json.loads(r.stdout)["program"])
    explained = run("explain", str(program), str(demos)).stdout
    assert "dist(p_r, p_b) < 20 && norm(v_r - v_b) < 1.8" in explained
    # repair against corrections that want a kick from 30 cm: the number moves in cm
    rows = list(csv.reader(io.StringIO(demos.read_text())))
    fixed = [rows[0]]
    checked = _checked(program.read_text())
    d, _ = load_demos(SourceFile("u.csv", demos.read_text()), checked.header, Diagnostics())
    assert d is not None
    dist = np.hypot(*(d.inputs["p_r"] - d.inputs["p_b"]).T)
    rel = np.hypot(*(d.inputs["v_r"] - d.inputs["v_b"]).T)
    kick = checked.header.actions.index("Kick")
    for row, di, vi, nxt in zip(rows[1:], dist, rel, d.next):
        if 0.2 <= di < 0.3 and vi < 0.5 and nxt != kick:
            row = [*row[:2], "Kick", *row[3:]]
        fixed.append(row)
    corrections = tmp_path / "corrections.csv"
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(fixed)
    corrections.write_text(buf.getvalue())
    repaired = run("repair", str(program), str(corrections), "-o", str(tmp_path / "r.asp"))
    assert repaired.exit_code == 0, repaired.output
    assert "dist(p_r, p_b) < 20 cm -> 3" in repaired.stderr  # 30 cm or just past it, in cm
    text = (tmp_path / "r.asp").read_text()
    assert "input p_r : vec cm" in text and "dist(p_r, p_b) < 3" in text


# -- the property: the written program decides as the SI one ----------------------------------
#: inputs with their SI unit and the declared units one may pick, and how the SI values are drawn
INPUTS = {
    "a": ("num", "m", ("m", "cm", "mm", "km"), (0.0, 100.0)),
    "b": ("num", "m/s", ("m/s", "km/h", "mph", "cm/s"), (0.0, 30.0)),
    "c": ("num", "s", ("s", "ms", "min", "h"), (0.01, 5.0)),
    "p": ("vec", "m", ("m", "cm", "mm"), (-50.0, 50.0)),
    "q": ("vec", "m", ("m", "cm", "mm"), (-50.0, 50.0)),
    "heading": ("num", "rad", ("rad", "deg"), (-3.0, 3.0)),
}
#: features whose written unit makes them evaluate right on declared values (no sum of two units)
HOMOGENEOUS = ("a", "b * c", "a / c", "norm(p)", "dist(p, q)", "sq(a)", "p.x / b", "abs(heading)", "b * c / a",
               "sqrt(sq(a))", "dot(p, q) / c")
#: features that mix units of one dimension or leave their unit: written in SI where they must be
MIXED = ("a + b * c", "b - a / c", "a + p.y", "heading + angle(p)", "sin(heading) * a", "norm(p - q) - a")


def _draw_program(data, features: tuple[str, ...]) -> tuple[dict[str, str], list[tuple[str, str]], list[str]]:  # noqa: ANN001
    units = {k: data.draw(st.sampled_from(spec[2]), label=k) for k, spec in INPUTS.items()}
    atoms = data.draw(st.lists(st.tuples(st.sampled_from(features), st.sampled_from(["<", ">", "<=", ">="])),
                               min_size=1, max_size=3), label="atoms")
    joins = data.draw(st.lists(st.sampled_from(["&&", "||"]), min_size=len(atoms) - 1, max_size=len(atoms) - 1))
    return units, atoms, joins


def _header(units: dict[str, str]) -> str:
    return "actions Go, Stop\n" + "".join(f"input {k} : {INPUTS[k][0]} {u}\n" for k, u in units.items())


def _si_table(rng: np.random.Generator, rows: int) -> dict[str, np.ndarray]:
    out = {}
    for k, (kind, _, _, (lo, hi)) in INPUTS.items():
        out[k] = rng.uniform(lo, hi, size=(rows, 2) if kind == "vec" else rows)
    return out


def _csv(env: dict[str, np.ndarray], units: dict[str, str], bracket: set[str]) -> str:
    head, cols = ["start", "next"], [["Go"] * len(env["a"]), ["Go"] * len(env["a"])]
    for k, v in env.items():
        scale = read_unit(units[k]).scale
        unit = f"[{units[k]}]" if k in bracket else ""
        if v.ndim == 2:
            head += [f"{k}.x{unit}", f"{k}.y{unit}"]
            cols += [[repr(float(x) / scale) for x in v[:, 0]], [repr(float(x) / scale) for x in v[:, 1]]]
        else:
            head.append(f"{k}{unit}")
            cols.append([repr(float(x) / scale) for x in v])
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows([head, *zip(*cols)])
    return buf.getvalue()


def _programs(data, features: tuple[str, ...]):  # noqa: ANN001, ANN202
    """An SI program over random features with thresholds between data values, the
    same program written in random declared units, and the SI table."""
    units, atoms, joins = _draw_program(data, features)
    rng = np.random.default_rng(data.draw(st.integers(0, 2 ** 32 - 1), label="seed"))
    env = _si_table(rng, 40)
    si_units = {k: spec[1] for k, spec in INPUTS.items()}
    start = np.zeros(40, dtype=np.int64)
    parts = []
    for feature, op in atoms:
        f = values(parse_text(f"actions Go, Stop\nif {feature} > 0: Go\nelse: Stop\n").policy.branches[0].cond.left,
                   env, start, ("Go", "Stop"))
        finite = np.unique(f[np.isfinite(f)])
        assume(finite.size >= 2)
        i = data.draw(st.integers(0, finite.size - 2), label="cut")
        cut = float((finite[i] + finite[i + 1]) / 2)
        assume(np.min(np.abs(finite - cut)) > 1e-9 * max(abs(cut), 1.0))
        parts.append(f"{feature} {op} {cut!r}")
    cond = parts[0] + "".join(f" {j} {p}" for j, p in zip(joins, parts[1:]))
    si = _checked(_header(si_units) + f"if {cond}: Stop\nelse: Go\n", "si.asp")
    declared = _checked(_header(units), "declared.asp").header
    written = to_written(replace(si.file, decls=()), declared)
    assert written.policy is not None
    return si, units, _header(units) + "\n" + pretty_policy(written.policy), env


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_the_written_program_read_back_decides_as_the_si_program(data) -> None:  # noqa: ANN001
    si, units, text, env = _programs(data, HOMOGENEOUS + MIXED)
    bracket = set(data.draw(st.lists(st.sampled_from(sorted(INPUTS)), unique=True), label="bracketed"))
    back = _checked(text, "written.asp")
    demos, _ = load_demos(SourceFile("d.csv", _csv(env, units, bracket)), back.header, Diagnostics())
    assert demos is not None
    start = np.zeros(demos.n, dtype=np.int64)
    want = decide_all(si.file.policy, si.header.actions, env, start)
    assert np.array_equal(decide_all(back.file.policy, back.header.actions, demos.inputs, start), want), text
    # and printing it again gives the same text (the numbers read back exactly)
    again = to_written(replace(back.file, decls=()), back.header)
    assert again.policy is not None and text.endswith(pretty_policy(again.policy))


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.data())
def test_a_homogeneous_feature_is_written_in_the_unit_its_declared_inputs_imply(data) -> None:  # noqa: ANN001
    """Evaluated as written on the numbers in their declared units, with no conversion
    at all, the program decides as the SI one: its thresholds are in the unit implied."""
    si, units, text, env = _programs(data, HOMOGENEOUS)
    assume(units["p"] == units["q"])  # dist(p, q), dot(p, q): one unit for both
    raw = {k: v / read_unit(units[k]).scale for k, v in env.items()}
    start = np.zeros(len(env["a"]), dtype=np.int64)
    tree = parse_text(text)
    assert tree.policy is not None
    with np.errstate(all="ignore"):
        naive = decide_all(tree.policy, si.header.actions, raw, start)
    assert np.array_equal(naive, decide_all(si.file.policy, si.header.actions, env, start)), text


def test_a_sum_of_two_units_of_one_dimension_is_written_in_si() -> None:
    from ldips.lang.scaled import shown

    h = _checked(_header({"a": "cm", "b": "km/h", "c": "ms", "p": "cm", "q": "mm", "heading": "deg"})).header
    cases = {"a": "cm", "b * c": "km*ms/h", "a / c": "cm/ms", "dist(p, q)": "m", "norm(p)": "cm",
             "a + b * c": "m", "sq(a)": "cm^2", "sqrt(sq(a))": "cm", "heading": "deg", "sin(heading)": "1"}
    for text, unit in cases.items():
        e = parse_text(f"actions Go, Stop\nif {text} > 0: Go\nelse: Stop\n").policy.branches[0].cond.left
        got = shown(e, h.input_types, h.unit_of)
        assert got is not None and got.text == unit, text
