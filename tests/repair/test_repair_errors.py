"""Bad input to ``ldips repair``: located messages and the documented exit codes
(1 the input has errors, 2 a request that does not fit it), never a traceback."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from conftest import run_cli as run

PROGRAM = "actions Stop, Go\ninput gap : num m\ninput v : num m/s\n\nif gap < 2: Stop\nelse: Go\n"
CSV = "episode,start,next,gap[m],v[m/s]\n0,Go,Go,3,1\n0,Go,Stop,1,1\n0,Stop,Stop,0.5,0\n1,Go,Go,2.5,0.2\n"


@pytest.fixture
def where(tmp_path: Path) -> Path:
    (tmp_path / "p.asp").write_text(PROGRAM)
    (tmp_path / "d.csv").write_text(CSV)
    return tmp_path


def test_a_program_with_holes(where: Path) -> None:
    (where / "s.asp").write_text(PROGRAM.replace("gap < 2", "gap < ?x"))
    r = run("repair", str(where / "s.asp"), str(where / "d.csv"))
    assert r.exit_code == 1 and f"{where / 's.asp'}:5:10: error[E304]" in r.stderr
    obj = json.loads(run("repair", str(where / "s.asp"), str(where / "d.csv"), "--format", "json").stdout)
    assert obj["ok"] is False and [(d["code"], d["line"], d["column"]) for d in obj["diagnostics"]] == [("E304", 5, 10)]
    (where / "h.asp").write_text("actions Stop, Go\ninput gap : num m\n")
    r = run("repair", str(where / "h.asp"), str(where / "d.csv"))
    assert r.exit_code == 1 and "E304" in r.stderr


def test_unknown_action_in_the_corrections(where: Path) -> None:
    (where / "bad.csv").write_text(CSV + "1,Go,Turn,1,1\n")
    r = run("repair", str(where / "p.asp"), str(where / "bad.csv"))
    assert r.exit_code == 1
    assert f"{where / 'bad.csv'}:6:6: error[E403]: column 'next': 'Turn' is not a declared action" in r.stderr
    assert r.stdout == ""  # no program written


def test_contradictory_corrections_are_named_and_bound_the_accuracy(where: Path) -> None:
    (where / "c.csv").write_text(CSV + "1,Go,Go,1,1\n")  # row 6 contradicts row 3
    r = run("repair", str(where / "p.asp"), str(where / "c.csv"))
    assert r.exit_code == 0
    assert f"{where / 'c.csv'}:3:1: warning[W412]: contradictory demonstrations: rows 3 and 6" in r.stderr
    assert "note: 1 correction row(s) contradict others with the same state and start (W412): no program decides " \
           "more than 4 of 5" in r.stderr
    obj = json.loads(run("repair", str(where / "p.asp"), str(where / "c.csv"), "--format", "json").stdout)
    assert obj["best_possible_rows"] == 4 and obj["after"]["correct"] == 4


def test_requests_that_do_not_fit(where: Path) -> None:
    p, d = str(where / "p.asp"), str(where / "d.csv")
    for args, needle in ((["--only", "v"], "--only 'v' names no threshold"),
                         (["--only", "9:9"], "--only '9:9' is the place of no threshold"),
                         (["--max-change", "0"], "--max-change"),
                         (["--max-change", "-1"], "--max-change"),
                         (["--min-gain", "0", "--extend"], "--min-gain"),
                         (["--depth", "9", "--extend"], "--depth")):
        r = run("repair", p, d, *args)
        assert r.exit_code == 2 and needle in r.stderr, (args, r.stderr)
        r = run("repair", p, d, *args, "--format", "json")
        obj = json.loads(r.stdout)
        assert r.exit_code == 2 and obj["ok"] is False and obj["exit_code"] == 2 and needle in obj["error"]
    (where / "none.asp").write_text(PROGRAM.replace("gap < 2", "gap < gap * 2"))
    r = run("repair", str(where / "none.asp"), d, "--only", "gap")
    assert r.exit_code == 2 and "its thresholds are: none" in r.stderr


def test_unreadable_inputs(where: Path) -> None:
    r = run("repair", str(where / "p.asp"), str(where / "missing.csv"))
    assert r.exit_code == 2 and r.stderr.strip() == f"ldips: error: {where / 'missing.csv'}: no such file"
    r = run("repair", str(where / "p.asp"), str(where))
    assert r.exit_code == 2


def test_a_program_with_no_thresholds_is_kept(where: Path) -> None:
    (where / "n.asp").write_text(PROGRAM.replace("gap < 2", "gap < gap * 2"))
    r = run("repair", str(where / "n.asp"), str(where / "d.csv"), "--extend")
    assert r.exit_code == 0 and r.stdout == PROGRAM.replace("gap < 2", "gap < gap * 2")
    assert "note: the program has no thresholds to move" in r.stderr


def test_the_input_is_replaced_only_when_asked(where: Path) -> None:
    (where / "d.csv").write_text(CSV + "1,Go,Stop,2.2,0.2\n")  # the threshold must pass 2.2 m
    p, d = str(where / "p.asp"), str(where / "d.csv")
    r = run("repair", p, d, "-o", p)
    assert r.exit_code == 2 and "--force" in r.stderr and (where / "p.asp").read_text() == PROGRAM
    r = run("repair", p, d, "-o", p, "--force")
    assert r.exit_code == 0, r.output
    edited = (where / "p.asp").read_text()
    assert edited == PROGRAM.replace("gap < 2:", "gap < 2.4:")
    assert not [f for f in where.iterdir() if f.name not in ("p.asp", "d.csv")]  # no temporary left behind


def test_below_min_accuracy_is_exit_3_and_marked(where: Path) -> None:
    (where / "c.csv").write_text(CSV + "1,Go,Go,1,1\n")  # contradictory: at most 4 of 5
    out = where / "q.asp"
    r = run("repair", str(where / "p.asp"), str(where / "c.csv"), "--min-accuracy", "0.9", "-o", str(out))
    assert r.exit_code == 3
    first, rest = out.read_text().split("\n", 1)
    assert first.startswith("# ldips repair: best repair found; it does NOT meet --min-accuracy 0.9")
    assert rest.splitlines()[:4] == PROGRAM.splitlines()[:4]
