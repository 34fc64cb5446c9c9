"""Shared fixtures and helpers for the ldips test suite."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parent
ROOT = TESTS.parent
SKETCHES = ROOT / "sketches"
CONFORMANCE = ROOT.parent / "shared" / "conformance" / "cases"

#: Set LDIPS_UPDATE_EXPECTED=1 to rewrite inline expectations and golden files
#: from the current output (then review the diff before committing).
UPDATE = os.environ.get("LDIPS_UPDATE_EXPECTED") == "1"

#: The header most fixtures are written against: one input of each kind and
#: the dimensions the checker's rules need.
HEADER = """\
actions Wait, Go, Brake
input gap : num m
input v : num m/s
input a_max : num m/s^2
input t_gap : num s
input mass : num kg
input k : num 1
input pos : vec m
input vel : vec m/s
input ok : bool
"""


@pytest.fixture
def header_text() -> str:
    return HEADER


def valid_files() -> list[Path]:
    """Valid `.asp` files bundled with the project and the public conformance cases."""
    files = sorted(SKETCHES.glob("*.asp"))
    if CONFORMANCE.is_dir():
        files += sorted(p for p in CONFORMANCE.glob("*.asp") if "expect: ok" in p.read_text() or p.name == "rule.asp")
    files += sorted((TESTS / "check_cases").glob("ok_*.asp"))
    return files
