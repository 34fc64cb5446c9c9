"""The library entry points: the stages composed, with no printing and no exits.

This module is the command line's only door into ldips (``ldips.cli``
imports nothing else but the diagnostics and exit statuses): reading and
checking files, demonstrations, scoring, synthesis, repair, explanation,
the simulated tasks, recording demonstrations, importing pips files and ROS
bags, verifying programs (Z3), exporting them as Python or C++, the
gymnasium policy, and writing outputs.

Takes: paths (or text) of `.asp` files and demonstration CSVs, and a
:class:`Diagnostics` collector.
Returns: checked files, demonstration tables, scores, programs with their
thresholds, task results; or ``None`` with the reasons in the collector.
Requests that cannot be carried out raise an :class:`ldips.errors.LdipsError`
with a one-line message and its exit status, which the CLI prints as it is:
:class:`InputError` (an input that cannot be read), :class:`OutputError`
(an output), :class:`UsageError` (an option that does not fit the input: an
unknown task, a hold-out larger than the data) and :class:`MissingExtra`
(an optional package is not installed).

Numerical warnings (overflow on huge inputs) are never printed: the
language's semantics already say what a non-finite value does (a
comparison with it is false), so the stages run under ``np.errstate`` and
with numpy's RuntimeWarnings silenced.
"""

from __future__ import annotations

import time
import warnings
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field, replace as dc_replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeGuard

from ldips.lang import nodes as n
from ldips.lang.checker import Checked, check, require_program
from ldips.lang.diagnostics import Diagnostics
from ldips.errors import InputError, LdipsError, MissingExtra, OutputError, ProgramError, SynthesisError, UsageError
from ldips.lang.dims import parse_unit
from ldips.infra.extras import missing_extra
from ldips.infra.files import STDIO, Output, atomic_output, check_output, distinct, write_text
from ldips.lang.header import Header
from ldips.lang.holes import Role, kind_of
from ldips.lang.parser import parse
from ldips.infra.progress import Progress
from ldips.lang.source import STDIN_NAME, SourceFile, Span
from ldips.lang.thresholds import Threshold, annotate
from ldips.lang.types import type_of_kind

if TYPE_CHECKING:  # numpy-backed stages load on first use: `ldips check` of a file needs none
    import numpy as np

    from ldips.data.demos import Demos
    from ldips.envs.base import BatchPolicy as Policy, RunResult, Task, Trajectories
    from ldips.envs.soccer.task import SoccerTask
    from ldips.data.explain import Explanation
    from ldips.lang.interp import ProgramPolicy
    from ldips.data.importers import Format as ImportFormat, Imported
    from ldips.infra.executor import Executor
    from ldips.repair.fit import Repair
    from ldips.repair.validate import Validated
    from ldips.data.score import Score, Transition
    from ldips.synth.report import BranchReport, Written
    from ldips.synth.budget import OnStep, Step
    from ldips.synth.options import Flag as SynthFlag
    from ldips.synth.run import Options as SynthOptions, Result as SynthResult
    from ldips.verify.check import Property, Report as VerifyReport
    from ldips.unlabeled.em import Learned, Unlabeled
    from ldips.envs.gym.policy import Policy as GymPolicy

__all__ = [
    "InputError", "LdipsError", "MissingExtra", "Output", "OutputError", "ProgramError", "Progress", "SourceFile",
    "Threshold", "UsageError", "STDIO", "annotate", "atomic_output", "check_output", "distinct", "write_text",
]

@contextmanager
def quiet_numerics() -> Iterator[None]:
    """No numpy floating-point warnings inside (see the module docstring)."""
    import numpy as np

    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        yield


# -- reading ------------------------------------------------------------------------------
def read_source(path: str | Path) -> SourceFile:
    """A file's text (``-``: standard input), or :class:`InputError`."""
    try:
        return SourceFile.read(path)
    except FileNotFoundError:
        raise InputError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a directory, not a file") from None
    except UnicodeDecodeError as e:
        name = STDIN_NAME if str(path) == STDIO else path
        raise InputError(f"{name}: not a UTF-8 text file ({e.reason} at byte {e.start})") from None
    except OSError as e:
        raise InputError(f"{path}: {e.strerror or e}") from None


def read_sources(*paths: str | None) -> list[SourceFile | None]:
    """Several inputs at once; at most one of them may be ``-`` (standard input is read once)."""
    if sum(p == STDIO for p in paths) > 1:
        raise UsageError("only one input can be read from standard input (-)")
    return [None if p is None else read_source(p) for p in paths]


def check_source(source: SourceFile, diags: Diagnostics) -> Checked | None:
    """Parse and check one `.asp` text; programs are also linted (W219). A syntax error
    gets a note where its cause can be guessed (:mod:`ldips.lang.hints`)."""
    before = len(diags.items)
    tree = parse(source, diags)
    if tree is None:
        from ldips.lang.hints import asp_hints

        asp_hints(source, diags, before)
        return None
    checked = check(tree, source.name, diags)
    if checked is not None and checked.file.is_program:
        lint(checked.file, source.name, diags, checked.header)
    return checked


def lint(program: n.AspFile, filename: str, diags: Diagnostics, header: Header) -> None:
    """Warnings about a hole-free program that checks: comparisons that no state
    can make true or false (W219: ``dist(p_r, p_b) < -4``)."""
    from ldips.lang.ranges import lint_policy
    from ldips.lang.scaled import expr_written

    if program.policy is not None:
        lint_policy(program.policy, filename, diags, header.input_types, lambda e: expr_written(e, header))


def load_asp(path: str | Path, diags: Diagnostics) -> Checked | None:
    return check_source(read_source(path), diags)


def load_program(path: str | Path, diags: Diagnostics) -> Checked | None:
    """A checked file that is a complete program (a policy without holes)."""
    checked = load_asp(path, diags)
    if checked is None or not require_program(checked, str(path), diags):
        return None
    return checked


def load_demos(source: SourceFile, header: Header | None, diags: Diagnostics) -> tuple[Demos | None, Header | None]:
    """Demonstrations (from text) read against ``header``; see :func:`ldips.data.demos.load_demos`."""
    from ldips.data.demos import load_demos as load
    from ldips.lang.hints import csv_hints

    before = len(diags.items)
    with quiet_numerics():
        found = load(source, header, diags)
    csv_hints(source, diags, before)
    return found


def load_demos_for(header: Header | None, path: str | Path, diags: Diagnostics) -> tuple[Demos | None, Header | None]:
    """Demonstrations read against ``header`` (or self-describing when None)."""
    return load_demos(read_source(path), header, diags)


def load_pair(asp: SourceFile, csv: SourceFile, diags: Diagnostics, *,
              program: bool) -> tuple[Checked | None, Demos | None]:
    """Check an `.asp` text (a complete program when ``program``) and read the
    demonstrations against its header. The header is widened by the CSV's
    inputs when the `.asp` file declares none. ``(None, None)`` or
    ``(checked, None)`` on errors (in ``diags``)."""
    checked = check_source(asp, diags)
    if checked is not None and program and not require_program(checked, asp.name, diags):
        checked = None
    if checked is None:
        return None, None
    table, header = load_demos(csv, checked.header, diags)
    if table is not None and header is not None and header is not checked.header:
        checked = dc_replace(checked, header=header)
    return checked, table


# -- scoring ------------------------------------------------------------------------------
def predict(checked: Checked | n.AspFile, demos: Demos) -> np.ndarray:
    """Next-action codes of a program (checked, or a synthesized one) on every row.
    The table's action codes are the program's (it was read against its header)."""
    from ldips.lang.interp import decide_all

    program = checked.file if isinstance(checked, Checked) else checked
    assert program.policy is not None
    with quiet_numerics():
        return decide_all(program.policy, demos.actions, demos.inputs, demos.start)


def evaluate(checked: Checked | n.AspFile, demos: Demos) -> tuple[np.ndarray, Score]:
    """A program's predictions on ``demos`` and their score (also hold-out scoring)."""
    from ldips.data.score import score

    predicted = predict(checked, demos)
    return predicted, score(predicted, demos)


def predictions_csv(checked: Checked, demos: Demos) -> str:
    """The rows as read, with added columns ``predicted`` (the program's next
    action), ``branch`` (the 1-based branch that decided, ``else`` for the
    default) and ``correct`` (``true``/``false``)."""
    from ldips.data.demos import format_csv
    from ldips.data.explain import fired_branches

    policy = checked.file.policy
    assert policy is not None
    predicted = predict(checked, demos)
    with quiet_numerics():
        fired = fired_branches(policy, checked.header.actions, demos)
    k = len(policy.branches)
    actions = checked.header.actions
    rows = [list(r) + [actions[int(p)], "else" if int(b) == k else str(int(b) + 1),
                       "true" if int(p) == int(want) else "false"]
            for r, p, b, want in zip(demos.raw_rows, predicted, fired, demos.next)]
    return format_csv(list(demos.raw_header) + ["predicted", "branch", "correct"], rows)


def split_holdout(demos: Demos, *, fraction: float | None = None, episodes: int | None = None,
                  seed: int = 0) -> tuple[Demos, Demos]:
    """(training, held-out) rows, by whole episodes where the table has them;
    :class:`UsageError` when nothing would be left to train on."""
    from ldips.data.demos import split_holdout as split

    check_seed(seed)
    return split(demos, fraction=fraction, episodes=episodes, seed=seed)


def explain(checked: Checked, demos: Demos, program_name: str = "") -> Explanation:
    """Why the program decides as it does on the rows (:mod:`ldips.data.explain`)."""
    from ldips.data.explain import explain as run

    return run(checked, demos, program_name)


def explain_text(explanation: Explanation, max_rows: int | None = 20) -> str:
    """The explanation as text (``ldips explain``): branches, misclassified rows, confusion matrix."""
    from ldips.data.explain import render_text

    return render_text(explanation, max_rows)


def plot_explanation(explanation: Explanation, output: Output) -> None:
    """Draw ``explanation`` as a PNG (matplotlib); :class:`MissingExtra` without matplotlib."""
    from ldips.data.explain import plot

    require_plotting("explain --plot")
    with atomic_output(output) as tmp:
        plot(explanation, tmp)


def require_plotting(needed_for: str) -> None:
    """:class:`MissingExtra` (of the ``sim`` extra) unless matplotlib can be imported."""
    try:
        import matplotlib  # noqa: F401
    except ImportError as e:
        raise _missing(e, needed_for, "sim") from None


def unlabeled_episode(data: Unlabeled, episode: int | None) -> int:
    """The index (into ``data.episodes``) of the episode ``--plot-episode`` names (its value
    in the CSV's episode column; None: the first); :class:`UsageError` when there is none."""
    if episode is None:
        return 0
    if data.demos.episode is None:
        raise UsageError(f"--plot-episode {episode}: {data.demos.name} has no episode column (it is one episode; "
                         "leave --plot-episode out)")
    ids = data.episode_ids()
    if episode not in ids:
        shown = ", ".join(str(i) for i in ids[:10]) + (", ..." if len(ids) > 10 else "")
        raise UsageError(f"--plot-episode {episode}: {data.demos.name} has no episode {episode}; "
                         f"its episodes are {shown}")
    return ids.index(episode)


def plot_unlabeled(got: LearnedUnlabeled, output: Output, episode: int) -> None:
    """Draw episode ``episode`` (an index, :func:`unlabeled_episode`) of EM's run as a PNG:
    its commands over time, the inferred actions shaded, each action's expected command."""
    from ldips.unlabeled.plot import plot

    require_plotting("synth --plot")
    with atomic_output(output) as tmp:
        plot(got.learned, got.data, episode, tmp)


def _missing(e: ImportError, needed_for: str, extra: str) -> MissingExtra:
    return missing_extra(e, needed_for, extra)


# -- synthesis ------------------------------------------------------------------------------
def synth_flags() -> list[tuple[str, SynthFlag, object]]:
    """(field, flag, default) of each synthesis option ``ldips synth`` takes, in its order
    (:func:`ldips.synth.options.flags`: the options are declared there once)."""
    from ldips.synth.options import flags

    return flags()


def synth_options(values: Mapping[str, object]) -> SynthOptions:
    """:class:`ldips.synth.options.Options` from the command line's values, by field name."""
    from ldips.synth.options import Options

    return Options.from_flags(values)


def time_breakdown(seconds: Mapping[str, float], total: float) -> dict[str, float]:
    """A run's layer times as parts of its wall time ``total`` (:func:`ldips.synth.budget.wall_parts`)."""
    from ldips.synth.budget import wall_parts

    return wall_parts(seconds, total)


def time_parts() -> dict[str, str]:
    """What each part of :func:`time_breakdown` is, as the summary says it."""
    from ldips.synth.budget import PARTS

    return PARTS


@dataclass(frozen=True)
class BranchRow:
    """One branch report of a synthesis with what filled it: ``?e``/``?b`` fills
    (``?e@11:6 = norm(v_b)``) and its thresholds."""

    report: BranchReport
    fills: tuple[str, ...]
    thresholds: tuple[Threshold, ...]


@dataclass(frozen=True)
class Synthesis:
    """A synthesized program as written, with what the CLI shows about it."""

    result: SynthResult
    written: Written  # the program as written (marked when below --min-accuracy), its places and thresholds
    seconds: float  # wall time of the synthesis
    holdout: Score | None = None
    holdout_episodes: int | None = None
    #: ``ldips check`` accepts the written program (only --no-dim-pruning can write one it rejects)
    checks: bool = True

    @property
    def text(self) -> str:
        return self.written.text

    @property
    def thresholds(self) -> tuple[Threshold, ...]:
        return self.written.thresholds

    def branch_rows(self) -> tuple[list[BranchRow], list[Threshold]]:
        """Each branch report with its fills and thresholds, and the thresholds of no report.

        A transition's thresholds are those standing in the program for the numbers it
        learned (found by identity: the written policy is simplified after its branches
        are learned, so its branch numbers are not the transitions'); two transitions
        whose identical conditions were merged show the same ones."""
        from ldips.synth.report import TransitionBranch

        rows, used = [], set()
        place = {id(t): i for i, t in enumerate(self.thresholds)}
        for report in self.result.branches:
            if isinstance(report, TransitionBranch):
                stand = (self.written.first.get(id(f.node)) for f in report.thresholds)
                mine = sorted({place[id(t)] for t in stand if t is not None})
            else:
                at = report.program_branch  # None: every branch's (thresholds solved jointly)
                mine = [i for i, t in enumerate(self.thresholds) if i not in used and (at is None or t.branch == at)]
            used |= set(mine)
            fills = tuple(f"{f.place} = {f.value}" for f in report.fills if kind_of(f.key[0]).role is not Role.THRESHOLD)
            rows.append(BranchRow(report, fills, tuple(self.thresholds[i] for i in mine)))
        return rows, [t for i, t in enumerate(self.thresholds) if i not in used]

    @property
    def met(self) -> bool:
        return self.result.met

    def breakdown(self) -> dict[str, float]:
        """Wall time in parts that add up to :attr:`seconds` (:func:`ldips.synth.budget.wall_parts`;
        :func:`time_parts` says what each is)."""
        return time_breakdown(self.result.seconds, self.seconds)

    def as_json(self) -> dict[str, object]:
        obj = self.result.as_json(self.written)
        obj["seconds_total"] = self.seconds
        obj["seconds_breakdown"] = self.breakdown()
        if self.holdout is not None:
            obj["holdout"] = {"rows": self.holdout.rows, "episodes": self.holdout_episodes,
                              **self.holdout.as_json()}
        return obj


def _first_candidate_hole(f: n.AspFile) -> n.Hole | None:
    """The first hole filled by choosing among candidates (a feature, a predicate: not a threshold)."""
    return next((h for h in f.all_holes() if kind_of(h.kind).role is not Role.THRESHOLD), None)


def _degenerate(checked: Checked, demos: Demos, diags: Diagnostics, sketch_name: str) -> bool:
    """E500 before searching when the rows cannot tell features apart: one row,
    or rows that all have the same state. Located at the first ``?e``/``?b``."""
    import numpy as np

    hole = _first_candidate_hole(checked.file)
    if hole is None or demos.n == 0:
        return False
    cols = [v.reshape(demos.n, -1).astype(np.float64) for v in demos.inputs.values()]
    states = np.unique(np.concatenate(cols, axis=1), axis=0).shape[0] if cols else 1
    if states > 1:
        return False
    what = "1 row" if demos.n == 1 else f"{demos.n} rows, all with the same state"
    diags.add("E500", sketch_name, hole.span, message=(
        f"{hole.text} cannot be chosen from {what}: every candidate {kind_of(hole.kind).candidate} "
        f"takes one value on them, so none tells the demonstrated actions apart; "
        f"record demonstrations in more varied states ({demos.name})"))
    return True


def synthesize(
    checked: Checked,
    demos: Demos,
    diags: Diagnostics,
    *,
    sketch_name: str,
    options: SynthOptions | None = None,
    progress: Progress | Callable[[str], None] | None = None,
    holdout: Demos | None = None,
    output_name: str = "<stdout>",
    unmet_note: Callable[[float], str] | None = None,
    executor: Executor | None = None,
) -> Synthesis | None:
    """Fill every hole of ``checked`` (or write the whole policy) from ``demos``.

    Returns None (with E500 in ``diags``, located) when the sketch cannot
    be completed from these rows. ``holdout``: rows to score the program on
    afterwards. ``unmet_note(training accuracy)``: the first comment line of
    a program below ``options.min_accuracy``. The program is linted (W219).
    ``executor`` (:func:`executor`; None: this process) runs the
    cross-validation folds' searches in parallel: the program is the same.
    ``progress``: a :class:`Progress` (shown as searches done of expected,
    with the current stage, and a bar on a terminal) or a function of the
    stage's text.
    """
    from ldips.synth.run import Options, synthesize as run

    opts = options if options is not None else Options()
    if _degenerate(checked, demos, diags, sketch_name):
        return None
    t0 = time.monotonic()
    try:
        with quiet_numerics():
            result = run(checked, demos, opts, _synthesis_steps(progress), executor)
    except SynthesisError as e:
        diags.add("E500", sketch_name, e.span or _first_branch(checked.file), message=str(e))
        return None
    elapsed = time.monotonic() - t0
    diags.extend(result.diagnostics)
    above = []
    if not result.met and unmet_note is not None:
        above.append(f"# {unmet_note(result.training.measure(opts.balanced))}")
    problems = ""
    if not opts.dim_pruning:
        # checked as written, with the line that says it does not check above it
        problems = _check_errors(result.write([*above, "#"]).program)
        if problems:
            diags.add("W505", output_name, problems=problems)
            above.append("# ldips synth --no-dim-pruning: this program is not dimensionally correct "
                         f"({problems}); ldips check rejects it")
    written = result.write(above, sketch_name=sketch_name, program_name=output_name)
    if not problems:
        lint(written.program, output_name, diags, checked.header)
    held = evaluate(result.program, holdout)[1] if holdout is not None else None
    held_eps = None
    if holdout is not None and holdout.episode is not None:
        import numpy as np

        held_eps = int(len(np.unique(holdout.episode)))
    return Synthesis(result, written, elapsed, held, held_eps, checks=not problems)


# -- unlabeled demonstrations (issue 24) -------------------------------------------------
def wants_em(asp: SourceFile, csv: SourceFile) -> bool:
    """``ldips synth`` learns with EM: the `.asp` file checks, has an observation model
    (``observe``/``motor`` lines) and the CSV has no ``next`` column."""
    from ldips.unlabeled.em import is_unlabeled

    checked = check_source(asp, Diagnostics())
    return checked is not None and is_unlabeled(checked, csv)


def check_demos(checked: Checked, csv: SourceFile, diags: Diagnostics, asp_name: str) -> bool:
    """Read ``csv`` against ``checked``'s header as ``ldips synth`` would: labelled, or
    unlabeled with the observation model (its command columns, actions it can tell apart).
    False (errors in ``diags``) when it cannot be read."""
    from ldips.unlabeled.em import is_unlabeled, read_unlabeled

    if is_unlabeled(checked, csv):
        return read_unlabeled(checked, csv, diags, asp_name) is not None
    return load_demos(csv, checked.header, diags)[0] is not None


@dataclass(frozen=True)
class LearnedUnlabeled:
    """What :func:`learn_unlabeled` found: EM's run (its best synthesis as ``learned.synthesis``) and the data."""

    learned: Learned[Synthesis]
    data: Unlabeled

    @property
    def synthesis(self) -> Synthesis:
        return self.learned.synthesis

    def labels_csv(self) -> str:
        from ldips.unlabeled.em import labels_csv

        return labels_csv(self.learned, self.data)

    def as_json(self) -> dict[str, object]:
        return {**self.synthesis.as_json(), "em": self.learned.as_json()}


def learn_unlabeled(asp: SourceFile, csv: SourceFile, diags: Diagnostics, *, options: SynthOptions | None = None,
                    iterations: int = 10, init: str = "smoothed", decode: str = "posterior",
                    progress: Progress | Callable[[str], None] | None = None, output_name: str = "<stdout>",
                    unmet_note: Callable[[float], str] | None = None,
                    executor: Executor | None = None, initial: SourceFile | None = None,
                    on_read: Callable[[Unlabeled], None] | None = None) -> LearnedUnlabeled | None:
    """Synthesize from demonstrations without action labels (:mod:`ldips.unlabeled`): EM
    over the header's observation model, each M-step :func:`synthesize` on the inferred
    labels. None (errors in ``diags``: a missing or mis-unitted command column, actions
    the commands cannot tell apart, an initial program with holes or not over the sketch's
    actions and inputs, an M-step's errors) when it cannot. ``initial``: a program whose
    E-step gives the first labels; ``on_read``: called with the data before EM runs (a
    check of options against it raises there, before any work)."""
    from ldips.unlabeled.em import fits_sketch, learn, read_unlabeled

    checked = check_source(asp, diags)
    if checked is None:
        return None
    start: n.Policy | None = None
    if initial is not None:
        first = check_source(initial, diags)
        if first is None or not require_program(first, initial.name, diags) \
                or not fits_sketch(first, checked, initial.name, diags):
            return None
        start = first.file.policy
    data = read_unlabeled(checked, csv, diags, asp.name)
    if data is None:
        return None
    if on_read is not None:
        on_read(data)

    def m_step(demos: Demos, step_diags: Diagnostics) -> tuple[n.AspFile, Synthesis] | None:
        done = synthesize(checked, demos, step_diags, sketch_name=asp.name, options=options, progress=progress,
                          output_name=output_name, unmet_note=unmet_note, executor=executor)
        return None if done is None else (done.result.program, done)

    learned = learn(data, m_step, diags, iterations=iterations, init=init, decode=decode, initial=start)
    return None if learned is None else LearnedUnlabeled(learned, data)


def _check_errors(program: n.AspFile) -> str:
    """The errors ``ldips check`` finds in a written program (its tree, at its places
    in the text), as one line ("" when it checks)."""
    diags = Diagnostics()
    check(program, "<program>", diags)
    errors = diags.errors
    if not errors:
        return ""
    first = errors[0]
    more = f" and {len(errors) - 1} more" if len(errors) > 1 else ""
    return f"{first.code} at {first.span.line}:{first.span.column}: {first.message}{more}"


def _synthesis_steps(progress: Progress | Callable[[str], None] | None) -> OnStep | None:
    """The synthesis's progress callback (of an :class:`ldips.synth.budget.Step`) drawing on ``progress``."""
    if progress is None:
        return None
    if isinstance(progress, Progress):
        p = progress

        def draw(step: Step) -> None:
            p.unit, p.total, p.done = "searches", step.total or None, step.done
            text = step.text
            if p.tty and step.total:  # a bar on a terminal; plain lines (logs) say the fraction only
                filled = min(20, 20 * step.done // step.total)
                text = f"[{'#' * filled}{'.' * (20 - filled)}] {text}"
            p.note(text)

        return draw
    plain = progress
    return lambda step: plain(step.text)


def _first_branch(f: n.AspFile) -> Span:
    """Where an E500 about no hole in particular is reported: the first branch, else nowhere."""
    if f.policy is not None and f.policy.branches:
        return f.policy.branches[0].span
    return Span(0, 0, 0, 0)


# -- repair ---------------------------------------------------------------------------------
@dataclass(frozen=True)
class Repaired:
    """A repaired program: the repair (:class:`ldips.repair.fit.Repair`), the text to
    write (marked when below ``min_accuracy``) and the repaired program checked
    against the same header (a policy for :func:`policy_for_task`)."""

    result: Repair
    text: str
    checked: Checked
    #: The first line of ``text`` when it is the below-accuracy marker (else "").
    marker: str = ""
    #: the repaired program reaches ``min_accuracy`` on the corrections
    met: bool = True

    @property
    def units(self) -> tuple[str, ...]:
        """One per change, in the order of ``result.changes``: the unit of the compared feature."""
        return tuple(c.unit for c in self.result.changes)

    def change_lines(self, program_name: str) -> list[str]:
        """The report: accuracy before and after, each moved threshold with its
        unit and place (``attacker.asp:12:31 dist(p_r, p_b) < 0.3 m -> 0.15 m``),
        each grown condition, the notes."""
        from ldips.repair.fit import report_lines

        return report_lines(self.result, program_name)

    def as_json(self) -> dict[str, object]:
        obj = dict(self.result.as_json())
        obj["program"] = self.text
        return obj


def repair(checked: Checked, demos: Demos, *, only: Sequence[str] | None = None, max_change: float | None = None,
           extend: bool = False, min_gain: float | None = None, depth: int = 2, extend_timeout_s: float = 120.0,
           balanced: bool = False, timeout_ms: int = 30_000, program_name: str = "<program>",
           unmet_note: Callable[[float], str] | None = None, min_accuracy: float = 0.0) -> Repaired:
    """Repair ``checked`` (a program parsed from text) to agree with the corrections
    ``demos`` (:func:`ldips.repair.fit.repair`): move its thresholds — those ``only``
    names (a compared feature, a comparison, or ``LINE:COL``), each by at most
    ``max_change`` of its value — and, with ``extend``, grow a branch's
    condition by one conjunct or disjunct where that decides at least
    ``min_gain`` more rows (and more rows of held-out episodes).

    :class:`UsageError` when ``only`` names no threshold or ``max_change`` is not
    a positive fraction. ``unmet_note(accuracy)``: the first comment line of a
    program below ``min_accuracy``."""
    from ldips.repair.fit import Limits, repair as run

    limits = Limits(only=None if only is None else tuple(only), max_change=max_change, extend=extend,
                    min_gain=min_gain, depth=depth, timeout_s=extend_timeout_s)
    with quiet_numerics():
        result = run(checked, demos, balanced=balanced, timeout_ms=timeout_ms, limits=limits, filename=program_name)
    met = result.after.meets(min_accuracy, balanced)
    text, marker = result.text, ""
    if not met and unmet_note is not None:
        marker = f"# {unmet_note(result.after.measure(balanced))}"
        text = f"{marker}\n{text}"
    return Repaired(result, text, dc_replace(checked, file=result.program, hole_dims={}), marker, met)


def repair_validated(checked: Checked, demos: Demos, task: Task, *, physics: str | None = None, episodes: int = 200,
                     seed: int | None = None, timeout_ms: int = 30_000, program_name: str = "<program>",
                     max_changes: Sequence[float] | None = None, executor: Executor | None = None,
                     workers: int | None = None) -> Validated:
    """Repairs of ``checked`` that agree with the corrections ``demos`` in different ways,
    each played on ``episodes`` *training* problems of ``task`` (seed: the task's training
    seed) in ``physics``; the best kept, never one that plays worse than the program itself
    (:func:`ldips.repair.validate.validate`; ``ldips repair --validate-env``). The rollouts
    run on ``executor``, else on a local pool of ``workers`` (None or 1: this process)."""
    from ldips.infra.executor import make_executor
    from ldips.repair.validate import MAX_CHANGES, validate

    if executor is None and workers is not None and workers > 1:
        with make_executor("local", workers=workers) as pool:
            return repair_validated(checked, demos, task, physics=physics, episodes=episodes, seed=seed,
                                    timeout_ms=timeout_ms, program_name=program_name, max_changes=max_changes,
                                    executor=pool)

    check_physics(task, physics)
    check_simulator(task)
    seed_ = task.train_seed if seed is None else seed

    def play(text: str) -> float:
        diags = Diagnostics()
        candidate = check_source(SourceFile(program_name, text), diags)
        if candidate is None:
            raise UsageError("; ".join(d.message for d in diags.errors))
        policy = policy_for_task(candidate, task)
        return run_task(task, policy, episodes, seed_, physics=physics, executor=executor).rate("success")

    with quiet_numerics():
        return validate(checked, demos, play, timeout_ms=timeout_ms, filename=program_name,
                        max_changes=MAX_CHANGES if max_changes is None else max_changes)


@dataclass(frozen=True)
class TextStyle:
    """What a file stores beyond the text reading it gives: a UTF-8 byte-order
    mark, and CRLF line ends (reading turns them into LF)."""

    bom: bool = False
    crlf: bool = False

    def apply(self, text: str) -> str:
        """``text`` (LF line ends, no mark) stored as the file was."""
        if self.crlf:
            text = text.replace("\n", "\r\n")
        return ("\ufeff" + text) if self.bom else text


def text_style(path: str | Path) -> TextStyle:
    """The style of the file at ``path`` (standard input, or a file that cannot be
    read: plain). CRLF only when every line end of the file is CRLF."""
    if str(path) == STDIO:
        return TextStyle()
    try:
        raw = Path(path).read_bytes()
    except OSError:
        return TextStyle()
    lf = raw.count(b"\n")
    return TextStyle(raw.startswith(b"\xef\xbb\xbf"), lf > 0 and raw.count(b"\r\n") == lf)


def annotate_repair(done: Repaired, checked: Checked | None = None) -> str:
    """The repaired program with a trailing comment on each line where a threshold
    moved (``# dist(p_r, p_b) < 0.3: 0.3 m -> 0.25 m, any value in (0.21 m, 0.29 m)
    keeps these decisions``) or a condition grew. ``checked``: unused, kept for callers."""
    from ldips.repair.fit import annotate

    body = annotate(done.result)
    return f"{done.marker}\n{body}" if done.marker else body


# -- tasks --------------------------------------------------------------------------------
def task_names() -> list[str]:
    """The ``--env`` names, from the task registry."""
    from ldips.envs import REGISTRY

    return list(REGISTRY)


def get_task(name: str) -> Task:
    """The task registered as ``name``: :class:`UsageError` if there is none,
    :class:`MissingExtra` if its module needs a package that is not installed."""
    from ldips import envs

    if name not in envs.REGISTRY:
        raise UsageError(f"unknown task {name!r}; the tasks are {', '.join(envs.REGISTRY)}")
    try:
        return envs.get_task(name)
    except ImportError as e:
        raise _missing(e, f"the {name} task", "sim") from None


@dataclass(frozen=True)
class InputInfo:
    name: str
    kind: str
    unit: str
    doc: str

    def as_json(self) -> dict[str, str]:
        return {"name": self.name, "kind": self.kind, "unit": self.unit, "doc": self.doc}


@dataclass(frozen=True)
class TaskInfo:
    """What ``ldips envs`` shows about a task, read from the task itself (no simulator is imported)."""

    name: str
    doc: str
    actions: tuple[str, ...]
    inputs: tuple[InputInfo, ...]
    standard_episodes: int
    standard_seed: int
    train_seed: int
    physics_profiles: tuple[str, ...]
    outcomes: tuple[tuple[str, str], ...]  # (name, what it means)
    header: str  # the .asp header a program for this task is written against
    needs: tuple[str, ...] = ()  # modules its simulation imports (an optional extra)

    def as_json(self) -> dict[str, object]:
        return {
            "name": self.name, "description": self.doc, "actions": list(self.actions),
            "inputs": [i.as_json() for i in self.inputs],
            "standard_test_set": {"episodes": self.standard_episodes, "seed": self.standard_seed},
            "train_seed": self.train_seed, "physics_profiles": list(self.physics_profiles),
            "outcomes": [{"name": k, "meaning": v} for k, v in self.outcomes], "header": self.header,
            "needs": list(self.needs),
        }


def describe_task(task: Task) -> TaskInfo:
    import re

    doc = [re.sub(r"\s*\(``[^`]*``\)", "", ln).replace("``", "`") for ln in (type(task).__doc__ or "").strip().splitlines()]
    docs = task.outcome_docs
    names = tuple(task.outcomes or docs)
    return TaskInfo(
        name=task.name, doc=doc[0] if doc else "", actions=tuple(task.actions),
        inputs=tuple(InputInfo(s.name, s.kind, s.unit, s.doc) for s in task.inputs),
        standard_episodes=task.standard_episodes, standard_seed=task.standard_seed, train_seed=task.train_seed,
        physics_profiles=tuple(task.physics_profiles),
        outcomes=tuple((k, docs.get(k, "")) for k in names),
        header=task.header_text(), needs=tuple(task.requires),
    )


def describe_tasks(names: Sequence[str] | None = None) -> list[TaskInfo]:
    """Every registered task (or those named), described."""
    return [describe_task(get_task(name)) for name in (names or task_names())]


def fit_to_task(checked: Checked, task: Task, filename: str, diags: Diagnostics) -> bool:
    """Does the program speak the task's language? Same actions; every input the
    program declares must be one the task provides, with the same kind and unit."""
    ok = True
    f = checked.file
    actions_decl = next((d for d in f.decls if isinstance(d, n.ActionsDecl)), None)
    span = actions_decl.span if actions_decl else Span(1, 1, 1, 2)
    if set(checked.header.actions) != set(task.actions):
        diags.add("E600", filename, span, message=(
            f"the {task.name} task's actions are {', '.join(task.actions)}; "
            f"the program declares {', '.join(checked.header.actions)}"))
        ok = False
    provided = {spec.name: spec for spec in task.inputs}
    for d in f.inputs:
        spec = provided.get(d.name)
        if spec is None:
            diags.add("E600", filename, d.name_span, message=(
                f"the {task.name} task provides no input {d.name!r}; it provides {', '.join(provided)}"))
            ok = False
            continue
        want = dict(task_header(task).inputs)[d.name]
        have = checked.header.input_types[d.name]
        if want != have:
            diags.add("E600", filename, d.span, message=(
                f"input {d.name!r} is `{spec.kind}{' ' + spec.unit if spec.unit else ''}` in the {task.name} task"))
            ok = False
    return ok


def task_header(task: Task) -> Header:
    """The typed header of a task's inputs and actions."""
    inputs = tuple((spec.name, type_of_kind(spec.kind, parse_unit(spec.unit) if spec.kind != "bool" else None))
                   for spec in task.inputs)
    return Header(tuple(task.actions), inputs)


def policy_for_task(program: str | Path | Checked, task: Task, diags: Diagnostics | None = None) -> ProgramPolicy:
    """A picklable batch policy running ``program`` on ``task``.

    Raises :class:`ProgramError` (a ValueError, with the diagnostics' messages) when
    the program is not valid or does not fit the task; ``diags`` collects them too.
    """
    own = diags if diags is not None else Diagnostics()
    if isinstance(program, Checked):
        checked, name = program, "<program>"
    else:
        name = str(program)
        loaded = load_program(program, own)
        if loaded is None:
            raise ProgramError("; ".join(f"{d.file}:{d.span}: {d.message}" for d in own.errors))
        checked = loaded
    if not fit_to_task(checked, task, name, own):
        raise ProgramError("; ".join(f"{d.file}:{d.span}: {d.message}" for d in own.errors))
    from ldips.lang.interp import ProgramPolicy

    assert checked.file.policy is not None
    return ProgramPolicy(checked.file.policy, checked.header.actions, tuple(task.actions))


def program_for_task(source: SourceFile, task: Task, diags: Diagnostics) -> ProgramPolicy | None:
    """The program in ``source`` as ``task``'s policy; None with diagnostics when
    it has errors, has holes or does not fit the task."""
    checked = check_source(source, diags)
    if checked is None or not require_program(checked, source.name, diags):
        return None
    if not fit_to_task(checked, task, source.name, diags):
        return None
    from ldips.lang.interp import ProgramPolicy

    assert checked.file.policy is not None
    return ProgramPolicy(checked.file.policy, checked.header.actions, tuple(task.actions))


def check_range(name: str, value: object, low: float | None = None, high: float | None = None, *,
                whole: bool = False) -> None:
    """:class:`UsageError` naming ``name`` unless ``value`` is a number (``whole``: an
    integer) in ``low``..``high`` (None: unbounded)."""
    if isinstance(value, bool) or not isinstance(value, int if whole else int | float):
        bad = True
    else:
        bad = value != value or (low is not None and value < low) or (high is not None and value > high)
    if bad:
        what = "an integer" if whole else "a number"
        lo, hi = ("" if low is None else f"{low:g}"), ("" if high is None else f"{high:g}")
        span = "" if low is None and high is None else \
            f" at least {lo}" if high is None else f" at most {hi}" if low is None else f" in {lo}..{hi}"
        raise UsageError(f"{name} {value!r}: must be {what}{span}")


def check_seed(seed: int | None, name: str = "--seed") -> None:
    """:class:`UsageError` naming ``name`` unless ``seed`` is None or a non-negative integer
    (numpy's generators take no negative seed)."""
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
        raise UsageError(f"{name} {seed!r}: a seed is a non-negative integer")


def check_physics(task: Task, physics: str | None) -> None:
    if physics is not None and physics not in task.physics_profiles:
        raise UsageError(f"--physics {physics}: {task.name} has the profiles {', '.join(task.physics_profiles)}")


def _simulating(needed_for: str) -> Callable[[ImportError], MissingExtra]:
    return lambda e: _missing(e, needed_for, "sim")


def run_task(task: Task, policy: Policy, episodes: int | None = None, seed: int | None = None, *,
             executor: Executor | None = None, physics: str | None = None,
             progress: Progress | None = None) -> RunResult:
    """Run ``policy`` on ``episodes`` problems of ``seed`` (default: the task's
    standard test set) on ``executor`` (None: this process) under ``physics``.
    :class:`MissingExtra` when the simulator needs a package that is not installed."""
    check_physics(task, physics)
    check_seed(seed)
    n_eps = task.standard_episodes if episodes is None else episodes
    seed_ = task.standard_seed if seed is None else seed
    try:
        with quiet_numerics():
            return task.run(policy, n_eps, seed_, executor=executor, physics=physics, progress=progress)
    except ImportError as e:
        raise _missing(e, f"the {task.name} task", "sim") from None


def run_json(result: RunResult, program: str) -> dict[str, object]:
    """``ldips run --format json``'s object (without ``ok``): :meth:`ldips.library.RunResult.as_json`."""
    from ldips.library import RunResult as Run

    return Run.of(result, program).as_json()


def check_simulator(task: Task) -> None:
    """The packages the task's simulation imports, or :class:`MissingExtra` (before any episode runs)."""
    from ldips.infra.extras import require

    require(task.requires, f"the {task.name} task")


def executor(kind: str = "local", workers: int | None = None, address: str | None = None) -> Executor:
    """Who runs the episodes or searches (``--executor``, ``--workers``, ``--address``): a context
    manager (:func:`ldips.infra.executor.make_executor`). :class:`UsageError` when Ray
    cannot be started or reached, :class:`MissingExtra` when it is not installed."""
    from ldips.infra.executor import make_executor

    if address is not None and kind != "ray":
        raise UsageError("--address is for --executor ray")
    try:
        return make_executor(kind, workers=workers, address=address)
    except ImportError as e:
        raise _missing(e, "--executor ray", "ray") from None


def check_drawing(task: Task, option: str, gif: bool = False) -> None:
    """Refuse ``--render``/``--heatmap`` before any episode runs when the packages
    that draw are missing (:class:`MissingExtra`): what the task draws with
    (:attr:`Task.draws_with`), Pillow for an animation, the simulator's own."""
    from ldips.infra.extras import require

    animation = ("PIL",) if gif and "PIL" not in task.draws_with else ()
    require(task.draws_with + animation + task.requires, option)


def render(task: Task, policy: Policy, seed: int | None, output: Output, *, physics: str | None = None,
           episode: int = 0) -> None:
    """Draw problem ``episode`` of ``seed`` to ``output`` (.gif or .png), atomically."""
    seed_ = task.standard_seed if seed is None else seed
    try:
        with atomic_output(output) as tmp, quiet_numerics():
            task.render(policy, seed_, tmp, physics=physics, episode=episode)
    except ImportError as e:
        raise _missing(e, "--render", "sim") from None


#: ``--render-episode``'s named choices, each the first episode of the run that ended so.
RENDER_CHOICES = ("first-failure", "first-success")


def render_choice(text: str, episodes: int) -> int | str:
    """``--render-episode``: an episode number ``0 .. episodes-1`` or one of :data:`RENDER_CHOICES`
    (:class:`UsageError` otherwise), checked before any episode runs."""
    if text in RENDER_CHOICES:
        return text
    try:
        number = int(text)
    except ValueError:
        raise UsageError(f"--render-episode: {text!r} is neither an episode number nor one of "
                         f"{', '.join(RENDER_CHOICES)}") from None
    if not 0 <= number < episodes:
        raise UsageError(f"--render-episode {number}: the run has episodes 0 to {episodes - 1:,}")
    return number


def episode_to_render(choice: int | str, result: RunResult) -> int:
    """The episode ``choice`` (:func:`render_choice`) names in ``result``; :class:`UsageError`
    when the run has none (no failure for ``first-failure``, no success for ``first-success``)."""
    if isinstance(choice, int):
        return choice
    failures = [i for k, i in result.first.items() if k != "success"]
    found = min(failures, default=None) if choice == "first-failure" else result.first.get("success")
    if found is None:
        none = "failed" if choice == "first-failure" else "succeeded"
        raise UsageError(f"--render-episode {choice}: none of the {result.episodes:,} episodes {none}; nothing drawn")
    return found


def check_heatmap(task: Task) -> None:
    """:class:`UsageError` unless the task draws heatmaps (:attr:`Capability.HEATMAP`)."""
    from ldips.envs.base import Capability

    if Capability.HEATMAP not in task.capabilities:
        able = [name for name in task_names() if Capability.HEATMAP in get_task(name).capabilities]
        raise UsageError(f"--heatmap is for {' and '.join(able)}, not {task.name}")


def heatmap(task: Task, policy: Policy, output: Output, *, episodes: int | None = None, seed: int | None = None,
            executor: Executor | None = None, physics: str | None = None,
            progress: Progress | None = None) -> np.ndarray:
    """The success rate over start positions of ``episodes`` problems of ``seed``
    (default: the standard test set), drawn to ``output`` atomically."""
    check_heatmap(task)
    try:
        with atomic_output(output) as tmp, quiet_numerics():
            return task.heatmap(policy, tmp, episodes=episodes, seed=seed, executor=executor, physics=physics,
                                progress=progress)
    except ImportError as e:
        raise _missing(e, "--heatmap", "sim") from None


def demonstrator(task: Task, policy: Any, spec: str) -> Any:
    """``policy`` demonstrated by a human-like demonstrator on ``task``
    (``--demonstrator NAME[:key=value,...]``, :mod:`ldips.envs.demonstrators`):
    a policy that records the true state and the demonstrator's actions.
    :class:`UsageError` for an unknown profile or parameters that do not fit the task."""
    from ldips.envs.demonstrators import demonstrator as make

    try:
        return make(task, policy, spec)
    except ValueError as e:
        raise UsageError(f"--demonstrator {spec}: {e}") from None


def supports_oracle(task: Task) -> TypeGuard[SoccerTask]:
    """The task records corrections (:attr:`Capability.CORRECTIONS`) with the soccer
    look-ahead, whose settings (``oracle=``) the reproduction passes."""
    from ldips.envs.base import Capability
    from ldips.envs.soccer.task import SoccerTask

    return Capability.CORRECTIONS in task.capabilities and isinstance(task, SoccerTask)


@dataclass(frozen=True)
class Recording:
    """Recorded demonstrations: the CSV text and how much it holds."""

    csv: str
    episodes: int
    rows: int
    trajectories: Trajectories = field(repr=False)


def record_demos(task: Task, policy: Policy, episodes: int, seed: int | None = None, *, oracle: bool = False,
                 executor: Executor | None = None, physics: str | None = None,
                 progress: Progress | None = None) -> Recording:
    """Every decision of ``episodes`` training problems (default seed: the task's
    training seed, apart from the test set) as demonstration CSV text, the
    episodes spread over ``executor`` (None: this process).

    With ``oracle`` the rows are *corrections*: the states ``policy`` visits,
    each labelled with the action a look-ahead in the simulator (of
    ``physics``) finds best (tasks with :attr:`Capability.CORRECTIONS`; the
    same rows however the episodes are spread)."""
    from ldips.data.demos import to_csv
    from ldips.envs.base import Capability, StatefulPolicy

    check_physics(task, physics)
    check_seed(seed)
    seed_ = task.train_seed if seed is None else seed
    if oracle and Capability.CORRECTIONS not in task.capabilities:
        raise UsageError(f"--oracle: {task.name} has no corrections oracle (the soccer tasks have)")
    try:
        with quiet_numerics():
            if oracle:
                if isinstance(policy, StatefulPolicy):
                    raise UsageError("--oracle corrects a program; this policy has per-episode memory")
                traj = task.record_corrections(policy, episodes, seed_, physics=physics, progress=progress,
                                               executor=executor)
            else:
                traj = task.record(policy, episodes, seed_, executor=executor, physics=physics, progress=progress)
    except ImportError as e:
        raise _missing(e, f"the {task.name} task", "sim") from None
    text = to_csv(task_header(task), traj.start, traj.next, traj.inputs, traj.episode, traj.t)
    return Recording(text, episodes, int(traj.start.shape[0]), traj)


# -- import ---------------------------------------------------------------------------------
def import_formats() -> tuple[ImportFormat, ...]:
    """The formats ``ldips import`` reads (:data:`ldips.data.importers.FORMATS`)."""
    from ldips.data.importers import FORMATS

    return FORMATS


def import_demos(name: str, recordings: Sequence[SourceFile] | Sequence[str],
                 extras: Mapping[str, SourceFile | None], diags: Diagnostics,
                 progress: Callable[[int], None] | None = None) -> Imported | None:
    """Recordings of format ``name`` (one episode per file: read text, or the paths of a
    binary format's) and its extra inputs as a header and demonstrations; None with
    the errors in ``diags``. ``progress(k)``: k more units read (the format's)."""
    from ldips.data.importers import BY_NAME

    with quiet_numerics():
        return BY_NAME[name].importer()(recordings, extras, diags, progress)


# -- verify ---------------------------------------------------------------------------------
def assertion_sources(texts: Sequence[str]) -> list[SourceFile]:
    """Each ``--assert`` text as the one-line source ``assert TEXT`` named ``--assert N``."""
    return [SourceFile(f"--assert {i}", f"assert {text}\n") for i, text in enumerate(texts, start=1)]


def parse_properties(checked: Checked, sources: Sequence[SourceFile], diags: Diagnostics,
                     filename: str) -> list[Property] | None:
    """The program's ``assert`` lines and those of ``sources`` (:func:`assertion_sources`),
    checked against its header (:class:`ldips.verify.check.Property`); None when a
    source has errors (in ``diags``)."""
    from ldips.lang.checker import check_assertions
    from ldips.lang.scaled import assertion_si
    from ldips.verify.check import Property, properties_of

    props = list(properties_of(checked, filename))
    ok = True
    for src in sources:
        tree = parse(src, diags)
        if tree is not None and (len(tree.decls) != 1 or not tree.assertions):
            diags.add("E220", src.name, Span(1, 1, 1, 2),
                      message="--assert takes one property: CONDITION or CONDITION => CONDITION")
            tree = None
        if tree is None or not check_assertions(tree.assertions, checked.header, src.name, diags):
            ok = False
            continue
        written = tree.assertions[0]
        props.append(Property(src.name, assertion_si(written, checked.header), src.name, written))
    return props if ok else None


def verify(checked: Checked, properties: Sequence[Property], *, ranges_from: Demos | None = None,
           widen: float = 0.0, checks: Sequence[str] | None = None, timeout_s: float = 10.0) -> VerifyReport:
    """Prove ``properties`` of the program, find its dead branches and which actions can
    follow which, over every state of its input domain (the header's ``in [lo, hi]``
    ranges, then the observed bounds of ``ranges_from`` widened by ``widen``):
    :class:`ldips.verify.check.Report`."""
    from ldips.verify.check import CHECKS, verify as run
    from ldips.verify.domain import domain_of

    domain = domain_of(checked, ranges_from, widen)
    with quiet_numerics():
        return run(checked, domain, properties, checks=tuple(checks or CHECKS), timeout_ms=int(timeout_s * 1000))


def verify_text(report: VerifyReport, checked: Checked, program: str, *, witnesses: bool = False) -> str:
    from ldips.verify.check import render_text

    return render_text(report, checked, program, witnesses=witnesses)


def verify_json(report: VerifyReport, checked: Checked) -> dict[str, object]:
    from ldips.verify.check import report_json

    return report_json(report, checked)


def verify_states_csv(report: VerifyReport, checked: Checked) -> str:
    """Every state the report found (counterexamples and witnesses) as demonstration
    rows, ``episode`` numbering the answers from 1; ``ldips eval`` scores it 1.0."""
    from ldips.verify.check import states_csv

    numbered = [(i, a.state) for i, a in enumerate(report.answers, start=1) if a.state is not None]
    return states_csv(checked.header, [s for _, s in numbered], [i for i, _ in numbered])


# -- export ---------------------------------------------------------------------------------
EXPORT_LANGUAGES = ("python", "cpp")


def export_program(checked: Checked, source: SourceFile, language: str, *, demos: Demos | None = None,
                   namespace: str | None = None) -> str:
    """The program as one self-contained ``language`` file (``python``: a module;
    ``cpp``: a C++17 header in ``namespace``, default from the file name), with
    its source and its thresholds (with their intervals on ``demos``) in the
    header comment (:mod:`ldips.export`)."""
    from ldips.export import cpp, python
    from ldips.export.common import prepare

    types = checked.header.input_types
    if language == "python":
        return python.render(prepare(checked, source.name, source.text, python.RESERVED, demos), types)
    if language == "cpp":
        ns = namespace or cpp.namespace_for(source.name)
        return cpp.render(prepare(checked, source.name, source.text, cpp.RESERVED, demos), types, ns)
    raise UsageError(f"--lang {language}: the languages are {', '.join(EXPORT_LANGUAGES)}")


# -- gymnasium ------------------------------------------------------------------------------
def gym_ids() -> dict[str, str]:
    """The gymnasium ids ldips registers, each with the ``--env`` name of its task."""
    from ldips.envs.gym import ENV_IDS

    return dict(ENV_IDS)


def load_policy(program: str | Path, actions: Sequence[str] | None = None) -> GymPolicy:
    """A program as the policy of a gymnasium environment (``ldips.Policy.load``):
    ``policy(observation) -> action`` in the order ``actions`` (default: the program's)."""
    from ldips.envs.gym.policy import Policy

    return Policy.load(program, actions)
