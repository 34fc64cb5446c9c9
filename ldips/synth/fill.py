"""Filling one condition of a sketch: its holes, by the search of their kind.

Takes: a branch's condition, the rows that reach the branch and the value
the condition should take on each, the named holes earlier branches filled,
and the run's :class:`~ldips.synth.context.RunContext`.
Returns: :class:`FilledCondition` — what the search found
(:class:`Searched`: the condition without holes, the holes' fills and the
numbers written, the named holes filled, the weighted rows decided as
wanted) and the layer that found it.

Which search fills a condition is the hole kinds table's
(:data:`ldips.lang.holes.KINDS`): the search of the last kind (in layer
order) among its holes, which fills the others with it (``?e op ?x``: a
feature and its threshold); a kind marked ``alone`` (``?b``) fills whole
conditions and mixes with no other. Each search is its kind's module,
imported when a sketch has such a hole: ``?x`` :mod:`ldips.synth.l1.holes`,
``?e`` :mod:`ldips.synth.l2.holes`, ``?b`` :mod:`ldips.synth.l3.holes`.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import cache
from typing import TYPE_CHECKING

import numpy as np

from ldips.errors import SynthesisError
from ldips.lang import nodes as n
from ldips.lang import holes
from ldips.lang.holes import HoleKind
from ldips.synth.l1.atoms import Fitted
from ldips.synth.report import HoleFill

if TYPE_CHECKING:
    from ldips.synth.context import RunContext


@dataclass(frozen=True, eq=False)
class Reaching:
    """The rows that reach a branch and what its condition should do on them: the
    inputs and start actions on those rows, where it should hold (``want``), each
    row's weight, and the rows' indices in the whole table."""

    env: Mapping[str, np.ndarray]
    start: np.ndarray
    want: np.ndarray
    weight: np.ndarray
    rows: np.ndarray


@dataclass(frozen=True)
class Searched:
    """What a hole kind's search gives back: the condition without those holes, their
    fills and the numbers it wrote, the named holes filled (for later branches that
    share them), the weighted rows decided as wanted and the candidates tried."""

    cond: n.Expr
    fills: tuple[HoleFill, ...]
    thresholds: tuple[Fitted, ...]
    named: Mapping[n.HoleKey, n.Expr]
    correct: float
    tried: int


@dataclass(frozen=True)
class FilledCondition:
    """A branch's condition filled: the search's result, the layer that found it, and
    the weight and counts of the rows reaching the branch."""

    searched: Searched
    layer: str  # "L1" | "L2" | "L3"
    weight: float  # total weight of the rows reaching the branch
    positives: int
    negatives: int


def fill_condition(cond: n.Expr, reach: np.ndarray, want: np.ndarray, index: int, action: str,
                   filled: Mapping[n.HoleKey, n.Expr], ctx: RunContext) -> FilledCondition:
    """Fill the holes of one branch's condition; ``reach`` (bool, all rows) are
    the rows reaching the branch, ``want`` (on those rows) where it should fire."""
    occurrences = n.holes(cond)
    keys = [h.key for h in occurrences]
    weight = ctx.weights(want)
    d = ctx.demos
    rows = Reaching(env={k: v[reach] for k, v in d.inputs.items()}, start=d.start[reach], want=want, weight=weight,
                    rows=np.flatnonzero(reach))
    pos, neg = int(want.sum()), int((~want).sum())
    if reach.sum() == 0:
        ctx.diags.add("W501", d.name, message=(
            f"no demonstration reaches branch {index + 1} ({action}); its holes are set arbitrarily"))
    # holes already filled in an earlier branch (named holes) are constants now
    cond = n.map_holes(cond, filled)
    occurrences = [h for h in occurrences if h.key not in filled]
    kinds = holes.KINDS
    present = [k for k in kinds if any(key[0] == k.letter for key in keys if key not in filled)]
    kind = present[-1] if present else kinds[0]  # no hole left: the first kind's search fills nothing
    alone = [k for k in present if k.alone]
    if alone and len(present) > 1:
        others = "/".join(k.text for k in kinds if k is not alone[0])
        raise SynthesisError(
            f"branch {index + 1} mixes {alone[0].text} with {others} holes; write the comparison inside the "
            f"{alone[0].text} or fill one kind at a time",
            span=next(h.span for h in occurrences if h.kind == alone[0].letter))
    with ctx.budget.layer(kind.layer):
        out = search(kind)(cond, occurrences, rows, ctx)
    return FilledCondition(out, kind.layer, float(weight.sum()), pos, neg)


#: A kind's search: (the condition, its holes not filled yet, the rows reaching it, the run) -> what it found.
Search = Callable[[n.Expr, list[n.Hole], Reaching, "RunContext"], Searched]


@cache
def search(kind: HoleKind) -> Search:
    """The search that fills holes of ``kind`` (its table entry names it)."""
    module, _, name = kind.search.partition(":")
    found: Search = getattr(importlib.import_module(module), name)
    return found
