"""Thresholds rounded in the units they are written in (``speed > 50`` in km/h, not 50.4).

Takes: a synthesized policy (numbers in SI), its branch reports (each number's
:class:`~ldips.synth.l1.atoms.Fitted` record with its interval), the header
(declared units) and the demonstrations.
Returns: the policy and reports with each number compared with a feature in a
unit other than SI moved to the shortest decimal of that unit inside its
interval, wherever that decides every training row as before (checked on
all rows at once, one number at a time); SI programs are returned as they are.

The searches round in SI (:func:`ldips.synth.l1.solve.shortest_decimal`); a
threshold of 13.9 m/s prints as 50.04 km/h. Rounding again in the written
unit after the search keeps the searches unit-free.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import replace

import numpy as np

from ldips.data.demos import Demos
from ldips.lang import nodes as n
from ldips.lang.header import Header
from ldips.lang.holes import Role, kind_of
from ldips.lang.interp import decide_all
from ldips.lang.pretty import expr as pretty_expr
from ldips.lang.scaled import expr_written, shown
from ldips.lang.thresholds import comparisons
from ldips.synth.l1.atoms import Fitted
from ldips.synth.l1.solve import shortest_decimal
from ldips.synth.report import BranchReport, HoleFill, JointThresholds


def round_written(policy: n.Policy, reports: Sequence[BranchReport], header: Header,
                  demos: Demos) -> tuple[n.Policy, tuple[BranchReport, ...]]:
    """``policy`` and ``reports`` with thresholds in non-SI units rounded in those units."""
    units = header.unit_of
    if all(u.is_si for u in units.values()):
        return policy, tuple(reports)
    inputs = header.input_types
    feature = {id(c.number): c.feature for c in comparisons(policy)}
    base = decide_all(policy, header.actions, demos.inputs, demos.start)
    original = policy
    moved: dict[int, Fitted] = {}
    for f in (t for r in reports for t in r.thresholds):
        e = feature.get(id(f.node))
        unit = None if e is None else shown(e, inputs, units)
        if unit is None or unit.scale == 1.0 or f.interval is None or id(f.node) in moved:
            continue
        lo, hi = (float(x) for x in f.interval)
        if not (math.isfinite(lo) and math.isfinite(hi)):
            continue
        s = unit.scale
        value = shortest_decimal(lo / s, hi / s, f.value / s) * s
        if value == f.value or not lo < value < hi:
            continue
        node = replace(f.node, value=value)
        trial = n.substitute_policy(policy, {id(f.node): node})
        if np.array_equal(decide_all(trial, header.actions, demos.inputs, demos.start), base):
            policy = trial
            moved[id(f.node)] = replace(f, node=node)
    new = {k: f.node for k, f in moved.items()}
    return policy, tuple(_report(r, moved, functools.partial(_as_written, original, r, new=new, header=header))
                         for r in reports)


def _as_written(policy: n.Policy, r: BranchReport, text: str, *, new: Mapping[int, n.Number], header: Header) -> str:
    """A part of a report's branch that its search printed in SI (its condition, a ``?b``'s
    fill) with its numbers as written: found in the program branch by that text, its
    numbers moved and in their written units (``text`` itself if not found)."""
    index = r.program_branch
    if index is None or index >= len(policy.branches):
        return text
    for node in n.walk(policy.branches[index].cond):
        if pretty_expr(node) == text:
            return pretty_expr(expr_written(n.substitute(node, new), header))
    return text


def _report(r: BranchReport, moved: Mapping[int, Fitted], written: Callable[[str], str]) -> BranchReport:
    thresholds = tuple(moved.get(id(t.node), t) for t in r.thresholds)
    by_hole = {m.hole: m for m in moved.values() if m.hole is not None}
    fills = tuple((HoleFill.of(by_hole[f.key]) if f.key in by_hole else f)
                  if kind_of(f.key[0]).role is Role.THRESHOLD else replace(f, value=written(f.value)) for f in r.fills)
    out = replace(r, thresholds=thresholds, fills=fills)
    if isinstance(out, JointThresholds):
        return out
    return replace(out, condition=written(out.condition))
