"""Printing: syntax trees -> canonical `.asp` text.

Takes: :mod:`ldips.lang.nodes` trees (parsed, synthesized or generated).
Returns: text that parses back to an equal tree, ``parse(pretty(f)) == f``,
with the fewest parentheses that keep the tree's shape.
"""

from __future__ import annotations

import math
from typing import assert_never

from ldips.lang import nodes as n
from ldips.lang.domains import domain_text
from ldips.lang.ops import INFIX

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
    text, own = _expr(e)
    return f"({text})" if own < prec else text


def _expr(e: n.Expr) -> tuple[str, int]:
    match e:
        case n.Number(value=v):
            text = number(v)
            return text, (_UNARY if text.startswith("-") else _ATOM)
        case n.Name(name=name):
            return name, _ATOM
        case n.Start():
            return "start", _ATOM
        case n.BoolLit(value=v):
            return ("true" if v else "false"), _ATOM
        case n.Hole():
            return e.text, _ATOM
        case n.Call(func=f, args=args):
            return f"{f}({', '.join(expr(a) for a in args)})", _ATOM
        case n.Field(base=b, field=f):
            # A number base needs parentheses: `3.x` would read as `3.` then `x`.
            base = f"({expr(b)})" if isinstance(b, n.Number) else expr(b, _POSTFIX)
            return f"{base}.{f}", _POSTFIX
        case n.Neg(operand=o):
            # `-3` reads back as the literal -3, so a negated literal keeps its parentheses.
            inner = f"({expr(o)})" if isinstance(o, n.Number) else expr(o, _UNARY)
            return f"-{inner}", _UNARY
        case n.Not(operand=o):
            return f"!{expr(o, _NOT)}", _NOT
        case n.Binary(op=op, left=l, right=r):
            level = INFIX[op].level
            assert level is not None
            own = _LEVEL[level]
            return f"{expr(l, own)} {op} {expr(r, own + 1)}", own
        case n.Compare(op=op, left=l, right=r):
            return f"{expr(l, _SUM)} {op} {expr(r, _SUM)}", _CMP
        case n.Logic(op=op, left=l, right=r):
            own = _OR if op == "||" else _AND
            return f"{expr(l, own)} {op} {expr(r, own + 1)}", own
        case _:
            assert_never(e)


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
        case _:
            assert_never(d)


def policy(p: n.Policy) -> str:
    lines = []
    for i, b in enumerate(p.branches):
        lines.append(f"{'if' if i == 0 else 'elif'} {expr(b.cond)}: {b.action}")
    lines.append(f"else: {p.default}")
    return "\n".join(lines) + "\n"


def asp_file(f: n.AspFile, *, keep_header_text: bool = False) -> str:
    """The whole file. With ``keep_header_text`` the header is copied as the
    user wrote it (comments and all) when the tree was parsed from text."""
    trailing = ""
    if keep_header_text and f.header_text:
        header = f.header_text if f.header_text.endswith("\n") else f.header_text + "\n"
        if f.policy is not None and not header.endswith("\n\n"):
            header += "\n"
        # `assert` lines written after the policy are not in the header's text.
        after = header.count("\n")
        trailing = "".join(decl(d) + "\n" for d in f.assertions if d.span.line > after)
        if trailing:
            trailing = "\n" + trailing
    else:
        header = "".join(decl(d) + "\n" for d in f.decls)
        if f.policy is not None:
            header += "\n"
    return header + (policy(f.policy) if f.policy is not None else "") + trailing
