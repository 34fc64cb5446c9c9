"""The library entry points: the stages composed, with no printing and no exits.

This module is the command line's only door into ldips (``ldips.cli``
imports nothing else but the diagnostics and exit statuses): reading and
checking files, demonstrations, scoring, synthesis, repair, explanation,
the simulated tasks, recording demonstrations, importing pips files, and
writing outputs.

Takes: paths (or text) of `.asp` files and demonstration CSVs, and a
:class:`Diagnostics` collector.
Returns: checked files, demonstration tables, scores, programs with their
thresholds, task results; or ``None`` with the reasons in the collector.
Requests that cannot be carried out raise, each with a one-line message
the CLI prints as it is (exit status 2): :class:`UnreadableFile` (an input),
:class:`OutputError` (an output), :class:`BadRequest` (an option that does
not fit the input: an unknown task, a hold-out larger than the data) and
:class:`MissingExtra` (an optional package is not installed).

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
from ldips.lang.dims import parse_unit
from ldips.infra.extras import MissingExtra, as_missing_extra
from ldips.infra.files import STDIO, Output, OutputError, atomic_output, check_output, distinct, write_text
from ldips.lang.header import Header
from ldips.lang.parser import parse
from ldips.infra.progress import Progress
from ldips.lang.source import STDIN_NAME, SourceFile, Span
from ldips.lang.thresholds import Threshold, annotate
from ldips.lang.types import type_of_kind

if TYPE_CHECKING:  # numpy-backed stages load on first use: `ldips check` of a file needs none
    import numpy as np

    from ldips.data.demos import Demos
    from ldips.envs.base import RunResult, Task, Trajectories
    from ldips.envs.soccer.task import SoccerTask
    from ldips.data.explain import Explanation
    from ldips.lang.interp import ProgramPolicy
    from ldips.data.importers.pips import PipsImport
    from ldips.repair.fit import Repair
    from ldips.data.score import Score
    from ldips.synth.run import Options as SynthOptions, Result as SynthResult

__all__ = [
    "BadRequest", "MissingExtra", "Output", "OutputError", "Progress", "SourceFile", "Threshold", "UnreadableFile",
    "STDIO", "annotate", "atomic_output", "check_output", "distinct", "write_text",
]


class UnreadableFile(Exception):
    """A file that does not exist or cannot be decoded as text."""


class BadRequest(Exception):
    """An option or argument that does not fit the input (an unknown task, a
    hold-out of every episode, an unknown physics profile)."""


@contextmanager
def quiet_numerics() -> Iterator[None]:
    """No numpy floating-point warnings inside (see the module docstring)."""
    import numpy as np

    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        yield


# -- reading ------------------------------------------------------------------------------
def read_source(path: str | Path) -> SourceFile:
    """A file's text (``-``: standard input), or :class:`UnreadableFile`."""
    try:
        return SourceFile.read(path)
    except FileNotFoundError:
        raise UnreadableFile(f"{path}: no such file") from None
    except IsADirectoryError:
        raise UnreadableFile(f"{path}: is a directory, not a file") from None
    except UnicodeDecodeError as e:
        name = STDIN_NAME if str(path) == STDIO else path
        raise UnreadableFile(f"{name}: not a UTF-8 text file ({e.reason} at byte {e.start})") from None
    except OSError as e:
        raise UnreadableFile(f"{path}: {e.strerror or e}") from None


def read_sources(*paths: str | None) -> list[SourceFile | None]:
    """Several inputs at once; at most one of them may be ``-`` (standard input is read once)."""
    if sum(p == STDIO for p in paths) > 1:
        raise BadRequest("only one input can be read from standard input (-)")
    return [None if p is None else read_source(p) for p in paths]


def check_source(source: SourceFile, diags: Diagnostics) -> Checked | None:
    """Parse and check one `.asp` text; programs are also linted (W219)."""
    tree = parse(source, diags)
    if tree is None:
        return None
    checked = check(tree, source.name, diags)
    if checked is not None and checked.file.is_program:
        lint(checked.file, source.name, diags, checked.header)
    return checked


def lint(program: n.AspFile, filename: str, diags: Diagnostics, header: Header) -> None:
    """Warnings about a hole-free program that checks: comparisons that no state
    can make true or false (W219: ``dist(p_r, p_b) < -4``)."""
    from ldips.lang.ranges import lint_policy

    if program.policy is not None:
        lint_policy(program.policy, filename, diags, header.input_types)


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

    with quiet_numerics():
        return load(source, header, diags)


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
    :class:`BadRequest` when nothing would be left to train on."""
    from ldips.data.demos import split_holdout as split

    try:
        return split(demos, fraction=fraction, episodes=episodes, seed=seed)
    except ValueError as e:
        raise BadRequest(str(e)) from None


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

    try:
        import matplotlib  # noqa: F401
    except ImportError as e:
        raise _missing(e, "explain --plot", "sim") from None
    with atomic_output(output) as tmp:
        plot(explanation, tmp)


def _missing(e: ImportError, needed_for: str, extra: str) -> MissingExtra:
    found = as_missing_extra(e, needed_for)
    return found if isinstance(found, MissingExtra) else MissingExtra(e.name or str(e), extra, needed_for)


# -- synthesis ------------------------------------------------------------------------------
def synth_options(**options: Any) -> SynthOptions:
    """:class:`ldips.synth.run.Options` from keyword options (every field of it
    passes through, so options added to synthesis need no change here)."""
    from ldips.synth.run import Options

    return Options(**options)


@dataclass(frozen=True)
class BranchRow:
    """One branch report of a synthesis with what filled it: ``?e``/``?b`` fills
    (``?e@11:6 = norm(v_b)``) and its thresholds."""

    report: Any  # ldips.synth.run.BranchReport
    fills: tuple[str, ...]
    thresholds: tuple[Threshold, ...]


@dataclass(frozen=True)
class Synthesis:
    """A synthesized program, with what the CLI shows about it."""

    result: SynthResult
    text: str  # the program as written (marked when below --min-accuracy)
    thresholds: tuple[Threshold, ...]
    seconds: float  # wall time of the synthesis
    holdout: Score | None = None
    holdout_episodes: int | None = None
    sketch: n.AspFile | None = None
    #: ``ldips check`` accepts the written program (only --no-dim-pruning can write one it rejects)
    checks: bool = True

    def branch_rows(self) -> tuple[list[BranchRow], list[Threshold]]:
        """Each branch report with its fills and thresholds, and the thresholds of no report."""
        rows, used = [], set()
        for report in self.result.branches:
            at = _report_branch(report, self.result.program)
            mine = [i for i, t in enumerate(self.thresholds) if i not in used and (at is None or t.branch == at)]
            used |= set(mine)
            fills = tuple(f"{_hole_place(self.sketch, report, f)} = {f.value}" for f in report.fills
                          if not str(f.hole).startswith("?x"))
            rows.append(BranchRow(report, fills, tuple(self.thresholds[i] for i in mine)))
        return rows, [t for i, t in enumerate(self.thresholds) if i not in used]

    @property
    def met(self) -> bool:
        return bool(self.result.met)

    def breakdown(self) -> dict[str, float]:
        """Wall time in parts that add up to :attr:`seconds` (see :func:`time_breakdown`)."""
        return time_breakdown(self.result.seconds, self.seconds)

    def as_json(self) -> dict[str, object]:
        obj = dict(self.result.as_json())
        obj["program"] = self.text
        obj["thresholds"] = [t.as_json() for t in self.thresholds]
        obj["seconds_total"] = self.seconds
        obj["seconds_breakdown"] = self.breakdown()
        if self.holdout is not None:
            obj["holdout"] = {"rows": self.holdout.rows, "episodes": self.holdout_episodes,
                              **self.holdout.as_json()}
        return obj


def time_breakdown(seconds: Mapping[str, float], total: float) -> dict[str, float]:
    """The synthesis report's stage times as parts of ``total`` that do not overlap
    and add up to it exactly.

    A report whose stage times are already exclusive (they sum to at most the
    total) is kept as it is, with the remainder as ``other``. The nested
    report of the layered synthesis (feature enumeration and threshold
    solving run inside the L2 and L3 searches, whose times include them) is
    split into its leaves, ``enumerate`` and ``L1``, and ``search`` for the
    rest.
    """
    parts = {k: max(float(v), 0.0) for k, v in seconds.items()}
    nested = "enumerate" in parts and set(parts) <= {"enumerate", "L1", "L2", "L3"}  # the layered report
    if not nested:
        spent = sum(parts.values())
        if spent > total > 0:  # measured inside a little longer than outside: shares of the whole
            return {**{k: v * total / spent for k, v in parts.items()}, "other": 0.0}
        return {**parts, "other": max(total - spent, 0.0)}
    enum, l1 = parts.get("enumerate", 0.0), parts.get("L1", 0.0)
    leaves = enum + l1
    if leaves > total > 0:  # clock granularity: never report more than the whole
        enum, l1 = enum * total / leaves, l1 * total / leaves
    return {"enumerate": enum, "L1": l1, "search": max(total - enum - l1, 0.0)}


def _report_branch(report: Any, program: n.AspFile) -> int | None:
    """The program branch a synthesis branch report is about; None: every branch
    (the thresholds solved jointly) or none found."""
    from ldips.lang.pretty import expr as pretty

    if report.start is None:  # a sketch's branch: the report's index is the branch's
        return None if report.action == "(all branches, jointly)" else int(report.index)
    if getattr(report, "branch", None) is not None:  # the report names its program branch
        return int(report.branch)
    if program.policy is None:
        return None
    for i, b in enumerate(program.policy.branches):  # L3: `start == S && PRED: A` (or `start == S: A`)
        c = b.cond
        pred: n.Expr | None = None
        if _is_start(c, report.start):
            pred = n.BoolLit(True)
        elif isinstance(c, n.Logic) and c.op == "&&" and _is_start(c.left, report.start):
            pred = c.right
        if b.action == report.action and pred is not None and pretty(pred) == report.condition:
            return i
    return -1  # no branch: its thresholds are listed apart


def _is_start(e: n.Expr, action: str) -> bool:
    return isinstance(e, n.Compare) and e.op == "==" and isinstance(e.left, n.Start) and \
        isinstance(e.right, n.Name) and e.right.name == action


def _hole_place(sketch: n.AspFile | None, report: Any, fill: Any) -> str:
    """``?e@11:6`` for a filled ?e/?b of a sketch's branch (its place in the sketch)."""
    policy = sketch.policy if sketch is not None else None
    if policy is not None and report.start is None and 0 <= report.index < len(policy.branches):
        for h in n.holes(policy.branches[report.index].cond):
            if h.text == fill.hole:
                return f"{h.text}@{h.span.line}:{h.span.column}"
    return str(fill.hole)


def _first_hole(f: n.AspFile, kinds: str) -> n.Hole | None:
    return next((h for h in f.all_holes() if h.kind in kinds), None)


def _degenerate(checked: Checked, demos: Demos, diags: Diagnostics, sketch_name: str) -> bool:
    """E500 before searching when the rows cannot tell features apart: one row,
    or rows that all have the same state. Located at the first ``?e``/``?b``."""
    import numpy as np

    hole = _first_hole(checked.file, "eb")
    if hole is None or demos.n == 0:
        return False
    cols = [v.reshape(demos.n, -1).astype(np.float64) for v in demos.inputs.values()]
    states = np.unique(np.concatenate(cols, axis=1), axis=0).shape[0] if cols else 1
    if states > 1:
        return False
    what = "1 row" if demos.n == 1 else f"{demos.n} rows, all with the same state"
    diags.add("E500", sketch_name, hole.span, message=(
        f"{hole.text} cannot be chosen from {what}: every candidate {'feature' if hole.kind == 'e' else 'predicate'} "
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
    executor: Any = None,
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
    from ldips.synth.run import Options, SynthesisError, synthesize as run

    opts = options if options is not None else Options()
    if _degenerate(checked, demos, diags, sketch_name):
        return None
    t0 = time.monotonic()
    try:
        with quiet_numerics():
            result = run(checked, demos, opts, _synthesis_steps(progress), executor)
    except SynthesisError as e:
        diags.add("E500", sketch_name, _span_of_hole_named(checked.file, str(e)), message=str(e))
        return None
    elapsed = time.monotonic() - t0
    diags.extend(result.diagnostics)
    text = result.text
    problems = "" if opts.dim_pruning else _check_errors(text)
    if problems:
        diags.add("W505", output_name, problems=problems)
        text = ("# ldips synth --no-dim-pruning: this program is not dimensionally correct "
                f"({problems}); ldips check rejects it\n") + text
    if not result.met and unmet_note is not None:
        got = result.training.balanced_accuracy if opts.balanced else result.training.accuracy
        text = f"# {unmet_note(got)}\n" + text
    written = _reparse(text)
    if written is not None and not problems:
        lint(written, output_name, diags, checked.header)
    found = _thresholds(written, checked, sketch_name, output_name, result, text.count("\n") - result.text.count("\n"))
    held = evaluate(result.program, holdout)[1] if holdout is not None else None
    held_eps = None
    if holdout is not None and holdout.episode is not None:
        import numpy as np

        held_eps = int(len(np.unique(holdout.episode)))
    return Synthesis(result, text, found, elapsed, held, held_eps, checked.file, checks=not problems)


def _check_errors(text: str) -> str:
    """The errors ``ldips check`` finds in a written program, as one line ("" when it checks)."""
    diags = Diagnostics()
    check_source(SourceFile("<program>", text), diags)
    errors = diags.errors
    if not errors:
        return ""
    first = errors[0]
    more = f" and {len(errors) - 1} more" if len(errors) > 1 else ""
    return f"{first.code} at {first.span.line}:{first.span.column}: {first.message}{more}"


def _synthesis_steps(progress: Progress | Callable[[str], None] | None) -> Callable[[Any], None] | None:
    """The synthesis's progress callback (of an :class:`ldips.synth.budget.Step`) drawing on ``progress``."""
    if progress is None:
        return None
    if isinstance(progress, Progress):
        p = progress

        def draw(step: Any) -> None:
            p.unit, p.total, p.done = "searches", step.total or None, step.done
            text = step.text
            if p.tty and step.total:  # a bar on a terminal; plain lines (logs) say the fraction only
                filled = min(20, 20 * step.done // step.total)
                text = f"[{'#' * filled}{'.' * (20 - filled)}] {text}"
            p.note(text)

        return draw
    plain = progress
    return lambda step: plain(step.text)


def _span_of_hole_named(f: n.AspFile, message: str) -> Span:
    """The place of the first hole whose text the message names (``?e``, ``?x_kick``);
    else the first branch; else nothing."""
    import re

    words = set(re.findall(r"\?[xeb](?:_[A-Za-z0-9_]+)?", message))
    for h in f.all_holes():
        if h.text in words:
            return h.span
    if f.policy is not None and f.policy.branches:
        return f.policy.branches[0].span
    return Span(0, 0, 0, 0)


def _reparse(text: str) -> n.AspFile | None:
    diags = Diagnostics()
    return parse(SourceFile("<program>", text), diags)


def _thresholds(written: n.AspFile | None, checked: Checked, sketch_name: str, output_name: str,
                result: SynthResult, offset: int) -> tuple[Threshold, ...]:
    """The written program's thresholds, with units and places; intervals from
    the synthesis report. ``offset``: lines written above the program (the
    below-accuracy marker) that the report's program places do not count.

    A report's branches may carry ``thresholds`` (each with its place in the
    written program and its interval, L3 included); those intervals are used
    by place. Otherwise each filled hole's reported interval is matched to the
    hole (:func:`ldips.lang.thresholds.thresholds`)."""
    from dataclasses import replace

    from ldips.lang.thresholds import Fill, thresholds

    if written is None:
        return ()
    fills = []
    by_place: dict[tuple[int, int], tuple[float, float]] = {}
    for b in result.branches:
        for f in b.fills:
            interval = getattr(f, "interval", None)
            fills.append(Fill(str(getattr(f, "hole", "")), str(getattr(f, "value", "")),
                              None if interval is None else (float(interval[0]), float(interval[1])),
                              getattr(b, "index", None)))
        for t in getattr(b, "thresholds", ()) or ():
            place, interval = getattr(t, "program", None), getattr(t, "interval", None)
            if place is not None and place.line and interval is not None:
                by_place[(place.line + offset, place.column)] = (float(interval[0]), float(interval[1]))
    found = thresholds(written, checked.header.input_types, sketch=checked.file, sketch_name=sketch_name,
                       program_name=output_name, fills=fills, hole_dims=checked.hole_dims)
    return tuple(replace(t, interval=by_place.get((t.program_line, t.program_column), t.interval)) for t in found)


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

    :class:`BadRequest` when ``only`` names no threshold or ``max_change`` is not
    a positive fraction. ``unmet_note(accuracy)``: the first comment line of a
    program below ``min_accuracy``."""
    from ldips.repair.fit import Limits, RepairRequestError, repair as run

    limits = Limits(only=None if only is None else tuple(only), max_change=max_change, extend=extend,
                    min_gain=min_gain, depth=depth, timeout_s=extend_timeout_s)
    try:
        with quiet_numerics():
            result = run(checked, demos, balanced=balanced, timeout_ms=timeout_ms, limits=limits,
                         filename=program_name)
    except RepairRequestError as e:
        raise BadRequest(str(e)) from None
    got = result.after.balanced_accuracy if balanced else result.after.accuracy
    text, marker = result.text, ""
    if got < min_accuracy - 1e-12 and unmet_note is not None:
        marker = f"# {unmet_note(got)}"
        text = f"{marker}\n{text}"
    return Repaired(result, text, dc_replace(checked, file=result.program, hole_dims={}), marker)


def repair_validated(checked: Checked, demos: Demos, task: Task, *, physics: str | None = None, episodes: int = 200,
                     seed: int | None = None, timeout_ms: int = 30_000, program_name: str = "<program>",
                     max_changes: Sequence[float] | None = None, **runner: Any) -> Any:
    """Repairs of ``checked`` that agree with the corrections ``demos`` in different ways,
    each played on ``episodes`` *training* problems of ``task`` (seed: the task's training
    seed) in ``physics``; the best kept, never one that plays worse than the program itself
    (:func:`ldips.repair.validate.validate`; ``ldips repair --validate-env``). ``runner``:
    workers, executor, progress for the rollouts."""
    from ldips.repair.validate import MAX_CHANGES, validate

    check_physics(task, physics)
    check_simulator(task)
    seed_ = task.train_seed if seed is None else seed

    def play(text: str) -> float:
        diags = Diagnostics()
        candidate = check_source(SourceFile(program_name, text), diags)
        if candidate is None:
            raise BadRequest("; ".join(d.message for d in diags.errors))
        policy = policy_for_task(candidate, task)
        return run_task(task, policy, episodes, seed_, physics=physics, **runner).rate("success")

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
    """The task registered as ``name``: :class:`BadRequest` if there is none,
    :class:`MissingExtra` if its module needs a package that is not installed."""
    from ldips import envs

    if name not in envs.REGISTRY:
        raise BadRequest(f"unknown task {name!r}; the tasks are {', '.join(envs.REGISTRY)}")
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
    docs: Mapping[str, str] = getattr(task, "outcome_docs", {}) or {}
    names = tuple(getattr(task, "outcomes", ()) or docs)
    return TaskInfo(
        name=task.name, doc=doc[0] if doc else "", actions=tuple(task.actions),
        inputs=tuple(InputInfo(s.name, s.kind, s.unit, s.doc) for s in task.inputs),
        standard_episodes=task.standard_episodes, standard_seed=task.standard_seed, train_seed=task.train_seed,
        physics_profiles=tuple(task.physics_profiles),
        outcomes=tuple((k, docs.get(k, "")) for k in names),
        header=task.header_text(), needs=tuple(getattr(task, "requires", ()) or ()),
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

    Raises ValueError (with the diagnostics' messages) when the program is not
    valid or does not fit the task; pass ``diags`` to collect them instead.
    """
    own = diags if diags is not None else Diagnostics()
    if isinstance(program, Checked):
        checked, name = program, "<program>"
    else:
        name = str(program)
        loaded = load_program(program, own)
        if loaded is None:
            raise ValueError("; ".join(f"{d.file}:{d.span}: {d.message}" for d in own.errors))
        checked = loaded
    if not fit_to_task(checked, task, name, own):
        raise ValueError("; ".join(f"{d.file}:{d.span}: {d.message}" for d in own.errors))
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


def check_physics(task: Task, physics: str | None) -> None:
    if physics is not None and physics not in task.physics_profiles:
        raise BadRequest(f"--physics {physics}: {task.name} has the profiles {', '.join(task.physics_profiles)}")


def _simulating(needed_for: str) -> Callable[[ImportError], MissingExtra]:
    return lambda e: _missing(e, needed_for, "sim")


def run_task(task: Task, policy: Any, episodes: int | None = None, seed: int | None = None,
             **options: Any) -> RunResult:
    """Run ``policy`` on ``episodes`` problems of ``seed`` (default: the task's
    standard test set). ``options`` pass through to ``Task.run`` (workers,
    executor, physics, progress, ...). :class:`MissingExtra` when the simulator
    needs a package that is not installed."""
    check_physics(task, options.get("physics"))
    n_eps = task.standard_episodes if episodes is None else episodes
    seed_ = task.standard_seed if seed is None else seed
    try:
        with quiet_numerics():
            return task.run(policy, n_eps, seed_, **options)
    except ImportError as e:
        raise _missing(e, f"the {task.name} task", "sim") from None


def check_simulator(task: Task) -> None:
    """The packages the task's simulation imports, or :class:`MissingExtra` (before any episode runs)."""
    from ldips.infra.extras import require

    require(tuple(getattr(task, "requires", ()) or ()), f"the {task.name} task")


def executor(kind: str = "local", workers: int | None = None, address: str | None = None) -> Any:
    """Who runs the episodes or searches (``--executor``, ``--workers``, ``--address``): a context
    manager (:func:`ldips.infra.executor.make_executor`). :class:`BadRequest` when Ray
    cannot be started or reached, :class:`MissingExtra` when it is not installed."""
    from ldips.infra.executor import make_executor  # type: ignore[import-not-found, unused-ignore]

    if address is not None and kind != "ray":
        raise BadRequest("--address is for --executor ray")
    try:
        return make_executor(kind, workers=workers, address=address)
    except ImportError as e:
        raise _missing(e, "--executor ray", "ray") from None
    except (ConnectionError, RuntimeError, ValueError) as e:
        where = f"join the Ray cluster at {address}" if address else "start Ray"
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        raise BadRequest(f"cannot {where}: {first}") from None


def check_drawing(task: Task, option: str, gif: bool = False) -> None:
    """Refuse ``--render``/``--heatmap`` before any episode runs when the packages
    that draw are missing (:class:`MissingExtra`): matplotlib for the soccer
    pictures, Pillow for animations and for highway frames; the simulator's own."""
    from ldips.infra.extras import require

    soccer = task.name.startswith("soccer")
    needed = (("matplotlib",) if soccer else ()) + (("PIL",) if gif or not soccer else ())
    needed += tuple(getattr(task, "requires", ()) or ())
    require(needed, option)


def render(task: Task, policy: Any, seed: int | None, output: Output, **options: Any) -> None:
    """Draw problem 0 of ``seed`` to ``output`` (.gif or .png), atomically."""
    seed_ = task.standard_seed if seed is None else seed
    try:
        with atomic_output(output) as tmp, quiet_numerics():
            task.render(policy, seed_, tmp, **options)
    except ImportError as e:
        raise _missing(e, "--render", "sim") from None


def heatmap(task: Task, policy: Any, output: Output, **options: Any) -> Any:
    """The success rate over ball start positions (soccer-attacker), drawn to
    ``output``; ``options`` (episodes, seed, workers, physics, ...) pass through."""
    draw = getattr(task, "heatmap", None)
    if draw is None:
        raise BadRequest(f"--heatmap is for soccer-attacker, not {task.name}")
    try:
        with atomic_output(output) as tmp, quiet_numerics():
            return draw(policy, tmp, **options)
    except ImportError as e:
        raise _missing(e, "--heatmap", "sim") from None


def has_heatmap(task: Task) -> bool:
    return hasattr(task, "heatmap")


def demonstrator(task: Task, policy: Any, spec: str) -> Any:
    """``policy`` demonstrated by a human-like demonstrator on ``task``
    (``--demonstrator NAME[:key=value,...]``, :mod:`ldips.envs.demonstrators`):
    a policy that records the true state and the demonstrator's actions.
    :class:`BadRequest` for an unknown profile or parameters that do not fit the task."""
    from ldips.envs.demonstrators import demonstrator as make

    try:
        return make(task, policy, spec)
    except ValueError as e:
        raise BadRequest(f"--demonstrator {spec}: {e}") from None


def supports_oracle(task: Task) -> TypeGuard[SoccerTask]:
    """The task can record corrections by look-ahead (``record_demos(oracle=True)``)."""
    return hasattr(task, "record_corrections")


@dataclass(frozen=True)
class Recording:
    """Recorded demonstrations: the CSV text and how much it holds."""

    csv: str
    episodes: int
    rows: int
    trajectories: Trajectories = field(repr=False)


def record_demos(task: Task, policy: Any, episodes: int, seed: int | None = None, *, oracle: bool = False,
                 **options: Any) -> Recording:
    """Every decision of ``episodes`` training problems (default seed: the task's
    training seed, apart from the test set) as demonstration CSV text;
    ``options`` pass through to ``Task.record`` (physics, workers, executor, ...).

    With ``oracle`` the rows are *corrections*: the states ``policy`` visits,
    each labelled with the action a look-ahead in the simulator (of
    ``physics``) finds best (soccer tasks only; the episodes spread over
    ``workers``/``executor`` like a recording, with the same rows)."""
    from ldips.data.demos import to_csv

    check_physics(task, options.get("physics"))
    seed_ = task.train_seed if seed is None else seed
    if oracle and not supports_oracle(task):
        raise BadRequest(f"--oracle: {task.name} has no corrections oracle (the soccer tasks have)")
    try:
        with quiet_numerics():
            if oracle:
                from ldips.envs.base import StatefulPolicy

                if isinstance(policy, StatefulPolicy):
                    raise BadRequest("--oracle corrects a program; this policy has per-episode memory")
                traj = task.record_corrections(  # type: ignore[attr-defined]
                    policy, episodes, seed_, physics=options.get("physics"), progress=options.get("progress"),
                    workers=options.get("workers", 1), executor=options.get("executor"))
            else:
                traj = task.record(policy, episodes, seed_, **options)
    except ImportError as e:
        raise _missing(e, f"the {task.name} task", "sim") from None
    text = to_csv(task_header(task), traj.start, traj.next, traj.inputs, traj.episode, traj.t)
    return Recording(text, episodes, int(traj.start.shape[0]), traj)


# -- pips ---------------------------------------------------------------------------------
def import_pips(sources: list[SourceFile], library: SourceFile | None, diags: Diagnostics) -> PipsImport | None:
    """pips examples (one episode per file) and an optional operator library as
    a header and demonstrations (:func:`ldips.data.importers.pips.import_pips`)."""
    from ldips.data.importers.pips import import_pips as run

    with quiet_numerics():
        return run(sources, library, diags)
