"""Synthesis: a checked sketch and demonstrations -> a complete program.

Takes: :class:`ldips.lang.checker.Checked` (a sketch: a policy with holes, or a
header alone), :class:`ldips.data.demos.Demos`, and :class:`Options`.
Returns: :class:`Result` — the program (the sketch's header, every hole
filled), its accuracy on the training rows re-measured by the evaluator,
and the statistics the CLI prints and ``--report`` writes: per branch, the
holes' fills and every threshold with its dimension, interval and place
(in the sketch, and in the written program).

This module orchestrates the stages, each its own module:

* :mod:`ldips.synth.l2.bank` — the features (LDIPS-L2), built on first use;
* :mod:`ldips.synth.l1.atoms` — thresholds (LDIPS-L1): conditions as threshold
  problems for :mod:`ldips.synth.l1.solve`, and back;
* :mod:`ldips.synth.l3.predicates` — predicates over the features (LDIPS-L3);
* :mod:`ldips.synth.fill` — one sketch condition's ``?x``/``?e``/``?b`` holes;
* :mod:`ldips.synth.l3.policies` — branches in order, or a policy from a header;
* :mod:`ldips.synth.budget` — the deadline, time per layer, progress.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from ldips.lang import nodes as n
from ldips.synth.l1.atoms import Threshold, condition_formula, locate, policy_problem
from ldips.synth.budget import Budget, Progress, Step
from ldips.lang.checker import Checked
from ldips.data.demos import Demos
from ldips.lang.diagnostics import Diagnostics
from ldips.synth.l2.bank import FeatureBank, FeatureStats
from ldips.synth.fill import Context, HoleFill
from ldips.lang.header import Header
from ldips.lang.interp import decide_all
from ldips.synth.options import Options, SynthesisError
from ldips.lang.parser import parse_text
from ldips.synth.l3.policies import BranchReport, fill_policy, write_policy
from ldips.lang.pretty import asp_file, decl as pretty_decl
from ldips.data.score import Score, score
from ldips.lang.types import Bool, Num, Vec
from ldips.data.folds import CrossValidation, cross_validation, fold_count, folds

if TYPE_CHECKING:
    from ldips.infra.executor import Executor

__all__ = ["BranchReport", "HoleFill", "Options", "Progress", "Result", "Step", "SynthesisError", "Threshold",
           "condition_formula", "policy_problem", "synthesize"]


@dataclass(frozen=True)
class Result:
    program: n.AspFile
    text: str
    training: Score
    met: bool
    branches: tuple[BranchReport, ...]
    features: FeatureStats | None
    seconds: dict[str, float]
    diagnostics: Diagnostics = field(default_factory=Diagnostics)
    budget_exhausted: bool = False
    #: every threshold of the program that synthesis filled, in program order
    thresholds: tuple[Threshold, ...] = ()
    scalar_features: int = 0
    #: the program's decisions on rows decided by predicates fitted without their episodes (L3 with folds)
    cross_validation: CrossValidation | None = None

    def as_json(self, program_offset: int = 0) -> dict[str, object]:
        """``program_offset``: lines the caller writes above :attr:`text` (the exit-3 marker)."""
        fs = self.features
        return {
            "program": self.text,
            "met_min_accuracy": self.met,
            "training": self.training.as_json(),
            "cross_validation": None if self.cross_validation is None else self.cross_validation.as_json(),
            "branches": [b.as_json(program_offset) for b in self.branches],
            "thresholds": [t.as_json(program_offset) for t in self.thresholds],
            "features": None if fs is None else {
                "enumerated": fs.total_enumerated,
                "built_by_depth": {str(k): v for k, v in fs.built.items()},
                "kept_by_depth": {str(k): v for k, v in fs.kept.items()},
                "scalar_features": self.scalar_features,
                "truncated": fs.truncated,
                "memory_bytes": fs.memory_bytes,
            },
            "seconds": self.seconds,
            "budget_exhausted": self.budget_exhausted,
        }


# -- the entry point ------------------------------------------------------------------------
def synthesize(sketch: Checked, demos: Demos, options: Options = Options(), progress: Progress | None = None,
               executor: Executor | None = None) -> Result:
    """Fill every hole of ``sketch`` (or write the whole policy) from ``demos``;
    ``executor`` runs independent searches (cross-validation folds) in
    parallel, with the same result as without it."""
    budget = Budget.start(options.timeout_s, progress)
    built: list[FeatureBank] = []

    diags = Diagnostics()

    @functools.cache
    def bank() -> FeatureBank:
        with budget.layer("enumerate"):
            budget.say(f"enumerating features to depth {options.depth}")
            b = FeatureBank(sketch.header, demos.inputs, options.depth, dim_pruning=options.dim_pruning,
                            sig_pruning=options.sig_pruning, nf_pruning=options.nf_pruning,
                            whole_depths=options.whole_depths, max_features=options.max_features, seed=options.seed,
                            memory_bytes=None if options.memory_mb is None else int(options.memory_mb * 1e6),
                            expired=budget.expired)
        built.append(b)
        return b

    k = fold_count(demos, options.cv)
    fold = folds(demos, k, options.seed)
    ctx = Context(sketch, demos, options, budget, bank, fold, diags, executor)
    f = sketch.file
    held = None
    if f.policy is None:
        written = write_policy(ctx)
        policy, reports, held = written.policy, written.reports, written.held_out
    else:
        policy, reports = fill_policy(f.policy, ctx)
    decls, header_text = _declare_csv_inputs(f, sketch.header)
    program = n.AspFile(decls, policy, header_text=header_text)
    predicted = decide_all(policy, sketch.header.actions, demos.inputs, demos.start)
    training = score(predicted, demos)
    target = training.balanced_accuracy if options.balanced else training.accuracy
    met = target >= options.min_accuracy - 1e-12
    text = asp_file(program, keep_header_text=True)
    if budget.exhausted:  # marked in the program itself, so a file read later still says so
        text = (f"# ldips synth: the --timeout budget ({options.timeout_s:g} s) ran out; "
                "this is the best program found in time\n") + text
    reports, thresholds = _located(reports, policy, text, sketch.header)
    cv = None if held is None else cross_validation(held, demos, k, "thresholds and predicates re-fitted per fold; "
                                                                 "sizes and weightings chosen on the same folds")
    b = built[0] if built else None
    for code, fields in b.warnings if b is not None else ():
        ctx.diags.add(code, demos.name, **fields)  # type: ignore[arg-type]
    return Result(program, text, training, met, tuple(reports), None if b is None else b.stats, dict(budget.seconds),
                  ctx.diags, budget.exhausted, thresholds, 0 if b is None else len(b), cv)


def _located(reports: list[BranchReport], policy: n.Policy, text: str,
             header: Header) -> tuple[list[BranchReport], tuple[Threshold, ...]]:
    """Every report's thresholds with their place in the written program, and all of them in program order."""
    from dataclasses import replace

    parsed = parse_text(text).policy
    assert parsed is not None
    types = header.input_types
    out = []
    every: list[Threshold] = []
    for r in reports:
        located = locate(r.thresholds, policy, parsed, types)
        every += located
        out.append(replace(r, thresholds=tuple(located)))
    every.sort(key=lambda t: (t.program.line, t.program.column))
    return out, tuple(every)


def _declare_csv_inputs(f: n.AspFile, header: Header) -> tuple[tuple[n.Decl, ...], str]:
    """The sketch's declarations plus one for each input that came from the
    CSV header (a sketch may declare actions only), so the program checks."""
    declared = {d.name for d in f.inputs}
    extra = []
    for name, typ in header.inputs:
        if name in declared:
            continue
        if isinstance(typ, Bool):
            extra.append(n.InputDecl(name, "bool", None))
        else:
            assert isinstance(typ, (Num, Vec)) and typ.dim is not None  # inputs are typed and dimensioned
            kind = "vec" if isinstance(typ, Vec) else "num"
            extra.append(n.InputDecl(name, kind, typ.dim.unit(), typ.dim))
    if not extra:
        return f.decls, f.header_text
    text = f.header_text.rstrip("\n") + "\n" if f.header_text.strip() else ""
    text += "".join(f"{pretty_decl(d)}  # from the demonstrations' header\n" for d in extra)
    return f.decls + tuple(extra), text
