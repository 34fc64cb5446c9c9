"""The settings of one synthesis run, and the error a stage raises when a sketch cannot be completed.

Takes: nothing (plain data; the CLI builds :class:`Options` from its flags).
Returns: :class:`Options`, read by every stage of synthesis
(:mod:`ldips.synth.l1.atoms`, :mod:`ldips.synth.l3.predicates`, :mod:`ldips.synth.fill`,
:mod:`ldips.synth.l3.policies`, :mod:`ldips.synth.run`), and :class:`SynthesisError`.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Options:
    depth: int = 3  # feature depth (1 = the inputs themselves)
    #: the accuracy the user asked for (--min-accuracy): below it, exit 3 with the program marked;
    #: None: nothing asked, the best program found is simply written
    min_accuracy: float | None = None
    balanced: bool = False
    dim_pruning: bool = True
    sig_pruning: bool = True
    predicate_depth: int = 6  # atoms (comparisons, boolean inputs) per L3 predicate
    exhaustive: bool = False
    beam: int = 4
    engine: str = "auto"  # auto | z3 (Z3 for every threshold problem)
    solver_timeout_ms: int = 10_000
    timeout_s: float = 600.0
    #: without folds, a larger predicate must decide this fraction more of a transition's rows
    #: (of twice its rarer side's, at most all) correctly
    min_gain: float = 0.01
    max_features: int = 100_000
    seed: int = 0
    #: the feature search's memory budget [MB]; None: sized to the machine (ldips.synth.l2.bank.default_memory_bytes)
    memory_mb: float | None = None
    cv: int | None = None  # folds of episode-wise cross-validation; None: 5 when there are enough episodes, 0: none


    @property
    def goal(self) -> float:
        """The training accuracy at which a search may stop: the one asked for, else every row."""
        return 1.0 if self.min_accuracy is None else self.min_accuracy

    def meets(self, accuracy: float) -> bool:
        """Whether ``accuracy`` meets what was asked (always, when nothing was)."""
        return self.min_accuracy is None or accuracy >= self.min_accuracy - 1e-12


class SynthesisError(Exception):
    """The sketch cannot be completed from these demonstrations (reported as E500)."""
