"""Printing and parsing are inverses: ``pretty(parse(s)) == s`` for canonical
text, and ``parse(pretty(f)) == f`` for any tree of nodes (typed or not)."""

from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import expression_trees, valid_files
from ldips.lang import nodes as n
from ldips.lang.domains import Interval
from ldips.lang.header import KEYWORDS
from ldips.lang.ops import OPERATORS
from ldips.lang.parser import parse_text
from ldips.lang.pretty import asp_file, expr, layout, number

# Canonical conditions: the printer's own output, fewest parentheses.
CANONICAL_CONDITIONS = [
    "x > 1",
    "x >= -3",
    "-3 < x",
    "x <= -(3)",
    "-x < 0.5",
    "--x < 1e-05",
    "x - -3 > 0",
    "x - (y - z) > 0",
    "x - y - z > 0",
    "x * (y + z) > 0",
    "x * y + z > 0",
    "x / (y * z) > 0",
    "x / y * z > 0",
    "(-3).x > 1",
    "(3).y > 1",
    "(-x).x > 1",
    "(p + q).x > 1",
    "p.x.y > 1",
    "dist(p, q) < ?x",
    "norm(v - w) < ?x_kick",
    "f() > 0",
    "?e > ?x",
    "?e_speed >= ?x_1",
    "?b",
    "?b_pass || ?b",
    "!ok",
    "!!ok",
    "!(a || b)",
    "!(a && b)",
    "!a && b",
    "a || b && c",
    "(a || b) && c",
    "a && (b && c)",
    "a || (b || c)",
    "a && b && c",
    "start == Kick",
    "start != Goto || x > 1",
    "(x < 1) < 2",
    "(!a) < 2",
    "-(x < 1) > 0",
    "-(!a) > 0",
    "true",
    "false || true",
    "x > 1e+16",
    "x > 123456789012345",
    "x > 0.1",
    "x > -0",
    "x > 5e-324",
    "x > 1.7976931348623157e+308",
]

CANONICAL_FILES = [
    "actions A, B\ninput x : num m\n\nif x > 1: A\nelse: B\n",
    "actions Goto, Inter, Kick\ninput p_r : vec m\ninput v_r : vec m/s\ninput ok : bool\n"
    "ops norm, dist, -, +, /, .x\n\n"
    "if start == Kick || dist(p_r, p_r) < ?x && norm(v_r) < ?x: Kick\nelif ?e > ?x: Inter\nelse: Goto\n",
    "actions A, B\ninput f : num kg*m/s^2\ninput w : num [1,-1,0]\n",
    "actions A, B\n\nif ?b: A\nelif ?b_x && true: B\nelse: A\n",
    "actions A, B\ninput d : num m in [0, 10]\ninput p : vec m in [-4.5, 4.5] x [-3, 3]\n"
    "input v : vec m/s in [-inf, 2]\nassert start == A && d > 1 => next != B\nassert d < 3\n\nif d > 1: A\nelse: B\n",
]


@pytest.mark.parametrize("cond", CANONICAL_CONDITIONS)
def test_canonical_condition(cond: str) -> None:
    text = f"actions A, B\n\nif {cond}: A\nelse: B\n"
    assert asp_file(parse_text(text)) == text


@pytest.mark.parametrize("text", CANONICAL_FILES)
def test_canonical_file(text: str) -> None:
    assert asp_file(parse_text(text)) == text


@pytest.mark.parametrize("path", valid_files(), ids=lambda p: p.name)
def test_valid_files_print_and_reparse(path) -> None:  # noqa: ANN001
    tree = parse_text(path.read_text(encoding="utf-8"), path.name)
    canonical = asp_file(tree)
    assert parse_text(canonical) == tree
    assert asp_file(parse_text(canonical)) == canonical
    # Keeping the user's header (comments and all) changes the text, not the tree.
    assert parse_text(asp_file(tree, keep_header_text=True)) == tree


def test_negative_literal_folds_and_negation_stays() -> None:
    a = parse_text("actions A, B\n\nif -3 < x: A\nelse: B\n").policy.branches[0].cond
    b = parse_text("actions A, B\n\nif -(3) < x: A\nelse: B\n").policy.branches[0].cond
    assert a.left == n.Number(-3.0)
    assert b.left == n.Neg(n.Number(3.0))
    assert expr(a) == "-3 < x" and expr(b) == "-(3) < x"


def test_number_text_is_exact() -> None:
    for v in (0.1, 1 / 3, -2.5e-300, 1e16, 2.0**60, -7.0):
        assert float(number(v)) == v
    with pytest.raises(ValueError):
        number(math.inf)


# -- random trees ---------------------------------------------------------------------
_IDENT = st.from_regex(r"[A-Za-z_][A-Za-z0-9_]{0,6}", fullmatch=True)
names = _IDENT.filter(lambda s: s not in KEYWORDS)
numbers = st.floats(allow_nan=False, allow_infinity=False)

exprs = expression_trees(names, numbers, names, 12)

units = st.sampled_from(["m", "m/s", "m/s^2", "kg*m/s^2", "1/s", "1", "rad", "[1,-1,0]", "m^2"])
ends = st.floats(allow_nan=False) | st.sampled_from([0.0, 1.5, -2.0])
intervals = st.tuples(ends, ends).filter(lambda t: t[0] <= t[1] and t[0] != math.inf and t[1] != -math.inf) \
    .map(lambda t: Interval(*t))
input_decls = st.one_of(
    st.builds(n.InputDecl, names, st.sampled_from(["num", "vec"]), units),
    st.builds(lambda name, unit, i: n.InputDecl(name, "num", unit, domain=(i,)), names, units, intervals),
    st.builds(lambda name, unit, i, j: n.InputDecl(name, "vec", unit, domain=(i, j)), names, units, intervals,
              intervals),
    st.builds(n.InputDecl, names, st.just("bool"), st.none()),
)
assert_decls = st.builds(n.AssertDecl, exprs, st.none() | exprs)
ops_decls = st.builds(
    n.OpsDecl,
    st.lists(st.sampled_from(OPERATORS) | names | names.map(lambda s: "." + s), min_size=1, max_size=4).map(tuple),
)
actions_decls = st.builds(n.ActionsDecl, st.lists(names, min_size=1, max_size=4).map(tuple))
decls = st.one_of(actions_decls, input_decls, ops_decls, assert_decls)
branches = st.builds(n.Branch, exprs, names)
policies = st.builds(n.Policy, st.lists(branches, min_size=1, max_size=3).map(tuple), names)
files = st.builds(n.AspFile, st.lists(decls, max_size=4).map(tuple), st.none() | policies)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(files)
def test_random_file_round_trips(f: n.AspFile) -> None:
    text = asp_file(f)
    assert parse_text(text) == f, text


# -- places: the layout's spans are the parser's --------------------------------------------
def _spans(f: n.AspFile) -> list[tuple[str, object]]:
    assert f.policy is not None
    out: list[tuple[str, object]] = [("policy", f.policy.span), ("default", f.policy.default_span)]
    for b in f.policy.branches:
        out += [("branch", b.span), ("action", b.action_span)]
        out += [(type(e).__name__, e.span) for e in n.walk(b.cond)]
    return out


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(files.filter(lambda f: f.policy is not None), st.integers(0, 3))
def test_layout_places_every_node_where_parsing_its_text_would(f: n.AspFile, above: int) -> None:
    """The spans of a printed tree (synthesis's places, no parse) are those of the
    tree parsed from the text, for any tree and any number of comment lines above."""
    text, located = layout(f, above=above)
    assert text == asp_file(f) and located == f
    parsed = parse_text("# a comment line\n" * above + text)
    assert _spans(located) == _spans(parsed), text


@pytest.mark.parametrize("path", valid_files(), ids=lambda p: p.name)
def test_layout_of_a_kept_header_places_the_policy_below_it(path) -> None:  # noqa: ANN001
    tree = parse_text(path.read_text(encoding="utf-8"), path.name)
    if tree.policy is None:
        return
    text, located = layout(tree, keep_header_text=True, above=2)
    assert _spans(located) == _spans(parse_text("#\n#\n" + text))
