"""The `.asp` syntax tree: frozen dataclasses, source spans excluded from equality.

Takes: nothing (the parser builds these; synthesis builds them too, with
``NO_SPAN``).
Returns: the node union :data:`Expr` for conditions and expressions alike
(the grammar does not separate them; the checker gives each its type),
the header declarations, and :class:`AspFile`.

Two trees are equal when they mean the same program, wherever they came
from: ``parse(pretty(p)) == p``.

A hole carries its identity, :attr:`Hole.key`: named holes share theirs
(``("x", "kick")``); an anonymous hole is fresh, identified by its position
among the file's anonymous holes, which the parser numbers
(:func:`number_holes`). Every rewrite of a tree goes through
:func:`map_children`.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass, field, replace
from typing import assert_never

from ldips.lang.dims import Dim
from ldips.lang.domains import Interval
from ldips.lang.ops import INFIX
from ldips.lang.source import NO_SPAN, Span


def _span() -> Span:
    return field(default=NO_SPAN, compare=False, repr=False)


# -- expressions and conditions ------------------------------------------------
@dataclass(frozen=True, slots=True)
class Number:
    value: float
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Name:
    """An input name, or an action name on the right of ``start ==``."""

    name: str
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Start:
    """The action being executed now (the previous decision)."""

    span: Span = _span()


@dataclass(frozen=True, slots=True)
class BoolLit:
    value: bool
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Field:
    """``v.x`` or ``v.y``."""

    base: Expr
    field: str  # "x" | "y"
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Neg:
    operand: Expr
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Not:
    operand: Expr
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Binary:
    op: str  # an infix operator of ldips.lang.ops: "+" | "-" | "*" | "/"
    left: Expr
    right: Expr
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Call:
    func: str
    args: tuple[Expr, ...]
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Compare:
    op: str  # "<" | ">" | "<=" | ">=" | "==" | "!="
    left: Expr
    right: Expr
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Logic:
    op: str  # "&&" | "||"
    left: Expr
    right: Expr
    span: Span = _span()


HoleKey = tuple[str, str]


@dataclass(frozen=True, slots=True)
class Hole:
    """``?x`` (threshold), ``?e`` (feature) or ``?b`` (predicate); optionally named."""

    kind: str  # the letter of a kind of :data:`ldips.lang.holes.KINDS`: "x" | "e" | "b"
    name: str | None = None
    span: Span = _span()
    #: An anonymous hole's position among the file's anonymous holes, in
    #: reading order (:func:`number_holes`); like the span, not part of equality.
    index: int | None = field(default=None, compare=False)

    @property
    def text(self) -> str:
        return f"?{self.kind}" + (f"_{self.name}" if self.name else "")

    @property
    def key(self) -> HoleKey:
        """The hole's identity: ``("x", "kick")`` for ``?x_kick``, ``("x", "#2")`` for the third anonymous hole."""
        if self.name is not None:
            return (self.kind, self.name)
        if self.index is None:
            raise ValueError(f"anonymous hole {self.text} is not numbered; number the file with nodes.number_holes")
        return (self.kind, f"#{self.index}")


Expr = Number | Name | Start | BoolLit | Field | Neg | Not | Binary | Call | Compare | Logic | Hole


def key_text(key: HoleKey) -> str:
    """How the hole of this identity is written: ``?x`` (an anonymous one), ``?x_kick``."""
    kind, name = key
    return f"?{kind}" if name.startswith("#") else f"?{kind}_{name}"

ARITH_OPS = tuple(INFIX)
CMP_OPS = ("<", ">", "<=", ">=")
EQ_OPS = ("==", "!=")
LOGIC_OPS = ("&&", "||")


def map_children(e: Expr, f: Callable[[Expr], Expr]) -> Expr:
    """``e`` with each direct sub-expression ``c`` replaced by ``f(c)``, left to right.

    Returns ``e`` itself when ``f`` changes no child. Every tree walk of the
    package is built on this one function.
    """
    match e:
        case Number() | Name() | Start() | BoolLit() | Hole():
            return e
        case Field(base=b):
            nb = f(b)
            return e if nb is b else replace(e, base=nb)
        case Neg(operand=o) | Not(operand=o):
            no = f(o)
            return e if no is o else replace(e, operand=no)
        case Binary(left=l, right=r) | Compare(left=l, right=r) | Logic(left=l, right=r):
            nl, nr = f(l), f(r)
            return e if nl is l and nr is r else replace(e, left=nl, right=nr)
        case Call(args=args):
            new = tuple(f(a) for a in args)
            return e if all(a is b for a, b in zip(new, args)) else replace(e, args=new)
        case _:
            assert_never(e)


def substitute(e: Expr, by_id: Mapping[int, Expr]) -> Expr:
    """``e`` with the sub-expressions whose ``id`` is in ``by_id`` replaced (by identity:
    equal numbers at two places are two nodes, one replaced, the other not)."""
    got = by_id.get(id(e))
    return got if got is not None else map_children(e, lambda c: substitute(c, by_id))


def substitute_policy(policy: Policy, by_id: Mapping[int, Expr]) -> Policy:
    """``policy`` with the nodes of its conditions whose ``id`` is in ``by_id`` replaced."""
    if not by_id:
        return policy
    return replace(policy, branches=tuple(replace(b, cond=substitute(b.cond, by_id)) for b in policy.branches))


def children(e: Expr) -> tuple[Expr, ...]:
    """Direct sub-expressions, left to right."""
    out: list[Expr] = []

    def visit(c: Expr) -> Expr:
        out.append(c)
        return c

    map_children(e, visit)
    return tuple(out)


def walk(e: Expr) -> Iterator[Expr]:
    """Every node of ``e``, pre-order, left to right."""
    yield e
    for c in children(e):
        yield from walk(c)


def holes(e: Expr) -> list[Hole]:
    return [n for n in walk(e) if isinstance(n, Hole)]


def size(e: Expr) -> int:
    """Number of nodes: the measure that orders candidates from simple to complex."""
    return 1 + sum(size(c) for c in children(e))


def map_holes(e: Expr, fills: Mapping[HoleKey, Expr]) -> Expr:
    """``e`` with every hole whose key is in ``fills`` replaced by its fill."""
    if isinstance(e, Hole):
        return fills.get(e.key, e)
    return map_children(e, lambda c: map_holes(c, fills))


# -- header and policy -----------------------------------------------------------
@dataclass(frozen=True, slots=True)
class ActionsDecl:
    names: tuple[str, ...]
    name_spans: tuple[Span, ...] = field(default=(), compare=False, repr=False)
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class InputDecl:
    name: str
    kind: str  # "num" | "vec" | "bool"
    unit: str | None  # as written; None for bool
    dim: Dim | None = field(default=None, compare=False)  # None for bool or an unreadable unit
    name_span: Span = _span()
    unit_span: Span = _span()
    span: Span = _span()
    #: ``in [lo, hi]`` after the unit (:mod:`ldips.lang.domains`): one interval per
    #: component; None when the declaration gives no range (any value).
    domain: tuple[Interval, ...] | None = None


@dataclass(frozen=True, slots=True)
class OpsDecl:
    ops: tuple[str, ...]
    op_spans: tuple[Span, ...] = field(default=(), compare=False, repr=False)
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class AssertDecl:
    """``assert PREMISE => CONCLUSION`` (or ``assert CONCLUSION``): a property of the
    policy that ``ldips verify`` checks over every state. In its conditions the
    name ``next`` is the action the policy decides (``next == Kick``)."""

    conclusion: Expr
    premise: Expr | None = None
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class ObserveDecl:
    """``observe acc : num m/s^2``: a low-level command the demonstrations record
    (a column of the CSV), the observation of the observation model."""

    name: str
    kind: str  # "num" (the checker rejects the others: commands are scalars)
    unit: str | None
    dim: Dim | None = field(default=None, compare=False)  # None for an unreadable unit
    name_span: Span = _span()
    unit_span: Span = _span()
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class MotorDecl:
    """``motor Brake: acc ~ normal(-decMax, 0.5 m/s^2)``: while ``action`` runs, the
    command is normally distributed around ``mean`` (an expression of the inputs
    in the command's unit) with standard deviation ``sd`` (in ``sd_unit``, or the
    command's own unit when None)."""

    action: str
    command: str
    mean: Expr
    sd: float
    sd_unit: str | None = None
    sd_dim: Dim | None = field(default=None, compare=False)
    action_span: Span = _span()
    command_span: Span = _span()
    sd_span: Span = _span()
    span: Span = _span()


Decl = ActionsDecl | InputDecl | OpsDecl | AssertDecl | ObserveDecl | MotorDecl


@dataclass(frozen=True, slots=True)
class Branch:
    """``if COND: ACTION`` / ``elif COND: ACTION``."""

    cond: Expr
    action: str
    action_span: Span = _span()
    span: Span = _span()


@dataclass(frozen=True, slots=True)
class Policy:
    branches: tuple[Branch, ...]
    default: str
    default_span: Span = _span()
    span: Span = _span()

    def conditions(self) -> tuple[Expr, ...]:
        return tuple(b.cond for b in self.branches)


@dataclass(frozen=True, slots=True)
class AspFile:
    """A header and an optional policy: a program when there are no holes."""

    decls: tuple[Decl, ...]
    policy: Policy | None = None
    #: Source text of the header (comments included), kept so that synthesized
    #: programs carry the user's header as written.
    header_text: str = field(default="", compare=False, repr=False)
    #: The whole source text the tree was parsed from ("" for built trees), so
    #: that ``ldips repair`` can edit the user's text in place.
    source_text: str = field(default="", compare=False, repr=False)

    @property
    def actions(self) -> tuple[str, ...]:
        for d in self.decls:
            if isinstance(d, ActionsDecl):
                return d.names
        return ()

    @property
    def inputs(self) -> tuple[InputDecl, ...]:
        return tuple(d for d in self.decls if isinstance(d, InputDecl))

    @property
    def assertions(self) -> tuple[AssertDecl, ...]:
        return tuple(d for d in self.decls if isinstance(d, AssertDecl))

    @property
    def observed(self) -> tuple[ObserveDecl, ...]:
        return tuple(d for d in self.decls if isinstance(d, ObserveDecl))

    @property
    def motors(self) -> tuple[MotorDecl, ...]:
        return tuple(d for d in self.decls if isinstance(d, MotorDecl))

    @property
    def ops(self) -> tuple[str, ...] | None:
        for d in self.decls:
            if isinstance(d, OpsDecl):
                return d.ops
        return None

    def all_holes(self) -> list[Hole]:
        if self.policy is None:
            return []
        return [h for c in self.policy.conditions() for h in holes(c)]

    @property
    def is_program(self) -> bool:
        return self.policy is not None and not self.all_holes()


def number_holes(f: AspFile) -> AspFile:
    """``f`` with its anonymous holes numbered in reading order (the parser's
    numbering; ``f`` itself when it is numbered so already)."""
    if f.policy is None:
        return f
    anonymous = [h for h in f.all_holes() if h.name is None]
    if all(h.index == i for i, h in enumerate(anonymous)):
        return f
    count = itertools.count()

    def number(e: Expr) -> Expr:
        if isinstance(e, Hole):
            return e if e.name is not None else replace(e, index=next(count))
        return map_children(e, number)

    branches = tuple(replace(b, cond=number(b.cond)) for b in f.policy.branches)
    return replace(f, policy=replace(f.policy, branches=branches))
