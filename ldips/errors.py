"""The one root of every error ldips raises on purpose, with its exit status and place.

Stages report what is wrong *with an input* as diagnostics (a collector,
exit 1); they raise only for a request that cannot be carried out at all.
Each such error is an :class:`LdipsError` that knows the exit status the
command line ends with and, where it has one, the place it is about (the
hole synthesis could not fill), so the CLI catches the root once and
prints one line, and the API never decodes a message to find a place.
"""

from __future__ import annotations

from collections.abc import Mapping

from ldips.lang.diagnostics import EXIT_ERRORS, EXIT_USAGE, Diagnostics, render_all
from ldips.lang.source import SourceFile, Span


class LdipsError(Exception):
    """A request that cannot be carried out; ``str(e)`` is the one line shown to the user.

    ``exit_status``: what ``ldips`` exits with; ``span``: the place in
    ``file`` the error is about, when it has one."""

    exit_status: int = EXIT_USAGE

    def __init__(self, message: str, *, file: str = "", span: Span | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.file = file
        self.span = span


class UnreadableText(LdipsError):
    """A piece of a declaration that cannot be read (a unit, a range): ``offset`` and
    ``length`` locate it in that piece's text, where the parser reports it (exit 1)."""

    exit_status = EXIT_ERRORS

    def __init__(self, message: str, offset: int, length: int) -> None:
        super().__init__(message)
        self.offset = offset
        self.length = max(length, 1)


class UsageError(LdipsError):
    """An option or argument that does not fit the input (an unknown task, a hold-out
    of every episode, an unknown physics profile, a repair limit naming no threshold)."""


class InputError(LdipsError):
    """An input that cannot be read at all: missing, a directory, not UTF-8 text."""


class OutputError(LdipsError):
    """An output that cannot be written; the message names the option and the path."""


class MissingExtra(LdipsError, ImportError):
    """An optional dependency is not installed; the message names the extra to install.
    Still an ImportError, so code that guards an optional import catches it as one."""

    def __init__(self, module: str, extra: str, needed_for: str) -> None:
        self.module, self.extra, self.needed_for = module, extra, needed_for
        message = (f"{needed_for} needs the Python package {module!r}, which is not installed; "
                   f"install it with: pip install 'ldips[{extra}]'")
        LdipsError.__init__(self, message)
        self.name = module  # ImportError's: the module that is missing


class SynthesisError(LdipsError):
    """The sketch cannot be completed from these demonstrations (reported as E500 at ``span``,
    the hole that could not be filled; None: the first branch)."""

    exit_status = EXIT_ERRORS


class ProgramError(LdipsError, ValueError):
    """A program handed to a task that has errors, holes, or does not fit the task
    (the message joins the diagnostics)."""

    exit_status = EXIT_ERRORS


class InvalidInput(LdipsError):
    """An input with errors, raised by the library (:mod:`ldips.library`) where the
    command line prints diagnostics and exits 1.

    ``diagnostics``: every :class:`ldips.lang.diagnostics.Diagnostic` found (errors and
    warnings, in order); ``str(e)`` is them rendered as ``ldips`` prints them, each
    ``FILE:LINE:COL: error[CODE]: message`` with its source line and caret."""

    exit_status = EXIT_ERRORS

    def __init__(self, diagnostics: Diagnostics, sources: Mapping[str, SourceFile] = {}) -> None:  # noqa: B006
        self.diagnostics = list(diagnostics)
        self.errors = [d for d in self.diagnostics if d.severity == "error"]
        text = "\n".join(render_all(diagnostics, sources, limit=None)) or "the input has errors"
        super().__init__(text, file=self.errors[0].file if self.errors else "",
                         span=self.errors[0].span if self.errors else None)
