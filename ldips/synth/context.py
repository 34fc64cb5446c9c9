"""The run context: what every stage of one synthesis run reads.

Takes: the checked sketch, the demonstrations, the options, the budget, the
feature bank (built on first use), the episode folds and the diagnostics.
Returns: :class:`RunContext`, passed to every search as an argument (the
stages share nothing else), with the few questions they all ask of it:
class weights, short-listed candidates, a candidate table's folds.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

from ldips.data.demos import Demos
from ldips.lang.checker import Checked
from ldips.lang.diagnostics import Diagnostics
from ldips.synth.budget import Budget
from ldips.synth.l1.atoms import class_weights
from ldips.synth.l1.cuts import mask_key
from ldips.synth.l2.bank import FeatureBank
from ldips.synth.l3.predicates import SHORTLIST, Candidates, Learned, learn
from ldips.synth.options import Options

if TYPE_CHECKING:
    from ldips.infra.executor import Executor


@dataclass(frozen=True, eq=False)
class RunContext:
    """What every stage of one run reads: the sketch, the rows, the settings,
    the budget, the feature bank (built on first use), the episode folds
    (None: no cross-validation), the diagnostics collector and who runs
    independent searches (None: this process; the result is the same)."""

    sketch: Checked
    demos: Demos
    options: Options
    budget: Budget
    bank: Callable[[], FeatureBank]
    folds: np.ndarray | None
    diags: Diagnostics
    executor: Executor | None = None
    #: predicates learned so far (:meth:`learn`), with the table each was learned on
    _learned: dict[tuple, tuple[Candidates, Learned]] = field(default_factory=dict, repr=False)

    @property
    def actions(self) -> tuple[str, ...]:
        return self.sketch.header.actions

    def weights(self, want: np.ndarray) -> np.ndarray:
        return class_weights(want, self.options.balanced)

    def candidates(self, rows: np.ndarray, goals: list[tuple[np.ndarray, np.ndarray]],
                   starts: bool = False) -> Candidates:
        """The features short-listed for ``goals`` on ``rows`` (none once time is up);
        ``starts``: start tests are literals too (rows of several start actions)."""
        expired = self.budget.expired()
        bank = None if expired else self.bank()
        k = None if self.options.exhaustive else SHORTLIST
        with self.budget.layer("L3"):
            return Candidates.build(bank, self.demos, self.sketch.header, rows, goals, k, starts)

    def fold_of(self, c: Candidates) -> np.ndarray | None:
        return None if self.folds is None else self.folds[c.rows]

    def learn(self, c: Candidates, branch: np.ndarray, target: np.ndarray, quick: bool = False) -> Learned:
        """:func:`~ldips.synth.l3.predicates.learn` on ``c`` with the run's options, budget,
        folds and executor, each question answered once: a chain re-learned after it
        borrowed a condition asks most of its branches again with the same rows, and
        the answer (a pure function of them) is the same."""
        key = (id(c), quick, mask_key(branch), mask_key(target))  # masks over c's rows: one length
        hit = self._learned.get(key)
        if hit is None:
            fold = None if quick else self.fold_of(c)
            hit = (c, learn(c, branch, target, self.options, self.budget, fold, quick=quick, executor=self.executor))
            self._learned[key] = hit  # the table is kept with it, so its id is not reused
        return hit[1]
