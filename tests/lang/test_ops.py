"""The operator table (ldips/lang/ops.py) and the stages that read it.

* Every entry is checkable, evaluable, enumerable, printable and (where it
  has pips names) importable: a stage that forgot an operator fails here.
* Every feature the enumerator builds re-checks, through the checker, to the
  kind and dimension the enumerator gave it (hypothesis, random headers).
* The docs table is the generated one; the grammar's infix tokens are the
  table's, at the table's binding levels.
"""

from __future__ import annotations

import itertools
import re

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import ROOT
from ldips.lang import nodes as n
from ldips.lang import ops
from ldips.api import check_source
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.dims import DIMENSIONLESS, Dim, parse_unit
from ldips.synth.l2.bank import Feature, enumerate_features
from ldips.lang.header import Header
from ldips.lang.interp import values
from ldips.lang.parser import parse_text
from ldips.data.importers.pips import _true_signature
from ldips.lang.pretty import asp_file, expr as pretty_expr
from ldips.lang.source import SourceFile

UNITS = ("m", "s", "m/s", "1", "kg", "m^2", "1/s")
ROWS = 7


def _check(text: str):  # noqa: ANN202
    diags = Diagnostics()
    checked = check_source(SourceFile("ops.asp", text), diags)
    return checked, [d.message for d in diags.errors]


def _dims_for(op: ops.Op) -> tuple[Dim, ...]:
    """Argument dimensions the operator's rule accepts (the first found, simple first)."""
    for units in itertools.product(UNITS, repeat=op.arity):
        dims = tuple(parse_unit(u) for u in units)
        if op.rule.accepts(dims) and (op.arity == 1 or dims[0] != dims[1] or isinstance(op.rule, ops.Same)):
            return dims
    raise AssertionError(f"no dimensions fit {op.name}")


def _header(kinds: tuple[str, ...], dims: tuple[Dim, ...]) -> str:
    lines = ["actions A, B"] + [f"input i{k} : {kind} {d.unit()}" for k, (kind, d) in enumerate(zip(kinds, dims))]
    return "\n".join(lines) + "\n"


def _data(kinds: tuple[str, ...], seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    return {f"i{k}": rng.uniform(0.1, 3.0, (ROWS, 2) if kind == "vec" else ROWS) for k, kind in enumerate(kinds)}


def _application(op: ops.Op, args: list[n.Expr]) -> n.Expr:
    if op.syntax == "infix":
        return n.Binary(op.name, args[0], args[1])
    if op.syntax == "field":
        return n.Field(args[0], op.field)
    return n.Call(op.name, tuple(args))


def _probe(expr_text: str, kind: str, probe: str = "p") -> str:
    """A branch whose threshold takes the expression's dimension (a vector through norm)."""
    scalar = f"norm({expr_text})" if kind == "vec" else expr_text
    return f"{scalar} > ?x_{probe}"


# -- every entry, every stage ---------------------------------------------------------------
OVERLOADS = [(op, sig) for op in ops.TABLE for sig in op.signatures]


@pytest.mark.parametrize("op,sig", OVERLOADS, ids=[f"{op.name}({','.join(s.args)})" for op, s in OVERLOADS])
def test_every_entry_checks_evaluates_enumerates_and_prints(op: ops.Op, sig: ops.Signature) -> None:
    dims = _dims_for(op)
    header = _header(sig.args, dims)
    expected = op.rule.apply(dims)
    assert expected is not None
    node = _application(op, [n.Name(f"i{k}") for k in range(op.arity)])
    text = pretty_expr(node)

    # checkable: the checker gives the rule's dimension and the signature's kind
    checked, errors = _check(header + "\nif " + _probe(text, sig.result) + ": A\nelse: B\n")
    assert checked is not None, errors
    assert checked.hole_dims[("x", "p")] == expected

    # printable: the text parses back to the same tree
    assert parse_text(header + f"\nif {text} > 0: A\nelse: B\n").policy.branches[0].cond.left == node

    # evaluable: the evaluator runs the table's implementation, shaped by the result kind
    env = _data(sig.args)
    got = values(node, env, np.zeros(ROWS, dtype=np.int64), ("A", "B"))
    assert got.shape == ((ROWS, 2) if sig.result == "vec" else (ROWS,))
    assert np.allclose(got, op.impl(np, *[env[f"i{k}"] for k in range(op.arity)]), equal_nan=True)

    # enumerable: at depth 2 with only this operator allowed, the enumerator builds it
    allowed = Header(checked.header.actions, checked.header.inputs, (op.name,))
    fs = enumerate_features(allowed, env, depth=2, sig_pruning=False)
    built = {f.expr: f for f in (*fs.scalars, *fs.vectors) if f.depth == 2}
    # a commutative operator is built in one order (scalar first for scalar * vector)
    swapped = _application(op, [n.Name(f"i{k}") for k in reversed(range(op.arity))])
    found = built.get(node) or (built.get(swapped) if op.commutative else None)
    assert found is not None, [f.text for f in built.values()]
    assert (found.kind, found.dim) == (sig.result, expected)


@pytest.mark.parametrize("op", [op for op in ops.TABLE if op.pips], ids=lambda op: op.name)
def test_pips_names_follow_the_table(op: ops.Op) -> None:
    dims = _dims_for(op)
    sig = op.signatures[0]
    expected = op.rule.apply(dims)
    assert expected is not None
    for alias in op.pips:
        assert ops.PIPS[alias.name] == (op, alias.squared)
        got = _true_signature(alias.name, tuple(k.upper() for k in sig.args), dims)
        assert got == (sig.result.upper(), expected ** 2 if alias.squared else expected)
        # a wrong input count and a BOOL input are refused with a reason
        assert isinstance(_true_signature(alias.name, ("NUM",) * (op.arity + 1), dims + (dims[0],)), str)
        assert isinstance(_true_signature(alias.name, ("BOOL",) * op.arity, dims), str)


def test_docs_hold_the_generated_table() -> None:
    text = (ROOT / "docs" / "language.md").read_text(encoding="utf-8")
    match = re.search(r"<!-- operator table: [^\n]*-->\n(.*?)<!-- end of operator table -->", text, re.S)
    assert match, "docs/language.md has no generated operator table"
    assert match.group(1) == ops.markdown(), "regenerate it with `python -m ldips.lang.ops --markdown`"


def test_grammar_has_each_infix_token_at_its_level() -> None:
    grammar = (ROOT / "grammars" / "asp.lark").read_text(encoding="utf-8")
    for level in ("sum", "product"):
        rule = re.search(rf"^!{level}_op:(.*)$", grammar, re.M)
        assert rule, level
        tokens = set(re.findall(r'"([^"]+)"', rule.group(1)))
        assert tokens == {op.name for op in ops.INFIX.values() if op.level == level}


def test_ops_line_takes_every_operator() -> None:
    line = "ops " + ", ".join(ops.OPERATORS)
    f = parse_text("actions A, B\n" + line + "\n")
    assert f.ops == ops.OPERATORS
    assert asp_file(f) == "actions A, B\n" + line + "\n"


def test_table_is_consistent() -> None:
    for op in ops.TABLE:
        assert len({len(s.args) for s in op.signatures}) == 1, op.name
        assert (op.level is not None) == (op.syntax == "infix"), op.name
        assert op.syntax != "field" or op.name.startswith("."), op.name
        if op.syntax == "infix":
            assert op.hint and (op.verb or not isinstance(op.rule, ops.Same)), op.name
    names = [p.name for op in ops.TABLE for p in op.pips]
    assert len(names) == len(set(names))


# -- enumerated features re-check -----------------------------------------------------------
inputs = st.lists(st.tuples(st.sampled_from(["num", "vec"]), st.sampled_from(UNITS)), min_size=1, max_size=3)
op_sets = st.sets(st.sampled_from(ops.OPERATORS), min_size=1).map(lambda s: tuple(o for o in ops.OPERATORS if o in s))


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(inputs, op_sets, st.booleans(), st.integers(0, 2**16))
def test_enumerated_features_recheck_to_their_kind_and_dimension(decls, allowed, sig_pruning, seed) -> None:  # noqa: ANN001
    kinds = tuple(k for k, _ in decls)
    dims = tuple(parse_unit(u) for _, u in decls)
    header = _header(kinds, dims)
    checked, errors = _check(header)
    assert checked is not None, errors
    h = checked.header
    fs = enumerate_features(Header(h.actions, h.inputs, allowed), _data(kinds, seed), depth=3,
                            sig_pruning=sig_pruning, max_features=400)
    features: list[Feature] = [*fs.scalars, *fs.vectors]
    if not features:
        return
    branches = [
        f"{'if' if i == 0 else 'elif'} {_probe(f.text, f.kind, f'p{i}')}: A"
        for i, f in enumerate(features)
    ]
    checked, errors = _check(header + "\n" + "\n".join(branches) + "\nelse: B\n")
    assert checked is not None, errors[:5]
    for i, f in enumerate(features):
        assert checked.hole_dims[("x", f"p{i}")] == f.dim, (f.text, f.kind, f.dim)


# -- hole inference through the table's inverses ----------------------------------------------
@pytest.mark.parametrize("cond,hole,unit", [
    ("norm(?e * vel) > gap", ("e", "#0"), "s"),          # through norm, then *
    ("dist(?e * vel, pos) > gap", ("e", "#0"), "s"),     # dist's shared dimension
    ("(?e * vel).x > gap", ("e", "#0"), "s"),            # through a field
    ("dot(?e * vel, vel) > gap * v", ("e", "#0"), "s"),    # dot is a product
    ("sqrt(?e) > gap", ("e", "#0"), "m^2"),
    ("abs(-?e) < v", ("e", "#0"), "m/s"),
])
def test_required_dimension_reaches_holes_through_operators(cond: str, hole: tuple[str, str], unit: str) -> None:
    from conftest import HEADER

    checked, errors = _check(HEADER + f"\nif {cond}: Go\nelse: Wait\n")
    assert checked is not None, errors
    assert checked.hole_dims[hole] == parse_unit(unit)


def test_vector_of_free_dimension_in_dot_is_not_a_crash() -> None:
    from conftest import HEADER

    checked, errors = _check(HEADER + "\nif dot(?e * vel, vel) > ?x: Go\nelse: Wait\n")
    assert checked is not None, errors
    assert checked.hole_dims[("e", "#0")] is None


def test_sin_of_free_hole_fixes_it_dimensionless() -> None:
    from conftest import HEADER

    checked, errors = _check(HEADER + "\nif sin(?e) > 0.5: Go\nelse: Wait\n")
    assert checked is not None, errors
    assert checked.hole_dims[("e", "#0")] == DIMENSIONLESS
