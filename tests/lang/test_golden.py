"""Golden files: the exact text `ldips check` prints for a few broken inputs.

``tests/golden/NAME.asp`` (and ``NAME.csv`` when present) are checked from
inside ``tests/golden/``; stderr must equal ``NAME.txt`` byte for byte, so
any change to messages, locations or caret lines shows up as a diff.
``LDIPS_UPDATE_EXPECTED=1`` rewrites the ``.txt`` files; without it a
missing ``.txt`` is a failure (a golden compared with itself proves nothing).
"""

from __future__ import annotations

from pathlib import Path

import pytest
from click.testing import CliRunner

from conftest import TESTS, UPDATE
from ldips.cli import main

GOLDEN = TESTS / "golden"


@pytest.mark.parametrize("asp", sorted(GOLDEN.glob("*.asp")), ids=lambda p: p.stem)
def test_golden(asp: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(GOLDEN)
    args = ["check", asp.name]
    if asp.with_suffix(".csv").exists():
        args.append(asp.with_suffix(".csv").name)
    result = CliRunner().invoke(main, args)
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    assert result.exit_code == 1
    assert result.stdout == ""
    expected = asp.with_suffix(".txt")
    if UPDATE:
        expected.write_text(result.stderr, encoding="utf-8")
    assert expected.exists(), f"{expected} is missing: create it with LDIPS_UPDATE_EXPECTED=1 and review it"
    assert result.stderr == expected.read_text(encoding="utf-8")


def test_every_input_has_its_golden_and_no_golden_is_orphaned() -> None:
    """Each `.asp` has its `.txt`; no `.txt` or `.csv` outlives its `.asp` (a stale golden)."""
    stems = {p.stem for p in GOLDEN.glob("*.asp")}
    assert len(stems) >= 4
    assert sorted(s for s in stems if not (GOLDEN / f"{s}.txt").exists()) == []
    orphans = sorted(p.name for p in GOLDEN.iterdir() if p.is_file() and p.suffix in (".txt", ".csv") and p.stem not in stems)
    assert orphans == []
