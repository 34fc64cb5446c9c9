"""Value ranges of expressions: comparisons that no state can make true (or false).

Takes: a hole-free policy (:class:`ldips.lang.nodes.Policy`), the file's name, a
:class:`Diagnostics` collector and the header's input types (for units).
Returns: nothing; appends W219 for each comparison whose outcome is the same
for every state, because of what the operators can return:
``dist(p_r, p_b) < -4`` is never true (a distance is at least 0),
``cos(a) <= 1`` always is. Synthesis can write such a threshold from a few
rows where every value lay on one side; a user can write one by mistake.

Ranges are intervals propagated through the operators (interval
arithmetic): inputs can take any value; ``norm``, ``dist``, ``abs`` and
``sq`` are at least 0, ``sqrt`` too; ``sin`` and ``cos`` lie in [-1, 1],
``angle`` in [-pi, pi]. An operator not listed here has an unknown range,
so nothing is ever reported for it (no false alarms).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import assert_never

from ldips.lang import nodes as n
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.thresholds import dim_of
from ldips.lang.types import Num, Type, Vec

Range = tuple[float, float]
ANY: Range = (-math.inf, math.inf)

#: Functions of a known range, whatever their arguments.
_RANGE_OF_RESULT: dict[str, Range] = {
    "norm": (0.0, math.inf),
    "dist": (0.0, math.inf),
    "sqrt": (0.0, math.inf),
    "sin": (-1.0, 1.0),
    "cos": (-1.0, 1.0),
    "angle": (-math.pi, math.pi),
}


def _mul(a: Range, b: Range) -> Range:
    products = [x * y for x in a for y in b if not (math.isinf(x) and y == 0 or math.isinf(y) and x == 0)]
    if len(products) < 4:  # 0 * inf: the product can be anything near 0 on that side
        products += [0.0]
    return (min(products), max(products))


def _abs(a: Range) -> Range:
    lo, hi = a
    if lo >= 0:
        return a
    if hi <= 0:
        return (-hi, -lo)
    return (0.0, max(-lo, hi))


def _sq(a: Range) -> Range:
    lo, hi = _abs(a)
    return (lo * lo, hi * hi)


_UNARY: dict[str, Callable[[Range], Range]] = {"abs": _abs, "sq": _sq}


def value_range(e: n.Expr) -> Range:
    """The values a scalar expression can take, over every state (an over-estimate)."""
    match e:
        case n.Number(value=v):
            return (v, v)
        case n.Neg(operand=o):
            lo, hi = value_range(o)
            return (-hi, -lo)
        case n.Binary(op=op, left=l, right=r):
            a, b = value_range(l), value_range(r)
            if op == "+":
                return (a[0] + b[0], a[1] + b[1])
            if op == "-":
                return (a[0] - b[1], a[1] - b[0])
            if op == "*":
                return _mul(a, b)
            return ANY
        case n.Call(func=f, args=args):
            if f in _RANGE_OF_RESULT:
                return _RANGE_OF_RESULT[f]
            if f in _UNARY and len(args) == 1:
                return _UNARY[f](value_range(args[0]))
            return ANY
        case n.Name() | n.Field() | n.Hole() | n.Start() | n.BoolLit() | n.Not() | n.Logic() | n.Compare():
            return ANY
        case _:
            assert_never(e)


def _fmt(x: float) -> str:
    if x == math.pi:
        return "pi"
    if x == -math.pi:
        return "-pi"
    from ldips.lang.pretty import number

    return number(x)


def _describe(r: Range) -> str:
    lo, hi = r
    if math.isinf(hi):
        return f"at least {_fmt(lo)}"
    if math.isinf(lo):
        return f"at most {_fmt(hi)}"
    return f"between {_fmt(lo)} and {_fmt(hi)}"


def _outcome(op: str, a: Range, b: Range) -> bool | None:
    """``a op b`` for every pair of values in the ranges: True, False or None (depends)."""
    if op in ("<", "<="):
        a, b = b, a
        op = ">" if op == "<" else ">="
    # now `a > b` or `a >= b`
    if op == ">":
        if a[0] > b[1]:
            return True
        if a[1] <= b[0]:
            return False
    else:
        if a[0] >= b[1]:
            return True
        if a[1] < b[0]:
            return False
    return None


def lint_policy(policy: n.Policy, filename: str, diags: Diagnostics,
                inputs: Mapping[str, Type] | None = None,
                written: Callable[[n.Expr], n.Expr] | None = None) -> None:
    """W219 for every comparison of ``policy`` that no state can make true (or false);
    ``written`` shows a comparison (numbers in SI) as written (:func:`ldips.lang.scaled.expr_written`)."""
    from ldips.lang.pretty import expr as pretty

    for b in policy.branches:
        for node in n.walk(b.cond):
            if not (isinstance(node, n.Compare) and node.op in n.CMP_OPS):
                continue
            if n.holes(node):
                continue
            lr, rr = value_range(node.left), value_range(node.right)
            if lr == ANY and rr == ANY:
                continue
            result = _outcome(node.op, lr, rr)
            if result is None:
                continue
            # Name the side with the known range (the feature), not the literal.
            side, rng = (node.left, lr) if not isinstance(node.left, n.Number) else (node.right, rr)
            dim = dim_of(side, inputs or {})
            unit = "" if dim is None or dim.is_dimensionless else f" {dim.unit()}"
            diags.add("W219", filename, node.span, comparison=pretty(node if written is None else written(node)),
                      always="true for every state" if result else "never true",
                      feature=pretty(side), range=_describe(rng), unit=unit)


def kind_of(e: n.Expr, inputs: Mapping[str, Type]) -> str:
    """``num``, ``vec`` or ``bool`` of a checked expression (``inputs``: the header's input types)."""
    from ldips.lang import ops

    match e:
        case n.Number() | n.Field():
            return "num"
        case n.Name(name=name):
            t = inputs.get(name)
            return "vec" if isinstance(t, Vec) else "num" if isinstance(t, Num) else "bool"
        case n.Neg(operand=o):
            return kind_of(o, inputs)
        case n.Binary(op=op, left=l, right=r):
            kinds = (kind_of(l, inputs), kind_of(r, inputs))
            sig = ops.INFIX[op].signature(kinds)
            return sig.result if sig is not None else "num"
        case n.Call(func=f, args=args):
            sig = ops.FUNCTIONS[f].signature(tuple(kind_of(a, inputs) for a in args))
            return sig.result if sig is not None else "num"
        case n.Start() | n.BoolLit() | n.Not() | n.Logic() | n.Compare() | n.Hole():
            return "bool"
        case _:
            assert_never(e)
