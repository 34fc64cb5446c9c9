"""Numbers in declared units: a policy's thresholds between the units written and SI.

Takes: a policy tree and its header (input types and declared units,
:attr:`ldips.lang.header.Header.units`).
Returns: the unit each compared feature is written in (:func:`shown`), the
tree with every compared number in SI (:func:`to_si`, on reading a file)
or in the written unit (:func:`to_written`, before printing).

Everything inside ldips is SI: inputs are converted on reading, and so are
the numbers a program compares with its features. A number compared with
a feature is written in the unit the declared units of the feature's
inputs imply (``speed > 50`` with ``speed : num km/h``; ``speed * t > 2``
with ``t : num ms`` is in ``km*ms/h``), so the program reads as it would be
evaluated on the inputs in their declared units. Where no such unit exists
(a sum of km/h and m/s) the number is written in SI. A number printed is
the shortest decimal that converts back to exactly the SI value, so
printing and reading back gives the same tree.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace
from typing import assert_never

from ldips.lang import nodes as n
from ldips.lang import ops
from ldips.lang.header import Header
from ldips.lang.thresholds import dim_of, literal_value
from ldips.lang.types import Num, Type, Vec
from ldips.lang.units import DIMENSIONLESS_SHOWN, Shown, Unit, half, power, shown_of, si_shown, times


def shown(e: n.Expr, inputs: Mapping[str, Type], units: Mapping[str, Unit]) -> Shown | None:
    """The unit a number compared with ``e`` is written in (None: unknown, e.g. a hole)."""

    def of(x: n.Expr) -> Shown | None:
        return shown(x, inputs, units)

    def fallback() -> Shown | None:
        d = dim_of(e, inputs)
        return None if d is None else si_shown(d)

    match e:
        case n.Number():
            return DIMENSIONLESS_SHOWN
        case n.Name(name=name):
            if name in units:
                return shown_of(units[name])
            t = inputs.get(name)
            return si_shown(t.dim) if isinstance(t, (Num, Vec)) and t.dim is not None else None
        case n.Neg(operand=o):
            return of(o)
        case n.Hole():
            return None
        case n.Binary(op=op, left=l, right=r):
            return _by_rule(ops.INFIX[op].rule if op in ops.INFIX else None, [of(l), of(r)], fallback)
        case n.Call(func=f, args=args):
            fn = ops.FUNCTIONS.get(f)
            return _by_rule(None if fn is None else fn.rule, [of(a) for a in args], fallback)
        case n.Field(base=b, field=fld):
            fop = ops.FIELDS.get(fld)
            return _by_rule(None if fop is None else fop.rule, [of(b)], fallback)
        case n.Start() | n.BoolLit() | n.Not() | n.Logic() | n.Compare():
            return None
        case _:
            assert_never(e)


def _by_rule(rule: ops.Rule | None, args: list[Shown | None], fallback) -> Shown | None:  # noqa: ANN001
    if rule is None or any(a is None for a in args):
        return None
    known = [a for a in args if a is not None]
    match rule:
        case ops.Same():
            if rule.result is not None:
                return si_shown(rule.result)
            return known[0] if all(a == known[0] for a in known) else fallback()
        case ops.Product():
            return times(known[0], known[1])
        case ops.Quotient():
            return times(known[0], known[1], -1)
        case ops.Square():
            return power(known[0], 2)
        case ops.SquareRoot():
            return half(known[0]) or fallback()
        case ops.Dimensionless():
            return DIMENSIONLESS_SHOWN
        case ops.Constant():
            return si_shown(rule.result)
        case _:
            return fallback()


def written_value(si: float, scale: float) -> float:
    """The shortest decimal ``d`` with ``d * scale == si`` (reading ``d`` back gives ``si``)."""
    if scale == 1.0:
        return si
    guess = si / scale
    for digits in range(1, 18):
        d = float(f"{guess:.{digits}g}")
        if d * scale == si:
            return d
    return guess


def si_value(written: float, scale: float) -> float:
    """A number as written, in SI."""
    return written if scale == 1.0 else written * scale


def convert(e: n.Expr, factor, inputs: Mapping[str, Type], units: Mapping[str, Unit]) -> n.Expr:  # noqa: ANN001
    """``e`` with each number compared with a feature replaced by ``factor(value, scale)``."""
    if isinstance(e, n.Compare) and e.op in n.CMP_OPS:
        for side, other in ((e.right, e.left), (e.left, e.right)):
            value = literal_value(side)
            if value is not None and literal_value(other) is None:
                unit = shown(other, inputs, units)
                if unit is None or unit.scale == 1.0:
                    return e
                new = _set_literal(side, factor(value, unit.scale))
                return replace(e, right=new) if side is e.right else replace(e, left=new)
        return e
    return n.map_children(e, lambda c: convert(c, factor, inputs, units))


def _set_literal(e: n.Expr, value: float) -> n.Expr:
    """A number as written (``4``, ``-(4)``) holding ``value`` instead, in the same form."""
    match e:
        case n.Number():
            return replace(e, value=value)
        case n.Neg(operand=o):
            return replace(e, operand=_set_literal(o, -value))
        case _:
            raise ValueError("not a number literal")


def _scaled(header: Header) -> bool:
    return any(not u.is_si for u in header.unit_of.values())


def _file(f: n.AspFile, header: Header, factor) -> n.AspFile:  # noqa: ANN001
    """``f`` with ``factor(value, scale)`` applied to every number compared with a feature,
    in the policy and in ``assert`` lines."""
    if not _scaled(header):
        return f
    inputs, units = header.input_types, header.unit_of
    decls = tuple(_assertion(d, factor, header) if isinstance(d, n.AssertDecl) else d for d in f.decls)
    policy = None if f.policy is None else replace(f.policy, branches=tuple(
        replace(b, cond=convert(b.cond, factor, inputs, units)) for b in f.policy.branches))
    return replace(f, decls=decls, policy=policy)


def _assertion(a: n.AssertDecl, factor, header: Header) -> n.AssertDecl:  # noqa: ANN001
    inputs, units = header.input_types, header.unit_of
    return replace(a, conclusion=convert(a.conclusion, factor, inputs, units),
                   premise=None if a.premise is None else convert(a.premise, factor, inputs, units))


def to_si(f: n.AspFile, header: Header) -> n.AspFile:
    """``f`` with every number compared with a feature in SI (as it was written: in the feature's unit)."""
    return _file(f, header, si_value)


def to_written(f: n.AspFile, header: Header) -> n.AspFile:
    """``f`` (numbers in SI) with every number compared with a feature in the unit it is written in."""
    return _file(f, header, written_value)


def assertion_si(a: n.AssertDecl, header: Header) -> n.AssertDecl:
    """An ``assert`` line as written, its numbers in SI."""
    return _assertion(a, si_value, header) if _scaled(header) else a


def assertion_written(a: n.AssertDecl, header: Header) -> n.AssertDecl:
    """An ``assert`` line (numbers in SI) as written."""
    return _assertion(a, written_value, header) if _scaled(header) else a


def expr_written(e: n.Expr, header: Header) -> n.Expr:
    """A condition (numbers in SI) with its numbers in the units they are written in."""
    if not _scaled(header):
        return e
    return convert(e, written_value, header.input_types, header.unit_of)
