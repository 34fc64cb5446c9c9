"""Thresholds (LDIPS-L1): choose values for ``?x`` holes from labelled rows.

Takes: a :class:`Problem` — a condition as a boolean formula over atoms
``feature op ?x`` (feature values known on every row) and hole-free parts
(already evaluated to boolean arrays), the value the condition should take
on each row, and a weight per row (multiplicity, optional class balance).
Returns: :class:`Solution` — a value and a feasible interval per hole, the
weighted number of rows decided as wanted, and which engine found it.

Engines:

* exact sort-based search (no solver) when the rows that depend on the
  atoms see a conjunction or a disjunction of up to three atoms with
  distinct holes — the common shape, vectorised over all candidate cut
  points;
* Z3 ``Optimize`` (MaxSMT, exact rationals, per-call timeout) for anything
  else, e.g. a named hole shared by several comparisons;
* exact coordinate-wise search as the fallback when Z3 times out.

Every solution is then centred: each threshold moves to the middle of the
interval in which no training decision changes (max margin), and is
printed as the shortest decimal inside that interval.
"""

from __future__ import annotations

import math
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any, assert_never

import numpy as np

from ldips.lang.nodes import HoleKey
from ldips.synth.l1.cuts import allowed_cuts


# -- problems --------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Atom:
    """``values op ?x`` on every row; false wherever the value is not finite."""

    hole: HoleKey
    op: str  # "<" | ">" | "<=" | ">="
    values: np.ndarray

    def truth(self, x: float) -> np.ndarray:
        v = self.values
        with np.errstate(invalid="ignore"):
            if self.op == "<":
                r = v < x
            elif self.op == "<=":
                r = v <= x
            elif self.op == ">":
                r = v > x
            else:
                r = v >= x
        return r & np.isfinite(v)

    @property
    def upper(self) -> bool:
        """True for ``v < x`` / ``v <= x``: the atom holds below the threshold."""
        return self.op in ("<", "<=")


# -- formulas: a condition over atoms, its hole-free parts already evaluated -----------------
@dataclass(frozen=True)
class AtomIs:
    """The truth of atom ``index`` of the problem."""

    index: int


@dataclass(frozen=True, eq=False)
class Fixed:
    """A part without holes: its value on every row (bool)."""

    values: np.ndarray


@dataclass(frozen=True)
class Not:
    operand: Formula


@dataclass(frozen=True)
class And:
    left: Formula
    right: Formula


@dataclass(frozen=True)
class Or:
    left: Formula
    right: Formula


Formula = AtomIs | Fixed | Not | And | Or


def evaluate(formula: Formula, atoms: Sequence[np.ndarray]) -> np.ndarray:
    """Value of the formula given each atom's truth on every row."""
    match formula:
        case AtomIs(index=i):
            return atoms[i]
        case Fixed(values=v):
            return v
        case Not(operand=o):
            return ~evaluate(o, atoms)
        case And(left=l, right=r):
            return evaluate(l, atoms) & evaluate(r, atoms)
        case Or(left=l, right=r):
            return evaluate(l, atoms) | evaluate(r, atoms)
        case _:
            assert_never(formula)


@dataclass(frozen=True, eq=False)
class Problem:
    formula: Formula
    atoms: tuple[Atom, ...]
    want: np.ndarray  # bool (rows,): the value the condition should take
    weight: np.ndarray  # float (rows,)

    @property
    def holes(self) -> list[HoleKey]:
        return list(dict.fromkeys(a.hole for a in self.atoms))

    def score(self, thresholds: dict[HoleKey, float]) -> float:
        truth = [a.truth(thresholds[a.hole]) for a in self.atoms]
        got = evaluate(self.formula, truth)
        return float(self.weight[got == self.want].sum())


@dataclass(frozen=True)
class Solution:
    thresholds: dict[HoleKey, float]
    intervals: dict[HoleKey, tuple[float, float]]
    score: float  # weighted rows decided as wanted
    total: float  # weight of all rows
    engine: str  # "exact" | "z3" | "z3-timeout" | "coordinate" | "none"
    optimal: bool = True
    notes: tuple[str, ...] = field(default=())

    @property
    def accuracy(self) -> float:
        return self.score / self.total if self.total else 1.0


# -- the entry point -----------------------------------------------------------------------
def solve(problem: Problem, *, engine: str = "auto", timeout_ms: int = 10_000, round_values: bool = True,
          centred: bool = True, start: dict[HoleKey, float] | None = None) -> Solution:
    """Best thresholds for ``problem``. ``engine``: auto (exact search where it
    applies, else Z3) | exact | z3 | fast (exact search, else coordinate-wise
    exact updates from ``start``, the thresholds so far, when given).

    ``centred=False`` skips the max-margin step (for searches that only need
    the decisions a solution makes, not its printed values)."""
    total = float(problem.weight.sum())
    if not problem.atoms:
        got = evaluate(problem.formula, [])
        return Solution({}, {}, float(problem.weight[got == problem.want].sum()), total, "none")
    result = None
    notes: list[str] = []
    if engine in ("auto", "exact", "fast"):
        result = _exact(problem)
        if result is None and engine == "exact":
            raise ValueError("the exact engine does not handle this condition's shape")
    engine_used = "exact"
    optimal = True
    if result is None and engine == "fast":
        result, engine_used, optimal = _coordinate(problem, start=start), "coordinate", False
    if result is None:
        result, engine_used, optimal = _z3(problem, timeout_ms)
        if not optimal:
            # Timed out: keep the better of Z3's last model and a coordinate-wise search.
            local = _coordinate(problem, start=result)
            if result is None or problem.score(local) >= problem.score(result):
                result, engine_used = local, "coordinate"
            notes.append(f"z3 did not finish within {timeout_ms} ms (raise --solver-timeout); "
                         f"the thresholds are the best found, not proven optimal")
    if not centred:
        return Solution(result, {}, problem.score(result), total, engine_used, optimal, tuple(notes))
    thresholds, intervals = centre(problem, result, round_values=round_values)
    if problem.score(thresholds) < problem.score(result) - 1e-9:
        # Centring moves one hole at a time; where holes interact (a hole in
        # several atoms) that can lose a row. Keep the solver's values then.
        thresholds, intervals = dict(result), {h: (result[h], result[h]) for h in result}
    return Solution(thresholds, intervals, problem.score(thresholds), total, engine_used, optimal, tuple(notes))


# -- exact search ----------------------------------------------------------------------------
def _truth_tables(problem: Problem) -> list[np.ndarray]:
    k = len(problem.atoms)
    rows = problem.want.shape[0]
    tables = []
    for bits in range(2 ** k):
        assign = [np.full(rows, bool(bits >> i & 1)) for i in range(k)]
        tables.append(evaluate(problem.formula, assign))
    return tables


def _exact(problem: Problem) -> dict[HoleKey, float] | None:
    atoms = problem.atoms
    k = len(atoms)
    if k > 3 or len({a.hole for a in atoms}) != k:
        return None
    tables = _truth_tables(problem)
    stack = np.stack(tables)  # (2^k, rows)
    fixed = stack.all(axis=0) | ~stack.any(axis=0)
    live = ~fixed
    full = 2 ** k - 1
    # Rows that depend on the atoms must all see one shape.
    is_and = (stack[full] & ~stack[:full].any(axis=0))
    is_or = (~stack[0] & stack[1:].all(axis=0))
    want, weight = problem.want, problem.weight
    if k == 1 and np.all(~live | is_and | (~stack[1] & stack[0])):
        # single atom, possibly negated on some rows: want the atom's own value
        negated = live & ~stack[1] & stack[0]
        target = np.where(negated, ~want, want)
        lits = [_Literal(atoms[0].values[live], atoms[0].upper, False)]
        return _thresholds_from_cuts(atoms, _and_search(lits, target[live], weight[live]), complement=False)
    if np.all(~live | is_and):
        lits = [_Literal(a.values[live], a.upper, False) for a in atoms]
        return _thresholds_from_cuts(atoms, _and_search(lits, want[live], weight[live]), complement=False)
    if np.all(~live | is_or):
        # OR(a_i) = want  <=>  AND(not a_i) = not want; not a_i holds on NaN rows.
        lits = [_Literal(a.values[live], not a.upper, True) for a in atoms]
        return _thresholds_from_cuts(atoms, _and_search(lits, ~want[live], weight[live]), complement=True)
    return None


@dataclass(frozen=True, eq=False)
class _Literal:
    """A literal whose true set is a prefix of the finite values sorted
    ascending (``ascending``) or descending, plus the NaN rows if ``nan_true``."""

    values: np.ndarray
    ascending: bool
    nan_true: bool


def _and_search(lits: list[_Literal], want: np.ndarray, weight: np.ndarray):
    """Exact best prefix cut per literal so that AND(literals) matches ``want``.

    Returns a list of cut values per literal: the last included value (or
    None for the empty prefix), and the first excluded value.
    """
    rows = want.shape[0]
    if rows == 0:
        return [(None, None, True) for _ in lits]
    if len(lits) in (2, 3):
        return _and_few(lits, want, weight)
    gain = np.where(want, weight, -weight)  # score change when a row turns true
    *outer, last = lits
    cand_masks: list[list[tuple[np.ndarray, tuple]]] = []
    for lit in outer:
        cand_masks.append(_candidates(lit, want))
    order, finite_sorted, cut_ok = _sorted(last)
    best: tuple[float, tuple[tuple, int] | None] = (-math.inf, None)
    # Enumerate combinations of the outer literals' candidate cuts (at most two).
    combos: list[tuple[np.ndarray, tuple]] = [(np.ones(rows, dtype=bool), ())]
    for cands in cand_masks:
        combos = [(m & cm, cuts + (cut,)) for m, cuts in combos for cm, cut in cands]
    chunk = max(1, 4_000_000 // max(rows, 1))
    nan_rows = ~np.isfinite(last.values)
    for start in range(0, len(combos), chunk):
        part = combos[start : start + chunk]
        masks = np.stack([m for m, _ in part])  # (c, rows)
        g = np.where(masks, gain[None, :], 0.0)
        base = g[:, nan_rows].sum(axis=1) if last.nan_true else np.zeros(len(part))
        seq = g[:, order]  # finite rows of the last literal in its sorted order
        csum = np.concatenate([np.zeros((len(part), 1)), np.cumsum(seq, axis=1)], axis=1)
        csum[:, ~cut_ok] = -np.inf
        idx = np.argmax(csum, axis=1)
        vals = csum[np.arange(len(part)), idx] + base
        i = int(np.argmax(vals))
        if vals[i] > best[0] + 1e-12:
            best = (float(vals[i]), (part[i][1], int(idx[i])))
    if best[1] is None:
        return None
    outer_cuts, cut = best[1]
    return list(outer_cuts) + [_cut_bounds(finite_sorted, cut)]


def _sorted(lit: _Literal) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Finite rows of a literal in its prefix order, their values, and which cut
    positions (prefix lengths) are allowed: between distinct values."""
    finite = np.flatnonzero(np.isfinite(lit.values))
    vals = lit.values[finite]
    key = vals if lit.ascending else -vals
    perm = np.argsort(key, kind="stable")
    order = finite[perm]
    sorted_vals = vals[perm]
    return order, sorted_vals, allowed_cuts(sorted_vals[None, :], np.array([len(order)]))[0]


def _cut_bounds(sorted_vals: np.ndarray, cut: int) -> tuple[float | None, float | None, bool]:
    """(last included value, first excluded value) of a prefix of length ``cut``."""
    inc = float(sorted_vals[cut - 1]) if cut > 0 else None
    exc = float(sorted_vals[cut]) if cut < len(sorted_vals) else None
    return (inc, exc, True)


def _candidate_ends(lit: _Literal, want: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(order, sorted values, prefix lengths worth trying) of an outer literal of a conjunction.

    Rows with equal values form groups (a cut never splits one). A prefix
    worth trying is empty, or ends after a group holding a wanted row whose
    next group holds an unwanted one (or is the last): ending after an
    all-unwanted group can be shortened, and when the next group is all
    wanted, taking it too loses nothing. So the candidates number at most
    the runs of wanted rows, not the rows.
    """
    order, sorted_vals, _cut_ok = _sorted(lit)
    m = len(order)
    if m == 0:
        return order, sorted_vals, np.zeros(1, dtype=np.int64)
    starts = np.flatnonzero(np.concatenate([[True], sorted_vals[1:] != sorted_vals[:-1]]))
    group_end = np.concatenate([starts[1:], [m]])  # exclusive end of each group
    w = want[order].astype(np.int64)
    has_wanted = np.add.reduceat(w, starts) > 0
    has_unwanted = np.add.reduceat(1 - w, starts) > 0
    next_unwanted = np.concatenate([has_unwanted[1:], [True]])
    ends = np.concatenate([[0], group_end[has_wanted & next_unwanted]]).astype(np.int64)
    return order, sorted_vals, ends


def _candidates(lit: _Literal, want: np.ndarray) -> list[tuple[np.ndarray, tuple]]:
    """The prefix cuts of :func:`_candidate_ends`, each as the rows it makes true and its bounds."""
    order, sorted_vals, ends = _candidate_ends(lit, want)
    rows = want.shape[0]
    nan_part = ~np.isfinite(lit.values) if lit.nan_true else np.zeros(rows, dtype=bool)
    pos = np.full(rows, -1, dtype=np.int64)
    pos[order] = np.arange(len(order))
    out = []
    for end in ends:
        mask = (pos >= 0) & (pos < end)
        out.append((mask | nan_part, _cut_bounds(sorted_vals, int(end))))
    return out


@dataclass(frozen=True, eq=False)
class _Cuts:
    """A literal's candidate cuts, and for each row the first of them that makes it true."""

    order: np.ndarray
    sorted_vals: np.ndarray
    ends: np.ndarray  # prefix lengths worth trying, ascending, from 0
    bucket: np.ndarray  # per row: the index of the first end including it; len(ends) if none does

    @staticmethod
    def of(lit: _Literal, want: np.ndarray) -> _Cuts:
        order, sorted_vals, ends = _candidate_ends(lit, want)
        pos = np.full(want.shape[0], -1, dtype=np.int64)
        pos[order] = np.arange(len(order))
        never = len(ends)
        bucket = np.where(pos >= 0, np.searchsorted(ends, pos, side="right"), 0 if lit.nan_true else never)
        return _Cuts(order, sorted_vals, ends, bucket)


def _grid_best(outer: _Cuts, inner: _Cuts, by_outer: np.ndarray, gain: np.ndarray) -> tuple[float, int | None]:
    """The best score over pairs of candidate cuts (outer, inner) of rows' ``gain``
    and the first outer cut reaching it: a two-dimensional prefix sum of the gains
    over the two buckets, in strips of outer cuts (``by_outer``: rows sorted by outer bucket)."""
    ma, mb = len(outer.ends), len(inner.ends)
    ba_s, bb_s, g_s = outer.bucket[by_outer], inner.bucket[by_outer], gain[by_outer]
    carry = np.zeros(mb + 1)
    best, best_k = -math.inf, None
    step = max(1, 4_000_000 // (mb + 1))
    for s in range(0, ma, step):
        e = min(ma, s + step)
        lo, hi = np.searchsorted(ba_s, [s, e])
        strip = np.zeros((e - s, mb + 1))
        np.add.at(strip, (ba_s[lo:hi] - s, bb_s[lo:hi]), g_s[lo:hi])
        np.cumsum(strip, axis=0, out=strip)
        strip += carry
        carry = strip[-1].copy()
        np.cumsum(strip, axis=1, out=strip)
        row_best = strip[:, :mb].max(axis=1)
        i = int(np.argmax(row_best))
        if row_best[i] > best + 1e-12:
            best, best_k = float(row_best[i]), s + i
    return best, best_k


def _and_few(lits: list[_Literal], want: np.ndarray, weight: np.ndarray):
    """:func:`_and_search` for two or three literals without a mask per candidate cut.

    Each row falls in a bucket per literal: the first candidate cut that makes
    the literal true on it. The score of every pair of candidate cuts of the
    last two literals is then a two-dimensional prefix sum of the rows' gains
    over their buckets (for three literals, once per candidate cut of the first,
    on the rows it keeps): time O(rows log rows + cuts x cuts) per pair, memory
    O(rows + one strip), where a mask per combination of cuts costs
    O(combinations x rows) of both. The outer cuts chosen are the first of the
    best in order (as the general search chooses), the last literal's cut then
    the first best among all its cuts."""
    rows = want.shape[0]
    gain = np.where(want, weight, -weight).astype(np.float64)
    *outer, last = lits
    cuts = [_Cuts.of(lit, want) for lit in outer]
    inner = _Cuts.of(last, want)  # buckets of the last literal's candidate cuts (for the grid)
    order_b, sorted_b, cut_ok_b = _sorted(last)
    pair_outer = cuts[-1]
    by_outer = np.argsort(pair_outer.bucket, kind="stable")
    if len(outer) == 1:
        best, k = _grid_best(pair_outer, inner, by_outer, gain)
        if k is None:
            return None
        chosen = [k]
    else:
        first = cuts[0]
        by_first = np.argsort(first.bucket, kind="stable")
        starts = np.searchsorted(first.bucket[by_first], np.arange(len(first.ends) + 1))
        g = np.zeros(rows)
        best, chosen = -math.inf, None
        for k1 in range(len(first.ends)):
            take = by_first[starts[k1] : starts[k1 + 1]]  # rows the k1-th cut adds
            g[take] = gain[take]
            score, k2 = _grid_best(pair_outer, inner, by_outer, g)
            if k2 is not None and score > best + 1e-12:
                best, chosen = score, [k1, k2]
        if chosen is None:
            return None
    assert chosen is not None
    mask = np.ones(rows, dtype=bool)
    for c, k in zip(cuts, chosen):
        mask &= c.bucket <= k
    g = np.where(mask, gain, 0.0)
    csum = np.concatenate([[0.0], np.cumsum(g[order_b])])
    csum[~cut_ok_b] = -np.inf
    out = [_cut_bounds(c.sorted_vals, int(c.ends[k])) for c, k in zip(cuts, chosen)]
    return out + [_cut_bounds(sorted_b, int(np.argmax(csum)))]


def _thresholds_from_cuts(atoms: Sequence[Atom], cuts, *, complement: bool) -> dict[HoleKey, float] | None:  # noqa: ANN001
    """Thresholds from prefix cuts; with ``complement`` the literals were the
    atoms' negations, so the included side is the atom's false side."""
    if cuts is None:
        return None
    out = {}
    for atom, (inc, exc, _) in zip(atoms, cuts):
        true_side, false_side = (exc, inc) if complement else (inc, exc)
        out[atom.hole] = _between(true_side, false_side, atom)
    return out


def _between(true_side: float | None, false_side: float | None, atom: Atom) -> float:
    """A threshold with ``true_side`` (the nearest value where the atom must hold)
    and ``false_side`` (the nearest where it must not) on the right sides."""
    if true_side is not None and false_side is not None:
        return (true_side + false_side) / 2
    values = atom.values[np.isfinite(atom.values)]
    if values.size == 0:
        return 0.0
    lo, hi = float(values.min()), float(values.max())
    pad = max(hi - lo, abs(hi), abs(lo), 1.0)
    all_true = false_side is None  # no row must be false: hold on every value
    if atom.upper:
        return hi + pad if all_true else lo - pad
    return lo - pad if all_true else hi + pad


# -- Z3 --------------------------------------------------------------------------------------
def _frac(x: float) -> str:
    fr = Fraction(x)
    return f"{fr.numerator}/{fr.denominator}"


def _z3(problem: Problem, timeout_ms: int):  # noqa: ANN202
    """MaxSMT over the rows: thresholds deciding the most (weighted) rows as wanted."""
    import z3

    # A context of its own per problem: in the shared main context, terms
    # made by earlier calls change Z3's internal order, and with it which of
    # several optimal models it returns, so a synthesis depended on what
    # ran before it in the process.
    ctx = z3.Context()
    holes = problem.holes
    var = {h: z3.Real(f"x_{h[0]}_{h[1]}", ctx) for h in holes}
    tables = _truth_tables(problem) if len(problem.atoms) <= 10 else None
    if tables is not None:
        stack = np.stack(tables)
        live = ~(stack.all(axis=0) | ~stack.any(axis=0))
    else:
        live = np.ones(problem.want.shape[0], dtype=bool)
    rows = np.flatnonzero(live)
    # Merge identical rows: the same atom values and wanted value add their weights.
    leaves = fixed_leaves(problem.formula)
    keys: dict[tuple, float] = {}
    for r in rows:
        key = (tuple(float(a.values[r]) for a in problem.atoms), bool(problem.want[r]),
               tuple(bool(leaf[r]) for leaf in leaves))
        keys[key] = keys.get(key, 0.0) + float(problem.weight[r])
    opt = z3.Optimize(ctx=ctx)
    opt.set("timeout", int(timeout_ms))
    for (vals, want, fixed_vals), w in keys.items():
        atom_terms = []
        for a, v in zip(problem.atoms, vals):
            if not math.isfinite(v):
                atom_terms.append(z3.BoolVal(False, ctx))
                continue
            c = z3_real(z3, v, ctx)
            x = var[a.hole]
            atom_terms.append({"<": c < x, "<=": c <= x, ">": c > x, ">=": c >= x}[a.op])
        term = z3_formula(problem.formula, atom_terms, iter(fixed_vals), z3, ctx)
        opt.add_soft(term == z3.BoolVal(want, ctx), _frac(w) if w != int(w) else str(int(w)))
    status = opt.check()
    if status == z3.sat:
        model = opt.model()
        optimal = True
    else:
        try:
            model = opt.model()
        except z3.Z3Exception:
            return None, "z3-timeout", False
        optimal = False
        if model is None:
            return None, "z3-timeout", False
    return z3_values(z3, model, var), ("z3" if optimal else "z3-timeout"), optimal


def z3_values(z3: Any, model: Any, var: Mapping[HoleKey, Any]) -> dict[HoleKey, float]:
    """Each hole's value in a Z3 ``model`` (exact rationals, or a 20-digit decimal
    for an algebraic number), as the nearest double."""
    out = {}
    for h, x in var.items():
        val = model.eval(x, model_completion=True)
        fr = val.as_fraction() if z3.is_rational_value(val) else Fraction(val.as_decimal(20).rstrip("?"))
        out[h] = float(fr)
    return out


def fixed_leaves(formula: Formula) -> list[np.ndarray]:
    """The formula's hole-free parts (boolean arrays over its rows), in the order :func:`z3_formula` meets them."""
    match formula:
        case Fixed(values=v):
            return [v]
        case AtomIs():
            return []
        case Not(operand=o):
            return fixed_leaves(o)
        case And(left=l, right=r) | Or(left=l, right=r):
            return fixed_leaves(l) + fixed_leaves(r)
        case _:
            assert_never(formula)


def z3_real(z3: Any, x: float, ctx: Any) -> Any:
    """``x`` exactly, as a rational of the Z3 context ``ctx``."""
    return z3.RealVal(_frac(x), ctx)


def z3_formula(formula: Formula, atom_terms: list[Any], leaves: Iterator[bool], z3: Any, ctx: Any) -> Any:
    """``formula`` for one row as a Z3 term of ``ctx``: its atoms' terms, and its
    hole-free parts' values (``leaves``, in :func:`fixed_leaves` order)."""
    match formula:
        case AtomIs(index=i):
            return atom_terms[i]
        case Fixed():
            return z3.BoolVal(next(leaves), ctx)
        case Not(operand=o):
            return z3.Not(z3_formula(o, atom_terms, leaves, z3, ctx))
        case And(left=l, right=r):
            left = z3_formula(l, atom_terms, leaves, z3, ctx)
            return z3.And(left, z3_formula(r, atom_terms, leaves, z3, ctx))
        case Or(left=l, right=r):
            left = z3_formula(l, atom_terms, leaves, z3, ctx)
            return z3.Or(left, z3_formula(r, atom_terms, leaves, z3, ctx))
        case _:
            assert_never(formula)


# -- coordinate-wise search (fallback) ---------------------------------------------------------
def _coordinate(problem: Problem, rounds: int = 8, start: dict[HoleKey, float] | None = None) -> dict[HoleKey, float]:
    """Each hole in turn set to its exact best value given the others, until
    nothing improves: a local optimum, for shapes the exact search does not
    cover when Z3 is too slow or not wanted.

    With the others fixed, a row either does not depend on the hole's atoms
    or wants them true (or false); that is a one-atom problem, solved by the
    exact prefix search.
    """
    thresholds = dict(start or {})
    for h in problem.holes:
        if h not in thresholds:
            vals = np.concatenate([a.values[np.isfinite(a.values)] for a in problem.atoms if a.hole == h])
            thresholds[h] = float(np.median(vals)) if vals.size else 0.0
    best = problem.score(thresholds)
    for _ in range(rounds):
        improved = False
        for h in problem.holes:
            mine = [i for i, a in enumerate(problem.atoms) if a.hole == h]
            if len(mine) != 1:
                # A hole shared by several atoms: try the gaps between its
                # values (at most 200 of them, by quantile).
                vals = np.unique(np.concatenate([problem.atoms[i].values for i in mine]))
                vals = vals[np.isfinite(vals)]
                if vals.size == 0:
                    continue
                if vals.size > 200:
                    vals = np.unique(np.quantile(vals, np.linspace(0, 1, 200)))
                cands = np.concatenate([[vals[0] - 1.0], (vals[1:] + vals[:-1]) / 2, [vals[-1] + 1.0]])
                for c in cands:
                    trial = {**thresholds, h: float(c)}
                    score = problem.score(trial)
                    if score > best + 1e-12:
                        best, thresholds, improved = score, trial, True
                continue
            i = mine[0]
            atom = problem.atoms[i]
            truth = [a.truth(thresholds[a.hole]) for a in problem.atoms]
            forced_t, forced_f = list(truth), list(truth)
            forced_t[i] = np.ones_like(truth[i])
            forced_f[i] = np.zeros_like(truth[i])
            vt, vf = evaluate(problem.formula, forced_t), evaluate(problem.formula, forced_f)
            live = vt != vf
            if not live.any():
                continue
            target = (vt == problem.want)[live]
            cuts = _and_search([_Literal(atom.values[live], atom.upper, False)], target, problem.weight[live])
            if cuts is None:
                continue
            inc, exc, _ = cuts[0]
            trial = {**thresholds, h: _between(inc, exc, Atom(h, atom.op, atom.values[live]))}
            score = problem.score(trial)
            if score > best + 1e-12:
                best, thresholds, improved = score, trial, True
        if not improved:
            break
    return thresholds


# -- margins and printing -------------------------------------------------------------------------
def centre(problem: Problem, thresholds: dict[HoleKey, float], *, round_values: bool = True):
    """Move each threshold to the middle of the interval in which no training
    decision changes, then to the shortest decimal inside it."""
    thresholds = dict(thresholds)
    intervals: dict[HoleKey, tuple[float, float]] = {}
    for h in problem.holes:
        mine = [a for a in problem.atoms if a.hole == h]
        if len(mine) == 1:
            lo, hi = feasible_interval(problem, thresholds, h)
        else:
            lo, hi, thresholds[h] = _scan_interval(problem, thresholds, h)
        intervals[h] = (lo, hi)
        if math.isfinite(lo) and math.isfinite(hi):
            mid = (lo + hi) / 2
        elif math.isfinite(lo) or math.isfinite(hi):
            ref = lo if math.isfinite(lo) else hi
            vals = np.concatenate([a.values[np.isfinite(a.values)] for a in mine])
            spread = float(vals.max() - vals.min()) if vals.size else 0.0
            pad = max(spread, abs(ref), 1.0) * 0.5
            mid = ref + pad if math.isfinite(lo) else ref - pad
            lo, hi = (lo, mid + pad) if math.isfinite(lo) else (mid - pad, hi)
        else:
            mid = thresholds[h]
            lo, hi = mid - 1.0, mid + 1.0
        thresholds[h] = mid
        if round_values:
            short = shortest_decimal(lo, hi, mid)
            # Re-verify: the short value must make every atom of this hole
            # decide every row as the unrounded one does.
            if np.array_equal(_decisions(problem, {**thresholds, h: short}), _decisions(problem, thresholds)):
                thresholds[h] = short
    return thresholds, intervals


def _decisions(problem: Problem, thresholds: dict[HoleKey, float]) -> np.ndarray:
    return evaluate(problem.formula, [a.truth(thresholds[a.hole]) for a in problem.atoms])


def _scan_interval(problem: Problem, thresholds: dict[HoleKey, float], hole: HoleKey) -> tuple[float, float, float]:
    """Interval of a hole used by several atoms, found by walking outwards over
    the gaps between its atoms' values while no row's decision changes (the
    atoms move together, so per-atom sensitivity is not enough).
    Returns (lo, hi, a value inside)."""
    values = np.unique(np.concatenate([a.values[np.isfinite(a.values)] for a in problem.atoms if a.hole == hole]))
    base = _decisions(problem, thresholds)
    t = thresholds[hole]
    if values.size == 0:
        return -math.inf, math.inf, t

    def same(x: float) -> bool:
        return bool(np.array_equal(_decisions(problem, {**thresholds, hole: x}), base))

    def gap_mid(i: int) -> float:  # middle of the gap below values[i] (i = len: above all)
        if i == 0:
            return float(values[0]) - 1.0
        if i == len(values):
            return float(values[-1]) + 1.0
        return (float(values[i - 1]) + float(values[i])) / 2

    i = int(np.searchsorted(values, t, side="right"))
    start = next((g for g in (i, i - 1, i + 1) if 0 <= g <= len(values) and same(gap_mid(g))), None)
    if start is None:
        return t, t, t
    lo_i = hi_i = start
    while lo_i > 0 and same(gap_mid(lo_i - 1)):
        lo_i -= 1
    while hi_i < len(values) and same(gap_mid(hi_i + 1)):
        hi_i += 1
    lo = float(values[lo_i - 1]) if lo_i > 0 else -math.inf
    hi = float(values[hi_i]) if hi_i < len(values) else math.inf
    return lo, hi, gap_mid(start)


def feasible_interval(problem: Problem, thresholds: dict[HoleKey, float], hole: HoleKey) -> tuple[float, float]:
    """Open interval of values for ``hole`` that keep every row's decision, others fixed."""
    truth = [a.truth(thresholds[a.hole]) for a in problem.atoms]
    lo, hi = -math.inf, math.inf
    for i, a in enumerate(problem.atoms):
        if a.hole != hole:
            continue
        forced_t = list(truth)
        forced_t[i] = np.ones_like(truth[i])
        forced_f = list(truth)
        forced_f[i] = np.zeros_like(truth[i])
        sensitive = (evaluate(problem.formula, forced_t) != evaluate(problem.formula, forced_f)) & np.isfinite(a.values)
        on = sensitive & truth[i]
        off = sensitive & ~truth[i]
        v = a.values
        if a.upper:  # v < x: true rows lie below x, false rows at or above
            if on.any():
                lo = max(lo, float(v[on].max()))
            if off.any():
                hi = min(hi, float(v[off].min()))
        else:
            if on.any():
                hi = min(hi, float(v[on].min()))
            if off.any():
                lo = max(lo, float(v[off].max()))
    return lo, hi


def shortest_decimal(lo: float, hi: float, mid: float) -> float:
    """The number with the fewest significant digits strictly inside (lo, hi),
    nearest to ``mid`` among those."""
    if not (lo < hi):
        return mid
    for digits in range(-12, 18):
        step = 10.0 ** (-digits)
        k_lo = math.floor(lo / step) + 1
        k_hi = math.ceil(hi / step) - 1
        if k_lo > k_hi:
            continue
        k = min(max(round(mid / step), k_lo), k_hi)
        value = float(round(k * step, max(digits, 0))) if digits > 0 else float(k * step)
        if lo < value < hi:
            return value
    return mid
