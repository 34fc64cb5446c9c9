"""Physical dimensions: an immutable exponent vector over (length, time, mass).

Takes: unit text as written in `.asp` headers and CSV column names
(``m/s^2``, ``kg*m/s^2``, ``1/s``, ``1``, ``rad``, ``[1,-2,0]``).
Returns: :class:`Dim` values with the algebra the checker and the feature
enumerator need (product, quotient, power, half), and their printing as a
familiar name plus a canonical unit (``velocity (m/s)``).
"""

from __future__ import annotations

import re
from dataclasses import dataclass

from ldips.errors import UnreadableText


@dataclass(frozen=True, slots=True, order=True)
class Dim:
    """Integer exponents of length [m], time [s] and mass [kg]."""

    length: int = 0
    time: int = 0
    mass: int = 0

    # -- algebra ---------------------------------------------------------------
    def __mul__(self, other: Dim) -> Dim:
        return Dim(self.length + other.length, self.time + other.time, self.mass + other.mass)

    def __truediv__(self, other: Dim) -> Dim:
        return Dim(self.length - other.length, self.time - other.time, self.mass - other.mass)

    def __pow__(self, k: int) -> Dim:
        return Dim(self.length * k, self.time * k, self.mass * k)

    def inverse(self) -> Dim:
        return Dim(-self.length, -self.time, -self.mass)

    @property
    def is_even(self) -> bool:
        """True when a square root of this dimension exists."""
        return self.length % 2 == 0 and self.time % 2 == 0 and self.mass % 2 == 0

    def half(self) -> Dim:
        """The dimension whose square is this one (requires :attr:`is_even`)."""
        if not self.is_even:
            raise ValueError(f"{self} has no square root")
        return Dim(self.length // 2, self.time // 2, self.mass // 2)

    @property
    def is_dimensionless(self) -> bool:
        return self == DIMENSIONLESS

    @property
    def exponents(self) -> tuple[int, int, int]:
        return (self.length, self.time, self.mass)

    # -- printing ----------------------------------------------------------------
    def unit(self) -> str:
        """Canonical unit text, e.g. ``kg*m/s^2``; ``1`` when dimensionless."""
        num: list[str] = []
        den: list[str] = []
        for symbol, power in (("kg", self.mass), ("m", self.length), ("s", self.time)):
            if power == 0:
                continue
            text = symbol if abs(power) == 1 else f"{symbol}^{abs(power)}"
            (num if power > 0 else den).append(text)
        top = "*".join(num) if num else "1"
        return top + "".join("/" + d for d in den) if den else top

    def name(self) -> str | None:
        """A familiar name for the dimension, if it has one."""
        return NAMES.get(self)

    def describe(self) -> str:
        """``velocity (m/s)``; the unit alone where no name exists."""
        name = self.name()
        return f"{name} ({self.unit()})" if name else self.unit()

    def __str__(self) -> str:
        return self.unit()


DIMENSIONLESS = Dim()
LENGTH = Dim(length=1)
TIME = Dim(time=1)
MASS = Dim(mass=1)

NAMES: dict[Dim, str] = {
    DIMENSIONLESS: "dimensionless",
    LENGTH: "length",
    TIME: "time",
    MASS: "mass",
    Dim(1, -1, 0): "velocity",
    Dim(1, -2, 0): "acceleration",
    Dim(1, -3, 0): "jerk",
    Dim(0, -1, 0): "frequency",
    Dim(2, 0, 0): "area",
    Dim(2, -2, 0): "squared velocity",
    Dim(1, -2, 1): "force",
    Dim(1, -1, 1): "momentum",
    Dim(2, -2, 1): "energy",
    Dim(2, -1, 0): "specific angular momentum",
}

_BASE = {"m": LENGTH, "s": TIME, "kg": MASS, "rad": DIMENSIONLESS, "1": DIMENSIONLESS}
_TOKEN = re.compile(r"\s*(?:(?P<base>[A-Za-z_][A-Za-z0-9_]*|1)(?:\s*\^\s*(?P<exp>[-+]?\d+))?)")
_VECTOR = re.compile(r"\s*\[\s*([-+]?\d+)\s*,\s*([-+]?\d+)\s*,\s*([-+]?\d+)\s*\]\s*$")


class UnitError(UnreadableText):
    """A unit that cannot be read (the parser and the CSV reader report it as a
    diagnostic at ``offset``)."""


def parse_unit(text: str) -> Dim:
    """Read a unit: base units ``m s kg`` (``rad`` and ``1`` dimensionless) joined by
    ``*`` and ``/`` with integer powers ``^k``, or an exponent vector ``[L,T,M]``.

    Raises :class:`UnitError` with the offset of the offending part.
    """
    match = _VECTOR.match(text)
    if match:
        return Dim(*(int(g) for g in match.groups()))
    if text.lstrip().startswith("["):
        return _fail("an exponent vector is written [length, time, mass], e.g. [1,-1,0] for m/s", text, 0, len(text))
    dim = DIMENSIONLESS
    pos, sign = 0, 1
    while True:
        match = _TOKEN.match(text, pos)
        if not match or match.group("base") is None:
            return _fail("expected a unit (m, s, kg, rad or 1)", text, pos, len(text) - pos)
        base = match.group("base")
        if base not in _BASE:
            start = match.start("base")
            return _fail(
                f"unknown unit {base!r}: units are built from m, s, kg (rad and 1 are dimensionless)",
                text, start, len(base),
            )
        exponent = int(match.group("exp") or 1)
        dim = dim * (_BASE[base] ** (sign * exponent))
        pos = match.end()
        rest = text[pos:].lstrip()
        if not rest:
            return dim
        pos = len(text) - len(rest)
        if rest[0] == "*":
            sign = 1
        elif rest[0] == "/":
            sign = -1
        else:
            return _fail(f"unexpected {rest[0]!r} in unit; join units with * and /", text, pos, 1)
        pos += 1


def _fail(message: str, text: str, offset: int, length: int) -> Dim:
    raise UnitError(message, offset, min(length, len(text) - offset))
