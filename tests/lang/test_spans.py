"""Where the parser and the collector say a problem is, exactly (issue 19: what
mutation testing found unchecked): a build error alone still fails the parse,
the end-of-file and unexpected-token spans, a well-formed hole in the wrong
place is not called malformed, and the collector's counts and JSON."""

from __future__ import annotations

from ldips.lang import diagnostics as dg
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.parser import parse
from ldips.lang.source import SourceFile, Span

HEAD = "actions A, B\ninput x : num m\n\n"


def parsed(text: str):  # noqa: ANN201
    diags = Diagnostics()
    return parse(SourceFile("f.asp", text), diags), [(d.code, d.span, d.message) for d in diags.items]


def test_a_build_error_alone_fails_the_parse():
    tree, got = parsed("actions A, B\ninput x : num m/parsec\n")
    assert tree is None
    assert got == [("E110", Span(2, 17, 2, 23),
                    "unknown unit 'parsec': units are built from m, s, kg (rad and 1 are dimensionless) and scaled ones "
                    "(cm, km/h, ms, deg, ...)")]


def test_the_end_of_the_file_is_one_character_past_the_last():
    tree, got = parsed(HEAD + "if x <")
    assert tree is None
    assert got[-1][:2] == ("E102", Span(4, 7, 4, 8))


def test_an_unexpected_hole_is_named_malformed_only_when_it_is():
    _, good = parsed(HEAD + "if x < 1 ?x: A\nelse: B\n")
    _, bad = parsed(HEAD + "if x < 1 ?q: A\nelse: B\n")
    assert good[0][:2] == bad[0][:2] == ("E100", Span(4, 10, 4, 12))
    assert "unexpected hole '?x';" in good[0][2] and "malformed" not in good[0][2]
    assert "unexpected malformed hole '?q';" in bad[0][2]


def test_diagnostics_past_the_limit_are_counted_by_severity(monkeypatch):
    monkeypatch.setattr(dg, "MAX_KEPT", 3)
    mine, other = Diagnostics(), Diagnostics()
    for _ in range(4):  # one more than kept: counted
        mine.add("W218", "a")
    for code in ("W218", "E100", "W218", "W218"):
        other.add(code, "b", found="x", expected="y") if code == "E100" else other.add(code, "b")
    other.dropped["error"] = other.dropped.get("error", 0) + 2  # counted, not kept, by `other` itself
    assert other.dropped == {"warning": 1, "error": 2}
    mine.extend(other)  # no room left: every one of other's is counted by its severity
    assert [d.code for d in mine.items] == ["W218"] * 3
    assert mine.dropped == {"warning": 1 + 2 + 1, "error": 1 + 2}
    assert mine.count("warning") == 7 and mine.count("error") == 3 and mine.has_errors
    roomy = Diagnostics()
    roomy.add("E100", "a", found="x", expected="y")
    roomy.extend(other)  # room for two of other's three
    assert [d.code for d in roomy.items] == ["E100", "W218", "E100"] and roomy.dropped == {"warning": 2, "error": 2}


def test_a_diagnostic_as_json_says_where_what_and_how_bad():
    diags = Diagnostics()
    diags.add("W218", "f.asp", Span(3, 4, 3, 9))
    (d,) = diags.items
    assert d.as_json() == {"file": "f.asp", "line": 3, "column": 4, "end_line": 3, "end_column": 9, "code": "W218",
                           "severity": "warning", "message": d.message, "notes": []}
    assert Diagnostics().items == [] and d.severity == "warning"


def test_syntax_errors_at_the_same_column_of_two_lines_are_both_reported():
    _, got = parsed(HEAD + "if x < 1 @ 2: A\nelif x<1 @ 2: B\nelse: A\n")
    assert [(code, span) for code, span, _ in got] == [("E100", Span(4, 10, 4, 11)), ("E100", Span(5, 10, 5, 11))]


def test_standard_input_is_read_as_utf8_with_universal_newlines(monkeypatch):
    import io
    import sys

    from ldips.lang.source import STDIN, STDIN_NAME

    monkeypatch.setattr(sys, "stdin", io.TextIOWrapper(io.BytesIO("actions A, B\r\n# é\rinput x : num m\n".encode())))
    src = SourceFile.read(STDIN)
    assert (src.name, src.text) == (STDIN_NAME, "actions A, B\n# é\ninput x : num m\n")


def test_a_never_true_comparison_gives_the_range_with_its_unit_or_none():
    from ldips.api import check_source

    diags = Diagnostics()
    check_source(SourceFile("f.asp", "actions A, B\ninput k : num 1\ninput p : vec m\n\n"
                                     "if cos(k) > 2: A\nelif dist(p, p) < -1: B\nelse: A\n"), diags)
    assert [(d.code, d.message) for d in diags.items] == [
        ("W219", "`cos(k) > 2` is never true: cos(k) is between -1 and 1"),
        ("W219", "`dist(p, p) < -1` is never true: dist(p, p) is at least 0 m")]
