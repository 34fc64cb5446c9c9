"""Parsing: `.asp` text -> :class:`ldips.lang.nodes.AspFile`.

Takes: a :class:`ldips.lang.source.SourceFile` and a :class:`Diagnostics` collector.
Returns: the syntax tree, or ``None`` when the text has syntax errors (each
reported as E1xx with its location and what was expected, in the
language's own words rather than Lark's terminal names).

The grammar is ``grammars/asp.lark`` (shipped in the wheel as
``ldips.grammars``). After a syntax error the parser blanks the offending
statement and parses again, so one run reports the syntax errors of every
statement, not only the first.
"""

from __future__ import annotations

import re
from functools import cache
from importlib import resources
from typing import Any

from lark import Lark, Token, Transformer, Tree, v_args
from lark.exceptions import UnexpectedCharacters, UnexpectedEOF, UnexpectedInput, UnexpectedToken, VisitError

from ldips.lang import nodes as n
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.dims import UnitError
from ldips.lang.units import read_unit
from ldips.lang import holes
from ldips.lang.domains import DomainError, Interval, parse_domain, split_domain
from ldips.lang.ops import FIELDS
from ldips.lang.source import SourceFile, Span

#: Lines beginning with these words start a statement (used to resynchronise).
STATEMENT_WORDS = ("actions", "input", "ops", "assert", "observe", "motor", "if", "elif", "else")
#: Placeholder statements that keep the parser in step after an error.
_PLACEHOLDER = {
    "actions": "actions A_, B_",
    "input": "input x_ : num 1",
    "ops": "ops +",
    "assert": "assert true",
    "observe": "observe c_ : num 1",
    "motor": "motor A_: c_ ~ normal(0, 1)",
    "if": "if true: A_",
    "elif": "elif true: A_",
    "else": "else: A_",
}
MAX_SYNTAX_ERRORS = 20
#: Deepest syntax tree accepted. Every later stage (builder, checker, printer,
#: evaluator) recurses over the tree, so a deeper one (`g + g + ... + g` with
#: thousands of terms) would exhaust Python's stack instead of getting an error.
MAX_NESTING = 150
#: Longest chain of one operator (`a && b && ...`, `g + g + ...`) accepted: it
#: nests as deep as its length, with room for the statement around it.
MAX_CHAIN = MAX_NESTING - 10


class _Newlines:
    """Post-lexer: newlines mean 'end of statement' only outside parentheses."""

    always_accept = ("_NL",)

    def process(self, stream):  # noqa: ANN001 - lark's interface
        depth = 0
        last: Token | None = None
        for tok in stream:
            if tok.type == "_NL":
                if depth > 0 or last is None or last.type == "_NL":
                    continue
            elif tok.type == "LPAR":
                depth += 1
            elif tok.type == "RPAR":
                depth = max(depth - 1, 0)
            last = tok
            yield tok
        if last is not None and last.type != "_NL":
            yield Token.new_borrow_pos("_NL", "\n", last)


@cache
def _lark() -> Lark:
    grammar = resources.files("ldips.grammars").joinpath("asp.lark").read_text(encoding="utf-8")
    return Lark(
        grammar,
        start="file",
        parser="lalr",
        lexer="contextual",
        postlex=_Newlines(),
        propagate_positions=True,
        maybe_placeholders=False,
        # Lark keeps the built tables in a temporary file keyed by the grammar,
        # so later runs (every `ldips check`) skip building them.
        cache=True,
    )


def parse(source: SourceFile, diags: Diagnostics) -> n.AspFile | None:
    """Parse a whole file. Syntax errors go to ``diags``; then the result is None."""
    text = source.text
    seen: set[tuple[int, int]] = set()
    for _ in range(MAX_SYNTAX_ERRORS):
        try:
            tree = _lark().parse(text)
        except UnexpectedInput as err:
            at = (getattr(err, "line", 0), getattr(err, "column", 0))
            if at not in seen:
                seen.add(at)
                _report_syntax(err, source, diags)
            patched = _blank_statement(text, err)
            if patched is None or patched == text:
                return None
            text = patched
            continue
        deep = _too_deep(tree)
        if deep is not None:
            where, depth, terms, op = deep
            if terms * 2 > depth:  # mostly one flat chain `a && b && ...`: long, not nested
                diags.add("E112", source.name, _span(where.meta), count=terms, op=op, limit=MAX_CHAIN,
                          hint=", or write the alternatives as branches with the same action" if op == "||" else "")
            else:
                diags.add("E111", source.name, _span(where.meta), depth=depth, limit=MAX_NESTING)
            return None
        # Build even after syntax errors (on the text with the bad statements
        # blanked), so malformed holes, numbers and units elsewhere are reported too.
        builder = _Build(source, diags)
        try:
            result = builder.transform(tree)
        except VisitError as err:  # a bug in the builder, not the user's fault
            raise err.orig_exc from err
        return None if builder.failed or seen else result
    return None


def parse_text(text: str, name: str = "<string>") -> n.AspFile:
    """Parse text that is known to be valid (tests, built-in headers); ValueError otherwise."""
    diags = Diagnostics()
    result = parse(SourceFile(name, text), diags)
    if result is None:
        raise ValueError("; ".join(d.message for d in diags.items))
    return result


# -- syntax errors -----------------------------------------------------------------
_FRIENDLY = {
    "NAME": "a name",
    "NUMBER": "a number",
    "HOLE": "a hole",
    "UNIT": "a unit",
    "SD_UNIT": "a unit",
    "_NL": "end of line",
    "$END": "end of file",
    "CMPOP": "a comparison",
}
_EXPRESSION_START = {"NAME", "NUMBER", "HOLE", "LPAR", "MINUS", "BANG", "START", "TRUE", "FALSE"}


def _describe_token(tok: Token) -> str:
    if tok.type == "$END":
        return "end of file"
    if tok.type == "_NL":
        return "end of line"
    if tok.type == "HOLE":
        return f"hole {tok.value!r}"
    if tok.type == "NAME":
        return f"name {tok.value!r}"
    if tok.type == "NUMBER":
        return f"number {tok.value}"
    if tok.type == "UNIT":
        # The lexer's fallback reads "rest of the line" where nothing fits;
        # name only the first word or symbol, which is what went wrong.
        word = re.match(r"[A-Za-z0-9_.]+|\S", tok.value.strip())
        return f"{word.group(0) if word else tok.value.strip()!r}"
    return f"{tok.value!r}"


def _describe_expected(names: set[str]) -> str:
    lark = _lark()
    words: list[str] = []
    if len(names & _EXPRESSION_START) >= 4:
        words.append("an expression")
        names = names - _EXPRESSION_START
    for name in sorted(names):
        if name in _FRIENDLY:
            words.append(_FRIENDLY[name])
            continue
        try:
            pattern = lark.get_terminal(name).pattern
        except KeyError:
            words.append(name.lower())
            continue
        if pattern.type == "str":
            words.append(f"'{pattern.value}'")
        else:
            words.append(name.lower())
    words = sorted(set(words), key=lambda w: (w.startswith("'"), w))
    if not words:
        return "something else"
    if len(words) == 1:
        return words[0]
    return ", ".join(words[:-1]) + " or " + words[-1]


def _token_span(tok: Token) -> Span:
    line, col = tok.line or 1, tok.column or 1
    end_line = tok.end_line or line
    end_col = tok.end_column or col + max(len(tok.value), 1)
    if tok.type == "_NL":  # point just past the end of the line, not at the next one
        end_line, end_col = line, col + 1
    return Span(line, col, end_line, max(end_col, col + 1))


_CHAINS = {"and_": "&&", "or_": "||"}


def _too_deep(tree: Tree) -> tuple[Tree, int, int, str] | None:
    """The first whole condition (file > policy > branch > condition) holding a
    sub-tree deeper than MAX_NESTING, with its depth and its longest chain of one
    left-associative operator (``a && b && c`` is a chain of 3 terms) and that
    operator; found iteratively, without recursion."""
    stack: list[tuple[Tree, int, Tree]] = [(tree, 1, tree)]
    while stack:
        node, depth, outer = stack.pop()
        if depth > MAX_NESTING:
            return (outer, *_depth_and_chain(outer))
        stack.extend((c, depth + 1, c if depth < 4 else outer) for c in node.children if isinstance(c, Tree))
    return None


def _depth_and_chain(top: Tree) -> tuple[int, int, str]:
    """Depth of ``top`` and its longest chain (terms, operator)."""
    deepest, longest, op = 0, 0, ""
    stack: list[tuple[Tree, int, int]] = [(top, 1, 1)]
    while stack:
        node, depth, chain = stack.pop()
        deepest = max(deepest, depth)
        for i, c in enumerate(node.children):
            if not isinstance(c, Tree):
                continue
            same = i == 0 and c.data == node.data and node.data in ("and_", "or_", "binary")
            link = chain + 1 if same else 1
            if same and link + 1 > longest:
                longest, op = link + 1, _chain_op(node)
            stack.append((c, depth + 1, link))
    return deepest, longest, op


def _chain_op(node: Tree) -> str:
    if node.data in _CHAINS:
        return _CHAINS[str(node.data)]
    sym = node.children[1]
    tok = sym.children[0] if isinstance(sym, Tree) else sym
    return str(tok)


def _report_syntax(err: UnexpectedInput, source: SourceFile, diags: Diagnostics) -> None:
    if isinstance(err, UnexpectedToken):
        expected = _describe_expected(set(err.accepts or err.expected))
        if err.token.type == "$END":
            diags.add("E102", source.name, source.end_span(), expected=expected)
            return
        found = _describe_token(err.token)
        if err.token.type == "HOLE" and holes.read(err.token.value) is None:
            found = f"malformed hole {err.token.value!r}"
        span = _token_span(err.token)
        if err.token.type == "UNIT":
            word = re.match(r"[A-Za-z0-9_.]+|\S", err.token.value.strip())
            span = Span(span.line, span.column, span.line, span.column + len(word.group(0) if word else "?"))
        diags.add("E100", source.name, span, found=found, expected=expected)
    elif isinstance(err, UnexpectedCharacters):
        span = Span(err.line, err.column, err.line, err.column + 1)
        at = err.pos_in_stream
        char = source.text[at] if at is not None and at < len(source.text) else "?"
        diags.add("E101", source.name, span, char=char, expected=_describe_expected(set(err.allowed or ())))
    elif isinstance(err, UnexpectedEOF):
        diags.add("E102", source.name, source.end_span(), expected=_describe_expected(set(err.expected)))


def _blank_statement(text: str, err: UnexpectedInput) -> str | None:
    """Replace the statement holding the error by a placeholder of the same kind."""
    line = getattr(err, "line", None)
    if isinstance(err, UnexpectedToken) and err.token.type == "$END":
        return None
    if not line or line < 1:
        return None
    lines = text.split("\n")
    if line > len(lines):
        return None

    def word(i: int) -> str | None:
        stripped = lines[i].lstrip()
        for w in STATEMENT_WORDS:
            if re.match(rf"{w}\b", stripped):
                return w
        return None

    first = line - 1
    while first > 0 and word(first) is None:
        first -= 1
    last = line  # exclusive
    while last < len(lines) and word(last) is None and lines[last].strip() and not lines[last].lstrip().startswith("#"):
        last += 1
    kind = word(first)
    replacement = [_PLACEHOLDER.get(kind, "") if kind else ""] + [""] * (last - first - 1)
    return "\n".join(lines[:first] + replacement + lines[last:])


# -- tree -> nodes --------------------------------------------------------------------
def _span(meta) -> Span:  # noqa: ANN001 - lark Meta
    return Span(meta.line, meta.column, meta.end_line, meta.end_column)


@v_args(meta=True)
class _Build(Transformer):
    """Lark tree -> ldips.lang.nodes, with spans; reports malformed holes, numbers, units."""

    def __init__(self, source: SourceFile, diags: Diagnostics) -> None:
        super().__init__()
        self.source = source
        self.diags = diags
        self.failed = False

    def _error(self, code: str, span: Span, **fields: Any) -> None:
        self.failed = True
        self.diags.add(code, self.source.name, span, **fields)

    # header
    def file(self, meta, items):
        # `assert` lines after the policy are declarations too (kept in reading order).
        decls = tuple(i for i in items if not isinstance(i, n.Policy))
        policies = [i for i in items if isinstance(i, n.Policy)]
        policy = policies[0] if policies else None
        header = self.source.text
        if policy is not None:
            offsets = _line_offsets(self.source.text)
            header = self.source.text[: offsets[policy.span.line - 1]]
        return n.number_holes(n.AspFile(decls, policy, header_text=header, source_text=self.source.text))

    def actions_decl(self, meta, toks):
        return n.ActionsDecl(tuple(str(t) for t in toks), tuple(_token_span(t) for t in toks), _span(meta))

    def kind(self, meta, toks):
        return str(toks[0])

    def observe_decl(self, meta, items):
        d = self.input_decl(meta, items)
        return n.ObserveDecl(d.name, d.kind, d.unit, d.dim, d.name_span, d.unit_span, d.span)

    def motor_decl(self, meta, items):
        action, command, mean, sd_tok, *rest = items
        sd_unit, sd_dim = None, None
        if rest:
            unit_tok = rest[0]
            sd_unit = str(unit_tok).rstrip()
            try:
                sd_dim = read_unit(sd_unit).dim
            except UnitError as e:
                col = unit_tok.column + e.offset
                self._error("E110", Span(unit_tok.line, col, unit_tok.line, col + e.length), message=e.message)
        sd_span = _token_span(sd_tok)
        if rest:
            sd_span = Span(sd_span.line, sd_span.column, rest[0].line, rest[0].column + len(sd_unit or ""))
        return n.MotorDecl(str(action), str(command), mean, float(sd_tok), sd_unit, sd_dim,
                           _token_span(action), _token_span(command), sd_span, _span(meta))

    def input_decl(self, meta, items):
        name, kind = items[0], items[1]
        unit_tok = items[2] if len(items) > 2 else None
        unit: str | None = None
        dim = None
        domain = None
        unit_span = Span(0, 0, 0, 0)
        if unit_tok is not None:
            unit, domain = self._domain(unit_tok, kind)
        if unit_tok is not None and unit:
            unit_span = Span(unit_tok.line, unit_tok.column, unit_tok.line, unit_tok.column + len(unit))
            if kind == "bool":
                self._error("E110", unit_span, message=f"a bool input takes no unit, found {unit!r}")
            else:
                try:
                    dim = read_unit(unit).dim
                except UnitError as e:
                    col = unit_tok.column + e.offset
                    self._error("E110", Span(unit_tok.line, col, unit_tok.line, col + e.length), message=e.message)
        elif kind != "bool":
            self._error(
                "E110", _token_span(name),
                message=f"input {str(name)!r} needs a unit after `{kind}` (use 1 for dimensionless)",
            )
        if kind == "bool" and not unit:
            unit = None
        return n.InputDecl(str(name), kind, unit, dim, _token_span(name), unit_span, _span(meta), domain)

    def _domain(self, tok: Token, kind: str) -> tuple[str, tuple[Interval, ...] | None]:
        """The unit text before an ``in [lo, hi]`` range, and the range (E113 if unreadable)."""
        text = str(tok).rstrip()
        unit, written, at = split_domain(text)
        if written is None:
            return text, None
        try:
            return unit.rstrip(), parse_domain(written, kind)
        except DomainError as e:
            line, col = tok.line or 1, (tok.column or 1) + at + e.offset
            self._error("E113", Span(line, col, line, col + e.length), message=e.message)
            return unit.rstrip(), None

    def assert_implies(self, meta, items):
        premise, conclusion = items
        return n.AssertDecl(conclusion, premise, _span(meta))

    def assert_holds(self, meta, items):
        (conclusion,) = items
        return n.AssertDecl(conclusion, None, _span(meta))

    def op(self, meta, toks):
        return "".join(str(t) for t in toks), _span(meta)

    def ops_decl(self, meta, ops):
        return n.OpsDecl(tuple(o for o, _ in ops), tuple(s for _, s in ops), _span(meta))

    # policy
    def policy(self, meta, items):
        *branches, (default, default_span) = items
        return n.Policy(tuple(branches), default, default_span, _span(meta))

    def if_branch(self, meta, items):
        cond, action = items
        return n.Branch(cond, str(action), _token_span(action), _span(meta))

    elif_branch = if_branch

    def else_branch(self, meta, items):
        (action,) = items
        return str(action), _token_span(action)

    # conditions and expressions
    def or_(self, meta, items):
        return n.Logic("||", items[0], items[1], _span(meta))

    def and_(self, meta, items):
        return n.Logic("&&", items[0], items[1], _span(meta))

    def not_(self, meta, items):
        return n.Not(items[0], _span(meta))

    def compare(self, meta, items):
        left, op, right = items
        return n.Compare(str(op), left, right, _span(meta))

    def sum_op(self, meta, toks):
        return str(toks[0])

    product_op = sum_op

    def binary(self, meta, items):
        left, op, right = items
        return n.Binary(op, left, right, _span(meta))

    def neg(self, meta, items):
        (operand,) = items
        span = _span(meta)
        # `-3` is the literal minus three (so printed negative thresholds read
        # back equal); `-(3)` stays a negation.
        if isinstance(operand, n.Number) and not self._parenthesised(span, operand.span):
            return n.Number(-operand.value, span)
        return n.Neg(operand, span)

    def _parenthesised(self, outer: Span, inner: Span) -> bool:
        if outer.line != inner.line:
            return True
        line = self.source.line_text(outer.line)
        return "(" in line[outer.column - 1 : inner.column - 1]

    def field(self, meta, items):
        base, name = items
        if str(name) not in FIELDS:
            known = [f"'.{f}'" for f in FIELDS]
            self._error("E100", _token_span(name), found=f"field .{name}",
                        expected=", ".join(known[:-1]) + " or " + known[-1])
        return n.Field(base, str(name), _span(meta))

    def number(self, meta, toks):
        (tok,) = toks
        value = float(tok)
        if value == float("inf"):
            self._error("E104", _token_span(tok), text=str(tok))
        return n.Number(value, _token_span(tok))

    def name(self, meta, toks):
        return n.Name(str(toks[0]), _token_span(toks[0]))

    def start(self, meta, toks):
        return n.Start(_span(meta))

    def true(self, meta, toks):
        return n.BoolLit(True, _span(meta))

    def false(self, meta, toks):
        return n.BoolLit(False, _span(meta))

    def hole(self, meta, toks):
        (tok,) = toks
        found = holes.read(str(tok))
        if found is None:
            self._error("E103", _token_span(tok), text=str(tok))
            return n.Hole(holes.KINDS[0].letter, None, _token_span(tok))  # a placeholder: the builder failed, the tree is dropped
        return n.Hole(found[0], found[1], _token_span(tok))

    def call(self, meta, items):
        func, *args = items
        return n.Call(str(func), tuple(args), _span(meta))


def _line_offsets(text: str) -> list[int]:
    offsets = [0]
    for i, ch in enumerate(text):
        if ch == "\n":
            offsets.append(i + 1)
    return offsets
