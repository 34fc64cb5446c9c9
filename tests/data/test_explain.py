"""`ldips explain` (ASP_LANGUAGE.md section 6) and `eval --predictions`'
`branch` and `correct` columns."""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT, SKETCHES, run_cli as run

KICK_CSV = ROOT / "demos" / "kick.csv"


@pytest.fixture
def wrong(tmp_path: Path) -> Path:
    """The kick program with its kick distance moved from 0.2 m to 0.3 m: 13 rows go wrong."""
    p = tmp_path / "wrong.asp"
    p.write_text((SKETCHES / "kick_program.asp").read_text().replace("< 0.2 &&", "< 0.3 &&"))
    return p


def _rows() -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(KICK_CSV.read_text())))


def test_explain_json_agrees_with_the_data(wrong: Path) -> None:
    r = run("explain", str(wrong), str(KICK_CSV), "--format", "json", "--max-rows", "0")
    assert r.exit_code == 0
    e = json.loads(r.stdout)
    assert (e["rows"], e["correct"], e["misclassified"]) == (400, 387, 13)
    # Per branch: claims partition the rows; the right ones add up to the correct ones.
    assert [b["branch"] for b in e["branches"]] == [1, 2, "else"]
    assert sum(b["claimed"] for b in e["branches"]) == 400 and sum(b["correct"] for b in e["branches"]) == 387
    assert [(b["claimed"], b["correct"]) for b in e["branches"]] == [(161, 148), (148, 148), (91, 91)]
    counts = np.array(e["confusion"]["counts"])
    assert counts.sum() == 400 and np.trace(counts) == 387
    assert e["confusion"]["actions"] == ["Goto", "Inter", "Kick"]
    # Each misclassified row is the CSV row it names, with the margins computed from its cells.
    rows = _rows()
    assert len(e["misclassified_rows"]) == 13
    for m in e["misclassified_rows"]:
        cells = rows[m["row"] - 2]  # row 1 is the header
        assert cells["next"] == m["expected"] != m["predicted"] and cells["start"] == m["start"]
        assert int(cells["episode"]) == m["episode"]
        assert m["branch"] == 1 and m["predicted"] == "Kick"
        d = next(c for c in m["compared"] if c["comparison"] == "dist(p_r, p_b) < 0.3")
        dist = np.hypot(float(cells["p_r.x[m]"]) - float(cells["p_b.x[m]"]),
                        float(cells["p_r.y[m]"]) - float(cells["p_b.y[m]"]))
        assert d["left"] == pytest.approx(dist) and d["right"] == 0.3 and d["unit"] == "m"
        assert d["margin"] == pytest.approx(0.3 - dist) and d["holds"] is True
        assert (d["line"], d["column"]) == (8, 22)  # kick_program.asp line 8: `... || (dist(p_r, p_b) < 0.3 && ...`
        assert 0.2 <= dist < 0.3  # exactly the rows the wrong threshold took


def test_explain_text(wrong: Path) -> None:
    r = run("explain", str(wrong), str(KICK_CSV), "--max-rows", "2")
    assert r.exit_code == 0
    out = r.stdout.splitlines()
    assert out[0] == f"{wrong} on {KICK_CSV}: 387 of 400 rows decided as demonstrated (accuracy 0.9675)"
    assert any(ln.startswith("branch 1 -> Kick       8      161      148    0.9193") for ln in out)
    assert "misclassified rows: 13" in out
    assert out.count("  and 11 more rows not shown (--max-rows N shows N, 0 shows all)") == 1
    first = next(ln for ln in out if ln.startswith("  row "))
    assert first == "  row 3, episode 1: start Goto, expected Inter, predicted Kick by branch 1 (line 8)"
    detail = out[out.index(first) + 1]
    assert detail.startswith("      branch 1 fired: dist(p_r, p_b) = 0.2062 m < 0.3 m: true (margin +0.09378 m)")
    assert "branch 2 (Inter) was not reached (branch 1 fired first): norm(v_b) = 1.228 m/s > 1 m/s" in \
        out[out.index(first) + 2]
    i = out.index("confusion matrix (rows: demonstrated next action; columns: predicted)")
    assert out[i + 1].split() == ["Goto", "Inter", "Kick"]
    assert out[i + 2].split() == ["Goto", "91", "0", "9"]


def test_explain_a_perfect_program() -> None:
    r = run("explain", str(SKETCHES / "kick_program.asp"), str(ROOT / "demos" / "kick_test.csv"))
    assert r.exit_code == 0 and "misclassified rows: none" in r.stdout


def test_explain_errors(tmp_path: Path) -> None:
    r = run("explain", str(SKETCHES / "kick.asp"), str(KICK_CSV))
    assert r.exit_code == 1 and "error[E304]" in r.stderr  # a sketch, not a program
    r = run("explain", str(SKETCHES / "kick_program.asp"), str(KICK_CSV), "--plot", str(tmp_path / "p.svg"))
    assert r.exit_code == 2 and "must end in .png" in r.stderr


def test_plot_is_a_reproducible_png(wrong: Path, tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    a, b = tmp_path / "a.png", tmp_path / "b.png"
    for out in (a, b):
        r = run("explain", str(wrong), str(KICK_CSV), "--plot", str(out))
        assert r.exit_code == 0 and f"wrote {out}" in r.stderr
    data = a.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    assert data == b.read_bytes()


def test_predictions_have_branch_and_correct(wrong: Path, tmp_path: Path) -> None:
    out = tmp_path / "pred.csv"
    r = run("eval", str(wrong), str(KICK_CSV), "--predictions", str(out))
    assert r.exit_code == 0
    pred = list(csv.DictReader(io.StringIO(out.read_text())))
    assert len(pred) == 400
    assert all(p["correct"] == ("true" if p["predicted"] == p["next"] else "false") for p in pred)
    assert {p["branch"] for p in pred} == {"1", "2", "else"}
    assert all(p["predicted"] == {"1": "Kick", "2": "Inter", "else": "Goto"}[p["branch"]] for p in pred)
    e = json.loads(run("explain", str(wrong), str(KICK_CSV), "--format", "json", "--max-rows", "0").stdout)
    wrong_rows = [i + 2 for i, p in enumerate(pred) if p["correct"] == "false"]
    assert wrong_rows == [m["row"] for m in e["misclassified_rows"]]
    # The file reads back as demonstrations: the added columns are not inputs (no W411).
    again = run("eval", str(wrong), str(out))
    assert again.exit_code == 0 and "W411" not in again.stderr
