"""A program made probabilistic: per-row transition probabilities between actions.

Takes: a hole-free policy, its actions, the rows' input columns, and one slope
per comparison of the policy (in reading order).
Returns: log P(next action j | running action i, state) as float64 (n, A, A).

Each comparison ``l < r`` holds with probability ``sigmoid(k (r - l) / s)``
(``>``: ``sigmoid(k (l - r) / s)``), ``s`` the spread of ``l - r`` over the rows (its median absolute deviation),
so the slope ``k`` is unitless and the same program reads the same at any
scale; ``&&`` multiplies, ``||`` is ``1 - (1 - p)(1 - q)``, ``!`` is ``1 - p``,
``start == A`` is exact (the running action is the HMM's state). Branches
fire first-to-last as in the program. A small share ``EPSILON`` of every row's
decision is spread over all actions, so a sequence the program forbids is
unlikely, not impossible (an early program is wrong somewhere).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ldips.lang import nodes as n
from ldips.lang.interp import Values, values

EPSILON = 0.01


@dataclass(frozen=True)
class Comparison:
    """A comparison of the program, its spread ``s`` over the rows and its margin ``l - r`` per row."""

    node: n.Compare
    spread: float
    margin: np.ndarray  # float64 (n,): l - r (nan where not finite)


def comparisons(policy: n.Policy, env: Values, rows: int, actions: tuple[str, ...]) -> list[Comparison]:
    """The policy's numeric comparisons in reading order, each with its margins."""
    out = []
    start = np.zeros(rows, dtype=np.int64)
    for cond in policy.conditions():
        for x in n.walk(cond):
            if isinstance(x, n.Compare) and x.op not in n.EQ_OPS:
                with np.errstate(all="ignore"):
                    m = values(x.left, env, start, actions) - values(x.right, env, start, actions)
                m = np.where(np.isfinite(m), m, np.nan)
                out.append(Comparison(x, _spread(m[np.isfinite(m)]), m))
    return out


def _spread(m: np.ndarray) -> float:
    """A robust scale of the margins (the median absolute deviation, as a normal's
    standard deviation): a feature such as ``d / sq(v)`` takes huge values where ``v``
    is near 0, and a standard deviation would make every slope too flat where it matters."""
    if m.size < 2:
        return 1.0
    mad = 1.4826 * float(np.median(np.abs(m - np.median(m))))
    if mad > 0:
        return mad
    std = float(np.std(m))
    return std if std > 0 else 1.0


def _sigmoid(x: np.ndarray) -> np.ndarray:
    with np.errstate(over="ignore"):
        return 1.0 / (1.0 + np.exp(-x))


def log_transitions(policy: n.Policy, actions: tuple[str, ...], env: Values, rows: int,
                    comps: Sequence[Comparison], slopes: Sequence[float]) -> np.ndarray:
    """float64 (n, A, A): log P(j | i, state) for every row."""
    a = len(actions)
    slope_of = {id(c.node): (c, k) for c, k in zip(comps, slopes)}

    def prob(e: n.Expr, running: int) -> np.ndarray:
        match e:
            case n.Compare(op=op, left=l, right=r) if op in n.EQ_OPS:
                assert isinstance(r, n.Name)
                eq = float(running == actions.index(r.name))
                return np.full(rows, eq if op == "==" else 1.0 - eq)
            case n.Compare(op=op):
                c, k = slope_of[id(e)]
                sign = 1.0 if op in (">", ">=") else -1.0
                p = _sigmoid(sign * k * c.margin / c.spread)
                return np.where(np.isnan(c.margin), 0.0, p)  # a non-finite side: false, as in the program
            case n.Logic(op="&&", left=l, right=r):
                return prob(l, running) * prob(r, running)
            case n.Logic(left=l, right=r):
                return 1.0 - (1.0 - prob(l, running)) * (1.0 - prob(r, running))
            case n.Not(operand=o):
                return 1.0 - prob(o, running)
            case n.BoolLit(value=v):
                return np.full(rows, float(v))
            case _:  # a bool input
                return np.asarray(values(e, env, np.full(rows, running, dtype=np.int64), actions), dtype=np.float64)

    out = np.zeros((rows, a, a))
    for i in range(a):
        left = np.ones(rows)  # probability that no earlier branch fired
        for b in policy.branches:
            p = prob(b.cond, i)
            out[:, i, actions.index(b.action)] += left * p
            left = left * (1.0 - p)
        out[:, i, actions.index(policy.default)] += left
    out = (1.0 - EPSILON) * out + EPSILON / a
    return np.log(out)
