"""Dimension algebra: unit parsing fixtures, printing, and algebraic laws."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from ldips.lang.dims import DIMENSIONLESS, Dim, UnitError, parse_unit

# unit text ; exponents (length, time, mass)
UNITS = """
m                ; 1, 0, 0
s                ; 0, 1, 0
kg               ; 0, 0, 1
m/s              ; 1, -1, 0
m/s^2            ; 1, -2, 0
kg*m/s^2         ; 1, -2, 1
m*kg/s/s         ; 1, -2, 1
m^2              ; 2, 0, 0
m^2/s^2          ; 2, -2, 0
1/s              ; 0, -1, 0
1                ; 0, 0, 0
rad              ; 0, 0, 0
rad/s            ; 0, -1, 0
m/m              ; 0, 0, 0
s^-1             ; 0, -1, 0
m^+3             ; 3, 0, 0
 m / s ^ 2       ; 1, -2, 0
[1,-2,0]         ; 1, -2, 0
[ 0 , 0 , 1 ]    ; 0, 0, 1
[-4,4,-4]        ; -4, 4, -4
"""

# unit text ; offset ; length of the offending part
BAD_UNITS = """
parsec           ; 0 ; 6
m/parsec         ; 2 ; 6
m s              ; 2 ; 1
m/s^x            ; 3 ; 1
m*               ; 2 ; 1
/s               ; 0 ; 2
[1,2]            ; 0 ; 5
[1,2,3,4]        ; 0 ; 9
kg^2.5           ; 4 ; 1
m%s              ; 1 ; 1
                 ; 0 ; 1
"""


def _rows(table: str, columns: int) -> list[list[str]]:
    rows = []
    for line in table.strip("\n").split("\n"):
        parts = line.split(";")
        assert len(parts) == columns, line
        rows.append(parts)
    return rows


@pytest.mark.parametrize("text,exponents", [(u, e) for u, e in _rows(UNITS, 2)], ids=lambda v: v.strip())
def test_parse_unit(text: str, exponents: str) -> None:
    assert parse_unit(text.strip() if not text.startswith(" ") else text.rstrip()).exponents == tuple(
        int(x) for x in exponents.split(","))


@pytest.mark.parametrize("text,offset,length", _rows(BAD_UNITS, 3), ids=lambda v: v.strip() or "empty")
def test_bad_unit_is_located(text: str, offset: str, length: str) -> None:
    with pytest.raises(UnitError) as info:
        parse_unit(text.strip())
    assert (info.value.offset, info.value.length) == (int(offset), int(length))
    assert info.value.message and info.value.message[0].islower()


@pytest.mark.parametrize("dim,text", [
    (Dim(1, 0, 0), "length (m)"),
    (Dim(1, -1, 0), "velocity (m/s)"),
    (Dim(1, -2, 0), "acceleration (m/s^2)"),
    (Dim(0, 1, 0), "time (s)"),
    (Dim(0, 0, 1), "mass (kg)"),
    (Dim(1, -2, 1), "force (kg*m/s^2)"),
    (Dim(0, 0, 0), "dimensionless (1)"),
    (Dim(0, -1, 0), "frequency (1/s)"),
    (Dim(3, -1, 0), "m^3/s"),
    (Dim(-1, 0, 0), "1/m"),
    (Dim(-1, 2, -3), "s^2/kg^3/m"),
])
def test_describe(dim: Dim, text: str) -> None:
    assert dim.describe() == text


def test_half_and_evenness() -> None:
    assert Dim(2, -2, 0).half() == Dim(1, -1, 0)
    assert not Dim(1, 0, 0).is_even
    with pytest.raises(ValueError):
        Dim(1, 0, 0).half()


exps = st.integers(-4, 4)
dims = st.builds(Dim, exps, exps, exps)


@given(dims, dims, dims)
def test_product_is_associative(a: Dim, b: Dim, c: Dim) -> None:
    assert (a * b) * c == a * (b * c)


@given(dims, dims)
def test_product_is_commutative(a: Dim, b: Dim) -> None:
    assert a * b == b * a


@given(dims, dims)
def test_quotient_undoes_product(a: Dim, b: Dim) -> None:
    assert (a * b) / b == a
    assert a / b == a * b.inverse()


@given(dims)
def test_inverse_and_identity(a: Dim) -> None:
    assert a * a.inverse() == DIMENSIONLESS
    assert a * DIMENSIONLESS == a
    assert a.inverse().inverse() == a
    assert (a ** 2).half() == a
    assert a ** 0 == DIMENSIONLESS


@given(dims)
def test_unit_round_trips(a: Dim) -> None:
    assert parse_unit(a.unit()) == a
    assert parse_unit("[{},{},{}]".format(*a.exponents)) == a
    assert parse_unit(a.describe().rsplit("(", 1)[-1].rstrip(")")) == a


@given(st.text(max_size=20))
def test_parse_unit_raises_only_unit_error(text: str) -> None:
    try:
        parse_unit(text)
    except UnitError as e:
        assert 0 <= e.offset <= len(text)
        assert e.length >= 1


# -- square roots (issue 19): evenness over every base unit, and what the checker accepts ------------------
BASES = {"length": "m", "time": "s", "mass": "kg"}


@given(dims)
def test_is_even_iff_every_exponent_is_even(d: Dim) -> None:
    assert d.is_even == all(x % 2 == 0 for x in d.exponents)


@given(dims)
def test_half_squared_is_the_dimension_and_odd_ones_have_no_half(d: Dim) -> None:
    if all(x % 2 == 0 for x in d.exponents):
        assert d.half() ** 2 == d
        assert all(type(x) is int for x in d.half().exponents) and parse_unit(d.half().unit()) == d.half()
    else:
        with pytest.raises(ValueError):
            d.half()


@pytest.mark.parametrize("base", sorted(BASES))
@pytest.mark.parametrize("power", [1, -1, 3])
def test_an_odd_exponent_of_any_one_base_unit_is_not_even(base: str, power: int) -> None:
    odd = Dim(**{base: power})
    assert not odd.is_even and not (odd * Dim(2, -2, 2)).is_even
    assert Dim(**{base: 2 * power}).is_even


def _sqrt_program(d: Dim) -> str:
    return f"actions Wait, Go\ninput x : num {d.unit()}\n\nif sqrt(x) > 1: Go\nelse: Wait\n"


@given(dims)
def test_the_checker_accepts_sqrt_iff_the_dimension_is_even(d: Dim) -> None:
    from ldips.lang.checker import check
    from ldips.lang.diagnostics import Diagnostics
    from ldips.lang.parser import parse_text

    diags = Diagnostics()
    checked = check(parse_text(_sqrt_program(d)), "<sqrt>", diags)
    codes = [x.code for x in diags.items]
    if all(x % 2 == 0 for x in d.exponents):
        assert checked is not None and codes == [], codes
    else:
        assert checked is None and codes == ["E213"], codes
