"""Never a traceback: garbage and mutated inputs give diagnostics, not exceptions."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import valid_files
from ldips.api import check_source
from ldips.lang.header import Header
from ldips.data.demos import load_demos
from ldips.lang.diagnostics import Diagnostics, render_text
from ldips.lang.dims import Dim
from ldips.cli import main
from ldips.lang.source import SourceFile
from ldips.lang.types import Bool, Num, Vec

VALID = [p.read_text(encoding="utf-8") for p in valid_files()]
_TOKEN = re.compile(r"\?[A-Za-z0-9_]*|[A-Za-z_][A-Za-z0-9_]*|\d+(?:\.\d*)?|\|\||&&|[<>!=]=|\S")
# Fragments worth splicing into files: every kind of token, plus things the
# language has no use for.
FRAGMENTS = ["if", "elif", "else", "actions", "input", "ops", "start", "true", "(", ")", ":", ",", "\n",
             "#", "?", "?x", "?e_a", "?b", ".", ".x", "-", "--", "1e999", "0.5", "||", "&&", "!", "==",
             "<", ">=", "num", "vec", "bool", "m/s", "[1,2]", "\t", "\r", "\x0b", "\x00", "é", "\ufeff", "'", '"']
SYNTAX_CODES = re.compile(r"^[EW]\d{3}$")


def _check_never_raises(text: str, name: str = "fuzz.asp") -> Diagnostics:
    src = SourceFile(name, text)
    diags = Diagnostics()
    checked = check_source(src, diags)
    for d in diags:
        assert SYNTAX_CODES.match(d.code)
        render_text(d, src)  # rendering must not fail either
    if checked is None:
        assert diags.has_errors
    return diags


@settings(max_examples=300, deadline=None)
@given(st.text(max_size=200))
def test_garbage_text(text: str) -> None:
    _check_never_raises(text)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.sampled_from(FRAGMENTS + ["x", "A", "1", " "]), max_size=40).map(" ".join))
def test_token_soup(text: str) -> None:
    _check_never_raises(text)


@st.composite
def mutated(draw: st.DrawFn) -> str:
    text = draw(st.sampled_from(VALID))
    for _ in range(draw(st.integers(1, 4))):
        if draw(st.booleans()):  # character level
            i = draw(st.integers(0, max(len(text) - 1, 0)))
            op = draw(st.sampled_from(["delete", "insert", "swap", "duplicate"]))
            if op == "delete":
                text = text[:i] + text[i + 1:]
            elif op == "insert":
                text = text[:i] + draw(st.sampled_from(FRAGMENTS) | st.characters()) + text[i:]
            elif op == "swap" and i + 1 < len(text):
                text = text[:i] + text[i + 1] + text[i] + text[i + 2:]
            else:
                text = text[:i] + text[i:i + 5] + text[i:]
        else:  # token level
            toks = list(_TOKEN.finditer(text))
            if not toks:
                continue
            a = toks[draw(st.integers(0, len(toks) - 1))]
            b = toks[draw(st.integers(0, len(toks) - 1))]
            op = draw(st.sampled_from(["delete", "replace", "swap"]))
            if op == "delete":
                text = text[:a.start()] + text[a.end():]
            elif op == "replace":
                text = text[:a.start()] + draw(st.sampled_from(FRAGMENTS)) + text[a.end():]
            elif a.start() < b.start():
                text = text[:a.start()] + b.group() + text[a.end():b.start()] + a.group() + text[b.end():]
    return text


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(mutated())
def test_mutated_valid_files(text: str) -> None:
    _check_never_raises(text)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture])
@given(text=mutated())
def test_mutated_files_through_the_cli(text: str, tmp_path: Path) -> None:
    path = tmp_path / "m.asp"
    path.write_text(text, encoding="utf-8")
    for args in (["check", str(path)], ["check", "--format", "json", str(path)]):
        result = CliRunner().invoke(main, args)
        assert result.exit_code in (0, 1), result.output
        assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
        assert "Traceback" not in result.output


def test_bytes_that_are_not_utf8_exit_2(tmp_path: Path) -> None:
    path = tmp_path / "b.asp"
    path.write_bytes(b"actions A, B\n\xff\xfe\x00junk")
    result = CliRunner().invoke(main, ["check", str(path)])
    assert result.exit_code == 2
    assert "not a UTF-8 text file" in result.stderr


# -- demonstrations ------------------------------------------------------------------------
HEADER = Header(("Wait", "Go"), (("gap", Num(Dim(length=1))), ("p", Vec(Dim(length=1))), ("ok", Bool())))
ASP = "actions Wait, Go\ninput gap : num m\ninput p : vec m\ninput ok : bool\n"
GOOD_HEAD = "start,next,gap[m],p.x[m],p.y[m],ok"

# name ; CSV text ; expected (row, code) pairs
BROKEN_CSVS = [
    ("ragged", f"{GOOD_HEAD}\nWait,Go,1,2,3,true\nWait,Go,1,2\n", [(3, "E406")]),
    ("too_long", f"{GOOD_HEAD}\nWait,Go,1,2,3,true,9\n", [(2, "E406")]),
    ("bad_number", f"{GOOD_HEAD}\nWait,Go,abc,2,3,true\nGo,Go,1,2,1.2.3,false\n", [(2, "E401"), (3, "E401")]),
    ("nan_inf", f"{GOOD_HEAD}\nWait,Go,nan,inf,-inf,true\n", [(2, "E407"), (2, "E407"), (2, "E407")]),
    ("bad_bool", f"{GOOD_HEAD}\nWait,Go,1,2,3,yes\n", [(2, "E402")]),
    ("unknown_action", f"{GOOD_HEAD}\nWait,Go,1,2,3,true\nStop,Go,1,2,3,true\nWait,Run,1,2,3,true\n",
     [(3, "E403"), (4, "E403")]),
    ("empty", "", [(1, "E400")]),
    ("blank_lines", "\n\n  \n", [(1, "E400")]),
    ("header_only", f"{GOOD_HEAD}\n", [(1, "E408")]),
    ("missing_next", "start,gap[m],p.x[m],p.y[m],ok\nWait,1,2,3,true\n", [(1, "E404")]),
    ("missing_input", "start,next,gap[m],ok\nWait,Go,1,true\n", [(1, "E404")]),
    ("missing_component", "start,next,gap[m],p.x[m],ok\nWait,Go,1,2,true\n", [(1, "E404")]),
    ("unit_mismatch", "start,next,gap[m/s],p.x[m],p.y[s],ok\nWait,Go,1,2,3,true\n", [(1, "E405"), (1, "E405")]),
    ("bad_unit", "start,next,gap[parsec],p.x[m],p.y[m],ok\nWait,Go,1,2,3,true\n", [(1, "E410")]),
    ("duplicate_column", "start,next,gap[m],gap[m],p.x[m],p.y[m],ok\nWait,Go,1,1,2,3,true\n", [(1, "E409")]),
    ("bad_column_name", f"{GOOD_HEAD},3x\nWait,Go,1,2,3,true,1\n", [(1, "E410")]),
    ("binary_junk", "\x00\x01\x02,\x7f\n\x03,\x04\n", [(1, "E410"), (1, "E410")]),
    ("unterminated_quote", f'{GOOD_HEAD}\n"Wait,Go,1,2,3,true\n', [(2, "E406")]),
    ("episode_not_whole", f"episode,{GOOD_HEAD}\n0.5,Wait,Go,1,2,3,true\n", [(1, "E410")]),
]


@pytest.mark.parametrize("name,text,expected", BROKEN_CSVS, ids=[c[0] for c in BROKEN_CSVS])
def test_broken_csv_is_located(name: str, text: str, expected: list[tuple[int, str]]) -> None:
    diags = Diagnostics()
    src = SourceFile(f"{name}.csv", text)
    demos, _ = load_demos(src, HEADER, diags)
    assert demos is None
    got = sorted((d.span.line, d.code) for d in diags.errors)
    assert got == sorted(expected), [f"{d.span}: {d.message}" for d in diags]
    for d in diags.errors:
        assert render_text(d, src).startswith(f"{name}.csv:{d.span.line}:")


@pytest.mark.parametrize("name,text,expected", BROKEN_CSVS[:8] + BROKEN_CSVS[12:13],
                         ids=[c[0] for c in BROKEN_CSVS[:8] + BROKEN_CSVS[12:13]])
def test_broken_csv_through_the_cli(name: str, text: str, expected: list, tmp_path: Path) -> None:
    (tmp_path / "h.asp").write_text(ASP, encoding="utf-8")
    (tmp_path / "d.csv").write_text(text, encoding="utf-8", newline="")
    result = CliRunner().invoke(main, ["check", str(tmp_path / "h.asp"), str(tmp_path / "d.csv")])
    assert result.exit_code == 1
    assert isinstance(result.exception, SystemExit)
    row = expected[0][0]
    assert re.search(rf"d\.csv:{row}:\d+: error\[{expected[0][1]}\]", result.stderr), result.stderr


def test_good_csv_loads(tmp_path: Path) -> None:
    text = f"episode,t[s],{GOOD_HEAD},note\n0,0,Wait,Go,1.5,-2,3,true,hi\n0,0.1,Go,Wait,2,2,2,0,x\n"
    diags = Diagnostics()
    demos, _ = load_demos(SourceFile("ok.csv", text), HEADER, diags)
    assert demos is not None and demos.n == 2
    assert [d.code for d in diags] == ["W411"]
    assert demos.inputs["p"].shape == (2, 2)
    assert demos.inputs["ok"].tolist() == [True, False]
    assert demos.start.tolist() == [0, 1] and demos.next.tolist() == [1, 0]


def test_missing_files_exit_2(tmp_path: Path) -> None:
    (tmp_path / "h.asp").write_text(ASP, encoding="utf-8")
    for args in (["check", str(tmp_path / "nope.asp")],
                 ["check", str(tmp_path / "h.asp"), str(tmp_path / "nope.csv")],
                 ["eval", str(tmp_path / "h.asp"), str(tmp_path / "nope.csv")]):
        result = CliRunner().invoke(main, args)
        assert result.exit_code == 2, (args, result.output)
        assert "Traceback" not in result.output


@settings(max_examples=150, deadline=None)
@given(st.lists(st.lists(st.sampled_from(["Wait", "Go", "1", "-2.5", "nan", "true", "x", "", '"', "p.x[m]",
                                          "gap[m]", "start", "next", "ok", "\x00", "1e400"]),
                         max_size=8).map(",".join), max_size=6).map("\n".join))
def test_garbage_csv(text: str) -> None:
    for header in (HEADER, None):
        diags = Diagnostics()
        demos, _ = load_demos(SourceFile("g.csv", text), header, diags)
        if demos is None:
            assert diags.has_errors
        for d in diags:
            assert d.code[1] == "4"


# -- deep nesting: a located error, not a RecursionError -----------------------------------
DEEP = {
    "sum": lambda k: " + ".join(["g"] * k) + " > 1",
    "product_with_holes": lambda k: " * ".join(["?e"] + ["g"] * k) + " > v",
    "and": lambda k: " && ".join(["g > 1"] * k),
    "neg": lambda k: "-" * k + "g > 1",
    "not": lambda k: "!" * k + "true",
    "field": lambda k: "(" * k + "p" + ").x" * k + " > 1",
}
DEEP_HEADER = "actions A, B\ninput g : num m\ninput v : num m/s\ninput p : vec m\n\n"


@pytest.mark.parametrize("shape", DEEP)
def test_deep_nesting(shape: str) -> None:
    from ldips.lang.parser import MAX_NESTING, parse_text
    from ldips.lang.pretty import asp_file

    diags = _check_never_raises(DEEP_HEADER + f"if {DEEP[shape](3000)}: A\nelse: B\n")
    # A flat chain (`g + g + ...`, `a && b && ...`) is long, not nested: its own code.
    chain = shape in ("sum", "product_with_holes", "and")
    assert [d.code for d in diags.errors] == (["E112"] if chain else ["E111"])
    assert ("nested" in diags.errors[0].message) is not chain
    assert diags.errors[0].span.line == 6  # the `if` line
    # Just under the limit, every stage still works (the checker, printer and parser recurse).
    ok = DEEP_HEADER + f"if {DEEP[shape](MAX_NESTING - 10)}: A\nelse: B\n"
    _check_never_raises(ok)
    tree = parse_text(ok)
    assert parse_text(asp_file(tree)) == tree


def test_many_parentheses_are_not_nesting() -> None:
    diags = _check_never_raises(DEEP_HEADER + "if " + "(" * 3000 + "g" + ")" * 3000 + " > 1: A\nelse: B\n")
    assert not diags.items


def test_only_newlines_end_lines() -> None:
    """\\f and \\v are not line breaks for the parser, so carets must not treat them as such."""
    src = SourceFile("ff.asp", "actions A, B\ninput g : num m\n\nif g >\x0c1 && h: A\nelse: B\n")
    diags = Diagnostics()
    check_source(src, diags)
    (d,) = diags.items
    assert (d.code, d.span.line, d.span.column) == ("E200", 4, 13)
    assert render_text(d, src).split("\n")[1] == "   4 | if g >\x0c1 && h: A"
    csv = SourceFile("ff.csv", f"{GOOD_HEAD}\nWait,Go,1,2,3,true\x0c\nWait,Go,abc,2,3,true\n")
    diags = Diagnostics()
    load_demos(csv, HEADER, diags)
    assert [(d.code, d.span.line, d.span.column) for d in diags.errors] == [("E401", 3, 9)]


def test_rows_are_numbered_by_the_line_they_start_on(tmp_path):
    """A quoted cell spanning two lines does not shift later rows' locations."""
    from ldips.api import check_source, load_demos
    from ldips.lang.diagnostics import Diagnostics
    from ldips.lang.source import SourceFile

    diags = Diagnostics()
    checked = check_source(SourceFile("r.asp", "actions Go, Stop\ninput gap : num m\n"), diags)
    text = 'start,next,gap[m]\nGo,Go,1\n"Go\n",Go,2\nGo,Go,abc\n'
    load_demos(SourceFile("d.csv", text), checked.header, diags)
    (err,) = diags.errors
    assert (err.code, err.span.line, err.span.column) == ("E401", 5, 7)


def test_ragged_rows_do_not_hide_the_other_errors():
    from ldips.api import check_source, load_demos
    from ldips.lang.diagnostics import Diagnostics
    from ldips.lang.source import SourceFile

    diags = Diagnostics()
    checked = check_source(SourceFile("r.asp", "actions Go, Stop\ninput gap : num m\n"), diags)
    load_demos(SourceFile("d.csv", "start,next,gap[s]\nGo,Go,1\nGo,Go\nGo,Go,x\n"), checked.header, diags)
    assert sorted((d.code, d.span.line) for d in diags.errors) == [("E401", 4), ("E405", 1), ("E406", 3)]
