"""The header of a `.asp` file as the later stages see it: actions, typed inputs, operators.

Takes: nothing (the checker builds a :class:`Header` from a parsed file;
tasks and CSV headers build one too).
Returns: :class:`Header`, and :data:`KEYWORDS`, the words that cannot name
an action or an input. Demonstration readers, the enumerator, synthesis and
the pips importer import this module without the checker.
"""

from __future__ import annotations

from dataclasses import dataclass

from ldips.lang.ops import OPERATORS
from ldips.lang.types import Type
from ldips.lang.units import Unit

#: Words of the language that cannot name an action or an input (ASP_LANGUAGE.md section 2).
KEYWORDS = frozenset("actions input ops if elif else start true false num vec bool".split())


@dataclass(frozen=True, slots=True)
class Header:
    """What a policy may use: actions, typed inputs, enumerator operators."""

    actions: tuple[str, ...]
    inputs: tuple[tuple[str, Type], ...]
    ops: tuple[str, ...] = OPERATORS
    #: the unit each ``num``/``vec`` input is declared in, where known (values are read into SI with it)
    units: tuple[tuple[str, Unit], ...] = ()

    @property
    def input_types(self) -> dict[str, Type]:
        return dict(self.inputs)

    @property
    def unit_of(self) -> dict[str, Unit]:
        return dict(self.units)
