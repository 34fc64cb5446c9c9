"""The scripts in examples/ run end to end as a user runs them (a fresh process,
from the repository root) and say what their docstrings promise."""

from __future__ import annotations

import re
import subprocess
import sys

import pytest

from conftest import ROOT

pytest.importorskip("pandas")


def test_units_dataframe_trains_evaluates_and_runs_in_cm_and_km_h() -> None:
    proc = subprocess.run([sys.executable, "examples/units_dataframe.py"], capture_output=True, text=True,
                          timeout=600, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert "columns p_r.x[cm], p_r.y[cm], v_r.x[km/h], v_r.y[km/h]" in out
    # the thresholds are written in the declared units (the SI program's 1.8 m is 180 cm)
    assert "if start == Kick && dist(p_r, p_b) < 180 || dist(p_r, p_b) < 22.74 && norm(v_r - v_b) < 0.32: Kick" in out
    assert "  dist(p_r, p_b) < 180 cm" in out and "  norm(v_r - v_b) < 0.32 km/h" in out
    held = re.search(r"held-out episodes: accuracy (\d\.\d+) \((\d+)/377 rows\)", out)
    # the SI sketch on the SI table gives 0.2274 m, 0.09 m/s, 2.387 m/s and 0.817 (308/377) held out
    assert held is not None and held.group(2) == "308"
    assert "moving with it at 20 km/h -> Kick" in out
    run = re.search(r"soccer-attacker: success (\d\.\d+) .* over 300 episodes", out)
    assert run is not None and float(run.group(1)) > 0.85, out

