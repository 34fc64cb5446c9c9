"""Thresholds: numbers compared with features, found in a tree, with their units and places.

Takes: a policy (parsed, or synthesized and laid out by
:func:`ldips.lang.pretty.layout`), its header's input types (for units),
optionally the sketch it was synthesized from (to name each threshold's
hole and where it is) and the intervals synthesis reported per hole.
Returns: the comparisons of a number with a feature in reading order
(:func:`comparisons`, what repair moves and explain shows), and
:class:`Threshold` records, each with the comparison, value, unit, the
open interval of values that decide the training rows the same, and two
places: the hole's in the sketch (``?x@7:39``) where there was one, and
the number's in the written program. :func:`annotate` writes them as
trailing comments (``synth --annotate``).

A number is a literal however it is written (``4``, ``-4``, ``-(4)``,
``-(-(4))``: :func:`literal_value`), and its dimension is its feature's
(:func:`dim_of`). Holes are matched to numbers structurally: the program is
the sketch with each hole replaced by a sub-tree, so walking both trees
side by side pairs every hole with what filled it.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import assert_never

from ldips.lang import nodes as n
from ldips.lang import ops
from ldips.lang.dims import DIMENSIONLESS, Dim
from ldips.lang.holes import Role, kind_of
from ldips.lang.source import Span
from ldips.lang.types import Num, Type, Vec
from ldips.lang.units import Shown, Unit

#: ``a op b`` is ``b FLIP[op] a``: a comparison read from its other side.
FLIP = {"<": ">", ">": "<", "<=": ">=", ">=": "<="}


def literal_value(e: n.Expr) -> float | None:
    """The value of a number as written: a literal, or a negation of one however
    nested (``-(4)`` is -4, ``-(-(4))`` is 4); None for anything else."""
    match e:
        case n.Number(value=v):
            return v
        case n.Neg(operand=o):
            inner = literal_value(o)
            return None if inner is None else -inner
        case _:
            return None


@dataclass(frozen=True)
class Comparison:
    """A number compared with a feature: ``feature op number`` or ``number op feature``."""

    branch: int  # 0-based
    node: n.Compare
    number: n.Expr  # the number's node as written (a Number, or a Neg of one)
    value: float
    feature: n.Expr  # the other side
    left: bool  # the number is on the left: ``0.3 > dist(p_r, p_b)``

    @property
    def op(self) -> str:
        """The comparison read from the feature: ``feature op number``."""
        return FLIP[self.node.op] if self.left else self.node.op


def comparisons(policy: n.Policy) -> Iterator[Comparison]:
    """Every number compared with a feature (its other side not a number), in reading order."""
    for i, b in enumerate(policy.branches):
        for node in n.walk(b.cond):
            if isinstance(node, n.Compare) and node.op in n.CMP_OPS:
                for side, other, left in ((node.right, node.left, False), (node.left, node.right, True)):
                    value = literal_value(side)
                    if value is not None and literal_value(other) is None:
                        yield Comparison(i, node, side, value, other, left)
                        break


def dim_of(e: n.Expr, inputs: Mapping[str, Type], hole_dims: Mapping[n.HoleKey, Dim | None] | None = None) -> Dim | None:
    """The dimension of a checked scalar expression (None: unknown, e.g. a free hole).

    Number literals are dimensionless here, as in arithmetic; a comparison's
    literal takes the other side's dimension, which callers ask for instead.
    """

    def arg_dims(args: tuple[n.Expr, ...]) -> list[Dim] | None:
        dims = [dim_of(a, inputs, hole_dims) for a in args]
        return None if any(d is None for d in dims) else [d for d in dims if d is not None]

    match e:
        case n.Number():
            return DIMENSIONLESS
        case n.Name(name=name):
            t = inputs.get(name)
            return t.dim if isinstance(t, (Num, Vec)) else None
        case n.Neg(operand=o):
            return dim_of(o, inputs, hole_dims)
        case n.Hole():
            return (hole_dims or {}).get(e.key)
        case n.Binary(op=op, left=l, right=r):
            dims = arg_dims((l, r))
            rule = ops.INFIX[op].rule if op in ops.INFIX else None
            return None if dims is None or rule is None else rule.apply(dims)
        case n.Call(func=f, args=args):
            dims = arg_dims(args)
            fn = ops.FUNCTIONS.get(f)
            return None if dims is None or fn is None else fn.rule.apply(dims)
        case n.Field(base=b, field=fld):
            dims = arg_dims((b,))
            fop = ops.FIELDS.get(fld)
            return None if dims is None or fop is None else fop.rule.apply(dims)
        case n.Start() | n.BoolLit() | n.Not() | n.Logic() | n.Compare():
            return None
        case _:
            assert_never(e)


def unit_text(dim: Dim | None) -> str:
    """A dimension as the language writes its unit: ``m``, ``m/s``, ``1``; ``?`` if unknown."""
    if dim is None:
        return "?"
    return dim.unit()


@dataclass(frozen=True)
class Threshold:
    """One number compared with a feature in a written program (built by keyword)."""

    comparison: str  # as written in the program: "dist(p_r, p_b) < 0.2"
    feature: str  # the other side: "dist(p_r, p_b)"
    op: str  # read from the feature: "<" for both "d < 0.2" and "0.2 > d"
    value: float
    dim: Dim | None  # the feature's dimension (None: unknown)
    branch: int  # 0-based branch index
    place: Span  # where the number is in the written program
    hole: str | None = None  # "?x", "?x_kick": the hole it fills; None (an L3 predicate, a repaired literal)
    file: str = ""  # the sketch (hole) the place below is in
    line: int = 0  # the hole's place in the sketch (or, without a hole, the program place)
    column: int = 0
    interval: tuple[float, float] | None = None
    within: str | None = None  # "?b@9:4" for a threshold inside a filled predicate hole
    #: the number's node in the tree it was found in (a Number, or a Neg of one)
    node: n.Expr | None = field(default=None, compare=False, repr=False)
    #: the unit the number is written in when not SI (a feature over inputs declared in km/h);
    #: ``value`` and ``interval`` are SI, ``text``, ``unit`` and the JSON are as written
    shown: Shown | None = None

    @property
    def scale(self) -> float:
        return 1.0 if self.shown is None else self.shown.scale

    def written(self, x: float) -> float:
        """An SI value in the unit the number is written in."""
        from ldips.lang.scaled import written_value

        return written_value(x, self.scale)

    @property
    def text(self) -> str:
        """The number as printed."""
        from ldips.lang.pretty import number

        return number(self.written(self.value))

    @property
    def unit(self) -> str:
        """``m``, ``m/s``, ``1`` (dimensionless), ``?`` (unknown); ``km/h`` where written so."""
        return unit_text(self.dim) if self.shown is None else self.shown.text

    @property
    def program_line(self) -> int:
        return self.place.line

    @property
    def program_column(self) -> int:
        return self.place.column

    @property
    def label(self) -> str:
        """``?x@7:39``; ``@10:34`` for a number that filled no hole of its own."""
        return f"{self.hole or self.within or ''}@{self.line}:{self.column}"

    def quantity(self, x: float | None = None) -> str:
        """A number with this threshold's unit: ``0.2 m`` (dimensionless: no unit)."""
        v = self.text if x is None else _short(x if not math.isfinite(x) else self.written(x))
        return v if self.unit in ("1", "?") or x is not None and not math.isfinite(x) else f"{v} {self.unit}"

    def render(self) -> str:
        """``?x@7:39 = 0.2 m in (0.193 m, 0.201 m)``; with no hole, the comparison itself."""
        head = f"{self.label} = {self.quantity()}" if self.hole else \
            f"{self.comparison}{'' if self.unit in ('1', '?') else ' ' + self.unit}" + \
            (f" ({self.within} @{self.program_line}:{self.program_column})" if self.within
             else f" (@{self.program_line}:{self.program_column})")
        if self.interval is None:
            return head
        lo, hi = self.interval
        return f"{head} in ({self.quantity(lo)}, {self.quantity(hi)})"

    def as_json(self) -> dict[str, object]:
        """Value, unit and interval as the program writes them; a number written in a unit
        other than SI also has ``si``: its value, unit and interval in SI."""
        out: dict[str, object] = {
            "hole": self.hole, "value": self.written(self.value), "text": self.text, "unit": self.unit,
            "file": self.file, "line": self.line, "column": self.column,
            "interval": None if self.interval is None else [finite_or_none(self.written(x)) for x in self.interval],
            "comparison": self.comparison, "feature": self.feature, "branch": self.branch,
            "program_line": self.program_line, "program_column": self.program_column, "within": self.within,
        }
        if self.shown is not None:
            out["si"] = {"value": self.value, "unit": unit_text(self.dim), "scale": self.scale,
                         "interval": None if self.interval is None else [finite_or_none(x) for x in self.interval]}
        return out


def finite_or_none(x: float) -> float | None:
    """A bound as JSON writes it: infinite bounds are null."""
    return x if math.isfinite(x) else None


def _short(x: float) -> str:
    if not math.isfinite(x):
        return "inf" if x > 0 else "-inf" if x < 0 else "nan"
    return f"{x:.4g}"


def _aligned(sketch: n.Expr, program: n.Expr) -> Iterator[tuple[n.Hole, n.Expr]]:
    """Each hole of ``sketch`` with the sub-tree of ``program`` that fills it."""
    if isinstance(sketch, n.Hole):
        yield sketch, program
        return
    if type(sketch) is not type(program):
        return  # not the same shape: no pairing (never for a synthesized program)
    for s, p in zip(n.children(sketch), n.children(program)):
        yield from _aligned(s, p)


def thresholds(
    program: n.AspFile,
    inputs: Mapping[str, Type],
    *,
    sketch: n.AspFile | None = None,
    sketch_name: str = "",
    program_name: str = "",
    intervals: Mapping[int, tuple[float, float]] | None = None,
    hole_dims: Mapping[n.HoleKey, Dim | None] | None = None,
    units: Mapping[str, Unit] | None = None,
) -> tuple[Threshold, ...]:
    """Every threshold of ``program`` (whose spans are places in the written text:
    parsed from it, or laid out by :func:`ldips.lang.pretty.layout`), with its
    unit, its hole in ``sketch`` and its interval (``intervals``: by the ``id``
    of the number's node in ``program``)."""
    if program.policy is None:
        return ()
    # The hole each number of the program filled, and the ?b each lies in.
    hole_of: dict[int, n.Hole] = {}
    within: dict[int, n.Hole] = {}
    if sketch is not None and sketch.policy is not None and \
            len(sketch.policy.branches) == len(program.policy.branches):
        for sb, pb in zip(sketch.policy.branches, program.policy.branches):
            for hole, filled in _aligned(sb.cond, pb.cond):
                threshold = kind_of(hole.kind).role is Role.THRESHOLD
                if threshold and literal_value(filled) is not None:
                    hole_of[id(filled)] = hole
                elif not threshold:
                    for node in n.walk(filled):
                        within[id(node)] = hole
    from ldips.lang.pretty import expr as pretty
    from ldips.lang.scaled import convert, shown, written_value

    scaled = units is not None and not all(u.is_si for u in units.values())

    def written(e: n.Expr) -> n.Expr:
        return convert(e, written_value, inputs, units) if scaled and units is not None else e

    found = []
    for c in comparisons(program.policy):
        unit = shown(c.feature, inputs, units) if scaled and units is not None else None
        filled_by = hole_of.get(id(c.number))
        outer = within.get(id(c.node))
        at = c.number.span
        name, named_at = (sketch_name, filled_by.span) if filled_by is not None else (program_name, at)
        found.append(Threshold(
            comparison=pretty(written(c.node)), feature=pretty(c.feature), op=c.op, value=c.value,
            dim=dim_of(c.feature, inputs, hole_dims), branch=c.branch, place=at,
            hole=None if filled_by is None else filled_by.text, file=name, line=named_at.line, column=named_at.column,
            interval=(intervals or {}).get(id(c.number)),
            within=None if outer is None else f"{outer.text}@{outer.span.line}:{outer.span.column}", node=c.number,
            shown=None if unit is None or unit.scale == 1.0 else unit,
        ))
    return tuple(found)


def annotate(text: str, found: Sequence[Threshold]) -> str:
    """``text`` with a trailing comment on each line that holds thresholds:
    ``if dist(p_r, p_b) < 0.2: Kick  # ?x@7:39 = 0.2 m in (0.1929 m, 0.2012 m)``.
    Comments do not change the program (it parses back to the same tree)."""
    by_line: dict[int, list[Threshold]] = {}
    for t in found:
        by_line.setdefault(t.program_line, []).append(t)
    lines = text.split("\n")
    for line, ts in by_line.items():
        if 1 <= line <= len(lines):
            body = lines[line - 1]
            note = "; ".join(t.render() for t in ts)
            lines[line - 1] = f"{body}  # {note}"
    return "\n".join(lines)
