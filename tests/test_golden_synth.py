"""Golden programs: what `ldips synth` prints for the bundled sketches and
demonstrations, byte for byte (synthesis is deterministic), so any change in
the search, the thresholds' placement or the printer shows up as a diff.
``LDIPS_UPDATE_EXPECTED=1`` rewrites ``tests/golden/synth/*.asp``.
"""

from __future__ import annotations

import pytest
from click.testing import CliRunner

from conftest import ROOT, TESTS, UPDATE
from ldips.cli import main

CASES = {
    "kick": ("sketches/kick.asp", "demos/kick.csv"),
    "kick_header": ("sketches/kick_header.asp", "demos/kick.csv"),
    "attacker": ("sketches/attacker.asp", "demos/attacker.csv"),
    "deflector": ("sketches/deflector.asp", "demos/deflector.csv"),
    "passer_sketch": ("sketches/passer_sketch.asp", "demos/passer.csv"),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_synthesized_program(name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    sketch, demos = CASES[name]
    monkeypatch.chdir(ROOT)
    result = CliRunner().invoke(main, ["synth", sketch, demos])
    assert result.exit_code in (0, 3), result.output
    expected = TESTS / "golden" / "synth" / f"{name}.asp"
    if UPDATE or not expected.exists():
        expected.write_text(result.stdout, encoding="utf-8")
    assert result.stdout == expected.read_text(encoding="utf-8")
