"""ldips repair: the smallest threshold changes that agree with new demonstrations."""

from __future__ import annotations

import json
import re

from click.testing import CliRunner

from conftest import checked
from ldips import api
from ldips.lang.checker import check
from ldips.cli import main
from ldips.data.demos import to_csv
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.parser import parse_text
from ldips.repair.fit import repair
from ldips.data.synthetic import demonstrate

HEADER = "# tuned in simulation\nactions Stop, Go\ninput gap : num m\ninput v : num m/s\ninput t_h : num s\n"



def test_repair_moves_only_the_threshold_that_must_move():
    old = checked(HEADER + "\nif gap < 2 || v > 1.5: Stop\nelse: Go\n")
    real = checked(HEADER + "\nif gap < 2.6 || v > 1.5: Stop\nelse: Go\n")
    demos = demonstrate(real, 400, seed=3)
    fixed = repair(old, demos)
    assert fixed.after.accuracy == 1.0 and fixed.before.accuracy < 0.95
    assert len(fixed.changes) == 1
    (change,) = fixed.changes
    assert change.old == 2 and 2.5 < change.new < 2.7
    # the other threshold is untouched, and the header (with its comment) is kept
    assert re.search(r"^if gap < [0-9.]+ \|\| v > 1\.5: Stop$", fixed.text, re.M), fixed.text
    assert fixed.text.startswith("# tuned in simulation")
    # fresh rows from the "real" rule agree with the repaired program
    test = demonstrate(real, 3000, seed=4)
    assert api.evaluate(checked(fixed.text), test)[1].accuracy >= 0.98


def test_repair_of_a_program_that_already_agrees_changes_nothing():
    prog = checked(HEADER + "\nif gap < 2: Stop\nelse: Go\n")
    demos = demonstrate(prog, 200, seed=5)
    fixed = repair(prog, demos)
    assert fixed.changes == () and fixed.after.accuracy == 1.0


def test_repair_several_thresholds_at_once():
    old = checked(HEADER + "\nif gap - v * t_h < 1 && v > 0.5: Stop\nelse: Go\n")
    real = checked(HEADER + "\nif gap - v * t_h < 1.4 && v > 0.8: Stop\nelse: Go\n")
    demos = demonstrate(real, 500, seed=6)
    fixed = repair(old, demos)
    assert fixed.after.accuracy >= 0.99
    assert {round(c.old, 3) for c in fixed.changes} == {1.0, 0.5}


def test_cli_repair_writes_a_checked_program(tmp_path):
    old = HEADER + "\nif gap < 2: Stop\nelse: Go\n"
    (tmp_path / "p.asp").write_text(old)
    real = checked(HEADER + "\nif gap < 3: Stop\nelse: Go\n")
    d = demonstrate(real, 200, seed=7)
    (tmp_path / "d.csv").write_text(to_csv(real.header, d.start, d.next, d.inputs))
    runner = CliRunner()
    res = runner.invoke(main, ["repair", str(tmp_path / "p.asp"), str(tmp_path / "d.csv"), "-o", str(tmp_path / "q.asp"),
                               "--format", "json"])
    assert res.exit_code == 0, res.output
    obj = json.loads(res.stdout)
    assert obj["after"]["accuracy"] == 1.0 and len(obj["changes"]) == 1
    assert runner.invoke(main, ["check", str(tmp_path / "q.asp")]).exit_code == 0
    # the change record: where the number stands, its text before and after, and its interval
    ch = obj["changes"][0]
    line = old.splitlines()[ch["line"] - 1]
    assert line[ch["column"] - 1: ch["end_column"] - 1] == ch["old_text"] == "2" and ch["end_line"] == ch["line"]
    new_line = (tmp_path / "q.asp").read_text().splitlines()[ch["line"] - 1]
    assert new_line.startswith(line[: ch["column"] - 1] + ch["new_text"]) and float(ch["new_text"]) == ch["new"]
    lo, hi = ch["interval"]
    assert ch["old"] == 2.0 and lo < ch["new"] < hi and 2.9 < ch["new"] <= 3.1
    assert (ch["feature"], ch["op"], ch["side"], ch["unit"], ch["branch"]) == ("gap", "<", "right", "m", 1)
    assert ch["comparison"] == "gap < 2"
    assert (tmp_path / "p.asp").read_text() == old  # the input is never overwritten
    res = runner.invoke(main, ["repair", str(tmp_path / "p.asp"), str(tmp_path / "d.csv"), "-o", str(tmp_path / "p.asp")])
    assert res.exit_code == 2


def test_cli_repair_rejects_a_sketch(tmp_path):
    (tmp_path / "s.asp").write_text(HEADER + "\nif gap < ?x: Stop\nelse: Go\n")
    (tmp_path / "d.csv").write_text("start,next,gap[m],v[m/s],t_h[s]\nGo,Go,3,1,1\n")
    res = CliRunner().invoke(main, ["repair", str(tmp_path / "s.asp"), str(tmp_path / "d.csv")])
    assert res.exit_code == 1 and "E304" in res.output
