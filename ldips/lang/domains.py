"""Input ranges declared in a header: ``input d : num m in [0, 10]``.

Takes: the text after ``:`` of an input declaration (``num m in [0, 10]`` is
read as the unit ``m`` and the range ``[0, 10]``), as the parser hands it over.
Returns: the unit text and the declared :class:`Interval` per component
(``num``: one; ``vec``: one for both components or ``[lo, hi] x [lo, hi]``,
one per component), or a :class:`DomainError` locating what cannot be read.

Ranges are closed intervals of finite numbers or ``-inf`` / ``inf`` (no
bound on that side). They restrict the states ``ldips verify`` reasons
about; every other stage ignores them, so a file without ranges means what
it always meant.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from ldips.errors import UnreadableText

#: `` in `` followed by a bracket starts a range (no unit contains the word ``in``).
_START = re.compile(r"\s+in\s*(?=\[)|^in\s*(?=\[)")
_NUMBER = r"[-+]?(?:inf|(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][-+]?\d+)?)"
_INTERVAL = re.compile(rf"\[\s*(?P<lo>{_NUMBER})\s*,\s*(?P<hi>{_NUMBER})\s*\]")


@dataclass(frozen=True, slots=True)
class Interval:
    """A closed interval ``[lo, hi]``; infinite ends mean no bound."""

    lo: float
    hi: float

    def text(self) -> str:
        return f"[{_number(self.lo)}, {_number(self.hi)}]"

    def contains(self, x: float) -> bool:
        return self.lo <= x <= self.hi


class DomainError(UnreadableText):
    """A range that cannot be read (the parser reports it at ``offset`` in the declaration)."""


def split_domain(text: str) -> tuple[str, str | None, int]:
    """``"m in [0, 10]"`` -> (``"m"``, ``"[0, 10]"``, offset of the range in ``text``);
    a declaration without a range -> (text, None, len(text))."""
    match = _START.search(text)
    if match is None:
        return text, None, len(text)
    return text[: match.start()], text[match.end():], match.end()


def parse_domain(text: str, kind: str) -> tuple[Interval, ...]:
    """The intervals of ``text`` (``[0, 10]`` or ``[0, 10] x [-1, 1]``) for an input of ``kind``.

    Raises :class:`DomainError` with the offset of the offending part."""
    if kind == "bool":
        raise DomainError("a bool input takes no range", 0, len(text))
    intervals: list[Interval] = []
    pos = 0
    while True:
        rest = text[pos:]
        stripped = rest.lstrip()
        pos += len(rest) - len(stripped)
        match = _INTERVAL.match(text, pos)
        if match is None:
            raise DomainError("a range is written [low, high] with two numbers (inf for no bound), "
                              "e.g. in [0, 10]", pos, len(text) - pos)
        lo, hi = float(match.group("lo")), float(match.group("hi"))
        if math.isnan(lo) or math.isnan(hi) or lo > hi:
            raise DomainError(f"empty range: {match.group('lo')} is greater than {match.group('hi')}",
                              pos, match.end() - pos)
        if lo == math.inf or hi == -math.inf:
            raise DomainError("a range needs a finite end or an infinite one on its own side", pos, match.end() - pos)
        intervals.append(Interval(lo, hi))
        pos = match.end()
        rest = text[pos:].strip()
        if not rest:
            break
        times = re.match(r"\s*x\s*", text[pos:])
        if times is None or kind != "vec" or len(intervals) == 2:
            what = "a vec input takes one range for both components or two joined by x" if kind == "vec" \
                else "a num input takes one range"
            start = pos + len(text[pos:]) - len(text[pos:].lstrip())
            raise DomainError(f"unexpected {rest[0]!r} after the range: {what}", start, len(text) - start)
        pos += times.end()
    if kind == "num" and len(intervals) != 1:
        raise DomainError("a num input takes one range", 0, len(text))
    if kind == "vec" and len(intervals) == 1:
        intervals.append(intervals[0])
    return tuple(intervals)


def domain_text(intervals: tuple[Interval, ...]) -> str:
    """The range as written back: ``in [0, 10]``; a vector with equal components in one interval."""
    if len(intervals) == 2 and intervals[0] == intervals[1]:
        intervals = intervals[:1]
    return "in " + " x ".join(i.text() for i in intervals)


def _number(x: float) -> str:
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    from ldips.lang.pretty import number

    return number(x)
