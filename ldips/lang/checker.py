"""Checking: a parsed `.asp` file -> its header and the dimensions of its holes.

Takes: an :class:`ldips.lang.nodes.AspFile`, the file name, a :class:`Diagnostics`.
Returns: :class:`Checked` (actions, typed inputs, allowed operators, and the
dimension each hole must have, or ``None`` where the context leaves it
free), or ``None`` when the file has errors. Every error of the file is
reported, each located; checking never raises on user error.

Types follow ASP_LANGUAGE.md section 4. A number literal or a ``?x`` on one
side of a comparison takes the dimension of the other side; inside
arithmetic a literal is dimensionless. A ``?e`` takes whatever dimension
its context fixes; the checker pushes known dimensions down into the holes
below through each operator's rule and its inverse (:mod:`ldips.lang.ops`).
"""

from __future__ import annotations

import difflib
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, assert_never

from ldips.lang import nodes as n
from ldips.lang import ops
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.dims import DIMENSIONLESS, Dim
from ldips.lang.header import KEYWORDS, Header
from ldips.lang.holes import Role, kind_of, stands_for
from ldips.lang.ops import OPERATORS, Mismatch
from ldips.lang.scaled import to_si
from ldips.lang.source import NO_SPAN, Span
from ldips.lang.types import Action, Bool, Num, Type, Vec, type_of_kind
from ldips.lang.units import read_unit


@dataclass(frozen=True, slots=True)
class Checked:
    """A file that passed checking."""

    file: n.AspFile
    header: Header
    #: hole identity (:attr:`ldips.lang.nodes.Hole.key`) -> required dimension, None if free.
    hole_dims: Mapping[n.HoleKey, Dim | None] = field(default_factory=dict)


def check(f: n.AspFile, filename: str, diags: Diagnostics) -> Checked | None:
    """Check a parsed file; None (and diagnostics) when it has errors.

    A tree built by hand has its anonymous holes numbered first
    (:func:`ldips.lang.nodes.number_holes`; parsed trees are numbered already)."""
    f = n.number_holes(f)
    c = _Checker(f, filename, diags)
    header = c.header()
    if f.policy is not None:
        c.policy(f.policy)
        if not c.failed and any(h.name is not None for h in f.all_holes()):
            # A named hole fixed late in the file (`?e_f < ?x_n || gap < ?x_n`)
            # constrains its earlier occurrences too: check once more with
            # what the first pass learned, until nothing new is learned.
            for _ in range(3):
                again = _Checker(f, filename, Diagnostics())
                again.header()
                again.hole_first = dict(c.hole_first)
                again.hole_dims = {k: d for k, (d, _) in c.hole_first.items()}
                again.policy(f.policy)
                if again.failed:
                    c = _Checker(f, filename, diags)  # report the conflicts found with that knowledge
                    c.header()
                    c.hole_first, c.hole_dims = dict(again.hole_first), dict(again.hole_dims)
                    c.policy(f.policy)
                    break
                learned = again.hole_first.keys() - c.hole_first.keys()
                c = again
                if not learned:
                    break
    if header is not None and f.assertions and not check_assertions(f.assertions, header, filename, diags, f):
        return None
    if c.failed or header is None:
        return None
    dims = {h.key: c.hole_dims.get(h.key) for h in f.all_holes()}
    return Checked(to_si(f, header), header, dims)  # numbers written in declared units, held in SI


#: In an ``assert``, the name of the action the policy decides.
NEXT = "next"


def check_assertions(assertions: tuple[n.AssertDecl, ...], header: Header, filename: str, diags: Diagnostics,
                     f: n.AspFile | None = None) -> bool:
    """Check ``assert`` lines against a header: each side a condition over the
    inputs, ``start`` and ``next`` (the decided action: ``next == A``, ``next != A``),
    without holes. False (and diagnostics) when one has errors."""
    c = _Checker(f if f is not None else n.AspFile(()), filename, diags)
    c.actions, c.inputs = header.actions, dict(header.inputs)
    c.in_assert = True
    for a in assertions:
        for side in (a.premise, a.conclusion):
            if side is None:
                continue
            hole = next(iter(n.holes(side)), None)
            if hole is not None:
                c.error("E220", hole.span, message=f"an assert states a property of a program; it cannot hold "
                                                   f"the hole {hole.text}")
                continue
            t = c.infer(side)
            if t is not None and not isinstance(t, Bool):
                c.error("E205", side.span, found=_describe(t))
    if NEXT in c.inputs and any(isinstance(x, n.Name) and x.name == NEXT
                                for a in assertions for side in (a.premise, a.conclusion) if side is not None
                                for x in n.walk(side)):
        first = next(a for a in assertions)
        c.error("E220", first.span, message=f"an input is named {NEXT!r}; in an assert `next` is the decided "
                                            "action, so rename the input")
    return not c.failed


class _Checker:
    def __init__(self, f: n.AspFile, filename: str, diags: Diagnostics) -> None:
        self.f = f
        self.file = filename
        self.diags = diags
        self.failed = False
        self.in_assert = False  # `next` names the decided action (an assert line)
        self.actions: tuple[str, ...] = ()
        self.inputs: dict[str, Type] = {}
        self.hole_dims: dict[n.HoleKey, Dim | None] = {}
        self.hole_first: dict[n.HoleKey, tuple[Dim, Span]] = {}
        self.unfixed: list[tuple[n.Hole, ...]] = []  # ?x compared with no dimension (E302 unless fixed later)

    def error(self, code: str, span: Span, **fields: Any) -> None:
        if code.startswith("E"):
            self.failed = True
        self.diags.add(code, self.file, span, **fields)

    # -- header ------------------------------------------------------------------
    def header(self) -> Header | None:
        action_decls = [d for d in self.f.decls if isinstance(d, n.ActionsDecl)]
        if not action_decls:
            self.error("E214", Span(1, 1, 1, 2), message="missing `actions` line: declare the actions first, e.g. `actions Goto, Kick`")
        for extra in action_decls[1:]:
            self.error("E214", extra.span, message="a file has exactly one `actions` line; this is a second one")
        if action_decls:
            decl = action_decls[0]
            if len(decl.names) < 2:
                self.error("E214", decl.span, message="a policy chooses among two or more actions; only one is declared")
            seen: set[str] = set()
            for name, span in zip(decl.names, decl.name_spans or [decl.span] * len(decl.names)):
                if name in KEYWORDS:
                    self.error("E217", span, name=name, what="an action")
                elif name in seen:
                    self.error("E209", span, what="action", name=name)
                seen.add(name)
            self.actions = tuple(dict.fromkeys(decl.names))
        for d in self.f.inputs:
            if d.name in KEYWORDS:
                self.error("E217", d.name_span, name=d.name, what="an input")
                continue
            if d.name in self.inputs:
                self.error("E209", d.name_span, what="input", name=d.name)
                continue
            if d.name in self.actions:
                self.error("E209", d.name_span, what="name", name=d.name)
                continue
            if d.kind != "bool" and d.dim is None:
                self.failed = True  # the unit was already reported by the parser
            self.inputs[d.name] = type_of_kind(d.kind, d.dim)
        ops_decls = [d for d in self.f.decls if isinstance(d, n.OpsDecl)]
        for extra_ops in ops_decls[1:]:
            self.error("E214", extra_ops.span, message="a file has at most one `ops` line; this is a second one")
        allowed: tuple[str, ...] = OPERATORS
        if ops_decls:
            ops_decl = ops_decls[0]
            for op, span in zip(ops_decl.ops, ops_decl.op_spans or [ops_decl.span] * len(ops_decl.ops)):
                if op not in OPERATORS:
                    self.error("E210", span, name=op, known=", ".join(OPERATORS))
            allowed = tuple(dict.fromkeys(o for o in ops_decl.ops if o in OPERATORS))
        self.observation_model()
        if self.failed:
            return None
        units = tuple((d.name, read_unit(d.unit)) for d in self.f.inputs
                      if d.kind != "bool" and d.unit is not None and self.inputs.get(d.name) is not None)
        return Header(self.actions, tuple(self.inputs.items()), allowed, units=units)

    def observation_model(self) -> None:
        """``observe`` and ``motor`` lines (docs/language.md#observation-model): each
        command declared once with a unit; each (action, command) pair given exactly
        one rule whose expected value has the command's dimension."""
        commands: dict[str, Dim] = {}
        for o in self.f.observed:
            if o.name in KEYWORDS:
                self.error("E217", o.name_span, name=o.name, what="a command")
            elif o.name in commands or o.name in self.inputs or o.name in self.actions:
                self.error("E209", o.name_span, what="name", name=o.name)
            elif o.kind != "num":
                self.error("E221", o.span, message=f"command {o.name!r} must be `num`: an observed command is "
                                                   f"a scalar (declare a vector's components as two commands)")
            elif o.dim is None:
                self.failed = True  # the unit was reported by the parser
            else:
                commands[o.name] = o.dim
        seen: set[tuple[str, str]] = set()
        for m in self.f.motors:
            if self.actions and m.action not in self.actions:
                self.error("E208", m.action_span, name=m.action, actions=", ".join(self.actions))
            want = commands.get(m.command)
            if want is None:
                if not any(o.name == m.command for o in self.f.observed):
                    known = ", ".join(commands) or "none (declare one: observe NAME : num UNIT)"
                    self.error("E221", m.command_span, message=f"unknown command {m.command!r}; "
                                                               f"the observed commands are {known}")
                continue
            if (m.action, m.command) in seen:
                self.error("E209", m.span, what="motor rule", name=f"{m.action}: {m.command}")
                continue
            seen.add((m.action, m.command))
            self.motor_rule(m, want)
        for c in commands:
            at = next(o.span for o in self.f.observed if o.name == c)
            for a in self.actions:
                if (a, c) not in seen:
                    self.error("E223", at, message=f"action {a!r} has no motor rule for command {c!r}: "
                                                   f"add `motor {a}: {c} ~ normal(MEAN, SD)`")
        if self.f.motors and not self.f.observed:
            self.error("E221", self.f.motors[0].span,
                       message="a motor rule needs the commands declared first: observe NAME : num UNIT")

    def motor_rule(self, m: n.MotorDecl, want: Dim) -> None:
        """A rule's expected value (a scalar expression of the inputs; a bare literal
        is in the command's unit) and its standard deviation (positive, the command's dimension)."""
        used = [x for x in n.walk(m.mean) if isinstance(x, (n.Start, n.Hole))]
        if used:
            what = "`start`" if isinstance(used[0], n.Start) else f"the hole {used[0].text}"
            self.error("E222", used[0].span, message=f"a motor rule's expected value is an expression of the "
                                                     f"inputs; it cannot use {what}")
            return
        t = self.infer(m.mean)
        if t is None:
            return
        if not isinstance(t, Num):
            self.error("E206", m.mean.span, found=_describe(t))
            return
        literal = isinstance(m.mean, n.Number) or isinstance(m.mean, n.Neg) and isinstance(m.mean.operand, n.Number)
        if not literal and t.dim != want:
            self.error("E222", m.mean.span, message=f"the expected value of {m.command!r} must be "
                                                    f"{want.describe()}, found {_describe(t)}")
        if not m.sd > 0:
            self.error("E222", m.sd_span, message=f"the standard deviation of {m.command!r} must be positive, "
                                                  f"found {m.sd:g}")
        elif m.sd_unit is not None and m.sd_dim is not None and m.sd_dim != want:
            self.error("E222", m.sd_span, message=f"the standard deviation of {m.command!r} must be "
                                                  f"{want.describe()}, found {m.sd_dim.describe()}")
        elif m.sd_unit is not None and m.sd_dim is None:
            self.failed = True  # the unit was reported by the parser

    # -- policy --------------------------------------------------------------------
    def policy(self, p: n.Policy) -> None:
        always = False
        for b in p.branches:
            if always:
                self.diags.add("W218", self.file, b.span)
            t = self.infer(b.cond)
            if t is not None and not isinstance(t, Bool):
                self.error("E205", b.cond.span, found=_describe(t))
            self.action(b.action, b.action_span)
            always = always or _constant(b.cond) is True
        self.action(p.default, p.default_span)
        for pair in self.unfixed:
            for h in pair:
                if self.hole_dims.get(h.key) is None:
                    self.error("E302", h.span, hole=h.text,
                               why="neither side of the comparison has a dimension; compare it with a feature (?e or an expression of the inputs)")
                    break

    def action(self, name: str, span: Span) -> None:
        if self.actions and name not in self.actions:
            self.error("E208", span, name=name, actions=", ".join(self.actions))

    # -- expressions -------------------------------------------------------------------
    def infer(self, e: n.Expr, *, comparison_side: bool = False) -> Type | None:
        """The type of ``e``; None where an error was already reported below."""
        match e:
            case n.Number():
                return Num(DIMENSIONLESS)
            case n.Name(name=name):
                if name in self.inputs:
                    return self.inputs[name]
                if self.in_assert and name == NEXT:
                    return Action()
                if name in self.actions:
                    return Action()
                close = difflib.get_close_matches(name, [*self.inputs, *self.actions], n=1)
                hint = f"; did you mean {close[0]!r}?" if close else ""
                if not self.inputs and not self.actions:
                    hint = ""
                self.error("E200", e.span, name=name, hint=hint)
                return None
            case n.Start():
                return Action()
            case n.BoolLit():
                return Bool()
            case n.Hole():
                match kind_of(e.kind).role:
                    case Role.CONDITION:
                        return Bool()
                    case Role.THRESHOLD:
                        if not comparison_side:
                            self.error("E300", e.span)
                            return None
                        return Num(self.hole_dims.get(e.key))
                    case Role.SCALAR:
                        return Num(self.hole_dims.setdefault(e.key, None))
                    case _ as role:
                        assert_never(role)
            case n.Field(base=b, field=fld):
                t = self.scalar_or_vector(b)
                if t is None:
                    return None
                op = ops.FIELDS.get(fld)  # the parser admits only the table's fields
                if op is None or op.signature((_kind(t),)) is None:
                    self.error("E215", e.span, field=fld, found=_describe(t))
                    return None
                return self.apply(op, e, (b,), [t])
            case n.Neg(operand=o):
                return self.scalar_or_vector(o)
            case n.Not(operand=o):
                ot = self.infer(o)
                if ot is not None and not isinstance(ot, Bool):
                    self.error("E205", o.span, found=_describe(ot))
                return Bool()
            case n.Logic(left=l, right=r):
                for side in (l, r):
                    st = self.infer(side)
                    if st is not None and not isinstance(st, Bool):
                        self.error("E205", side.span, found=_describe(st))
                return Bool()
            case n.Binary():
                return self.binary(e)
            case n.Call():
                return self.call(e)
            case n.Compare():
                return self.compare(e)
            case _:
                assert_never(e)

    def scalar_or_vector(self, e: n.Expr) -> Num | Vec | None:
        """Infer an operand of arithmetic: conditions, actions and ``?b`` are errors."""
        if stands_for(e, Role.CONDITION):
            self.error("E303", e.span)
            return None
        t = self.infer(e)
        if t is None:
            return None
        if isinstance(t, (Num, Vec)):
            return t
        self.error("E206", e.span, found=_describe(t))
        return None

    def binary(self, e: n.Binary) -> Type | None:
        lt = self.scalar_or_vector(e.left)
        rt = self.scalar_or_vector(e.right)
        if lt is None or rt is None:
            return None
        op = ops.INFIX[e.op]
        if op.signature((_kind(lt), _kind(rt))) is None:
            self.error("E212", e.span, op=e.op, left=_describe(lt), right=_describe(rt), hint=op.hint)
            return None
        return self.apply(op, e, (e.left, e.right), [lt, rt])

    def call(self, e: n.Call) -> Type | None:
        op = ops.FUNCTIONS.get(e.func)
        if op is None:
            self.error("E211", e.span, name=e.func, known=", ".join(ops.FUNCTIONS))
            for a in e.args:
                self.infer(a)
            return None
        if len(e.args) != op.arity:
            self.error("E204", e.span, func=e.func, n=op.arity, s="" if op.arity == 1 else "s", found=len(e.args))
            return None
        maybe = [self.scalar_or_vector(a) for a in e.args]
        types = [t for t in maybe if t is not None]
        if len(types) != len(maybe):
            return None
        kinds = tuple(_kind(t) for t in types)
        if op.signature(kinds) is None:
            allowed = [{s.args[i] for s in op.signatures} for i in range(op.arity)]
            bad = [i for i, k in enumerate(kinds) if k not in allowed[i]]
            for i in bad:
                self.error("E203", e.args[i].span, func=e.func, expected=ops.expected_args(op), found=_describe(types[i]))
            if not bad:  # each kind is allowed somewhere, not in this combination
                self.error("E203", e.span, func=e.func, expected=ops.expected_args(op),
                           found=" and ".join(_describe(t) for t in types))
            return None
        return self.apply(op, e, e.args, types)

    def apply(self, op: ops.Op, e: n.Binary | n.Call | n.Field, args: tuple[n.Expr, ...],
              types: list[Num | Vec]) -> Type | None:
        """The type of ``op`` applied to arguments of ``types`` (kinds already checked):
        its dimension rule, pushing the dimensions it demands into free arguments."""
        sig = op.signature(tuple(_kind(t) for t in types))
        assert sig is not None
        out = op.rule.forward([t.dim for t in types])
        if isinstance(out, Mismatch):
            self.dimension_mismatch(op, e, args, types, out)
            return None
        dim, fixes = out
        for i, d in fixes.items():
            self.fix(args[i], d)
        return Num(dim) if sig.result == "num" else Vec(dim)

    def dimension_mismatch(self, op: ops.Op, e: n.Binary | n.Call | n.Field, args: tuple[n.Expr, ...],
                           types: list[Num | Vec], bad: Mismatch) -> None:
        rule = op.rule
        if isinstance(rule, ops.Same):
            if self.conflict(args, types):
                return
            if op.syntax == "infix":
                self.error("E202", e.span, verb=op.verb, left=_describe(types[0]), right=_describe(types[1]))
            else:
                self.error("E203", e.span, func=op.name, expected=f"{ops.expected_args(op)} of the same dimension",
                           found=" and ".join(_describe(t) for t in types))
        elif isinstance(rule, ops.SquareRoot):
            d = types[0].dim
            self.error("E213", args[0].span, func=op.name, found=d.describe() if d is not None else _describe(types[0]))
        else:
            for i in bad.args:
                self.error("E203", args[i].span, func=op.name, expected=ops.expected_args(op), found=_describe(types[i]))

    def compare(self, e: n.Compare) -> Type | None:
        if e.op in n.EQ_OPS:
            return self.equality(e)
        if isinstance(e.left, n.Start) or isinstance(e.right, n.Start):
            self.error("E207", e.span, found=f"`{e.op}`")
            return Bool()
        lt = self.comparison_side(e.left)
        rt = self.comparison_side(e.right)
        if lt is None or rt is None:
            return Bool()
        l_free = self.adapts(e.left)
        r_free = self.adapts(e.right)
        ld = None if l_free else lt.dim
        rd = None if r_free else rt.dim
        if ld is not None and rd is not None:
            if ld != rd and not self.conflict((e.left, e.right), [lt, rt]):
                self.error("E201", e.span, left=_describe(lt), right=_describe(rt))
            return Bool()
        if ld is None and rd is not None:
            self.fix(e.left, rd)
        elif rd is None and ld is not None:
            self.fix(e.right, ld)
        elif l_free and r_free:
            holes = [s for s in (e.left, e.right) if isinstance(s, n.Hole)]
            if holes:
                # A named hole may still be fixed by a later comparison; decided in policy().
                self.unfixed.append(tuple(holes))
        return Bool()

    def conflict(self, sides: tuple[n.Expr, ...], types: list[Num | Vec]) -> bool:
        """A named ``?e`` whose dimension was fixed elsewhere meets another one here:
        report that on the hole (E301) rather than blaming the operator."""
        for i, side in enumerate(sides):
            other = next((t.dim for j, t in enumerate(types) if j != i and t.dim is not None), None)
            if isinstance(side, n.Hole) and not stands_for(side, Role.CONDITION) and side.name is not None \
                    and other is not None:
                self.fix(side, other)
                return True
        return False

    def adapts(self, e: n.Expr) -> bool:
        """A literal, or a ``?x`` whose dimension is not fixed yet (a named one may
        have been fixed by an earlier comparison), takes the other side's dimension."""
        if isinstance(e, n.Hole) and stands_for(e, Role.THRESHOLD):
            return self.hole_dims.get(e.key) is None
        return _adapts(e)

    def comparison_side(self, e: n.Expr) -> Num | None:
        if stands_for(e, Role.CONDITION):
            self.error("E303", e.span)
            return None
        t = self.infer(e, comparison_side=True)
        if t is None:
            return None
        if isinstance(t, Num):
            return t
        if isinstance(t, Action):
            self.error("E207", e.span, found=_describe(t))
            return None
        self.error("E206", e.span, found=_describe(t))
        return None

    def equality(self, e: n.Compare) -> Type:
        if isinstance(e.left, n.Start) or self.in_assert and e.left == n.Name(NEXT) and NEXT not in self.inputs:
            if isinstance(e.right, n.Name) and e.right.name in self.actions:
                return Bool()
            if isinstance(e.right, n.Name) and e.right.name not in self.inputs:
                self.error("E208", e.right.span, name=e.right.name, actions=", ".join(self.actions))
                return Bool()
            t = self.infer(e.right)
            self.error("E207", e.right.span, found=_describe(t) if t is not None else "something else")
            return Bool()
        self.infer(e.left)
        self.infer(e.right)
        self.error("E216", e.span, op=e.op)
        return Bool()

    # -- pushing a known dimension into holes ------------------------------------------
    def fix(self, e: n.Expr, dim: Dim) -> None:
        """``e`` (a scalar whose dimension was not known) must have ``dim``."""
        match e:
            case n.Hole() if not stands_for(e, Role.CONDITION):
                key = e.key
                first = self.hole_first.get(key)
                if first is not None and first[0] != dim:
                    self.error("E301", e.span, hole=e.text, first=dim.describe(), second=first[0].describe())
                    return
                self.hole_first.setdefault(key, (dim, e.span))
                self.hole_dims[key] = dim
            case n.Neg(operand=o):
                self.fix(o, dim)
            case n.Binary() | n.Call() | n.Field():
                op, args = _operator(e)
                if op is None or len(args) != op.arity:
                    return  # reported where it was inferred
                wanted = op.rule.inverse(dim, op.arity, lambda i: self._known(args[i]))
                for arg, want in zip(args, wanted):
                    if isinstance(want, Mismatch):
                        for h in n.holes(arg):
                            self.error("E301", h.span, hole=h.text, first=want.need or dim.describe(),
                                       second="a dimension with integer exponents")
                    elif want is not None:
                        self.fix(arg, want)
            case n.Hole() | n.Number() | n.Name() | n.Start() | n.BoolLit() | n.Not() | n.Logic() | n.Compare():
                pass  # nothing below takes a dimension from here
            case _:
                assert_never(e)

    def _known(self, e: n.Expr) -> Dim | None:
        """The dimension of an already-checked scalar, if fixed (quiet: no new errors)."""
        quiet = _Checker(self.f, self.file, Diagnostics())
        quiet.actions, quiet.inputs, quiet.hole_dims = self.actions, self.inputs, dict(self.hole_dims)
        t = quiet.infer(e, comparison_side=True)
        return t.dim if isinstance(t, (Num, Vec)) else None


def _kind(t: Num | Vec) -> ops.Kind:
    return "vec" if isinstance(t, Vec) else "num"


def _operator(e: n.Binary | n.Call | n.Field) -> tuple[ops.Op | None, tuple[n.Expr, ...]]:
    """The table's operator of an operator node (None for an unknown function) and its arguments."""
    match e:
        case n.Binary(op=op, left=l, right=r):
            return ops.INFIX.get(op), (l, r)
        case n.Call(func=f, args=args):
            return ops.FUNCTIONS.get(f), args
        case n.Field(base=b, field=fld):
            return ops.FIELDS.get(fld), (b,)
        case _:
            assert_never(e)


def _adapts(e: n.Expr) -> bool:
    """A literal or a ``?x`` takes the dimension of the other side of its comparison."""
    return isinstance(e, n.Number) or stands_for(e, Role.THRESHOLD)



def _constant(e: n.Expr) -> bool | None:
    """The value of a condition that does not depend on the state, else None."""
    match e:
        case n.BoolLit(value=v):
            return v
        case n.Not(operand=o):
            inner = _constant(o)
            return None if inner is None else not inner
        case n.Logic(op=op, left=l, right=r):
            a, b = _constant(l), _constant(r)
            absorbing = op == "||"  # true absorbs ||, false absorbs &&
            if a is absorbing or b is absorbing:
                return absorbing
            return None if a is None or b is None else (not absorbing)
        case n.Compare() | n.Name() | n.Hole():
            return None  # depends on the state (a bool input, a ?b)
        case n.Number() | n.Start() | n.Field() | n.Neg() | n.Binary() | n.Call():
            return None  # not a condition; reported by infer
        case _:
            assert_never(e)


def _describe(t: Type | None) -> str:
    if t is None:
        return "something else"
    if isinstance(t, Num) and t.dim is not None:
        return t.dim.describe()
    return t.describe()


def require_program(checked: Checked, filename: str, diags: Diagnostics) -> bool:
    """Programs (for eval, run, repair) have a policy and no holes."""
    f = checked.file
    if f.policy is None:
        diags.add("E304", filename, Span(1, 1, 1, 2), holes="no policy at all")
        return False
    hs = f.all_holes()
    if hs:
        names = ", ".join(dict.fromkeys(h.text for h in hs))
        diags.add("E304", filename, hs[0].span or NO_SPAN, holes=names)
        return False
    return True
