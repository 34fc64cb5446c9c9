"""The bundled unlabeled recording: `ldips synth` labels it by EM and finds the demonstrator's boundary."""

from __future__ import annotations

import csv
import re

from click.testing import CliRunner
from conftest import ROOT

from ldips.cli import main

SKETCH = ROOT / "sketches" / "braking_unlabeled.asp"
DEMOS = ROOT / "demos" / "braking_unlabeled.csv"


def test_the_bundled_unlabeled_recording_is_labelled_and_its_boundary_found(tmp_path) -> None:
    assert "next" not in DEMOS.read_text().splitlines()[0].split(",")  # no labels in it
    outs = []
    for k in range(2):
        out, labels = tmp_path / f"p{k}.asp", tmp_path / f"l{k}.csv"
        res = CliRunner().invoke(main, ["synth", str(SKETCH), str(DEMOS), "-o", str(out), "--labels-out", str(labels)])
        assert res.exit_code == 0, res.output
        assert "EM (" in res.output and "log-likelihood" in res.output
        outs.append((out.read_text(), labels.read_text()))
    assert outs[0] == outs[1]  # deterministic
    program, labels = outs[0]
    # the demonstrator brakes with probability sigmoid((0.55 - r) / 0.02) of the stopping ratio r
    ratio = float(re.search(r"/ sq\(vel\) < ([0-9.]+): Brake", program).group(1))
    assert abs(ratio - 0.55) < 0.03, program
    rows = list(csv.DictReader(labels.splitlines()))
    assert len(rows) == len(DEMOS.read_text().splitlines()) - 1
    assert {r["next"] for r in rows} == {"Accelerate", "Cruise", "Brake"}


def test_commands_and_their_rules_in_scaled_units_give_the_same_program(tmp_path) -> None:
    """The command declared and recorded in cm/s^2, its rules' numbers in cm/s^2 or their own
    unit: read into SI, the same model, so the same labels and program as in m/s^2."""
    sketch = SKETCH.read_text().replace("observe acc : num m/s^2", "observe acc : num cm/s^2")
    sketch = sketch.replace("normal(2.5, 1 m/s^2)", "normal(250, 1 m/s^2)").replace("normal(0, 1 m/s^2)", "normal(0, 100)")
    lines = DEMOS.read_text().splitlines()
    assert lines[0].endswith("acc[m/s^2]")
    rows = [lines[0].replace("acc[m/s^2]", "acc[cm/s^2]")]
    for line in lines[1:]:
        cells = line.split(",")
        cells[-1] = repr(float(cells[-1]) * 100)
        rows.append(",".join(cells))
    (tmp_path / "s.asp").write_text(sketch)
    (tmp_path / "d.csv").write_text("\n".join(rows) + "\n")
    got = []
    for sk, demos, out in ((tmp_path / "s.asp", tmp_path / "d.csv", tmp_path / "cm.asp"), (SKETCH, DEMOS, tmp_path / "m.asp")):
        res = CliRunner().invoke(main, ["synth", str(sk), str(demos), "-o", str(out)])
        assert res.exit_code == 0, res.output
        got.append(out.read_text().split("\n\n")[-1])
    assert got[0] == got[1]
