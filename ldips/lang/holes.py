"""The hole kinds: every kind of hole a sketch may hold, defined once.

Takes: nothing (a table of data).
Returns: :data:`KINDS` (``?x``, ``?e``, ``?b``) and :func:`kind_of`, read by
the parser (which letters are holes), the checker (what a hole stands for:
a threshold, a scalar, a condition), synthesis (the layer whose search
fills it, and that search, named here and imported when a sketch needs
it), the budget's layers, the API's messages and the reports.

A new kind of hole is one :class:`HoleKind` entry here plus the module of
its search (a function ``(condition, holes, rows, context) -> Searched``,
:mod:`ldips.synth.fill`).
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from enum import Enum


class Role(Enum):
    """What a hole stands for, which is how the checker types it."""

    THRESHOLD = "threshold"  # a number, one side of a comparison; takes the other side's dimension
    SCALAR = "scalar"  # a scalar expression of the inputs, of whatever dimension its context fixes
    CONDITION = "condition"  # a whole condition


@dataclass(frozen=True)
class HoleKind:
    """One kind of hole: ``?LETTER`` or ``?LETTER_name``.

    ``layer``: the synthesis layer whose search fills it; ``search``: that search,
    ``module:function``; ``candidate``: what its search chooses among (for
    messages); ``alone``: a condition holding one may hold no other kind (the
    search fills the whole condition)."""

    letter: str
    role: Role
    layer: str
    search: str
    candidate: str
    alone: bool = False

    @property
    def text(self) -> str:
        return f"?{self.letter}"


#: In the order of their layers: a condition with several kinds is filled by the last one's search.
KINDS: tuple[HoleKind, ...] = (
    HoleKind("x", Role.THRESHOLD, "L1", "ldips.synth.l1.holes:fill_thresholds", "threshold"),
    HoleKind("e", Role.SCALAR, "L2", "ldips.synth.l2.holes:fill_features", "feature"),
    HoleKind("b", Role.CONDITION, "L3", "ldips.synth.l3.holes:fill_predicates", "predicate", alone=True),
)
BY_LETTER: dict[str, HoleKind] = {k.letter: k for k in KINDS}
#: The layers that fill holes, in order.
LAYERS: tuple[str, ...] = tuple(dict.fromkeys(k.layer for k in KINDS))


def kind_of(letter: str) -> HoleKind:
    """The kind of a hole by its letter (the parser admits only the table's letters)."""
    return BY_LETTER[letter]


def stands_for(e: object, role: Role) -> bool:
    """``e`` is a hole of a kind that stands for ``role``."""
    from ldips.lang.nodes import Hole

    return isinstance(e, Hole) and kind_of(e.kind).role is role


def read(text: str) -> tuple[str, str | None] | None:
    """``?x_kick`` -> ``("x", "kick")``, ``?e`` -> ``("e", None)``; None when ``text``
    is no hole of a kind of the table (malformed)."""
    found = re.fullmatch(rf"\?([{''.join(BY_LETTER)}])(?:_([A-Za-z0-9_]+))?", text)
    return None if found is None else (found.group(1), found.group(2))


def listing() -> str:
    """The kinds as messages list them: ``?x, ?e and ?b``."""
    texts = [k.text for k in KINDS]
    return texts[0] if len(texts) == 1 else ", ".join(texts[:-1]) + " and " + texts[-1]
