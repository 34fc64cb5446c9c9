"""Units and places wherever a threshold is shown: the synth
summary, its JSON and --report, repair's report, and --annotate comments in
the written program; the +/- counts explained; time parts that add up."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from conftest import ROOT, SKETCHES, run_cli as run
from ldips.lang.parser import parse_text

KICK = str(SKETCHES / "kick.asp")
KICK_CSV = str(ROOT / "demos" / "kick.csv")


@pytest.fixture(scope="module")
def kick_json() -> dict:
    r = run("synth", KICK, KICK_CSV, "--format", "json")
    assert r.exit_code == 0
    return json.loads(r.stdout)


def test_summary_gives_hole_place_value_unit_interval() -> None:
    r = run("synth", KICK, KICK_CSV)
    assert r.exit_code == 0
    err = r.stderr.splitlines()
    # kick.asp line 10: `if start == Kick || (dist(p_r, p_b) < ?x && norm(v_r - v_b) < ?x): Kick`; line 11: `elif ?e > ?x`.
    assert "      ?x@10:39 = 0.2 m in (0.1929 m, 0.2012 m)" in err
    assert "      ?x@10:63 = 0.5 m/s in (0.4972 m/s, 0.5136 m/s)" in err
    assert "      ?e@11:6 = norm(v_b)" in err
    assert "      ?x@11:11 = 1 m/s in (0.9898 m/s, 1.002 m/s)" in err
    # The +/- counts are explained once, before the branches.
    legend = next(ln for ln in err if "+/" in ln and "branches" in ln)
    assert "of the rows that reach the branch" in legend
    assert "  branch 1 -> Kick: L1, 148+/252-, accuracy 1.0000" in err


def test_json_and_report_carry_unit_line_column_interval(kick_json: dict, tmp_path: Path) -> None:
    ts = kick_json["thresholds"]
    assert [(t["hole"], t["unit"], t["line"], t["column"], t["text"]) for t in ts] == [
        ("?x", "m", 10, 39, "0.2"), ("?x", "m/s", 10, 63, "0.5"), ("?x", "m/s", 11, 11, "1")]
    for t in ts:
        lo, hi = t["interval"]
        assert lo < t["value"] < hi and t["file"] == KICK
    report = tmp_path / "r.json"
    assert run("synth", KICK, KICK_CSV, "--report", str(report), "-o", str(tmp_path / "p.asp")).exit_code == 0
    assert json.loads(report.read_text())["thresholds"] == ts


def test_annotate_writes_comments_and_the_same_program(tmp_path: Path) -> None:
    plain, noted = tmp_path / "plain.asp", tmp_path / "noted.asp"
    assert run("synth", KICK, KICK_CSV, "-o", str(plain)).exit_code == 0
    assert run("synth", KICK, KICK_CSV, "-o", str(noted), "--annotate").exit_code == 0
    text = noted.read_text()
    assert ("if start == Kick || dist(p_r, p_b) < 0.2 && norm(v_r - v_b) < 0.5: Kick  "
            "# ?x@10:39 = 0.2 m in (0.1929 m, 0.2012 m); ?x@10:63 = 0.5 m/s in (0.4972 m/s, 0.5136 m/s)\n") in text
    assert "elif norm(v_b) > 1: Inter  # ?x@11:11 = 1 m/s in (0.9898 m/s, 1.002 m/s)\n" in text
    assert parse_text(text) == parse_text(plain.read_text())
    assert run("check", str(noted)).exit_code == 0


def test_header_only_thresholds_have_units_and_places() -> None:
    r = run("synth", str(SKETCHES / "kick_header.asp"), KICK_CSV, "--format", "json")
    assert r.exit_code == 0
    obj = json.loads(r.stdout)
    program = obj["program"].split("\n")
    ts = obj["thresholds"]
    assert ts and all(t["hole"] is None and t["unit"] in ("m", "m/s") for t in ts)
    for t in ts:  # the place is the number in the written program
        line = program[t["program_line"] - 1]
        assert line[t["program_column"] - 1:].startswith(t["text"])
    text = run("synth", str(SKETCHES / "kick_header.asp"), KICK_CSV).stderr
    # (the L3 report gives the interval too)
    assert any(line.startswith("      dist(p_r, p_b) < 0.2 m (@8:38)") for line in text.splitlines())


def test_repair_report_has_units(tmp_path: Path) -> None:
    wrong = tmp_path / "wrong.asp"
    wrong.write_text((SKETCHES / "kick_program.asp").read_text().replace("< 0.2 &&", "< 0.3 &&"))
    r = run("repair", str(wrong), KICK_CSV)
    assert r.exit_code == 0
    assert (f"  {wrong}:8:39 dist(p_r, p_b) < 0.3 m -> 0.2 m  (any value in (0.1929 m, 0.2012 m) decides the "
            "corrections alike)") in r.stderr.splitlines()
    obj = json.loads(run("repair", str(wrong), KICK_CSV, "--format", "json").stdout)
    assert [(c["unit"], c["line"], c["column"], c["old"], c["new"]) for c in obj["changes"]] == [("m", 8, 39, 0.3, 0.2)]
    noted = tmp_path / "noted.asp"
    assert run("repair", str(wrong), KICK_CSV, "-o", str(noted), "--annotate").exit_code == 0
    assert "# dist(p_r, p_b) < 0.3: 0.3 m -> 0.2 m, any value in (0.1929 m, 0.2012 m) keeps these decisions" \
        in noted.read_text()
    assert run("check", str(noted)).exit_code == 0


def test_time_parts_add_up_to_the_total(kick_json: dict) -> None:
    from ldips.api import time_breakdown

    parts = kick_json["seconds_breakdown"]
    assert sum(parts.values()) == pytest.approx(kick_json["seconds_total"], abs=1e-9)
    # The raw report nests enumeration inside L2 (and L1 inside L3): the parts never exceed the total.
    assert time_breakdown({"enumerate": 0.35, "L1": 0.01, "L2": 0.55, "L3": 0.0}, 0.56) == \
        pytest.approx({"enumerate": 0.35, "L1": 0.01, "search": 0.20})
    over = time_breakdown({"enumerate": 2.0, "L1": 2.0, "L3": 5.0}, 3.0)
    assert sum(over.values()) == pytest.approx(3.0) and over["search"] == 0.0
    # Exclusive stage times (a report whose parts do not overlap) are kept, the remainder named.
    assert time_breakdown({"features": 0.2, "atoms": 0.3}, 1.0) == pytest.approx(
        {"features": 0.2, "atoms": 0.3, "other": 0.5})
    text = run("synth", KICK, KICK_CSV).stderr
    line = next(ln for ln in text.splitlines() if ln.startswith("time: "))
    total = float(line.split()[1])
    shown = [float(w) for w in line.replace("=", " ").split() if w.replace(".", "").isdigit()][1:]
    assert abs(sum(shown) - total) <= 0.015  # each part is rounded to 0.01 s


def test_a_named_hole_shared_by_branches(tmp_path: Path) -> None:
    """Solved jointly: every occurrence of ?x_far gets its place and the one interval."""
    sketch = tmp_path / "j.asp"
    sketch.write_text("actions Wait, Go\ninput gap : num m\ninput v : num m/s\n\n"
                      "if start == Wait && gap > ?x_far: Go\nelif start == Go && gap > ?x_far && v > ?x: Go\n"
                      "else: Wait\n")
    import random

    rng = random.Random(5)
    rows = ["start,next,gap[m],v[m/s]"]
    for _ in range(60):
        s, g, v = rng.choice(["Wait", "Go"]), rng.uniform(0, 10), rng.uniform(0, 5)
        rows.append(f"{s},{'Go' if g > 4 and (s == 'Wait' or v > 1) else 'Wait'},{g:.3f},{v:.3f}")
    csv = tmp_path / "j.csv"
    csv.write_text("\n".join(rows) + "\n")
    obj = json.loads(run("synth", str(sketch), str(csv), "--format", "json").stdout)
    far = [t for t in obj["thresholds"] if t["hole"] == "?x_far"]
    assert [(t["line"], t["column"], t["unit"]) for t in far] == [(5, 27, "m"), (6, 27, "m")]
    assert far[0]["interval"] == far[1]["interval"] is not None
    [v] = [t for t in obj["thresholds"] if t["hole"] == "?x"]
    assert (v["line"], v["column"], v["unit"]) == (6, 41, "m/s") and v["interval"]
