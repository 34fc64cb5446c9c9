"""Positions measured from an arbitrary origin: features must not depend on where it is.

Takes: a header's typed inputs and the demonstrations' input columns; later,
feature expressions.
Returns: the *frame* of the demonstrations — the length inputs whose values
sit far from zero compared with how much they vary (positions along a road
whose origin lies a kilometre behind), which are then meaningful only
relative to each other — and, for a feature, whether it keeps its value when
every input of the frame moves by the same distance.

``rf_x - x`` (a gap) and ``(vx - rf_vx) / (rf_x - x)`` keep it; ``sq(rf_x)``
or ``x * vx`` do not: on the demonstrations they may fit, because the origin
happens to be where it is, but they mean nothing a physicist would name.
Inputs that vary about as much as their size (a distance to a stop line, a
position on a soccer field centred on the origin) are not a frame: their
zero means something.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ldips.lang import nodes as n
from ldips.lang.dims import LENGTH
from ldips.lang.header import Header
from ldips.lang.interp import values as eval_values
from ldips.lang.types import Num, Vec

#: An input is a position of a frame when its median distance from zero is this many times its spread.
FAR = 5.0
#: Rows a feature is evaluated on, shifted and not, to tell whether the frame's origin matters.
PROBE_ROWS = 64


def frame(header: Header, inputs: Mapping[str, np.ndarray]) -> tuple[str, ...]:
    """The length inputs (scalars and vectors) whose values lie far from zero
    relative to their interquartile range: positions from an arbitrary origin. Fewer
    than two: no frame (a lone input far from zero may be a meaningful quantity)."""
    found = []
    for name, typ in header.inputs:
        if not isinstance(typ, (Num, Vec)) or typ.dim != LENGTH or name not in inputs:
            continue
        v = np.asarray(inputs[name], dtype=np.float64).reshape(len(inputs[name]), -1)
        far = True
        for col in v.T:
            col = col[np.isfinite(col)]
            if col.size < 4:
                far = False
                break
            q25, q50, q75 = np.percentile(col, [25, 50, 75])
            if not abs(q50) > FAR * max(q75 - q25, 1e-12):
                far = False
                break
        if far:
            found.append(name)
    return tuple(found) if len(found) >= 2 else ()


def probe(inputs: Mapping[str, np.ndarray], names: tuple[str, ...], rows: np.ndarray) -> tuple[dict, dict]:
    """(the inputs on a few rows, the same with every input of the frame moved): what
    :func:`invariant` compares. The move is ten times the frame's largest spread."""
    take = rows[np.linspace(0, len(rows) - 1, min(PROBE_ROWS, len(rows))).astype(np.int64)] if len(rows) else rows
    base = {k: np.asarray(v)[take] for k, v in inputs.items()}
    spread = max(float(np.ptp(np.asarray(base[k], dtype=np.float64))) for k in names) if names else 0.0
    shift = 10.0 * max(spread, 1.0)
    moved = dict(base)
    for k in names:
        moved[k] = np.asarray(base[k], dtype=np.float64) + shift
    return base, moved


def invariant(e: n.Expr, base: Mapping[str, np.ndarray], moved: Mapping[str, np.ndarray]) -> bool:
    """Whether ``e`` takes the same values (to rounding) with the frame moved."""
    rows = len(next(iter(base.values())))
    start = np.zeros(rows, dtype=np.int64)
    with np.errstate(all="ignore"):
        a = np.asarray(eval_values(e, base, start, ()), dtype=np.float64)
        b = np.asarray(eval_values(e, moved, start, ()), dtype=np.float64)
    ok = np.isfinite(a) & np.isfinite(b)
    if not ok.any():
        return True
    scale = np.maximum(np.abs(a[ok]), 1.0)
    return bool(np.all(np.abs(a[ok] - b[ok]) <= 1e-6 * scale) and np.array_equal(np.isfinite(a), np.isfinite(b)))
