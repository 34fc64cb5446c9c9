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
    min_accuracy: float = 1.0
    balanced: bool = False
    dim_pruning: bool = True
    sig_pruning: bool = True
    #: normal-form deduplication: of expressions with one algebraic normal form only the first is built
    nf_pruning: bool = True
    #: enumerate every depth whole (within the memory budget, else truncated) instead of growing the
    #: deeper ones per goal: what counting every feature of a depth needs (the paper's Table 2)
    whole_depths: bool = False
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


class SynthesisError(Exception):
    """The sketch cannot be completed from these demonstrations (reported as E500)."""
