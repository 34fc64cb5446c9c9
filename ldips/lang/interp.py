"""Evaluation: a hole-free policy over many states at once (numpy).

Takes: a checked program's policy and header, and states as column arrays
(``num`` (n,), ``vec`` (n, 2), ``bool`` (n,)) with ``start`` action codes.
One state is a table of one row.
Returns: next-action codes (int64 (n,)).

Semantics (ASP_LANGUAGE.md sections 3-4): IEEE doubles; a comparison in
which either side is NaN or infinite is false, so a division by zero never
makes a branch fire. Operators are computed by their implementations in
:mod:`ldips.lang.ops`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import assert_never

import numpy as np

from ldips.errors import LdipsError
from ldips.lang import nodes as n
from ldips.lang import ops
Values = Mapping[str, np.ndarray]


class HoleError(LdipsError, ValueError):
    """Evaluating a policy that still has holes (a programming error upstream: the
    commands evaluate only programs that :func:`ldips.lang.checker.require_program` passed)."""


# -- vectorised ------------------------------------------------------------------------
def values(e: n.Expr, env: Values, start: np.ndarray, actions: tuple[str, ...]) -> np.ndarray:
    """Value of ``e`` on every row: float64 (n,) or (n, 2), or bool (n,)."""
    rows = start.shape[0]
    match e:
        case n.Number(value=v):
            return np.full(rows, v, dtype=np.float64)
        case n.Name(name=name):
            return env[name]
        case n.BoolLit(value=v):
            return np.full(rows, v, dtype=bool)
        case n.Field(base=b, field=f):
            return apply(ops.FIELDS[f], [values(b, env, start, actions)])
        case n.Neg(operand=o):
            return -values(o, env, start, actions)
        case n.Not(operand=o):
            return ~values(o, env, start, actions)
        case n.Logic(op=op, left=l, right=r):
            lv, rv = values(l, env, start, actions), values(r, env, start, actions)
            return (lv & rv) if op == "&&" else (lv | rv)
        case n.Binary(op=op, left=l, right=r):
            return apply(ops.INFIX[op], [values(l, env, start, actions), values(r, env, start, actions)])
        case n.Call(func=f, args=args):
            return apply(ops.FUNCTIONS[f], [values(a, env, start, actions) for a in args])
        case n.Compare(op=op, left=l, right=r):
            if op in n.EQ_OPS:
                code = actions.index(r.name)  # type: ignore[union-attr]
                eq = start == code
                return eq if op == "==" else ~eq
            return compare(op, values(l, env, start, actions), values(r, env, start, actions))
        case n.Start() | n.Hole():
            raise HoleError(f"cannot evaluate {e!r} as a value")
        case _:
            assert_never(e)


def compare(op: str, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a op b``, false wherever either side is NaN or infinite."""
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(a) & np.isfinite(b)
        if op == "<":
            r = a < b
        elif op == ">":
            r = a > b
        elif op == "<=":
            r = a <= b
        else:
            r = a >= b
    return ok & r


def apply(op: ops.Op, args: list[np.ndarray]) -> np.ndarray:
    """``op`` on argument columns, IEEE semantics: no warnings for NaN, inf or division by zero."""
    with np.errstate(all="ignore"):
        return op.impl(np, *args)


def decide_all(policy: n.Policy, actions: tuple[str, ...], env: Values, start: np.ndarray) -> np.ndarray:
    """Next-action codes for every row: the first branch whose condition holds."""
    out = np.full(start.shape[0], actions.index(policy.default), dtype=np.int64)
    # Later branches first, so earlier ones overwrite: first match wins.
    for b in reversed(policy.branches):
        fire = values(b.cond, env, start, actions)
        out[fire] = actions.index(b.action)
    return out


# -- as a task's policy ----------------------------------------------------------------------
@dataclass(frozen=True)
class ProgramPolicy:
    """A program as a picklable :data:`ldips.envs.base.BatchPolicy`.

    ``task_actions`` is the task's action order; the program may list the same
    actions in another order (codes are translated both ways).
    """

    policy: n.Policy
    program_actions: tuple[str, ...]
    task_actions: tuple[str, ...]

    def __post_init__(self) -> None:
        missing = set(self.program_actions) ^ set(self.task_actions)
        if missing:
            raise ValueError(f"program and task actions differ: {sorted(missing)}")

    def __call__(self, start: np.ndarray, inputs: Values) -> np.ndarray:
        to_prog = np.array([self.program_actions.index(a) for a in self.task_actions], dtype=np.int64)
        to_task = np.array([self.task_actions.index(a) for a in self.program_actions], dtype=np.int64)
        codes = decide_all(self.policy, self.program_actions, inputs, to_prog[np.asarray(start, dtype=np.int64)])
        return to_task[codes]
