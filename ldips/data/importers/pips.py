"""Import: the authors' pips JSON demonstrations -> an ldips header and CSV columns.

Takes: the examples files (:class:`SourceFile`, one episode each, in the
order given), an optional pips operator library file, and a
:class:`Diagnostics` collector.
Returns: :class:`PipsImport` — the `.asp` header text and its checked
:class:`Header`, the demonstration columns in the :class:`ldips.data.demos.Demos`
conventions (``start``/``next`` action codes, one numpy array per input:
``num`` (n,), ``vec`` (n, 2), ``bool`` (n,)), an ``episode`` array (0-based
file index) and the pips operators that have no ldips counterpart; or
``None`` when any file has errors (every error is in the collector).

The pips format: an examples file is a JSON list; each element is one
decision, an object mapping a variable name to ``{"name", "type", "dim",
"value"}`` with type ``NUM`` (a number), ``VEC`` (``[x, y]``), ``BOOL`` or
``STATE``; the STATE entries ``start`` and ``output`` hold the action being
executed and the action chosen. Keys holding lists (obstacles) are skipped
with one warning. A library file is a JSON list of
``{"op", "inputType", "inputDim", "outputType", "outputDim"}``, one entry
per dimension instance; it becomes the header's ``ops`` line.

Errors are located: ``FILE:LINE:COL`` of the element (or of its key) and
``element 17, key 'bot_pose': ...`` in the message, elements counted from 0
as in the JSON list. At most :data:`MAX_ERRORS` are reported per file.
"""

from __future__ import annotations

import bisect
import json
import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ldips.data.importers import Imported
from ldips.lang import ops
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.dims import DIMENSIONLESS, Dim
from ldips.lang.header import KEYWORDS, Header
from ldips.lang.ops import Mismatch
from ldips.lang.source import NO_SPAN, SourceFile, Span

MAX_ERRORS = 20
_IDENT = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")
_WS = re.compile(r"[ \t\n\r]*")


def _skip_ws(text: str, pos: int) -> int:
    """The offset of the first non-blank character at or after ``pos``."""
    m = _WS.match(text, pos)
    assert m is not None  # the pattern matches the empty string
    return m.end()

#: Column names the CSV reader gives a meaning of its own (ASP_LANGUAGE.md section 5;
#: ``predicted`` is what ``ldips eval --predictions`` adds).
_RESERVED_COLUMNS = frozenset({"episode", "t", "start", "next", "predicted"})
_KINDS = ("NUM", "VEC", "BOOL")
_STATES = {"start": "the action being executed", "output": "the action chosen"}

_KIND = {"NUM": "num", "VEC": "vec"}


@dataclass(frozen=True)
class PipsImport:
    """What an import produces: a header and the demonstrations, column-wise."""

    header_text: str
    header: Header
    start: np.ndarray  # int64 (n,), codes into header.actions
    next: np.ndarray  # int64 (n,)
    inputs: Mapping[str, np.ndarray] = field(repr=False)
    episode: np.ndarray = field(repr=False)  # int64 (n,): index of the examples file
    #: pips operators in the library that ldips has no counterpart for.
    unsupported: tuple[str, ...] = ()
    #: list-valued keys that were skipped (obstacles).
    skipped: tuple[str, ...] = ()

    @property
    def rows(self) -> int:
        return int(self.start.shape[0])

    def csv_text(self) -> str:
        """The demonstrations in the section-5 CSV format, units in the column names."""
        from ldips.data.demos import to_csv

        return to_csv(self.header, self.start, self.next, self.inputs, self.episode)


def run(sources: Sequence[SourceFile] | Sequence[str], extras: Mapping[str, SourceFile | None], diags: Diagnostics,
        progress: Callable[[int], None] | None = None) -> Imported | None:
    """``ldips import pips`` (:data:`ldips.data.importers.FORMATS`): the examples, and the
    library (``--library``) when given, as an :class:`~ldips.data.importers.Imported`."""
    files = [s for s in sources if isinstance(s, SourceFile)]  # a text format: the examples were read
    library = extras.get("library")
    got = import_pips(files, library, diags)
    if got is None:
        return None
    h, n = got.header, len(files)
    return Imported(h, got.header_text, [got.csv_text()], got.rows, n,
                    counts=f"{got.rows} decisions in {n} episode{'s' if n > 1 else ''}",
                    facts={"ops": list(h.ops) if library else None},
                    summary=f", ops {', '.join(h.ops)}" if library else "")


def import_pips(sources: list[SourceFile], library: SourceFile | None, diags: Diagnostics) -> PipsImport | None:
    """Read pips examples (one episode per file) and an optional library; None on errors."""
    state = _Examples(diags)
    if not sources:
        diags.add("E610", "<pips>", message="no examples files given")
        return None
    for episode, src in enumerate(sources):
        state.read_file(src, episode)
    ops_line: tuple[str, ...] | None = None
    unsupported: tuple[str, ...] = ()
    if library is not None:
        got = _read_library(library, diags)
        if got is not None:
            ops_line, unsupported = got
    if state.skipped:
        names = sorted(state.skipped)
        first_file = state.skipped_file or sources[0].name
        diags.add("W612", first_file, s="s" if len(names) > 1 else "", names=", ".join(map(repr, names)),
                  count=state.skipped_rows)
    if state.failed or (library is not None and ops_line is None):
        return None
    if state.rows == 0:
        return None
    if not state.final_checks(sources):
        return None
    text = _header_text(sources, library, state, ops_line, unsupported)
    header = _check_header(text, diags)
    if header is None:
        return None
    codes = {a: i for i, a in enumerate(header.actions)}
    inputs: dict[str, np.ndarray] = {}
    for name, var in state.vars.items():
        if var.kind == "BOOL":
            inputs[name] = np.array(var.values, dtype=bool)
        else:
            inputs[name] = np.array(var.values, dtype=np.float64).reshape((state.rows, 2) if var.kind == "VEC" else (state.rows,))
    return PipsImport(
        header_text=text,
        header=header,
        start=np.array([codes[a] for a in state.start], dtype=np.int64),
        next=np.array([codes[a] for a in state.output], dtype=np.int64),
        inputs=inputs,
        episode=np.array(state.episode, dtype=np.int64),
        unsupported=unsupported,
        skipped=tuple(sorted(state.skipped)),
    )


# -- reading a JSON list with the position of every element ----------------------------------
class _File:
    """One JSON file's elements with their offsets, and its located, capped errors."""

    def __init__(self, source: SourceFile, diags: Diagnostics) -> None:
        self.source = source
        self.diags = diags
        self.text = source.text[1:] if source.text.startswith("\ufeff") else source.text
        self.errors = 0
        self._newlines: list[int] | None = None

    @property
    def name(self) -> str:
        return self.source.name

    # Spans are computed only for reported problems: the newline index is built lazily.
    def span_at(self, offset: int, length: int = 1) -> Span:
        if self._newlines is None:
            self._newlines = [m.start() for m in re.finditer("\n", self.text)]
        line = bisect.bisect_left(self._newlines, offset)
        col = offset - (self._newlines[line - 1] + 1 if line else 0) + 1
        return Span(line + 1, col, line + 1, col + max(length, 1))

    def key_span(self, start: int, end: int, key: str) -> Span:
        """The span of ``"key"`` inside an element (the element's start if not found)."""
        quoted = json.dumps(key, ensure_ascii=False)
        at = self.text.find(quoted, start, end)
        return self.span_at(at, len(quoted)) if at >= 0 else self.span_at(start)

    def error(self, code: str, span: Span = NO_SPAN, **fields: Any) -> None:
        self.errors += 1
        if self.errors <= MAX_ERRORS:
            self.diags.add(code, self.name, span, **fields)

    def finish(self) -> None:
        if self.errors > MAX_ERRORS:
            # Located at the end of the file so that it is listed after the errors shown.
            self.diags.add("E609", self.name, self.span_at(max(len(self.text) - 1, 0)), count=self.errors - MAX_ERRORS)

    def elements(self, what: str) -> list[tuple[Any, int, int]] | None:
        """The top-level list's elements as ``(value, start offset, end offset)``.

        The list is walked one element at a time with the C decoder
        (``raw_decode``), which is as fast as ``json.loads`` and keeps each
        element's position for located errors.
        """
        text = self.text
        decoder = json.JSONDecoder()
        pos = _skip_ws(text, 0)
        if pos == len(text):
            self.error("E603", self.span_at(0), what=what, found="an empty file")
            return None
        if text[pos] != "[":
            try:
                value = json.loads(text)
            except (ValueError, RecursionError):
                value = _NOT_JSON
            if value is _NOT_JSON:
                self._decode_error(decoder, pos)
            else:
                self.error("E603", self.span_at(pos), what=what, found=_json_kind(value))
            return None
        out: list[tuple[Any, int, int]] = []
        pos = _skip_ws(text, pos + 1)
        if text.startswith("]", pos):
            return self._tail(pos + 1, out)
        while True:
            try:
                value, end = decoder.raw_decode(text, pos)
            except json.JSONDecodeError as e:
                self._json_error(e)
                return None
            except (ValueError, RecursionError) as e:  # over-long integers, absurd nesting
                self.error("E602", self.span_at(pos), message=f"element {len(out)}: {_short(e)}")
                return None
            out.append((value, pos, end))
            pos = _skip_ws(text, end)
            if text.startswith(",", pos):
                pos = _skip_ws(text, pos + 1)
                continue
            if text.startswith("]", pos):
                return self._tail(pos + 1, out)
            found = "end of file" if pos >= len(text) else repr(text[pos])
            self.error("E602", self.span_at(pos), message=f"expected ',' or ']' after element {len(out) - 1}, found {found}")
            return None

    def _tail(self, pos: int, out: list[tuple[Any, int, int]]) -> list[tuple[Any, int, int]] | None:
        pos = _skip_ws(self.text, pos)
        if pos < len(self.text):
            self.error("E602", self.span_at(pos), message="extra data after the closing ']' of the list")
            return None
        return out

    def _decode_error(self, decoder: json.JSONDecoder, pos: int) -> None:
        try:
            decoder.raw_decode(self.text, pos)
        except json.JSONDecodeError as e:
            self._json_error(e)
            return
        except (ValueError, RecursionError) as e:
            self.error("E602", self.span_at(pos), message=_short(e))
            return
        self.error("E602", self.span_at(pos), message="extra data after the first value")

    def _json_error(self, e: json.JSONDecodeError) -> None:
        self.error("E602", Span(e.lineno, e.colno, e.lineno, e.colno + 1), message=f"{e.msg} (line {e.lineno}, column {e.colno})")


_NOT_JSON = object()


def _short(e: BaseException) -> str:
    if isinstance(e, RecursionError):
        return "nested too deeply"
    return str(e).split("\n")[0][:200]


def _json_kind(v: object) -> str:
    if v is None:
        return "null"
    if isinstance(v, bool):
        return "a boolean"
    if isinstance(v, (int, float)):
        return "a number"
    if isinstance(v, str):
        return "a string"
    if isinstance(v, list):
        return "a list"
    return "an object"


def _show(v: object) -> str:
    """A short JSON rendering of a bad value for a message."""
    try:
        text = json.dumps(v)
    except (TypeError, ValueError):
        text = repr(v)
    return text if len(text) <= 40 else text[:37] + "..."


def _found(v: object) -> str:
    """``a string "far"``, ``a list [1]``, ``null``: what was found instead, for a message."""
    return "null" if v is None else f"{_json_kind(v)} {_show(v)}"


def _is_number(v: object) -> bool:
    # bool is an int in Python; in JSON `true` is not a number.
    return isinstance(v, (int, float)) and not isinstance(v, bool)


_DIMS: dict[tuple, Dim] = {}


def _parse_dim(v: object) -> Dim | None:
    """``[L, T, M]`` as integers (``1.0`` accepted), or None."""
    if type(v) is list and len(v) == 3 and type(v[0]) is type(v[1]) is type(v[2]) is int:
        key = (v[0], v[1], v[2])
        dim = _DIMS.get(key)
        if dim is None:
            dim = Dim(*key)
            if len(_DIMS) < 256:  # a file has a handful of distinct dims; bound the cache anyway
                _DIMS[key] = dim
        return dim
    if not isinstance(v, list) or len(v) != 3 or not all(_is_number(x) for x in v):
        return None
    if not all(math.isfinite(x) and float(x).is_integer() for x in v):
        return None
    return Dim(*(int(x) for x in v))


def _describe_dim(d: Dim) -> str:
    return f"{list(d.exponents)} ({d.describe()})"


# -- examples ----------------------------------------------------------------------------------
@dataclass
class _Var:
    kind: str  # NUM | VEC | BOOL
    dim: Dim
    first: str  # "file.json element 3", for messages about inconsistencies
    values: list = field(default_factory=list)


class _Examples:
    """Accumulates the rows of all examples files; reports into the collector."""

    def __init__(self, diags: Diagnostics) -> None:
        self.diags = diags
        self.vars: dict[str, _Var] = {}
        self.start: list[str] = []
        self.output: list[str] = []
        self.episode: list[int] = []
        self.actions: dict[str, None] = {}  # ordered: first appearance
        self.skipped: set[str] = set()
        self.skipped_rows = 0
        self.skipped_file: str | None = None
        self.bad_names: set[str] = set()
        self.keys_seen: set[str] = set()
        self.failed = False
        self.rows = 0  # rows kept (they stop accumulating at the first error)
        self.elements = 0  # elements read, in all files so far

    def read_file(self, source: SourceFile, episode: int) -> None:
        f = _File(source, self.diags)
        elements = f.elements("examples (one object per decision)")
        if elements is not None and not elements:
            f.error("E610", f.span_at(0), message="no examples: the list is empty")
        if elements:
            for index, (obj, start, end) in enumerate(elements):
                self.element(f, episode, index, obj, start, end)
        f.finish()
        if f.errors:
            self.failed = True

    def element(self, f: _File, episode: int, index: int, obj: Any, start: int, end: int) -> None:
        where = f"element {index}"
        if not isinstance(obj, dict):
            f.error("E605", f.span_at(start), where=where,
                    message=f"expected an object mapping variable names to {{name, type, dim, value}}, found {_json_kind(obj)}")
            return
        errors_before = f.errors
        self.elements += 1
        states: dict[str, str] = {}
        row: dict[str, object] = {}
        seen: set[str] = set()
        skipped_here = False
        for key, entry in obj.items():
            at = f"{where}, key {key!r}"
            if isinstance(entry, list):
                self.skipped.add(key)
                skipped_here = True
                if self.skipped_file is None:
                    self.skipped_file = f.name
                continue
            seen.add(key)
            first_time = key not in self.keys_seen
            self.keys_seen.add(key)
            if not isinstance(entry, dict):
                f.error("E605", f.key_span(start, end, key), where=at,
                        message=f"expected an object {{name, type, dim, value}}, found {_found(entry)}")
                continue
            typ = entry.get("type")
            if "type" not in entry:
                f.error("E604", f.key_span(start, end, key), where=at, what="field 'type' (NUM, VEC, BOOL or STATE)")
                continue
            name = entry.get("name", key)
            if name != key:
                f.error("E605", f.key_span(start, end, key), where=at,
                        message=f"the entry's name is {_show(name)} but its key is {key!r}; they must agree")
                continue
            if "value" not in entry:
                f.error("E604", f.key_span(start, end, key), where=at, what="field 'value'")
                continue
            value = entry["value"]
            if key in _STATES and typ != "STATE":
                f.error("E605", f.key_span(start, end, key), where=at,
                        message=f"{key!r} is the STATE entry for {_STATES[key]}; found type {_show(typ)}")
                continue
            if typ == "STATE":
                if key not in _STATES:
                    f.error("E607", f.key_span(start, end, key), where=at, name=key)
                    continue
                action = self.action_name(f, lambda: f.key_span(start, end, key), at, value)
                if action is not None:
                    states[key] = action
                continue
            if typ not in _KINDS:
                f.error("E605", f.key_span(start, end, key), where=at,
                        message=f"unknown type {_show(typ)}; pips types are NUM, VEC, BOOL and STATE")
                continue
            if typ == "BOOL":
                dim = DIMENSIONLESS  # pips writes [0, 0, 0]; nothing to check
            elif "dim" not in entry:
                f.error("E604", f.key_span(start, end, key), where=at, what="field 'dim' ([length, time, mass] exponents)")
                continue
            else:
                parsed_dim = _parse_dim(entry["dim"])
                if parsed_dim is None:
                    f.error("E605", f.key_span(start, end, key), where=at,
                            message=f"'dim' must be three integer exponents [length, time, mass], found {_show(entry['dim'])}")
                    continue
                dim = parsed_dim
            var = self.vars.get(key)
            if var is None:
                if not self.input_name_ok(f, f.key_span(start, end, key), at, key):
                    continue
                var = _Var(typ, dim, f"{f.name} element {index}")
                if first_time and self.elements > 1:
                    earlier = self.elements - 1
                    f.error("E606", f.key_span(start, end, key), where=at, message=(
                        f"the variable first appears here; the {earlier} earlier example{'s' if earlier > 1 else ''} "
                        "do not have it (every example must give every variable)"))
                self.vars[key] = var
            elif var.kind != typ or var.dim != dim:
                here = typ if typ == "BOOL" else f"{typ} {_describe_dim(dim)}"
                there = var.kind if var.kind == "BOOL" else f"{var.kind} {_describe_dim(var.dim)}"
                f.error("E606", f.key_span(start, end, key), where=at,
                        message=f"is {here} here but {there} in {var.first}")
                continue
            parsed = _value(typ, value)
            if isinstance(parsed, str):
                f.error("E605", f.key_span(start, end, key), where=at, message=parsed)
                continue
            row[key] = parsed
        for key, meaning in _STATES.items():
            if key not in seen:
                f.error("E604", f.span_at(start), where=where, what=f"the STATE entry {key!r} ({meaning})")
        for key, var in self.vars.items():
            if key not in seen:
                f.error("E604", f.span_at(start), where=where, what=f"key {key!r} (first given in {var.first})")
        if f.errors != errors_before or self.failed or len(states) != 2:
            # Rows stop accumulating after the first error: nothing will be written.
            self.failed = True
            return
        for key in ("start", "output"):
            self.actions.setdefault(states[key])
        self.start.append(states["start"])
        self.output.append(states["output"])
        self.episode.append(episode)
        for key, var in self.vars.items():
            var.values.append(row[key])
        self.rows += 1
        if skipped_here:
            self.skipped_rows += 1

    def action_name(self, f: _File, span: Callable[[], Span], at: str, value: object) -> str | None:
        """A STATE value checked as an action name (``span`` is computed only for a report)."""
        if type(value) is str and value in self.actions:  # the common case, fast
            return value
        if not isinstance(value, str):
            f.error("E605", span(), where=at, message=f"a STATE value is an action name (a string), found {_found(value)}")
            return None
        if not _IDENT.match(value) or value in KEYWORDS:
            why = "it is a keyword of the language" if value in KEYWORDS else \
                "action names are identifiers (letters, digits and _, not starting with a digit)"
            if value not in self.bad_names:  # one report per name, not one per row
                self.bad_names.add(value)
                f.error("E608", span(), where=at, name=value, what="an action name", why=why)
            self.failed = True
            return None
        return value

    def input_name_ok(self, f: _File, span: Span, at: str, key: str) -> bool:
        if _IDENT.match(key) and key not in KEYWORDS and key not in _RESERVED_COLUMNS:
            return True
        if key in KEYWORDS:
            why = "it is a keyword of the language"
        elif key in _RESERVED_COLUMNS:
            why = f"the demonstration CSV reserves the column name {key!r}; rename the variable"
        else:
            why = "input names are identifiers (letters, digits and _, not starting with a digit)"
        if key not in self.bad_names:
            self.bad_names.add(key)
            f.error("E608", span, where=at, name=key, what="an input name", why=why)
        self.failed = True
        return False

    def final_checks(self, sources: list[SourceFile]) -> bool:
        """Checks over all files at once: enough actions, no name used twice."""
        first = sources[0].name
        ok = True
        if len(self.actions) < 2:
            self.diags.add("E610", first, message=(
                f"only one action ({next(iter(self.actions))}) appears in the examples; "
                "a policy chooses among two or more"))
            ok = False
        for name in self.vars:
            if name in self.actions:
                self.diags.add("E610", first, message=f"{name!r} names both an input and an action; rename one of them")
                ok = False
        return ok


def _value(kind: str, v: object) -> object:
    """The value of a NUM/VEC/BOOL entry, or the message saying why it is not one."""
    if kind == "NUM":
        if not isinstance(v, (int, float)) or isinstance(v, bool):  # _is_number, spelled out for the type checker
            return f"a NUM value is a number, found {_found(v)}"
        x = float(v)
        return x if math.isfinite(x) else f"a NUM value must be finite, found {_show(v)}"
    if kind == "VEC":
        if not isinstance(v, list) or len(v) != 2 or not all(_is_number(c) for c in v):
            return f"a VEC value is a list of two numbers [x, y], found {_found(v)}"
        x, y = float(v[0]), float(v[1])
        return (x, y) if math.isfinite(x) and math.isfinite(y) else f"a VEC value must be finite, found {_show(v)}"
    if not isinstance(v, bool):
        return f"a BOOL value is true or false, found {_found(v)}"
    return v


# -- the operator library ------------------------------------------------------------------------
def _read_library(source: SourceFile, diags: Diagnostics) -> tuple[tuple[str, ...], tuple[str, ...]] | None:
    """The ``ops`` of a library file and its operators that ldips lacks; None on errors."""
    f = _File(source, diags)
    elements = f.elements("operators ({op, inputType, inputDim, outputType, outputDim})")
    names: dict[str, None] = {}  # the `ops` line, in library order
    unsupported: dict[str, None] = {}
    squared_noted: set[str] = set()
    for index, (entry, start, end) in enumerate(elements or ()):
        where = f"entry {index}"
        if not isinstance(entry, dict):
            f.error("E611", f.span_at(start), where=where, message=f"expected an object {{op, inputType, inputDim, outputType, outputDim}}, found {_json_kind(entry)}")
            continue
        op = entry.get("op")
        if not isinstance(op, str):
            msg = "missing field 'op'" if "op" not in entry else f"'op' is an operator name (a string), found {_show(op)}"
            f.error("E611", f.span_at(start), where=where, message=msg)
            continue
        at = f.key_span(start, end, "op")  # reports point at the entry's "op"
        alias = ops.PIPS.get(op)
        label = f"{where} ({op})"
        if alias is None:
            if op not in unsupported:
                diags.add("W613", f.name, at, where=label, op=op)
            unsupported.setdefault(op)
            continue
        ours, squared = alias[0].name, alias[1]
        names.setdefault(ours)
        signature = _declared_signature(f, entry, start, label)
        if signature is None:
            continue
        if signature is not _UNDECLARED:
            in_types, in_dims, out_type, out_dim = signature
            true = _true_signature(op, in_types, in_dims)
            args = ", ".join(f"{t} {d.unit()}" for t, d in zip(in_types, in_dims))
            if isinstance(true, str):
                diags.add("W614", f.name, at, where=label,
                          message=f"{op}({args}) {true}; ldips uses `{ours}` only where its own dimension rules allow")
            elif (out_type, out_dim) != true:
                t_type, t_dim = true
                diags.add("W614", f.name, at, where=label, message=(
                    f"declares the result of {op}({args}) as {out_type} {out_dim.describe()}, "
                    f"but it is {t_type} {t_dim.describe()}; using {t_dim.describe()}"))
        if squared is not None and op not in squared_noted:
            squared_noted.add(op)
            dims = ""
            if signature is not _UNDECLARED:
                d = signature[1][0]
                dims = f" ({(d ** 2).describe()} for {d.describe()} vectors, where `{ours}` gives {d.describe()})"
            diags.add("W615", f.name, at, op=op, ours=ours, message=(
                f"which is not squared: {op} is {squared}{dims}; "
                f"a pips threshold t on {op} is sqrt(t) on `{ours}`"))
    f.finish()
    if f.errors or elements is None:
        return None
    if not elements:
        diags.add("E610", f.name, f.span_at(0), message="the library is empty; leave out --library to use every ldips operator")
        return None
    if not names:
        diags.add("E610", f.name, f.span_at(0), message=(
            "no operator of the library has an ldips counterpart, so the `ops` line would be empty; "
            "leave out --library to use every ldips operator"))
        return None
    return tuple(names), tuple(unsupported)


_UNDECLARED = object()


def _declared_signature(f: _File, entry: dict, start: int, label: str):  # noqa: ANN202
    """``(input types, input dims, output type, output dim)`` as the entry declares them;
    ``_UNDECLARED`` when it declares none; None (reported) when they are malformed."""
    keys = ("inputType", "inputDim", "outputType", "outputDim")
    if not any(k in entry for k in keys):
        return _UNDECLARED
    missing = [k for k in keys if k not in entry]
    if missing:
        f.error("E611", f.span_at(start), where=label, message=f"missing field{'s' if len(missing) > 1 else ''} {', '.join(map(repr, missing))}")
        return None
    in_types, in_dims_raw, out_type, out_dim_raw = (entry[k] for k in keys)
    types_ok = isinstance(in_types, list) and all(t in _KINDS for t in in_types) and out_type in _KINDS
    in_dims = [_parse_dim(d) for d in in_dims_raw] if isinstance(in_dims_raw, list) else None
    out_dim = _parse_dim(out_dim_raw)
    if not types_ok:
        f.error("E611", f.span_at(start), where=label,
                message=f"types are NUM, VEC or BOOL; found inputType {_show(in_types)}, outputType {_show(out_type)}")
        return None
    if in_dims is None or any(d is None for d in in_dims) or out_dim is None or len(in_dims) != len(in_types):
        f.error("E611", f.span_at(start), where=label, message=(
            "inputDim is one [length, time, mass] list per input and outputDim one such list; "
            f"found inputDim {_show(in_dims_raw)}, outputDim {_show(out_dim_raw)}"))
        return None
    return tuple(in_types), tuple(in_dims), out_type, out_dim


def _true_signature(op: str, types: tuple[str, ...], dims: tuple[Dim, ...]) -> tuple[str, Dim] | str:
    """What pips' ``op`` really computes from these inputs: ``(type, dim)``, or why it cannot
    (by the rules of its ldips counterpart in :mod:`ldips.lang.ops`)."""
    ours, squared = ops.PIPS[op]
    if len(types) != ours.arity:
        return f"takes {ours.arity} input{'s' if ours.arity > 1 else ''}, the entry declares {len(types)}"
    sig = ours.signature(tuple(_KIND.get(t, t) for t in types))
    if sig is None:
        return f"needs {ops.pips_kinds(ours)}"
    out = ours.rule.forward(dims)
    if isinstance(out, Mismatch):
        return _why(ours.rule, dims, out)
    dim = out[0]
    assert dim is not None  # every argument's dimension is known
    return sig.result.upper(), dim ** 2 if squared else dim


def _why(rule: ops.Rule, dims: tuple[Dim, ...], bad: Mismatch) -> str:
    if isinstance(rule, ops.Same):
        return "cannot combine " + " and ".join(d.describe() for d in dims)
    if isinstance(rule, ops.SquareRoot):
        return f"needs even exponents, found {dims[0].describe()}"
    return "needs a dimensionless argument, found " + ", ".join(dims[i].describe() for i in bad.args)


# -- the header -------------------------------------------------------------------------------
def _header_text(sources: list[SourceFile], library: SourceFile | None, state: _Examples,
                 ops_line: tuple[str, ...] | None, unsupported: tuple[str, ...]) -> str:
    def clean(s: str) -> str:  # a file name must not end the comment line
        return s.replace("\n", " ").replace("\r", " ")

    files = ", ".join(f"{clean(s.name)} (episode {i})" for i, s in enumerate(sources))
    lines = [f"# imported by `ldips import pips` from {files}"]
    if library is not None:
        lines.append(f"# operators from {clean(library.name)}"
                     + (f"; without an ldips counterpart: {', '.join(unsupported)}" if unsupported else ""))
    lines.append("actions " + ", ".join(state.actions))
    width = max(len(name) for name in state.vars) if state.vars else 0
    for name, var in state.vars.items():
        kind = {"NUM": "num", "VEC": "vec", "BOOL": "bool"}[var.kind]
        unit = "" if var.kind == "BOOL" else " " + var.dim.unit()
        lines.append(f"input {name:<{width}} : {kind}{unit}")
    if ops_line is not None:
        lines.append("ops " + ", ".join(ops_line))
    return "\n".join(lines) + "\n"


def _check_header(text: str, diags: Diagnostics) -> Header | None:
    """The header as `ldips check` reads it (so the file written is one it accepts)."""
    from ldips.lang.checker import check
    from ldips.lang.parser import parse

    own = Diagnostics()
    name = "<imported header>"
    tree = parse(SourceFile(name, text), own)
    checked = check(tree, name, own) if tree is not None else None
    if checked is None:  # pragma: no cover - the names were validated above
        diags.extend(own)
        return None
    return checked.header
