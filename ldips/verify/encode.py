"""The program as Z3 terms over real-valued inputs: exact where Z3 can be, sound where it cannot.

Takes: a checked program's header, its input :class:`~ldips.verify.domain.Domain`
and the trees to encode (branch conditions, the policy's decision, an assert's
conditions).
Returns: an :class:`Encoder` whose :attr:`~Encoder.constraints` (the domain, the
range of ``start``, and the definitions of auxiliary terms) go with every
question asked of the terms it built.

Semantics follow ASP_LANGUAGE.md section 4 over the reals: every expression
has a value and a *finite* condition, and a comparison holds only where both
sides are finite (so ``a / b`` never fires a branch where ``b = 0``, and
``sqrt`` of a negative number is not finite). Exact encodings: ``+ - * /``,
``abs``, ``sq``, ``sqrt``, ``norm``, ``dist``, ``dot``, ``cross`` (a square root
is a fresh ``s >= 0`` with ``s * s`` equal to its argument; a quotient a fresh
``q`` with ``q * b = a``), all polynomial, which Z3's nonlinear real
arithmetic decides. Over-approximated (sound: what is proved holds, a
counterexample must be replayed): ``angle`` (the value lies in the angular
sector, one of :attr:`Encoder.sectors`, that the vector points into) and
``sin``/``cos`` (in [-1, 1], between Taylor polynomials, ``sin^2 + cos^2 = 1``).
Floating-point rounding and overflow are not modelled; counterexamples are
therefore replayed through the evaluator, in doubles.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any, assert_never

from ldips.lang import nodes as n
from ldips.lang import ops
from ldips.lang.checker import NEXT
from ldips.lang.header import Header
from ldips.lang.types import Bool, Num, Vec
from ldips.verify.domain import Domain

Term = Any  # a Z3 expression of the encoder's context

#: Operators encoded by a sound over-approximation rather than exactly.
APPROXIMATED = ("angle", "sin", "cos")
#: Bounds of pi as rationals, a little outside it (atan2's range in doubles is within them).
_PI_LO, _PI_HI = Fraction(math.pi) - Fraction(1, 10**12), Fraction(math.pi) + Fraction(1, 10**12)


@dataclass(frozen=True)
class Scalar:
    value: Term
    finite: Term


@dataclass(frozen=True)
class Vector:
    x: Term
    y: Term
    finite: Term


@dataclass(frozen=True)
class Atom:
    """A comparison met while encoding: ``left op right``, defined where ``finite``."""

    left: Term
    op: str
    right: Term
    finite: Term


class Encoder:
    """Builds Z3 terms for one program in one Z3 context (see the module docstring)."""

    def __init__(self, header: Header, domain: Domain, *, sectors: int = 64) -> None:
        import z3

        self.z3 = z3
        self.ctx = z3.Context()
        self.header = header
        self.sectors = sectors
        self.constraints: list[Term] = []
        self.approximated: set[str] = set()
        self.atoms: list[Atom] = []
        self._memo: dict[n.Expr, Scalar | Vector] = {}
        self._trig: dict[tuple[str, n.Expr], Term] = {}
        self._fresh = 0
        self.true = z3.BoolVal(True, self.ctx)
        self.inputs: dict[str, Term | tuple[Term, Term]] = {}
        for name, typ in header.inputs:
            if isinstance(typ, Vec):
                self.inputs[name] = (z3.Real(f"{name}.x", self.ctx), z3.Real(f"{name}.y", self.ctx))
            elif isinstance(typ, Num):
                self.inputs[name] = z3.Real(name, self.ctx)
            else:
                self.inputs[name] = z3.Bool(name, self.ctx)
        for name, rng in domain.ranges.items():
            var = self.inputs.get(name)
            comps = var if isinstance(var, tuple) else (var,)
            for v, interval in zip(comps, rng.components):
                if math.isfinite(interval.lo):
                    self.constraints.append(v >= self.real(interval.lo))
                if math.isfinite(interval.hi):
                    self.constraints.append(v <= self.real(interval.hi))
        self.start = z3.Real("start", self.ctx)
        self.constraints.append(z3.Or([self.start == self.real(i) for i in range(len(header.actions))]))

    # -- helpers -------------------------------------------------------------------
    def real(self, x: float | Fraction) -> Term:
        return self.z3.RealVal(Fraction(x), self.ctx)

    def code(self, action: str) -> Term:
        return self.real(self.header.actions.index(action))

    def fresh(self, what: str) -> Term:
        self._fresh += 1
        return self.z3.Real(f"{what}#{self._fresh}", self.ctx)

    def all_of(self, *terms: Term) -> Term:
        parts = [t for t in terms if not self.z3.is_true(t)]
        return self.true if not parts else parts[0] if len(parts) == 1 else self.z3.And(parts)

    # -- expressions -------------------------------------------------------------------
    def scalar(self, e: n.Expr) -> Scalar:
        out = self.expr(e)
        assert isinstance(out, Scalar), f"not a scalar: {e!r}"
        return out

    def vector(self, e: n.Expr) -> Vector:
        out = self.expr(e)
        assert isinstance(out, Vector), f"not a vector: {e!r}"
        return out

    def expr(self, e: n.Expr) -> Scalar | Vector:
        """A scalar or vector expression (structurally equal trees share their terms)."""
        hit = self._memo.get(e)
        if hit is None:
            hit = self._memo[e] = self._expr(e)
        return hit

    def _expr(self, e: n.Expr) -> Scalar | Vector:
        match e:
            case n.Number(value=v):
                return Scalar(self.real(v), self.true)
            case n.Name(name=name):
                var = self.inputs[name]
                if isinstance(var, tuple):
                    return Vector(var[0], var[1], self.true)
                return Scalar(var, self.true)
            case n.Field(base=b, field=f):
                w = self.vector(b)
                return Scalar(w.x if f == "x" else w.y, w.finite)
            case n.Neg(operand=o):
                inner = self.expr(o)
                if isinstance(inner, Vector):
                    return Vector(-inner.x, -inner.y, inner.finite)
                return Scalar(-inner.value, inner.finite)
            case n.Binary(op=op, left=l, right=r):
                return self.binary(op, self.expr(l), self.expr(r))
            case n.Call(func=f, args=args):
                return self.call(f, [self.expr(a) for a in args], args)
            case n.Start() | n.BoolLit() | n.Not() | n.Logic() | n.Compare() | n.Hole():
                raise ValueError(f"not a scalar or vector expression: {e!r}")
            case _:
                assert_never(e)

    def binary(self, op: str, a: Scalar | Vector, b: Scalar | Vector) -> Scalar | Vector:
        fin = self.all_of(a.finite, b.finite)
        if op in ("+", "-"):
            sign = 1 if op == "+" else -1
            if isinstance(a, Vector) and isinstance(b, Vector):
                return Vector(a.x + sign * b.x, a.y + sign * b.y, fin)
            assert isinstance(a, Scalar) and isinstance(b, Scalar)
            return Scalar(a.value + b.value if sign > 0 else a.value - b.value, fin)
        if op == "*":
            if isinstance(a, Vector) and isinstance(b, Scalar):
                return Vector(a.x * b.value, a.y * b.value, fin)
            if isinstance(a, Scalar) and isinstance(b, Vector):
                return Vector(a.value * b.x, a.value * b.y, fin)
            assert isinstance(a, Scalar) and isinstance(b, Scalar)
            return Scalar(a.value * b.value, fin)
        assert op == "/" and isinstance(b, Scalar)
        nonzero = b.value != self.real(0)
        fin = self.all_of(fin, nonzero)
        if isinstance(a, Vector):
            return Vector(self.quotient(a.x, b.value), self.quotient(a.y, b.value), fin)
        return Scalar(self.quotient(a.value, b.value), fin)

    def quotient(self, a: Term, b: Term) -> Term:
        q = self.fresh("quotient")
        self.constraints.append(self.z3.Implies(b != self.real(0), q * b == a))
        return q

    def root(self, a: Term, what: str) -> Term:
        """``sqrt(a)`` where ``a >= 0`` (its finite condition is the caller's)."""
        s = self.fresh(what)
        self.constraints.append(self.z3.Implies(a >= self.real(0), self.z3.And(s >= self.real(0), s * s == a)))
        return s

    def call(self, f: str, args: list[Scalar | Vector], nodes: Sequence[n.Expr]) -> Scalar | Vector:
        z3 = self.z3
        fin = self.all_of(*(a.finite for a in args))
        zero = self.real(0)
        if f in ("norm", "dist"):
            if f == "dist":
                u, v = args
                assert isinstance(u, Vector) and isinstance(v, Vector)
                dx, dy = u.x - v.x, u.y - v.y
            else:
                (w,) = args
                assert isinstance(w, Vector)
                dx, dy = w.x, w.y
            s = self.fresh(f)
            self.constraints += [s >= zero, s * s == dx * dx + dy * dy]
            return Scalar(s, fin)
        if f in ("dot", "cross"):
            u, v = args
            assert isinstance(u, Vector) and isinstance(v, Vector)
            return Scalar(u.x * v.x + u.y * v.y if f == "dot" else u.x * v.y - u.y * v.x, fin)
        if f == "angle":
            (w,) = args
            assert isinstance(w, Vector)
            return Scalar(self.angle(w), fin)
        (a,) = args
        assert isinstance(a, Scalar)
        x = a.value
        if f == "abs":
            return Scalar(z3.If(x >= zero, x, -x), fin)
        if f == "sq":
            return Scalar(x * x, fin)
        if f == "sqrt":
            return Scalar(self.root(x, "sqrt"), self.all_of(fin, x >= zero))
        if f in ("sin", "cos"):
            return Scalar(self.trig(f, x, nodes[0]), fin)
        raise ValueError(f"no encoding for {f}()")

    def angle(self, v: Vector) -> Term:
        """``atan2(v.y, v.x)`` bounded by the sector ``v`` points into (:attr:`sectors` of them)."""
        z3 = self.z3
        self.approximated.add("angle")
        a = self.fresh("angle")
        zero = self.real(0)
        k_total = self.sectors
        # On the axes the evaluator's doubles carry signed zeros the reals do not:
        # atan2(+-0, -x) is +-pi and atan2(+-0, -0) is +-pi, so both are admitted.
        pi_lo, pi_hi = self.real(_PI_LO), self.real(_PI_HI)
        at_pi = z3.Or(z3.And(a >= pi_lo, a <= pi_hi), z3.And(a <= -pi_lo, a >= -pi_hi))
        cons = [a >= -pi_hi, a <= pi_hi,
                z3.Implies(z3.And(v.x == zero, v.y == zero), z3.Or(a == zero, at_pi)),
                z3.Implies(z3.And(v.y == zero, v.x < zero), at_pi)]
        eps = Fraction(1, 10**12)
        dirs = []
        for k in range(k_total + 1):
            if k in (0, k_total):
                dirs.append((Fraction(-1), Fraction(0), -math.pi if k == 0 else math.pi))
                continue
            th = -math.pi + 2 * math.pi * k / k_total
            dx, dy = math.cos(th), math.sin(th)
            dirs.append((Fraction(dx), Fraction(dy), math.atan2(dy, dx)))
        for k in range(k_total):
            (ax, ay, lo), (bx, by, hi) = dirs[k], dirs[k + 1]
            ccw_of_a = self.real(ax) * v.y - self.real(ay) * v.x >= zero
            cw_of_b = self.real(bx) * v.y - self.real(by) * v.x < zero
            inside = z3.And(v.y < zero, cw_of_b) if k == 0 else z3.And(ccw_of_a, cw_of_b)
            cons.append(z3.Implies(inside, z3.And(a >= self.real(Fraction(lo) - eps), a <= self.real(Fraction(hi) + eps))))
        self.constraints += cons
        return a

    def trig(self, f: str, x: Term, arg: n.Expr) -> Term:
        """``sin(x)``/``cos(x)``: in [-1, 1], between Taylor polynomials, and on the unit circle with its twin."""
        z3 = self.z3
        key = (f, arg)
        if key in self._trig:
            return self._trig[key]
        self.approximated.add(f)
        t = self.fresh(f)
        one, zero = self.real(1), self.real(0)
        # The evaluator's sin and cos are within an ulp (1.1e-16 at most) of the
        # true values the bounds are about: a slack of 1e-15 admits them.
        slack = self.real(Fraction(1, 10**15))
        x2 = x * x
        cons = [t >= -one, t <= one]
        if f == "cos":
            cons += [t >= one - x2 / 2 - slack, t <= one - x2 / 2 + x2 * x2 / 24 + slack]
        else:
            cube = x2 * x / 6
            cons += [z3.Implies(x >= zero, z3.And(t <= x + slack, t >= x - cube - slack)),
                     z3.Implies(x <= zero, z3.And(t >= x - slack, t <= x - cube + slack))]
        twin = self._trig.get(("cos" if f == "sin" else "sin", arg))
        if twin is not None:
            circle = t * t + twin * twin
            cons += [circle <= one + slack, circle >= one - slack]
        self._trig[key] = t
        self.constraints += cons
        return t

    # -- conditions ------------------------------------------------------------------------
    def condition(self, e: n.Expr, next_term: Term | None = None) -> Term:
        """A condition as a Z3 boolean; ``next_term`` is what ``next`` stands for (asserts)."""
        z3 = self.z3
        match e:
            case n.BoolLit(value=v):
                return z3.BoolVal(v, self.ctx)
            case n.Name(name=name):
                return self.inputs[name]
            case n.Not(operand=o):
                return z3.Not(self.condition(o, next_term))
            case n.Logic(op=op, left=l, right=r):
                a, b = self.condition(l, next_term), self.condition(r, next_term)
                return z3.And(a, b) if op == "&&" else z3.Or(a, b)
            case n.Compare(op=op, left=l, right=r) if op in n.EQ_OPS:
                assert isinstance(r, n.Name)
                if isinstance(l, n.Start):
                    who = self.start
                else:
                    assert l == n.Name(NEXT) and next_term is not None
                    who = next_term
                eq = who == self.code(r.name)
                return eq if op == "==" else z3.Not(eq)
            case n.Compare(op=op, left=l, right=r):
                a, b = self.scalar(l), self.scalar(r)
                fin = self.all_of(a.finite, b.finite)
                self.atoms.append(Atom(a.value, op, b.value, fin))
                holds = {"<": a.value < b.value, ">": a.value > b.value,
                         "<=": a.value <= b.value, ">=": a.value >= b.value}[op]
                return self.all_of(fin, holds)
            case n.Number() | n.Start() | n.Field() | n.Neg() | n.Binary() | n.Call() | n.Hole():
                raise ValueError(f"not a condition: {e!r}")
            case _:
                assert_never(e)

    def decision(self, policy: n.Policy) -> Term:
        """The action code the policy decides: the first branch whose condition holds."""
        z3 = self.z3
        out = self.code(policy.default)
        for b in reversed(policy.branches):
            out = z3.If(self.condition(b.cond), self.code(b.action), out)
        return out


def model_value(z3: Any, model: Any, term: Term) -> float:
    """A real term's value in ``model`` as the nearest double (algebraic numbers approximated)."""
    val = model.eval(term, model_completion=True)
    if z3.is_rational_value(val):
        return float(val.as_fraction())
    if z3.is_algebraic_value(val):
        return float(val.approx(30).as_fraction())
    return float(Fraction(val.as_decimal(30).rstrip("?")))


def state_values(z3: Any, model: Any, enc: Encoder) -> tuple[dict[str, float | tuple[float, float] | bool], int]:
    """The inputs and the start action code of a model."""
    out: dict[str, float | tuple[float, float] | bool] = {}
    for name, var in enc.inputs.items():
        if isinstance(var, tuple):
            out[name] = (model_value(z3, model, var[0]), model_value(z3, model, var[1]))
        elif isinstance(enc.header.input_types[name], Bool):
            out[name] = z3.is_true(model.eval(var, model_completion=True))
        else:
            out[name] = model_value(z3, model, var)
    return out, int(round(model_value(z3, model, enc.start)))

