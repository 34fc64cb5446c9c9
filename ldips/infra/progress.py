"""Progress of long commands on stderr, the same for every command.

Takes: a label (``ldips run``), the amount of work (episodes; None when not
known), where to write (stderr), whether it is a terminal, ``quiet``.
Returns: :class:`Progress`, called as work finishes: ``advance(k)`` (k more
units done: episodes, rows, candidates) and ``note(text)`` (a stage
begins: "branch 2: Inter"). On a terminal it keeps one line up to date
(``\\r``); elsewhere (a log file, CI) it writes a plain line at most every
``every_s`` seconds — the first once the work has taken that long, so a
quick command prints nothing — with the fraction done and an estimate of
the time left. ``quiet`` prints nothing. :meth:`close` ends the line.

``ldips run`` and ``ldips demos`` use it for episodes; ``ldips synth`` for
its stages and searches: ``note`` for a new stage, ``advance`` with
``total`` for counted work.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from typing import TextIO

#: Seconds between plain progress lines off a terminal.
EVERY_S = 10.0
#: Seconds between redraws on a terminal.
REDRAW_S = 0.2


def duration(seconds: float) -> str:
    """``45 s``, ``3 min 05 s``, ``2 h 04 min``."""
    if not math.isfinite(seconds) or seconds < 0:
        return "?"
    s = int(round(seconds))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s % 3600 // 60:02d} min"


class Progress:
    """See the module docstring. Use as a context manager, or call :meth:`close`."""

    def __init__(
        self,
        label: str,
        total: int | None = None,
        *,
        unit: str = "episodes",
        stream: TextIO | None = None,
        tty: bool | None = None,
        quiet: bool = False,
        every_s: float | None = None,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.label, self.total, self.unit = label, total, unit
        self.stream = stream if stream is not None else sys.stderr
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)()) if tty is None else tty
        self.quiet = quiet
        self.every_s = EVERY_S if every_s is None else every_s  # read now, so tests can shorten it
        self.clock = clock
        self.began = clock()
        self.done = 0
        self.stage = ""
        self._last = self.began  # when the last line was written
        self._wrote = False  # a plain line (or a terminal line) was written
        self._open_line = False  # a terminal line is waiting for its newline

    # -- what callers report ---------------------------------------------------------
    def advance(self, k: int = 1) -> None:
        self.done += k
        self._maybe_write()

    def note(self, text: str) -> None:
        self.stage = text
        self._maybe_write(force_tty=True)

    __call__ = advance  # a Progress is the `progress(k)` callback the tasks take

    # -- lines -----------------------------------------------------------------------
    def line(self) -> str:
        """``ldips run: 1,200/12,000 episodes (10%), 12 s, about 1 min 48 s left``."""
        elapsed = self.clock() - self.began
        parts = []
        if self.total:
            frac = min(self.done / self.total, 1.0)
            parts.append(f"{self.done:,}/{self.total:,} {self.unit} ({frac:.0%})")
        elif self.done:
            parts.append(f"{self.done:,} {self.unit}")
        parts.append(duration(elapsed))
        if self.total and 0 < self.done < self.total and elapsed > 0:
            left = elapsed * (self.total - self.done) / self.done
            parts.append(f"about {duration(left)} left")
        head = f"{self.label}: " + (f"{self.stage}; " if self.stage else "")
        return head + ", ".join(parts)

    def _maybe_write(self, force_tty: bool = False) -> None:
        if self.quiet:
            return
        now = self.clock()
        if self.tty:
            if force_tty or now - self._last >= REDRAW_S or (self.total and self.done >= self.total):
                self.stream.write("\r\033[K" + self.line())
                self.stream.flush()
                self._last, self._wrote, self._open_line = now, True, True
            return
        if now - self._last >= self.every_s:
            self.stream.write(self.line() + "\n")
            self.stream.flush()
            self._last, self._wrote = now, True

    def close(self, ended: str = "done") -> None:
        """End the progress display: a terminal line is cleared; off a terminal,
        a last line is written if any was (so a log shows the end), marked
        ``(done)``, or how the work ``ended`` instead (``interrupted``)."""
        if self.quiet:
            return
        if self.tty and self._open_line:
            self.stream.write("\r\033[K")
            self.stream.flush()
            self._open_line = False
        elif not self.tty and self._wrote:
            self.stream.write(f"{self.line()} ({ended})\n")
            self.stream.flush()
            self._wrote = False

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, kind: type[BaseException] | None, *exc: object) -> None:
        # Work cut short is not done: Ctrl-C says so, any other error is reported by its own line.
        self.close("done" if kind is None else "interrupted" if issubclass(kind, KeyboardInterrupt) else "stopped")
