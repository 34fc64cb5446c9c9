"""Diagnostics: one registry of error codes, a collector, and two renderings.

Every stage reports problems by appending to a :class:`Diagnostics`
collector instead of printing or raising; the CLI renders the collection
once, as GNU-style text with a caret line or as JSON.

Codes are banded by stage: E1xx syntax, E2xx types and dimensions, E3xx
holes, E4xx demonstrations, E5xx synthesis, E6xx tasks and imports.
Warnings use the same numbers with a ``W`` prefix.

The exit statuses every command shares live here too (:data:`EXIT_OK` ...),
with :data:`EXIT_CODES_HELP`, the paragraph each command's ``--help`` ends
with.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field

from ldips.lang import holes
from ldips.lang.source import NO_SPAN, SourceFile, Span

# -- exit statuses (ASP_LANGUAGE.md section 6) ------------------------------------
EXIT_OK = 0  # success
EXIT_ERRORS = 1  # the input has errors; diagnostics were printed
EXIT_USAGE = 2  # usage error, unreadable input, unwritable output, missing optional package
EXIT_UNMET = 3  # synthesis or repair below --min-accuracy; the best program is still written, marked
EXIT_INTERRUPTED = 130  # Ctrl-C

#: The end of every command's --help.
EXIT_CODES_HELP = (
    "Exit status: 0 success; 1 the input has errors (diagnostics were printed); "
    "2 usage error, unreadable input, unwritable output or a missing optional package; "
    "3 below --min-accuracy (synth, repair: the best program is still written, marked); "
    "130 interrupted."
)

#: Diagnostics shown by default (``--max-errors``); the rest are counted.
DEFAULT_MAX_SHOWN = 20
#: Diagnostics a collector keeps; beyond this, only counted (a file with a
#: million bad cells must not need a million objects to say so).
MAX_KEPT = 10_000

#: code -> message template (``str.format`` fields). Messages are lowercase.
MESSAGES: dict[str, str] = {
    # -- syntax --------------------------------------------------------------
    "E100": "syntax error: unexpected {found}; expected {expected}",
    "E101": "syntax error: unexpected character {char!r}; expected {expected}",
    "E102": "syntax error: unexpected end of file; expected {expected}",
    "E103": f"malformed hole {{text!r}}: holes are {holes.listing()}, optionally named ({holes.KINDS[0].text}_kick)",
    "E104": "malformed number {text!r}",
    "E110": "{message}",  # a unit in a declaration
    "E111": "expression nested {depth} levels deep; ldips accepts at most {limit}: split it into simpler conditions",
    "E113": "{message}",  # an input's range (`in [lo, hi]`)
    "E112": "{count} terms joined by `{op}` in one chain; ldips accepts at most {limit} (this is length, not nesting): shorten the condition{hint}",
    # -- header --------------------------------------------------------------
    "E200": "undeclared name {name!r}{hint}",
    "E201": "cannot compare {left} with {right}",
    "E202": "cannot {verb} {left} and {right}",
    "E203": "{func}() expects {expected}, found {found}",
    "E204": "{func}() takes {n} argument{s}, found {found}",
    "E205": "expected a condition here, found {found}",
    "E206": "expected a scalar expression here, found {found}",
    "E207": "`start` can only be compared with an action name (start == A, start != A); found {found}",
    "E208": "unknown action {name!r}; declared actions are {actions}",
    "E209": "{what} {name!r} is declared twice",
    "E210": "unknown operator {name!r} in `ops`; known operators are {known}",
    "E211": "unknown function {name!r}; built-in functions are {known}",
    "E212": "`{op}` cannot combine {left} and {right}{hint}",
    "E213": "{func}() needs a dimension with even exponents, found {found}",
    "E214": "{message}",
    "E215": "`.{field}` takes a vector, found {found}",
    "E216": "`{op}` compares actions; use it only as start == A or start != A",
    "E217": "{name!r} is a keyword and cannot be declared as {what}",
    "W218": "branch can never be reached: an earlier condition is always true",
    "W219": "`{comparison}` is {always}: {feature} is {range}{unit}",
    "E220": "{message}",  # an `assert` line (ldips verify)
    "E221": "{message}",  # an `observe` line, or a motor rule's unknown command
    "E222": "{message}",  # a motor rule's expected value or standard deviation
    "E223": "{message}",  # an action without a motor rule
    # -- holes ---------------------------------------------------------------
    "E300": "`?x` stands for a threshold and may only be one side of a comparison",
    "E301": "hole {hole} must be {first} here and {second} elsewhere",
    "E302": "the dimension of {hole} cannot be inferred: {why}",
    "E303": "`?b` stands for a whole condition and cannot be used inside an expression",
    "E304": "program has holes ({holes}); fill them with `ldips synth` first",
    # -- demonstrations ------------------------------------------------------
    "E400": "{message}",
    "E401": "column {column!r}: {value!r} is not a number",
    "E402": "column {column!r}: {value!r} is not a boolean (true/false/1/0)",
    "E403": "column {column!r}: {value!r} is not a declared action; declared actions are {actions}",
    "E404": "missing column {column!r} for {what}",
    "E405": "column {column!r}: unit {unit} does not match the declared {declared}",
    "E406": "row has {found} fields, the header has {expected}",
    "E407": "column {column!r}: {value!r} is not finite",
    "E408": "no demonstrations: the file has no data rows",
    "E409": "column {column!r} appears twice",
    "E410": "column {column!r}: {message}",
    "W411": "column {column!r} is not an input of the sketch and is ignored",
    "W412": "contradictory demonstrations: rows {rows} have the same state and start but next actions {actions}; no program can decide all of them as demonstrated",
    "W413": "column {column!r} has no unit; taken as dimensionless",
    # -- synthesis -----------------------------------------------------------
    "E500": "{message}",
    "W501": "{message}",
    "E510": "{message}",  # learning from unlabeled demonstrations (ldips.unlabeled)
    "W511": "the log-likelihood got worse at iteration {number} ({before:.2f} -> {after:.2f}); "
            "kept iteration {kept}'s program",
    "W502": "feature search truncated at depth {depth}, size {size}: the {budget} MB memory budget holds {kept} features; {rest} (raise --memory)",
    "W503": "feature search stopped at depth {depth}, size {size}: out of memory with {kept} features kept; {rest}",
    "W504": "feature search stopped at depth {depth}, size {size} when time ran out (--timeout), with {kept} features kept; {rest}",
    "W505": "with --no-dim-pruning the program found is not dimensionally correct ({problems}): it is written, marked, "
            "for the ablation, but `ldips check` rejects it (exit 3)",
    # -- tasks, import -------------------------------------------------------
    "E600": "{message}",
    # pips import (ldips.data.importers.pips): every message starts with where it is,
    # "element 17, key 'bot_pose'" (elements of the JSON list count from 0).
    "E602": "not valid JSON: {message}",
    "E603": "the top level must be a JSON list of {what}, found {found}",
    "E604": "{where}: missing {what}",
    "E605": "{where}: {message}",
    "E606": "{where}: {message}",
    "E607": "{where}: unknown STATE {name!r}; pips STATE entries are 'start' (the action being executed) and 'output' (the action chosen)",
    "E608": "{where}: {name!r} cannot be {what} in ldips: {why}",
    "E609": "{count} more errors in this file are not shown",
    "E610": "{message}",
    "E611": "library {where}: {message}",
    "W612": "skipped list-valued key{s} {names} ({count} examples): lists of objects such as obstacles are not supported",
    "W613": "library {where}: pips operator {op!r} has no ldips counterpart; left out of the `ops` line",
    "W614": "library {where}: {message}",
    "W615": "pips operator {op!r} maps to `{ours}`, {message}",
    # rosbag import (ldips.data.importers.rosbag): located in the map file.
    "E620": "{message}",
    "E621": "{message}",
    "W622": "unknown key {key!r} is ignored; the keys here are {known}",
    "E623": "[inputs.{input}] unit: {message}",
    "E624": "topic {topic!r} is not in {bag}; its topics are {known}",
    "E625": "field {path!r} of {topic} ({msgtype}): {why}",
    "E626": "topic {topic!r} in {bag}: cannot read its message type {msgtype}: {why}",
    "E627": "no action messages: topic {topic!r} has none in {where}",
    "W628": "{count} decision{s} dropped: they came before the first message on {topic} (input {input}) in their episode",
    "E629": "action {label!r} at {time:.3f} s in {bag} is not a declared action; the actions are {known}",
    "E632": "input {input!r} {message}",
    "E633": "{message}",
}


@dataclass(frozen=True, slots=True)
class Diagnostic:
    """One located problem."""

    code: str
    message: str
    file: str
    span: Span = NO_SPAN
    notes: tuple[str, ...] = ()

    @property
    def severity(self) -> str:
        return "warning" if self.code.startswith("W") else "error"

    def as_json(self) -> dict[str, object]:
        return {
            "file": self.file,
            "line": self.span.line,
            "column": self.span.column,
            "end_line": self.span.end_line,
            "end_column": self.span.end_column,
            "code": self.code,
            "severity": self.severity,
            "message": self.message,
            "notes": list(self.notes),
        }


@dataclass
class Diagnostics:
    """A collector that stages append to; never raises on user error.

    At most :data:`MAX_KEPT` diagnostics are kept; later ones are only
    counted (:attr:`dropped`), so "and N more" stays exact.
    """

    items: list[Diagnostic] = field(default_factory=list)
    #: Diagnostics not kept, by severity ("error", "warning").
    dropped: dict[str, int] = field(default_factory=dict)

    def add(self, code: str, file: str, span: Span = NO_SPAN, notes: tuple[str, ...] = (), **fields: object) -> None:
        if len(self.items) >= MAX_KEPT:
            sev = "warning" if code.startswith("W") else "error"
            self.dropped[sev] = self.dropped.get(sev, 0) + 1
            return
        message = MESSAGES[code].format(**fields)
        self.items.append(Diagnostic(code, message, file, span, notes))

    @property
    def full(self) -> bool:
        """No more diagnostics are kept (later ones are only counted): callers
        may skip the work of locating them."""
        return len(self.items) >= MAX_KEPT

    def count_only(self, severity: str) -> None:
        """Count one more diagnostic of ``severity`` without keeping it (when :attr:`full`)."""
        self.dropped[severity] = self.dropped.get(severity, 0) + 1

    def extend(self, other: Diagnostics) -> None:
        room = max(MAX_KEPT - len(self.items), 0)
        self.items.extend(other.items[:room])
        for d in other.items[room:]:
            self.dropped[d.severity] = self.dropped.get(d.severity, 0) + 1
        for sev, k in other.dropped.items():
            self.dropped[sev] = self.dropped.get(sev, 0) + k

    @property
    def errors(self) -> list[Diagnostic]:
        return [d for d in self.items if d.severity == "error"]

    @property
    def has_errors(self) -> bool:
        return any(d.severity == "error" for d in self.items) or self.dropped.get("error", 0) > 0

    def count(self, severity: str) -> int:
        """Diagnostics of ``severity`` ("error" / "warning"), kept or not."""
        return sum(d.severity == severity for d in self.items) + self.dropped.get(severity, 0)

    def __iter__(self) -> Iterator[Diagnostic]:
        return iter(sorted(self.items, key=lambda d: (d.file, d.span, d.code)))

    def __len__(self) -> int:
        return len(self.items) + sum(self.dropped.values())


def shown(diags: Diagnostics, limit: int | None = DEFAULT_MAX_SHOWN) -> tuple[list[Diagnostic], dict[str, int]]:
    """The diagnostics to show (in order, at most ``limit``; None or 0: all) and how
    many of each severity are left out."""
    ordered = list(diags)
    keep = ordered if not limit else ordered[:limit]
    hidden = dict(diags.dropped)
    for d in ordered[len(keep):]:
        hidden[d.severity] = hidden.get(d.severity, 0) + 1
    return keep, {k: v for k, v in hidden.items() if v}


def more_line(hidden: Mapping[str, int]) -> str | None:
    """``and 37 more errors and 2 more warnings (--max-errors 0 shows all)``, or None."""
    parts = [f"{k} more {sev}{'s' if k != 1 else ''}" for sev, k in sorted(hidden.items()) if k]
    if not parts:
        return None
    return "and " + " and ".join(parts) + " not shown (--max-errors N shows N, 0 shows all)"


def render_all(diags: Diagnostics, sources: Mapping[str, SourceFile], limit: int | None = DEFAULT_MAX_SHOWN,
               max_echo: int = 0) -> list[str]:
    """Every diagnostic to show as text (:func:`render_text`), then the "and N more" line.

    ``max_echo``: source lines longer than this are not echoed under their
    diagnostic (0: any length); a minified JSON file is one line.
    """
    keep, hidden = shown(diags, limit)
    out = []
    for d in keep:
        src = sources.get(d.file)
        if src is not None and max_echo and d.span.line and len(src.line_text(d.span.line)) > max_echo:
            src = None
        out.append(render_text(d, src))
    more = more_line(hidden)
    if more:
        out.append(f"ldips: {more}")
    return out


def as_json(diags: Diagnostics, limit: int | None = DEFAULT_MAX_SHOWN) -> dict[str, object]:
    """``{"diagnostics": [...], "diagnostics_not_shown": N}`` (the count only when N > 0)."""
    keep, hidden = shown(diags, limit)
    obj: dict[str, object] = {"diagnostics": [d.as_json() for d in keep]}
    if hidden:
        obj["diagnostics_not_shown"] = sum(hidden.values())
    return obj


def render_text(diag: Diagnostic, source: SourceFile | None = None) -> str:
    """GNU-style ``FILE:LINE:COL: error[CODE]: message`` plus the source line and a caret."""
    where = diag.file
    if diag.span.line:
        where += f":{diag.span.line}"
        if diag.span.column:
            where += f":{diag.span.column}"
    out = [f"{where}: {diag.severity}[{diag.code}]: {diag.message}"]
    if source is not None and diag.span.line:
        text = source.line_text(diag.span.line).rstrip("\n").replace("\t", " ")
        if diag.span.line == diag.span.end_line:
            end = diag.span.end_column
        else:
            end = len(text) + 1
        start = max(diag.span.column, 1)
        width = max(end - start, 1)
        gutter = f"{diag.span.line:>4} | "
        out.append(gutter + text)
        out.append(" " * (len(gutter) - 2) + "| " + " " * (start - 1) + "^" + "~" * (width - 1))
    out.extend(f"  note: {n}" for n in diag.notes)
    return "\n".join(out)
