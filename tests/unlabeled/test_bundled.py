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
