"""Printing: syntax trees -> canonical `.asp` text, and where each node stands in it.

Takes: :mod:`ldips.lang.nodes` trees (parsed, synthesized or generated).
Returns: text that parses back to an equal tree, ``parse(pretty(f)) == f``,
with the fewest parentheses that keep the tree's shape; :func:`layout`
also gives the tree with every policy node's span in that text, the spans
the parser would give, so a written program's places come from its tree.
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import assert_never

from ldips.lang import nodes as n
from ldips.lang.domains import domain_text
from ldips.lang.ops import INFIX
from ldips.lang.source import Span

# Binding strength, loosest first (ASP_LANGUAGE.md section 3).
_OR, _AND, _NOT, _CMP, _SUM, _PRODUCT, _UNARY, _POSTFIX, _ATOM = range(1, 10)
#: An infix operator's binding level (from the operator table) -> strength.
_LEVEL = {"sum": _SUM, "product": _PRODUCT}


def number(value: float) -> str:
    """Shortest text that reads back as exactly ``value``."""
    if not math.isfinite(value):
        raise ValueError(f"cannot print non-finite number {value}")
    if value.is_integer() and abs(value) < 1e16:
        return str(int(value)) if value != 0 or math.copysign(1, value) > 0 else "-0"
    return repr(value)


def expr(e: n.Expr, prec: int = 0) -> str:
    """Text of an expression or condition placed where ``prec`` binds."""
    w = _Writer(1, locate=False)
    _write(e, prec, w)
    return "".join(w.parts)


class _Writer:
    """Text as it is written, the column it has reached (1-based), and whether to
    return each node again with its span (:func:`layout`)."""

    __slots__ = ("parts", "line", "col", "locate")

    def __init__(self, col: int, locate: bool, line: int = 0) -> None:
        self.parts: list[str] = []
        self.line, self.col, self.locate = line, col, locate

    def put(self, text: str) -> None:
        self.parts.append(text)
        self.col += len(text)


def _strength(e: n.Expr) -> int:
    """How tightly the printed ``e`` binds (its own text, without parentheses around it)."""
    match e:
        case n.Number(value=v):
            return _UNARY if number(v).startswith("-") else _ATOM
        case n.Name() | n.Start() | n.BoolLit() | n.Hole() | n.Call():
            return _ATOM
        case n.Field():
            return _POSTFIX
        case n.Neg():
            return _UNARY
        case n.Not():
            return _NOT
        case n.Binary(op=op):
            level = INFIX[op].level
            assert level is not None
            return _LEVEL[level]
        case n.Compare():
            return _CMP
        case n.Logic(op=op):
            return _OR if op == "||" else _AND
        case _:
            assert_never(e)


def _write(e: n.Expr, prec: int, w: _Writer) -> n.Expr:
    """Write ``e`` where ``prec`` binds, parenthesised if it binds looser. Returns ``e``,
    or with ``w.locate`` a copy whose every node spans its text as the parser would
    give it: the node's own text, with the parentheses printed around its
    operands but not those around itself."""
    own = _strength(e)
    if own < prec:
        w.put("(")
    start = w.col
    out: n.Expr = e
    match e:
        case n.Number(value=v):
            w.put(number(v))
        case n.Name(name=name):
            w.put(name)
        case n.Start():
            w.put("start")
        case n.BoolLit(value=v):
            w.put("true" if v else "false")
        case n.Hole():
            w.put(e.text)
        case n.Call(func=f, args=args):
            w.put(f"{f}(")
            written = []
            for i, a in enumerate(args):
                if i:
                    w.put(", ")
                written.append(_write(a, 0, w))
            w.put(")")
            if w.locate:
                out = replace(e, args=tuple(written))
        case n.Field(base=b, field=f):
            # A number base needs parentheses: `3.x` would read as `3.` then `x`.
            base = _operand(b, _POSTFIX, w)
            w.put(f".{f}")
            if w.locate:
                out = replace(e, base=base)
        case n.Neg(operand=o):
            # `-3` reads back as the literal -3, so a negated literal keeps its parentheses.
            w.put("-")
            inner = _operand(o, _UNARY, w)
            if w.locate:
                out = replace(e, operand=inner)
        case n.Not(operand=o):
            w.put("!")
            inner = _write(o, _NOT, w)
            if w.locate:
                out = replace(e, operand=inner)
        case n.Binary(op=op, left=l, right=r) | n.Logic(op=op, left=l, right=r):
            left = _write(l, own, w)
            w.put(f" {op} ")
            right = _write(r, own + 1, w)
            if w.locate:
                out = replace(e, left=left, right=right)
        case n.Compare(op=op, left=l, right=r):
            left = _write(l, _SUM, w)
            w.put(f" {op} ")
            right = _write(r, _SUM, w)
            if w.locate:
                out = replace(e, left=left, right=right)
        case _:
            assert_never(e)
    if w.locate:
        out = replace(out, span=Span(w.line, start, w.line, w.col))
    if own < prec:
        w.put(")")
    return out


def decl(d: n.Decl) -> str:
    match d:
        case n.ActionsDecl(names=names):
            return "actions " + ", ".join(names)
        case n.InputDecl(name=name, kind=kind, unit=unit, domain=domain):
            return f"input {name} : {kind}" + (f" {unit}" if unit is not None else "") + \
                (f" {domain_text(domain)}" if domain is not None else "")
        case n.OpsDecl(ops=ops):
            return "ops " + ", ".join(ops)
        case n.AssertDecl(premise=premise, conclusion=conclusion):
            return "assert " + (f"{expr(premise)} => " if premise is not None else "") + expr(conclusion)
        case n.ObserveDecl(name=name, kind=kind, unit=unit):
            return f"observe {name} : {kind}" + (f" {unit}" if unit is not None else "")
        case n.MotorDecl(action=action, command=command, mean=mean, sd=sd, sd_unit=sd_unit):
            return f"motor {action}: {command} ~ normal({expr(mean)}, {number(sd)}" + \
                (f" {sd_unit}" if sd_unit is not None else "") + ")"
        case _:
            assert_never(d)


def policy(p: n.Policy) -> str:
    return _policy(p, 1, locate=False)[0]


def _operand(e: n.Expr, prec: int, w: _Writer) -> n.Expr:
    """An operand written where ``prec`` binds, a number literal always in parentheses
    (where it would read as something else: ``3.x``, ``-3``)."""
    if not isinstance(e, n.Number):
        return _write(e, prec, w)
    w.put("(")
    out = _write(e, 0, w)
    w.put(")")
    return out


def _policy(p: n.Policy, first_line: int, locate: bool) -> tuple[str, n.Policy]:
    """The policy's text, and (``locate``) the policy with the span of every node
    where the text puts it, the first branch on line ``first_line``."""
    lines = []
    branches = []
    line = first_line
    for i, b in enumerate(p.branches):
        head = "if " if i == 0 else "elif "
        w = _Writer(len(head) + 1, locate, line)
        cond = _write(b.cond, 0, w)
        text = head + "".join(w.parts)
        lines.append(f"{text}: {b.action}")
        if locate:
            action = Span(line, len(text) + 3, line, len(text) + 3 + len(b.action))
            branches.append(replace(b, cond=cond, action_span=action, span=Span(line, 1, line + 1, 1)))
        line += 1
    lines.append(f"else: {p.default}")
    text = "\n".join(lines) + "\n"
    if not locate:
        return text, p
    default = Span(line, 7, line, 7 + len(p.default))
    return text, replace(p, branches=tuple(branches), default_span=default, span=Span(first_line, 1, line + 1, 1))


def _header(f: n.AspFile, keep_header_text: bool) -> tuple[str, str]:
    """The text before the policy, and after it (``assert`` lines written below it)."""
    if keep_header_text and f.header_text:
        header = f.header_text if f.header_text.endswith("\n") else f.header_text + "\n"
        if f.policy is not None and not header.endswith("\n\n"):
            header += "\n"
        # `assert` lines written after the policy are not in the header's text.
        after = header.count("\n")
        trailing = "".join(decl(d) + "\n" for d in f.assertions if d.span.line > after)
        return header, ("\n" + trailing) if trailing else ""
    header = "".join(decl(d) + "\n" for d in f.decls)
    return (header + "\n" if f.policy is not None else header), ""


def asp_file(f: n.AspFile, *, keep_header_text: bool = False) -> str:
    """The whole file. With ``keep_header_text`` the header is copied as the
    user wrote it (comments and all) when the tree was parsed from text."""
    header, trailing = _header(f, keep_header_text)
    return header + (policy(f.policy) if f.policy is not None else "") + trailing


def layout(f: n.AspFile, *, keep_header_text: bool = False, above: int = 0) -> tuple[str, n.AspFile]:
    """:func:`asp_file`'s text and the tree with each policy node's span where that
    text puts it (as parsing the text would give them), for ``above`` lines
    written before the file (comments): the places of a synthesized program
    come from its tree, without parsing it back."""
    header, trailing = _header(f, keep_header_text)
    if f.policy is None:
        return header + trailing, f
    text, located = _policy(f.policy, above + header.count("\n") + 1, locate=True)
    return header + text + trailing, replace(f, policy=located)
