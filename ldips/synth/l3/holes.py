"""The ``?b`` search (LDIPS-L3 on a sketch's condition): a predicate for each predicate hole.

Takes: a condition whose holes are ``?b`` (a ``?b`` fills a whole condition:
it mixes with no other kind), the rows reaching its branch and the run's
context.
Returns: :class:`~ldips.synth.fill.Searched`. Each ``?b`` in turn is
learned (:func:`ldips.synth.l3.predicates.learn`) on the rows where it
decides the condition — where the condition with it true and with it false
differ (the ``?b`` not filled yet counting as false) — towards the value
that makes the condition take its wanted one.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from ldips.lang import nodes as n
from ldips.lang.interp import values as eval_values
from ldips.lang.pretty import expr as pretty_expr
from ldips.synth.fill import Reaching, Searched
from ldips.synth.l1.atoms import Fitted
from ldips.synth.report import HoleFill

if TYPE_CHECKING:
    from ldips.synth.context import RunContext


def fill_predicates(cond: n.Expr, occurrences: list[n.Hole], rows: Reaching, ctx: RunContext) -> Searched:
    """A predicate per ``?b`` (L3), each on the rows where that hole decides the condition."""
    fills = []
    records: list[Fitted] = []
    named: dict[n.HoleKey, n.Expr] = {}
    tried = 0
    d = ctx.demos
    env, start, want, weight, reach_rows = rows.env, rows.start, rows.want, rows.weight, rows.rows
    first = {h.key: h for h in reversed(occurrences)}  # a named ?b used twice is one predicate
    for key in dict.fromkeys(h.key for h in occurrences):
        # The condition's value with this ?b true and false (the ?b holes
        # not filled yet count as false): where they differ, the ?b decides.
        others = n.map_holes(cond, {h.key: n.BoolLit(False) for h in n.holes(cond) if h.kind == "b" and h.key != key})
        t_true = eval_values(n.map_holes(others, {key: n.BoolLit(True)}), env, start, ctx.actions)
        t_false = eval_values(n.map_holes(others, {key: n.BoolLit(False)}), env, start, ctx.actions)
        live = t_true != t_false
        target = np.where(t_false & live, ~want, want)
        # The search works on whole-table rows; map the reaching rows back.
        full_rows = np.zeros(d.n, dtype=bool)
        full_rows[reach_rows[live]] = True
        full_target = np.zeros(d.n, dtype=bool)
        full_target[reach_rows] = target
        full_weight = np.zeros(d.n)
        full_weight[reach_rows] = weight
        c = ctx.candidates(full_rows, [(full_target, full_weight)])
        learned = ctx.learn(c, np.ones(c.count, dtype=bool), full_target[c.rows])
        found = learned.found(c)
        tried += found.tried
        pred = found.expr
        cond = n.map_holes(cond, {key: pred})
        if not key[1].startswith("#"):
            named[key] = pred
        span = first[key].span
        records += [replace(t, hole=key, span=span) for t in found.thresholds]
        fills.append(HoleFill(key, pretty_expr(pred), span, engine="L3"))
    got = eval_values(cond, env, start, ctx.actions)
    return Searched(cond, tuple(fills), tuple(records), named, float(weight[got == want].sum()), tried)
