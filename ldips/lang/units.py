"""Units as people write them: unit text -> (SI scale, dimension), and back to text.

Takes: unit text from `.asp` declarations and CSV column names, SI
(``m/s^2``, ``kg*m/s^2``, ``1``, ``rad``, ``[1,-2,0]``) or scaled and derived
(``km/h``, ``cm``, ``ms``, ``min``, ``h``, ``deg``, ``g``, ``deg/s``, SI prefixes).
Returns: :class:`Unit` — the text, the factor that takes a value in it to SI
(``km/h``: 1/3.6) and its :class:`~ldips.lang.dims.Dim` — and the
:class:`Shown` unit a feature over such inputs is written in.

A unit is a product and quotient of symbols with integer powers, as in
SI text (ASP_LANGUAGE.md section 2); a symbol is one of :data:`SYMBOLS` or
an SI prefix (:data:`PREFIXES`) on ``m``, ``s``, ``g``, ``rad``. The table
is ours, not pint's: pint 0.25 was tried and reads 1029 unit names and 73
prefixes, among them ``parsec`` (which the contract's conformance case
``bad_unit.asp`` requires to be an error), ``c`` (the speed of light) and
``kmph`` (kilo-mph, 447 m/s), so a typo becomes a valid unit instead of E110; and it costs 0.23-0.34 s to import (beyond numpy) plus
0.45-0.84 s to build its registry, on these 2 loaded cores, beside ``ldips
check``'s 0.8-1.0 s whole. Its registry cache (``cache_folder=":auto:"``,
0.09 s) would write to the user's cache directory. The factors below are the
exact SI definitions; tests/lang/test_scaled_units.py checks each against
pint's where pint is installed.
"""

from __future__ import annotations

import difflib
import functools
import math
import re
from collections.abc import Iterator, Mapping
from dataclasses import dataclass

import numpy as np

from ldips.lang.dims import DIMENSIONLESS, LENGTH, MASS, TIME, Dim, UnitError, parse_unit

_VELOCITY = LENGTH / TIME
#: Unit symbols other than SI's own, and SI's under other names: symbol -> (factor to SI, dimension).
SYMBOLS: dict[str, tuple[float, Dim]] = {
    "m": (1.0, LENGTH), "s": (1.0, TIME), "g": (1e-3, MASS), "rad": (1.0, DIMENSIONLESS),
    "min": (60.0, TIME), "h": (3600.0, TIME),
    "deg": (math.pi / 180, DIMENSIONLESS), "°": (math.pi / 180, DIMENSIONLESS),
    "Hz": (1.0, TIME.inverse()), "N": (1.0, MASS * LENGTH / TIME ** 2), "J": (1.0, MASS * LENGTH ** 2 / TIME ** 2),
    "in": (0.0254, LENGTH), "ft": (0.3048, LENGTH), "mi": (1609.344, LENGTH),
    "mph": (0.44704, _VELOCITY), "kn": (1852 / 3600, _VELOCITY), "kph": (1 / 3.6, _VELOCITY),
}
#: SI prefixes: symbol -> factor (``u`` and ``µ`` both micro).
PREFIXES: dict[str, float] = {"n": 1e-9, "u": 1e-6, "µ": 1e-6, "m": 1e-3, "c": 1e-2, "d": 1e-1, "k": 1e3, "M": 1e6}
#: The symbols a prefix may stand before.
_PREFIXED = ("m", "s", "g", "rad")
_SYMBOL = re.compile(r"\s*(?P<sym>[^\W\d]\w*|°|1)(?:\s*\^\s*(?P<exp>[-+]?\d+))?\s*")


def _symbol(word: str) -> tuple[float, Dim] | None:
    if word in SYMBOLS:
        return SYMBOLS[word]
    for base in _PREFIXED:
        prefix = word[: -len(base)]
        if word.endswith(base) and prefix in PREFIXES:
            factor, dim = SYMBOLS[base]
            return PREFIXES[prefix] * factor, dim
    return None


#: What a "did you mean" may suggest: every symbol, and the prefixed ones recordings carry.
KNOWN = tuple(dict.fromkeys(("m", "cm", "mm", "km", "s", "ms", "min", "h", "kg", "g", "rad", "deg", "km/h", "m/s",
                             "1", *SYMBOLS, "um", "nm", "us", "ns", "mg", "mrad")))


@dataclass(frozen=True, slots=True)
class Unit:
    """A unit as written, the factor to SI (value in SI = ``scale`` * value in it), its dimension."""

    text: str
    scale: float
    dim: Dim

    @property
    def is_si(self) -> bool:
        return self.scale == 1.0

    def si(self, values: np.ndarray) -> np.ndarray:
        """``values`` in this unit, in SI. Where the factor the other way is a whole or
        short number (km/h: 3.6, cm: 100) it divides by that: a table logged as
        ``v * 3.6`` reads back as ``v`` itself far more often than through ``* (1/3.6)``
        (93% against 58% of the attacker's velocities), so a table in declared units
        gives the SI table's program, not one that ties with it on the last bit."""
        if self.is_si:
            return values
        inverse = _short(1.0 / self.scale)
        if inverse is not None and not (self.scale.is_integer() and not inverse.is_integer()):
            return values / inverse
        return values * self.scale


def _short(x: float) -> float | None:
    """``x`` as the decimal of at most 9 significant digits it is within rounding of, if any."""
    near = float(f"{x:.9g}")
    return near if abs(near - x) <= 4 * math.ulp(x) else None


def read_unit(text: str) -> Unit:
    """A unit: SI text (scale 1, :func:`~ldips.lang.dims.parse_unit`) or a product and
    quotient of :data:`SYMBOLS` and prefixed symbols with integer powers.

    Raises :class:`~ldips.lang.dims.UnitError` located at the offending part,
    with a "did you mean" from :data:`KNOWN` for an unknown name.
    """
    try:
        return Unit(text.strip(), 1.0, parse_unit(text))
    except UnitError:
        if text.lstrip().startswith("["):
            raise
    return _read_scaled(text)


def _terms(text: str) -> Iterator[tuple[str, int, int]]:
    """Each factor of ``text`` as it is reached: (symbol, power, column of the symbol);
    UnitError where ``text`` stops being a product and quotient of powers (lazily, so an
    unknown symbol is reported before a later mistake)."""
    pos, sign = 0, 1
    while True:
        m = _SYMBOL.match(text, pos)
        if m is None:
            raise UnitError("expected a unit (m, s, kg, km/h, deg, ... or 1)", pos, len(text) - pos)
        yield m.group("sym"), sign * int(m.group("exp") or 1), m.start("sym")
        pos = m.end()
        if pos == len(text):
            return
        if text[pos] not in "*/":
            raise UnitError(f"unexpected {text[pos]!r} in unit; join units with * and /", pos, 1)
        sign = 1 if text[pos] == "*" else -1
        pos += 1


@functools.cache
def _read_scaled(text: str) -> Unit:
    scale, dim = 1.0, DIMENSIONLESS
    for word, power, at in _terms(text):
        if word == "1":
            continue
        got = _symbol(word)
        if got is None:
            close = difflib.get_close_matches(word, KNOWN, n=3, cutoff=0.5)
            hint = f"did you mean {_or(close)}?" if close else \
                "units are built from m, s, kg (rad and 1 are dimensionless) and scaled ones (cm, km/h, ms, deg, ...)"
            raise UnitError(f"unknown unit {word!r}: {hint}", at, len(word))
        factor, d = got
        scale *= factor ** power
        dim = dim * d ** power
    return Unit(text.strip(), scale, dim)


def _or(words: list[str]) -> str:
    quoted = [repr(w) for w in words]
    return quoted[0] if len(quoted) == 1 else ", ".join(quoted[:-1]) + " or " + quoted[-1]


# -- the unit a feature is written in ------------------------------------------------------------
#: Factors of a written unit: (unit symbol, power) pairs, sorted; () is dimensionless.
Factors = tuple[tuple[str, int], ...]


@dataclass(frozen=True, slots=True)
class Shown:
    """The unit a feature is written in: the factor to SI and the unit's factors.

    A feature over inputs in declared units is shown in the unit they imply
    (``speed * t`` with km/h and ms: ``km*ms/h``); a sum of two units of one
    dimension that differ (km/h + m/s) has no such unit, and is shown in SI."""

    scale: float
    factors: Factors

    @property
    def text(self) -> str:
        num = [s if p == 1 else f"{s}^{p}" for s, p in self.factors if p > 0]
        den = [s if p == -1 else f"{s}^{-p}" for s, p in self.factors if p < 0]
        top = "*".join(num) if num else "1"
        return top + "".join("/" + d for d in den)


def si_shown(dim: Dim) -> Shown:
    """A dimension in its SI unit."""
    return Shown(1.0, _combine(((s, p) for s, p in (("kg", dim.mass), ("m", dim.length), ("s", dim.time)))))


def shown_of(unit: Unit) -> Shown:
    """An input's declared unit as a feature over it alone is written."""
    if unit.is_si:
        return si_shown(unit.dim)
    return Shown(unit.scale, _factors(unit.text) or ((f"({unit.text})", 1),))


def _factors(text: str) -> Factors | None:
    """``km/h`` -> (("h", -1), ("km", 1)); None for text not a product of powers."""
    try:
        return _combine((sym, p) for sym, p, _ in _terms(text) if sym != "1")
    except UnitError:
        return None


def _combine(pairs) -> Factors:  # noqa: ANN001 - an iterable of (symbol, power)
    total: dict[str, int] = {}
    for s, p in pairs:
        total[s] = total.get(s, 0) + p
    return tuple(sorted((s, p) for s, p in total.items() if p != 0))


def times(a: Shown, b: Shown, sign: int = 1) -> Shown:
    """``a * b`` (``sign`` -1: ``a / b``)."""
    return Shown(a.scale * b.scale ** sign, _combine([*a.factors, *((s, sign * p) for s, p in b.factors)]))


def power(a: Shown, k: int) -> Shown:
    return Shown(a.scale ** k, tuple((s, p * k) for s, p in a.factors))


def half(a: Shown) -> Shown | None:
    """The square root of a unit whose factors all have even powers (None otherwise)."""
    if any(p % 2 for _, p in a.factors):
        return None
    return Shown(math.sqrt(a.scale), tuple((s, p // 2) for s, p in a.factors))


DIMENSIONLESS_SHOWN = si_shown(DIMENSIONLESS)


def declared_units(units: Mapping[str, Unit]) -> dict[str, Shown]:
    """Each declared input's unit as written (SI inputs included)."""
    return {name: shown_of(u) for name, u in units.items()}
