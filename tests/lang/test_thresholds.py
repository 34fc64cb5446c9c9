"""Numbers compared with features: one walker finds them for synth's listing, repair and explain."""

from __future__ import annotations

import pytest

from ldips.lang import nodes as n
from ldips.lang.parser import parse_text
from ldips.lang.thresholds import FLIP, comparisons, literal_value, thresholds

HEADER = "actions A, B\ninput gap : num m\ninput v : num m/s\n\n"


@pytest.mark.parametrize("text, value", [("4", 4.0), ("-4", -4.0), ("-(4)", -4.0), ("-(-(4))", 4.0),
                                         ("-(-(-(2.5)))", -2.5), ("gap", None), ("-gap", None), ("-(2 * 3)", None)])
def test_a_literal_is_a_number_under_any_number_of_negations(text: str, value: float | None) -> None:
    f = parse_text(HEADER + f"if gap < {text}: A\nelse: B\n")
    assert f.policy is not None
    cmp = f.policy.branches[0].cond
    assert isinstance(cmp, n.Compare)
    assert literal_value(cmp.right) == value


def test_a_nested_negation_is_a_threshold_on_either_side() -> None:
    f = parse_text(HEADER + "if -(-(4)) > gap && v < -(-(-(1))): A\nelif gap > v: B\nelse: B\n")
    assert f.policy is not None
    found = list(comparisons(f.policy))
    assert [(c.value, c.left, c.op, c.branch) for c in found] == [(4.0, True, "<", 0), (-1.0, False, "<", 0)]
    # the number's node is the whole literal as written, so its place is where `-(-(4))` begins
    assert (found[0].number.span.line, found[0].number.span.column) == (5, 4)
    listed = thresholds(f, {}, program_name="p.asp")
    assert [(t.value, t.program_line, t.program_column) for t in listed] == [(4.0, 5, 4), (-1.0, 5, 25)]


def test_repair_and_explain_see_the_same_thresholds() -> None:
    from ldips.repair.fit import find_sites

    f = parse_text(HEADER + "if -(-(4)) > gap: A\nelse: B\n")
    assert f.policy is not None
    sites, nodes = find_sites(f.policy)
    assert [(s.value, s.left, s.op) for s in sites] == [(4.0, True, ">")]
    assert nodes[0] is f.policy.branches[0].cond.left  # type: ignore[union-attr]


def test_flip_reads_a_comparison_from_its_other_side() -> None:
    assert all(FLIP[FLIP[op]] == op for op in n.CMP_OPS) and set(FLIP) == set(n.CMP_OPS)
