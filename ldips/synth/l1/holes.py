"""The ``?x`` search (LDIPS-L1 on a sketch's condition): every threshold of a condition at once.

Takes: a condition whose only holes left are ``?x`` (its ``?e`` filled by the
caller, :mod:`ldips.synth.l2.holes`), the rows reaching its branch and the
run's context.
Returns: :class:`~ldips.synth.fill.Searched` — the condition with its
thresholds, one fill per ``?x``, their records; one threshold problem
(:func:`ldips.synth.l1.atoms.solve_condition`), its notes reported as W501.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from ldips.lang import nodes as n
from ldips.synth.fill import Reaching, Searched
from ldips.synth.l1.atoms import Filled, Fitted, solve_condition
from ldips.synth.report import HoleFill

if TYPE_CHECKING:
    from ldips.synth.context import RunContext


def fill_thresholds(cond: n.Expr, occurrences: list[n.Hole], rows: Reaching, ctx: RunContext) -> Searched:
    """Every ``?x`` of ``cond`` at once: one threshold problem."""
    f = solve_thresholds(cond, rows, ctx)
    return Searched(f.cond, threshold_fills(f.thresholds), f.thresholds, f.named, f.score, 1)


def solve_thresholds(cond: n.Expr, rows: Reaching, ctx: RunContext) -> Filled:
    """The ``?x`` of ``cond`` solved on ``rows`` (timed as L1; solver notes become W501)."""
    with ctx.budget.layer("L1"):
        f = solve_condition(cond, rows.env, rows.start, ctx.actions, rows.want, rows.weight, ctx.options,
                            ctx.budget.solver_ms(ctx.options.solver_timeout_ms))
    for note in f.notes:
        ctx.diags.add("W501", ctx.demos.name, message=note)
    return f


def threshold_fills(records: tuple[Fitted, ...]) -> tuple[HoleFill, ...]:
    """The fills of the ``?x`` holes among ``records``."""
    return tuple(HoleFill.of(t) for t in records if t.hole is not None)
