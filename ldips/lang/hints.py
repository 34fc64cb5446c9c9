"""Hints: a note added to a diagnostic where its cause can be guessed from the text.

Takes: a source (an `.asp` file or a demonstration CSV) and the collector its
reader reported into, with the number of diagnostics it held before.
Returns: nothing; the diagnostics about that source gain a ``note`` (their code,
message and place unchanged): a CSV separated by ``;`` or tabs, or with decimal
commas; a name that is not ASCII; a CSV given where the `.asp` file belongs, or
the other way round (the arguments swapped).
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import replace

from ldips.lang.diagnostics import Diagnostic, Diagnostics
from ldips.lang.source import SourceFile

ASCII_NAMES = "names are ASCII: a letter or _, then letters, digits or _ (delta, not δ)"
_DECIMAL_COMMA = re.compile(r"(?<![\w.])\d+,\d+(?![\w.])")
_ASP_START = re.compile(r"\s*(actions|input|ops|if|assert)\b")


def asp_hints(source: SourceFile, diags: Diagnostics, before: int) -> None:
    """Notes on what reading the `.asp` text ``source`` reported (items from ``before`` on)."""
    first = _first_line(source)
    looks_csv = "," in first and {"start", "next"} <= {_column_name(c) for c in first.split(",")}

    def note(d: Diagnostic, i: int) -> str | None:
        if looks_csv and i == 0 and d.span.line <= _first_line_number(source):
            return ("this looks like a demonstration CSV, not an .asp file: the program or sketch comes first "
                    "(are the arguments swapped?)")
        if d.code in ("E100", "E101") and not _char_at(source, d).isascii():
            return ASCII_NAMES
        return None

    _annotate(source, diags, before, note)


def csv_hints(source: SourceFile, diags: Diagnostics, before: int) -> None:
    """Notes on what reading the demonstration CSV ``source`` reported (items from ``before`` on)."""
    head = source.line_text(1).rstrip("\r\n") if source.text else ""
    separator = next((name for sep, name in ((";", "semicolons"), ("\t", "tabs")) if sep in head and "," not in head),
                     None)
    looks_asp = bool(_ASP_START.match(_first_line(source))) or source.name.lower().endswith(".asp")
    told_decimal = False

    def note(d: Diagnostic, i: int) -> str | None:
        nonlocal told_decimal
        if looks_asp and i == 0:
            return ("this looks like an .asp file, not a demonstration CSV: the demonstrations come second "
                    "(are the arguments swapped?)")
        if separator is not None and d.span.line == 1:
            return (f"the header row holds {separator} and no comma: ldips reads comma-separated files; "
                    f"write the file with commas between fields (and a point in numbers: 1.5)")
        if d.code == "E406" and not told_decimal and _DECIMAL_COMMA.search(source.line_text(d.span.line)):
            told_decimal = True
            return "a decimal comma? numbers are written with a point (1.5); commas separate the fields"
        if d.code == "E410" and d.span.line == 1 and not _span_text(source, d).isascii():
            return ASCII_NAMES
        return None

    _annotate(source, diags, before, note)


def _annotate(source: SourceFile, diags: Diagnostics, before: int,
              note: Callable[[Diagnostic, int], str | None]) -> None:
    mine = 0
    for k in range(before, len(diags.items)):
        d = diags.items[k]
        if d.file != source.name:
            continue
        said = note(d, mine)
        mine += 1
        if said is not None and said not in d.notes:
            diags.items[k] = replace(d, notes=(*d.notes, said))


def _first_line_number(source: SourceFile) -> int:
    """The number of the first line that is not blank or a comment."""
    for i, line in enumerate(source.text.splitlines(), start=1):
        if line.strip() and not line.lstrip().startswith("#"):
            return i
    return 1


def _first_line(source: SourceFile) -> str:
    return source.line_text(_first_line_number(source)).strip().lstrip("\ufeff")


def _column_name(cell: str) -> str:
    return cell.strip().strip('"').partition("[")[0].strip()


def _char_at(source: SourceFile, d: Diagnostic) -> str:
    text = source.line_text(d.span.line)
    return text[d.span.column - 1] if 1 <= d.span.column <= len(text) else ""


def _span_text(source: SourceFile, d: Diagnostic) -> str:
    text = source.line_text(d.span.line)
    end = d.span.end_column if d.span.end_line == d.span.line else len(text) + 1
    return text[d.span.column - 1:end - 1]
