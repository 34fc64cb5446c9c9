"""`ldips check` starts fast: its import path leaves out the heavy modules.

Each probe runs the commands in a fresh interpreter and reports, besides the
heavy modules imported, every command's exit status and output: a command
that failed early (and so imported little) must fail the test, not pass it.
"""

from __future__ import annotations

import json
import subprocess
import sys

from conftest import ROOT, SKETCHES

HEAVY = ("z3", "highway_env", "gymnasium", "torch", "matplotlib", "pygame", "scipy")

PROBE = """
import contextlib, io, json, sys
from ldips import cli
runs = []
for args in ({runs}):
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        try:
            cli.main(args, standalone_mode=False)
            code = 0
        except SystemExit as e:
            code = e.code if isinstance(e.code, int) else 1
    runs.append({{"args": args, "code": code, "stdout": out.getvalue()}})
print(json.dumps({{"runs": runs, "heavy": sorted(m for m in {heavy} if m in sys.modules)}}))
"""


def _probe(*runs: list[str]) -> tuple[list[dict], list[str]]:
    code = PROBE.format(runs=", ".join(repr(r) for r in runs) + ",", heavy=repr(HEAVY))
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    obj = json.loads(proc.stdout.strip().splitlines()[-1])
    return obj["runs"], obj["heavy"]


def test_check_path_imports_nothing_heavy() -> None:
    kick = str(SKETCHES / "kick.asp")
    runs, heavy = _probe(["check", kick], ["check", "--format", "json", kick],
                         ["check", "-v", str(SKETCHES / "kick_program.asp"), str(ROOT / "demos" / "kick.csv")])
    assert [r["code"] for r in runs] == [0, 0, 0], runs
    assert runs[0]["stdout"] == ""
    assert json.loads(runs[1]["stdout"]) == {"diagnostics": [], "ok": True}
    assert runs[2]["stdout"].startswith(f"{SKETCHES / 'kick_program.asp'}: OK (program") and "kick.csv: OK" in runs[2]["stdout"]
    assert heavy == []


def test_eval_path_imports_nothing_heavy() -> None:
    runs, heavy = _probe(["eval", str(SKETCHES / "kick_program.asp"), str(ROOT / "demos" / "kick_test.csv")])
    assert [r["code"] for r in runs] == [0], runs
    assert runs[0]["stdout"].startswith("accuracy 1.0000 (2000/2000 rows)"), runs
    assert heavy == []
