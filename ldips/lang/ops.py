"""The operator table: every operator of `.asp` expressions, defined once.

Takes: nothing (a table of data).
Returns: :data:`OPS` (name -> :class:`Op`, in the order messages and the
docs list them) and the derived views the stages read — the checker
(kinds, dimension rules and their inverses for hole inference), the
evaluator and the feature enumerator (the vectorised implementations,
commutativity), the printer (infix symbols and binding levels), the pips
importer (pips operator names) and the docs table
(``python -m ldips.lang.ops --markdown``).

A new function is one :class:`Op` entry here (and a line in the docs table,
regenerated); a new infix operator is one entry plus its token in
``grammars/asp.lark`` (``sum_op`` or ``product_op``). Unary minus, ``!``,
comparisons and ``&& ||`` are syntax, not operators: an ``ops`` line cannot
name them and the enumerator does not build them.

Implementations take the numpy module as their first argument, so that
reading the table (``ldips check``) does not import numpy.
"""

from __future__ import annotations

import sys
from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Literal, TypeAlias

from ldips.lang.dims import DIMENSIONLESS, Dim

if TYPE_CHECKING:
    import numpy as np

Kind: TypeAlias = Literal["num", "vec"]
Syntax: TypeAlias = Literal["infix", "call", "field"]
#: Binding level of an infix operator (``grammars/asp.lark``: ``sum_op`` / ``product_op``).
Level: TypeAlias = Literal["sum", "product"]
#: ``impl(np, *argument_arrays)``: float64 (n,) for ``num``, (n, 2) for ``vec``.
Impl: TypeAlias = Callable[..., "np.ndarray"]


@dataclass(frozen=True, slots=True)
class Signature:
    """Argument kinds -> result kind."""

    args: tuple[Kind, ...]
    result: Kind


@dataclass(frozen=True, slots=True)
class Mismatch:
    """The arguments' dimensions break the rule: ``args`` are the offending positions;
    ``need`` says what the rule would have needed (for a message)."""

    args: tuple[int, ...]
    need: str = ""


# -- dimension rules -----------------------------------------------------------------
# Each rule answers three questions. ``forward``: the result's dimension from
# the arguments' (None where an argument is free, i.e. a hole not fixed yet),
# plus the dimensions that free arguments must take (the checker pushes them
# into the holes). ``inverse``: given the dimension the result must have, the
# dimension each argument must have (None: the rule does not say), from the
# arguments' known dimensions. ``loose``: the result's dimension when the
# enumerator runs without dimension pruning and ignores the rule's demands.
Known = Callable[[int], "Dim | None"]


class Rule(ABC):
    """A dimension rule (see above)."""

    def symbols(self) -> tuple[str, ...]:
        """The arguments' dimensions as the docs write them."""
        return ("d",)

    def result_text(self) -> str:
        return "d"

    @abstractmethod
    def forward(self, dims: Sequence[Dim | None]) -> tuple[Dim | None, dict[int, Dim]] | Mismatch:
        """The result's dimension (None: free) and the dimensions free arguments must take."""

    def inverse(self, result: Dim, arity: int, known: Known) -> list[Dim | Mismatch | None]:
        return [None] * arity

    def loose(self, dims: Sequence[Dim]) -> Dim:
        out = self.forward(dims)
        assert not isinstance(out, Mismatch) and out[0] is not None
        return out[0]

    def accepts(self, dims: Sequence[Dim]) -> bool:
        return not isinstance(self.forward(dims), Mismatch)

    def apply(self, dims: Sequence[Dim]) -> Dim | None:
        """The result's dimension from known arguments' dimensions; None if they break the rule."""
        out = self.forward(dims)
        return None if isinstance(out, Mismatch) else out[0]


@dataclass(frozen=True)
class Same(Rule):
    """All arguments have one dimension ``d``; the result has ``d`` (or ``result``)."""

    result: Dim | None = None

    def result_text(self) -> str:
        return "d" if self.result is None else self.result.unit()

    def forward(self, dims: Sequence[Dim | None]) -> tuple[Dim | None, dict[int, Dim]] | Mismatch:
        known = [d for d in dims if d is not None]
        if any(d != known[0] for d in known):
            return Mismatch(tuple(range(len(dims))))
        shared = known[0] if known else None
        fixes = {i: shared for i, d in enumerate(dims) if d is None and shared is not None}
        return (shared if self.result is None else self.result), fixes

    def loose(self, dims: Sequence[Dim]) -> Dim:
        return dims[0] if self.result is None else self.result

    def inverse(self, result: Dim, arity: int, known: Known) -> list[Dim | Mismatch | None]:
        return [result if self.result is None else None] * arity


@dataclass(frozen=True)
class Product(Rule):
    """``d1 * d2``: exponents add."""

    def symbols(self) -> tuple[str, ...]:
        return ("d1", "d2")

    def result_text(self) -> str:
        return "d1+d2"

    def forward(self, dims: Sequence[Dim | None]) -> tuple[Dim | None, dict[int, Dim]] | Mismatch:
        a, b = dims
        return (a * b if a is not None and b is not None else None), {}

    def inverse(self, result: Dim, arity: int, known: Known) -> list[Dim | Mismatch | None]:
        a, b = known(0), known(1)
        if a is not None and b is None:
            return [None, result / a]
        if b is not None and a is None:
            return [result / b, None]
        return [None, None]


@dataclass(frozen=True)
class Quotient(Rule):
    """``d1 / d2``: exponents subtract."""

    def symbols(self) -> tuple[str, ...]:
        return ("d1", "d2")

    def result_text(self) -> str:
        return "d1-d2"

    def forward(self, dims: Sequence[Dim | None]) -> tuple[Dim | None, dict[int, Dim]] | Mismatch:
        a, b = dims
        return (a / b if a is not None and b is not None else None), {}

    def inverse(self, result: Dim, arity: int, known: Known) -> list[Dim | Mismatch | None]:
        a, b = known(0), known(1)
        if a is not None and b is None:
            return [None, a / result]
        if b is not None and a is None:
            return [result * b, None]
        return [None, None]


@dataclass(frozen=True)
class Square(Rule):
    """``2d``: exponents double."""

    def result_text(self) -> str:
        return "2d"

    def forward(self, dims: Sequence[Dim | None]) -> tuple[Dim | None, dict[int, Dim]] | Mismatch:
        (d,) = dims
        return (d ** 2 if d is not None else None), {}

    def inverse(self, result: Dim, arity: int, known: Known) -> list[Dim | Mismatch | None]:
        if result.is_even:
            return [result.half()]
        return [Mismatch((0,), need=f"the square root of {result.describe()}")]


@dataclass(frozen=True)
class SquareRoot(Rule):
    """``d/2``: every exponent of the argument must be even."""

    def symbols(self) -> tuple[str, ...]:
        return ("d (even exponents)",)

    def result_text(self) -> str:
        return "d/2"

    def forward(self, dims: Sequence[Dim | None]) -> tuple[Dim | None, dict[int, Dim]] | Mismatch:
        (d,) = dims
        if d is None:
            return None, {}
        return (d.half(), {}) if d.is_even else Mismatch((0,))

    def loose(self, dims: Sequence[Dim]) -> Dim:
        # Without dimension pruning an odd dimension is kept as it is: the
        # feature's dimension is then not consulted anywhere.
        return dims[0].half() if dims[0].is_even else dims[0]

    def inverse(self, result: Dim, arity: int, known: Known) -> list[Dim | Mismatch | None]:
        return [result ** 2]


@dataclass(frozen=True)
class Dimensionless(Rule):
    """Dimensionless arguments (an angle, an exponent), a dimensionless result."""

    def symbols(self) -> tuple[str, ...]:
        return ("1",)

    def result_text(self) -> str:
        return "1"

    def forward(self, dims: Sequence[Dim | None]) -> tuple[Dim | None, dict[int, Dim]] | Mismatch:
        bad = tuple(i for i, d in enumerate(dims) if d is not None and not d.is_dimensionless)
        if bad:
            return Mismatch(bad)
        return DIMENSIONLESS, {i: DIMENSIONLESS for i, d in enumerate(dims) if d is None}

    def loose(self, dims: Sequence[Dim]) -> Dim:
        return DIMENSIONLESS


@dataclass(frozen=True)
class Constant(Rule):
    """Arguments of any dimension; the result has ``result``."""

    result: Dim = DIMENSIONLESS

    def result_text(self) -> str:
        return self.result.unit()

    def forward(self, dims: Sequence[Dim | None]) -> tuple[Dim | None, dict[int, Dim]] | Mismatch:
        return self.result, {}


# -- the table ------------------------------------------------------------------------
@dataclass(frozen=True, slots=True)
class PipsName:
    """A pips operator computing what ``Op`` computes (``squared``: its square, described;
    ``note``: said in the docs' table, where the name misleads)."""

    name: str
    squared: str | None = None
    note: str | None = None


@dataclass(frozen=True, slots=True)
class Op:
    """One operator.

    ``name`` is what an ``ops`` line writes (``+``, ``abs``, ``.x``).
    ``signatures`` list the argument kinds it takes (one per overload).
    ``commutative``: the enumerator builds one order of two arguments.
    ``pairs_with_itself``: whether the enumerator applies a binary operator
    to a feature and itself (``x * x`` is new; ``x - x`` a constant).
    ``expects``: what a call's argument must be, for E203 (default: from the
    kinds). ``hint``: the end of E212 for an infix operator's kinds.
    ``verb``: E202's verb for an infix operator whose arguments' dimensions clash.
    """

    name: str
    syntax: Syntax
    signatures: tuple[Signature, ...]
    rule: Rule
    impl: Impl
    commutative: bool = False
    pairs_with_itself: bool = False
    level: Level | None = None  # infix only
    expects: str = ""
    hint: str = ""
    verb: str = ""
    pips: tuple[PipsName, ...] = ()
    doc: str = ""

    @property
    def arity(self) -> int:
        return len(self.signatures[0].args)

    @property
    def field(self) -> str:
        """``x`` for ``.x`` (field syntax only)."""
        return self.name[1:]

    def signature(self, kinds: Sequence[str]) -> Signature | None:
        """The signature taking exactly these argument kinds, if any."""
        for s in self.signatures:
            if s.args == tuple(kinds):
                return s
        return None

    def example(self) -> str:
        """How the operator is written, with argument names (for the docs)."""
        letters = ["v" if k == "vec" else "a" for k in self.signatures[0].args]
        if self.syntax == "infix":
            return f"a {self.name} b"
        if self.syntax == "field":
            return f"v{self.name}"
        if letters == ["v", "v"]:
            letters = ["u", "v"]
        elif letters == ["a", "a"]:
            letters = ["a", "b"]
        return f"{self.name}({', '.join(letters)})"


NUM: Kind = "num"
VEC: Kind = "vec"


def _sig(*kinds: Kind) -> Signature:
    *args, result = kinds
    return Signature(tuple(args), result)


def _broadcast(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A scalar column (n,) against a vector column (n, 2): the scalar scales both components."""
    if a.ndim != b.ndim:
        if a.ndim == 1:
            return a[:, None], b
        return a, b[:, None]
    return a, b


def _add(np: Any, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a + b


def _sub(np: Any, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return a - b


def _mul(np: Any, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    a, b = _broadcast(a, b)
    return a * b


def _div(np: Any, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    a, b = _broadcast(a, b)
    return a / b


def _norm(np: Any, v: np.ndarray) -> np.ndarray:
    return np.sqrt(v[:, 0] * v[:, 0] + v[:, 1] * v[:, 1])


def _dist(np: Any, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    dx = u[:, 0] - v[:, 0]
    dy = u[:, 1] - v[:, 1]
    return np.sqrt(dx * dx + dy * dy)


def _dot(np: Any, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[:, 0] * v[:, 0] + u[:, 1] * v[:, 1]


def _cross(np: Any, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0]


_NUM_NUM, _VEC_VEC = _sig(NUM, NUM, NUM), _sig(VEC, VEC, VEC)
#: Every operator, in the order the `ops` line's messages and the docs list them.
#: The enumerator builds features in this order too (functions before the
#: field projections), which decides which of two equal-valued features it keeps.
TABLE: tuple[Op, ...] = (
    Op("+", "infix", (_NUM_NUM, _VEC_VEC), Same(), _add, commutative=True, level="sum",
       hint="; both sides must be scalars or both vectors", verb="add", pips=(PipsName("Plus"),)),
    Op("-", "infix", (_NUM_NUM, _VEC_VEC), Same(), _sub, level="sum",
       hint="; both sides must be scalars or both vectors", verb="subtract", pips=(PipsName("Minus"),)),
    Op("*", "infix", (_NUM_NUM, _sig(NUM, VEC, VEC), _sig(VEC, NUM, VEC)), Product(), _mul,
       commutative=True, pairs_with_itself=True, level="product",
       hint="; use dot(u, v) or cross(u, v) for two vectors", pips=(PipsName("Times"),)),
    Op("/", "infix", (_NUM_NUM, _sig(VEC, NUM, VEC)), Quotient(), _div, level="product",
       hint="; only a scalar can divide", pips=(PipsName("DividedBy"),)),
    Op(".x", "field", (_sig(VEC, NUM),), Same(), lambda np, v: v[:, 0], pips=(PipsName("VecX"),)),
    Op(".y", "field", (_sig(VEC, NUM),), Same(), lambda np, v: v[:, 1], pips=(PipsName("VecY"),)),
    Op("abs", "call", (_sig(NUM, NUM),), Same(), lambda np, a: np.abs(a), pips=(PipsName("Abs"),)),
    Op("sq", "call", (_sig(NUM, NUM),), Square(), lambda np, a: a * a, pips=(PipsName("Sq"),)),
    Op("sqrt", "call", (_sig(NUM, NUM),), SquareRoot(), lambda np, a: np.sqrt(a), pips=(PipsName("Sqrt"),)),
    Op("norm", "call", (_sig(VEC, NUM),), Same(), _norm,
       pips=(PipsName("Norm"), PipsName("NormSq", squared="a squared norm"))),
    Op("dist", "call", (_sig(VEC, VEC, NUM),), Same(), _dist, commutative=True,
       pips=(PipsName("Dist"), PipsName("SqDist", note="the plain distance, despite the name"))),
    Op("dot", "call", (_sig(VEC, VEC, NUM),), Product(), _dot, commutative=True, pairs_with_itself=True,
       pips=(PipsName("Dot"),)),
    Op("cross", "call", (_sig(VEC, VEC, NUM),), Product(), _cross, pips=(PipsName("Cross"),),
       doc="the 2-D scalar `u.x*v.y - u.y*v.x`"),
    Op("angle", "call", (_sig(VEC, NUM),), Constant(DIMENSIONLESS), lambda np, v: np.arctan2(v[:, 1], v[:, 0]),
       pips=(PipsName("Angle"),), doc="`atan2(v.y, v.x)`"),
    Op("sin", "call", (_sig(NUM, NUM),), Dimensionless(), lambda np, a: np.sin(a),
       expects="a dimensionless scalar (an angle)", pips=(PipsName("Sin"),)),
    Op("cos", "call", (_sig(NUM, NUM),), Dimensionless(), lambda np, a: np.cos(a),
       expects="a dimensionless scalar (an angle)", pips=(PipsName("Cos"),)),
)

OPS: dict[str, Op] = {op.name: op for op in TABLE}
#: Operator names an `ops` line may list, in table order.
OPERATORS: tuple[str, ...] = tuple(OPS)
#: Functions (call syntax), name -> operator.
FUNCTIONS: dict[str, Op] = {op.name: op for op in TABLE if op.syntax == "call"}
#: Infix operators, symbol -> operator.
INFIX: dict[str, Op] = {op.name: op for op in TABLE if op.syntax == "infix"}
#: Field projections, field name (``x``) -> operator.
FIELDS: dict[str, Op] = {op.field: op for op in TABLE if op.syntax == "field"}
#: pips operator name -> (our operator, description if pips computes its square).
PIPS: dict[str, tuple[Op, str | None]] = {p.name: (op, p.squared) for op in TABLE for p in op.pips}


def expected_args(op: Op) -> str:
    """What a call's arguments must be, for E203: ``a scalar``, ``two vectors``."""
    if op.expects:
        return op.expects
    return _kinds_phrase(op.signatures[0].args, {"num": ("a scalar", "scalars"), "vec": ("a vector", "vectors")})


def pips_kinds(op: Op) -> str:
    """What the pips operator's inputs must be: ``two NUMs or two VECs``."""
    words = {"num": ("a NUM", "NUMs"), "vec": ("a VEC", "VECs")}
    phrases = [_kinds_phrase(s.args, words) for s in op.signatures]
    return phrases[0] if len(phrases) == 1 else ", ".join(phrases[:-1]) + " or " + phrases[-1]


def _kinds_phrase(kinds: tuple[str, ...], words: dict[str, tuple[str, str]]) -> str:
    if len(kinds) == 2 and kinds[0] == kinds[1]:
        return f"two {words[kinds[0]][1]}"
    return " and ".join(words[k][0] for k in kinds)


# -- the docs table ----------------------------------------------------------------------
def markdown() -> str:
    """The operator table of ``docs/language.md``, generated from :data:`TABLE`."""
    lines = [
        "| operator | arguments -> result | commutative | pips |",
        "| --- | --- | --- | --- |",
    ]
    for op in TABLE:
        sigs = []
        for s in op.signatures:
            symbols = list(op.rule.symbols())
            if len(symbols) < len(s.args):
                symbols = symbols * len(s.args)
            args = ", ".join(f"{k} {d}" for k, d in zip(s.args, symbols))
            sigs.append(f"`{args} -> {s.result} {op.rule.result_text()}`")
        note = f" ({op.doc})" if op.doc else ""
        commutative = "" if op.arity == 1 else "yes" if op.commutative else "no"
        pips = ", ".join(f"`{p.name}`" + (f" ({p.squared or p.note})" if p.squared or p.note else "") for p in op.pips)
        lines.append(f"| `{op.example()}` | {' / '.join(sigs)}{note} | {commutative} | {pips} |")
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    if sys.argv[1:] != ["--markdown"]:
        sys.exit("usage: python -m ldips.lang.ops --markdown")
    sys.stdout.write(markdown())
