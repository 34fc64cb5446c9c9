"""Demonstration importers: other tools' recordings -> an `.asp` header and demonstration CSV.

Takes: a format's recordings (one episode per file, in the order given),
its optional extra inputs (pips: an operator library) and a
:class:`~ldips.lang.diagnostics.Diagnostics` collector.
Returns: :class:`Imported` (the header, its text, the CSV text, the counts
the command reports), or None with the errors in the collector.

:data:`FORMATS` is the registry: each :class:`Format` says how ``ldips
import FORMAT`` is written (read without importing the format's module, so
``ldips --help`` stays fast) and names the function that imports it. A new
format is one entry here plus its module.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field

from ldips.lang.diagnostics import DEFAULT_MAX_SHOWN, Diagnostics
from ldips.lang.header import Header
from ldips.lang.source import SourceFile


@dataclass(frozen=True)
class Imported:
    """What an import produces: the header (typed and as text) and the demonstrations as CSV."""

    header: Header
    header_text: str
    csv: Iterable[str]  # the CSV text, in pieces (a long recording is never one string)
    rows: int
    episodes: int
    #: what the summary says of the demonstrations: ``"40 decisions in 2 episodes"``
    counts: str
    #: what the command's JSON says beyond the counts: after ``episodes`` (rosbag: its
    #: messages) and at the end (pips: its ``ops``)
    more_counts: Mapping[str, object] = field(default_factory=dict)
    facts: Mapping[str, object] = field(default_factory=dict)
    #: what the summary line says after the header's counts (pips: ``, ops +, -``)
    summary: str = ""


@dataclass(frozen=True)
class ExtraInput:
    """An input file a format takes besides its recordings (``--library``, ``--map``)."""

    option: str  # as the command line writes it
    name: str  # the key the import function receives it under
    help: str
    required: bool = False
    stdin: bool = False  # it may be - (standard input)


#: ``(recordings, extra inputs by name (None: not given), diagnostics, progress) -> Imported | None``;
#: recordings are text files read (``SourceFile``) or, for binary formats, paths.
Run = Callable[[Sequence[SourceFile] | Sequence[str], Mapping[str, SourceFile | None], Diagnostics,
                Callable[[int], None] | None], "Imported | None"]


@dataclass(frozen=True)
class Format:
    """One format: its ``ldips import`` command and the function that imports it (``module:function``)."""

    name: str
    run: str
    help: str  # the command's help: a sentence, a blank line, more
    recordings: str = "files"  # the name of the recordings argument (``EXAMPLES...``)
    #: the recordings are binary (or folders): the function gets their paths and reads them itself
    binary: bool = False
    extras: tuple[ExtraInput, ...] = ()
    #: --max-errors' default, and why (a format that limits its errors per file itself shows all)
    max_errors: int = DEFAULT_MAX_SHOWN
    max_errors_why: str = ""
    #: what its progress counts (the command then takes --quiet); None: no progress
    progress: str | None = None

    def importer(self) -> Run:
        module, _, name = self.run.partition(":")
        found: Run = getattr(importlib.import_module(module), name)
        return found


FORMATS: tuple[Format, ...] = (
    Format("pips", "ldips.data.importers.pips:run",
           "Import pips JSON EXAMPLES (one episode per file) as a CSV and an .asp header.\n\n"
           "Both files are written, atomically, or neither.",
           recordings="examples",
           extras=(ExtraInput("--library", "library", "pips operator library (JSON) for the `ops` line"),),
           max_errors=0, max_errors_why="; each pips file reports at most 20 errors itself (E609)"),
    Format("rosbag", "ldips.data.importers.rosbag:run",
           "Import ROS bags (ROS 1 .bag, ROS 2 sqlite3 or MCAP) as a CSV and an .asp header.\n\n"
           "Each bag is an episode, or the map's [episodes] topic splits them. At\n"
           "every decision (rate_hz) each input and the action take the value of their\n"
           "last message (zero-order hold). Both files are written, atomically, or\n"
           "neither. Needs rosbags (pip install 'ldips[ros]'); no ROS installation.",
           recordings="bags", binary=True,
           extras=(ExtraInput("--map", "map", "the map (TOML): per input a topic, a field path and a unit; the "
                              "action's topic; the decision rate", required=True, stdin=True),),
           progress="messages"),
)
BY_NAME: dict[str, Format] = {f.name: f for f in FORMATS}
