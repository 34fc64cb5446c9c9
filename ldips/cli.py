"""The ``ldips`` command line: a thin click layer over :mod:`ldips.api`.

Takes: command-line arguments.
Returns: exit status 0 (success), 1 (the input has errors; diagnostics were
printed), 2 (usage error, an unreadable input, an output that cannot be
written, a missing optional package), 3 (synthesis or repair did not reach
the requested accuracy; the best program is still written, marked so), 130
(interrupted).

Every command parses its arguments, checks its outputs (before any work,
so finished work is never lost to a missing folder), calls the API and
renders: diagnostics to stderr as ``FILE:LINE:COL: error[CODE]: message``
with the source line and a caret (the first ``--max-errors``, then "and N
more"), or with ``--format json`` one JSON object on stdout — also for
exit-2 errors, ``{"ok": false, "error": ..., "exit_code": 2}``. This module
imports nothing from ldips but :mod:`ldips.api` and the diagnostics and
exit statuses; heavy modules (z3, simulators, matplotlib) load only in the
commands that need them, so ``ldips check`` starts fast.
"""

from __future__ import annotations

import json
import os
import signal
import sys
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import wraps
from typing import Any, NoReturn

import click

from ldips import api
from ldips.lang.diagnostics import (
    DEFAULT_MAX_SHOWN,
    EXIT_CODES_HELP,
    EXIT_ERRORS,
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_UNMET,
    EXIT_USAGE,
    Diagnostics,
    as_json as diagnostics_json,
    render_all,
)

__all__ = ["main", "EXIT_OK", "EXIT_ERRORS", "EXIT_USAGE", "EXIT_UNMET"]

#: Longer source lines are not echoed under a diagnostic (a minified JSON file is one line).
_MAX_ECHO = 200


# -- one invocation's rendering ------------------------------------------------------------
@dataclass
class _Out:
    """Where a command's diagnostics and errors go, and how (text or JSON)."""

    fmt: str = "text"
    max_errors: int = DEFAULT_MAX_SHOWN
    sources: dict[str, api.SourceFile] = field(default_factory=dict)
    diags: Diagnostics = field(default_factory=Diagnostics)

    @property
    def json(self) -> bool:
        return self.fmt == "json"

    def read(self, *paths: str | None) -> list[api.SourceFile | None]:
        """Read inputs (at most one ``-``), remembered for carets."""
        found = api.read_sources(*paths)
        for src in found:
            if src is not None:
                self.sources[src.name] = src
        return found

    def read_one(self, path: str) -> api.SourceFile:
        src = self.read(path)[0]
        assert src is not None
        return src

    def diagnostics_text(self) -> None:
        for line in render_all(self.diags, self.sources, self.max_errors or None, _MAX_ECHO):
            click.echo(line, err=True)

    def emit(self, extra: dict[str, Any] | None = None) -> None:
        """Diagnostics: text to stderr, or (JSON) the object on stdout with ``extra``."""
        if self.json:
            click.echo(json.dumps({**(extra or {}), **diagnostics_json(self.diags, self.max_errors or None)},
                                  indent=2))
        else:
            self.diagnostics_text()

    def errors_exit(self, extra: dict[str, Any] | None = None) -> NoReturn:
        """The input has errors: show them, exit 1."""
        self.emit({"ok": False, **(extra or {})})
        raise _exit(EXIT_ERRORS)


def _exit(code: int) -> click.exceptions.Exit:
    return click.exceptions.Exit(code)


def _fail(message: str, fmt: str, code: int = EXIT_USAGE) -> click.exceptions.Exit:
    """One line (text on stderr, or a JSON object on stdout); the exit to raise."""
    if fmt == "json":
        click.echo(json.dumps({"ok": False, "error": message, "exit_code": code}, indent=2))
    else:
        click.echo(f"ldips: error: {message}", err=True)
    return _exit(code)


#: What a command that ran out of memory can be asked for instead (``run`` streams its
#: episodes, so no count of them is too many).
_MEMORY_ADVICE = {"synth": "lower --memory or --depth", "demos": "record fewer trajectories (-n)"}


def _guarded(fn: Callable[..., None]) -> Callable[..., None]:
    """Turn every request that cannot be carried out (an :class:`ldips.errors.LdipsError`:
    unreadable inputs, unwritable outputs, options that do not fit, missing extras)
    into its exit status and one line, Ctrl-C into 130; never a traceback."""

    @wraps(fn)
    def wrapper(*args: Any, **kwargs: Any) -> None:
        fmt = kwargs.get("fmt", "text")
        try:
            fn(*args, **kwargs)
            sys.stdout.flush()  # a reader that is gone shows here, not at interpreter exit
        except BrokenPipeError:
            # Whoever reads stdout (or stderr) stopped (`| head -1`): stop quietly, as Unix tools do.
            _silence_closed_streams()
            raise _exit(EXIT_OK) from None
        except api.LdipsError as e:
            raise _fail(str(e), fmt, e.exit_status) from None
        except OSError as e:  # the system refused something else (too many open files, ...)
            where = f"{e.filename}: " if e.filename else ""
            raise _fail(f"{where}{e.strerror or e}", fmt) from None
        except KeyboardInterrupt as e:
            if isinstance(e, _Terminated):
                # Unwound: pool workers terminated, temporary files removed. Now end as
                # SIGTERM ends a process, which is what its sender waits for (143 to a shell).
                signal.signal(signal.SIGTERM, signal.SIG_DFL)
                os.kill(os.getpid(), signal.SIGTERM)
                raise _exit(128 + signal.SIGTERM) from None  # where the signal is not fatal
            click.echo("ldips: interrupted", err=True)
            raise _exit(EXIT_INTERRUPTED) from None
        except MemoryError:
            advice = _MEMORY_ADVICE.get(fn.__name__)
            raise _fail("out of memory" + (f" ({advice})" if advice else ""), fmt, EXIT_ERRORS) from None

    return wrapper


def _silence_closed_streams() -> None:
    """Point stdout and stderr at /dev/null, so that Python's flush at exit does not fail
    again on the pipe that was closed (the recipe of Python's signal documentation)."""
    devnull = os.open(os.devnull, os.O_WRONLY)
    for stream in (sys.stdout, sys.stderr):
        try:
            os.dup2(devnull, stream.fileno())
        except (OSError, ValueError):  # not a file (click's test runner): nothing is flushed to a pipe
            pass
    os.close(devnull)


class _Group(click.Group):
    """A group whose commands end their help with the exit statuses, and whose
    usage errors are JSON too when ``--format json`` was asked for."""

    def command(self, *args: Any, **kwargs: Any) -> Any:
        kwargs.setdefault("epilog", EXIT_CODES_HELP)
        return super().command(*args, **kwargs)

    def main(self, args: Sequence[str] | None = None, *rest: Any, **kwargs: Any) -> Any:
        self._argv = list(sys.argv[1:] if args is None else args)
        previous = signal.signal(signal.SIGTERM, _terminated) if _main_thread() else None
        try:
            return super().main(args, *rest, **kwargs)
        finally:
            if previous is not None:
                signal.signal(signal.SIGTERM, previous)

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except click.ClickException as e:
            if not _wants_json(getattr(_root(ctx).command, "_argv", [])):
                raise
            click.echo(json.dumps({"ok": False, "error": e.format_message(), "exit_code": e.exit_code}, indent=2))
            ctx.exit(e.exit_code)


class _Terminated(KeyboardInterrupt):
    """SIGTERM, raised where the main thread is: an interrupt, so that everything that
    cleans up after Ctrl-C (every ``with`` and ``finally`` on the way out, the executors'
    pool termination) does so for it too; the guard then ends the process by the signal."""


def _terminated(signum: int, frame: object) -> None:
    raise _Terminated


def _main_thread() -> bool:
    import threading

    return threading.current_thread() is threading.main_thread()


def _root(ctx: click.Context) -> click.Context:
    while ctx.parent is not None:
        ctx = ctx.parent
    return ctx


def _wants_json(argv: Sequence[str]) -> bool:
    return any(a == "--format=json" or a == "json" and i and argv[i - 1] == "--format" for i, a in enumerate(argv))


@click.group(cls=_Group, context_settings={"help_option_names": ["-h", "--help"]}, epilog=EXIT_CODES_HELP)
@click.version_option(package_name="ldips")
def main() -> None:
    """Learn robot action-selection policies from demonstrations (LDIPS)."""


# -- shared options ---------------------------------------------------------------------------
def FORMAT(fn: Callable[..., Any]) -> Callable[..., Any]:  # noqa: N802 - a decorator used like a constant
    return click.option("--format", "fmt", type=click.Choice(["text", "json"]), default="text", show_default=True,
                        help="text for people, json (one object on stdout, also for errors) for machines")(fn)


def MAX_ERRORS(fn: Callable[..., Any], default: int = DEFAULT_MAX_SHOWN, why: str = "") -> Callable[..., Any]:  # noqa: N802
    return click.option("--max-errors", type=click.IntRange(min=0), default=default, show_default=True,
                        help=f"show at most this many diagnostics, then count the rest (0: all){why}")(fn)


def QUIET(fn: Callable[..., Any]) -> Callable[..., Any]:  # noqa: N802
    return click.option("-q", "--quiet", is_flag=True,
                        help="no progress on stderr (off a terminal: a plain line every 10 s with the time left)")(fn)


def _out(fmt: str, max_errors: int = DEFAULT_MAX_SHOWN) -> _Out:
    return _Out(fmt=fmt, max_errors=max_errors)


def _program_output(path: str | None, option: str, inputs: Sequence[str | None], force: bool, fmt: str,
                    replace: bool = True) -> api.Output | None:
    """Check a program/CSV output (``-`` is stdout, which JSON output also uses)."""
    if path is None:
        return None
    out = api.check_output(path, option, inputs=[p for p in inputs if p], force=force, replace=replace)
    if out.is_stdout and fmt == "json":
        raise api.UsageError(f"{option} - and --format json both write to standard output; give {option} a file name")
    return out


def _file_output(path: str | None, option: str, inputs: Sequence[str | None], force: bool = False,
                 suffixes: Sequence[str] = (), replace: bool = True, overwrite_inputs: bool = True) -> api.Output | None:
    """Check an output that must be a file (a report, predictions, an image)."""
    if path is None:
        return None
    return api.check_output(path, option, inputs=[p for p in inputs if p], force=force, suffixes=suffixes,
                            stdout=False, replace=replace, force_overwrites_inputs=overwrite_inputs)


# -- check -----------------------------------------------------------------------------------
@main.command()
@click.argument("file", type=click.Path(dir_okay=False, allow_dash=True))
@click.argument("demos", required=False, type=click.Path(dir_okay=False, allow_dash=True))
@FORMAT
@MAX_ERRORS
@click.option("-v", "--verbose", is_flag=True, help="say OK when there is nothing to report")
@_guarded
def check(file: str, demos: str | None, fmt: str, max_errors: int, verbose: bool) -> None:
    """Parse and type/dimension-check FILE.asp (and DEMOS.csv against its header).

    FILE or DEMOS may be - (standard input)."""
    out = _out(fmt, max_errors)
    src, csv = out.read(file, demos)
    assert src is not None
    checked = api.check_source(src, out.diags)
    if csv is not None and checked is not None:
        api.check_demos(checked, csv, out.diags, src.name)
    out.emit({"ok": not out.diags.has_errors} if out.json else None)
    if out.diags.has_errors:
        raise _exit(EXIT_ERRORS)
    if verbose and not out.json and checked is not None:
        kind = "program" if checked.file.is_program else "sketch"
        click.echo(f"{file}: OK ({kind}, {len(checked.header.actions)} actions, {len(checked.header.inputs)} inputs)"
                   + (f"; {demos}: OK" if demos else ""))


# -- eval --------------------------------------------------------------------------------------
@main.command(name="eval")
@click.argument("program", type=click.Path(dir_okay=False, allow_dash=True))
@click.argument("demos", type=click.Path(dir_okay=False, allow_dash=True))
@click.option("--predictions",
              help="write the rows with added columns `predicted`, `branch` (1-based, or else) and `correct`")
@click.option("--force", is_flag=True, help="allow --predictions to replace an input file")
@FORMAT
@MAX_ERRORS
@_guarded
def eval_(program: str, demos: str, predictions: str | None, force: bool, fmt: str, max_errors: int) -> None:
    """Accuracy of PROGRAM.asp on DEMOS.csv, overall and per transition (DEMOS may be -)."""
    pred_out = _file_output(predictions, "--predictions", [program, demos], force)
    out = _out(fmt, max_errors)
    checked, table = _load_pair(out, program, demos, program_only=True)
    _, result = api.evaluate(checked, table)
    if pred_out is not None:
        api.write_text(pred_out, api.predictions_csv(checked, table))
    if out.json:
        out.emit({"program": program, "demos": demos, **result.as_json()})
        return
    out.diagnostics_text()
    click.echo(f"accuracy {result.accuracy:.4f} ({result.correct}/{result.rows} rows), "
               f"balanced accuracy {result.balanced_accuracy:.4f}")
    click.echo(_transition_table(result.transitions))
    if pred_out is not None:
        click.echo(f"wrote {predictions}", err=True)


def _load_pair(out: _Out, asp: str, csv: str, *, program_only: bool) -> tuple[api.Checked, api.Demos]:
    """Read and check both inputs (exit 2 if one cannot be read, 1 on errors)."""
    src, table_src = out.read(asp, csv)
    assert src is not None and table_src is not None
    checked, table = api.load_pair(src, table_src, out.diags, program=program_only)
    if checked is None or table is None:
        out.errors_exit()
    return checked, table


# -- explain ------------------------------------------------------------------------------------
@main.command()
@click.argument("program", type=click.Path(dir_okay=False, allow_dash=True))
@click.argument("demos", type=click.Path(dir_okay=False, allow_dash=True))
@click.option("--plot", "plot_path",
              help="draw, for each threshold, the rows' feature values against it (.png; needs matplotlib)")
@click.option("--max-rows", type=click.IntRange(min=0), default=20, show_default=True,
              help="misclassified rows to list (0: all)")
@click.option("--force", is_flag=True, help="allow --plot to replace an input file")
@FORMAT
@MAX_ERRORS
@_guarded
def explain(program: str, demos: str, plot_path: str | None, max_rows: int, force: bool, fmt: str,
            max_errors: int) -> None:
    """Why PROGRAM.asp decides as it does on DEMOS.csv.

    Per branch: the rows it claims (it is the first whose condition holds)
    and how many it decides as demonstrated. Each misclassified row: its row
    number, episode and time, the expected and predicted action, the branch
    that fired and, for each comparison, both sides' values and the margin
    to the threshold (positive: on the side that makes it true). Then the
    confusion matrix."""
    plot_out = _file_output(plot_path, "--plot", [program, demos], force, suffixes=(".png",))
    out = _out(fmt, max_errors)
    checked, table = _load_pair(out, program, demos, program_only=True)
    result = api.explain(checked, table, program)
    if plot_out is not None:
        api.plot_explanation(result, plot_out)
    if out.json:
        out.emit({"ok": True, **result.as_json(max_rows or None)})
        return
    out.diagnostics_text()
    click.echo(api.explain_text(result, max_rows or None))
    if plot_out is not None:
        click.echo(f"wrote {plot_path}", err=True)


# -- synth ----------------------------------------------------------------------------------------
def _executor_options(fn: Callable) -> Callable:
    """--workers, --executor, --address: who runs the episodes or the searches (the results are the same)."""
    fn = click.option("--address", help="Ray: the cluster to join (HOST:PORT, ray://HOST:PORT, or auto for the "
                      "one `ray start` runs here); default: $RAY_ADDRESS, else a new local Ray")(fn)
    fn = click.option("--executor", "executor_kind", type=click.Choice(["local", "ray"]), default="local",
                      show_default=True, help="local process pool, or Ray (pip install 'ldips[ray]')")(fn)
    return click.option("--workers", type=click.IntRange(min=1), default=None,
                        help="worker processes (default: all cores; Ray: the cluster's CPUs)")(fn)


def _click_type(flag: api.SynthFlag) -> click.ParamType | type:
    """The click type of a synthesis option's :class:`ldips.synth.options.Flag`."""
    if flag.kind == "choice":
        return click.Choice(list(flag.choices))
    if flag.low is None and flag.high is None:
        return int if flag.kind == "int" else float
    if flag.kind == "int":
        return click.IntRange(min=None if flag.low is None else int(flag.low),
                              max=None if flag.high is None else int(flag.high))
    return click.FloatRange(min=flag.low, max=flag.high)


def _synthesis_options(fn: Callable[..., Any]) -> Callable[..., Any]:
    """The options of synthesis itself, made from their declarations (:mod:`ldips.synth.options`)."""
    for name, flag, default in reversed(api.synth_flags()):
        if flag.kind == "switch":
            fn = click.option(flag.name, name, is_flag=True, help=flag.help)(fn)
        else:
            fn = click.option(flag.name, name, type=_click_type(flag), default=default,
                              show_default=flag.show_default, metavar=flag.metavar, help=flag.help)(fn)
    return fn


@main.command()
@click.argument("sketch", type=click.Path(dir_okay=False, allow_dash=True))
@click.argument("demos", type=click.Path(dir_okay=False, allow_dash=True))
@click.option("-o", "--output", help="write the program here (- or no -o: stdout)")
@_synthesis_options
@click.option("--holdout", type=click.FloatRange(0, 1, min_open=True, max_open=True),
              help="hold out this fraction of the episodes (or rows, without an episode column) and report accuracy on them")
@click.option("--holdout-episodes", type=click.IntRange(min=1), help="hold out this many episodes")
@click.option("--report", help="write statistics as JSON")
@click.option("--annotate", is_flag=True,
              help="end each line of the written program that has thresholds with a comment: hole, place, unit, interval")
@click.option("--force", is_flag=True, help="allow -o/--report/--labels-out to replace an input file")
@click.option("--iterations", type=click.IntRange(min=1), default=10, show_default=True,
              help="unlabeled demonstrations: at most this many EM iterations")
@click.option("--labels-out", help="unlabeled demonstrations: write the inferred actions and their posteriors (CSV)")
@click.option("--em-init", type=click.Choice(["smoothed", "argmax"]), default="smoothed", show_default=True,
              help="unlabeled demonstrations: first labels from the observation model, each row's most likely "
                   "action (argmax) or a sticky HMM's most likely sequence (smoothed)")
@click.option("--em-init-program", metavar="PROGRAM.asp",
              help="unlabeled demonstrations: first labels from the E-step under this program (no holes; the "
                   "sketch's actions and inputs) instead of the observation model alone")
@click.option("--plot", "plot_path",
              help="unlabeled demonstrations: draw an episode's commands with the inferred actions shaded and "
                   "each action's expected command (.png; needs matplotlib)")
@click.option("--plot-episode", type=int, metavar="N",
              help="the episode --plot draws (its value in the episode column; default: the first)")
@click.option("--em-labels", type=click.Choice(["posterior", "viterbi"]), default="posterior", show_default=True,
              help="unlabeled demonstrations: the labels each M-step learns from, each row's most likely action "
                   "(posterior) or each episode's most likely sequence (viterbi)")
@_executor_options
@QUIET
@FORMAT
@MAX_ERRORS
@_guarded
def synth(sketch: str, demos: str, output: str | None, holdout: float | None, holdout_episodes: int | None,
          report: str | None, annotate: bool, force: bool, iterations: int, labels_out: str | None, em_init: str,
          em_labels: str, em_init_program: str | None, plot_path: str | None, plot_episode: int | None,
          workers: int | None, executor_kind: str, address: str | None,
          quiet: bool, fmt: str, max_errors: int, **settings: object) -> None:
    """Fill every hole of SKETCH.asp from DEMOS.csv (or write the whole policy).

    Long searches show progress on stderr (a bar kept up to date on a terminal,
    a line every few seconds otherwise; --quiet: none). --timeout stops the
    search and writes the best program found in time, marked as such.
    --workers/--executor run the cross-validation folds' searches in
    parallel; the program is the same whoever runs them.

    Unlabeled demonstrations (docs/language.md#unlabeled-demonstrations): when
    SKETCH has an observation model (observe/motor lines) and DEMOS no `next`
    column, the actions are inferred from the recorded commands by EM, each
    iteration synthesizing from the inferred labels; the summary and --report
    give each iteration's log-likelihood and label changes.

    DEMOS may be - (standard input); -o - writes the program to standard output."""
    prog_out = _program_output(output, "-o", [sketch, demos], force, fmt)
    report_out = _file_output(report, "--report", [sketch, demos], force)
    inputs = [sketch, demos, em_init_program]
    labels_file = _file_output(labels_out, "--labels-out", inputs, force)
    plot_out = _file_output(plot_path, "--plot", inputs, force, suffixes=(".png",))
    api.distinct([("-o", prog_out), ("--report", report_out), ("--labels-out", labels_file), ("--plot", plot_out)])
    if plot_episode is not None and plot_out is None:
        raise api.UsageError("--plot-episode chooses the episode --plot draws; give --plot FILE.png")
    if em_init_program is not None and \
            click.get_current_context().get_parameter_source("em_init") is not click.core.ParameterSource.DEFAULT:
        raise api.UsageError("--em-init and --em-init-program both choose the first labels; give one")
    out = _out(fmt, max_errors)
    options = api.synth_options(settings)
    src, table_src, init_src = out.read(sketch, demos, em_init_program)
    assert src is not None and table_src is not None
    if api.wants_em(src, table_src):
        if holdout is not None or holdout_episodes is not None:
            raise api.UsageError("--holdout/--holdout-episodes score against labels; unlabeled demonstrations "
                                 "have none (hold episodes out of the CSV and score the program on labelled ones)")
        if plot_out is not None:
            api.require_plotting("synth --plot")
        _synth_unlabeled(out, src, table_src, options, iterations, (em_init, init_src), em_labels, quiet, annotate,
                         (prog_out, report_out, labels_file, output), (executor_kind, workers, address),
                         (plot_out, plot_episode))
        return
    for given, option in ((labels_file, "--labels-out"), (plot_out, "--plot"), (init_src, "--em-init-program")):
        if given is not None:
            raise api.UsageError(f"{option}: the demonstrations have action labels (a `next` column) or the "
                                 "sketch no observation model (observe/motor lines); nothing is inferred")
    checked, table = api.load_pair(src, table_src, out.diags, program=False)
    if checked is None or table is None:
        out.errors_exit()
    held = None
    if holdout is not None or holdout_episodes is not None:
        table, held = api.split_holdout(table, fraction=holdout, episodes=holdout_episodes, seed=options.seed)

    def unmet(got: float) -> str:
        return (f"ldips synth: best program found; it does NOT meet --min-accuracy {options.min_accuracy:g} "
                f"(training {'balanced ' if options.balanced else ''}accuracy {got:.4f})")

    with api.executor(executor_kind, workers, address) as ex, \
            api.Progress("ldips synth", None, unit="", quiet=quiet) as progress:
        done = api.synthesize(checked, table, out.diags, sketch_name=sketch, options=options,
                              progress=progress, holdout=held,
                              output_name=output if output and output != "-" else "<stdout>", unmet_note=unmet,
                              executor=ex)
    if done is None:
        out.errors_exit()
    text = api.annotate(done.text, done.thresholds) if annotate else done.text
    stats = {"sketch": sketch, "demos": demos, **done.as_json(), "program": text, "met_min_accuracy": done.met,
             "checks": done.checks}
    _deliver(out, text, done.met and done.checks, stats, _synth_summary(done), prog_out, report_out, output)


def _synth_unlabeled(out: _Out, src: api.SourceFile, table_src: api.SourceFile, options: Any, iterations: int,
                     init: tuple[str, api.SourceFile | None], decode: str, quiet: bool, annotate: bool,
                     outputs: tuple[api.Output | None, api.Output | None, api.Output | None, str | None],
                     executor: tuple[str, int | None, str | None], plot: tuple[api.Output | None, int | None]) -> None:
    """``ldips synth`` on demonstrations without labels: EM, then the program as synth writes it
    (and the labels and the picture when asked)."""
    prog_out, report_out, labels_file, output = outputs
    plot_out, plot_episode = plot
    episode = [0]

    def chosen(data: api.Unlabeled) -> None:  # before EM: an unknown --plot-episode is refused first
        episode[0] = api.unlabeled_episode(data, plot_episode)

    with api.executor(*executor) as ex, api.Progress("ldips synth", None, unit="", quiet=quiet) as progress:
        got = api.learn_unlabeled(src, table_src, out.diags, options=options, iterations=iterations, init=init[0],
                                  decode=decode, progress=progress, executor=ex, initial=init[1], on_read=chosen,
                                  output_name=output if output and output != "-" else "<stdout>")
    if got is None:
        out.errors_exit()
    done = got.synthesis
    if labels_file is not None:
        api.write_text(labels_file, got.labels_csv())
    if plot_out is not None:
        api.plot_unlabeled(got, plot_out, episode[0])
    text = api.annotate(done.text, done.thresholds) if annotate else done.text
    stats = {"sketch": src.name, "demos": table_src.name, **got.as_json(), "program": text,
             "met_min_accuracy": done.met, "checks": done.checks}
    summary = (got.learned.summary() + "\n(training accuracy below: against the inferred labels)\n"
               + _synth_summary(done))
    if plot_out is not None:
        summary += f"\nwrote {plot_out.name} (episode {got.data.episode_ids()[episode[0]]})"
    _deliver(out, text, done.met and done.checks, stats, summary, prog_out, report_out, output)


def _deliver(out: _Out, text: str, met: bool, stats: dict[str, Any], summary: str, prog_out: api.Output | None,
             report_out: api.Output | None, output: str | None) -> None:
    """Write a program made by synth or repair (already marked when below
    --min-accuracy): to -o (atomically) or stdout; the statistics to --report
    and, with --format json, to stdout; else diagnostics and the summary to
    stderr. Exit 3 when below --min-accuracy."""
    if prog_out is not None:
        api.write_text(prog_out, text)
    if report_out is not None:
        api.write_text(report_out, json.dumps(stats, indent=2) + "\n")
    if out.json:
        out.emit({"ok": True, **stats})
    else:
        if prog_out is None:
            click.echo(text, nl=False)
        out.diagnostics_text()
        wrote = f"\nwrote {output}" if prog_out is not None and not prog_out.is_stdout else ""
        click.echo(summary + wrote, err=True)
    if not met:
        raise _exit(EXIT_UNMET)


def _synth_summary(done: api.Synthesis) -> str:
    """The synth summary on stderr: accuracy, features, time, and per branch its
    rows and every filled hole with its place, value, unit and interval."""
    result = done.result
    tr = result.training
    lines = [f"synthesized in {done.seconds:.2f} s: training accuracy {tr.accuracy:.4f} "
             f"({tr.correct}/{tr.rows}), balanced {tr.balanced_accuracy:.4f}"
             + ("" if done.met else "  [below --min-accuracy: exit 3]")]
    fs = result.features
    if fs is not None:
        by_depth = ", ".join(f"depth {d}: {k}" for d, k in fs.kept.items())
        # scalar: the number features a comparison can use (constant ones are dropped)
        none = " (no number feature varies on these rows)" if result.scalar_features == 0 else ""
        lines.append(f"features: {fs.total_enumerated} enumerated ({by_depth}), {result.scalar_features} scalar"
                     + none + (" [truncated]" if fs.truncated else ""))
    cv = result.cross_validation
    if cv is not None:
        lines.append(f"cross-validated ({cv.folds} folds by episode): accuracy {cv.score.accuracy:.4f} "
                     f"({cv.score.correct}/{cv.score.rows}), balanced {cv.score.balanced_accuracy:.4f}")
    names = api.time_parts()
    parts = " + ".join(f"{names.get(k, k)} {v:.2f} s" for k, v in done.breakdown().items())
    lines.append(f"time: {done.seconds:.2f} s = {parts}")
    rows, rest = done.branch_rows()
    if rows:
        lines.append("branches (n+/m-: of the rows that reach the branch, n are demonstrated with its action "
                     "and m are not):")
    for row in rows:
        b = row.report
        lines.append(f"  {b.heading}: {b.layer}, {b.positives}+/{b.negatives}-, accuracy {b.accuracy:.4f}{b.choice}")
        lines += [f"      {fill}" for fill in row.fills]
        lines += [f"      {t.render()}" for t in row.thresholds]
    if rest:
        lines.append("  other thresholds:")
        lines += [f"      {t.render()}" for t in rest]
    lines.append(_transition_table(tr.transitions, None if cv is None else cv.score.transitions))
    if done.holdout is not None:
        h = done.holdout
        lines.append(f"held out: accuracy {h.accuracy:.4f} ({h.correct}/{h.rows} rows), "
                     f"balanced {h.balanced_accuracy:.4f}")
    if result.budget_exhausted:
        lines.append("note: the --timeout budget ran out; this is the best program found in time")
    return "\n".join(lines)


# -- repair -----------------------------------------------------------------------------------------
@main.command(name="repair")
@click.argument("program", type=click.Path(dir_okay=False, allow_dash=True))
@click.argument("demos", type=click.Path(dir_okay=False, allow_dash=True))
@click.option("-o", "--output", help="write the repaired program here (- or no -o: stdout)")
@click.option("--only", "only", multiple=True, metavar="NAME",
              help="only this threshold may move (repeatable): [FILE:]LINE:COL of the number as the report "
                   "gives it, the compared feature (dist(p_r, p_b)), or the comparison (dist(p_r, p_b) < 0.3)")
@click.option("--max-change", type=click.FloatRange(min=0, min_open=True), metavar="FRACTION",
              help="move each threshold by at most this fraction of its value (of its feature's spread on the "
                   "corrections for a threshold at 0)")
@click.option("--extend", is_flag=True,
              help="where moving thresholds is not enough, let a branch's condition grow by one conjunct or "
                   "disjunct (synthesized; kept only if it clearly decides more rows, also of held-out episodes)")
@click.option("--min-gain", type=click.FloatRange(min=0, min_open=True), metavar="ROWS",
              help="--extend: rows an extension must add [default: 3 or 1% of the rows, the larger]")
@click.option("--depth", type=click.IntRange(1, 6), default=2, show_default=True,
              help="--extend: feature depth of the synthesized predicate")
@click.option("--min-accuracy", type=click.FloatRange(0, 1), default=0.0, show_default=True,
              help="exit 3 if the repaired program is less accurate than this")
@click.option("--balanced", is_flag=True, help="class-balanced agreement")
@click.option("--solver-timeout", type=click.IntRange(min=10), default=30_000, show_default=True, help="Z3 timeout [ms]")
@click.option("--report", help="write the changes and accuracies as JSON")
@click.option("--annotate", is_flag=True,
              help="end each line of the written program where a threshold moved with a comment: old value, "
                   "unit, interval")
@click.option("--force", is_flag=True, help="allow -o/--report to replace an input file")
@click.option("--validate-env", type=click.Choice(api.task_names()), metavar="ENV",
              help="choose among repairs that agree with the corrections (the minimal moves, their intervals' "
                   "ends, each of --max-change 0.1, 0.25, 0.5) by their success on training problems of ENV, "
                   "never one that plays worse than PROGRAM itself")
@click.option("--physics", help="--validate-env: the physics profile the candidates are played in")
@click.option("--validate-episodes", type=click.IntRange(min=1), default=200, show_default=True,
              help="--validate-env: training problems each candidate is played on")
@_executor_options
@FORMAT
@MAX_ERRORS
@_guarded
def repair_(program: str, demos: str, output: str | None, only: tuple[str, ...], max_change: float | None,
            extend: bool, min_gain: float | None, depth: int, min_accuracy: float, balanced: bool,
            solver_timeout: int, report: str | None, annotate: bool, force: bool, validate_env: str | None,
            physics: str | None, validate_episodes: int, workers: int | None, executor_kind: str,
            address: str | None, fmt: str, max_errors: int) -> None:
    """Edit PROGRAM.asp's thresholds as little as possible to agree with the corrections in DEMOS.csv.

    The program is written as its own text with only the moved numbers
    edited (comments, parentheses and layout kept); the report gives each
    change with its place and unit, and the accuracy on the corrections
    before and after. With --validate-env, the repair written is the one of
    several that plays best on training problems (the report lists them all)."""
    prog_out = _program_output(output, "-o", [program, demos], force, fmt)
    report_out = _file_output(report, "--report", [program, demos], force)
    api.distinct([("-o", prog_out), ("--report", report_out)])
    if validate_env is None and physics is not None:
        raise api.UsageError("--physics is for --validate-env")
    if validate_env is not None and (only or max_change is not None or extend or balanced):
        raise api.UsageError("--validate-env chooses among its own candidates: no --only, --max-change, --extend "
                             "or --balanced with it")
    out = _out(fmt, max_errors)
    checked, table = _load_pair(out, program, demos, program_only=True)
    if validate_env is not None:
        task = api.get_task(validate_env)
        api.check_physics(task, physics)
        with api.executor(executor_kind, workers, address) as ex:
            chosen = api.repair_validated(checked, table, task, physics=physics, episodes=validate_episodes,
                                          timeout_ms=solver_timeout, program_name=program, executor=ex)
        best = chosen.best
        lines = [f"{c.label:<16} accuracy {c.agreement.accuracy:.4f} balanced {c.agreement.balanced_accuracy:.4f} "
                 f"success {c.success:.4f}" + ("  <- chosen" if i == chosen.chosen else "")
                 for i, c in enumerate(chosen.candidates)]
        lines += [f"  {comparison}: {old:g} -> {new:g}" for comparison, old, new in best.moved] or ["  nothing moved"]
        header = (f"{len(chosen.candidates)} candidates played on {validate_episodes} training problems of "
                  f"{validate_env} ({physics or 'default'} physics):")
        stats = {"program": program, "demos": demos, "program_text": best.text, "validate_env": validate_env,
                 "physics": physics or "default", "validate_episodes": validate_episodes, **chosen.as_json(),
                 "minimal": chosen.minimal.as_json(), "met_min_accuracy": True}
        _deliver(out, api.text_style(program).apply(best.text), True, stats, "\n".join([header, *lines]),
                 prog_out, report_out, output)
        return

    def unmet(got: float) -> str:
        return f"ldips repair: best repair found; it does NOT meet --min-accuracy {min_accuracy:g} (accuracy {got:.4f})"

    done = api.repair(checked, table, only=only or None, max_change=max_change, extend=extend, min_gain=min_gain,
                      depth=depth, balanced=balanced, timeout_ms=solver_timeout, program_name=program,
                      min_accuracy=min_accuracy, unmet_note=unmet)
    text = api.annotate_repair(done) if annotate else done.text
    stats = {"program": program, "demos": demos, **done.as_json(), "program_text": text, "met_min_accuracy": done.met}
    # Written as the input was stored (a byte-order mark, CRLF line ends), so the diff is the moved numbers only.
    _deliver(out, api.text_style(program).apply(text), done.met, stats, "\n".join(done.change_lines(program)),
             prog_out, report_out, output)


# -- tasks: envs, run, demos ----------------------------------------------------------------------
ENV = click.option("--env", "env", required=True, type=click.Choice(api.task_names()),
                   help="the simulated task (ldips envs lists them)")
DEMONSTRATOR = click.option(
    "--demonstrator", metavar="NAME[:KEY=VALUE,...]",
    help="play the program as a human-like demonstrator would: NAME exact or human, KEY delay (s, LO-HI), "
         "hesitation (s), tau (s), slip (per s), seed, noise.INPUT (its unit) (docs/demonstrators.md)")


@main.command()
@click.argument("names", nargs=-1, type=click.Choice(api.task_names()))
@FORMAT
@_guarded
def envs(names: tuple[str, ...], fmt: str) -> None:
    """The simulated tasks: actions, inputs with units, standard test set,
    physics profiles and what each outcome means (NAMES: only these)."""
    infos = api.describe_tasks(list(names) or None)
    if fmt == "json":
        click.echo(json.dumps({"ok": True, "tasks": [i.as_json() for i in infos]}, indent=2))
        return
    click.echo("\n\n".join(_describe_text(i) for i in infos))


def _describe_text(info: api.TaskInfo) -> str:
    lines = [f"{info.name}: {info.doc}", f"  actions: {', '.join(info.actions)}", "  inputs:"]
    width = max([len(f"{i.name} : {i.kind} {i.unit}".rstrip()) for i in info.inputs] + [0])
    for i in info.inputs:
        decl = f"{i.name} : {i.kind} {i.unit}".rstrip()
        lines.append(f"    {decl:<{width}}  {i.doc}")
    lines.append(f"  standard test set: {info.standard_episodes:,} episodes, seed {info.standard_seed} "
                 f"(ldips run's default); ldips demos records from seed {info.train_seed}")
    lines.append(f"  physics profiles: {', '.join(info.physics_profiles)} (the first is the default)")
    lines.append("  outcomes (each episode has exactly one):")
    w = max([len(k) for k, _ in info.outcomes] + [0])
    lines += [f"    {k:<{w}}  {v}" for k, v in info.outcomes]
    if info.needs:
        lines.append(f"  needs: {', '.join(info.needs)} (pip install 'ldips[sim]')")
    return "\n".join(lines)


@main.command()
@ENV
@click.argument("program", required=False, type=click.Path(dir_okay=False, allow_dash=True))
@click.option("--describe", is_flag=True, help="describe the task (as ldips envs ENV) instead of running a program")
@click.option("--episodes", type=click.IntRange(min=1), help="episodes (default: the task's standard test set)")
@click.option("--seed", type=click.IntRange(min=0), help="seed of the episodes (default: the standard test set's)")
@_executor_options
@click.option("--physics", help="physics profile of the simulator (ldips envs lists them)")
@DEMONSTRATOR
@click.option("--render", "render_path", help="draw one episode (.gif or .png)")
@click.option("--render-episode", metavar="N|first-failure|first-success",
              help="the episode --render draws: its number (0 is the first, the default), or the run's first "
                   "episode that failed or that succeeded")
@click.option("--heatmap", "heatmap_path",
              help="soccer-attacker: success rate over ball start positions, of the same episodes (.png)")
@QUIET
@FORMAT
@_guarded
def run(env: str, program: str | None, describe: bool, episodes: int | None, seed: int | None, workers: int | None,
        executor_kind: str, address: str | None, physics: str | None, demonstrator: str | None,
        render_path: str | None, render_episode: str | None, heatmap_path: str | None, quiet: bool,
        fmt: str) -> None:
    """Run PROGRAM.asp as the policy of a simulated task; print its success rate.

    Outcomes other than success are listed with their rates (ldips envs says
    what each means)."""
    if describe:
        infos = api.describe_tasks([env])
        if fmt == "json":
            click.echo(json.dumps({"ok": True, "tasks": [i.as_json() for i in infos]}, indent=2))
        else:
            click.echo(_describe_text(infos[0]))
        return
    if program is None:
        raise click.UsageError("Missing argument 'PROGRAM' (or --describe).")
    render_out = _file_output(render_path, "--render", [program], suffixes=(".gif", ".png"))
    heat_out = _file_output(heatmap_path, "--heatmap", [program], suffixes=(".png",))
    api.distinct([("--render", render_out), ("--heatmap", heat_out)])
    if render_episode is not None and render_out is None:
        raise click.UsageError("--render-episode chooses the episode --render draws: give --render too")
    task = api.get_task(env)
    if heat_out is not None:
        api.check_heatmap(task)
    api.check_physics(task, physics)
    # Every package this run needs, before any episode runs.
    api.check_simulator(task)
    if render_out is not None:
        api.check_drawing(task, "--render", gif=render_path is not None and render_path.lower().endswith(".gif"))
    if heat_out is not None:
        api.check_drawing(task, "--heatmap")
    out = _out(fmt)
    policy = api.program_for_task(out.read_one(program), task, out.diags)
    if policy is None:
        out.errors_exit()
    played_by = None
    if demonstrator is not None:
        policy = api.demonstrator(task, policy, demonstrator)
        played_by = policy.human.describe()
    n_eps = episodes or task.standard_episodes
    seed_ = task.standard_seed if seed is None else seed
    pick = api.render_choice(render_episode or "0", n_eps)
    drawn: int | None = None
    undrawn: api.UsageError | None = None  # reported after the results, which stand
    with api.executor(executor_kind, workers, address) as ex:
        with api.Progress(f"ldips run {env}", n_eps, quiet=quiet) as progress:
            result = api.run_task(task, policy, n_eps, seed_, executor=ex, physics=physics, progress=progress)
        # Images appear complete or not at all (Ctrl-C leaves no partial file).
        if render_out is not None:
            try:
                drawn = api.episode_to_render(pick, result)
            except api.UsageError as e:
                undrawn = e
            else:
                api.render(task, policy, seed_, render_out, physics=physics, episode=drawn)
        if heat_out is not None:
            with api.Progress(f"ldips run {env} --heatmap", n_eps, quiet=quiet) as progress:
                api.heatmap(task, policy, heat_out, episodes=n_eps, seed=seed_, executor=ex, physics=physics,
                            progress=progress)
    shown = api.run_json(result, program)  # the library's RunResult keys; the demonstrator after the program
    obj = {"ok": True, "env": shown.pop("env"), "program": shown.pop("program"), "demonstrator": played_by, **shown}
    if render_out is not None:
        obj["render_episode"] = drawn
    if fmt == "json":
        if undrawn is not None:
            obj.update(ok=False, error=str(undrawn), exit_code=undrawn.exit_status)
        out.emit(obj)
        if undrawn is not None:
            raise _exit(undrawn.exit_status)
        return
    out.diagnostics_text()
    lo, hi = result.ci95("success")
    click.echo(f"{env}: success {result.rate('success'):.4f} (95% CI {lo:.4f}-{hi:.4f}) "
               f"over {result.episodes} episodes, seed {result.seed}, {result.seconds:.1f} s")
    for k in result.outcomes:
        if k != "success":
            a, b = result.ci95(k)
            click.echo(f"  {k}: {result.rate(k):.4f} ({a:.4f}-{b:.4f})")
    if drawn is not None:
        click.echo(f"wrote {render_path} (episode {drawn})")
    if heatmap_path:
        click.echo(f"wrote {heatmap_path}")
    if undrawn is not None:
        raise _fail(str(undrawn), fmt, undrawn.exit_status)


@main.command()
@ENV
@click.option("--policy", "program", required=True, type=click.Path(dir_okay=False, allow_dash=True),
              help="the program to record")
@click.option("-n", "episodes", type=click.IntRange(min=1), default=10, show_default=True, help="trajectories")
@click.option("-o", "--output", required=True, help="the CSV to write (-: standard output)")
@click.option("--seed", type=click.IntRange(min=0), help="seed of the training problems (default: the task's, apart from the test set)")
@click.option("--physics", help="physics profile of the simulator")
@click.option("--oracle", is_flag=True,
              help="soccer: corrections instead: label every state the program visits with the action a "
                   "look-ahead in the simulator (of --physics) finds best (docs/soccer.md)")
@DEMONSTRATOR
@_executor_options
@click.option("--force", is_flag=True, help="replace OUTPUT if it exists")
@QUIET
@FORMAT
@MAX_ERRORS
@_guarded
def demos(env: str, program: str, episodes: int, output: str, seed: int | None, physics: str | None,
          oracle: bool, demonstrator: str | None, workers: int | None, executor_kind: str, address: str | None,
          force: bool, quiet: bool, fmt: str, max_errors: int) -> None:
    """Record demonstrations of a program (usually a reference policy)."""
    csv_out = _program_output(output, "-o", [program], force, fmt, replace=False)
    assert csv_out is not None
    if oracle and demonstrator is not None:
        raise api.UsageError("--oracle and --demonstrator: the oracle labels the program's own runs")
    task = api.get_task(env)
    api.check_physics(task, physics)
    api.check_simulator(task)
    out = _out(fmt, max_errors)
    policy = api.program_for_task(out.read_one(program), task, out.diags)
    if policy is None:
        out.errors_exit()
    played_by = None
    if demonstrator is not None:
        policy = api.demonstrator(task, policy, demonstrator)
        played_by = policy.human.describe()
    with api.executor(executor_kind, workers, address) as ex, \
            api.Progress(f"ldips demos {env}", episodes, quiet=quiet) as progress:
        rec = api.record_demos(task, policy, episodes, seed, oracle=oracle, executor=ex, physics=physics,
                               progress=progress)
    # Written whole at the end, atomically: an interrupted run leaves no file.
    api.write_text(csv_out, rec.csv)
    if out.json:
        out.emit({"ok": True, "env": env, "policy": program, "output": output, "episodes": rec.episodes,
                  "rows": rec.rows, "seed": task.train_seed if seed is None else seed, "oracle": oracle,
                  "demonstrator": played_by})
        return
    out.diagnostics_text()
    what = "corrected trajectories" if oracle else "trajectories"
    if output == "-":
        click.echo(f"wrote {episodes} {what}, {rec.rows} decisions, to standard output", err=True)
    else:
        click.echo(f"wrote {output}: {episodes} {what}, {rec.rows} decisions", err=True)


def _program_and_table(out: _Out, program: str, demos: str | None) -> tuple[api.SourceFile, Any, Any]:
    """A complete program (its source and checked tree) and, when ``demos`` is given,
    demonstrations read against its header; exit 1 with the diagnostics on errors."""
    src, csv = out.read(program, demos)
    assert src is not None
    checked = api.check_source(src, out.diags)
    if checked is None or not api.require_program(checked, src.name, out.diags):
        out.errors_exit()
    table = None
    if csv is not None:
        table, _ = api.load_demos(csv, checked.header, out.diags)
        if table is None:
            out.errors_exit()
    return src, checked, table


# -- verify ----------------------------------------------------------------------------------------
VERIFY_EXIT_HELP = EXIT_CODES_HELP + (
    " For verify: 0 every property proved and every branch reachable; 1 also a counterexample or a dead "
    "branch; 3 some answer unknown (a timeout, a term Z3 could not decide) and nothing refuted."
)


@main.command(epilog=VERIFY_EXIT_HELP)
@click.argument("program", type=click.Path(dir_okay=False, allow_dash=True))
@click.option("--assert", "asserts", multiple=True, metavar="PROPERTY",
              help="a property to prove (repeatable), as an assert line writes it: "
                   "'start == Goto && dist(p_r, p_b) > 1 => next != Kick'")
@click.option("--ranges-from", type=click.Path(dir_okay=False, allow_dash=True),
              help="demonstrations whose observed bounds give the ranges of the inputs the header leaves open")
@click.option("--widen", type=click.FloatRange(min=0), default=0.0, show_default=True,
              help="--ranges-from: widen each observed range by this fraction of its span on both sides")
@click.option("--check", "checks", multiple=True, type=click.Choice(["asserts", "branches", "transitions"]),
              help="only these checks (repeatable; default: all three)")
@click.option("--timeout", type=click.FloatRange(min=0.01), default=10.0, show_default=True,
              help="seconds Z3 may spend on each question")
@click.option("--states", "states_path",
              help="write every state found (counterexamples, witnesses) as a demonstration CSV, "
                   "episode = the answer's number; `ldips eval PROGRAM.asp STATES.csv` replays them")
@click.option("-v", "--verbose", is_flag=True, help="show the witness state of every answer")
@click.option("--force", is_flag=True, help="allow --states to replace an input file")
@FORMAT
@MAX_ERRORS
@_guarded
def verify(program: str, asserts: tuple[str, ...], ranges_from: str | None, widen: float, checks: tuple[str, ...],
           timeout: float, states_path: str | None, verbose: bool, force: bool, fmt: str, max_errors: int) -> None:
    """Prove properties of PROGRAM.asp over every state of its input domain (Z3).

    Properties come from the file's `assert` lines and --assert. Each is
    proved, refuted by a counterexample state (replayed through the
    evaluator) or unknown with the reason. Every branch is shown reachable
    by a witness state or dead (and what shadows it); the transition table
    says which actions can follow which. Input ranges: `in [lo, hi]` in the
    header, then --ranges-from; an input with neither takes any value."""
    states_out = _file_output(states_path, "--states", [program, ranges_from], force, suffixes=(".csv",))
    out = _out(fmt, max_errors)
    src, checked, table = _program_and_table(out, program, ranges_from)
    texts = api.assertion_sources(asserts)
    out.sources.update({t.name: t for t in texts})
    properties = api.parse_properties(checked, texts, out.diags, src.name)
    if properties is None:
        out.errors_exit()
    report = api.verify(checked, properties, ranges_from=table, widen=widen, checks=checks or None,
                        timeout_s=timeout)
    if states_out is not None:
        api.write_text(states_out, api.verify_states_csv(report, checked))
    if out.json:
        out.emit({"ok": report.exit_code == 0, "program": program, **api.verify_json(report, checked)})
    else:
        out.diagnostics_text()
        click.echo(api.verify_text(report, checked, program, witnesses=verbose))
        if states_out is not None:
            click.echo(f"wrote {states_path}", err=True)
    if report.exit_code:
        raise _exit(report.exit_code)


# -- export ----------------------------------------------------------------------------------------
@main.command()
@click.argument("program", type=click.Path(dir_okay=False, allow_dash=True))
@click.option("--lang", "language", required=True, type=click.Choice(["python", "cpp"]),
              help="python: one module (standard library only); cpp: one C++17 header (<cmath> only)")
@click.option("-o", "--output", help="the file to write (- or no -o: stdout)")
@click.option("--demos", "demos_path", type=click.Path(dir_okay=False, allow_dash=True),
              help="demonstrations: each threshold's interval (the values that decide them alike) goes in the "
                   "header comment")
@click.option("--namespace", help="cpp: the namespace (default: from the program's file name)")
@click.option("--force", is_flag=True, help="allow -o to replace an input file")
@FORMAT
@MAX_ERRORS
@_guarded
def export(program: str, language: str, output: str | None, demos_path: str | None, namespace: str | None,
           force: bool, fmt: str, max_errors: int) -> None:
    """Write PROGRAM.asp as one self-contained Python or C++ file.

    It holds a typed input record (each field's unit in a comment), the action
    enumeration and decide(inputs, start) -> action, deciding as `ldips eval`
    does (IEEE doubles; a comparison with a non-finite side is false); its
    header comment holds the .asp source and each threshold with its unit (and,
    with --demos, its interval)."""
    code_out = _program_output(output, "-o", [program, demos_path], force, fmt)
    if namespace is not None and (language != "cpp" or not namespace.isidentifier()):
        raise api.UsageError(f"--namespace {namespace!r}: a C++ identifier, for --lang cpp")
    out = _out(fmt, max_errors)
    src, checked, table = _program_and_table(out, program, demos_path)
    text = api.export_program(checked, src, language, demos=table, namespace=namespace)
    if code_out is not None:
        api.write_text(code_out, text)
    if out.json:
        out.emit({"ok": True, "program": program, "lang": language, "output": output,
                  **({} if code_out is not None else {"code": text})})
        return
    out.diagnostics_text()
    if code_out is None or code_out.is_stdout:
        click.echo(text, nl=False)
    else:
        click.echo(f"wrote {output}: {language}, {text.count(chr(10))} lines", err=True)


# -- import ----------------------------------------------------------------------------------------
@main.group(name="import", cls=_Group, epilog=EXIT_CODES_HELP)
def import_group() -> None:
    """Import demonstrations recorded in other formats."""


def _import_command(form: api.ImportFormat) -> None:
    """``ldips import FORMAT``, made from the format's registry entry."""

    def command(output: str, header_out: str, force: bool, fmt: str, max_errors: int, quiet: bool = True,
                **given: Any) -> None:
        files: tuple[str, ...] = given.pop(form.recordings)
        extras: dict[str, str | None] = given
        inputs = [*files, *(p for p in extras.values() if p)]
        # --force replaces existing outputs here, never an input.
        csv_out = _file_output(output, "-o", inputs, force, replace=False, overwrite_inputs=False)
        head_out = _file_output(header_out, "--header", inputs, force, replace=False, overwrite_inputs=False)
        assert csv_out is not None and head_out is not None
        api.distinct([("-o", csv_out), ("--header", head_out)])
        out = _out(fmt, max_errors)
        recordings: list[str] | list[api.SourceFile] = list(files) if form.binary else [out.read_one(p) for p in files]
        extra_sources = {name: out.read_one(p) if p else None for name, p in extras.items()}
        with api.Progress(f"ldips import {form.name}", None, unit=form.progress or "", quiet=quiet) as progress:
            result = api.import_demos(form.name, recordings, extra_sources, out.diags,
                                      progress=progress.advance if form.progress else None)
        if result is None:
            out.errors_exit()
        api.write_text(csv_out, result.csv)
        api.write_text(head_out, result.header_text)
        h = result.header
        if out.json:
            out.emit({"ok": True, "output": output, "header": header_out, "rows": result.rows,
                      "episodes": result.episodes, **result.more_counts, "actions": list(h.actions),
                      "inputs": [name for name, _ in h.inputs], **result.facts})
            return
        out.diagnostics_text()
        click.echo(f"wrote {output}: {result.counts}; wrote {header_out}: {len(h.actions)} actions "
                   f"({', '.join(h.actions)}), {len(h.inputs)} inputs" + result.summary, err=True)

    fn: Callable[..., Any] = _guarded(command)
    fn = MAX_ERRORS(fn, form.max_errors, form.max_errors_why)
    fn = FORMAT(fn)
    if form.progress:
        fn = QUIET(fn)
    fn = click.option("--force", is_flag=True, help="replace OUTPUT and HEADER if they exist")(fn)
    fn = click.option("--header", "header_out", required=True, help="the .asp header to write")(fn)
    fn = click.option("-o", "--output", required=True, help="the demonstration CSV to write")(fn)
    for extra in reversed(form.extras):
        fn = click.option(extra.option, extra.name, required=extra.required, help=extra.help,
                          type=click.Path(dir_okay=False, allow_dash=extra.stdin))(fn)
    recordings = click.Path() if form.binary else click.Path(dir_okay=False)
    fn = click.argument(form.recordings, nargs=-1, required=True, type=recordings)(fn)
    import_group.command(name=form.name, help=form.help)(fn)


for _form in api.import_formats():
    _import_command(_form)


# -- shared rendering --------------------------------------------------------------------------------
def _transition_table(transitions: Sequence[api.Transition], held_out: Sequence[api.Transition] | None = None) -> str:
    """Per transition: rows, correct, accuracy (recall); with ``held_out`` (synth's
    cross-validation) the held-out recall beside it."""
    rows = [(f"{t.start} -> {t.next}", t.n, t.correct) for t in transitions]
    cv = {(t.start, t.next): t for t in held_out or ()}
    width = max([len(r[0]) for r in rows] + [10])
    lines = [f"{'transition':<{width}}  {'n':>7}  {'correct':>7}  {'accuracy':>8}" + ("  held-out" if cv else "")]
    for t, (name, total, right) in zip(transitions, rows):
        extra = ""
        if cv:
            h = cv.get((t.start, t.next))
            extra = f"  {h.correct / h.n:>8.4f}" if h is not None and h.n else ""
        lines.append(f"{name:<{width}}  {total:>7}  {right:>7}  {right / total:>8.4f}{extra}")
    return "\n".join(lines)


if __name__ == "__main__":  # pragma: no cover
    main()
