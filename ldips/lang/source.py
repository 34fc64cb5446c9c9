"""Source text and locations.

Takes: the text of a file and its name (``-``: standard input).
Returns: :class:`SourceFile` (line lookup for carets) and :class:`Span`
(1-based line/column ranges, end exclusive) used by every later stage.

A UTF-8 byte-order mark at the start of a file (Excel's "CSV UTF-8", some
Windows editors) is not part of the text: it is dropped when reading, so
columns on the first line count from the first visible character.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from pathlib import Path

#: The name that stands for standard input, and the name it is shown by.
STDIN, STDIN_NAME = "-", "<stdin>"
_BOM = "\ufeff"


@dataclass(frozen=True, slots=True, order=True)
class Span:
    """A range of source text: 1-based lines and columns, end column exclusive."""

    line: int
    column: int
    end_line: int
    end_column: int

    def __str__(self) -> str:
        return f"{self.line}:{self.column}"


#: The span of nodes built by programs (synthesis) rather than parsed.
NO_SPAN = Span(0, 0, 0, 0)


@dataclass(frozen=True, slots=True)
class SourceFile:
    """The text of one input file, with its name as the user gave it."""

    name: str
    text: str
    #: The lines, split once on first use (a caret for each of 20 diagnostics
    #: must not split a 300,000-line file 20 times).
    _lines: tuple[str, ...] | None = field(default=None, compare=False, repr=False)

    @staticmethod
    def read(path: str | Path) -> SourceFile:
        """Read a file as UTF-8 (``-``: standard input), without a leading byte-order
        mark. OSError / UnicodeDecodeError propagate to the caller."""
        if str(path) == STDIN:
            # Universal newlines, as reading a file in text mode gives.
            text = sys.stdin.buffer.read().decode("utf-8").replace("\r\n", "\n").replace("\r", "\n")
            return SourceFile.of(STDIN_NAME, text)
        return SourceFile.of(str(path), Path(path).read_text(encoding="utf-8"))

    @staticmethod
    def of(name: str, text: str) -> SourceFile:
        """A source from text: the byte-order mark dropped, if any."""
        return SourceFile(name, text[1:] if text.startswith(_BOM) else text)

    def lines(self) -> list[str]:
        """The lines as the parser counts them: split at ``\n`` only (``str.splitlines``
        would also split at ``\f``, ``\v`` and others, which the language treats as
        ordinary characters), without the line ends."""
        if self._lines is None:
            lines = self.text.split("\n")
            if lines[-1] == "":
                lines.pop()
            object.__setattr__(self, "_lines", tuple(ln[:-1] if ln.endswith("\r") else ln for ln in lines))
        assert self._lines is not None
        return list(self._lines)

    def line_text(self, line: int) -> str:
        self.lines()
        assert self._lines is not None
        return self._lines[line - 1] if 1 <= line <= len(self._lines) else ""

    def end_span(self) -> Span:
        """A one-character span just past the last character (for 'unexpected end')."""
        lines = self.lines() or [""]
        return Span(len(lines), len(lines[-1]) + 1, len(lines), len(lines[-1]) + 2)
