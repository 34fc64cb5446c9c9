"""The settings of one synthesis run, each declared once: its field, default and command-line flag.

Takes: nothing (plain data).
Returns: :class:`Options`, read by every stage of synthesis, and for the
command line :func:`flags` — each option's :class:`Flag` (name, help,
values), from which ``ldips synth`` makes its click options — and
:meth:`Options.from_flags`, which reads them back. An option added here
is on the command line with no other change.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from typing import Any, Literal

#: Features a bank holds at most (``Options.max_features``; the bank's own default too).
MAX_FEATURES = 100_000


@dataclass(frozen=True)
class Flag:
    """How an option is written on ``ldips synth``'s command line.

    ``kind``: an ``int`` or a ``float`` (within ``low``..``high``, open at an end
    where ``*_open``), a ``choice`` among ``choices``, or a ``switch`` (off unless
    given; ``negated``: giving it turns the option off, ``--no-dim-pruning``)."""

    name: str
    help: str
    kind: Literal["int", "float", "choice", "switch"] = "int"
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] = ()
    negated: bool = False
    metavar: str | None = None
    show_default: bool = True


def _flag(name: str, help: str, **how: Any) -> dict[str, Flag]:  # noqa: A002 - click's word
    return {"flag": Flag(name, help, **how)}


@dataclass(frozen=True)
class Options:
    """What one run may do; the fields with a flag are ``ldips synth``'s options, in its order."""

    depth: int = field(default=3, metadata=_flag("--depth", "feature depth (1 = the inputs)", low=1, high=6))
    #: the accuracy the user asked for: below it, exit 3 with the program marked; None: nothing
    #: asked, the best program the demonstrations justify is written (exit 0)
    min_accuracy: float | None = field(default=None, metadata=_flag(
        "--min-accuracy", "the training accuracy wanted: the search may stop at the first candidate this accurate, "
        "and a program below it is written marked, with exit 3  [default: none asked: the best program the "
        "demonstrations justify, exit 0]", kind="float", low=0, high=1, show_default=False))
    #: atoms (comparisons, boolean inputs) per L3 predicate
    predicate_depth: int = field(default=6, metadata=_flag(
        "--predicate-depth", "atoms (comparisons, boolean inputs) per synthesized predicate (L3)", low=1, high=10))
    #: folds of episode-wise cross-validation; None: 5 when there are enough episodes, 0: none
    cv: int | None = field(default=None, metadata=_flag(
        "--cv", "folds of episode-wise cross-validation choosing predicate size, class weighting and "
        "feature depth (L3); 0: none  [default: 5, or one per episode when there are 3 to 5]", low=0,
        show_default=False))
    balanced: bool = field(default=False, metadata=_flag(
        "--balanced", "class-balanced scoring (for rare transitions)", kind="switch"))
    exhaustive: bool = field(default=False, metadata=_flag(
        "--exhaustive", "predicates (L3) may test every feature, not only a short list of the best per transition",
        kind="switch"))
    #: L3 also learns a start-independent decision list and keeps it where it scores better held out
    decision_list: bool = field(default=False, metadata=_flag(
        "--decision-list", "L3 also learns a decision list that ignores the start action (for demonstrators "
        "whose rule does not depend on it) and keeps it when it scores better held out; slower", kind="switch"))
    dim_pruning: bool = field(default=True, metadata=_flag(
        "--no-dim-pruning",
        "ablation: ignore dimensions (types only); a program found that does not check is marked (W505, exit 3)",
        kind="switch", negated=True))
    sig_pruning: bool = field(default=True, metadata=_flag(
        "--no-sig-pruning", "ablation: keep features with equal values", kind="switch", negated=True))
    #: normal-form deduplication: of expressions with one algebraic normal form only the first is built
    nf_pruning: bool = field(default=True, metadata=_flag(
        "--no-nf-pruning", "ablation: build every expression, also those of an algebraic normal form already built",
        kind="switch", negated=True))
    #: enumerate every depth whole (within the memory budget, else truncated) instead of growing the
    #: deeper ones per goal: what counting every feature of a depth needs (the paper's Table 2)
    whole_depths: bool = field(default=False, metadata=_flag(
        "--whole-depths", "enumerate every feature depth whole (within --memory, else truncated, W502) instead of "
        "growing the deepest per transition", kind="switch"))
    engine: str = field(default="auto", metadata=_flag(  # auto | z3 (Z3 for every threshold problem)
        "--engine", "threshold engine: exact search where it applies, else Z3; or Z3 everywhere", kind="choice",
        choices=("auto", "z3")))
    timeout_s: float = field(default=600.0, metadata=_flag(
        "--timeout", "overall search budget [s]; the best program so far is kept", kind="float", low=0.1))
    solver_timeout_ms: int = field(default=10_000, metadata=_flag(
        "--solver-timeout", "per-call Z3 timeout [ms]", low=10))
    seed: int = field(default=0, metadata=_flag("--seed", "seed (the search is deterministic)", low=0))
    #: the feature search's memory budget [MB]; None: sized to the machine (ldips.synth.l2.bank.default_memory_bytes)
    memory_mb: float | None = field(default=None, metadata=_flag(
        "--memory", "memory budget of the feature search [MB]; default an eighth of this machine's, at most 1000",
        kind="float", low=1, metavar="MB", show_default=False))
    beam: int = 4
    #: without folds, a larger predicate must decide this fraction more of a transition's rows
    #: (of twice its rarer side's, at most all) correctly
    min_gain: float = 0.01
    max_features: int = MAX_FEATURES

    @staticmethod
    def from_flags(values: Mapping[str, object]) -> Options:
        """The options as the command line gave them (``values``: by field name, as
        :func:`flags` names them; a negated switch's value is whether it was given)."""
        given: dict[str, Any] = {}
        for name, flag, _default in flags():
            value = values[name]
            given[name] = (not value) if flag.negated else value
        return Options(**given)


    @property
    def goal(self) -> float:
        """The training accuracy at which a search may stop: the one asked for, else every row."""
        return 1.0 if self.min_accuracy is None else self.min_accuracy


def flags() -> list[tuple[str, Flag, object]]:
    """(field name, flag, default) of every option the command line sets, in its order."""
    return [(f.name, f.metadata["flag"], f.default) for f in fields(Options) if "flag" in f.metadata]
