"""The hole kinds are one table (ldips.lang.holes): the parser, the checker, synthesis's
dispatch, the budget's layers and the messages all read it."""

from __future__ import annotations

import inspect

import pytest

from ldips.lang import holes
from ldips.lang.checker import check
from ldips.lang.diagnostics import MESSAGES, Diagnostics
from ldips.lang.parser import parse_text
from ldips.synth import budget
from ldips.synth.fill import search

HEADER = "actions A, B\ninput gap : num m\n\n"
#: a condition a hole of each role may stand in
WHERE = {holes.Role.THRESHOLD: "gap < {h}", holes.Role.SCALAR: "{h} < 1", holes.Role.CONDITION: "{h}"}


@pytest.mark.parametrize("kind", holes.KINDS, ids=lambda k: k.text)
def test_each_kind_parses_and_checks_as_its_role(kind: holes.HoleKind) -> None:
    for h in (kind.text, f"{kind.text}_named"):
        f = parse_text(HEADER + f"if {WHERE[kind.role].format(h=h)}: A\nelse: B\n")
        (hole,) = f.all_holes()
        assert hole.kind == kind.letter and hole.text == h
        assert check(f, "<s>", Diagnostics()) is not None


@pytest.mark.parametrize("kind", holes.KINDS, ids=lambda k: k.text)
def test_each_kinds_search_is_the_function_its_entry_names(kind: holes.HoleKind) -> None:
    found = search(kind)
    assert callable(found) and list(inspect.signature(found).parameters) == ["cond", "occurrences", "rows", "ctx"]
    assert f"{found.__module__}:{found.__name__}" == kind.search


def test_the_layers_are_enumeration_and_the_kinds_in_order() -> None:
    assert budget.LAYERS == ("enumerate", *dict.fromkeys(k.layer for k in holes.KINDS))
    assert set(budget.PARTS) == {*budget.LEAVES, "search", "other"}


def test_a_hole_of_no_kind_is_malformed_and_the_message_lists_the_kinds() -> None:
    assert "holes are ?x, ?e and ?b," in MESSAGES["E103"] and holes.listing() == "?x, ?e and ?b"
    diags = Diagnostics()
    from ldips.lang.parser import parse
    from ldips.lang.source import SourceFile

    assert parse(SourceFile("s.asp", HEADER + "if gap < ?q: A\nelse: B\n"), diags) is None
    assert [d.code for d in diags.errors] == ["E103"]
