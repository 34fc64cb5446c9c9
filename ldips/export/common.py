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
from typing import TYPE_CHECKING

from ldips.lang import nodes as n
from ldips.lang.checker import Checked
from ldips.lang.ranges import unit_text
from ldips.lang.thresholds import Threshold, comparisons, thresholds
from ldips.lang.types import Num, Vec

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
        for _, cmp, num, other in comparisons(policy):
            forced = [decide_all(_replace_node(policy, cmp, n.BoolLit(v)), actions, demos.inputs, demos.start)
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
            out.append((lo, hi) if lo <= num.value <= hi else (num.value, num.value))
    return out


def _replace_node(policy: n.Policy, target: n.Expr, by: n.Expr) -> n.Policy:
    """``policy`` with the node ``target`` (by identity) replaced."""
    def sub(e: n.Expr) -> n.Expr:
        return by if e is target else n.map_children(e, sub)

    return replace(policy, branches=tuple(replace(b, cond=sub(b.cond)) for b in policy.branches))


def literal(x: float) -> str:
    """A double literal both languages read back exactly (``0.45``, ``1e-05``, ``-0.0``, ``3.0``)."""
    text = repr(float(x))
    return text if any(c in text for c in ".en") else text + ".0"


def unit_comment(f: Field) -> str:
    unit = f"[{f.unit}]" if f.unit else ("" if f.kind == "bool" else "[1]")
    return " ".join(x for x in (unit, f.doc) if x)


def by_name(fields: tuple[Field, ...]) -> Mapping[str, Field]:
    return {f.name: f for f in fields}
