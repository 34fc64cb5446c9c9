"""Atoms and thresholds (LDIPS-L1): conditions with ``?x`` holes as threshold problems, solved.

Takes: a condition (an expression whose ``?x`` holes are compared with
hole-free features) or a predicate shape (feature columns, a direction per
atom, a connective), the rows it decides, the value it should take on each
and a weight per row.
Returns: the condition with its thresholds filled and one :class:`Fitted`
per filled value (its node, feasible interval, the engine that found it,
the hole it fills and where that hole is written), or for a shape the
thresholds' values; the weighted number of rows decided as wanted. Writing
the program (:mod:`ldips.synth.report`) finds each number's place and
dimension from the tree.

The solving itself is :func:`ldips.synth.l1.solve.solve` (exact sort-based search
up to three atoms, Z3 or coordinate-wise exact updates beyond); this stage
turns conditions into its problems and its answers back into trees.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from ldips.errors import SynthesisError
from ldips.lang import nodes as n
from ldips.lang.holes import Role, stands_for
from ldips.lang.interp import values as eval_values
from ldips.lang.pretty import expr as pretty_expr
from ldips.lang.source import NO_SPAN, Span
from ldips.lang.thresholds import FLIP
from ldips.synth.l1.solve import And, Atom, AtomIs, Fixed, Formula, Not, Or, Problem, Solution, solve
from ldips.synth.options import Options

# -- what a filled threshold reports --------------------------------------------------------
@dataclass(frozen=True)
class Fitted:
    """A number synthesis wrote, with what synthesis knows of it.

    ``node`` is the number in the tree synthesis built (found there by
    identity when the program is written, :mod:`ldips.synth.report`);
    ``interval`` the values that decide the training rows alike; ``hole`` and
    ``span`` the sketch's hole it fills (a ``?x``) or lies in (the ``?b`` an
    L3 predicate fills) and where that hole is written; None and ``NO_SPAN``
    for a threshold of a policy written from the header alone.
    """

    node: n.Number = field(compare=False, repr=False)
    interval: tuple[float, float] | None
    engine: str
    hole: n.HoleKey | None = None
    span: Span = NO_SPAN

    @property
    def value(self) -> float:
        return self.node.value


# -- weights ------------------------------------------------------------------------------------
def class_weights(want: np.ndarray, balance: float) -> np.ndarray:
    """A weight per row, summing to the row count: a wanted row weighs
    ``(unwanted / wanted) ** balance`` times an unwanted one. 0 (or False):
    plain, every row alike; 1 (or True): balanced, each class half of the
    total; in between, rare rows count more without outweighing the rest."""
    w = np.ones(want.shape[0])
    pos, neg = int(want.sum()), int((~want).sum())
    if balance and pos and neg:
        w = np.where(want, (neg / pos) ** float(balance), 1.0)
        w *= len(want) / w.sum()
    return w


# -- conditions as threshold problems -------------------------------------------------------
def condition_formula(e: n.Expr, env: Mapping[str, np.ndarray], start: np.ndarray, actions: tuple[str, ...],
                      atoms: list[Atom]) -> Formula:
    """A condition as a :mod:`ldips.synth.l1.solve` formula: hole-free parts evaluated to
    boolean arrays, each comparison with a ``?x`` side an atom on that hole's
    key (appended to ``atoms``)."""
    if not n.holes(e):
        return Fixed(eval_values(e, env, start, actions))
    match e:
        case n.Logic(op=op, left=l, right=r):
            left, right = condition_formula(l, env, start, actions, atoms), condition_formula(r, env, start, actions, atoms)
            return And(left, right) if op == "&&" else Or(left, right)
        case n.Not(operand=o):
            return Not(condition_formula(o, env, start, actions, atoms))
        case n.Compare(op=op, left=l, right=r) if isinstance(r, n.Hole) or isinstance(l, n.Hole):
            side: n.Expr
            if stands_for(r, Role.THRESHOLD):
                feature, side, op2 = l, r, op
            else:
                feature, side, op2 = r, l, FLIP[op]
            assert isinstance(side, n.Hole)
            atoms.append(Atom(side.key, op2, eval_values(feature, env, start, actions)))
            return AtomIs(len(atoms) - 1)
    holes = n.holes(e)
    raise SynthesisError(f"cannot solve the thresholds of {pretty_expr(e)}", span=holes[0].span if holes else None)


def policy_problem(policy: n.Policy, actions: tuple[str, ...], demos, balanced: bool = False) -> Problem:  # noqa: ANN001
    """The threshold problem "the composed policy decides each row as
    demonstrated", over every ``?x`` of every branch (a named one shared by
    several branches is one unknown); the other holes must be filled already."""
    atoms: list[Atom] = []
    formulas = [condition_formula(b.cond, demos.inputs, demos.start, actions, atoms) for b in policy.branches]
    right = [Fixed(demos.next == actions.index(b.action)) for b in policy.branches]
    correct: Formula = Fixed(demos.next == actions.index(policy.default))
    for f, r in zip(reversed(formulas), reversed(right)):
        correct = Or(And(f, r), And(Not(f), correct))
    return Problem(correct, tuple(atoms), np.ones(demos.n, dtype=bool), action_weights(demos.next, balanced))


def action_weights(nexts: np.ndarray, balanced: bool) -> np.ndarray:
    """A weight per row (``nexts``: each row's demonstrated next action): 1, or with
    ``balanced`` such that every next action demonstrated weighs the same in total."""
    if not balanced or nexts.shape[0] == 0:
        return np.ones(nexts.shape[0])
    counts = np.bincount(nexts)
    return nexts.shape[0] / (np.count_nonzero(counts) * counts[nexts])


def condition_problem(cond: n.Expr, env, start, actions: tuple[str, ...], want: np.ndarray,  # noqa: ANN001
                      weight: np.ndarray) -> Problem:
    """"``cond`` takes the value ``want`` on each row", over its ``?x`` holes."""
    atoms: list[Atom] = []
    formula = condition_formula(cond, env, start, actions, atoms)
    return Problem(formula, tuple(atoms), want, weight)


def engine_for(options: Options) -> str:
    return "z3" if options.engine == "z3" else "auto"


@dataclass(frozen=True)
class Filled:
    """A condition with its thresholds filled."""

    cond: n.Expr
    thresholds: tuple[Fitted, ...]
    #: values of the named holes filled here, for later branches that share them
    named: Mapping[n.HoleKey, n.Expr]
    score: float
    notes: tuple[str, ...] = ()


def fill_from(solution: Solution, spans: Mapping[n.HoleKey, Span]) -> tuple[dict[n.HoleKey, n.Number], tuple[Fitted, ...]]:
    """Number nodes for a solution's values, and their records."""
    values = {k: n.Number(v) for k, v in solution.thresholds.items()}
    records = tuple(Fitted(node=values[k], interval=solution.intervals.get(k), engine=solution.engine, hole=k,
                           span=spans.get(k, NO_SPAN)) for k in solution.thresholds)
    return values, records


def hole_spans(e: n.Expr) -> dict[n.HoleKey, Span]:
    """Where each hole of ``e`` is first written."""
    out: dict[n.HoleKey, Span] = {}
    for h in n.holes(e):
        out.setdefault(h.key, h.span)
    return out


def solve_condition(cond: n.Expr, env, start, actions: tuple[str, ...], want: np.ndarray,  # noqa: ANN001
                    weight: np.ndarray, options: Options, timeout_ms: int | None = None) -> Filled:
    """Every ``?x`` of ``cond`` (its other holes filled already) at once;
    ``timeout_ms`` caps a Z3 call (default ``--solver-timeout``)."""
    problem = condition_problem(cond, env, start, actions, want, weight)
    sol = solve(problem, engine=engine_for(options), timeout_ms=timeout_ms or options.solver_timeout_ms)
    values, records = fill_from(sol, hole_spans(cond))
    filled = n.map_holes(cond, values)
    named = {k: v for k, v in values.items() if not k[1].startswith("#")}
    return Filled(filled, records, named, sol.score, sol.notes)
