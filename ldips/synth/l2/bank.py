"""Features (LDIPS-L2): dimension-correct scalar expressions, and the bank that serves them.

Takes: a :class:`Header` (typed inputs, allowed operators), the input
columns of the training rows, a depth bound, pruning switches and a memory
budget.
Returns: :class:`FeatureBank`, asked by the predicate search for the best
atoms ``feature < x`` / ``feature > x`` for a :class:`Goal`, and, for tests
and tools, :func:`enumerate_features` (every feature to a depth, as a
:class:`FeatureSet`).

Shaped so because the features of depth 3 and beyond outgrow memory: the
shallow depths are enumerated whole (each candidate's algebraic normal form,
:mod:`ldips.synth.l2.normal`, computed before its values, so rewrites of a
feature are never built), the deeper ones are grown per goal from the
features that score best on it, and rows beyond :data:`SCREEN_ROWS` are
ranked on a fixed sample. How enumeration orders candidates and how a
growth chooses them: :func:`enumerate_features` and :class:`FeatureBank`.
"""

from __future__ import annotations

import hashlib
import itertools
import math
import os
from collections.abc import Callable, Collection, Iterator, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import assert_never

import numpy as np

from ldips.lang import nodes as n
from ldips.lang import ops
from ldips.synth.l1.cuts import BLOCK_ELEMENTS, DIGITS, SortedFeatures, cut_detail, score_block
from ldips.lang.dims import Dim
from ldips.lang.header import Header
from ldips.lang.interp import apply, values as eval_values
from ldips.synth.l2.normal import Atoms, Form, apply as form_apply, leaf
from ldips.synth.options import MAX_FEATURES
from ldips.lang.types import Num, Vec

#: Rows beyond which features are enumerated and ranked on a sample of rows.
SCREEN_ROWS = 16_384
#: Candidates built per goal and depth when growing guided.
GROW_CANDIDATES = 60_000
#: Features a growth adds to the bank (per goal and depth).
GROW_KEEP = 512
#: Goal rows a growth's candidates are first scored on; the best RESCORE again on all.
PRESCREEN_ROWS = 512
RESCORE = 1_024
#: With screening, this many of a goal's best features are scored again on all its rows.
FINALISTS = 64
#: Bytes per row of a kept scalar (float64 values, int32 order, a cut flag) and vector.
SCALAR_BYTES = 8 + 4 + 1
VECTOR_BYTES = 16


def default_memory_bytes() -> int:
    """The default budget: an eighth of the machine's memory, at most 1000 MB (the
    same on every machine of 8 GB or more, so that results do not depend on it)."""
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):
        total = 8 << 30
    return int(min(1_000_000_000, total // 8))


@dataclass(frozen=True, eq=False)
class Feature:
    """One enumerated expression (printed smallest: the first built of its normal form)."""

    expr: n.Expr
    kind: str  # "num" | "vec"
    dim: Dim
    depth: int
    size: int
    #: values on every row, set by :func:`enumerate_features` only (the bank's
    #: features carry none: ask :meth:`FeatureBank.values`)
    values: np.ndarray | None = field(default=None, repr=False, compare=False)

    @property
    def text(self) -> str:
        from ldips.lang.pretty import expr as pretty_expr

        return pretty_expr(self.expr)


@dataclass(frozen=True)
class FeatureSet:
    """Every feature to a depth (:func:`enumerate_features`)."""

    scalars: tuple[Feature, ...]
    #: type-correct expressions built per depth, before any value was computed
    built: Mapping[int, int]
    #: features (scalar and vector) yielded per depth: after dropping repeated
    #: normal forms, constant ones and, with signature pruning, equal-valued ones
    kept: Mapping[int, int]
    truncated: bool = False
    #: the vector features built on the way (operands of the scalar ones)
    vectors: tuple[Feature, ...] = field(default=(), repr=False)

    @property
    def total_enumerated(self) -> int:
        """The paper's "features enumerated": every feature the enumerator yields."""
        return sum(self.kept.values())

    def of_dim(self, dim: Dim | None) -> list[Feature]:
        return [f for f in self.scalars if dim is None or f.dim == dim]


# -- enumeration -----------------------------------------------------------------------------
#: A fixed order of features: (size, depth, 0 unary | 1 binary, operand keys..., operator).
#: It is the order the exhaustive enumeration builds them in, so a feature grown for a
#: goal compares with the others as it would had its depth been enumerated whole.
OrderKey = tuple


@dataclass(eq=False)
class _Node:
    feature: Feature
    form: Form
    values: np.ndarray  # on the enumeration's rows: (rows,) or (rows, 2)
    okey: OrderKey

    @property
    def pkey(self) -> tuple:
        """This feature's place among operands (by depth, then as built)."""
        return (self.feature.depth, self.okey)


def _digest(kind: str, dim: Dim | None, v: np.ndarray) -> bytes:
    q = v.astype(np.float32)
    q[np.isnan(q)] = np.nan  # one NaN bit pattern
    q[q == 0] = 0.0  # -0.0 and 0.0 alike
    h = hashlib.blake2b(digest_size=16)
    h.update(f"{kind}|{dim}|".encode())
    h.update(q.tobytes())
    return h.digest()


def _is_useless(v: np.ndarray) -> bool:
    finite = np.isfinite(v)
    if not finite.any():
        return True
    f = v[finite]
    return bool(np.all(f == f.flat[0])) and bool(finite.all())


def _node(op: ops.Op, args: list[n.Expr]) -> n.Expr:
    match op.syntax:
        case "infix":
            return n.Binary(op.name, args[0], args[1])
        case "call":
            return n.Call(op.name, tuple(args))
        case "field":
            return n.Field(args[0], op.field)
        case _:
            assert_never(op.syntax)


@dataclass(frozen=True)
class _Made:
    feature: Feature
    form: Form | None  # None: a constant (``a / a``)
    okey: OrderKey
    fresh: bool  # its normal form was not built before

    @property
    def new(self) -> bool:
        return self.fresh and self.form is not None


class _Space:
    """The enumeration's state: features per depth, normal forms and signatures seen, counts."""

    def __init__(self, header: Header, inputs: Mapping[str, np.ndarray], dim_pruning: bool, sig_pruning: bool,
                 nf_pruning: bool = True) -> None:
        allowed = set(header.ops)
        self.dim_pruning = dim_pruning
        self.sig_pruning = sig_pruning
        self.nf_pruning = nf_pruning
        self.unary = sorted((op for op in ops.TABLE if op.arity == 1 and op.name in allowed),
                            key=lambda op: op.syntax == "field")  # stable: table order within each group
        self.binary = [op for op in ops.TABLE if op.arity == 2 and op.name in allowed]
        self._op_index = {**{op.name: i for i, op in enumerate(self.unary)},
                          **{op.name: i for i, op in enumerate(self.binary)}}
        self.atoms = Atoms()
        self.forms: set[tuple] = set()
        self.sigs: set[bytes] = set()
        self.levels: list[list[_Node]] = [[]]
        self.built: dict[int, int] = {}
        self.kept: dict[int, int] = {}
        self.rows = 0
        self.out_of_memory = False  # the last level stopped on a MemoryError
        self.out_of_time = False  # ... or because the caller's time was up
        first = []
        for i, (name, typ) in enumerate(header.inputs):
            if not isinstance(typ, (Num, Vec)) or name not in inputs or typ.dim is None:
                continue
            kind = "vec" if isinstance(typ, Vec) else "num"
            values = np.asarray(inputs[name], dtype=np.float64)
            self.rows = int(values.shape[0])
            first.append(_Node(Feature(n.Name(name), kind, typ.dim, 1, 1), leaf(self.atoms, name, kind), values,
                               (1, 1, 0, i)))
        self.built[1] = len(first)
        level1 = []
        for node in first:
            # Inputs are kept even when constant (they are operands); the bank drops constant scalars.
            self.forms.add(node.form.key)
            if self.sig_pruning:
                sig = _digest(node.feature.kind, node.feature.dim if dim_pruning else None, node.values)
                if sig in self.sigs:
                    continue
                self.sigs.add(sig)
            level1.append(node)
        self.levels.append(level1)
        self.kept[1] = len(level1)

    # -- candidates --------------------------------------------------------------------------
    def make(self, op: ops.Op, args: tuple[_Node, ...]) -> _Made | None:
        """``op`` on ``args`` if kinds (and, with pruning, dimensions) fit: the
        feature (without values), its normal form, its order key, and whether
        the form is new (only then is it worth computing values)."""
        sig = op.signature(tuple(a.feature.kind for a in args))
        if sig is None:
            return None
        dims = [a.feature.dim for a in args]
        dim = op.rule.apply(dims)
        if dim is None:
            if self.dim_pruning:
                return None
            dim = op.rule.loose(dims)
        form = form_apply(self.atoms, op, tuple(a.form for a in args))
        depth = 1 + max(a.feature.depth for a in args)
        size = 1 + sum(a.feature.size for a in args)
        okey = (size, depth, len(args) - 1, *(a.pkey for a in args), self._op_index[op.name])
        fresh = form is not None and (not self.nf_pruning or form.key not in self.forms)
        return _Made(Feature(_node(op, [a.feature.expr for a in args]), sig.result, dim, depth, size), form, okey, fresh)

    def stream(self, d: int) -> Iterator[tuple[ops.Op, tuple[_Node, ...]]]:
        """Every type-correct candidate of depth exactly ``d``, in order of size (see
        the module docstring); nothing is listed beyond the operands by size."""
        prev = self.levels[d - 1]
        below = [f for level in self.levels[1:d] for f in level]
        if not below:
            return
        by_size: dict[int, list[tuple[int, _Node]]] = {}
        for j, b in enumerate(below):
            by_size.setdefault(b.feature.size, []).append((j, b))
        top = max(by_size)
        prev_sizes = {a.feature.size for a in prev}
        for total in range(2, 2 * top + 2):
            if total - 1 in prev_sizes:
                for a in prev:
                    if a.feature.size == total - 1:
                        for op in self.unary:
                            yield op, (a,)
            for i, a in enumerate(below):
                partners = by_size.get(total - 1 - a.feature.size)
                if not partners:
                    continue
                a_prev = a.feature.depth == d - 1
                for j, b in partners:
                    if not a_prev and b.feature.depth != d - 1:
                        continue
                    for op in self.binary:
                        if i == j and not op.pairs_with_itself:
                            continue  # x - x, x / x, dist(u, u): constants; x + x: x scaled
                        if op.commutative and (a.feature.kind, i) > (b.feature.kind, j):
                            continue  # the other order is built (scalar first for scalar * vector)
                        yield op, (a, b)

    def bound(self, d: int) -> tuple[int, int]:
        """An upper bound on the (scalar, vector) candidates of depth ``d``, from
        operand counts grouped by kind, dimension and depth (no candidate built)."""
        groups: dict[tuple[str, Dim, bool], int] = {}
        for level in self.levels[1:d]:
            for f in level:
                key = (f.feature.kind, f.feature.dim, f.feature.depth == d - 1)
                groups[key] = groups.get(key, 0) + 1
        out = {"num": 0, "vec": 0}
        for (kind, dim, is_prev), count in groups.items():
            if not is_prev:
                continue
            for op in self.unary:
                sig = op.signature((kind,))
                if sig is not None and (op.rule.apply([dim]) is not None or not self.dim_pruning):
                    out[sig.result] += count
        items = list(groups.items())
        for op in self.binary:
            for (ka, da, pa), ca in items:
                for (kb, db, pb), cb in items:
                    if not (pa or pb):
                        continue
                    sig = op.signature((ka, kb))
                    if sig is None or (self.dim_pruning and op.rule.apply([da, db]) is None):
                        continue
                    pairs = ca * cb
                    if op.commutative and ka == kb:
                        pairs = (pairs + 1) // 2 + ca  # at most half, plus the diagonal
                    out[sig.result] += pairs
        return out["num"], out["vec"]

    def signature(self, f: Feature, values: np.ndarray) -> bytes | None:
        """The digest signature pruning knows equal values by (its dimension too, with
        dimension pruning); None without signature pruning."""
        return _digest(f.kind, f.dim if self.dim_pruning else None, values) if self.sig_pruning else None

    def admit(self, made: _Made, values: np.ndarray) -> bool:
        """Record the candidate's form; True if it is kept (not constant, a new signature)."""
        assert made.form is not None
        self.forms.add(made.form.key)
        if _is_useless(values):
            return False
        sig = self.signature(made.feature, values)
        if sig is not None:
            if sig in self.sigs:
                return False
            self.sigs.add(sig)
        return True

    def level(self, d: int, room: int | None, max_new: int | None,
              expired: Callable[[], bool] | None = None) -> tuple[list[_Node], tuple[int, int] | None]:
        """Depth ``d`` exhaustively; stops (returning the (depth, size) reached) when
        the kept features would pass ``room`` bytes or ``max_new`` features, or ``expired()``."""
        new: list[_Node] = []
        built = 0
        used = 0
        stopped = None
        self.out_of_memory = False
        self.out_of_time = False
        size = 0
        try:
            for count, (op, args) in enumerate(self.stream(d)):
                if expired is not None and count % 1024 == 1023 and expired():
                    self.out_of_time = True
                    stopped = (d, size)
                    break
                made = self.make(op, args)
                if made is None:
                    continue
                built += 1
                if not made.new:
                    continue
                size = made.feature.size
                cost = self.rows * (SCALAR_BYTES if made.feature.kind == "num" else VECTOR_BYTES)
                if (room is not None and used + cost > room) or (max_new is not None and len(new) >= max_new):
                    stopped = (d, size)
                    break
                values = apply(op, [a.values for a in args])
                if not self.admit(made, values):
                    continue
                assert made.form is not None  # made.new
                new.append(_Node(made.feature, made.form, values, made.okey))
                used += cost
        except MemoryError:
            # The process hit its limit before the budget did (a smaller ulimit, other
            # work): keep what was built, as if the budget had been reached here.
            self.out_of_memory = True
            stopped = (d, size)
        self.built[d] = built
        self.kept[d] = len(new)
        self.levels.append(new)
        return new, stopped


def enumerate_features(
    header: Header,
    inputs: Mapping[str, np.ndarray],
    depth: int = 3,
    *,
    dim_pruning: bool = True,
    sig_pruning: bool = True,
    nf_pruning: bool = True,
    max_features: int = MAX_FEATURES,
) -> FeatureSet:
    """Every feature to ``depth`` (at most ``max_features``), with no memory budget.

    Depth 1 is the inputs; an expression of depth d applies one operator to
    operands of depth < d, at least one of depth d - 1. Candidates of a depth
    are *streamed* in order of size (never listed all at once): within a size,
    unary operators on the previous depth's features first (functions, then
    field projections), then operator pairs ``(a, b)`` in order of ``a`` then
    ``b``, operators in table order. Each candidate's normal form is computed
    from its operands' before any value is: a form already built is skipped,
    so ``v_ego * v_rear / (gap_front * v_rear)`` is never built beside
    ``v_ego / gap_front``, and of ``f``, ``-f`` and ``2 f`` (which decide the
    same atoms) only the first built is kept. Values are then computed once per
    expression from its operands' arrays (numpy, all rows at once); with
    signature pruning one expression is kept per distinct value vector (NaN
    aware, within float32 precision; a 128-bit digest of it is remembered), the
    smallest since candidates come in order of size. Constant and all-NaN
    features are dropped. With normal-form pruning off (``nf_pruning``) every
    expression is built, equal normal forms too (Table 2's "none"). With dimension pruning off, ``+ - < >`` accept any two
    dimensions (types only), as in the paper's ablation."""
    space = _Space(header, inputs, dim_pruning, sig_pruning, nf_pruning)
    truncated = False
    total = space.kept[1]
    for d in range(2, depth + 1):
        new, stopped = space.level(d, None, max_features - total)
        total += len(new)
        if stopped is not None:
            truncated = True
            break
    nodes = [x for level in space.levels for x in level]
    scalars = sorted((x for x in nodes if x.feature.kind == "num" and not _is_useless(x.values)),
                     key=lambda x: x.okey)
    valued = [replace(x.feature, values=x.values) for x in scalars]
    vectors = tuple(replace(x.feature, values=x.values) for x in nodes if x.feature.kind == "vec")
    return FeatureSet(tuple(valued), dict(space.built), dict(space.kept), truncated, vectors)


# -- the bank the predicate search asks for atoms ----------------------------------------------
@dataclass(frozen=True, eq=False)
class Goal:
    """What an atom ``feature < x`` / ``feature > x`` should decide.

    ``rows`` index the training rows the bank was built on (a row listed
    twice counts twice); ``want`` is the value the atom should take on each,
    ``weight`` what deciding it as wanted is worth. ``dim`` restricts the
    answer to features of that dimension (a typed ``?e``)."""

    rows: np.ndarray  # int64 (k,)
    want: np.ndarray  # bool (k,)
    weight: np.ndarray  # float64 (k,), >= 0
    dim: Dim | None = None

    @staticmethod
    def on(mask: np.ndarray, want: np.ndarray, weight: np.ndarray | None = None, dim: Dim | None = None) -> Goal:
        """A goal from whole-table arrays: the rows where ``mask`` holds, with
        ``want`` and ``weight`` (default 1) read at those rows."""
        rows = np.flatnonzero(mask)
        w = np.ones(len(rows)) if weight is None else np.asarray(weight, dtype=np.float64)[rows]
        return Goal(rows.astype(np.int64), np.asarray(want, dtype=bool)[rows], w, dim)


@dataclass(frozen=True)
class AtomChoice:
    """One answer of :meth:`FeatureBank.best_atoms`."""

    feature: Feature
    upper: bool  # True: feature < x; False: feature > x
    score: float  # weighted goal rows decided as wanted by the best threshold
    lo: float  # the values of the two goal rows around the best cut: the threshold
    hi: float  # lies in (lo, hi] for ``<`` and in [lo, hi) for ``>``; +-inf at an end
    feature_id: int = -1  # the id to pass to values(), feature() and `exclude`


@dataclass(frozen=True)
class FeatureStats:
    """What the bank built and kept, per depth, and what it holds in memory."""

    built: Mapping[int, int]  # type-correct candidates built per depth (enumerated and grown)
    kept: Mapping[int, int]  # features kept per depth (after pruning)
    truncated: bool = False
    truncated_at: tuple[int, int] | None = None  # (depth, size) where the budget stopped the search
    memory_bytes: int = 0  # bytes of feature values and sorted orders held
    budget_bytes: int | None = None
    exhaustive_depth: int = 0  # depths 1..this are enumerated whole; deeper ones grown per goal
    growths: int = 0  # goals the deeper depths were grown for
    screen_rows: int = 0  # rows features are ranked on (all the rows, or a sample)

    @property
    def total_enumerated(self) -> int:
        return sum(self.kept.values())


class FeatureBank:
    """Scalar features of the training rows, asked for the best atoms for a goal.

    A depth is enumerated *exhaustively* (as :func:`enumerate_features` does:
    every feature kept, its values and one sorted row order held) when a bound
    on its candidates' memory fits what is left of the budget (depth 2 always,
    within it); the deeper depths are *grown per goal* (guided): asked for a
    goal, the bank builds depth d + 1 from the ``K`` enumerated features that
    score best on it, paired with its ``P = 4 K`` best and with every input
    (with ``K x P`` within :data:`GROW_CANDIDATES`), a block at a time
    (:func:`grow_candidates`: one operator, one left, all partners: one numpy
    call) on a fixed sample of the goal's rows (:func:`score_on_sample`); the
    best by the sample are built as expressions (normal form, order key),
    scored again on all the goal's rows, and the best :data:`GROW_KEEP`
    admitted (:meth:`_admit_grown`); depth d + 2 grows likewise from those
    (``--depth 4``: a stopping distance ``sq(vel) / (dec * (target - pos))``).
    Where ``K`` and ``P`` reach every enumerated feature the growth is
    exhaustive, and the bank answers exactly as if the depth had been
    enumerated (test_bank.py). Each goal's answer depends on that goal alone —
    the features grown for it are remembered by the goal; a feature another
    goal grew is shared where it is the one the enumeration would have kept.

    When even a depth the bank must hold whole does not fit, its enumeration
    stops at a size, stated by warning W502 (``warnings``); so does growth once
    the budget is spent. Running out of memory before the budget does (a lower
    process limit) stops the same way, with W503, never with a traceback; so
    does the caller's clock (``expired``), with W504. With more rows than
    ``screen_rows``, features are enumerated and ranked on a fixed random
    sample of that many rows (the *screen*); the best ones are scored again on
    all of a goal's rows, and values on other rows are recomputed from the
    expressions. Identical inputs give identical answers.

    Feature ids are ``0 .. len(bank) - 1``, fixed once given: the enumerated
    features first (smaller first), then the grown ones as they are grown;
    :meth:`ids` lists them smaller first."""

    def __init__(
        self,
        header: Header,
        inputs: Mapping[str, np.ndarray],
        depth: int = 3,
        *,
        dim_pruning: bool = True,
        sig_pruning: bool = True,
        nf_pruning: bool = True,
        whole_depths: bool = False,
        max_features: int = MAX_FEATURES,
        memory_bytes: int | None = None,
        screen_rows: int = SCREEN_ROWS,
        seed: int = 0,
        expired: Callable[[], bool] | None = None,
    ) -> None:
        self.depth = depth
        #: the caller's clock: when it says time is up, enumeration and growth stop where they are
        self.expired = expired
        self.budget = default_memory_bytes() if memory_bytes is None else int(memory_bytes)
        self.max_features = max_features
        self._inputs = inputs
        self.n_rows = _row_count(inputs)
        #: (code, fields) of warnings for the caller to report (W502: the budget truncated the search)
        self.warnings: list[tuple[str, dict[str, object]]] = []
        if self.n_rows > screen_rows:
            rng = np.random.default_rng(seed)
            self._screen: np.ndarray | None = np.sort(rng.choice(self.n_rows, size=screen_rows, replace=False))
            screened = {k: np.asarray(v)[self._screen] for k, v in inputs.items()}
        else:
            self._screen = None
            screened = dict(inputs)
        self.screen_size = screen_rows if self._screen is not None else self.n_rows
        # A growth first scores its candidates on the goal's rows that come first in this fixed order.
        self._rank = np.random.default_rng(seed + 1).permutation(self.screen_size)
        self._space = _Space(header, screened, dim_pruning, sig_pruning, nf_pruning)
        self.whole_depths = whole_depths
        self._nodes: list[_Node] = []  # scalar features by id
        self._position = np.zeros(0, dtype=np.int64)  # each id's place in the fixed order
        self._sorted: list[SortedFeatures] = []  # their sorted orders, in blocks of consecutive ids
        self._starts: list[int] = [0]
        self._bytes = 0
        self._grown: dict[bytes, list[int]] = {}  # goal digest -> the ids grown for it
        self._grown_forms: dict[tuple, int] = {}  # normal form -> id of the grown feature of that form
        self._grown_sigs: dict[bytes, int] = {}  # value signature -> id, likewise
        self._built_grown: dict[int, int] = {}
        self._kept_grown: dict[int, int] = {}
        self._truncated_at: tuple[int, int] | None = None
        self._enum_truncated = False
        self._full: dict[int, np.ndarray] = {}  # with a screen: values on all rows, recently asked
        self._growths = 0
        self._growth_stopped = False
        self.exhaustive_depth = 1
        self._enumerate()

    # -- building -----------------------------------------------------------------------------
    def _cost(self, kind: str) -> int:
        return self.screen_size * (SCALAR_BYTES if kind == "num" else VECTOR_BYTES)

    def _enumerate(self) -> None:
        space = self._space
        used = sum(self._cost(x.feature.kind) for x in space.levels[1])
        total = space.kept[1]
        for d in range(2, self.depth + 1):
            scalars, vectors = space.bound(d)
            estimate = scalars * self._cost("num") + vectors * self._cost("vec")
            if d > 2 and used + estimate > self.budget and not self.whole_depths:
                break  # grown per goal from here
            # Depth 2 is always enumerated (growth starts from it), within the budget.
            new, stopped = space.level(d, self.budget - used, self.max_features - total, self.expired)
            used += sum(self._cost(x.feature.kind) for x in new)
            total += len(new)
            self.exhaustive_depth = d
            if stopped is not None:
                self._truncated_at = stopped
                self._enum_truncated = True
                code = "W503" if space.out_of_memory else "W504" if space.out_of_time else "W502"
                self.warnings.append((code, {
                    "depth": stopped[0], "size": stopped[1], "kept": total, "budget": _mb(self.budget),
                    "rest": f"larger features of depth {stopped[0]} and deeper ones are not searched",
                }))
                break
        nodes = [x for level in space.levels for x in level if x.feature.kind == "num" and not _is_useless(x.values)]
        nodes.sort(key=lambda x: x.okey)
        self._add(nodes)
        self._enumerated = len(self._nodes)  # ids below this are enumerated, the rest grown
        for level in space.levels:
            for x in level:
                if x.feature.kind == "vec":
                    if self.growing:
                        self._bytes += x.values.nbytes  # operands of the grown depths
                    else:
                        x.values = x.values[:0]  # nothing is built from them any more

    @property
    def complete(self) -> bool:
        """Whether every feature the bank will ever hold is held now (nothing is grown
        per goal): then ``range(len(bank))`` is all of them."""
        return not self.growing

    @property
    def growing(self) -> bool:
        """Whether depths beyond the enumerated ones are grown per goal."""
        return self.exhaustive_depth < self.depth and not self._enum_truncated

    def _add(self, nodes: list[_Node]) -> list[int]:
        first = len(self._nodes)
        self._nodes += nodes
        block = max(1, BLOCK_ELEMENTS // max(self.screen_size, 1))
        for s in range(0, len(nodes), block):
            part = nodes[s : s + block]
            sf = SortedFeatures.build(np.stack([x.values for x in part]))
            self._sorted.append(sf)
            self._starts.append(self._starts[-1] + len(part))
            self._bytes += sf.nbytes + sum(x.values.nbytes for x in part)
        for x in nodes:
            x.values.flags.writeable = False
        if nodes:
            okeys = [x.okey for x in self._nodes]
            self._position = np.empty(len(okeys), dtype=np.int64)
            self._position[sorted(range(len(okeys)), key=okeys.__getitem__)] = np.arange(len(okeys))
        return list(range(first, len(self._nodes)))

    # -- the contract ------------------------------------------------------------------------
    def __len__(self) -> int:
        return len(self._nodes)

    def feature(self, feature_id: int) -> Feature:
        return self._nodes[feature_id].feature

    def values(self, feature_id: int, rows: np.ndarray | None = None) -> np.ndarray:
        """The feature's values on the training rows (``rows``: those rows only). Read-only."""
        if self._screen is None:
            v = self._nodes[feature_id].values
            return v if rows is None else v[rows]
        full = self._full.get(feature_id)
        if full is None:
            if rows is not None and len(rows) < self.n_rows // 4:
                return self._evaluate(feature_id, rows)
            full = self._evaluate(feature_id, None)
            full.flags.writeable = False
            if len(self._full) >= 8:  # a few recent ones, not every feature on every row
                self._full.pop(next(iter(self._full)))
            self._full[feature_id] = full
        return full if rows is None else full[rows]

    def ids(self, dim: Dim | None = None) -> list[int]:
        """Feature ids (of dimension ``dim``, or all) in the bank's fixed order: smaller
        features first, then the order the enumeration builds them in."""
        ids = [i for i, x in enumerate(self._nodes) if dim is None or x.feature.dim == dim]
        return self.sort_ids(ids)

    def sort_ids(self, ids: Collection[int]) -> list[int]:
        """``ids`` in the bank's fixed order (as :meth:`ids` lists them). Ids are
        given as features are grown, so id order is not this order; a search
        that breaks ties by position should put its features in this one, so
        that a grown bank and a whole one lead to the same choices."""
        arr = np.fromiter(ids, dtype=np.int64, count=len(ids))
        return [int(i) for i in arr[np.argsort(self._position[arr], kind="stable")]]

    @property
    def stats(self) -> FeatureStats:
        built = dict(self._space.built)
        kept = dict(self._space.kept)
        for d, c in self._built_grown.items():
            built[d] = built.get(d, 0) + c
        for d, c in self._kept_grown.items():
            kept[d] = kept.get(d, 0) + c
        return FeatureStats(built, kept, self._truncated_at is not None, self._truncated_at, self._bytes,
                            self.budget, self.exhaustive_depth, self._growths, self.screen_size)

    def best_atoms(self, goal: Goal, k: int, *, exclude: Collection[int] = ()) -> list[AtomChoice]:
        """The ``k`` best (feature, direction) pairs for ``goal``: highest score
        first, ties to the smaller feature, then a fixed order (the order the
        enumeration builds features in), then ``<`` before ``>``. ``exclude``:
        feature ids not to answer with."""
        if k <= 0 or goal.rows.size == 0:
            return []
        gain, base = self._screen_gain(goal)
        grown = self._grow(goal, gain, base) if self.growing else []
        skip = set(exclude)
        which = np.array([i for i in itertools.chain(range(self._enumerated), grown)
                          if (goal.dim is None or self._nodes[i].feature.dim == goal.dim) and i not in skip],
                         dtype=np.int64)
        if which.size == 0:
            return []
        up, lo = self._scores(gain, base, which)
        if self._screen is not None:
            which = self._ranked(which, up, lo)[: max(FINALISTS, k)]
            up, lo = self._exact(goal, which)
        return self._answer(goal, k, which, up, lo)

    # -- scoring -------------------------------------------------------------------------------
    def _screen_gain(self, goal: Goal) -> tuple[np.ndarray, float]:
        """The goal as a gain per screen row (rows off the screen left out) and its base."""
        rows, want, weight = goal.rows, goal.want, np.asarray(goal.weight, dtype=np.float64)
        if self._screen is not None:
            pos = np.minimum(np.searchsorted(self._screen, rows), len(self._screen) - 1)
            on = self._screen[pos] == rows
            rows, want, weight = pos[on], want[on], weight[on]
        gain = np.zeros(self.screen_size)
        np.add.at(gain, rows, np.where(want, weight, -weight))
        return gain, float(weight[~want].sum())

    def _scores(self, gain: np.ndarray, base: float, which: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Best (upper, lower) scores of the features ``which`` on the screen rows."""
        live = np.flatnonzero(gain)
        k = len(live)
        if k * max(1.0, math.log2(max(k, 2))) * 2 < self.screen_size:
            # Few goal rows: sorting them per feature beats a pass over every row.
            up = np.empty(len(which))
            lo = np.empty(len(which))
            step = max(1, 4_000_000 // max(k, 1))
            for s in range(0, len(which), step):
                mat = np.stack([self._nodes[i].values[live] for i in which[s : s + step]])
                up[s : s + step], lo[s : s + step] = score_block(mat, gain[live], base)
            return up, lo
        up = np.empty(len(which))
        lo = np.empty(len(which))
        starts = np.asarray(self._starts)
        block_of = np.searchsorted(starts, which, side="right") - 1
        for b in np.unique(block_of):
            sel = np.flatnonzero(block_of == b)
            up[sel], lo[sel] = self._sorted[b].scores(gain, base, which[sel] - starts[b])
        return up, lo

    def _ranked(self, which: np.ndarray, up: np.ndarray, lo: np.ndarray) -> np.ndarray:
        """``which`` best first by either direction's score, ties by the fixed order."""
        best = np.maximum(np.round(up, DIGITS), np.round(lo, DIGITS))
        rank = self._order_rank(which)
        return which[np.lexsort((rank, -best))]

    def _order_rank(self, which: np.ndarray) -> np.ndarray:
        """Positions of features ``which`` in the fixed order (sizes first)."""
        return self._position[which]

    def _exact(self, goal: Goal, which: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Scores of ``which`` on all the goal's rows (with a screen, values recomputed)."""
        w = np.asarray(goal.weight, dtype=np.float64)
        gain = np.where(goal.want, w, -w)
        base = float(w[~goal.want].sum())
        up = np.empty(len(which))
        lo = np.empty(len(which))
        step = max(1, BLOCK_ELEMENTS // max(len(goal.rows), 1))  # a few features at a time: rows may be many
        for s in range(0, len(which), step):
            mat = np.stack([self.values(int(i), goal.rows) for i in which[s : s + step]])
            up[s : s + step], lo[s : s + step] = score_block(mat, gain, base)
        return up, lo

    def _answer(self, goal: Goal, k: int, which: np.ndarray, up: np.ndarray, lo: np.ndarray) -> list[AtomChoice]:
        """The top ``k`` of scored candidates, with each one's threshold interval."""
        ids = np.concatenate([which, which])
        upper = np.concatenate([np.ones(len(which), dtype=bool), np.zeros(len(which), dtype=bool)])
        score = np.round(np.concatenate([up, lo]), DIGITS)
        rank = np.concatenate([self._order_rank(which)] * 2)
        order = np.lexsort((~upper, rank, -score))[:k]
        out = []
        for j in order:
            fid, is_upper = int(ids[j]), bool(upper[j])
            sc, a, b = cut_detail(self.values(fid, goal.rows), goal.want, goal.weight, is_upper)
            out.append(AtomChoice(self._nodes[fid].feature, is_upper, sc, a, b, fid))
        return out

    def _evaluate(self, feature_id: int, rows: np.ndarray | None) -> np.ndarray:
        """A feature's values on any training rows, from its expression."""
        env = self._inputs if rows is None else {k: np.asarray(v)[rows] for k, v in self._inputs.items()}
        count = self.n_rows if rows is None else len(rows)
        out = eval_values(self._nodes[feature_id].feature.expr, env, np.zeros(count, dtype=np.int64), ())
        return np.asarray(out, dtype=np.float64)

    # -- guided growth -------------------------------------------------------------------------
    def _goal_key(self, goal: Goal) -> bytes:
        h = hashlib.blake2b(digest_size=16)
        for arr in (goal.rows.astype(np.int64), goal.want.astype(bool), np.asarray(goal.weight, dtype=np.float64)):
            h.update(np.ascontiguousarray(arr).tobytes())
            h.update(b"|")
        h.update(str(goal.dim).encode())
        return h.digest()

    def _grow(self, goal: Goal, gain: np.ndarray, base: float) -> list[int]:
        """The ids grown for ``goal`` (grown on first asking; see the module docstring)."""
        key = self._goal_key(goal)
        got = self._grown.get(key)
        if got is not None:
            return got
        got = []
        if self.expired is not None and self.expired():
            return got  # time is up: nothing grown (and nothing remembered, should time be found again)
        if not self._growth_stopped and np.any(gain):
            try:
                got = self._grow_for(goal, gain, base)
            except MemoryError:
                self._growth_stopped = True
                self.warnings.append(("W503", {
                    "depth": self.exhaustive_depth + 1, "size": 0, "kept": len(self._nodes), "budget": _mb(self.budget),
                    "rest": "deeper features are no longer grown for later goals",
                }))
        self._grown[key] = got
        self._growths += 1
        return got

    def _grow_for(self, goal: Goal, gain: np.ndarray, base: float) -> list[int]:
        enumerated = np.arange(self._enumerated, dtype=np.int64)
        up, lo = self._scores(gain, base, enumerated)
        ranked = [int(i) for i in self._ranked(enumerated, up, lo)]
        inputs = [i for i in ranked if self._nodes[i].feature.depth == 1]
        lefts_from = ranked
        out: list[int] = []
        for d in range(self.exhaustive_depth + 1, self.depth + 1):
            lefts, partners = _split(lefts_from, ranked, len(self._space.binary) + 1, GROW_CANDIDATES)
            partners = list(dict.fromkeys(partners + inputs))
            added = self._grow_level(d, lefts, partners, gain, base, goal.dim)
            out += added
            if not added or self._growth_stopped:
                break
            lefts_from = added
        return list(dict.fromkeys(out))

    def _grow_level(self, d: int, lefts: list[int], partners: list[int], gain: np.ndarray, base: float,
                    dim: Dim | None) -> list[int]:
        """Depth-``d`` candidates ``op(left)`` and ``op(left, partner)`` (either order),
        plus those from the enumerated vectors (:func:`grow_candidates`), scored on a
        fixed sample of the goal's rows (:func:`score_on_sample`); the best by the
        sample are built as expressions (normal form, order key), scored again on all
        the goal's rows, and the best GROW_KEEP new ones admitted (:meth:`_admit_grown`).
        Returns their ids, best first."""
        space = self._space
        live = np.flatnonzero(gain)
        if len(live) > 2 * PRESCREEN_ROWS:
            sample = live[np.argsort(self._rank[live], kind="stable")[:PRESCREEN_ROWS]]
        else:
            sample = live
        groups = list(grow_candidates(space, self._nodes, d, lefts, partners, dim,
                                      first=d == self.exhaustive_depth + 1))
        built = sum(g.count for g in groups)
        self._built_grown[d] = self._built_grown.get(d, 0) + built
        if not built:
            return []
        first = np.round(score_on_sample(groups, sample, gain[sample]), DIGITS)
        where = np.cumsum([0] + [g.count for g in groups])

        def spec(c: int) -> tuple[ops.Op, tuple[_Node, ...]]:
            k = int(np.searchsorted(where, c, side="right")) - 1
            return groups[k].candidate(c - int(where[k]))

        # The best by the sample (ties at the cut kept), built as expressions; the new ones
        # best first (ties by the fixed order), scored again on all the goal's rows.
        by_score = np.argsort(-first, kind="stable")
        reach = min(len(by_score), 2 * RESCORE)
        if reach < len(by_score):
            reach = int(np.searchsorted(-first[by_score], -first[by_score[reach - 1]], side="right"))
        chosen: list[tuple[float, OrderKey, _Made, tuple[_Node, ...], ops.Op]] = []
        for c in by_score[:reach]:
            op, args = spec(int(c))
            made = space.make(op, args)
            if made is None or not made.new or made.feature.depth != d or made.feature.kind != "num":
                continue
            if dim is not None and made.feature.dim != dim:
                continue
            chosen.append((-float(first[c]), made.okey, made, args, op))
        chosen.sort(key=lambda t: (t[0], t[1]))
        chosen = chosen[:RESCORE]
        if not chosen:
            return []
        cands = [(m, apply(op, [x.values for x in args])) for _, _, m, args, op in chosen]
        cands = [(m, v) for m, v in cands if not _is_useless(v)]
        if not cands:
            return []
        up, lo = score_block(np.stack([v[live] for _, v in cands]), gain[live], base)
        best = np.maximum(np.round(up, DIGITS), np.round(lo, DIGITS))
        okeys = [m.okey for m, _ in cands]
        order = sorted(range(len(cands)), key=lambda j: (-best[j], okeys[j]))
        ids: dict[int, None] = {}  # distinct, in order
        new: list[_Node] = []
        for j in order:
            if len(ids) >= GROW_KEEP:
                break
            made, values = cands[int(j)]
            got = self._admit_grown(made, values, new, d)
            if self._growth_stopped:  # the budget is spent
                break
            if got is not None:
                ids[got] = None
        self._kept_grown[d] = self._kept_grown.get(d, 0) + len(new)
        self._add(new)
        return list(ids)

    def _admit_grown(self, made: _Made, values: np.ndarray, new: list[_Node], d: int) -> int | None:
        """Whether a grown candidate joins the bank (appended to ``new``, this growth's
        features not added yet): its id; the id of a feature it repeats that the
        enumeration would have kept instead (built no later: of the same normal form
        or the same values); None when it repeats an enumerated feature, is a
        constant, or the budget is spent (then W502, and nothing more is grown for
        later goals either: ``_growth_stopped``)."""
        if made.form is None:
            return None
        space = self._space
        have = len(self._nodes)

        def okey(fid: int) -> OrderKey:
            return (self._nodes[fid] if fid < have else new[fid - have]).okey

        # Another growth may have kept this feature (or an equal-valued one): reuse
        # it if it is what the enumeration would have kept (built no later).
        form = made.form.key
        same = self._grown_forms.get(form)
        if same is not None and (same < 0 or okey(same) <= made.okey):
            return same if same >= 0 else None
        digest = space.signature(made.feature, values)
        if digest is not None and digest in space.sigs:
            self._grown_forms.setdefault(form, -1)  # equal to an enumerated feature, which is always ranked
            return None
        same = self._grown_sigs.get(digest) if digest is not None else None
        if same is not None and okey(same) <= made.okey:
            self._grown_forms.setdefault(form, same)  # as the enumeration records a form it drops
            return same
        if self._bytes + self._cost("num") * (len(new) + 1) > self.budget or have + len(new) >= self.max_features:
            self._growth_stopped = True
            self._truncated_at = (d, made.feature.size)
            self.warnings.append(("W502", {
                "depth": d, "size": made.feature.size, "kept": have + len(new),
                "budget": _mb(self.budget), "rest": f"depth {d} is no longer grown for later goals",
            }))
            return None
        fid = have + len(new)
        new.append(_Node(made.feature, made.form, values, made.okey))
        self._grown_forms[form] = fid
        if digest is not None:
            self._grown_sigs[digest] = fid
        return fid


@dataclass(frozen=True, eq=False)
class Single:
    """Candidates built one at a time: ``op(*args)`` (a function of a left, or of enumerated vectors)."""

    op: ops.Op
    args: tuple[_Node, ...]

    @property
    def count(self) -> int:
        return 1

    def candidate(self, i: int) -> tuple[ops.Op, tuple[_Node, ...]]:
        return self.op, self.args

    def values(self, sample: np.ndarray) -> np.ndarray:
        return apply(self.op, [x.values[sample] for x in self.args])[None, :]


@dataclass(frozen=True, eq=False)
class Pairs:
    """A block of candidates: ``op(left, p)`` (``left_first``) or ``op(p, left)`` for each partner ``p``."""

    op: ops.Op
    left: _Node
    partners: tuple[_Node, ...]
    left_first: bool

    @property
    def count(self) -> int:
        return len(self.partners)

    def candidate(self, i: int) -> tuple[ops.Op, tuple[_Node, ...]]:
        a, b = self.left, self.partners[i]
        args = (a, b) if self.left_first else (b, a)
        if self.op.commutative and (args[0].feature.kind, args[0].pkey) > (args[1].feature.kind, args[1].pkey):
            args = (args[1], args[0])  # the order the enumeration builds
        return self.op, args

    def values(self, sample: np.ndarray) -> np.ndarray:
        av = self.left.values[sample][None, :]
        pv = np.stack([p.values[sample] for p in self.partners])
        return apply(self.op, [av, pv] if self.left_first else [pv, av])


Group = Single | Pairs


def grow_candidates(space: _Space, nodes: list[_Node], d: int, lefts: list[int], partners: list[int],
                    dim: Dim | None, *, first: bool) -> Iterator[Group]:
    """The scalar candidates of depth ``d`` a growth considers, as built (one numpy call
    per group): functions of the enumerated vectors (at the ``first`` grown depth: they
    are few, and no score guides them), functions of each left (``nodes[i]``), then each
    binary operator on a left and the partners whose dimension it takes (with the
    answer's ``dim``), at least one operand of depth ``d - 1``, each pair once."""

    def fits_kinds(op: ops.Op, args: tuple[_Node, ...]) -> bool:
        sig = op.signature(tuple(x.feature.kind for x in args))
        if sig is None or sig.result != "num":
            return False
        return not (space.dim_pruning and op.rule.apply([x.feature.dim for x in args]) is None)

    if first:
        vecs = [x for level in space.levels for x in level if x.feature.kind == "vec"]
        for x in (x for x in vecs if x.feature.depth == d - 1):
            for op in space.unary:
                if fits_kinds(op, (x,)):
                    yield Single(op, (x,))
        vv = [op for op in space.binary if (sig := op.signature(("vec", "vec"))) is not None and sig.result == "num"]
        pairs = 0
        for i, x in enumerate(vecs):
            for j, y in enumerate(vecs):
                if pairs > GROW_CANDIDATES // 4 or (x.feature.depth != d - 1 and y.feature.depth != d - 1):
                    continue
                for op in vv:
                    if (i == j and not op.pairs_with_itself) or (op.commutative and j < i):
                        continue
                    pairs += 1
                    if fits_kinds(op, (x, y)):
                        yield Single(op, (x, y))
    for i in lefts:
        for op in space.unary:
            if fits_kinds(op, (nodes[i],)):
                yield Single(op, (nodes[i],))
    # Binary operators on scalar lefts and partners, a block per (operator, left, order).
    part = np.array(partners, dtype=np.int64)
    p_dims = [nodes[j].feature.dim for j in part]
    p_deep = np.array([nodes[j].feature.depth == d - 1 for j in part], dtype=bool)
    left_pos = {i: k for k, i in enumerate(lefts)}
    in_partners = set(partners)
    binary = [op for op in space.binary if op.signature(("num", "num")) is not None]
    rule_cache: dict[tuple[str, Dim, bool], np.ndarray] = {}
    distinct_dims = list(dict.fromkeys(p_dims))
    dim_index = np.array([distinct_dims.index(x) for x in p_dims], dtype=np.int64)

    def fits(op: ops.Op, da: Dim, left_first: bool) -> np.ndarray:
        """Partners whose dimension the operator takes with a left of dimension ``da``."""
        key = (op.name, da, left_first)
        got = rule_cache.get(key)
        if got is None:
            ok = []
            for db in distinct_dims:
                dims = [da, db] if left_first else [db, da]
                out = op.rule.apply(dims)
                if out is None and not space.dim_pruning:
                    out = op.rule.loose(dims)
                ok.append(out is not None and (dim is None or out == dim))
            got = rule_cache[key] = np.array(ok, dtype=bool)[dim_index] if len(part) else np.zeros(0, dtype=bool)
        return got

    for i in lefts:
        a = nodes[i]
        a_deep = a.feature.depth == d - 1
        # A partner that is a left too pairs with this one once, from the earlier of the two.
        seen = np.array([i in in_partners and left_pos.get(int(j), len(lefts)) < left_pos[i] for j in part],
                        dtype=bool)
        for op in binary:
            for left_first in ((True,) if op.commutative else (True, False)):
                mask = ~seen & (p_deep | a_deep)
                if not op.pairs_with_itself:
                    mask &= part != i
                elif not left_first:
                    mask &= part != i  # a op a once
                mask &= fits(op, a.feature.dim, left_first)
                if mask.any():
                    yield Pairs(op, a, tuple(nodes[int(j)] for j in part[mask]), left_first)


def score_on_sample(groups: Sequence[Group], sample: np.ndarray, gain: np.ndarray) -> np.ndarray:
    """Each candidate's best score (either direction) on the ``sample`` rows, whose gains
    are ``gain``, in the order of ``groups``: their values computed a group at a time and
    scored in blocks of about 4 million values (base 0: the ranking is all that is used)."""
    scores: list[np.ndarray] = []
    pending: list[np.ndarray] = []
    size = 0

    def flush() -> None:
        nonlocal size
        if pending:
            up, lo = score_block(np.concatenate(pending), gain, 0.0)
            scores.append(np.maximum(up, lo))
            pending.clear()
            size = 0

    for g in groups:
        v = g.values(sample)
        pending.append(v)
        size += v.shape[0] * len(sample)
        if size >= 4_000_000:
            flush()
    flush()
    return np.concatenate(scores) if scores else np.zeros(0)


def _split(lefts: list[int], partners: list[int], ops_count: int, budget: int) -> tuple[list[int], list[int]]:
    """The ``K`` best lefts and ``P = 4 K`` best partners, ``K x P x ops`` within
    ``budget`` candidates; all of both when everything fits (the growth is then exhaustive)."""
    if len(lefts) * len(partners) * ops_count * 2 <= budget:
        return lefts, partners
    k = max(1, int(math.sqrt(budget / (8 * ops_count))))
    return lefts[:k], partners[: 4 * k]


def _mb(b: int) -> str:
    return f"{b / 1e6:.0f}" if b >= 10e6 else f"{b / 1e6:.2g}"


def _row_count(inputs: Mapping[str, np.ndarray]) -> int:
    for v in inputs.values():
        return int(np.asarray(v).shape[0])
    return 0
