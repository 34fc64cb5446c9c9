"""Features (LDIPS-L2): dimension-correct scalar expressions, enumerated bottom-up.

Takes: a :class:`Header` (typed inputs, allowed operators), the input
columns of the demonstrations, a depth bound, and pruning switches.
Returns: :class:`FeatureSet` — scalar :class:`Feature` s (expression,
dimension, values on every row), ordered from small to large, plus counts
for the report.

Depth 1 is the inputs themselves; an expression of depth d applies one
operator to operands of depth < d, at least one of depth d - 1, so each
expression is built once. Values are computed once per expression from
the cached arrays of its operands (numpy, all rows at once). Signature
pruning keeps one expression per distinct value vector (NaN-aware, within
float32 precision) — the smallest, since candidates are visited in order
of size. Constant and all-NaN features are dropped. With dimension
pruning off, ``+ - < >`` accept any two dimensions (types only), as in
the paper's ablation.
"""

from __future__ import annotations

import itertools
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field

import numpy as np

from ldips import nodes as n
from ldips.checker import Header
from ldips.dims import DIMENSIONLESS, Dim
from ldips.interp import _binary, _call
from ldips.types import Num, Vec

_COMMUTATIVE = {"+", "*", "dist", "dot"}


@dataclass(frozen=True, eq=False)
class Feature:
    """One enumerated expression and its values on every demonstration row."""

    expr: n.Expr
    kind: str  # "num" | "vec"
    dim: Dim
    values: np.ndarray = field(repr=False)  # (rows,) or (rows, 2)
    depth: int
    size: int

    @property
    def text(self) -> str:
        from ldips.pretty import expr as pretty_expr

        return pretty_expr(self.expr)


@dataclass(frozen=True)
class FeatureSet:
    scalars: tuple[Feature, ...]
    #: type-correct expressions built per depth, before any value was computed
    built: Mapping[int, int]
    #: features (scalar and vector) the enumerator yields per depth: after
    #: dropping constant ones and, with signature pruning, equal-valued ones
    kept: Mapping[int, int]
    truncated: bool = False

    @property
    def total_enumerated(self) -> int:
        """The paper's "features enumerated": every feature the enumerator yields."""
        return sum(self.kept.values())

    def of_dim(self, dim: Dim | None) -> list[Feature]:
        return [f for f in self.scalars if dim is None or f.dim == dim]


def _signature(kind: str, dim: Dim | None, v: np.ndarray) -> tuple:
    q = v.astype(np.float32)
    q[np.isnan(q)] = np.nan  # one NaN bit pattern
    q[q == 0] = 0.0  # -0.0 and 0.0 alike
    return (kind, dim, q.tobytes())


def _is_useless(v: np.ndarray) -> bool:
    finite = np.isfinite(v)
    if not finite.any():
        return True
    f = v[finite]
    return bool(np.all(f == f.flat[0])) and finite.all()


def enumerate_features(
    header: Header,
    inputs: Mapping[str, np.ndarray],
    depth: int = 3,
    *,
    dim_pruning: bool = True,
    sig_pruning: bool = True,
    max_features: int = 200_000,
) -> FeatureSet:
    """All scalar features up to ``depth``, deduplicated by signature."""
    ops = set(header.ops)
    levels: list[list[Feature]] = [[]]  # levels[d] = features of depth d
    seen: set[tuple] = set()
    built: dict[int, int] = {}
    kept: dict[int, int] = {}
    truncated = False

    first: list[Feature] = []
    for name, typ in header.inputs:
        if not isinstance(typ, (Num, Vec)) or name not in inputs or typ.dim is None:
            continue
        kind = "vec" if isinstance(typ, Vec) else "num"
        first.append(Feature(n.Name(name), kind, typ.dim, np.asarray(inputs[name], dtype=np.float64), 1, 1))
    built[1] = len(first)
    level1 = []
    for f in first:
        key = _signature(f.kind, f.dim if dim_pruning else None, f.values)
        if sig_pruning and key in seen:
            continue
        seen.add(key)
        level1.append(f)
    levels.append(level1)
    kept[1] = len(level1)
    total = len(level1)

    for d in range(2, depth + 1):
        candidates = list(_combine(levels, d, ops, dim_pruning))
        built[d] = len(candidates)
        candidates.sort(key=lambda c: c[0])  # by size, then text: deterministic, small first
        new: list[Feature] = []
        for size, _text, expr, kind, dim, compute in candidates:
            if total >= max_features:
                truncated = True
                break
            values = compute()
            if _is_useless(values):
                continue
            if sig_pruning:
                key = _signature(kind, dim if dim_pruning else None, values)
                if key in seen:
                    continue
                seen.add(key)
            new.append(Feature(expr, kind, dim, values, d, size))
            total += 1
        levels.append(new)
        kept[d] = len(new)
        if truncated:
            break
    scalars = [f for level in levels for f in level if f.kind == "num"]
    scalars = [f for f in scalars if not _is_useless(f.values)]
    scalars.sort(key=lambda f: (f.size, f.depth))
    return FeatureSet(tuple(scalars), built, kept, truncated)


def _combine(levels: list[list[Feature]], d: int, ops: set[str], dim_pruning: bool) -> Iterable[tuple]:
    """Every (size, text, expr, kind, dim, compute) of depth exactly ``d``."""
    from ldips.pretty import expr as pretty_expr

    prev = levels[d - 1]
    below = [f for level in levels[1:d] for f in level]

    def item(expr: n.Expr, kind: str, dim: Dim, compute, size: int):  # noqa: ANN001
        return (size, pretty_expr(expr), expr, kind, dim, compute)

    # unary operators on the previous level
    for a in prev:
        v = a.values
        if a.kind == "num":
            if "abs" in ops:
                yield item(n.Call("abs", (a.expr,)), "num", a.dim, lambda v=v: np.abs(v), a.size + 1)
            if "sq" in ops:
                yield item(n.Call("sq", (a.expr,)), "num", a.dim ** 2, lambda v=v: v * v, a.size + 1)
            if "sqrt" in ops and (a.dim.is_even or not dim_pruning):
                half = a.dim.half() if a.dim.is_even else a.dim
                yield item(n.Call("sqrt", (a.expr,)), "num", half, lambda v=v: _call("sqrt", [v]), a.size + 1)
            for trig in ("sin", "cos"):
                if trig in ops and (a.dim == DIMENSIONLESS or not dim_pruning):
                    yield item(n.Call(trig, (a.expr,)), "num", DIMENSIONLESS, lambda v=v, t=trig: _call(t, [v]), a.size + 1)
        else:
            if "norm" in ops:
                yield item(n.Call("norm", (a.expr,)), "num", a.dim, lambda v=v: _call("norm", [v]), a.size + 1)
            if "angle" in ops:
                yield item(n.Call("angle", (a.expr,)), "num", DIMENSIONLESS, lambda v=v: _call("angle", [v]), a.size + 1)
            for comp, col in ((".x", 0), (".y", 1)):
                if comp in ops:
                    yield item(n.Field(a.expr, comp[1]), "num", a.dim, lambda v=v, c=col: v[:, c], a.size + 1)

    # binary operators: at least one operand from the previous level
    for (i, a), (j, b) in itertools.product(enumerate(below), repeat=2):
        if a.depth != d - 1 and b.depth != d - 1:
            continue
        yield from _binary_items(a, b, i <= j, ops, dim_pruning, item)


def _binary_items(a: Feature, b: Feature, ordered: bool, ops: set[str], dim_pruning: bool, item) -> Iterable[tuple]:  # noqa: ANN001
    """Binary operators on ``a`` and ``b``; ``ordered`` picks one order for commutative ones."""
    size = a.size + b.size + 1
    av, bv = a.values, b.values
    same_dim = a.dim == b.dim or not dim_pruning
    if a.kind == b.kind:
        for op in ("+", "-"):
            if op in ops and same_dim and (op != "+" or ordered) and a is not b:
                yield item(n.Binary(op, a.expr, b.expr), a.kind, a.dim, lambda o=op: _binary(o, av, bv), size)
    if "*" in ops and not (a.kind == "vec" and b.kind == "vec") and (ordered or a.kind != b.kind):
        kind = "vec" if "vec" in (a.kind, b.kind) else "num"
        # scalar * vector is printed scalar-first once; both orders are equal
        if a.kind == "vec" and b.kind == "num":
            pass
        else:
            yield item(n.Binary("*", a.expr, b.expr), kind, a.dim * b.dim, lambda: _binary("*", av, bv), size)
    if "/" in ops and b.kind == "num" and a is not b:
        yield item(n.Binary("/", a.expr, b.expr), a.kind, a.dim / b.dim, lambda: _binary("/", av, bv), size)
    if a.kind == "vec" and b.kind == "vec":
        if "dist" in ops and ordered and a is not b and same_dim:
            yield item(n.Call("dist", (a.expr, b.expr)), "num", a.dim, lambda: _call("dist", [av, bv]), size)
        if "dot" in ops and ordered:
            yield item(n.Call("dot", (a.expr, b.expr)), "num", a.dim * b.dim, lambda: _call("dot", [av, bv]), size)
        if "cross" in ops and a is not b:
            yield item(n.Call("cross", (a.expr, b.expr)), "num", a.dim * b.dim, lambda: _call("cross", [av, bv]), size)
