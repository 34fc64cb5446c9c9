"""What every exported file says: the header comment, safe names, the thresholds with their intervals.

Takes: a checked program, its source text and name, optionally demonstrations.
Returns: :class:`Program` (the parts a language renderer needs) from :func:`prepare`.

A threshold's interval is the open range of values it could take, the
others fixed, and decide every demonstrated row as the program does: the
rows where forcing its comparison true or false changes the decision bound it
on either side by their feature values (the same notion as synthesis's
``?x@7:39 = 0.2 m in (0.193 m, 0.201 m)``).
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, assert_never

from ldips.lang import nodes as n
from ldips.lang.checker import Checked
from ldips.lang.thresholds import Threshold, comparisons, thresholds, unit_text
from ldips.lang.types import Num, Type, Vec

if TYPE_CHECKING:
    from ldips.data.demos import Demos


@dataclass(frozen=True)
class Field:
    """One input of the record: its name in the language, in the exported code, kind, unit, comment."""

    name: str
    ident: str
    kind: str  # "num" | "vec" | "bool"
    unit: str  # "m/s"; "" for bool and dimensionless
    doc: str


@dataclass(frozen=True)
class Program:
    """A program ready to be written in another language."""

    name: str  # the program's file name as given
    source: str
    policy: n.Policy
    actions: tuple[tuple[str, str], ...]  # (name in the language, identifier)
    fields: tuple[Field, ...]
    thresholds: tuple[Threshold, ...]
    intervals_from: str | None  # the demonstrations the intervals were computed on

    def action(self, name: str) -> str:
        return dict(self.actions)[name]

    def field(self, name: str) -> Field:
        return next(f for f in self.fields if f.name == name)

    def header_lines(self, language: str) -> list[str]:
        """The comment at the top of the file, as plain lines."""
        lines = [f"Action-selection policy {self.name}, exported by `ldips export --lang {language}`.",
                 "Generated code: edit the .asp program and export again.",
                 "",
                 "decide(inputs, start) returns the action the program chooses in this state while",
                 "executing `start`, exactly as `ldips eval` decides: IEEE doubles; a comparison with",
                 "a NaN or infinite side is false (a division by zero never makes a branch fire).",
                 "", "Thresholds (the number, the feature it is compared with, its unit):"]
        if not self.thresholds:
            lines.append("  (none)")
        for t in self.thresholds:
            unit = "" if t.unit in ("1", "?") else f" {t.unit}"
            where = f"line {t.program_line}, column {t.program_column}"
            if t.interval is not None:
                lo, hi = t.interval
                span = f"any value in ({_q(lo, unit)}, {_q(hi, unit)}) decides {self.intervals_from} alike"
            else:
                span = "interval: not computed (export --demos DEMOS.csv)"
            lines.append(f"  {t.comparison}{unit}   [{where}]   {span}")
        lines += ["", f"Source ({self.name}):"]
        lines += [f"  {ln}" if ln else "" for ln in self.source.rstrip("\n").split("\n")]
        return lines


def _q(x: float, unit: str) -> str:
    if not math.isfinite(x):
        return "-inf" if x < 0 else "inf"
    return f"{x:.6g}{unit}"


def safe_identifier(name: str, reserved: frozenset[str]) -> str:
    """``name`` unless the target language reserves it (``class`` -> ``class_``)."""
    return name + "_" if name in reserved or name.startswith("__") else name


def prepare(checked: Checked, name: str, source: str, reserved: frozenset[str],
            demos: Demos | None = None) -> Program:
    """The parts of ``checked`` a renderer writes, identifiers made safe for a
    language that reserves ``reserved``; thresholds with intervals on ``demos``."""
    policy = checked.file.policy
    assert policy is not None, "export takes programs"
    docs = _input_docs(checked, source)
    fields = []
    for iname, typ in checked.header.inputs:
        kind = "vec" if isinstance(typ, Vec) else "num" if isinstance(typ, Num) else "bool"
        unit = unit_text(typ.dim) if isinstance(typ, (Num, Vec)) else ""
        fields.append(Field(iname, safe_identifier(iname, reserved), kind, "" if unit in ("1", "?") else unit,
                            docs.get(iname, "")))
    found = thresholds(checked.file, checked.header.input_types)
    if demos is not None:
        found = tuple(replace(t, interval=iv) for t, iv in zip(found, intervals(checked, demos)))
    return Program(name, source, policy, tuple((a, safe_identifier(a, reserved)) for a in checked.header.actions),
                   tuple(fields), found, None if demos is None else demos.name)


def _input_docs(checked: Checked, source: str) -> dict[str, str]:
    """The comment after each ``input`` declaration (``# robot position``)."""
    lines = source.split("\n")
    out = {}
    for d in checked.file.inputs:
        line = d.span.line
        if 1 <= line <= len(lines):
            m = re.search(r"#\s*(.*?)\s*$", lines[line - 1])
            if m and m.group(1):
                out[d.name] = m.group(1)
    return out


def intervals(checked: Checked, demos: Demos) -> list[tuple[float, float]]:
    """For each threshold (in :func:`ldips.lang.thresholds.comparisons` order), the open
    interval of values that decide every row of ``demos`` as the program does."""
    import numpy as np

    from ldips.lang.interp import decide_all, values

    policy = checked.file.policy
    assert policy is not None
    actions = checked.header.actions
    out = []
    with np.errstate(all="ignore"):
        for c in comparisons(policy):
            cmp, other, value = c.node, c.feature, c.value
            forced = [decide_all(n.substitute_policy(policy, {id(cmp): n.BoolLit(v)}), actions, demos.inputs, demos.start)
                      for v in (True, False)]
            sensitive = forced[0] != forced[1]
            f = np.asarray(values(other, demos.inputs, demos.start, actions), dtype=np.float64)
            sensitive &= np.isfinite(f)
            truth = np.asarray(values(cmp, demos.inputs, demos.start, actions), dtype=bool)
            # Written as `feature OP t`; a number on the left (`t OP feature`) mirrors the operator.
            op = cmp.op if cmp.right is not other else {"<": ">", ">": "<", "<=": ">=", ">=": "<="}[cmp.op]
            below = op in ("<", "<=")  # true means feature below t
            side_true, side_false = f[sensitive & truth], f[sensitive & ~truth]
            if below:  # t must stay above the true rows' features and not above the false ones'
                lo = float(side_true.max()) if side_true.size else -math.inf
                hi = float(side_false.min()) if side_false.size else math.inf
            else:
                lo = float(side_false.max()) if side_false.size else -math.inf
                hi = float(side_true.min()) if side_true.size else math.inf
            out.append((lo, hi) if lo <= value <= hi else (value, value))
    return out


def literal(x: float) -> str:
    """A double literal both languages read back exactly (``0.45``, ``1e-05``, ``-0.0``, ``3.0``)."""
    text = repr(float(x))
    return text if any(c in text for c in ".en") else text + ".0"


def unit_comment(f: Field) -> str:
    unit = f"[{f.unit}]" if f.unit else ("" if f.kind == "bool" else "[1]")
    return " ".join(x for x in (unit, f.doc) if x)


def by_name(fields: tuple[Field, ...]) -> Mapping[str, Field]:
    return {f.name: f for f in fields}


# -- expressions in a target language --------------------------------------------------------------
@dataclass(frozen=True)
class Syntax:
    """How a target language writes the program's expressions: the helper each
    operator calls (written out in the file's preamble), and its own words."""

    inputs: str  # how an input is reached: "inputs.{}" / "in.{}"
    action: str  # an action constant: "Action.{}" / "Action::{}"
    component: tuple[str, str]  # v.x, v.y: "{}[0]" / "{}.x"
    true: str
    false: str
    not_: str  # "(not {})" / "!{}"
    and_: str
    or_: str
    #: the function each operator calls: the functions (``norm``), the comparisons (``<``), and
    #: div, vdiv (IEEE division), vadd, vsub, vneg, scale, scale_r (vector arithmetic)
    calls: Mapping[str, str]
    neg: str = "(-{})"


class Renderer:
    """A program's conditions and expressions as text of the language ``syntax`` describes."""

    def __init__(self, program: Program, types: Mapping[str, Type], syntax: Syntax) -> None:
        self.p = program
        self.types = types
        self.s = syntax

    def kind(self, e: n.Expr) -> str:
        from ldips.lang.ranges import kind_of

        return kind_of(e, self.types)

    def call(self, helper: str, *args: str) -> str:
        return f"{self.s.calls[helper]}({', '.join(args)})"

    def expr(self, e: n.Expr) -> str:
        match e:
            case n.Number(value=v):
                text = literal(v)
                return f"({text})" if text.startswith("-") else text
            case n.Name(name=name):
                return self.s.inputs.format(self.p.field(name).ident)
            case n.Field(base=base, field=f):
                return self.s.component[0 if f == "x" else 1].format(self.expr(base))
            case n.Neg(operand=o):
                return self.call("vneg", self.expr(o)) if self.kind(o) == "vec" else self.s.neg.format(self.expr(o))
            case n.Binary(op=op, left=l, right=r):
                a, b, ka, kb = self.expr(l), self.expr(r), self.kind(l), self.kind(r)
                if op == "/":
                    return self.call("vdiv" if ka == "vec" else "div", a, b)
                if ka == "vec" and kb == "vec":
                    return self.call("vadd" if op == "+" else "vsub", a, b)
                if op == "*" and ka == "vec":
                    return self.call("scale_r", a, b)
                if op == "*" and kb == "vec":
                    return self.call("scale", a, b)
                return f"({a} {op} {b})"
            case n.Call(func=f, args=args):
                return self.call(f, *(self.expr(a) for a in args))
            case n.Start() | n.BoolLit() | n.Not() | n.Logic() | n.Compare() | n.Hole():
                raise ValueError(f"not an expression: {e!r}")
            case _:
                assert_never(e)

    def cond(self, e: n.Expr) -> str:
        match e:
            case n.BoolLit(value=v):
                return self.s.true if v else self.s.false
            case n.Name(name=name):
                return self.s.inputs.format(self.p.field(name).ident)
            case n.Not(operand=o):
                return self.s.not_.format(self.cond(o))
            case n.Logic(op=op, left=l, right=r):
                return f"({self.cond(l)} {self.s.and_ if op == '&&' else self.s.or_} {self.cond(r)})"
            case n.Compare(op=op, left=l, right=r) if op in n.EQ_OPS:
                assert isinstance(r, n.Name)
                return f"(start {op} {self.s.action.format(self.p.action(r.name))})"
            case n.Compare(op=op, left=l, right=r):
                return self.call(op, self.expr(l), self.expr(r))
            case n.Number() | n.Start() | n.Field() | n.Neg() | n.Binary() | n.Call() | n.Hole():
                raise ValueError(f"not a condition: {e!r}")
            case _:
                assert_never(e)
