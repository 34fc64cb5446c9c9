"""ldips repair writes the user's own text with only the moved numbers edited.

Golden pairs (``tests/golden/repair/NAME.asp`` + ``NAME.csv`` -> the program
on stdout ``NAME.repaired.asp`` and the report on stderr ``NAME.txt``),
byte for byte; the diff of each pair is the moved numbers and nothing else;
every spelling of a number (``-3``, ``- 3``, ``-(3)``, ``(3)``, ``3e0``, on
the left of a comparison, several on one line) is edited so that the text
parses back to the repaired tree (a hypothesis property over values and
spellings); the file's BOM and CRLF line ends are kept.

``LDIPS_UPDATE_EXPECTED=1`` regenerates the golden CSVs (from the ``TRUTH``
programs below) and the expected outputs; review the diff before committing.
"""

from __future__ import annotations

import difflib
import re
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import given, settings, strategies as st

from conftest import checked, TESTS, UPDATE
from ldips.lang.checker import check
from ldips.cli import main
from ldips.data.demos import to_csv
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.parser import parse, parse_text
from ldips.repair.fit import Limits, find_sites, repair, set_thresholds
from ldips.lang.source import SourceFile
from ldips.data.synthetic import demonstrate

GOLDEN = TESTS / "golden" / "repair"

#: Each golden input, the rule its corrections were recorded from (the input
#: with these replacements), the rows, and the repair options.
TRUTH = {
    "comments": ([("gap < 2.0", "gap < 2.6"), ("-0.5 > v", "-0.9 > v"), ("r < -(1)", "r < -(0.6)")], 240, []),
    "negative": ([("x < -1.5", "x < -1.2"), ("k < - 0.5", "k < 0.2")], 240, []),
    "extend": ([("if gap < 1 || v < 0.2:", "if (gap < 1 || v < 0.2) && t_h > 2:")], 240, ["--extend"]),
}
RANGES = {"gap": (0, 5), "v": (-2, 2), "r": (-2, 2), "x": (-3, 3), "k": (-1, 1), "t_h": (0, 4)}



def sampler(header, rows, rng):  # noqa: ANN001, ANN201
    return {name: rng.uniform(*RANGES[name], rows) for name, _ in header.inputs}


def _regenerate_csv(name: str) -> None:
    subs, rows, _ = TRUTH[name]
    text = (GOLDEN / f"{name}.asp").read_text()
    for a, b in subs:
        assert a in text, a
        text = text.replace(a, b)
    truth = checked(text)
    d = demonstrate(truth, rows, seed=11, sampler=sampler)
    (GOLDEN / f"{name}.csv").write_text(to_csv(truth.header, d.start, d.next, d.inputs, np.arange(d.n) // 24, None))


@pytest.mark.parametrize("name", sorted(TRUTH))
def test_golden_repair(name: str, monkeypatch: pytest.MonkeyPatch) -> None:
    if UPDATE:
        _regenerate_csv(name)
    monkeypatch.chdir(GOLDEN)
    result = CliRunner().invoke(main, ["repair", f"{name}.asp", f"{name}.csv", *TRUTH[name][2]])
    assert result.exit_code == 0, result.output
    for suffix, got in ((".repaired.asp", result.stdout), (".txt", result.stderr)):
        expected = GOLDEN / f"{name}{suffix}"
        if UPDATE:
            expected.write_text(got, encoding="utf-8")
        assert expected.exists(), f"{expected} is missing: create it with LDIPS_UPDATE_EXPECTED=1 and review it"
        assert got == expected.read_text(encoding="utf-8"), f"{name}{suffix}"


@pytest.mark.parametrize("name", ["comments", "negative"])
def test_golden_diff_is_the_moved_numbers_only(name: str) -> None:
    """One changed line per line holding moved thresholds, and every character
    outside the thresholds' own the same: header, comments, blank lines,
    parentheses, spacing."""
    before = (GOLDEN / f"{name}.asp").read_text()
    after = (GOLDEN / f"{name}.repaired.asp").read_text()
    b_lines, a_lines = before.splitlines(keepends=True), after.splitlines(keepends=True)
    assert len(b_lines) == len(a_lines)
    changed = [i for i, (x, y) in enumerate(zip(b_lines, a_lines)) if x != y]
    report = (GOLDEN / f"{name}.txt").read_text()
    moved_lines = sorted({int(m.group(1)) - 1 for m in re.finditer(rf"{name}\.asp:(\d+):\d+ ", report)})
    assert changed == moved_lines and changed
    assert only_literals_changed(before, after)
    diff = [d for d in difflib.unified_diff(b_lines, a_lines, n=0) if d[:1] in "+-" and d[:3] not in ("+++", "---")]
    assert len(diff) == 2 * len(changed)


def test_golden_extension_inserts_and_keeps_the_rest() -> None:
    before = (GOLDEN / "extend.asp").read_text()
    after = (GOLDEN / "extend.repaired.asp").read_text()
    changed = [(x, y) for x, y in zip(before.splitlines(), after.splitlines()) if x != y]
    assert len(before.splitlines()) == len(after.splitlines()) and len(changed) == 1
    old, new = changed[0]
    # `if gap < 1 || v < 0.2: Stop  # ...` grown by `&& P` needs parentheses around the old condition.
    assert new.startswith("if (gap < 1 || v < 0.2) && ") and new.endswith(old[old.index(": Stop"):])
    assert "t_h > " in new


def test_repaired_text_parses_to_the_repaired_tree_and_checks() -> None:
    from ldips import api

    for name in TRUTH:
        c = checked((GOLDEN / f"{name}.asp").read_text(), f"{name}.asp")
        demos, _ = api.load_demos(SourceFile.read(GOLDEN / f"{name}.csv"), c.header, Diagnostics())
        assert demos is not None
        fixed = repair(c, demos, limits=Limits(extend="--extend" in TRUTH[name][2]))
        assert fixed.edited_in_place
        back = parse_text(fixed.text)
        assert back == fixed.program and back.decls == c.file.decls
        assert checked(fixed.text) is not None
        assert fixed.text == (GOLDEN / f"{name}.repaired.asp").read_text()


# -- every spelling of a number -------------------------------------------------------------------
HEAD = "actions A, B\ninput x : num m\ninput k : num 1\n\n"
#: How a threshold is written: a comparison template, and the literal's spelling of a value.
SPELLINGS = {
    "plain": ("x < {}", lambda v: repr(v)),
    "spaced minus": ("x < {}", lambda v: f"- {abs(v)!r}" if v < 0 else repr(v)),
    "negation": ("k < {}", lambda v: f"-({-v!r})"),  # -(3) is -3; -(-3) is 3
    "parenthesised": ("x < {}", lambda v: f"({v!r})"),
    "left": ("{} > x", lambda v: repr(v)),
    "exponent": ("x > {}", lambda v: f"{v:e}"),
}


def _offsets(text: str, line: int, col: int) -> int:
    return sum(len(ln) + 1 for ln in text.split("\n")[: line - 1]) + col - 1


def only_literals_changed(source: str, text: str) -> bool:
    """``text`` is ``source`` with (at most) the thresholds' characters replaced:
    every character outside the literals' spans is the same, in order."""
    program = parse_text(source)
    sites, _ = find_sites(program.policy)
    cuts = sorted((_offsets(source, s.span.line, s.span.column), _offsets(source, s.span.end_line, s.span.end_column))
                  for s in sites)
    pattern, at = "", 0
    for a, b in cuts:
        pattern += re.escape(source[at:a]) + "(.+?)"
        at = b
    pattern += re.escape(source[at:])
    return re.fullmatch(pattern, text, re.S) is not None


@settings(max_examples=80, deadline=None)
@given(kinds=st.lists(st.sampled_from(sorted(SPELLINGS)), min_size=1, max_size=3),
       olds=st.lists(st.floats(-50, 50, allow_nan=False).map(lambda v: round(v, 3)), min_size=3, max_size=3),
       news=st.lists(st.floats(-50, 50, allow_nan=False).map(lambda v: round(v, 4)), min_size=3, max_size=3),
       move=st.lists(st.booleans(), min_size=3, max_size=3))
def test_every_spelling_edits_back_to_the_repaired_tree(kinds, olds, news, move) -> None:  # noqa: ANN001
    atoms = [SPELLINGS[k][0].format(SPELLINGS[k][1](o)) for k, o in zip(kinds, olds)]
    # Several on one line (shared lines), a comment after, parentheses in the next branch.
    source = HEAD + "if " + " && ".join(atoms) + ": A  # keep me\nelif (x > 1): B\nelse: A\n"
    program = parse_text(source)
    sites, _ = find_sites(program.policy)
    assert [s.value for s in sites[:len(atoms)]] == [float(o) for o in olds[:len(atoms)]]
    values = {i: news[i] for i in range(len(atoms)) if move[i]}
    text, tree, in_place = set_thresholds(program, values)
    assert in_place
    assert parse_text(text) == tree  # the repaired tree is the tree of the repaired program
    got = [s.value for s in find_sites(parse_text(text).policy)[0]]
    assert got == [values.get(i, s.value) for i, s in enumerate(sites)]
    assert only_literals_changed(source, text)
    if not values:
        assert text == source


@pytest.mark.parametrize("literal, new, written", [
    ("-3", -2.5, "-2.5"), ("- 3", -2.5, "- 2.5"), ("-3", 2.5, "2.5"), ("3", -2.5, "-2.5"),
    ("(3)", 2.5, "(2.5)"), ("3e0", 2.5, "2.5"), ("3.000", 3.5, "3.5"),
])
def test_number_spellings(literal: str, new: float, written: str) -> None:
    program = parse_text(f"{HEAD}if x < {literal}: A\nelse: B\n")
    text, _, _ = set_thresholds(program, {0: new})
    assert f"if x < {written}: A" in text


@pytest.mark.parametrize("literal, new, written", [("-(3)", -2.5, "-(2.5)"), ("-(3)", 0.5, "0.5")])
def test_negation_keeps_its_spelling_until_the_sign_flips(literal: str, new: float, written: str) -> None:
    program = parse_text(f"{HEAD}if k < {literal}: A\nelse: B\n")
    text, tree, _ = set_thresholds(program, {0: new})
    assert f"if k < {written}: A" in text and parse_text(text) == tree


def test_unchanged_program_is_written_byte_for_byte(tmp_path: Path) -> None:
    """Corrections the program already agrees with: the output is the input itself."""
    src = (GOLDEN / "comments.asp").read_text()
    truth = checked(src)
    d = demonstrate(truth, 100, seed=3, sampler=sampler)
    (tmp_path / "p.asp").write_text(src)
    (tmp_path / "d.csv").write_text(to_csv(truth.header, d.start, d.next, d.inputs))
    r = CliRunner().invoke(main, ["repair", str(tmp_path / "p.asp"), str(tmp_path / "d.csv"), "-o",
                                  str(tmp_path / "q.asp")])
    assert r.exit_code == 0, r.output
    assert (tmp_path / "q.asp").read_bytes() == src.encode()
    assert "thresholds moved: 0 of 6" in r.stderr


def test_bom_and_crlf_are_kept(tmp_path: Path) -> None:
    src = (GOLDEN / "negative.asp").read_bytes().replace(b"\n", b"\r\n")
    (tmp_path / "p.asp").write_bytes(b"\xef\xbb\xbf" + src)
    r = CliRunner().invoke(main, ["repair", str(tmp_path / "p.asp"), str(GOLDEN / "negative.csv"), "-o",
                                  str(tmp_path / "q.asp")])
    assert r.exit_code == 0, r.output
    out = (tmp_path / "q.asp").read_bytes()
    expected = (GOLDEN / "negative.repaired.asp").read_bytes().replace(b"\n", b"\r\n")
    assert out == b"\xef\xbb\xbf" + expected
