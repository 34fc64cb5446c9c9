"""Repair: edit a program's thresholds (and, if asked, grow a condition) to agree with corrections.

Takes: a checked program (no holes) parsed from text, demonstrations
recorded where it misbehaves (*corrections*: on the real robot, or under
another physics profile), and what may change (:class:`Limits`).
Returns: :class:`Repair` — the input text with only the moved numbers
edited (and, with ``extend``, a condition grown by one conjunct or
disjunct), the repaired tree (the tree of that text), each change with its
unit and place, and the accuracy on the corrections before and after.

The user's text is edited, not printed again, so the diff is the moved
numbers: how thresholds move is :func:`repair`'s, how text is kept
:func:`_write`'s, how conditions grow :func:`_extend`'s.
"""

from __future__ import annotations

import math
import re
from fractions import Fraction
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import assert_never

import numpy as np

from ldips.errors import SynthesisError, UsageError
from ldips.lang import nodes as n
from ldips.lang.checker import Checked
from ldips.data.demos import Demos
from ldips.lang.interp import decide_all, values as eval_values
from ldips.lang.pretty import asp_file, expr as pretty_expr, number
from ldips.lang.header import Header
from ldips.lang.scaled import shown, to_si, to_written, written_value
from ldips.lang.thresholds import Comparison, comparisons, dim_of, literal_value, unit_text
from ldips.lang.units import Unit
from ldips.data.score import Score, score
from ldips.synth.l1.atoms import action_weights, policy_problem
from ldips.synth.l1.solve import (And, AtomIs, Fixed, Formula, Not, Or, Problem, evaluate as eval_formula,
                                  feasible_interval, fixed_leaves, shortest_decimal, z3_real, z3_values)
from ldips.lang.source import Span
from ldips.lang.types import Type


# -- what repair reports ------------------------------------------------------------------
@dataclass(frozen=True)
class Site:
    """One threshold of the input program: a number on one side of ``<``, ``>``,
    ``<=`` or ``>=`` whose other side is not a number."""

    index: int  # reading order
    branch: int  # 0-based
    span: Span  # the number as written (``-3`` and ``-(3)`` whole)
    value: float
    feature: str  # the other side, printed: "dist(p_r, p_b)"
    op: str  # as written
    left: bool  # the number is on the left: ``0.3 > dist(p_r, p_b)``
    unit: str  # the unit the number is written in: "m", "m/s", "km/h", "1" (dimensionless), "?"
    #: SI value = ``scale`` * the number as written (1 but for inputs declared in units other than SI)
    scale: float = 1.0

    @property
    def comparison(self) -> str:
        v = number(written_value(self.value, self.scale))
        return f"{v} {self.op} {self.feature}" if self.left else f"{self.feature} {self.op} {v}"

    def quantity(self, x: float) -> str:
        v = number(written_value(x, self.scale))
        return v if self.unit in ("1", "?") else f"{v} {self.unit}"

    def as_json(self, movable: bool) -> dict[str, object]:
        return {"line": self.span.line, "column": self.span.column, "branch": self.branch + 1,
                "comparison": self.comparison, "feature": self.feature, "value": written_value(self.value, self.scale),
                "unit": self.unit, "movable": movable}


@dataclass(frozen=True)
class Change:
    """A moved threshold."""

    span: Span  # the number's place in the input (and in the output: edits keep lines)
    comparison: str  # the comparison as it was: "dist(p_r, p_b) < 0.3"
    old: float
    new: float
    interval: tuple[float, float]  # values that decide the corrections as ``new`` does
    unit: str = "?"
    feature: str = ""
    op: str = ""
    left: bool = False
    branch: int = 0
    old_text: str = ""  # the characters replaced, as written
    new_text: str = ""
    scale: float = 1.0  # SI value = scale * the number as written (old, new and interval are SI)

    def quantity(self, x: float) -> str:
        if not math.isfinite(x):
            return "inf" if x > 0 else "-inf"
        w = written_value(x, self.scale)
        v = number(w) if x in (self.old, self.new) else f"{w:.4g}"
        return v if self.unit in ("1", "?") else f"{v} {self.unit}"

    def describe(self) -> str:
        """``dist(p_r, p_b) < 0.3 m -> 0.15 m``: the number's old and new value where it stands."""
        move = f"{self.quantity(self.old)} -> {self.quantity(self.new)}"
        return f"{move} {self.op} {self.feature}" if self.left else f"{self.feature} {self.op} {move}"

    def as_json(self) -> dict[str, object]:
        lo, hi = self.interval
        return {"line": self.span.line, "column": self.span.column, "end_line": self.span.end_line,
                "end_column": self.span.end_column, "branch": self.branch + 1, "comparison": self.comparison,
                "feature": self.feature, "op": self.op, "side": "left" if self.left else "right",
                "old": self.old, "new": self.new, "unit": self.unit, "old_text": self.old_text,
                "new_text": self.new_text, "interval": [_finite_or_none(lo), _finite_or_none(hi)]}


@dataclass(frozen=True)
class Extension:
    """A branch condition grown by one conjunct or disjunct."""

    branch: int  # 0-based
    action: str
    connective: str  # "&&" | "||"
    predicate: str  # printed
    condition: str  # the condition before, printed
    grown: str  # the condition after, printed (thresholds as written)
    span: Span  # the condition's place in the input
    gain: float  # correction rows (weighted with --balanced) decided right now that were not
    gain_held_out: float | None  # of those, on the held-out episodes (None: no episodes held out)
    held_out_episodes: int

    def describe(self) -> str:
        held = "" if self.gain_held_out is None else \
            f"; +{_rows(self.gain_held_out)} of them on the {self.held_out_episodes} held-out episode(s)"
        return (f"branch {self.branch + 1} ({self.action}): {self.condition} -> {self.grown}  "
                f"(+{_rows(self.gain)} rows{held})")

    def as_json(self) -> dict[str, object]:
        return {"branch": self.branch + 1, "action": self.action, "connective": self.connective,
                "predicate": self.predicate, "condition": self.condition, "grown": self.grown, "line": self.span.line,
                "column": self.span.column, "gain": self.gain, "gain_held_out": self.gain_held_out,
                "held_out_episodes": self.held_out_episodes}


@dataclass(frozen=True)
class Limits:
    """What repair may change."""

    only: tuple[str, ...] | None = None  # names of the thresholds that may move (see :func:`select`); None: all
    max_change: float | None = None  # each move at most this fraction of |threshold| (of the spread at 0)
    extend: bool = False  # allow one conjunct or disjunct per branch
    min_gain: float | None = None  # rows an extension must add; None: max(3, 1% of the rows)
    depth: int = 2  # feature depth of the extension's predicate search (2: see docs/language.md)
    atoms: int = 1  # comparisons in the synthesized P: one conjunct or disjunct is one comparison
    timeout_s: float = 120.0  # budget of each predicate search


@dataclass(frozen=True)
class Repair:
    program: n.AspFile  # the repaired tree (the tree of ``text``)
    text: str  # the written program: the input text with the edits
    before: Score
    after: Score  # thresholds moved and conditions extended
    changes: tuple[Change, ...]
    engine: str
    notes: tuple[str, ...] = ()
    extensions: tuple[Extension, ...] = ()
    after_thresholds: Score | None = None  # thresholds moved only (None: same as after)
    sites: tuple[Site, ...] = ()
    movable: tuple[int, ...] = ()  # indices into sites
    edited_in_place: bool = True
    best_possible: int | None = None  # rows any program can decide (less than all when rows contradict)

    def as_json(self) -> dict[str, object]:
        return {
            "program": self.text,
            "edited_in_place": self.edited_in_place,
            "before": self.before.as_json(),
            "after_thresholds": (self.after_thresholds or self.after).as_json(),
            "after": self.after.as_json(),
            "best_possible_rows": self.best_possible,
            "engine": self.engine,
            "thresholds": [s.as_json(s.index in self.movable) for s in self.sites],
            "changes": [c.as_json() for c in self.changes],
            "extensions": [e.as_json() for e in self.extensions],
            "notes": list(self.notes),
        }


def _finite_or_none(x: float) -> float | None:
    return x if math.isfinite(x) else None


def _rows(x: float) -> str:
    return str(int(x)) if float(x).is_integer() else f"{x:.2f}"


# -- the entry point ---------------------------------------------------------------------------
def repair(program: Checked, demos: Demos, *, balanced: bool = False, timeout_ms: int = 30_000,
           limits: Limits = Limits(), filename: str = "<program>") -> Repair:
    """The smallest threshold moves (within ``limits``) after which ``program``
    decides the most rows of ``demos`` as demonstrated; then, with
    ``limits.extend``, conditions grown where that clearly decides more.

    Thresholds. Every number compared with a feature (``dist(p_r, p_b) <
    0.3``, ``-0.5 > v.x``, ``gap < -(2)``) is a threshold. Those allowed to
    move (``only``) become unknowns of one MaxSMT problem (Z3): first decide as
    many correction rows as demonstrated, then, at that optimum, move the
    thresholds least in total, each change measured in its feature's spread
    (the standard deviation on the corrections) so that metres and seconds
    compare. ``max_change`` bounds each move to a fraction of the threshold's
    magnitude (of the feature's spread for a threshold at 0, which has no
    magnitude). A threshold that must move is placed as synthesis places one:
    the shortest decimal inside its new feasible interval (the values that keep
    the repaired decisions) nearest the interval's middle, the widest margin to
    the corrections on either side; where the interval is open on the far side
    (no correction bounds it there), a tenth of the move past its edge. A
    threshold that need not move keeps its text.

    Raises :class:`UsageError` when ``limits`` does not fit the program."""
    policy = program.file.policy
    assert policy is not None, "repair needs a program (checker.require_program)"
    if limits.max_change is not None and not (math.isfinite(limits.max_change) and limits.max_change > 0):
        raise UsageError(f"--max-change {limits.max_change:g}: give a fraction greater than 0 "
                                 "(0.2: each threshold moves at most 20% of its value)")
    sites, nodes = find_sites(policy, program.header.input_types, program.header.unit_of)
    movable = select(sites, limits.only, filename)
    ctx = _Fitting(program.header.actions, demos, action_weights(demos.next, balanced), sites, nodes, frozenset(movable),
                   limits.max_change, timeout_ms)
    before = score(decide_all(policy, ctx.actions, demos.inputs, demos.start), demos)
    notes: list[str] = []
    best = best_possible(demos)
    if best < demos.n:
        notes.append(f"{demos.n - best} correction row(s) contradict others with the same state and start "
                     f"(W412): no program decides more than {best} of {demos.n}")
    if not sites:
        notes.append("the program has no thresholds to move")
    elif not movable:
        notes.append("no threshold may move")

    # 1. thresholds
    fit = _fit(policy, ctx)
    notes += fit.notes
    after_thresholds = _score(fit.policy, ctx)
    # 2. structure, where thresholds are not enough
    grown: list[tuple[Extension, n.Expr]] = []
    if limits.extend:
        fit, grown, ext_notes = _extend(program, fit, ctx, limits, balanced)
        notes += ext_notes
    after = _score(fit.policy, ctx)

    changes = tuple(_change(sites[i], nodes[i], v, fit.intervals[i], program.file.source_text)
                    for i, v in sorted(fit.moved.items()))
    repaired = replace(program.file, policy=fit.policy)
    text, in_place, text_note = _write(program.file, repaired, nodes, fit.moved, grown, program.header, sites)
    if text_note:
        notes.append(text_note)
    repaired = replace(repaired, source_text=text)
    return Repair(repaired, text, before, after, changes, fit.engine, tuple(notes), tuple(e for e, _ in grown),
                  after_thresholds if grown else None, sites, tuple(sorted(movable)), in_place, best)


@dataclass(frozen=True)
class _Fitting:
    """What every threshold fit of one repair shares."""

    actions: tuple[str, ...]
    demos: Demos
    weight: np.ndarray  # per row (class-balanced with --balanced)
    sites: tuple[Site, ...]
    nodes: tuple[n.Expr, ...]  # the input tree's threshold nodes (found by identity in grown trees too)
    movable: frozenset[int]
    max_change: float | None
    timeout_ms: int

    def correct(self, policy: n.Policy) -> np.ndarray:
        """bool (rows,): the rows ``policy`` decides as demonstrated."""
        return decide_all(policy, self.actions, self.demos.inputs, self.demos.start) == self.demos.next


@dataclass(frozen=True)
class _Fit:
    """A structure (a policy holding the input's threshold nodes) with its movable thresholds fitted."""

    structure: n.Policy  # thresholds as written
    moved: dict[int, float]  # site -> new value, for the sites that move
    intervals: dict[int, tuple[float, float]]
    policy: n.Policy  # the structure with the moves
    correct: np.ndarray  # bool (rows,) of ``policy``
    engine: str
    notes: tuple[str, ...] = ()


def _score(policy: n.Policy, ctx: _Fitting) -> Score:
    return score(decide_all(policy, ctx.actions, ctx.demos.inputs, ctx.demos.start), ctx.demos)


def _fit(structure: n.Policy, ctx: _Fitting) -> _Fit:
    """The movable thresholds of ``structure`` moved least to decide the most rows;
    never a fit worse than the thresholds as written (only a solver that timed out
    could give one)."""
    as_is = ctx.correct(structure)
    if not ctx.movable:
        return _Fit(structure, {}, {}, structure, as_is, "none")
    moved, intervals, engine, notes = _move_thresholds(structure, ctx)
    policy = n.substitute_policy(structure, {id(ctx.nodes[i]): _literal_node(ctx.nodes[i], v) for i, v in moved.items()})
    correct = ctx.correct(policy)
    if float(ctx.weight[correct].sum()) < float(ctx.weight[as_is].sum()) - 1e-9:
        return _Fit(structure, {}, {}, structure, as_is, engine,
                    tuple(notes) + ("no threshold move decides more rows than the program as it is; thresholds kept",))
    return _Fit(structure, moved, intervals, policy, correct, engine, tuple(notes))


# -- thresholds: where they are, which may move ---------------------------------------------------
def find_sites(policy: n.Policy, inputs: Mapping[str, Type] | None = None, units: Mapping[str, Unit] | None = None,
               ) -> tuple[tuple[Site, ...], tuple[n.Expr, ...]]:
    """Every threshold in reading order, with the node that holds it (a
    :class:`~ldips.lang.nodes.Number`, or a :class:`~ldips.lang.nodes.Neg` of one).
    ``inputs``: the header's input types, for units (None: units unknown, ``?``);
    ``units``: the inputs' declared units, for numbers written in units other than SI."""
    found = list(comparisons(policy))

    def unit(c: Comparison) -> tuple[str, float]:
        written = None if inputs is None or not units else shown(c.feature, inputs, units)
        if written is not None and written.scale != 1.0:
            return written.text, written.scale
        return "?" if inputs is None else unit_text(dim_of(c.feature, inputs)), 1.0

    units_of = [unit(c) for c in found]
    sites = tuple(Site(index=i, branch=c.branch, span=c.number.span, value=c.value, feature=pretty_expr(c.feature),
                       op=c.node.op, left=c.left, unit=text, scale=scale)
                  for i, (c, (text, scale)) in enumerate(zip(found, units_of)))
    return sites, tuple(c.number for c in found)


#: ``12:31``, or as the report prints it, ``attacker.asp:12:31`` (any file name before it).
_PLACE = re.compile(r"^\s*(?:.*:)?(\d+):(\d+)\s*$")


def select(sites: Sequence[Site], only: Sequence[str] | None, filename: str = "<program>") -> set[int]:
    """The thresholds that may move: all, or those ``only`` names. A name is

    * ``LINE:COL``, a place in the number (``12:31``, or ``attacker.asp:12:31``
      as the report gives it);
    * the compared feature as the report prints it (``dist(p_r, p_b)``): every
      threshold compared with it;
    * a whole comparison as the report prints it (``dist(p_r, p_b) < 0.3``,
      also with the unit: ``dist(p_r, p_b) < 0.3 m``).

    Spaces do not matter. A name that matches nothing is an error that lists
    the thresholds there are (:class:`UsageError`)."""
    if only is None:
        return {s.index for s in sites}
    chosen: set[int] = set()
    for name in only:
        found = _named(sites, name)
        if not found:
            listing = "; ".join(f"{s.span.line}:{s.span.column} {s.comparison}" for s in sites) or "none"
            what = f"is the place of no threshold of {filename}" if _PLACE.match(name) else \
                f"names no threshold of {filename} (give a compared feature, a comparison, or LINE:COL)"
            raise UsageError(f"--only {name!r} {what}; its thresholds are: {listing}")
        chosen |= found
    return chosen


def _named(sites: Sequence[Site], name: str) -> set[int]:
    place = _PLACE.match(name)
    if place:
        line, col = int(place.group(1)), int(place.group(2))
        return {s.index for s in sites if _within(s.span, line, col)}
    key = _squash(name)
    return {s.index for s in sites if key in (_squash(s.feature), _squash(s.comparison), _squash(_with_unit(s)))}


def _with_unit(site: Site) -> str:
    """The comparison with the number's unit, as the report writes the old value:
    ``dist(p_r, p_b) < 0.3 m``, ``0.5 m/s > v``."""
    q = site.quantity(site.value)
    return f"{q} {site.op} {site.feature}" if site.left else f"{site.feature} {site.op} {q}"


def _within(span: Span, line: int, col: int) -> bool:
    return (span.line, span.column) <= (line, col) < (span.end_line, span.end_column)


def _squash(text: str) -> str:
    return re.sub(r"\s+", "", text)


# -- thresholds: the optimisation -----------------------------------------------------------------
def _threshold_problem(policy: n.Policy, actions: tuple[str, ...], demos: Demos, balanced: bool) -> Problem:
    """"The composed policy decides each row as demonstrated" over its ``?x`` holes
    (synthesis's own formulation, :func:`ldips.synth.l1.atoms.policy_problem`)."""
    return policy_problem(policy, actions, demos, balanced)


def _move_thresholds(policy: n.Policy, ctx: _Fitting,
                     ) -> tuple[dict[int, float], dict[int, tuple[float, float]], str, list[str]]:
    """New values of the thresholds that move, the interval of each, the engine, notes."""
    sites, nodes, movable, max_change, timeout_ms = ctx.sites, ctx.nodes, ctx.movable, ctx.max_change, ctx.timeout_ms
    key = {i: ("x", f"r{i}") for i in movable}
    holed = n.substitute_policy(policy, {id(nodes[i]): n.Hole("x", f"r{i}", nodes[i].span) for i in movable})
    problem = _threshold_problem(holed, ctx.actions, ctx.demos, balanced=False)
    problem = Problem(problem.formula, problem.atoms, problem.want, ctx.weight)
    anchor: dict[n.HoleKey, tuple[float, float]] = {}
    bounds: dict[n.HoleKey, tuple[float, float]] = {}
    for i in movable:
        old = sites[i].value
        vals = np.concatenate([a.values[np.isfinite(a.values)] for a in problem.atoms if a.hole == key[i]])
        spread = float(np.std(vals)) if vals.size > 1 else 0.0
        anchor[key[i]] = (old, spread if spread > 0 else max(abs(old), 1.0))
        if max_change is not None:
            room = max_change * (abs(old) if old != 0 else spread)
            bounds[key[i]] = (old - room, old + room)
    found, engine, optimal = _nearest(problem, anchor, bounds, timeout_ms)
    notes = []
    if found is None:
        notes.append(f"z3 gave no answer within {timeout_ms} ms (raise --solver-timeout); thresholds left as they were")
        return {}, {}, engine, notes
    if not optimal:
        notes.append(f"z3 did not finish within {timeout_ms} ms (raise --solver-timeout); "
                     "the moves are the best found, not proven smallest")
    thresholds = dict(found)
    moved: dict[int, float] = {}
    intervals: dict[int, tuple[float, float]] = {}
    for i in sorted(movable):
        k = key[i]
        value, interval = _place(problem, thresholds, k, sites[i].value, anchor[k][1], bounds.get(k), sites[i].scale)
        thresholds[k] = value
        if value != sites[i].value:
            moved[i] = value
            intervals[i] = interval
    return moved, intervals, engine, notes


def _nearest(problem: Problem, anchor: Mapping[n.HoleKey, tuple[float, float]],
             bounds: Mapping[n.HoleKey, tuple[float, float]], timeout_ms: int,
             ) -> tuple[dict[n.HoleKey, float] | None, str, bool]:
    """Thresholds within ``bounds`` deciding the most (weighted) rows as wanted, and
    among those the least total move from ``anchor`` (hole -> (value, scale)), sum of
    ``|x - value| / scale``. Returns (values, engine, optimal).

    One threshold is a scan (:func:`_nearest_scan`); several are a joint problem
    for Z3 (:func:`_nearest_z3`)."""
    scanned = _nearest_scan(problem, anchor, bounds)
    if scanned is not None:
        return scanned, "scan", True
    return _nearest_z3(problem, anchor, bounds, timeout_ms)


def _nearest_scan(problem: Problem, anchor: Mapping[n.HoleKey, tuple[float, float]],
                  bounds: Mapping[n.HoleKey, tuple[float, float]]) -> dict[n.HoleKey, float] | None:
    """:func:`_nearest_z3`'s answer for one unbounded threshold with whole weights, without Z3;
    None where that does not hold or the answer is not one place (Z3 then decides).

    The decisions change only where the threshold crosses a value some atom compares
    with it: with the values ``u_0 < ... < u_m-1``, position ``2i+1`` is ``x = u_i`` and
    ``2i`` the open stretch below it (``2m``: above ``u_m-1``). Every position is
    scored at once (atom ``v op x`` holds at position ``p`` iff ``pos(v) op p``), and
    of the best the one nearest the old value wins: the least distance, an open
    stretch beyond a point at the same distance (Z3's strict bound costs an
    infinitesimal more)."""
    holes = problem.holes
    if len(holes) != 1 or holes[0] in bounds or holes[0] not in anchor or problem.want.shape[0] == 0:
        return None
    weight = problem.weight
    if not np.all(np.isfinite(weight)) or not np.array_equal(weight, np.round(weight)):
        return None
    old = anchor[holes[0]][0]
    values = [a.values.astype(np.float64) for a in problem.atoms]
    finite = np.concatenate([v[np.isfinite(v)] for v in values] + [np.zeros(0)])
    u = np.unique(finite)
    m = len(u)
    positions = np.arange(2 * m + 1)
    # pos(v) per atom and row (any int for non-finite values: their atoms are false anyway).
    at = [2 * np.searchsorted(u, np.where(np.isfinite(v), v, 0.0)) + 1 for v in values]
    compare = {"<": np.less, "<=": np.less_equal, ">": np.greater, ">=": np.greater_equal}
    whole = weight.astype(np.int64)
    score = np.zeros(len(positions), dtype=np.int64)
    block = max(1, 2_000_000 // max(1, problem.want.shape[0] * len(values)))  # positions at a time
    for lo in range(0, len(positions), block):
        p = positions[lo:lo + block, None]
        truth = [compare[a.op](pos[None, :], p) & np.isfinite(v)[None, :]
                 for a, pos, v in zip(problem.atoms, at, values)]
        got = eval_formula(problem.formula, truth)
        score[lo:lo + block] = (got == problem.want[None, :]) @ whole
    best = np.flatnonzero(score == score.max())
    # Distance of each best position from the old value (exact), and whether it is open there.
    here = Fraction(old)

    def reach(p: int) -> tuple[Fraction, int, float]:
        if p % 2:
            point = float(u[p // 2])
            return abs(Fraction(point) - here), 0, point
        below = Fraction(float(u[p // 2 - 1])) if p > 0 else None
        above = Fraction(float(u[p // 2])) if p < 2 * m else None
        if (below is None or below < here) and (above is None or here < above):
            return Fraction(0), 0, old
        edge = below if below is not None and below >= here else above
        assert edge is not None
        a = float(u[p // 2 - 1]) if p > 0 else -math.inf
        b = float(u[p // 2]) if p < 2 * m else math.inf
        inside = (a + b) / 2 if math.isfinite(a) and math.isfinite(b) else (a + 1.0 if math.isfinite(a) else b - 1.0)
        if not a < inside < b:
            return abs(edge - here), 2, math.nan  # no double inside this stretch
        return abs(edge - here), 1, inside

    ranked = sorted(reach(int(p)) for p in best)
    top = ranked[0]
    if top[1] == 2 or (len(ranked) > 1 and ranked[1][:2] == top[:2]):
        return None  # no value to give, or two places equally near: Z3's choice
    return {holes[0]: top[2]}


def _nearest_z3(problem: Problem, anchor: Mapping[n.HoleKey, tuple[float, float]],
                bounds: Mapping[n.HoleKey, tuple[float, float]], timeout_ms: int,
                ) -> tuple[dict[n.HoleKey, float] | None, str, bool]:
    """Z3 MaxSMT: :func:`_nearest`'s problem for several thresholds (or one with bounds).

    Rows that decide alike are one soft constraint (weights added); an atom
    whose truth no value within its bounds can change is a constant, and a
    row whose formula is then constant is left out."""
    import z3

    holes = problem.holes
    if not holes:
        return {}, "none", True
    ctx = z3.Context()  # its own context: the model must not depend on what Z3 did before (ldips.synth.l1.solve._z3)
    var = {h: z3.Real(f"x_{h[0]}_{h[1]}", ctx) for h in holes}
    rows = problem.want.shape[0]
    # Each atom's value per row, or a code for "always true" (+inf) / "always false" (-inf).
    cols = []
    for a in problem.atoms:
        v = a.values.astype(np.float64)
        lo, hi = bounds.get(a.hole, (-math.inf, math.inf))
        with np.errstate(invalid="ignore"):
            always = {"<": v < lo, "<=": v <= lo, ">": v > hi, ">=": v >= hi}[a.op]
            never = {"<": v >= hi, "<=": v > hi, ">": v <= lo, ">=": v < lo}[a.op]
        never = never | ~np.isfinite(v)
        cols.append(np.where(always & ~never, math.inf, np.where(never, -math.inf, v)))
    leaves = fixed_leaves(problem.formula)
    table = np.column_stack(cols + [leaf.astype(np.float64) for leaf in leaves] +
                            [problem.want.astype(np.float64)]) if rows else np.zeros((0, 1))
    unique, inverse = np.unique(table, axis=0, return_inverse=True)
    weights = np.bincount(inverse.reshape(-1), weights=problem.weight, minlength=unique.shape[0])
    opt = z3.Optimize(ctx=ctx)
    opt.set("timeout", int(timeout_ms))
    for h, (lo, hi) in bounds.items():
        if h in var:
            opt.add(var[h] >= z3_real(z3, lo, ctx), var[h] <= z3_real(z3, hi, ctx))
    # Every row's term at once, as SMT-LIB text that Z3 parses in one call (building
    # them through the Python API, term by term, took most of the time).
    k = len(problem.atoms)
    kept = weights > 0
    if kept.any():
        state, text = _row_terms(problem.formula, unique[kept, :k], unique[kept, k:k + len(leaves)] != 0,
                                 unique[kept, -1] != 0, [f"x_{a.hole[0]}_{a.hole[1]}" for a in problem.atoms],
                                 [a.op for a in problem.atoms])
        open_rows = np.flatnonzero(state == _OPEN)  # the others: no value within the bounds changes them
    if kept.any() and open_rows.size:
        decls = "".join(f"(declare-fun x_{h[0]}_{h[1]} () Real)" for h in holes)
        parsed = z3.parse_smt2_string(decls + "".join(f"(assert {text[i]})" for i in open_rows), ctx=ctx)
        for term, w in zip(parsed, weights[kept][open_rows]):
            term = z3.simplify(term)
            if not (z3.is_true(term) or z3.is_false(term)):
                opt.add_soft(term, _weight_text(float(w)))
    # Declared after the soft constraints, so it ranks below them (Z3's
    # default lexicographic order): first decide most rows, then move least.
    moves = []
    for h, (value, scale) in anchor.items():
        if h in var:
            delta = var[h] - z3_real(z3, value, ctx)
            moves.append(z3.If(delta >= 0, delta, -delta) * z3_real(z3, 1.0 / scale, ctx))
    if moves:
        opt.minimize(z3.Sum(moves))
    status = opt.check()
    optimal = status == z3.sat
    try:
        model = opt.model()
    except z3.Z3Exception:
        return None, "z3-timeout", False
    if model is None:
        return None, "z3-timeout", False
    return z3_values(z3, model, var), ("z3" if optimal else "z3-timeout"), optimal


#: A row term's state (:func:`_row_terms`): decided whatever the thresholds, or open.
_FALSE, _TRUE, _OPEN = 0, 1, 2


def _row_terms(formula: Formula, codes: np.ndarray, leaves: np.ndarray, want: np.ndarray, names: Sequence[str],
               ops: Sequence[str]) -> tuple[np.ndarray, np.ndarray]:
    """"Row r decides as wanted" for every row at once: a state (:data:`_FALSE`, :data:`_TRUE`
    or :data:`_OPEN`) per row, and for the open rows the term as SMT-LIB text over the
    thresholds ``names[i]`` of the atoms. ``codes`` (rows, atoms): each atom's value, or
    +inf / -inf for an atom always / never true within the bounds; ``leaves`` (rows, fixed
    leaves) bool in :func:`fixed_leaves` order; ``want`` bool (rows,).

    Constants are folded as Z3's simplifier folds them, so the open rows are the ones
    whose term has a threshold in it."""
    rows = codes.shape[0]
    leaf_iter = iter(range(leaves.shape[1]))

    def atom(i: int) -> tuple[np.ndarray, np.ndarray]:
        c = codes[:, i]
        state = np.where(c == math.inf, _TRUE, np.where(c == -math.inf, _FALSE, _OPEN)).astype(np.int8)
        text = np.full(rows, "", dtype=object)
        live = np.flatnonzero(state == _OPEN)
        if live.size:
            # Exact rationals of the doubles, as z3_real writes them.
            fr = [Fraction(float(v)) for v in c[live]]
            text[live] = [f"({ops[i]} {_smt_real(f)} {names[i]})" for f in fr]
        return state, text

    def walk(f: Formula) -> tuple[np.ndarray, np.ndarray]:
        match f:
            case AtomIs(index=i):
                return atom(i)
            case Fixed():
                v = leaves[:, next(leaf_iter)]
                return np.where(v, _TRUE, _FALSE).astype(np.int8), np.full(rows, "", dtype=object)
            case Not(operand=o):
                st, tx = walk(o)
                out = np.where(st == _OPEN, _OPEN, _TRUE - st).astype(np.int8)
                return out, np.where(st == _OPEN, "(not " + tx + ")", "")
            case And(left=l, right=r) | Or(left=l, right=r):
                a_st, a_tx = walk(l)
                b_st, b_tx = walk(r)
                absorbing, neutral = (_FALSE, _TRUE) if isinstance(f, And) else (_TRUE, _FALSE)
                word = "and" if isinstance(f, And) else "or"
                both = (a_st == _OPEN) & (b_st == _OPEN)
                st = np.where((a_st == absorbing) | (b_st == absorbing), absorbing,
                              np.where(both | (a_st == _OPEN) | (b_st == _OPEN), _OPEN, neutral)).astype(np.int8)
                tx = np.where(st != _OPEN, "",
                              np.where(both, f"({word} " + a_tx + " " + b_tx + ")",
                                       np.where(a_st == _OPEN, a_tx, b_tx)))
                return st, tx
            case _:
                assert_never(f)

    st, tx = walk(formula)
    # The row is right when the condition takes the wanted value.
    hit = np.where(st == _OPEN, _OPEN, np.where((st == _TRUE) == want, _TRUE, _FALSE)).astype(np.int8)
    return hit, np.where((st == _OPEN) & ~want, "(not " + tx + ")", tx)


def _smt_real(fr: Fraction) -> str:
    body = f"(/ {abs(fr.numerator)}.0 {fr.denominator}.0)" if fr.denominator != 1 else f"{abs(fr.numerator)}.0"
    return f"(- {body})" if fr < 0 else body


def _weight_text(w: float) -> str:
    if w == int(w):
        return str(int(w))
    fr = Fraction(w).limit_denominator(1_000_000)
    return f"{fr.numerator}/{fr.denominator}"


def _decisions(problem: Problem, thresholds: Mapping[n.HoleKey, float]) -> np.ndarray:
    return eval_formula(problem.formula, [a.truth(thresholds[a.hole]) for a in problem.atoms])


def _place(problem: Problem, thresholds: dict[n.HoleKey, float], key: n.HoleKey, old: float, scale: float,
           bound: tuple[float, float] | None, written: float = 1.0) -> tuple[float, tuple[float, float]]:
    """The value for one threshold, and the interval of values that keep the
    solution's decisions: the old value if it keeps them; else, as synthesis
    places a threshold, the shortest decimal inside the interval nearest its
    middle (the widest margin to the corrections on both sides); for an
    interval open on the far side, just past its edge (a tenth of the move).
    Within ``bound`` (``max_change``) always; the decimal is shortest in the unit the
    number is written in (``written``: SI value per written unit)."""
    lo, hi = feasible_interval(problem, thresholds, key)
    base = _decisions(problem, thresholds)
    blo, bhi = bound if bound is not None else (-math.inf, math.inf)

    def keeps(x: float) -> bool:
        return blo <= x <= bhi and bool(np.array_equal(_decisions(problem, {**thresholds, key: x}), base))

    if keeps(old):
        return old, (lo, hi)
    if math.isfinite(lo) and math.isfinite(hi):
        a, b = max(lo, blo), min(hi, bhi)
        target = (a + b) / 2
    else:
        edge = lo if math.isfinite(lo) else hi
        margin = 0.1 * (abs(old - edge) or scale)
        toward = 1.0 if math.isfinite(lo) else -1.0
        target = edge + toward * margin
        a, b = sorted((edge, edge + 2 * toward * margin))
        a, b = max(a, blo), min(b, bhi)
        target = min(max(target, a), b)
    candidates = [shortest_decimal(a / written, b / written, target / written) * written] \
        if math.isfinite(a) and math.isfinite(b) else []
    for x in (*candidates, target, thresholds[key]):
        if math.isfinite(x) and keeps(x):
            return x, (lo, hi)
    return thresholds[key], (lo, hi)


def best_possible(demos: Demos) -> int:
    """The most rows any program can decide as demonstrated: rows with the same
    state and start action get one decision (the majority's)."""
    if demos.n == 0:
        return 0
    cols = [demos.start.astype(np.float64)[:, None]]
    cols += [np.asarray(v, dtype=np.float64).reshape(demos.n, -1) for _, v in sorted(demos.inputs.items())]
    _, group = np.unique(np.concatenate(cols, axis=1), axis=0, return_inverse=True)
    group = group.reshape(-1)
    k = len(demos.actions)
    counts = np.bincount(group * k + demos.next, minlength=(int(group.max()) + 1) * k).reshape(-1, k)
    return int(counts.max(axis=1).sum())


# -- trees ------------------------------------------------------------------------------------
def _literal_node(node: n.Expr, value: float) -> n.Expr:
    """The node a moved threshold becomes, as its edited text parses: the
    spelling of the sign is kept where the sign is (``-(3)`` stays a negation),
    a number whose sign flips is a plain number."""
    old = literal_value(node)
    if isinstance(node, n.Neg) and old is not None and _same_sign(old, value):
        return replace(node, operand=_literal_node(node.operand, -value))
    return n.Number(value, node.span)


def _same_sign(a: float, b: float) -> bool:
    return math.copysign(1.0, a) == math.copysign(1.0, b)


# -- text -------------------------------------------------------------------------------------
@dataclass(frozen=True, order=True)
class _Edit:
    start: int  # offsets into the text
    end: int
    text: str = field(compare=False)


def _offsets(text: str) -> list[int]:
    starts = [0]
    starts += [i + 1 for i, ch in enumerate(text) if ch == "\n"]
    return starts


def _offset(starts: list[int], line: int, column: int) -> int:
    return starts[line - 1] + column - 1


_MAGNITUDE = re.compile(r"(\d+(\.\d*)?|\.\d+)([eE][-+]?\d+)?$")


def _literal_edit(node: n.Expr, value: float, text: str, starts: list[int], scale: float = 1.0) -> _Edit:
    """The edit that writes ``value`` (SI; written in the unit of ``scale``) where ``node`` is written."""
    a = _offset(starts, node.span.line, node.span.column)
    b = _offset(starts, node.span.end_line, node.span.end_column)
    old = literal_value(node)
    assert old is not None
    shown = written_value(value, scale)
    if not _same_sign(old, value):
        return _Edit(a, b, number(shown))
    if isinstance(node, n.Neg):
        return _literal_edit(node.operand, -value, text, starts, scale)
    found = _MAGNITUDE.search(text[a:b])
    if found is None:  # never for parsed text; the check after writing would say so
        return _Edit(a, b, number(shown))
    return _Edit(a + found.start(), b, number(abs(shown)))


def _change(site: Site, node: n.Expr, value: float, interval: tuple[float, float], source: str) -> Change:
    old_text = new_text = ""
    if source:
        starts = _offsets(source)
        edit = _literal_edit(node, value, source, starts, site.scale)
        old_text, new_text = source[edit.start:edit.end], edit.text
    return Change(site.span, site.comparison, site.value, value, interval, site.unit, site.feature, site.op,
                  site.left, site.branch, old_text, new_text, site.scale)


_COND = "__ldips_repair_condition__"


def _extension_edits(cond: n.Expr, connective: str, predicate: n.Expr, starts: list[int]) -> list[_Edit]:
    """Insertions around a condition's text that make it ``cond CONNECTIVE predicate``
    (the joined tree of :func:`_join`), parenthesising the old condition only
    where the connective binds tighter (``a || b`` grown by ``&&``)."""
    joined = pretty_expr(_join(connective, n.Name(_COND), predicate))
    tail = joined[len(_COND):]
    assert joined.startswith(_COND)
    a = _offset(starts, cond.span.line, cond.span.column)
    b = _offset(starts, cond.span.end_line, cond.span.end_column)
    if connective == "&&" and isinstance(cond, n.Logic) and cond.op == "||":
        return [_Edit(a, a, "("), _Edit(b, b, ")" + tail)]
    return [_Edit(b, b, tail)]


def _join(connective: str, cond: n.Expr, predicate: n.Expr) -> n.Expr:
    """``cond CONNECTIVE predicate`` as the text ``C && a && b`` parses (left-nested):
    a predicate that is itself a chain of the same connective is appended term by term."""
    op_terms: list[n.Expr] = []

    def terms(e: n.Expr) -> None:
        if isinstance(e, n.Logic) and e.op == connective:
            terms(e.left)
            op_terms.append(e.right)
        else:
            op_terms.append(e)

    terms(predicate)
    out = cond
    for t in op_terms:
        out = n.Logic(connective, out, t)
    return out


def set_thresholds(program: n.AspFile, values: Mapping[int, float],
                   header: Header | None = None) -> tuple[str, n.AspFile, bool]:
    """``program``'s text with threshold ``i`` (reading order, :func:`find_sites`)
    set to ``values[i]`` (SI; written in its declared unit given ``header``): (the
    text, the tree it parses to, whether the text was edited in place rather than printed)."""
    assert program.policy is not None
    sites, nodes = find_sites(program.policy, *((header.input_types, header.unit_of) if header else ()))
    policy = n.substitute_policy(program.policy, {id(nodes[i]): _literal_node(nodes[i], v) for i, v in values.items()})
    repaired = replace(program, policy=policy)
    text, in_place, _note = _write(program, repaired, nodes, values, (), header, sites)
    return text, replace(repaired, source_text=text), in_place


def _write(original: n.AspFile, repaired: n.AspFile, nodes: Sequence[n.Expr], moved: Mapping[int, float],
           grown: Sequence[tuple[Extension, n.Expr]], header: Header | None = None,
           sites: Sequence[Site] = ()) -> tuple[str, bool, str]:
    """(text, edited in place, note): the input text with the edits, parsed back
    to check that it is the repaired program; else the repaired tree printed.

    Text. The written program is the input text with each moved number's
    characters replaced: comments, blank lines, parentheses and layout stay
    byte for byte. A number keeps its sign's spelling (``-3`` -> ``-2.5``,
    ``-(3)`` -> ``-(2.5)``); a number whose sign flips is written whole
    (``-(3)`` -> ``0.5``). The edited text is parsed back and must give the
    repaired tree; if it ever does not (or the tree was not parsed from
    text) the program is printed instead, with a note. Numbers are SI in the trees and
    written in their declared units (``header``) in the text."""
    from ldips.lang.diagnostics import Diagnostics
    from ldips.lang.parser import parse
    from ldips.lang.source import SourceFile

    source = original.source_text
    def printed() -> str:
        return asp_file(repaired if header is None else to_written(repaired, header), keep_header_text=True)

    if not source:
        return printed(), False, \
            "the program was not parsed from text, so it is printed, not edited"
    if not moved and not grown:
        return source, True, ""
    starts = _offsets(source)
    edits = [_literal_edit(nodes[i], v, source, starts, sites[i].scale if sites else 1.0) for i, v in moved.items()]
    assert original.policy is not None
    for ext, predicate in grown:
        edits += _extension_edits(original.policy.branches[ext.branch].cond, ext.connective, predicate, starts)
    text = source
    # From the end, so that earlier offsets stay valid; at one offset the
    # replacement goes first, then the insertion that comes before it.
    for edit in sorted(edits, reverse=True):
        text = text[:edit.start] + edit.text + text[edit.end:]
    back = parse(SourceFile("<repaired>", text), Diagnostics())
    if back is not None and header is not None:
        back = to_si(back, header)
    if back is None or back.decls != repaired.decls or back.policy != repaired.policy:
        return printed(), False, (
            "the edited text did not read back as the repaired program, so the program is printed instead "
            "(please report this)")
    return text, True, ""


# -- structure ------------------------------------------------------------------------------------
def _extend(program: Checked, fit: _Fit, ctx: _Fitting, limits: Limits,
            balanced: bool) -> tuple[_Fit, list[tuple[Extension, n.Expr]], list[str]]:
    """Structure (``extend``). Where thresholds are not enough, a branch's
    condition may grow by one conjunct (``C && P``: fire on fewer rows) or
    disjunct (``C || P``: on more), with ``P`` synthesized by the L3 predicate
    search (:func:`_synthesize_predicate`, the one adapter to
    :mod:`ldips.synth.run`) on exactly the rows where firing the branch or falling
    through makes the difference. An extension is kept only if it decides at
    least ``min_gain`` more correction rows and, when the corrections hold two
    or more episodes, strictly more rows of held-out episodes (every third
    episode, which the search does not see).

    Each branch in turn, top to bottom: its condition ``C`` grown to ``C && P``
    or ``C || P``, the thresholds fitted again; kept when the best such fit
    decides at least ``min_gain`` more rows than the fit before it and more rows
    of the held-out episodes. Returns the fit after, the extensions with their
    predicates, and notes on those refused.

    ``P`` is synthesized on the training episodes' rows where it decides the
    outcome: those ``C`` holds on (for ``&&``; fails on, for ``||``) among the
    rows reaching the branch, where firing the branch and falling through
    differ in being right. Those rows are found against the structure with its
    thresholds as written and, when they moved, as moved; the thresholds the
    user may move are fitted again around the grown condition (``P``'s own
    are synthesized, and stay)."""
    demos, weight = ctx.demos, ctx.weight
    min_gain = limits.min_gain if limits.min_gain is not None else max(3.0, math.ceil(0.01 * demos.n))
    held = _held_out(demos)
    train = ~held if held is not None else np.ones(demos.n, dtype=bool)
    held_episodes = 0 if held is None or demos.episode is None else int(np.unique(demos.episode[held]).size)
    grown: list[tuple[Extension, n.Expr]] = []
    notes: list[str] = []
    for i in range(len(fit.structure.branches)):
        best: tuple[float, float | None, str, n.Expr, _Fit] | None = None
        tried: set[tuple[str, n.Expr]] = set()
        bases = [fit.structure] + ([fit.policy] if fit.moved else [])
        for base in bases:
            for connective in ("&&", "||"):
                rows = _deciding_rows(base, i, connective, ctx)
                if rows is None:
                    continue
                matter, fixable = rows
                if float(weight[fixable].sum()) < min_gain or not (fixable & train).any():
                    continue  # too few rows for this connective to win, whatever P is
                predicate = _synthesize_predicate(program, base, i, connective, demos.subset(matter & train),
                                                  limits, balanced)
                if predicate is None or (connective, predicate) in tried:
                    continue
                tried.add((connective, predicate))
                b = fit.structure.branches[i]
                structure = replace(fit.structure, branches=fit.structure.branches[:i] + (
                    replace(b, cond=_join(connective, b.cond, predicate)),) + fit.structure.branches[i + 1:])
                candidate = _fit(structure, ctx)
                delta = weight * (candidate.correct.astype(np.float64) - fit.correct.astype(np.float64))
                gain = float(delta.sum())
                gain_held = None if held is None else float(delta[held].sum())
                if best is None or gain > best[0] + 1e-9:
                    best = (gain, gain_held, connective, predicate, candidate)
        if best is None:
            continue
        gain, gain_held, connective, predicate, candidate = best
        b = fit.structure.branches[i]
        what = f"branch {i + 1} ({b.action}) {connective} {pretty_expr(predicate)}"
        if gain < min_gain - 1e-9:
            if gain > 0:
                notes.append(f"--extend: {what} would decide {_rows(gain)} more row(s), fewer than --min-gain "
                             f"{_rows(min_gain)}; not applied")
            continue
        if gain_held is not None and gain_held <= 0:
            notes.append(f"--extend: {what} decides {_rows(gain)} more row(s) but {_rows(gain_held)} more on the "
                         f"{held_episodes} held-out episode(s); not applied")
            continue
        grown.append((Extension(i, b.action, connective, pretty_expr(predicate), pretty_expr(b.cond),
                                pretty_expr(candidate.structure.branches[i].cond), b.cond.span, gain, gain_held,
                                held_episodes), predicate))
        fit = replace(candidate, notes=fit.notes + candidate.notes)
    return fit, grown, notes


def _deciding_rows(policy: n.Policy, i: int, connective: str,
                   ctx: _Fitting) -> tuple[np.ndarray, np.ndarray] | None:
    """(rows where ``P`` in ``C CONNECTIVE P`` of branch ``i`` decides whether a row
    is right, those of them that are wrong now), or None if there are none."""
    demos, actions = ctx.demos, ctx.actions
    b = policy.branches[i]
    claimed = np.zeros(demos.n, dtype=bool)
    for earlier in policy.branches[:i]:
        claimed |= eval_values(earlier.cond, demos.inputs, demos.start, actions)
    fire = eval_values(b.cond, demos.inputs, demos.start, actions)
    rest = decide_all(replace(policy, branches=policy.branches[i + 1:]), actions, demos.inputs, demos.start)
    fire_ok = demos.next == actions.index(b.action)
    fall_ok = rest == demos.next
    # && can only stop the branch firing where it fires now; || only make it fire where it does not.
    region = ~claimed & (fire if connective == "&&" else ~fire)
    matter = region & (fire_ok != fall_ok)
    if not matter.any():
        return None
    return matter, matter & (fall_ok if connective == "&&" else fire_ok)


def _held_out(demos: Demos) -> np.ndarray | None:
    """Rows of every third episode (the 2nd, 5th, 8th, ... by id), when there are
    two episodes or more: the extension search does not see them."""
    if demos.episode is None:
        return None
    ids = np.unique(demos.episode)
    if ids.size < 2:
        return None
    return np.isin(demos.episode, ids[1::3])


def _synthesize_predicate(program: Checked, policy: n.Policy, branch: int, connective: str, rows: Demos,
                          limits: Limits, balanced: bool) -> n.Expr | None:
    """The one adapter to synthesis: the predicate ``P`` that L3 (:func:`ldips.synth.run.synthesize`)
    fills into ``policy`` with branch ``branch``'s condition ``C`` made
    ``C CONNECTIVE ?b``, from ``rows``; None when it finds nothing but a constant."""
    from ldips.synth import run as synth
    from ldips.lang.checker import check
    from ldips.lang.diagnostics import Diagnostics

    b = policy.branches[branch]
    sketch = replace(b, cond=n.Logic(connective, b.cond, n.Hole("b", "repair_extension")))
    sketch_policy = replace(policy, branches=policy.branches[:branch] + (sketch,) + policy.branches[branch + 1:])
    checked = check(n.AspFile(program.file.decls, sketch_policy, header_text=program.file.header_text),
                    "<repair --extend>", Diagnostics())
    if checked is None:
        return None
    checked = replace(checked, header=program.header)
    options = synth.Options(depth=limits.depth, predicate_depth=limits.atoms, min_accuracy=1.0, balanced=balanced,
                            timeout_s=limits.timeout_s, cv=0)
    try:
        result = synth.synthesize(checked, rows, options)
    except (SynthesisError, ValueError):
        return None
    assert result.program.policy is not None
    cond = result.program.policy.branches[branch].cond
    if not (isinstance(cond, n.Logic) and cond.op == connective and cond.left == b.cond):
        return None
    return None if isinstance(cond.right, n.BoolLit) else cond.right


# -- showing it ------------------------------------------------------------------------------------
def report_lines(result: Repair, filename: str) -> list[str]:
    """The repair as text: accuracy before and after, each moved threshold with
    its unit and place, each extension, the notes."""
    b, a = result.before, result.after
    mid = result.after_thresholds
    lines = [f"accuracy on the corrections {b.accuracy:.4f} ({b.correct}/{b.rows} rows) -> {a.accuracy:.4f} "
             f"({a.correct}/{a.rows}); balanced {b.balanced_accuracy:.4f} -> {a.balanced_accuracy:.4f}"]
    if result.extensions and mid is not None:
        lines.append(f"  (moving thresholds alone: {mid.accuracy:.4f} ({mid.correct}/{mid.rows}))")
    fixed = len(result.sites) - len(result.movable)
    lines.append(f"thresholds moved: {len(result.changes)} of {len(result.movable)} that may move"
                 + (f" ({fixed} held by --only)" if fixed else ""))
    for c in result.changes:
        lo, hi = c.interval
        lines.append(f"  {filename}:{c.span.line}:{c.span.column} {c.describe()}  "
                     f"(any value in ({c.quantity(lo)}, {c.quantity(hi)}) decides the corrections alike)")
    if result.extensions:
        lines.append(f"conditions extended: {len(result.extensions)}")
        for e in result.extensions:
            lines.append(f"  {filename}:{e.span.line}:{e.span.column} {e.describe()}")
    lines += [f"note: {note}" for note in result.notes]
    return lines


def annotate(result: Repair) -> str:
    """The written program with a trailing comment on each line where a threshold
    moved or a condition grew; comments do not change the program."""
    if not result.edited_in_place:
        return result.text
    notes: dict[int, list[str]] = {}
    for c in result.changes:
        lo, hi = c.interval
        notes.setdefault(c.span.line, []).append(
            f"{c.comparison}: {c.quantity(c.old)} -> {c.quantity(c.new)}, any value in "
            f"({c.quantity(lo)}, {c.quantity(hi)}) keeps these decisions")
    for e in result.extensions:
        notes.setdefault(e.span.end_line, []).append(f"extended by `{e.connective} {e.predicate}`: +{_rows(e.gain)} rows")
    lines = result.text.split("\n")
    for line, ns in notes.items():
        if 1 <= line <= len(lines):
            lines[line - 1] += "  # " + "; ".join(ns)
    return "\n".join(lines)
