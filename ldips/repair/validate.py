"""Success-aware repair: among repairs that agree with the corrections, keep the one that plays best.

Takes: a checked program, its corrections (:class:`~ldips.data.demos.Demos`),
and ``play``: a function from a program's text to its success rate on
*training* problems of the target (the caller's rollouts: ``ldips repair
--validate-env ENV --physics P``; never the test problems).
Returns: :class:`Validated` — every candidate with its agreement with the
corrections and its success, and the one chosen.

Repair (:mod:`ldips.repair.fit`) moves thresholds to agree with the
corrections; agreeing with labels is not playing well (the labels of a
look-ahead oracle can point the wrong way, and many threshold values decide
the corrections alike). So the candidates are the repairs that agree with
the corrections in different ways, and rollouts decide:

* ``unrepaired`` — the program as it is (the floor: a repair is kept only
  if it plays strictly better than this);
* ``minimal`` — the smallest moves that decide the most correction rows
  (``ldips repair``'s default);
* ``near-low`` / ``near-high`` — every moved threshold near the low or high
  end of its feasible interval (a tenth of the interval inside it): the same
  decisions on the corrections, other decisions between them;
* ``max-change F`` — each threshold moved by at most a fraction ``F`` of
  its value (0.1, 0.25, 0.5): less agreement, smaller steps.

The best success wins; ties go to the earlier candidate in that order, so
the program is never made worse on the training problems, and the smallest
edit is preferred among equals.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from ldips.data.demos import Demos
from ldips.data.score import Score, score
from ldips.lang import nodes as n
from ldips.lang.checker import Checked
from ldips.lang.interp import decide_all
from ldips.repair.fit import Limits, Repair, find_sites, repair, set_thresholds
from ldips.synth.l1.solve import shortest_decimal

#: the --max-change levels tried
MAX_CHANGES = (0.1, 0.25, 0.5)
#: how far inside its feasible interval a near-end candidate puts a threshold
INSIDE = 0.1


@dataclass(frozen=True)
class Candidate:
    """One program tried: what it is, its text, its agreement with the corrections, its success."""

    label: str
    text: str
    agreement: Score  # on the corrections
    success: float  # on the training problems of the target (``play``)
    moved: tuple[tuple[str, float, float], ...]  # (comparison, old, new) per moved threshold

    def as_json(self) -> dict[str, object]:
        return {"label": self.label, "accuracy": self.agreement.accuracy,
                "balanced_accuracy": self.agreement.balanced_accuracy, "success": self.success,
                "moved": [{"comparison": c, "old": o, "new": v} for c, o, v in self.moved]}


@dataclass(frozen=True)
class Validated:
    """Every candidate, and which was chosen (its index)."""

    candidates: tuple[Candidate, ...]
    chosen: int
    minimal: Repair  # the minimal repair (its report: changes, intervals, notes)

    @property
    def best(self) -> Candidate:
        return self.candidates[self.chosen]

    def as_json(self) -> dict[str, object]:
        return {"chosen": self.best.label, "candidates": [c.as_json() for c in self.candidates]}


def validate(program: Checked, demos: Demos, play: Callable[[str], float], *,
             max_changes: Sequence[float] = MAX_CHANGES, timeout_ms: int = 30_000,
             filename: str = "<program>") -> Validated:
    """The candidates of the module doc, each played (``play(text)``), and the best chosen."""
    policy = program.file.policy
    assert policy is not None
    actions = program.header.actions
    text0 = program.file.source_text
    sites, _ = find_sites(policy, program.header.input_types, program.header.unit_of)
    by_place = {(s.span.line, s.span.column): s for s in sites}

    def agreement(tree: n.Policy) -> Score:
        return score(decide_all(tree, actions, demos.inputs, demos.start), demos)

    tried: list[tuple[str, str, Score, tuple[tuple[str, float, float], ...]]] = []
    seen: set[str] = set()

    def add(label: str, text: str, agree: Score, moved: tuple[tuple[str, float, float], ...]) -> None:
        if text not in seen:
            seen.add(text)
            tried.append((label, text, agree, moved))

    add("unrepaired", text0, agreement(policy), ())
    minimal = repair(program, demos, timeout_ms=timeout_ms, filename=filename)
    add("minimal", minimal.text, minimal.after, tuple((c.comparison, c.old, c.new) for c in minimal.changes))
    for end in ("low", "high"):
        values: dict[int, float] = {}
        moved = []
        for c in minimal.changes:
            lo, hi = c.interval
            site = by_place.get((c.span.line, c.span.column))
            if site is None or not (math.isfinite(lo) and math.isfinite(hi)) or hi <= lo:
                continue
            w = hi - lo
            # the shortest decimal a tenth of the interval inside its end (within a twentieth of that)
            at = lo + INSIDE * w if end == "low" else hi - INSIDE * w
            x = shortest_decimal(at - INSIDE * w / 2, at + INSIDE * w / 2, at)
            values[site.index] = x
            moved.append((c.comparison, c.old, x))
        if values:
            text, tree, _ = set_thresholds(program.file, values, program.header)
            assert tree.policy is not None
            add(f"near-{end}", text, agreement(tree.policy), tuple(moved))
    for f in max_changes:
        capped = repair(program, demos, timeout_ms=timeout_ms, filename=filename, limits=Limits(max_change=f))
        add(f"max-change {f:g}", capped.text, capped.after,
            tuple((c.comparison, c.old, c.new) for c in capped.changes))
    candidates = tuple(Candidate(label, text, agree, float(play(text)), moved) for label, text, agree, moved in tried)
    chosen = 0
    for i, cand in enumerate(candidates):
        if cand.success > candidates[chosen].success + 1e-12:
            chosen = i
    return Validated(candidates, chosen, minimal)


__all__ = ["Candidate", "MAX_CHANGES", "Validated", "validate"]
