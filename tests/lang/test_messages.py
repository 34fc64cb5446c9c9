"""Messages that used to mislead, one regression test each."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import ROOT, SKETCHES, run_cli as run

HEADER = "actions Wait, Go\ninput gap : num m\ninput fast : bool\n"


def write(tmp: Path, name: str, text: str | bytes) -> str:
    p = tmp / name
    if isinstance(text, bytes):
        p.write_bytes(text)
    else:
        p.write_text(text, encoding="utf-8")
    return str(p)


def heads(stderr: str) -> list[str]:
    return [ln for ln in stderr.splitlines() if "error[" in ln or "warning[" in ln]


# -- W412 names the contradicting rows and points at them ---------------------------------------
def test_contradictions_name_their_rows(tmp_path: Path) -> None:
    asp = write(tmp_path, "h.asp", HEADER)
    csv = write(tmp_path, "d.csv", "start,next,gap[m],fast\n"
                "Wait,Go,1,true\n"      # row 2
                "Wait,Wait,2,false\n"   # row 3
                "Wait,Wait,1,true\n"    # row 4: contradicts row 2
                "Go,Go,1,true\n"        # row 5: another start, no conflict
                "Wait,Go,2,false\n")    # row 6: contradicts row 3
    r = run("check", asp, csv)
    assert r.exit_code == 0
    w = heads(r.stderr)
    assert w == [
        f"{csv}:2:1: warning[W412]: contradictory demonstrations: rows 2 and 4 have the same state and start but "
        "next actions Go (row 2) and Wait (row 4); no program can decide all of them as demonstrated",
        f"{csv}:3:1: warning[W412]: contradictory demonstrations: rows 3 and 6 have the same state and start but "
        "next actions Wait (row 3) and Go (row 6); no program can decide all of them as demonstrated",
    ]
    # The caret line is the first row of each group, not the header.
    assert "   2 | Wait,Go,1,true" in r.stderr and "   1 | start" not in r.stderr


# -- quoted cells get their own column and caret ---------------------------------------------------
def test_quoted_cells_are_located(tmp_path: Path) -> None:
    asp = write(tmp_path, "h.asp", HEADER)
    csv = write(tmp_path, "d.csv", '"start","next","gap[m]","fast"\n"Wait","Go","1.5","true"\n'
                '"Wait","Go","oops","false"\n"Wait","Go","2","sometimes"\n')
    r = run("check", asp, csv)
    assert r.exit_code == 1
    assert heads(r.stderr) == [
        f"{csv}:3:13: error[E401]: column 'gap[m]': 'oops' is not a number",
        f"{csv}:4:17: error[E402]: column 'fast': 'sometimes' is not a boolean (true/false/1/0)",
    ]
    lines = r.stderr.splitlines()
    caret = lines[lines.index('   3 | "Wait","Go","oops","false"') + 1]
    assert caret == "     |             ^~~~~~"  # under "oops", quotes included
    # A comma inside quotes is part of the cell.
    from ldips.data.demos import field_spans

    assert field_spans('a,"b,c",d') == [(0, 1), (2, 7), (8, 9)]
    assert field_spans('"x ""y"", z",1') == [(0, 12), (13, 14)]


# -- a UTF-8 byte-order mark is accepted in .csv and .asp ---------------------------------------------
def test_byte_order_mark_is_accepted(tmp_path: Path) -> None:
    bom = "\ufeff".encode()
    asp = write(tmp_path, "h.asp", bom + b"actions Wait, Go\ninput gap : num m\n\nif gap > 2: Go\nelse: Wait\n")
    csv = write(tmp_path, "d.csv", bom + b"start,next,gap[m]\nWait,Go,5\nGo,Wait,1\n")
    r = run("check", asp, csv)
    assert r.exit_code == 0 and r.output == ""
    r = run("eval", asp, csv, "--format", "json")
    assert r.exit_code == 0 and json.loads(r.stdout)["accuracy"] == 1.0
    # Columns on the first line count from the first visible character.
    bad = write(tmp_path, "bad.csv", bom + b"start,next,gap[m],gap[m]\nWait,Go,5,5\n")
    r = run("check", asp, bad)
    assert heads(r.stderr)[0].startswith(f"{bad}:1:19: error[E409]")
    bad = write(tmp_path, "bad.asp", bom + b"actions Wait, 1Go\n")
    r = run("check", bad)
    assert heads(r.stderr)[0].startswith(f"{bad}:1:15: error[E10")


# -- every error, up to --max-errors, then "and N more" ---------------------------------------------------
def test_all_errors_up_to_a_limit(tmp_path: Path) -> None:
    asp = write(tmp_path, "h.asp", HEADER)
    rows = "".join(f"Wait,Go,bad{i},true\n" for i in range(30))
    csv = write(tmp_path, "d.csv", "start,next,gap[m],fast\n" + rows)
    r = run("check", asp, csv)
    assert r.exit_code == 1
    assert len(heads(r.stderr)) == 20
    assert r.stderr.splitlines()[-1] == "ldips: and 10 more errors not shown (--max-errors N shows N, 0 shows all)"
    r = run("check", asp, csv, "--max-errors", "0")
    assert len(heads(r.stderr)) == 30 and "more errors" not in r.stderr
    assert [h.split(":")[1] for h in heads(r.stderr)] == [str(i) for i in range(2, 32)]
    r = run("check", asp, csv, "--max-errors", "5", "--format", "json")
    obj = json.loads(r.stdout)
    assert len(obj["diagnostics"]) == 5 and obj["diagnostics_not_shown"] == 25
    # Bad action names too (were capped at 5 with no count).
    csv = write(tmp_path, "a.csv", "start,next,gap[m],fast\n" + "".join(f"Nope{i},Go,1,true\n" for i in range(8)))
    assert len(heads(run("check", asp, csv).stderr)) == 8


# -- one bad cell in a bool column --------------------------------------------------------------------------
def test_one_bad_bool_cell_is_one_error(tmp_path: Path) -> None:
    # Actions only: the inputs (and their kinds) come from the CSV.
    asp = write(tmp_path, "h.asp", "actions Wait, Go\n")
    csv = write(tmp_path, "d.csv", "start,next,gap[m],fast\nWait,Go,1,true\nWait,Wait,2,false\n"
                "Go,Go,3,yes\nGo,Wait,4,true\n")
    r = run("check", asp, csv)
    assert r.exit_code == 1
    assert heads(r.stderr) == [f"{csv}:4:9: error[E402]: column 'fast': 'yes' is not a boolean (true/false/1/0)"]


# -- E500 for one row or identical rows: located, with the right hint --------------------------------------------
@pytest.mark.parametrize("rows, what", [(1, "1 row"), (3, "3 rows, all with the same state")])
def test_too_few_states_for_a_feature_hole(tmp_path: Path, rows: int, what: str) -> None:
    lines = (ROOT / "demos" / "kick.csv").read_text().splitlines()
    csv = write(tmp_path, "d.csv", "\n".join([lines[0]] + [lines[1]] * rows) + "\n")
    r = run("synth", str(SKETCHES / "kick.asp"), csv)
    assert r.exit_code == 1
    [head] = heads(r.stderr)
    # kick.asp line 11 is `elif ?e > ?x: Inter`: the ?e at column 6.
    assert head.startswith(f"{SKETCHES / 'kick.asp'}:11:6: error[E500]: ?e cannot be chosen from {what}")
    assert "--depth" not in r.stderr and "more varied states" in head


# -- E110 is units only; E111 nesting; E112 a long flat chain ------------------------------------------------------
def test_long_chain_is_not_called_nested(tmp_path: Path) -> None:
    chain = write(tmp_path, "c.asp", HEADER + "\nif " + " && ".join(["gap > 1"] * 3000) + ": Go\nelse: Wait\n")
    r = run("check", chain)
    [head] = heads(r.stderr)
    assert "error[E112]: 3000 terms joined by `&&` in one chain" in head and "nested" not in head
    deep = write(tmp_path, "d.asp", HEADER + "\nif " + "!" * 3000 + "fast: Go\nelse: Wait\n")
    [head] = heads(run("check", deep).stderr)
    assert "error[E111]: expression nested 3001 levels deep" in head
    unit = write(tmp_path, "u.asp", "actions Wait, Go\ninput gap : num parsec\n")
    [head] = heads(run("check", unit).stderr)
    assert "error[E110]: unknown unit 'parsec'" in head


# -- no raw numpy warnings ------------------------------------------------------------------------------------------------
def test_no_numpy_warnings_on_huge_values(tmp_path: Path) -> None:
    import random

    rng = random.Random(1)
    rows = ["start,next,x[m],y[m]"]
    for _ in range(40):
        x, y = rng.uniform(-1, 1) * 1e200, rng.uniform(-1, 1) * 1e180
        rows.append(f"A,{'A' if x < 0 else 'B'},{x!r},{y!r}")
    csv = write(tmp_path, "big.csv", "\n".join(rows) + "\n")
    asp = write(tmp_path, "big.asp", "actions A, B\ninput x : num m\ninput y : num m\n")
    for args in (["synth", asp, csv], ["synth", asp, csv, "--depth", "2"]):
        proc = subprocess.run([sys.executable, "-W", "default", "-m", "ldips", *args], capture_output=True, text=True,
                              timeout=120)
        assert proc.returncode == 0, proc.stderr
        assert "Warning" not in proc.stderr and "ldips/" not in proc.stderr, proc.stderr


# -- thresholds no value of the feature can satisfy --------------------------------------------------------------------
def test_unsatisfiable_threshold_warns(tmp_path: Path) -> None:
    asp = write(tmp_path, "p.asp", "actions Goto, Kick\ninput p_r : vec m\ninput p_b : vec m\n\n"
                "if dist(p_r, p_b) < -4: Kick\nelse: Goto\n")
    r = run("check", asp)
    assert r.exit_code == 0
    assert heads(r.stderr) == [f"{asp}:5:4: warning[W219]: `dist(p_r, p_b) < -4` is never true: "
                               "dist(p_r, p_b) is at least 0 m"]
    # Synthesis from rows that never take the branch writes such a threshold: it says so.
    sketch = write(tmp_path, "s.asp", "actions Goto, Kick\ninput p_r : vec m\ninput p_b : vec m\n\n"
                   "if dist(p_r, p_b) < ?x: Kick\nelse: Goto\n")
    csv = write(tmp_path, "d.csv", "start,next,p_r.x[m],p_r.y[m],p_b.x[m],p_b.y[m]\n"
                + "".join(f"Goto,Goto,{i},0,{i},{int(i > 0)}\n" for i in range(10)))
    r = run("synth", sketch, csv)
    assert r.exit_code == 0
    assert any("warning[W219]" in h and "is never true" in h for h in heads(r.stderr)), r.stderr


# -- --heatmap: the same episodes as the run, and a title that says so ----------------------------------------------------
def test_heatmap_honours_episodes(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    pytest.importorskip("matplotlib")
    from ldips.envs.soccer import render as soccer_render
    titles: list[str] = []
    real = soccer_render.draw_heatmap

    def spy(rate, physics, path, title):  # noqa: ANN001, ANN202
        titles.append(title)
        return real(rate, physics, path, title=title)

    monkeypatch.setattr(soccer_render, "draw_heatmap", spy)
    out = tmp_path / "h.png"
    r = run("run", "--env", "soccer-attacker", str(SKETCHES / "attacker_ref.asp"), "--episodes", "6",
            "--heatmap", str(out))
    assert r.exit_code == 0 and out.stat().st_size > 0
    assert "over 6 episodes" in r.stdout
    assert len(titles) == 1 and titles[0].endswith("over 6 episodes")
    # The rate in the title is the run's.
    rate = r.stdout.split("success ")[1].split(" ")[0]
    assert f"success {float(rate):.1%}" in titles[0]


# -- demos and import pips speak JSON ---------------------------------------------------------------------------------------
def test_demos_and_import_pips_format_json(tmp_path: Path) -> None:
    r = run("demos", "--env", "soccer-attacker", "--policy", str(SKETCHES / "attacker_ref.asp"), "-n", "2",
            "-o", str(tmp_path / "d.csv"), "--format", "json", "--quiet")
    assert r.exit_code == 0
    obj = json.loads(r.stdout)
    assert obj["ok"] is True and obj["episodes"] == 2 and obj["rows"] == len((tmp_path / "d.csv").read_text().splitlines()) - 1
    pips = sorted((ROOT / "demos" / "pips").glob("stopgo_*.json"))
    r = run("import", "pips", *map(str, pips), "--library", str(ROOT / "demos" / "pips" / "library.json"),
            "-o", str(tmp_path / "p.csv"), "--header", str(tmp_path / "p.asp"), "--format", "json")
    assert r.exit_code == 0
    obj = json.loads(r.stdout)
    assert obj["ok"] is True and obj["episodes"] == len(pips) and obj["actions"] and obj["rows"] > 0
    # Input errors are JSON diagnostics with exit 1.
    bad = write(tmp_path, "bad.json", "[1, 2")
    r = run("import", "pips", bad, "-o", str(tmp_path / "q.csv"), "--header", str(tmp_path / "q.asp"),
            "--format", "json")
    assert r.exit_code == 1
    obj = json.loads(r.stdout)
    assert obj["ok"] is False and obj["diagnostics"][0]["code"] == "E602"


def test_synthesis_errors_are_located(tmp_path: Path) -> None:
    """Every E500 has a place: the hole its message names (it had none)."""
    sketch = write(tmp_path, "mix.asp", "actions Wait, Go\ninput gap : num m\n\nif ?b && gap > ?x: Go\nelse: Wait\n")
    csv = write(tmp_path, "mix.csv", "start,next,gap[m]\nWait,Go,5\nWait,Wait,1\nGo,Go,3\n")
    r = run("synth", sketch, csv)
    assert r.exit_code == 1
    assert heads(r.stderr) == [f"{sketch}:4:4: error[E500]: branch 1 mixes ?b with ?x/?e holes; write the comparison "
                               "inside the ?b or fill one kind at a time"]
    obj = json.loads(run("synth", sketch, csv, "--format", "json").stdout)
    assert (obj["diagnostics"][0]["line"], obj["diagnostics"][0]["column"]) == (4, 4) and obj["ok"] is False


def test_a_hole_no_feature_fits_is_the_place_of_its_e500(tmp_path: Path) -> None:
    """E500 is at the hole synthesis could not fill (the error carries its place),
    not at the first hole of the file with the same text."""
    sketch = write(tmp_path, "dims.asp", "actions Wait, Go\ninput gap : num m\n\nif ?e > ?x: Go\n"
                                         "elif ?e > gap * gap: Wait\nelse: Wait\n")
    csv = write(tmp_path, "dims.csv", "start,next,gap[m]\nWait,Go,5\nWait,Wait,1\nGo,Go,3\nGo,Wait,2\n")
    r = run("synth", sketch, csv, "--depth", "1")
    assert r.exit_code == 1
    assert heads(r.stderr)[0].startswith(f"{sketch}:5:6: error[E500]: no feature of dimension"), r.stderr


def test_a_huge_file_of_bad_cells_is_counted_not_kept(tmp_path: Path) -> None:
    """Beyond the kept diagnostics, the rest are counted exactly (and cheaply)."""
    from ldips.lang.diagnostics import MAX_KEPT

    asp = write(tmp_path, "h.asp", HEADER)
    n = MAX_KEPT + 500
    csv = write(tmp_path, "d.csv", "start,next,gap[m],fast\n" + "".join(f"Wait,Go,bad{i},true\n" for i in range(n)))
    r = run("check", asp, csv, "--format", "json")
    obj = json.loads(r.stdout)
    assert r.exit_code == 1 and len(obj["diagnostics"]) == 20 and obj["diagnostics_not_shown"] == n - 20
