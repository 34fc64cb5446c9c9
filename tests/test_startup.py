"""`ldips check` starts fast: its import path leaves out the heavy modules."""

from __future__ import annotations

import json
import subprocess
import sys

from conftest import ROOT, SKETCHES

HEAVY = ("z3", "highway_env", "gymnasium", "torch", "matplotlib", "pygame", "scipy")

PROBE = """
import json, sys
from ldips import cli
for args in ({runs}):
    try:
        cli.main(args, standalone_mode=False)
    except SystemExit:
        pass
print(json.dumps(sorted(m for m in {heavy} if m in sys.modules)))
"""


def _imported(*runs: list[str]) -> list[str]:
    code = PROBE.format(runs=", ".join(repr(r) for r in runs) + ",", heavy=repr(HEAVY))
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_check_path_imports_nothing_heavy() -> None:
    kick = str(SKETCHES / "kick.asp")
    assert _imported(["check", kick], ["check", "--format", "json", kick],
                     ["check", str(SKETCHES / "kick_program.asp"), str(ROOT / "demos" / "kick.csv")]) == []


def test_eval_path_imports_nothing_heavy() -> None:
    assert _imported(["eval", str(SKETCHES / "kick_program.asp"), str(ROOT / "demos" / "kick_test.csv")]) == []
