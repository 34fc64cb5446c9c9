"""The thresholds of a written program, with their units and places.

Takes: a program's text as written (by ``ldips synth`` or ``ldips
repair``), its header's input types (for units), optionally the sketch it
was synthesized from (to name each threshold's hole and where it is) and
the intervals synthesis reported per hole.
Returns: :class:`Threshold` records in reading order, each with the
comparison, value, unit, the open interval of values that decide the
training rows the same, and two places: the hole's in the sketch
(``?x@7:39``) where there was one, and the number's in the written
program. :func:`annotate` writes them as trailing comments
(``synth --annotate``).

Holes are matched to numbers structurally: the written program is the
sketch with each hole replaced by a sub-tree (printing keeps the tree's
shape, ``parse(pretty(p)) == p``), so walking both trees side by side pairs
every hole with what filled it.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass

from ldips.lang import nodes as n
from ldips.lang.dims import Dim
from ldips.lang.ranges import dim_of, unit_text
from ldips.lang.types import Type


@dataclass(frozen=True)
class Threshold:
    """One number compared with a feature in a written program."""

    comparison: str  # as written in the program: "dist(p_r, p_b) < 0.2"
    feature: str  # the other side: "dist(p_r, p_b)"
    value: float
    text: str  # the number as printed
    unit: str  # "m", "m/s", "1" (dimensionless), "?" (unknown)
    branch: int  # 0-based branch index
    program_line: int  # where the number is in the written program
    program_column: int
    hole: str | None = None  # "?x", "?x_kick": the hole it fills; None (an L3 predicate, a repaired literal)
    file: str = ""  # the sketch (hole) the place below is in
    line: int = 0  # the hole's place in the sketch (or, without a hole, the program place)
    column: int = 0
    interval: tuple[float, float] | None = None
    within: str | None = None  # "?b@9:4" for a threshold inside a filled predicate hole

    @property
    def label(self) -> str:
        """``?x@7:39``; ``@10:34`` for a number that filled no hole of its own."""
        return f"{self.hole or self.within or ''}@{self.line}:{self.column}"

    def quantity(self, x: float | None = None) -> str:
        """A number with this threshold's unit: ``0.2 m`` (dimensionless: no unit)."""
        v = self.text if x is None else _short(x)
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
        return {
            "hole": self.hole, "value": self.value, "text": self.text, "unit": self.unit,
            "file": self.file, "line": self.line, "column": self.column,
            "interval": None if self.interval is None else [_json_float(x) for x in self.interval],
            "comparison": self.comparison, "feature": self.feature, "branch": self.branch,
            "program_line": self.program_line, "program_column": self.program_column, "within": self.within,
        }


def _json_float(x: float) -> float | None:
    return x if math.isfinite(x) else None


def _short(x: float) -> str:
    if not math.isfinite(x):
        return "inf" if x > 0 else "-inf" if x < 0 else "nan"
    return f"{x:.4g}"


@dataclass(frozen=True)
class Fill:
    """What synthesis reported about one filled hole (``ldips.synth.run.HoleFill``, by duck typing)."""

    hole: str
    value: str
    interval: tuple[float, float] | None
    branch: int | None  # the report's branch index; None: the fills of every branch at once


def comparisons(policy: n.Policy) -> Iterator[tuple[int, n.Compare, n.Number, n.Expr]]:
    """(branch, comparison, the number, the other side) for each threshold, in reading order."""
    for i, b in enumerate(policy.branches):
        for node in n.walk(b.cond):
            if isinstance(node, n.Compare) and node.op in n.CMP_OPS:
                for side, other in ((node.right, node.left), (node.left, node.right)):
                    num = _literal(side)
                    if num is not None and _literal(other) is None:
                        yield i, node, num, other
                        break


def _literal(e: n.Expr) -> n.Number | None:
    """A number, or a negated number (``-4`` parses as ``-(4)``), as one Number with its span."""
    if isinstance(e, n.Number):
        return e
    if isinstance(e, n.Neg) and isinstance(e.operand, n.Number):
        return n.Number(-e.operand.value, e.span)
    return None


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
    fills: Sequence[Fill] = (),
    hole_dims: Mapping[n.HoleKey, Dim | None] | None = None,
) -> tuple[Threshold, ...]:
    """Every threshold of ``program`` (parsed from the written text, so its spans
    are places in it), with its unit, hole and interval."""
    if program.policy is None:
        return ()
    # The hole each number of the program filled, and the ?b each lies in.
    hole_of: dict[int, n.Hole] = {}
    within: dict[int, n.Hole] = {}
    if sketch is not None and sketch.policy is not None and \
            len(sketch.policy.branches) == len(program.policy.branches):
        for sb, pb in zip(sketch.policy.branches, program.policy.branches):
            for hole, filled in _aligned(sb.cond, pb.cond):
                lit = _literal(filled)
                if hole.kind == "x" and lit is not None:
                    hole_of[id(filled)] = hole
                elif hole.kind in ("b", "e"):
                    for node in n.walk(filled):
                        within[id(node)] = hole
    from ldips.lang.pretty import expr as pretty

    found = []
    for branch, cmp, num, other in comparisons(program.policy):
        node = cmp.right if _literal(cmp.right) is not None and _literal(cmp.left) is None else cmp.left
        filled_by = hole_of.get(id(node))
        outer = within.get(id(cmp))
        dim = dim_of(other, inputs, hole_dims)
        place = (sketch_name, filled_by.span.line, filled_by.span.column) if filled_by is not None else \
            (program_name, num.span.line, num.span.column)
        found.append(Threshold(
            comparison=pretty(cmp), feature=pretty(other), value=num.value, text=_number_text(num.value),
            unit=unit_text(dim), branch=branch, program_line=num.span.line, program_column=num.span.column,
            hole=None if filled_by is None else filled_by.text, file=place[0], line=place[1], column=place[2],
            within=None if outer is None else f"{outer.text}@{outer.span.line}:{outer.span.column}",
        ))
    return tuple(_with_intervals(found, fills))


def _number_text(v: float) -> str:
    from ldips.lang.pretty import number

    return number(v)


def _with_intervals(found: list[Threshold], fills: Sequence[Fill]) -> list[Threshold]:
    """Attach each reported interval to the threshold it belongs to: the next
    unmatched threshold of that hole (in its branch first) whose value is the
    reported value. A fill that matches nothing is dropped, never misplaced."""
    from dataclasses import replace

    taken: set[int] = set()
    out = list(found)
    for f in fills:
        if f.interval is None or not f.hole.startswith("?x"):
            continue
        try:
            value = float(f.value)
        except ValueError:
            continue
        interval = (float(f.interval[0]), float(f.interval[1]))
        if f.hole != "?x":  # a named hole is one threshold wherever it occurs
            for i, t in enumerate(out):
                if t.hole == f.hole and t.value == value:
                    out[i] = replace(t, interval=interval)
            continue
        candidates = [i for i, t in enumerate(out) if i not in taken and t.hole == f.hole and t.value == value]
        same_branch = [i for i in candidates if out[i].branch == f.branch]
        if not (same_branch or candidates):
            continue
        pick = (same_branch or candidates)[0]
        taken.add(pick)
        out[pick] = replace(out[pick], interval=interval)
    return out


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
