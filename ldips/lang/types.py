"""Types of `.asp` expressions: ``num d``, ``vec d``, ``bool`` and actions.

Takes: dimensions from :mod:`ldips.lang.dims`.
Returns: small frozen values the checker, evaluator and enumerator share.
A ``dim`` of ``None`` means "not fixed yet" (a hole whose context leaves
its dimension free, as in the paper's ``?e > ?x``).
"""

from __future__ import annotations

from dataclasses import dataclass

from ldips.lang.dims import Dim


@dataclass(frozen=True, slots=True)
class Num:
    dim: Dim | None

    def describe(self) -> str:
        return "a scalar of free dimension" if self.dim is None else f"{self.dim.describe()}"


@dataclass(frozen=True, slots=True)
class Vec:
    dim: Dim | None

    def describe(self) -> str:
        return "a vector of free dimension" if self.dim is None else f"a {self.dim.describe()} vector"


@dataclass(frozen=True, slots=True)
class Bool:
    def describe(self) -> str:
        return "a condition"


@dataclass(frozen=True, slots=True)
class Action:
    def describe(self) -> str:
        return "an action"


Type = Num | Vec | Bool | Action


def type_of_kind(kind: str, dim: Dim | None) -> Type:
    """The type of an input declared ``input NAME : KIND UNIT``."""
    if kind == "num":
        return Num(dim)
    if kind == "vec":
        return Vec(dim)
    if kind == "bool":
        return Bool()
    raise ValueError(f"unknown kind {kind!r}")
