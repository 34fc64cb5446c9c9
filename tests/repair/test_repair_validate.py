"""Success-aware repair (ldips.repair.validate, ldips repair --validate-env): among repairs that agree
with the corrections, the one that plays best on training problems, never one worse than the program."""

from __future__ import annotations

import json
import re

from conftest import ROOT, run_cli

from ldips.data.synthetic import demonstrate
from ldips.lang.checker import check
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.parser import parse_text
from ldips.repair.validate import validate

HEADER = "actions Stop, Go\ninput gap : num m\ninput v : num m/s\n"


def checked(text: str):
    diags = Diagnostics()
    c = check(parse_text(text), "<test>", diags)
    assert c is not None, diags.items
    return c


def _threshold(text: str) -> float:
    return float(re.search(r"gap < ([0-9.]+)", text).group(1))


def test_the_candidates_agree_with_the_corrections_and_rollouts_choose():
    old = checked(HEADER + "\nif gap < 2 || v > 1.5: Stop\nelse: Go\n")
    demos = demonstrate(checked(HEADER + "\nif gap < 2.6 || v > 1.5: Stop\nelse: Go\n"), 400, seed=3)
    played = []

    def play(text: str) -> float:  # a made-up target: the nearer gap's threshold to 2.9, the better
        played.append(text)
        return 1.0 - abs(_threshold(text) - 2.9)

    got = validate(old, demos, play)
    labels = [c.label for c in got.candidates]
    assert labels[:2] == ["unrepaired", "minimal"] and "near-high" in labels and "near-low" in labels
    assert len(played) == len(got.candidates) == len(set(played))  # each distinct program played once
    minimal = got.candidates[1]
    lo, hi = got.minimal.changes[0].interval
    assert minimal.agreement.accuracy == 1.0 and lo < _threshold(minimal.text) < hi
    # the near-high end agrees with the corrections as well, and is what plays best here
    assert got.best.label == "near-high" and got.best.agreement.accuracy == 1.0
    assert _threshold(got.best.text) > _threshold(minimal.text)


def test_no_candidate_that_plays_worse_than_the_program_is_chosen():
    old = checked(HEADER + "\nif gap < 2: Stop\nelse: Go\n")
    demos = demonstrate(checked(HEADER + "\nif gap < 2.6: Stop\nelse: Go\n"), 300, seed=4)
    got = validate(old, demos, lambda text: 1.0 if _threshold(text) == 2 else 0.5)
    assert got.best.label == "unrepaired" and got.best.text == old.file.source_text
    # ties keep the earlier (smaller) edit: the program itself
    tie = validate(old, demos, lambda text: 0.7)
    assert tie.chosen == 0


def test_cli_repair_validates_in_the_target_profile(tmp_path):
    out, report = tmp_path / "fixed.asp", tmp_path / "report.json"
    res = run_cli("repair", str(ROOT / "sketches" / "deflector_ref.asp"), str(ROOT / "demos" / "deflector_real.csv"),
                  "--validate-env", "soccer-deflector", "--physics", "real", "--validate-episodes", "6",
                  "--workers", "1", "-o", str(out), "--report", str(report))
    assert res.exit_code == 0, res.output
    doc = json.loads(report.read_text())
    assert doc["validate_env"] == "soccer-deflector" and doc["physics"] == "real" and doc["validate_episodes"] == 6
    assert doc["candidates"][0]["label"] == "unrepaired" and doc["chosen"] in {c["label"] for c in doc["candidates"]}
    best = next(c for c in doc["candidates"] if c["label"] == doc["chosen"])
    assert all(best["success"] >= c["success"] for c in doc["candidates"])
    assert out.read_text() == doc["program_text"] and "<- chosen" in res.output
    # each candidate names the thresholds it moved: the comparison as the program writes it, old and new
    assert doc["candidates"][0]["moved"] == []
    moved = [m for c in doc["candidates"][1:] for m in c["moved"]]
    assert moved and all(set(m) == {"comparison", "old", "new"} and m["old"] != m["new"] for m in moved)
    reference = (ROOT / "sketches" / "deflector_ref.asp").read_text()
    assert all(m["comparison"].split(" ")[0] in reference for m in moved)


def test_cli_repair_refuses_options_validation_does_not_combine_with(tmp_path):
    for extra in (["--max-change", "0.2"], ["--extend"], ["--only", "dist(p_r, p_b)"]):
        res = run_cli("repair", str(ROOT / "sketches" / "deflector_ref.asp"), str(ROOT / "demos" / "deflector_real.csv"),
                      "--validate-env", "soccer-deflector", *extra)
        assert res.exit_code == 2 and "--validate-env chooses among its own candidates" in res.output, extra
    res = run_cli("repair", str(ROOT / "sketches" / "deflector_ref.asp"), str(ROOT / "demos" / "deflector_real.csv"),
                  "--physics", "real")
    assert res.exit_code == 2 and "--physics is for --validate-env" in res.output
