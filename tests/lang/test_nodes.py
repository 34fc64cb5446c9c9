"""Hole identity on the node and the one tree rewrite, nodes.map_children."""

from __future__ import annotations

import dataclasses

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import expression_trees
from ldips.lang import nodes as n
from ldips.lang.checker import check
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.header import KEYWORDS
from ldips.lang.ops import OPERATORS, FUNCTIONS
from ldips.lang.parser import parse_text
from ldips.lang.pretty import asp_file
from ldips.synth.run import Options, synthesize
from ldips.data.synthetic import demonstrate

HEADER = "actions Stop, Go\ninput gap : num m\ninput v : num m/s\n"


def test_parser_numbers_anonymous_holes_in_reading_order_and_named_holes_share_a_key() -> None:
    f = parse_text(HEADER + "\nif ?e > ?x && gap < ?x_g: Stop\nelif ?e_f < ?x || ?e_f > ?x_g: Go\nelse: Stop\n")
    keys = [h.key for h in f.all_holes()]
    assert keys == [("e", "#0"), ("x", "#1"), ("x", "g"), ("e", "f"), ("x", "#2"), ("e", "f"), ("x", "g")]
    assert [h.index for h in f.all_holes()] == [0, 1, None, None, 2, None, None]
    again = parse_text(asp_file(f))
    assert again == f
    assert [h.key for h in again.all_holes()] == keys


def test_unnumbered_anonymous_hole_has_no_key_until_numbered() -> None:
    with pytest.raises(ValueError, match="number_holes"):
        n.Hole("x").key
    assert n.Hole("x", "kick").key == ("x", "kick")
    built = n.AspFile(
        (n.ActionsDecl(("Stop", "Go")), n.InputDecl("gap", "num", "m", parse_text(HEADER).inputs[0].dim)),
        n.Policy((n.Branch(n.Compare("<", n.Name("gap"), n.Hole("x")), "Stop"),
                  n.Branch(n.Compare(">", n.Name("gap"), n.Hole("x")), "Go")), "Stop"),
    )
    numbered = n.number_holes(built)
    assert numbered == built  # the numbering is not part of equality
    assert [h.key for h in numbered.all_holes()] == [("x", "#0"), ("x", "#1")]
    assert n.number_holes(numbered) is numbered
    checked = check(built, "<built>", Diagnostics())  # a hand-built tree is numbered by the checker
    assert checked is not None and set(checked.hole_dims) == {("x", "#0"), ("x", "#1")}


def test_map_holes_fills_by_key() -> None:
    cond = parse_text(HEADER + "\nif ?e_f < ?x && ?e_f > ?x: Stop\nelse: Go\n").policy.branches[0].cond
    filled = n.map_holes(cond, {("e", "f"): n.Name("gap"), ("x", "#1"): n.Number(2.0)})
    assert [h.key for h in n.holes(filled)] == [("x", "#0")]
    assert filled == parse_text(HEADER + "\nif gap < ?x && gap > 2: Stop\nelse: Go\n").policy.branches[0].cond


# -- map_children over every node kind ----------------------------------------------------------
exprs = expression_trees(st.sampled_from(["a", "b", "u"]), st.floats(-5, 5), st.sampled_from(sorted(FUNCTIONS)), 10)


@settings(max_examples=200, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(exprs)
def test_map_children_rewrites_exactly_the_direct_children(e: n.Expr) -> None:
    assert n.map_children(e, lambda c: c) is e
    kids = n.children(e)
    marked = n.map_children(e, lambda c: n.Name("changed"))
    assert n.children(marked) == tuple(n.Name("changed") for _ in kids)
    assert type(marked) is type(e)
    # everything but the children is kept
    if kids:
        own = {f.name: getattr(e, f.name) for f in dataclasses.fields(e) if f.name not in ("base", "operand", "left", "right", "args")}
        assert own == {k: getattr(marked, k) for k in own}
    # the walk built on it visits every node once, pre-order
    assert n.size(e) == len(list(n.walk(e)))


def test_the_words_and_operators_are_disjoint() -> None:
    assert not KEYWORDS & set(OPERATORS)


# -- synthesis fills a named hole once ----------------------------------------------------------
def test_a_named_predicate_used_twice_in_one_condition_is_one_predicate() -> None:
    truth = check(parse_text(HEADER + "\nif gap < 2.5: Stop\nelse: Go\n"), "<truth>", Diagnostics())
    sketch = check(parse_text(HEADER + "\nif ?b_p || (?b_p && v > 0): Stop\nelse: Go\n"), "<sketch>", Diagnostics())
    assert truth is not None and sketch is not None
    result = synthesize(sketch, demonstrate(truth, 200, 3), Options(depth=1))
    cond = result.program.policy.branches[0].cond
    assert isinstance(cond, n.Logic) and isinstance(cond.right, n.Logic)
    assert cond.left == cond.right.left, result.text
    assert result.training.accuracy == 1.0
