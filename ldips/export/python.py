"""A program as one Python module (standard library only): ``decide(inputs, start) -> Action``.

Takes: a :class:`~ldips.export.common.Program`.
Returns: the module's text. The operators are written out as small functions
computing what the evaluator computes, in the same order of IEEE operations
(``norm(v)`` is ``sqrt(v.x*v.x + v.y*v.y)``, not ``hypot``), with numpy's
answers where Python would raise: ``x / 0`` is ``+-inf`` (``0 / 0``: NaN),
``sqrt`` of a negative number and ``sin``/``cos`` of an infinity are NaN.
"""

from __future__ import annotations

import keyword
from collections.abc import Mapping

from ldips.export.common import Program, Renderer, Syntax, unit_comment
from ldips.lang.types import Type

#: Names an exported identifier may not take (suffixed with ``_``).
RESERVED = frozenset(keyword.kwlist) | frozenset(["math", "enum", "dataclass", "Action", "Inputs", "decide",
                                                 "inputs", "start"])

_HELPERS = '''
def _finite(a: float) -> bool:
    return math.isfinite(a)


def _lt(a: float, b: float) -> bool:
    return math.isfinite(a) and math.isfinite(b) and a < b


def _gt(a: float, b: float) -> bool:
    return math.isfinite(a) and math.isfinite(b) and a > b


def _le(a: float, b: float) -> bool:
    return math.isfinite(a) and math.isfinite(b) and a <= b


def _ge(a: float, b: float) -> bool:
    return math.isfinite(a) and math.isfinite(b) and a >= b


def _div(a: float, b: float) -> float:
    """a / b in IEEE arithmetic: x / 0 is +-inf, 0 / 0 and nan / 0 are NaN."""
    try:
        return a / b
    except ZeroDivisionError:
        if a != a or a == 0.0:
            return math.nan
        return math.copysign(math.inf, a) * math.copysign(1.0, b)


def _sq(a: float) -> float:
    return a * a


def _sqrt(a: float) -> float:
    return math.sqrt(a) if a >= 0.0 or a != a else math.nan


def _sin(a: float) -> float:
    return math.sin(a) if math.isfinite(a) else math.nan


def _cos(a: float) -> float:
    return math.cos(a) if math.isfinite(a) else math.nan


def _norm(v: tuple[float, float]) -> float:
    return _sqrt(v[0] * v[0] + v[1] * v[1])


def _dist(u: tuple[float, float], v: tuple[float, float]) -> float:
    dx = u[0] - v[0]
    dy = u[1] - v[1]
    return _sqrt(dx * dx + dy * dy)


def _dot(u: tuple[float, float], v: tuple[float, float]) -> float:
    return u[0] * v[0] + u[1] * v[1]


def _cross(u: tuple[float, float], v: tuple[float, float]) -> float:
    return u[0] * v[1] - u[1] * v[0]


def _angle(v: tuple[float, float]) -> float:
    return math.atan2(v[1], v[0])


def _add(u: tuple[float, float], v: tuple[float, float]) -> tuple[float, float]:
    return (u[0] + v[0], u[1] + v[1])


def _sub(u: tuple[float, float], v: tuple[float, float]) -> tuple[float, float]:
    return (u[0] - v[0], u[1] - v[1])


def _neg(v: tuple[float, float]) -> tuple[float, float]:
    return (-v[0], -v[1])


def _scale(k: float, v: tuple[float, float]) -> tuple[float, float]:
    return (k * v[0], k * v[1])


def _scale_r(v: tuple[float, float], k: float) -> tuple[float, float]:
    return (v[0] * k, v[1] * k)


def _vdiv(v: tuple[float, float], k: float) -> tuple[float, float]:
    return (_div(v[0], k), _div(v[1], k))
'''

SYNTAX = Syntax(
    inputs="inputs.{}", action="Action.{}", component=("{}[0]", "{}[1]"), true="True", false="False",
    not_="(not {})", and_="and", or_="or",
    calls={"<": "_lt", ">": "_gt", "<=": "_le", ">=": "_ge", "div": "_div", "vdiv": "_vdiv", "vadd": "_add",
           "vsub": "_sub", "vneg": "_neg", "scale": "_scale", "scale_r": "_scale_r", "norm": "_norm",
           "dist": "_dist", "dot": "_dot", "cross": "_cross", "angle": "_angle", "sqrt": "_sqrt", "sin": "_sin",
           "cos": "_cos", "abs": "abs", "sq": "_sq"},
)


def render(program: Program, types: Mapping[str, Type]) -> str:
    """The module's text; ``types``: the header's input types."""
    doc = "\n".join(program.header_lines("python")).replace("\\", "\\\\").replace('"""', '\\"\\"\\"')
    out = [f'"""{doc}\n"""', "", "from __future__ import annotations", "", "import enum", "import math",
           "from dataclasses import dataclass", "", "", "class Action(enum.IntEnum):",
           '    """The actions, in the order of the program\'s `actions` line."""', ""]
    out += [f"    {ident} = {i}" for i, (_, ident) in enumerate(program.actions)]
    out += ["", "", "@dataclass(frozen=True, slots=True)", "class Inputs:",
            '    """The state the policy reads (units in the comments; vectors are (x, y))."""', ""]
    for f in program.fields:
        typ = {"vec": "tuple[float, float]", "num": "float", "bool": "bool"}[f.kind]
        comment = unit_comment(f)
        out.append(f"    {f.ident}: {typ}" + (f"  # {comment}" if comment else ""))
    if not program.fields:
        out.append("    pass")
    out += ["", _HELPERS.strip("\n"), "", "",
            "def decide(inputs: Inputs, start: Action) -> Action:",
            '    """The action to take next in state ``inputs`` while executing ``start``."""']
    r = Renderer(program, types, SYNTAX)
    for b in program.policy.branches:
        out += [f"    if {r.cond(b.cond)}:", f"        return Action.{program.action(b.action)}"]
    out.append(f"    return Action.{program.action(program.policy.default)}")
    out += ["", "", _main(program)]
    return "\n".join(out) + "\n"


def _main(program: Program) -> str:
    """``python THIS.py < DEMOS.csv``: the action decided on every row of a demonstration CSV."""
    reads = []
    for f in program.fields:
        if f.kind == "vec":
            reads.append(f"{f.ident}=(float(row[col['{f.name}.x']]), float(row[col['{f.name}.y']])),")
        elif f.kind == "num":
            reads.append(f"{f.ident}=float(row[col['{f.name}']]),")
        else:
            reads.append(f"{f.ident}=row[col['{f.name}']] in ('true', '1'),")
    body = "\n".join(f"            {r}" for r in reads)
    return f'''def _main() -> None:
    """Print the action decided on each row of a demonstration CSV read on standard input
    (ldips's format: a header row naming `start` and each input's columns; units in brackets ignored)."""
    import csv
    import sys

    rows = csv.reader(sys.stdin)
    head = next(rows)
    col = {{name.split("[")[0]: i for i, name in enumerate(head)}}
    for row in rows:
        if not row:
            continue
        inputs = Inputs(
{body}
        )
        print(decide(inputs, Action[row[col["start"]]]).name)


if __name__ == "__main__":
    _main()'''
