"""The input domain of a verification: one range per input component, and where it came from.

Takes: a checked program (its header's ``in [lo, hi]`` ranges) and, optionally,
demonstrations whose observed bounds give the ranges the header leaves out
(``ldips verify --ranges-from DEMOS.csv [--widen F]``).
Returns: :class:`Domain`. A range declared in the header wins over an observed
one; an input with neither may take any finite value.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from ldips.lang.checker import Checked
from ldips.lang.domains import Interval
from ldips.lang.thresholds import unit_text
from ldips.lang.types import Num, Vec

if TYPE_CHECKING:
    from ldips.data.demos import Demos


@dataclass(frozen=True)
class Range:
    """The values an input may take: one interval per component (a vec has two)."""

    name: str
    components: tuple[Interval, ...]
    source: str  # "header" or the demonstrations' name with how they were widened


@dataclass(frozen=True)
class Domain:
    ranges: Mapping[str, Range] = field(default_factory=dict)

    def lines(self, checked: Checked) -> list[str]:
        """One line per input: ``p_b in [-5, 5] x [-3, 3] m (header)``; ``h_r: any value``."""
        out = []
        for name, typ in checked.header.inputs:
            r = self.ranges.get(name)
            unit = unit_text(typ.dim) if isinstance(typ, (Num, Vec)) else ""
            unit = "" if unit in ("1", "?", "") else f" {unit}"
            if r is None:
                out.append(f"{name}: {'true or false' if not isinstance(typ, (Num, Vec)) else 'any value'}")
            else:
                comps = r.components
                shown = comps[:1] if len(comps) == 2 and comps[0] == comps[1] else comps
                text = " x ".join(f"[{_short(i.lo)}, {_short(i.hi)}]" for i in shown)
                out.append(f"{name} in {text}{unit} ({r.source})")
        return out

    def as_json(self) -> list[dict[str, object]]:
        return [{"input": r.name, "source": r.source,
                 "intervals": [[_json(i.lo), _json(i.hi)] for i in r.components]} for r in self.ranges.values()]


def _short(x: float) -> str:
    return f"{x:.6g}"


def _json(x: float) -> float | str:
    return x if math.isfinite(x) else ("inf" if x > 0 else "-inf")


def domain_of(checked: Checked, demos: Demos | None = None, widen: float = 0.0) -> Domain:
    """The header's ranges, then the observed bounds of ``demos`` (each widened by
    ``widen`` times its span on both sides) for the inputs the header leaves open."""
    ranges: dict[str, Range] = {}
    units = checked.header.unit_of
    for d in checked.file.inputs:
        if d.domain is not None:
            # written in the declared unit (``num km/h in [0, 130]``); the program decides in SI
            s = units[d.name].scale if d.name in units else 1.0
            ranges[d.name] = Range(d.name, tuple(Interval(i.lo * s, i.hi * s) for i in d.domain), "header")
    if demos is not None:
        import numpy as np

        how = f"observed in {demos.name}" + (f", widened by {widen:g} of the span" if widen else "")
        for name, typ in checked.header.inputs:
            if name in ranges or not isinstance(typ, (Num, Vec)) or name not in demos.inputs:
                continue
            col = np.asarray(demos.inputs[name], dtype=np.float64).reshape(demos.n, -1)
            comps = []
            for k in range(col.shape[1]):
                v = col[:, k][np.isfinite(col[:, k])]
                if v.size == 0:
                    break
                lo, hi = float(v.min()), float(v.max())
                pad = widen * (hi - lo)
                comps.append(Interval(lo - pad, hi + pad))
            else:
                ranges[name] = Range(name, tuple(comps), how)
    return Domain(ranges)
