"""Structural repair (``--extend``): a branch's condition grows by one synthesized
conjunct or disjunct where moving thresholds is not enough, reported apart
from the threshold moves, and only where it clearly decides more rows — also
of the held-out episodes."""

from __future__ import annotations

import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from ldips import api
from ldips.lang.checker import check
from ldips.data.demos import Demos, to_csv
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.parser import parse, parse_text
from ldips.repair.fit import Limits, repair
from ldips.lang.source import SourceFile
from ldips.data.synthetic import demonstrate
from conftest import checked, recorded_runs, run_cli as run, SKETCHES

HEADER = "actions Stop, Go\ninput gap : num m\ninput v : num m/s\n\n"



def corrections(truth: str, rows: int = 240, seed: int = 0, episodes: int | None = 10) -> Demos:
    d = demonstrate(checked(truth), rows, seed=seed,
                    sampler=lambda h, k, rng: {"gap": rng.uniform(0, 4, k), "v": rng.uniform(0, 2, k)})
    return replace(d, episode=None if episodes is None else np.arange(d.n) * episodes // d.n)


def test_a_missing_conjunct_is_synthesized() -> None:
    old = HEADER + "if gap < 2: Stop  # near\nelse: Go\n"
    demos = corrections(HEADER + "if gap < 2 && v > 1: Stop\nelse: Go\n")
    thresholds_only = repair(checked(old), demos)
    fixed = repair(checked(old), demos, limits=Limits(extend=True))
    assert thresholds_only.after.accuracy < 0.9 and fixed.after.accuracy == 1.0
    (ext,) = fixed.extensions
    assert (ext.branch, ext.connective, ext.condition) == (0, "&&", "gap < 2")
    assert ext.predicate.startswith("v > ") and ext.gain == fixed.after.correct - thresholds_only.after.correct
    assert not any(op in ext.predicate for op in ("&&", "||"))  # one conjunct: one comparison
    assert ext.gain_held_out is not None and ext.gain_held_out > 0 and ext.held_out_episodes == 3
    assert fixed.changes == ()  # reported apart: the structure grew, no threshold moved
    assert fixed.after_thresholds == thresholds_only.after
    assert fixed.text == old.replace("gap < 2:", f"gap < 2 && {ext.predicate}:")
    assert parse_text(fixed.text) == fixed.program


def test_a_missing_disjunct_is_synthesized() -> None:
    old = HEADER + "if gap < 1: Stop\nelse: Go\n"
    demos = corrections(HEADER + "if gap < 1 || v > 1.5: Stop\nelse: Go\n")
    fixed = repair(checked(old), demos, limits=Limits(extend=True))
    (ext,) = fixed.extensions
    assert ext.connective == "||" and ext.predicate.startswith("v > ") and fixed.after.accuracy == 1.0
    assert fixed.text == old.replace("gap < 1:", f"gap < 1 || {ext.predicate}:")


def test_no_extension_where_thresholds_suffice() -> None:
    old = HEADER + "if gap < 2 && v > 1: Stop\nelse: Go\n"
    demos = corrections(HEADER + "if gap < 2.5 && v > 1: Stop\nelse: Go\n")
    fixed = repair(checked(old), demos, limits=Limits(extend=True))
    assert fixed.extensions == () and [c.feature for c in fixed.changes] == ["gap"]
    assert fixed.after.accuracy == 1.0


def test_an_extension_that_only_fits_the_training_episodes_is_refused() -> None:
    """Corrections whose training episodes (not the held-out 2nd, 5th, 8th) say Go
    for fast, near states: `&& v < 1.7` wins on them and loses on the held-out ones."""
    truth = HEADER + "if gap < 2: Stop\nelse: Go\n"
    demos = corrections(truth, rows=400)
    held = np.isin(demos.episode, [1, 4, 7])
    flip = ~held & (demos.inputs["gap"] < 2) & (demos.inputs["v"] > 1.7)
    assert flip.sum() >= 10
    noisy = replace(demos, next=np.where(flip, 1, demos.next))
    fixed = repair(checked(truth), noisy, limits=Limits(extend=True))
    assert fixed.extensions == () and fixed.text == truth
    assert any("held-out episode" in note and "not applied" in note for note in fixed.notes), fixed.notes


def test_an_extension_smaller_than_min_gain_is_refused() -> None:
    """Without episodes there is nothing to hold out: the minimum gain keeps two
    mislabelled rows from growing the program; lowering it lets them."""
    truth = HEADER + "if gap < 2: Stop\nelse: Go\n"
    demos = corrections(truth, rows=300, episodes=None)
    idx = np.flatnonzero((demos.inputs["gap"] < 2) & (demos.inputs["v"] > 1.9))[:2]
    assert idx.size == 2
    noisy = replace(demos, next=demos.next.copy())
    noisy.next[idx] = 1
    guarded = repair(checked(truth), noisy, limits=Limits(extend=True))
    assert guarded.extensions == () and guarded.text == truth
    loose = repair(checked(truth), noisy, limits=Limits(extend=True, min_gain=1))
    assert len(loose.extensions) == 1 and loose.extensions[0].gain_held_out is None
    # the minimum is exact: a gain of g rows passes min_gain g, not g + 0.5
    gain = loose.extensions[0].gain
    assert len(repair(checked(truth), noisy, limits=Limits(extend=True, min_gain=gain)).extensions) == 1
    assert repair(checked(truth), noisy, limits=Limits(extend=True, min_gain=gain + 0.5)).extensions == ()


def test_extend_through_the_cli(tmp_path: Path) -> None:
    old = HEADER + "if gap < 2 || v > 1.9: Stop  # near, or fast\nelse: Go\n"
    truth = checked(HEADER + "if (gap < 2.4 || v > 1.9) && v > 0.5: Stop\nelse: Go\n")
    d = corrections(HEADER + "if (gap < 2.4 || v > 1.9) && v > 0.5: Stop\nelse: Go\n")
    (tmp_path / "p.asp").write_text(old)
    (tmp_path / "d.csv").write_text(to_csv(truth.header, d.start, d.next, d.inputs, d.episode, None))
    p, csv, out = str(tmp_path / "p.asp"), str(tmp_path / "d.csv"), str(tmp_path / "q.asp")
    r = run("repair", p, csv, "--extend", "-o", out, "--annotate", "--report", str(tmp_path / "r.json"))
    assert r.exit_code == 0, r.output
    lines = r.stderr.splitlines()
    assert lines[0].endswith("-> 1.0000 (240/240); balanced " + lines[0].split("balanced ")[1].split(" -> ")[0]
                              + " -> 1.0000")
    assert f"  {p}:5:10 gap < 2 m -> 2.4 m  (any value in" in "\n".join(lines)
    assert "conditions extended: 1" in lines
    (ext_line,) = [ln for ln in lines if ln.startswith(f"  {p}:5:4 branch 1 (Stop): gap < 2 || v > 1.9 -> ")]
    assert "(gap < 2 || v > 1.9) && v > " in ext_line
    written = Path(out).read_text()
    # the threshold moved, the condition grew (with parentheses), the comment stayed; --annotate says both
    line = written.splitlines()[4]
    assert line.startswith("if (gap < 2.4 || v > 1.9) && v > ") and "# near, or fast  # gap < 2:" in line
    assert "extended by `&& v > " in line
    assert run("check", out).exit_code == 0
    report = json.loads((tmp_path / "r.json").read_text())
    assert [c["feature"] for c in report["changes"]] == ["gap"]
    assert [(e["branch"], e["connective"]) for e in report["extensions"]] == [(1, "&&")]
    assert report["after"]["accuracy"] == 1.0 and report["after_thresholds"]["accuracy"] < 1.0
    # without --extend: thresholds only, no extension
    obj = json.loads(run("repair", p, csv, "--format", "json").stdout)
    assert obj["extensions"] == [] and obj["after"]["accuracy"] < 1.0


def test_extend_in_the_library_entry_point() -> None:
    old = HEADER + "if gap < 2: Stop\nelse: Go\n"
    demos = corrections(HEADER + "if gap < 2 && v > 1: Stop\nelse: Go\n")
    done = api.repair(checked(old), demos, extend=True, min_gain=5)
    assert len(done.result.extensions) == 1
    assert api.evaluate(done.checked, demos)[1].accuracy == 1.0
    with pytest.raises(api.UsageError):
        api.repair(checked(old), demos, extend=True, only=["v"])


def test_a_missing_conjunct_of_the_attacker_is_found_from_ten_simulated_runs(tmp_path: Path) -> None:
    """Ten simulated runs of an attacker that intercepts only a ball more than 1 m
    away: no threshold of the reference can say that, --extend grows its Inter
    condition by the missing comparison and nothing else."""
    source = (SKETCHES / "attacker_ref.asp").read_text()
    truth = source.replace("elif norm(v_b) > 0.8: Inter", "elif norm(v_b) > 0.8 && dist(p_r, p_b) > 1: Inter")
    csv = recorded_runs(tmp_path, truth, source)
    r = run("repair", str(tmp_path / "attacker.asp"), csv, "--extend", "--format", "json")
    assert r.exit_code == 0, r.output
    obj = json.loads(r.stdout)
    assert obj["changes"] == [] and obj["after"]["accuracy"] == 1.0 > obj["after_thresholds"]["accuracy"]
    (ext,) = obj["extensions"]
    assert (ext["branch"], ext["connective"], ext["line"]) == (2, "&&", 13)
    feature, _, value = ext["predicate"].rpartition(" > ")
    assert feature == "dist(p_r, p_b)" and abs(float(value) - 1) < 0.05
    assert ext["gain_held_out"] > 0
    assert obj["program"] == source.replace("norm(v_b) > 0.8: Inter", f"norm(v_b) > 0.8 && {ext['predicate']}: Inter")
