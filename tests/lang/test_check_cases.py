"""Data-driven checker tests: `.asp` files with their expected diagnostics inline.

Each file in ``tests/lang/check_cases/`` is checked with :func:`ldips.api.check_source`
and its diagnostics are compared with the expectations written in the file.

Convention: a comment starting ``#!`` on a line lists the diagnostics expected
*on that line*, as ``CODE@COLUMN`` separated by spaces::

    elif gap + v > 2: Brake   #! E202@6

``CODE@LINE:COLUMN`` names another line explicitly (for a diagnostic on a line
that cannot carry a comment). A file with no ``#!`` comment must check clean.
Files named ``ok_*.asp`` must have no expectations (they are also used as
valid inputs by the robustness tests).

``LDIPS_UPDATE_EXPECTED=1 pytest tests/lang/test_check_cases.py`` rewrites the
expectations from the current checker output (review the diff!).
"""

from __future__ import annotations

import re
from collections import Counter
from pathlib import Path

import pytest

from conftest import CHECK_CASES, UPDATE
from ldips.api import check_source
from ldips.lang.diagnostics import MESSAGES, Diagnostics
from ldips.lang.dims import Dim
from ldips.lang.source import SourceFile

CASES = CHECK_CASES
_EXPECT = re.compile(r"\s*#!(?P<body>.*)$")
_ITEM = re.compile(r"^(?P<code>[EW]\d{3})@(?:(?P<line>\d+):)?(?P<col>\d+)$")

Expectation = tuple[int, str, int]  # (line, code, column)


def case_files() -> list[Path]:
    return sorted(CASES.glob("*.asp"))


def expectations(text: str) -> list[Expectation]:
    out: list[Expectation] = []
    # split("\n"), not splitlines(): the language counts lines by \n only (\f, \v are not breaks).
    for number, line in enumerate(text.split("\n"), start=1):
        m = _EXPECT.search(line)
        if not m:
            continue
        for item in m.group("body").split():
            im = _ITEM.match(item)
            assert im, f"line {number}: cannot read expectation {item!r} (write CODE@COL or CODE@LINE:COL)"
            out.append((int(im.group("line") or number), im.group("code"), int(im.group("col"))))
    return sorted(out)


def actual(path: Path, text: str) -> tuple[list[Expectation], object, Diagnostics]:
    diags = Diagnostics()
    checked = check_source(SourceFile(path.name, text), diags)
    return sorted((d.span.line, d.code, d.span.column) for d in diags.items), checked, diags


def rewrite(text: str, found: list[Expectation]) -> str:
    """The file with its ``#!`` comments replaced by ``found``."""
    lines = text.split("\n")
    if lines and lines[-1] == "":
        lines.pop()
    stripped = [_EXPECT.sub("", ln) if not ln.lstrip().startswith("#!") else None for ln in lines]
    per_line: dict[int, list[str]] = {}
    for line, code, col in found:
        if 1 <= line <= len(lines):
            per_line.setdefault(line, []).append(f"{code}@{col}")
    out = []
    for i, ln in enumerate(stripped, start=1):
        if ln is None:  # a whole-line expectation comment: dropped, re-added below
            continue
        items = per_line.get(i)
        if items and ln.lstrip().startswith("#"):
            items = None  # a comment line that holds a diagnostic: use an explicit line below
        out.append(ln + ("   #! " + " ".join(items) if items else ""))
    explicit = [f"{code}@{line}:{col}" for line, code, col in found
                if not (1 <= line <= len(lines)) or lines[line - 1].lstrip().startswith("#")]
    if explicit:
        out.append("#! " + " ".join(explicit))
    return "\n".join(out) + "\n"


@pytest.mark.parametrize("path", case_files(), ids=lambda p: p.name)
def test_check_case(path: Path) -> None:
    text = path.read_text(encoding="utf-8")
    found, checked, diags = actual(path, text)
    if UPDATE:
        # Columns of end-of-file errors depend on the comment itself: iterate to a fixed point.
        for _ in range(4):
            new = rewrite(text, found)
            if new == text:
                break
            text = new
            found, checked, diags = actual(path, text)
        path.write_text(text, encoding="utf-8")
    expected = expectations(text)
    assert found == expected, "\n".join(f"{d.file}:{d.span}: {d.code}: {d.message}" for d in diags)
    has_errors = any(code.startswith("E") for _, code, _ in expected)
    assert (checked is None) == has_errors
    if path.name.startswith("ok_"):
        assert not expected


def test_every_checker_code_is_covered() -> None:
    """Each syntax, type and hole code the front end can emit appears in some case file."""
    covered = set()
    for path in case_files():
        covered |= {code for _, code, _ in expectations(path.read_text(encoding="utf-8"))}
    # E304 belongs to eval/run (programs with holes; tested in test_cli.py);
    wanted = {c for c in MESSAGES if c[1] in "123"} - {"E304"}
    assert wanted - covered == set()


def test_three_mistakes_three_located_errors() -> None:
    text = (CASES / "three_mistakes.asp").read_text(encoding="utf-8")
    found, checked, _ = actual(CASES / "three_mistakes.asp", text)
    assert checked is None
    assert len(found) == 3
    assert len({line for line, _, _ in found}) == 3
    assert len({code for _, code, _ in found}) == 3


def _hole_dims(name: str) -> dict:
    text = (CASES / name).read_text(encoding="utf-8")
    diags = Diagnostics()
    checked = check_source(SourceFile(name, text), diags)
    assert checked is not None, [d.message for d in diags.items]
    return dict(checked.hole_dims)


def test_paper_sketch_leaves_feature_dimension_free() -> None:
    dims = _hole_dims("ok_free_dimension.asp")
    assert dims[("e", "#0")] is None
    assert dims[("x", "#1")] is None


def test_hole_fixed_by_arithmetic() -> None:
    dims = _hole_dims("ok_hole_fixed_by_arithmetic.asp")
    assert dims[("e", "#0")] == Dim(length=1)
    assert dims[("x", "speed")] == Dim(1, -1, 0)
    assert dims[("e", "#1")] == Dim(0, -1, 0)  # ?e * gap compared with a velocity: 1/s


def test_named_holes_share_one_identity() -> None:
    dims = _hole_dims("ok_named_holes.asp")
    assert dims == {("x", "near"): Dim(length=1), ("e", "f"): Dim(length=1), ("x", "#0"): Dim(length=1)}


def test_threshold_fixed_by_a_later_comparison() -> None:
    """`?x_n > 3` alone has no dimension, but a later `gap < ?x_n` gives it one."""
    dims = _hole_dims("ok_fixed_later.asp")
    assert dims == {("x", "n"): Dim(length=1)}


def test_named_hole_fixed_later_in_the_file_constrains_earlier_uses() -> None:
    from ldips.api import check_source
    from ldips.lang.diagnostics import Diagnostics
    from ldips.lang.dims import LENGTH
    from ldips.lang.source import SourceFile

    head = "actions A, B\ninput gap : num m\ninput v : num m/s\n\n"
    diags = Diagnostics()
    checked = check_source(SourceFile("f.asp", head + "if ?e_f < ?x_n || gap < ?x_n: A\nelse: B\n"), diags)
    assert checked is not None and checked.hole_dims[("e", "f")] == LENGTH
    diags = Diagnostics()
    bad = head + "if ?e_f < ?x_n || gap < ?x_n: A\nelif ?e_f > v: B\nelse: B\n"
    assert check_source(SourceFile("f.asp", bad), diags) is None
    assert [d.code for d in diags.items] == ["E301"]
