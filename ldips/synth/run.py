"""Synthesis: a checked sketch and demonstrations -> a complete program.

Takes: :class:`ldips.lang.checker.Checked` (a sketch: a policy with holes, or a
header alone), :class:`ldips.data.demos.Demos`, and :class:`Options`.
Returns: :class:`Result` — the program as a tree (the sketch's header,
every hole filled) with its --timeout marker, its accuracy on the training
rows re-measured by the evaluator, and one report per branch (or
transition); :meth:`Result.write` writes it once, with its thresholds'
places, units and intervals (:mod:`ldips.synth.report`).

This module only orchestrates: the bank (:mod:`ldips.synth.l2.bank`) is built
on first use, a sketch's branches are filled in order
(:mod:`ldips.synth.l3.policies`, each condition by its holes' search,
:mod:`ldips.synth.fill`), a header alone is written whole by L3.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

from ldips.lang import nodes as n
from ldips.synth.l1.atoms import Fitted, condition_formula, policy_problem
from ldips.synth.budget import Budget, OnStep, Step
from ldips.lang.checker import Checked
from ldips.data.demos import Demos
from ldips.lang.diagnostics import Diagnostics
from ldips.synth.l2.bank import FeatureBank, FeatureStats
from ldips.synth.context import RunContext
from ldips.lang.header import Header
from ldips.lang.interp import decide_all
from ldips.errors import SynthesisError
from ldips.synth.options import Options
from ldips.synth.l3.policies import fill_policy, write_policy
from ldips.synth.report import BranchReport, HoleFill, Written, report_json, write
from ldips.synth.written import round_written
from ldips.lang.pretty import decl as pretty_decl
from ldips.data.score import Score, score
from ldips.lang.types import Bool, Num, Vec
from ldips.data.folds import CrossValidation, cross_validation, fold_count, folds

if TYPE_CHECKING:
    from ldips.infra.executor import Executor

__all__ = ["BranchReport", "Fitted", "HoleFill", "OnStep", "Options", "Result", "Step", "SynthesisError",
           "Written", "condition_formula", "policy_problem", "synthesize"]


@dataclass(frozen=True, kw_only=True)
class Result:
    """A synthesized program and what the run found out on the way."""

    sketch: Checked
    program: n.AspFile  # the sketch's header, every hole filled (a tree: no places)
    #: the comment line written above the program when the --timeout budget ran out, else ""
    marker: str
    training: Score
    met: bool
    branches: tuple[BranchReport, ...]
    features: FeatureStats | None
    seconds: dict[str, float]
    diagnostics: Diagnostics = field(default_factory=Diagnostics)
    budget_exhausted: bool = False
    scalar_features: int = 0
    #: the program's decisions on rows decided by predicates fitted without their episodes (L3 with folds)
    cross_validation: CrossValidation | None = None

    @property
    def fitted(self) -> tuple[Fitted, ...]:
        """Every number synthesis wrote, with its interval and hole."""
        return tuple(t for b in self.branches for t in b.thresholds)

    def write(self, above: Sequence[str] = (), *, sketch_name: str = "", program_name: str = "") -> Written:
        """The program as written, below the comment lines ``above`` and the marker
        (:func:`ldips.synth.report.write`)."""
        return write(self.program, self.sketch, self.fitted, above=[*above, *([self.marker] if self.marker else [])],
                     sketch_name=sketch_name, program_name=program_name)

    @property
    def text(self) -> str:
        """The program as written with its marker and nothing else above it."""
        return self.write().text

    def as_json(self, written: Written | None = None) -> dict[str, object]:
        """The run as ``--report`` writes it, for the program as ``written`` (default: :meth:`write`)."""
        w = self.write() if written is None else written
        fs = self.features
        return {
            "program": w.text,
            "met_min_accuracy": self.met,
            "training": self.training.as_json(),
            "cross_validation": None if self.cross_validation is None else self.cross_validation.as_json(),
            "branches": [report_json(b, w) for b in self.branches],
            "thresholds": [t.as_json() for t in w.thresholds],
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
def synthesize(sketch: Checked, demos: Demos, options: Options = Options(), progress: OnStep | None = None,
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
    ctx = RunContext(sketch, demos, options, budget, bank, fold, diags, executor)
    f = sketch.file
    held = None
    if f.policy is None:
        written = write_policy(ctx)
        policy, reports, held = written.policy, written.reports, written.held_out
    else:
        policy, reports = fill_policy(f.policy, ctx)
    policy, rounded = round_written(policy, reports, sketch.header, demos)
    decls, header_text = _declare_csv_inputs(f, sketch.header)
    program = n.AspFile(decls, policy, header_text=header_text)
    predicted = decide_all(policy, sketch.header.actions, demos.inputs, demos.start)
    training = score(predicted, demos)
    met = training.meets(options.min_accuracy, options.balanced)
    # marked in the program itself, so a file read later still says so
    marker = (f"# ldips synth: the --timeout budget ({options.timeout_s:g} s) ran out; "
              "this is the best program found in time") if budget.exhausted else ""
    cv = None if held is None else cross_validation(held, demos, k, "thresholds and predicates re-fitted per fold; "
                                                                 "sizes and weightings chosen on the same folds")
    b = built[0] if built else None
    for code, fields in b.warnings if b is not None else ():
        ctx.diags.add(code, demos.name, **fields)  # type: ignore[arg-type]
    return Result(sketch=sketch, program=program, marker=marker, training=training, met=met, branches=rounded,
                  features=None if b is None else b.stats, seconds=dict(budget.seconds), diagnostics=ctx.diags,
                  budget_exhausted=budget.exhausted, scalar_features=0 if b is None else len(b), cross_validation=cv)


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
            unit = header.unit_of.get(name)  # the CSV header's unit, as written there
            extra.append(n.InputDecl(name, kind, typ.dim.unit() if unit is None else unit.text, typ.dim))
    if not extra:
        return f.decls, f.header_text
    text = f.header_text.rstrip("\n") + "\n" if f.header_text.strip() else ""
    text += "".join(f"{pretty_decl(d)}  # from the demonstrations' header\n" for d in extra)
    return f.decls + tuple(extra), text
