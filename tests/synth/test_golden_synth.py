"""Golden programs: what `ldips synth` prints for the bundled sketches and
demonstrations, byte for byte (synthesis is deterministic), so any change in
the search, the thresholds' placement or the printer shows up as a diff.
``LDIPS_UPDATE_EXPECTED=1`` rewrites ``tests/golden/synth/*.asp``; without
it a missing golden is a failure.

Cases whose synthesis reaches Z3 run in a fresh process (``ldips synth`` as a
user runs it): Z3's answer where the optimum is not unique depends on what ran
before it in the same process (a known bug, see
``test_synth.py::test_synthesis_with_z3_is_the_same_twice_in_one_process``).
"""

from __future__ import annotations

import subprocess
import sys

import pytest
from click.testing import CliRunner

from conftest import ROOT, TESTS, UPDATE
from ldips.cli import main

CASES = {
    # name: (sketch, demonstrations, exit status, reaches Z3)
    "kick": ("sketches/kick.asp", "demos/kick.csv", 0, False),
    "kick_header": ("sketches/kick_header.asp", "demos/kick.csv", 0, False),
    # the human-like demonstrator's demonstrations: no program decides every row (exit 0: no accuracy asked)
    "attacker": ("sketches/attacker.asp", "demos/attacker.csv", 0, False),
    "deflector": ("sketches/deflector.asp", "demos/deflector.csv", 0, False),
    "passer_sketch": ("sketches/passer_sketch.asp", "demos/passer.csv", 0, True),
    # the reference's exact recordings of the same problems
    "attacker_exact": ("sketches/attacker.asp", "demos/attacker_exact.csv", 0, False),
    "deflector_exact": ("sketches/deflector.asp", "demos/deflector_exact.csv", 0, False),
    "passer_sketch_exact": ("sketches/passer_sketch.asp", "demos/passer_exact.csv", 0, True),
}
GOLDEN = TESTS / "golden" / "synth"


@pytest.mark.parametrize("name", sorted(CASES))
def test_synthesized_program(name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    sketch, demos, status, fresh_process = CASES[name]
    monkeypatch.chdir(ROOT)
    if fresh_process:
        proc = subprocess.run([sys.executable, "-m", "ldips.cli", "synth", sketch, demos], capture_output=True,
                              text=True, timeout=300, cwd=ROOT)
        code, stdout, output = proc.returncode, proc.stdout, proc.stderr
    else:
        result = CliRunner().invoke(main, ["synth", sketch, demos])
        code, stdout, output = result.exit_code, result.stdout, result.output
    assert code == status, output
    expected = GOLDEN / f"{name}.asp"
    if UPDATE:
        expected.write_text(stdout, encoding="utf-8")
    assert expected.exists(), f"{expected} is missing: create it with LDIPS_UPDATE_EXPECTED=1 and review it"
    assert stdout == expected.read_text(encoding="utf-8")


def test_every_golden_program_has_a_case() -> None:
    assert sorted(p.stem for p in GOLDEN.glob("*")) == sorted(CASES)
