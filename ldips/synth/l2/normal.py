"""Algebraic normal form of enumerated features: equal expressions get one key.

Takes: an operator of :mod:`ldips.lang.ops` and the normal forms of its
arguments (the enumerator starts from :func:`leaf` for each input).
Returns: the normal form of the application — a :class:`Form` — or None
when the result is a constant (``a / a``, ``(a - b) + (b - a)``).

A scalar is a *sum of terms*, each an integer coefficient times a
*monomial*: a product of atoms with integer exponents, kept as a sorted
exponent map. Atoms are the inputs and everything the algebra does not
open: function applications (``norm``, ``abs``, ``sqrt``, ...) and sums
used as factors. So ``v_ego * v_rear / (gap_front * v_rear)`` is the
monomial ``v_ego^1 gap_front^-1``, the form of ``v_ego / gap_front``;
``x * x`` is ``sq(x)``; ``(a - b) + b`` is ``a``. A vector is a sum of
terms ``coefficient x monomial x base vector``; ``.x``, ``.y``, ``dot``
and ``cross`` are opened linearly (``(u - v).x`` is ``u.x - v.x``) and
``dist(u, v)`` is ``norm(u - v)``. Products of sums are not expanded:
``(a + b) * c`` and ``a * c + b * c`` keep different forms (signature
pruning, on values, still sees that they are equal).

A form is held as ``scale x terms`` with the terms' integer coefficients
normalised (greatest common divisor 1, the first one positive). A scalar
feature's :attr:`Form.key` leaves the scale out: ``f``, ``-f`` and ``2 f``
decide the same atoms ``f < x`` / ``f > x`` (one with the direction
reversed), so the enumerator keeps one of them. A vector's key keeps the
scale (``v`` and ``-v`` are different operands).

Atoms are numbered in order of first appearance (:class:`Atoms`), so keys
are small tuples of ints and identical enumerations number them alike. An
operator of the table this module does not know is an opaque atom, so a new
operator is its table entry alone.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from fractions import Fraction

from ldips.lang import ops
#: A monomial: ((atom id, exponent), ...) sorted by atom id; () is the constant 1.
Mono = tuple[tuple[int, int], ...]
#: Scalar terms: ((monomial, coefficient), ...) sorted by monomial.
#: Vector terms: (((monomial, base atom id), coefficient), ...) sorted.
Terms = tuple


@dataclass(frozen=True, slots=True)
class Form:
    """``scale x terms`` of kind ``num`` or ``vec`` (see the module docstring)."""

    kind: str
    terms: Terms
    scale: Fraction

    @property
    def key(self) -> tuple:
        """Identity for deduplication: a scalar up to a constant factor, a vector exactly."""
        if self.kind == "num":
            return ("num", self.terms)
        return ("vec", self.terms, self.scale)


class Atoms:
    """Atom numbering, shared by one enumeration (ids in order of first use)."""

    def __init__(self) -> None:
        self._ids: dict[tuple, int] = {}

    def __call__(self, key: tuple) -> int:
        got = self._ids.get(key)
        if got is None:
            got = self._ids[key] = len(self._ids)
        return got

    def __len__(self) -> int:
        return len(self._ids)


# -- building forms ---------------------------------------------------------------------
def _normalise(kind: str, coefs: dict, scale: Fraction) -> Form | None:
    """Integer coefficients with gcd 1 and a positive first one; None for zero."""
    items = sorted((m, c) for m, c in coefs.items() if c != 0)
    if not items:
        return None
    # Coefficients may be fractions after scaling; clear denominators first.
    den = 1
    for _, c in items:
        den = den * Fraction(c).denominator // math.gcd(den, Fraction(c).denominator)
    ints = [int(Fraction(c) * den) for _, c in items]
    g = 0
    for c in ints:
        g = math.gcd(g, abs(c))
    if ints[0] < 0:
        g = -g
    terms = tuple((m, c // g) for (m, _), c in zip(items, ints))
    return Form(kind, terms, scale * Fraction(g, den))


def leaf(atoms: Atoms, name: str, kind: str) -> Form:
    """The form of input ``name``."""
    a = atoms(("in", name))
    if kind == "num":
        return Form("num", ((((a, 1),), 1),), Fraction(1))
    return Form("vec", ((((), a), 1),), Fraction(1))


def _coefs(f: Form) -> dict:
    return {m: c * f.scale for m, c in f.terms}


def _as_factor(atoms: Atoms, f: Form) -> tuple[Fraction, Mono]:
    """A scalar form as ``coefficient x monomial``: a sum becomes one atom."""
    if len(f.terms) == 1:
        (mono, c), = f.terms
        return f.scale * c, mono
    return f.scale, ((atoms(("sum", f.terms)), 1),)


def _mono_mul(a: Mono, b: Mono, sign: int = 1) -> Mono:
    exps = dict(a)
    for atom, e in b:
        exps[atom] = exps.get(atom, 0) + sign * e
    return tuple(sorted((atom, e) for atom, e in exps.items() if e != 0))


def _scalar_atom(atoms: Atoms, key: tuple, scale: Fraction = Fraction(1)) -> Form:
    return Form("num", ((((atoms(key), 1),), 1),), scale)


def _add(f: Form, g: Form, sign: int) -> Form | None:
    coefs = _coefs(f)
    for m, c in _coefs(g).items():
        coefs[m] = coefs.get(m, 0) + sign * c
    return _normalise(f.kind, coefs, Fraction(1))


def _scale_vec(atoms: Atoms, s: Form, v: Form, invert: bool) -> Form | None:
    c, mono = _as_factor(atoms, s)
    if invert:
        c = 1 / c
    coefs: dict = {}
    for (m, base), k in v.terms:
        term = (_mono_mul(m, mono, -1 if invert else 1), base)
        coefs[term] = coefs.get(term, 0) + k * v.scale * c
    return _normalise("vec", coefs, Fraction(1))


def _component(atoms: Atoms, v: Form, axis: str) -> Form | None:
    coefs: dict = {}
    for (m, base), k in v.terms:
        mono = _mono_mul(m, ((atoms((axis, base)), 1),))
        coefs[mono] = coefs.get(mono, 0) + k * v.scale
    return _normalise("num", coefs, Fraction(1))


def _bilinear(atoms: Atoms, u: Form, v: Form, name: str) -> Form | None:
    coefs: dict = {}
    for (mu, bu), ku in u.terms:
        for (mv, bv), kv in v.terms:
            if name == "cross" and bu == bv:
                continue  # cross(b, b) = 0
            sign = 1
            lo, hi = (bu, bv) if bu <= bv else (bv, bu)
            if name == "cross" and bu > bv:
                sign = -1
            mono = _mono_mul(_mono_mul(mu, mv), ((atoms((name, lo, hi)), 1),))
            coefs[mono] = coefs.get(mono, 0) + sign * ku * kv * u.scale * v.scale
    return _normalise("num", coefs, Fraction(1))


def _vec_terms(v: Form) -> Terms:
    """A vector's terms up to sign and scale (for norm: norm(c v) = |c| norm(v))."""
    return v.terms


def apply(atoms: Atoms, op: ops.Op, args: tuple[Form, ...]) -> Form | None:
    """The form of ``op`` applied to ``args`` (kinds already checked); None when constant."""
    name = op.name
    kinds = tuple(a.kind for a in args)
    if name in ("+", "-"):
        f, g = args
        return _add(f, g, 1 if name == "+" else -1)
    if name in ("*", "/"):
        f, g = args
        if kinds == ("num", "num"):
            cf, mf = _as_factor(atoms, f)
            cg, mg = _as_factor(atoms, g)
            if name == "*":
                mono, c = _mono_mul(mf, mg), cf * cg
            else:
                mono, c = _mono_mul(mf, mg, -1), cf / cg
            if not mono:
                return None
            return Form("num", ((mono, 1),), c)
        if kinds == ("num", "vec"):
            return _scale_vec(atoms, f, g, False)
        return _scale_vec(atoms, g, f, name == "/")  # vec * num, vec / num
    if name in (".x", ".y"):
        return _component(atoms, args[0], name[1])
    if name == "abs":
        (f,) = args
        return _scalar_atom(atoms, ("abs", f.terms), abs(f.scale))
    if name == "sq":
        (f,) = args
        return apply(atoms, ops.OPS["*"], (f, f))
    if name in ("sqrt", "sin", "angle"):
        (f,) = args
        # Not even or odd in general: the argument's sign and scale stay inside the atom.
        return _scalar_atom(atoms, (name, f.kind, f.terms, f.scale))
    if name == "cos":
        (f,) = args
        return _scalar_atom(atoms, ("cos", f.terms, abs(f.scale)))
    if name == "norm":
        (v,) = args
        return _scalar_atom(atoms, ("norm", _vec_terms(v)), abs(v.scale))
    if name == "dist":
        u, v = args
        diff = _add(u, v, -1)
        if diff is None:
            return None
        return _scalar_atom(atoms, ("norm", diff.terms), abs(diff.scale))
    if name in ("dot", "cross"):
        u, v = args
        return _bilinear(atoms, u, v, name)
    return _opaque(atoms, op, args)


def _opaque(atoms: Atoms, op: ops.Op, args: tuple[Form, ...]) -> Form:
    """An operator the algebra above does not open (a new entry of the operator
    table): an atom of its name and its arguments' forms, so two applications are
    one feature exactly when their arguments are, and nothing is simplified."""
    key = ("op", op.name, tuple((a.kind, a.terms, a.scale) for a in args))
    sig = op.signature(tuple(a.kind for a in args))
    if sig is not None and sig.result == "vec":
        return Form("vec", ((((), atoms(key)), 1),), Fraction(1))
    return _scalar_atom(atoms, key)
