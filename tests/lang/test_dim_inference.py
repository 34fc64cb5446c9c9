"""Dimension inference fixture pairs (tests/lang/dim_inference.txt): expression ; dimension.

Each expression E is placed where its type can be read back through the
public API: a scalar as ``E > ?x_probe`` (the threshold takes E's dimension,
``checked.hole_dims``), a vector as ``norm(E) > ?x_probe``, a condition as
``if E``. ``free`` means the probe's dimension stays open (``None``).
For ``error CODE`` rows, E is checked as written when it contains a
comparison, otherwise as ``E > ?x_probe``; CODE must be among the errors.
"""

from __future__ import annotations

import pytest

from conftest import HEADER, TESTS
from ldips.api import check_source
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.dims import parse_unit
from ldips.lang.source import SourceFile

PROBE = ("x", "probe")


def fixtures() -> list[tuple[int, str, str]]:
    out = []
    for number, line in enumerate((TESTS / "lang" / "dim_inference.txt").read_text(encoding="utf-8").split("\n"), 1):
        if not line.strip() or line.lstrip().startswith("#"):
            continue
        expr, expected = (part.strip() for part in line.rsplit(";", 1))
        out.append((number, expr, expected))
    return out


def _check(cond: str):  # noqa: ANN202
    text = HEADER + f"\nif {cond}: Go\nelse: Wait\n"
    diags = Diagnostics()
    return check_source(SourceFile("probe.asp", text), diags), diags


@pytest.mark.parametrize("number,expr,expected", fixtures(), ids=lambda v: str(v))
def test_dimension(number: int, expr: str, expected: str) -> None:
    if expected.startswith("error"):
        # A condition (it has a comparison) is checked as written, anything else as a scalar.
        code = expected.split()[1]
        is_condition = any(op in expr for op in ("<", ">", "==", "!="))
        checked, diags = _check(expr if is_condition else f"{expr} > ?x_probe")
        assert checked is None
        assert code in {d.code for d in diags.items}, [d.message for d in diags.items]
        return
    if expected == "bool":
        checked, diags = _check(expr)
        assert checked is not None, [d.message for d in diags.items]
        return
    wrapped = f"norm({expr}) > ?x_probe" if expected.startswith("vec ") else f"{expr} > ?x_probe"
    checked, diags = _check(wrapped)
    assert checked is not None, [d.message for d in diags.items]
    got = checked.hole_dims[PROBE]
    if expected == "free":
        assert got is None
    else:
        assert got == parse_unit(expected.removeprefix("vec ")), got
