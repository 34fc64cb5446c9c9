"""`ldips check` end to end: exit codes, text and JSON diagnostics, -v."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import CHECK_CASES, CONFORMANCE, ROOT, SHARED_CONFORMANCE, SKETCHES, run_cli as run

CASES = CHECK_CASES
JSON_KEYS = {"file", "line", "column", "end_line", "end_column", "code", "severity", "message"}


@pytest.mark.parametrize("path", sorted(SKETCHES.glob("*.asp")), ids=lambda p: p.name)
def test_valid_file_is_silent(path: Path) -> None:
    result = run("check", str(path))
    assert result.exit_code == 0
    assert result.output == ""


def test_verbose_says_ok() -> None:
    result = run("check", "-v", str(SKETCHES / "kick.asp"))
    assert result.exit_code == 0
    assert result.stdout == f"{SKETCHES / 'kick.asp'}: OK (sketch, 3 actions, 4 inputs)\n"
    result = run("check", "-v", str(SKETCHES / "kick_program.asp"), str(ROOT / "demos" / "kick.csv"))
    assert result.exit_code == 0
    assert "OK (program" in result.stdout and "kick.csv: OK" in result.stdout


def test_three_mistakes_three_located_errors() -> None:
    path = CASES / "three_mistakes.asp"
    result = run("check", str(path))
    assert result.exit_code == 1
    heads = [ln for ln in result.stderr.splitlines() if ": error[" in ln]
    assert [h.split(": error[")[0] for h in heads] == [f"{path}:10:4", f"{path}:11:6", f"{path}:12:13"]
    assert len({h.split("error[")[1][:4] for h in heads}) == 3
    # Each error is followed by its source line and a caret line.
    lines = result.stderr.splitlines()
    for i, ln in enumerate(lines):
        if ": error[" in ln:
            line_no = ln.split(":")[1]
            assert lines[i + 1].lstrip().startswith(f"{line_no} | ")
            assert lines[i + 2].strip().startswith("| ") and "^" in lines[i + 2]


def test_json_diagnostics() -> None:
    path = CASES / "three_mistakes.asp"
    result = run("check", "--format", "json", str(path))
    assert result.exit_code == 1
    obj = json.loads(result.stdout)
    assert obj["ok"] is False
    assert len(obj["diagnostics"]) == 3
    for d in obj["diagnostics"]:
        assert JSON_KEYS <= set(d)
        assert d["file"] == str(path) and d["severity"] == "error"
        assert d["end_line"] >= d["line"] and d["end_column"] > d["column"]
    first = obj["diagnostics"][0]
    assert (first["line"], first["column"], first["end_column"], first["code"]) == (10, 4, 9, "E200")
    assert result.stderr == ""


def test_json_ok_and_warnings() -> None:
    result = run("check", "--format", "json", str(SKETCHES / "kick.asp"))
    assert result.exit_code == 0
    assert json.loads(result.stdout) == {"diagnostics": [], "ok": True}
    result = run("check", "--format", "json", str(CASES / "unreachable.asp"))
    assert result.exit_code == 0  # warnings alone do not fail
    obj = json.loads(result.stdout)
    assert obj["ok"] is True and {d["severity"] for d in obj["diagnostics"]} == {"warning"}


def test_warnings_print_but_exit_0() -> None:
    result = run("check", str(CASES / "unreachable.asp"))
    assert result.exit_code == 0
    assert "warning[W218]" in result.stderr


def test_exit_codes_for_usage_errors(tmp_path: Path) -> None:
    result = run("check", str(tmp_path / "missing.asp"))
    assert result.exit_code == 2
    assert "no such file" in result.stderr
    assert run("check", str(tmp_path)).exit_code == 2  # a directory
    assert run("check").exit_code == 2  # no argument
    assert run("check", "--format", "xml", str(SKETCHES / "kick.asp")).exit_code == 2
    assert run("frobnicate").exit_code == 2


def test_check_with_demonstrations(tmp_path: Path) -> None:
    csv = tmp_path / "d.csv"
    csv.write_text("start,next,p_r.x[m],p_r.y[m],v_r.x[m/s],v_r.y[m/s],p_b.x[m],p_b.y[m],v_b.x[m/s],v_b.y[m/s]\n"
                   "Goto,Goto,0,0,0,0,1,1,0,0\nGoto,Kick,0,0,0,0,1,1,0,oops\n", encoding="utf-8")
    result = run("check", str(SKETCHES / "kick.asp"), str(csv))
    assert result.exit_code == 1
    assert f"{csv}:3:" in result.stderr and "error[E401]" in result.stderr
    assert run("check", str(SKETCHES / "kick.asp"), str(tmp_path / "none.csv")).exit_code == 2


def test_conformance_cases_report_the_expected_line() -> None:
    cases = sorted(CONFORMANCE.glob("*.asp"))
    expected = [(p, want) for p in cases for want in [next((ln[len("# expect: "):].strip() for ln in p.read_text().splitlines()
                                                             if ln.startswith("# expect: ")), None)] if want is not None]
    assert len(expected) >= 13, [p.name for p in cases]
    for path, want in expected:
        result = run("check", str(path))
        if want == "ok":
            assert result.exit_code == 0, (path.name, result.stderr)
        else:
            assert result.exit_code == 1
            assert f"{path}:{want}:" in result.stderr, (path.name, result.stderr)


def test_conformance_copy_is_current() -> None:
    """tests/shared_conformance holds the `.asp` cases of ../shared/conformance, so
    the suite is the same on a clone without ../shared; where it exists they must match."""
    if not SHARED_CONFORMANCE.is_dir():
        pytest.skip(f"{SHARED_CONFORMANCE} not present (a clone without ../shared): the copy in "
                    f"{CONFORMANCE} is used as it is")
    original = {p.name: p.read_bytes() for p in SHARED_CONFORMANCE.glob("*.asp")}
    copy = {p.name: p.read_bytes() for p in CONFORMANCE.glob("*.asp")}
    stale = sorted(name for name in original.keys() | copy.keys() if original.get(name) != copy.get(name))
    assert not stale, f"{stale} differ: cp {SHARED_CONFORMANCE}/*.asp {CONFORMANCE}/ (and remove cases gone from there)"


def test_console_script_entry_point() -> None:
    """`python -m ldips.cli` runs the same group (the console script calls ldips.cli:main)."""
    proc = subprocess.run([sys.executable, "-m", "ldips.cli", "check", str(CASES / "three_mistakes.asp")],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 1
    assert proc.stderr.count(": error[") == 3
