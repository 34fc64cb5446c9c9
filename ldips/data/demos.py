"""Demonstrations: CSV files -> column arrays (ASP_LANGUAGE.md section 5).

Takes: a CSV :class:`SourceFile`, the :class:`Header` of a sketch or
program (or ``None``: then actions and inputs are read off the CSV
header), and a :class:`Diagnostics` collector.
Returns: :class:`Demos` — one numpy array per input (``num`` (n,),
``vec`` (n, 2), ``bool`` (n,)), action codes for ``start`` and ``next``,
and the optional ``episode``/``t`` columns — plus the header actually used.
With ``labels="optional"`` (unlabeled demonstrations, for EM) the ``start``
and ``next`` columns may be missing: ``next`` is then a copy of ``start``,
and without ``start`` too both are the first action.
Every problem is a located diagnostic ``FILE:ROW:COL`` (rows 1-based, the
header is row 1; COL is the character column of the field).
"""

from __future__ import annotations

import csv
import io
import re
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal, TypeAlias

import numpy as np

from ldips.errors import UsageError
from ldips.lang.header import Header
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.dims import DIMENSIONLESS, Dim, UnitError
from ldips.lang.source import SourceFile, Span
from ldips.lang.types import Bool, Num, Type, Vec
from ldips.lang.units import Unit, read_unit

_COLUMN = re.compile(r"^\s*(?P<name>[A-Za-z_][A-Za-z0-9_]*)(?:\.(?P<comp>[xy]))?\s*(?:\[(?P<unit>[^\]]*)\])?\s*$")
_SPECIAL = ("episode", "t", "start", "next")
_TRUE = {"true", "1"}
_FALSE = {"false", "0"}
#: Columns that ldips itself writes next to the demonstrations (``ldips eval
#: --predictions``); not inputs, and ignored without a warning.
_OUTPUT_COLUMNS = ("predicted", "branch", "correct")
#: Rows a W412 names; the rest of a group of contradicting rows is counted.
_ROWS_NAMED = 6
#: Whether a table must have the action columns ``start`` and ``next`` (see :func:`load_demos`).
Labels: TypeAlias = Literal["required", "optional"]


class RawRows(Sequence[tuple[str, ...]]):
    """The data rows of a CSV file as read, cells as text (for ``--predictions``).

    Held as the source text and each row's first line; the cells are parsed
    again when asked for, so that a large table is not kept twice (as numbers
    and as Python strings)."""

    def __init__(self, text: str, lines: np.ndarray) -> None:
        self._text = text
        self._lines = np.asarray(lines, dtype=np.int64)  # ascending
        self._cache: dict[int, tuple[str, ...]] | None = None

    def __len__(self) -> int:
        return int(self._lines.shape[0])

    def _parse(self) -> Iterator[tuple[int, tuple[str, ...]]]:
        reader = csv.reader(io.StringIO(self._text, newline=""))
        line = 1
        for r in reader:
            yield line, tuple(r)
            line = reader.line_num + 1

    def __iter__(self) -> Iterator[tuple[str, ...]]:
        want = iter(self._lines.tolist())
        nxt = next(want, None)
        for line, cells in self._parse():
            while nxt is not None and nxt < line:
                nxt = next(want, None)  # not in the file (cannot happen for rows read from it)
            if nxt is None:
                return
            if line == nxt:
                yield cells
                nxt = next(want, None)

    def __getitem__(self, i):  # noqa: ANN001, ANN204
        if isinstance(i, slice):
            return list(self)[i]
        if self._cache is None:
            wanted = set(self._lines.tolist())
            self._cache = {line: cells for line, cells in self._parse() if line in wanted}
        return self._cache[int(self._lines[i])]

    def subset(self, idx: np.ndarray) -> RawRows:
        return RawRows(self._text, self._lines[idx])


@dataclass(frozen=True)
class Demos:
    """A demonstration table, column-wise."""

    name: str
    actions: tuple[str, ...]
    inputs: Mapping[str, np.ndarray]
    start: np.ndarray  # int64 (n,), codes into actions
    next: np.ndarray  # int64 (n,)
    episode: np.ndarray | None = None  # int64 (n,)
    t: np.ndarray | None = None  # float64 (n,)
    #: The CSV as read (header row and data rows), for --predictions.
    raw_header: tuple[str, ...] = ()
    raw_rows: Sequence[Sequence[str]] = field(default=(), repr=False)
    #: int64 (n,): the line each row starts on in its file (the header is line
    #: 1), for messages that name rows (``ldips explain``); None when the table
    #: was not read from a file.
    line: np.ndarray | None = field(default=None, repr=False)

    def row_number(self, i: int) -> int:
        """Row ``i``'s number as messages give it: its line in the CSV (else ``i + 2``)."""
        return int(self.line[i]) if self.line is not None else i + 2

    @property
    def n(self) -> int:
        return int(self.start.shape[0])

    def subset(self, mask: np.ndarray) -> Demos:
        """The rows where ``mask`` (bool (n,) or int indices) selects."""
        idx = np.flatnonzero(mask) if mask.dtype == bool else mask
        if isinstance(self.raw_rows, RawRows):
            rows: Sequence[Sequence[str]] = self.raw_rows.subset(idx)
        else:
            rows = tuple(self.raw_rows[int(i)] for i in idx) if self.raw_rows else ()
        return Demos(
            self.name, self.actions,
            {k: v[idx] for k, v in self.inputs.items()},
            self.start[idx], self.next[idx],
            None if self.episode is None else self.episode[idx],
            None if self.t is None else self.t[idx],
            self.raw_header, rows,
            None if self.line is None else self.line[idx],
        )


@dataclass(frozen=True)
class _Column:
    index: int  # position in the CSV row
    text: str  # header cell as written
    name: str
    comp: str | None
    unit: str | None


#: Rows read at a time: the cells of one chunk are Python strings, the rest numbers.
_CHUNK = 8192
#: A chunk's column with more distinct cells than this cannot be boolean (two words).
_FEW = 64


@dataclass(eq=False)
class _Cells:
    """One CSV column of the data rows, in chunks: a float64 array where every
    cell of the chunk reads as a number, else the cells as text; and per chunk
    the distinct cells stripped and lowercased (None when there are many)."""

    chunks: list[np.ndarray | list[str]] = field(default_factory=list)
    distinct: list[frozenset[str] | None] = field(default_factory=list)
    #: some cell is `true` or `false` (any case, spaces around)
    boolish: bool = False

    def add(self, cells: list[str], text_only: bool, shared: dict[str, str]) -> None:
        raw = set(cells)
        self.distinct.append(frozenset(c.strip().lower() for c in raw) if len(raw) <= _FEW else None)
        if not text_only:
            try:
                self.chunks.append(np.array(cells, dtype=np.float64))
                return
            except ValueError:
                pass
        self.boolish = self.boolish or any(c.strip().lower() in ("true", "false") for c in raw)
        self.chunks.append([shared.setdefault(c, c) for c in cells])  # one string per distinct cell

    def words(self) -> frozenset[str] | None:
        """Every distinct cell stripped and lowercased; None if there are many."""
        out: set[str] = set()
        for d in self.distinct:
            if d is None:
                return None
            out |= d
        return frozenset(out)


@dataclass(eq=False)
class _Table:
    """The well-formed data rows of a CSV file, column-wise."""

    lines: np.ndarray  # int64 (rows,): the line each row starts on
    cells: list[_Cells]  # per header column

    @property
    def rows(self) -> int:
        return int(self.lines.shape[0])

    def text(self, col: int) -> Iterator[tuple[int, str | None]]:
        """(row index, cell) of a column; None for cells of chunks read as numbers."""
        i = 0
        for chunk in self.cells[col].chunks:
            if isinstance(chunk, np.ndarray):
                for j in range(len(chunk)):
                    yield i + j, None
            else:
                for j, c in enumerate(chunk):
                    yield i + j, c
            i += len(chunk)


def load_demos(source: SourceFile, header: Header | None, diags: Diagnostics, *,
               labels: Labels = "required") -> tuple[Demos | None, Header | None]:
    """Read demonstrations against ``header``.

    With ``header`` None, or a header that declares no inputs, inputs (and,
    without a header, actions) are taken from the CSV itself.
    ``labels="optional"`` reads a table that may lack the action columns
    (unlabeled demonstrations): a missing ``next`` is ``start``'s codes, a
    missing ``start`` too makes both the first action (code 0); it needs a
    header, since the actions cannot be read off such a table.
    Returns ``(None, header)`` when there are errors.
    """
    if labels == "optional" and header is None:
        raise ValueError("load_demos(labels='optional') needs a header: the actions are not read off the CSV")
    loader = _Loader(source, diags)
    return loader.load(header, labels)


class _Loader:
    def __init__(self, source: SourceFile, diags: Diagnostics) -> None:
        self.source = source
        self.diags = diags
        self._lines: list[str] | None = None
        self.failed = False
        self._row_cells: dict[int, list[str]] | None = None

    @property
    def lines(self) -> list[str]:
        """The file's lines, split as SourceFile does so spans match the caret line (on first error)."""
        if self._lines is None:
            self._lines = self.source.lines()
        return self._lines

    def error(self, code: str, row: int, col: int | None = None, **fields: Any) -> None:
        self.failed = True
        if self.diags.full:  # counted, not located: a million bad cells stay cheap
            self.diags.count_only("error")
            return
        self.diags.add(code, self.source.name, self._span(row, col), **fields)

    def warn(self, code: str, row: int, col: int | None = None, **fields: Any) -> None:
        if self.diags.full:
            self.diags.count_only("warning")
            return
        self.diags.add(code, self.source.name, self._span(row, col), **fields)

    def _span(self, row: int, col: int | None) -> Span:
        """Character span of field ``col`` on line ``row`` (whole line if unknown)."""
        line = self.lines[row - 1] if 0 < row <= len(self.lines) else ""
        fields = field_spans(line) if col is not None else []
        if col is None or col >= len(fields):
            return Span(row, 1, row, max(len(line), 1) + 1)
        start, end = fields[col]
        return Span(row, start + 1, row, start + 1 + max(end - start, 1))

    def cell(self, table: _Table, i: int, col: int) -> str:
        """The text of data row ``i``'s cell ``col`` (parsed again from the file: error messages only)."""
        if self._row_cells is None:
            self._row_cells = {}
            wanted = set(table.lines.tolist())
            reader = csv.reader(io.StringIO(self.source.text, newline=""))
            line = 1
            for r in reader:
                if line in wanted:
                    self._row_cells[line] = r
                line = reader.line_num + 1
        return self._row_cells[int(table.lines[i])][col]

    # -----------------------------------------------------------------------------
    def read(self) -> tuple[int, list[str], _Table, list[tuple[int, int]]] | None:
        """(header line, header cells, the well-formed data rows, the ragged rows
        as (line, fields)); None (reported) when the file is not readable CSV or empty.

        Each row is numbered by the line it starts on, so a quoted cell that
        spans lines does not shift the rows after it; blank lines are skipped.
        Rows are read a chunk at a time, each chunk's columns turned into
        numbers where they read as numbers."""
        reader = csv.reader(io.StringIO(self.source.text, newline=""))
        line = 1
        head: list[str] | None = None
        head_row = 0
        text_only: list[bool] = []
        table = _Table(np.zeros(0, dtype=np.int64), [])
        lines: list[np.ndarray] = []
        ragged: list[tuple[int, int]] = []
        chunk: list[list[str]] = []
        chunk_lines: list[int] = []
        shared: dict[str, str] = {}

        def flush() -> None:
            if not chunk:
                return
            lines.append(np.array(chunk_lines, dtype=np.int64))
            for j, cells in enumerate(table.cells):
                cells.add([r[j] for r in chunk], text_only[j], shared)
            chunk.clear()
            chunk_lines.clear()

        try:
            for r in reader:
                if r and any(c.strip() for c in r):
                    if head is None:
                        head, head_row = r, line
                        table.cells = [_Cells() for _ in head]
                        # The action columns stay text (an action may be spelled like a number).
                        text_only = [action_column_name(h) is not None for h in head]
                    elif len(r) != len(head):
                        ragged.append((line, len(r)))
                    else:
                        chunk.append(r)
                        chunk_lines.append(line)
                        if len(chunk) >= _CHUNK:
                            flush()
                line = reader.line_num + 1
        except csv.Error as e:
            self.error("E400", line, message=f"not a readable CSV file: {e}")
            return None
        if head is None:
            self.error("E400", 1, message="empty file: expected a header row such as 'start,next,x[m]'")
            return None
        flush()
        table.lines = np.concatenate(lines) if lines else np.zeros(0, dtype=np.int64)
        return head_row, head, table, ragged

    def load(self, header: Header | None, labels: Labels) -> tuple[Demos | None, Header | None]:
        got = self.read()
        if got is None:
            return None, header
        head_row, head, data, ragged = got
        columns = self.columns(head, head_row)
        if columns is None:
            return None, header
        by_key = {(c.name, c.comp): c for c in columns}
        start_col, next_col = by_key.get(("start", None)), by_key.get(("next", None))
        if labels == "required":
            for special, col in (("start", start_col), ("next", next_col)):
                if col is None:
                    self.error("E404", head_row, None, column=special, what="the action columns (start, next)")
        if self.failed:
            return None, header
        for row, found in ragged:
            self.error("E406", row, None, found=found, expected=len(head))
        # Go on with the well-formed rows, so one run reports the other problems too.
        if not data.rows and not ragged:
            self.error("E408", head_row)
            return None, header

        if header is None:
            assert start_col is not None and next_col is not None  # required without a header
            seen: dict[str, None] = {}
            for a, b in zip(self.texts(data, start_col.index), self.texts(data, next_col.index)):
                seen.setdefault(a.strip())
                seen.setdefault(b.strip())
            actions = tuple(seen)
        else:
            actions = header.actions
        if header is None or not header.inputs:
            inputs = self.infer_inputs(columns, data)
            units = tuple((name, u) for name in inputs
                          if (c := by_key.get((name, None)) or by_key.get((name, "x"))) is not None
                          and (u := _quiet_unit(c.unit)) is not None)
            header = Header(actions, tuple(inputs.items()), header.ops if header else Header(actions, ()).ops,
                            units=units)
        values = {}
        used: set[int] = {c.index for c in (start_col, next_col) if c is not None}
        for name, typ in header.inputs:
            arr = self.input_column(name, typ, by_key, head_row, data, used, header.unit_of)
            if arr is not None:
                values[name] = arr
        # Missing action columns (labels optional) stand for the first action, or
        # for `start` again: unlabeled rows whose labels are inferred later (EM).
        if start_col is not None:
            start = self.action_column(start_col, data, actions)
        else:
            start = np.zeros(data.rows, dtype=np.int64)
        if next_col is not None:
            nxt = self.action_column(next_col, data, actions)
        else:
            nxt = None if start is None else start.copy()
        episode = t = None
        if ("episode", None) in by_key:
            col = by_key[("episode", None)]
            used.add(col.index)
            ep = self.number_column(col, data)
            if ep is not None:
                if not np.all(ep == np.round(ep)):
                    self.error("E410", head_row, col.index, column=col.text, message="episode numbers must be whole numbers")
                episode = ep.astype(np.int64)
        if ("t", None) in by_key:
            col = by_key[("t", None)]
            used.add(col.index)
            if col.unit is not None:
                self.unit_matches(col, Dim(time=1), head_row)
            t = self.to_si(self.number_column(col, data), col, None)
        for c in columns:
            if c.index not in used and c.name not in _OUTPUT_COLUMNS:
                self.warn("W411", head_row, c.index, column=c.text)
        if self.failed or start is None or nxt is None:
            return None, header
        demos = Demos(
            self.source.name, actions, values, start, nxt, episode, t,
            tuple(head), RawRows(self.source.text, data.lines), data.lines,
        )
        if next_col is not None:  # a copied `next` cannot contradict: `start` is part of the state
            self.contradictions(demos, data.lines)
        return demos, header

    def texts(self, data: _Table, col: int) -> Iterator[str]:
        """A column's cells as text (parsed again from the file for chunks read as numbers)."""
        for i, c in data.text(col):
            yield c if c is not None else self.cell(data, i, col)


    def columns(self, head: Sequence[str], row: int) -> list[_Column] | None:
        out: list[_Column] = []
        seen: dict[tuple[str, str | None], int] = {}
        ok = True
        for i, text in enumerate(head):
            m = _COLUMN.match(text)
            if not m:
                self.error("E410", row, i, column=text, message="not a column name: expected NAME, NAME.x/NAME.y, optionally with a unit, e.g. 'v_b.x[m/s]'")
                ok = False
                continue
            key = (m.group("name"), m.group("comp"))
            if key in seen:
                self.error("E409", row, i, column=text)
                ok = False
                continue
            seen[key] = i
            unit = m.group("unit")
            out.append(_Column(i, text.strip(), m.group("name"), m.group("comp"), unit.strip() if unit is not None else None))
        return out if ok else None

    def unit_of(self, col: _Column, row: int) -> Dim | None:
        unit = self.column_unit(col, row)
        return None if unit is None else unit.dim

    def column_unit(self, col: _Column, row: int) -> Unit | None:
        if col.unit is None:
            return None
        try:
            return read_unit(col.unit)
        except UnitError as e:
            self.error("E410", row, col.index, column=col.text, message=e.message)
            return None

    def unit_matches(self, col: _Column, declared: Dim, row: int) -> None:
        dim = self.unit_of(col, row)
        if dim is not None and dim != declared:
            self.error("E405", row, col.index, column=col.text, unit=dim.describe(), declared=declared.describe())

    def to_si(self, arr: np.ndarray | None, col: _Column, declared: Unit | None) -> np.ndarray | None:
        """A column's numbers in SI: read in the column's unit, else in the declared one."""
        unit = declared if col.unit is None else _quiet_unit(col.unit)  # a bad unit was reported where checked
        return arr if arr is None or unit is None else unit.si(arr)

    def infer_inputs(self, columns: list[_Column], data: _Table) -> dict[str, Type]:
        inputs: dict[str, Type] = {}
        groups: dict[str, list[_Column]] = {}
        for c in columns:
            if c.name in _SPECIAL and c.comp is None or c.name in _OUTPUT_COLUMNS:
                continue
            groups.setdefault(c.name, []).append(c)
        for name, cols in groups.items():
            comps = {c.comp for c in cols}
            if comps == {"x", "y"}:
                dims = {self.unit_of(c, 1) for c in cols}
                if len(dims) > 1:
                    self.error("E410", 1, cols[1].index, column=cols[1].text, message=f"the components of {name!r} have different units")
                    continue
                dim = dims.pop()
                if dim is None:
                    self.warn("W413", 1, cols[0].index, column=cols[0].text)
                    dim = DIMENSIONLESS
                inputs[name] = Vec(dim)
            elif comps == {None}:
                col = cols[0]
                # A unit-less column with `true`/`false` in it is a bool column, even
                # if some cells are bad: they are then reported one by one (E402)
                # instead of every good `true` being "not a number".
                if col.unit is None and data.cells[col.index].boolish:
                    inputs[name] = Bool()
                else:
                    dim = self.unit_of(col, 1)
                    if dim is None and col.unit is None:
                        self.warn("W413", 1, col.index, column=col.text)
                        dim = DIMENSIONLESS
                    inputs[name] = Num(dim)
            else:
                self.error("E410", 1, cols[0].index, column=cols[0].text, message=f"vector {name!r} needs both {name}.x and {name}.y")
        return inputs

    def input_column(self, name, typ, by_key, head_row, data, used, declared):  # noqa: ANN001
        if isinstance(typ, Vec):
            comps = []
            for comp in ("x", "y"):
                col = by_key.get((name, comp))
                if col is None:
                    self.error("E404", head_row, None, column=f"{name}.{comp}", what=f"vector input {name!r}")
                    return None
                used.add(col.index)
                if typ.dim is not None:
                    self.unit_matches(col, typ.dim, head_row)
                comps.append(self.to_si(self.number_column(col, data), col, declared.get(name)))
            present = [c for c in comps if c is not None]
            if len(present) != len(comps):
                return None
            return np.stack(present, axis=1)
        col = by_key.get((name, None))
        if col is None:
            kind = "bool" if isinstance(typ, Bool) else "scalar"
            self.error("E404", head_row, None, column=name, what=f"{kind} input {name!r}")
            return None
        used.add(col.index)
        if isinstance(typ, Bool):
            return self.bool_column(col, data)
        if typ.dim is not None:
            self.unit_matches(col, typ.dim, head_row)
        return self.to_si(self.number_column(col, data), col, declared.get(name))

    def number_column(self, col: _Column, data: _Table) -> np.ndarray | None:
        chunks = data.cells[col.index].chunks
        if not all(isinstance(c, np.ndarray) for c in chunks):
            # Some cell is not a number: locate the bad cells (every one is reported;
            # the CLI shows the first --max-errors and counts the rest).
            for i, c in data.text(col.index):
                if c is None:
                    continue  # its chunk read as numbers
                try:
                    float(c)
                except ValueError:
                    self.error("E401", int(data.lines[i]), col.index, column=col.text, value=c)
            return None
        arr = np.concatenate(chunks) if chunks else np.zeros(0)
        finite = np.isfinite(arr)
        if not finite.all():
            for bad in np.flatnonzero(~finite).tolist():
                self.error("E407", int(data.lines[bad]), col.index, column=col.text, value=self.cell(data, bad, col.index))
            return None
        return arr

    def bool_column(self, col: _Column, data: _Table) -> np.ndarray | None:
        out = np.zeros(data.rows, dtype=bool)
        ok = True
        cells = data.cells[col.index]
        i = 0
        for chunk, words in zip(cells.chunks, cells.distinct):
            if isinstance(chunk, np.ndarray) and words is not None and words <= {"0", "1"}:
                out[i : i + len(chunk)] = chunk == 1.0  # every cell is exactly 1 or 0
            else:
                for j in range(len(chunk)):
                    raw = chunk[j] if isinstance(chunk, list) else self.cell(data, i + j, col.index)
                    v = raw.strip().lower()
                    if v in _TRUE:
                        out[i + j] = True
                    elif v not in _FALSE:
                        self.error("E402", int(data.lines[i + j]), col.index, column=col.text, value=raw)
                        ok = False
            i += len(chunk)
        return out if ok else None

    def action_column(self, col: _Column, data: _Table, actions: tuple[str, ...]) -> np.ndarray | None:
        codes = {a: i for i, a in enumerate(actions)}
        out = np.empty(data.rows, dtype=np.int64)
        ok = True
        for i, raw in enumerate(self.texts(data, col.index)):
            v = raw.strip()
            code = codes.get(v)
            if code is None:
                ok = False
                self.error("E403", int(data.lines[i]), col.index, column=col.text, value=v, actions=", ".join(actions))
                continue
            out[i] = code
        return out if ok else None

    def contradictions(self, demos: Demos, line: np.ndarray) -> None:
        """Warn about rows whose state repeats with a different next action: one
        W412 per group of such rows, at its first row, naming the rows (their
        line numbers) and the next actions each demonstrates."""
        if demos.n == 0:
            return
        parts = [demos.start.astype(np.float64)[:, None]]
        for v in demos.inputs.values():
            parts.append(v.reshape(demos.n, -1).astype(np.float64))
        state = np.concatenate(parts, axis=1)
        _, inverse = np.unique(state, axis=0, return_inverse=True)
        inverse = inverse.reshape(-1)
        pairs = np.unique(np.stack([inverse, demos.next]), axis=1)
        groups, counts = np.unique(pairs[0], return_counts=True)
        conflicted = groups[counts > 1]
        if not conflicted.size:
            return
        rows = np.flatnonzero(np.isin(inverse, conflicted))
        # Groups in the order of their first row (rows are in file order).
        by_group: dict[int, list[int]] = {}
        for i in rows.tolist():
            by_group.setdefault(int(inverse[i]), []).append(i)
        for members in by_group.values():
            lines = [int(line[i]) for i in members]
            shown = ", ".join(str(r) for r in lines[:_ROWS_NAMED])
            if len(lines) > _ROWS_NAMED:
                shown += f" and {len(lines) - _ROWS_NAMED} more"
            else:
                shown = _and(lines)
            per_action: dict[str, list[int]] = {}
            for i, r in zip(members, lines):
                per_action.setdefault(demos.actions[int(demos.next[i])], []).append(r)
            actions = _and([f"{a} (row{'s' if len(rs) > 1 else ''} {_and(rs[:_ROWS_NAMED])}"
                            f"{'' if len(rs) <= _ROWS_NAMED else f' and {len(rs) - _ROWS_NAMED} more'})"
                            for a, rs in per_action.items()])
            self.warn("W412", lines[0], None, rows=shown, actions=actions)


def action_column_name(cell: str) -> str | None:
    """``"start"`` or ``"next"`` when a header cell names that action column (``start.x`` does not), else None."""
    m = _COLUMN.match(cell)
    name = m.group("name") if m is not None and m.group("comp") is None else None
    return name if name in ("start", "next") else None


def _quiet_unit(text: str | None) -> Unit | None:
    """A column's unit, None when it has none or it is unreadable (reported elsewhere)."""
    try:
        return None if text is None else read_unit(text)
    except UnitError:
        return None


def _and(items: Sequence[object]) -> str:
    """``1``, ``1 and 2``, ``1, 2 and 3``."""
    words = [str(x) for x in items]
    return words[0] if len(words) == 1 else ", ".join(words[:-1]) + " and " + words[-1]


def field_spans(line: str) -> list[tuple[int, int]]:
    """0-based ``[start, end)`` of each field of one CSV line, quotes respected
    (``"a,b"`` is one field, ``""`` inside quotes an escaped quote). A line that
    ends inside quotes (a cell spanning lines) ends with that partial field."""
    spans: list[tuple[int, int]] = []
    start, quoted, i, n = 0, False, 0, len(line)
    while i < n:
        ch = line[i]
        if quoted:
            if ch == '"':
                if i + 1 < n and line[i + 1] == '"':
                    i += 2
                    continue
                quoted = False
        elif ch == '"':
            quoted = True
        elif ch == ",":
            spans.append((start, i))
            start = i + 1
        i += 1
    spans.append((start, n))
    return spans


def split_holdout(demos: Demos, *, fraction: float | None = None, episodes: int | None = None,
                  seed: int = 0) -> tuple[Demos, Demos]:
    """(training, held-out) split, by whole episodes where the table has them.

    ``episodes`` holds out that many episodes; ``fraction`` that share of the
    episodes (or of the rows, without an episode column). Chosen with
    ``seed``; raises :class:`ldips.errors.UsageError` when nothing would be left to train on.
    """
    rng = np.random.default_rng(seed)
    if demos.episode is not None:
        ids = np.unique(demos.episode)
        k = episodes if episodes is not None else max(1, int(round(len(ids) * (fraction or 0))))
        if k >= len(ids):
            raise UsageError(f"cannot hold out {k} of {len(ids)} episodes")
        held_ids = rng.choice(ids, size=k, replace=False)
        held = np.isin(demos.episode, held_ids)
    else:
        if episodes is not None:
            raise UsageError("--holdout-episodes needs an episode column")
        k = max(1, int(round(demos.n * (fraction or 0))))
        if k >= demos.n:
            raise UsageError(f"cannot hold out {k} of {demos.n} rows")
        held = np.zeros(demos.n, dtype=bool)
        held[rng.choice(demos.n, size=k, replace=False)] = True
    return demos.subset(~held), demos.subset(held)


def format_csv(header: Sequence[str] | None, rows: Sequence[Sequence[object]]) -> str:
    """CSV text: the header row (None: none), then the rows."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    if header is not None:
        w.writerow(header)
    w.writerows(rows)
    return buf.getvalue()


def columns_for(header: Header) -> list[tuple[str, str, str | None]]:
    """CSV column names for a header's inputs: (column, input, component)."""
    out: list[tuple[str, str, str | None]] = []
    for name, typ in header.inputs:
        if isinstance(typ, Vec):
            unit = f"[{typ.dim.unit()}]" if typ.dim is not None else ""
            out += [(f"{name}.x{unit}", name, "x"), (f"{name}.y{unit}", name, "y")]
        elif isinstance(typ, Num):
            unit = f"[{typ.dim.unit()}]" if typ.dim is not None else ""
            out.append((f"{name}{unit}", name, None))
        else:
            out.append((name, name, None))
    return out


def to_csv(
    header: Header,
    start: np.ndarray,
    nxt: np.ndarray,
    inputs: Mapping[str, np.ndarray],
    episode: np.ndarray | None = None,
    t: np.ndarray | None = None,
) -> str:
    """Demonstration CSV text in the section-5 format, units in the column names."""
    return "".join(csv_chunks(header, start, nxt, inputs, episode, t))


def csv_chunks(
    header: Header,
    start: np.ndarray,
    nxt: np.ndarray,
    inputs: Mapping[str, np.ndarray],
    episode: np.ndarray | None = None,
    t: np.ndarray | None = None,
    rows_per_chunk: int = 20_000,
) -> Iterator[str]:
    """:func:`to_csv`'s text in pieces of ``rows_per_chunk`` rows (the header row first),
    so that a large table is written without its whole text in memory."""
    cols = columns_for(header)
    head = (["episode"] if episode is not None else []) + (["t[s]"] if t is not None else []) + ["start", "next"] + [c for c, _, _ in cols]
    yield format_csv(head, [])
    n = int(start.shape[0])
    for lo in range(0, n, rows_per_chunk):
        hi = min(lo + rows_per_chunk, n)
        columns: list[list[str]] = []
        if episode is not None:
            columns.append([str(int(e)) for e in episode[lo:hi]])
        if t is not None:
            columns.append([f"{float(x):.4f}".rstrip("0").rstrip(".") or "0" for x in t[lo:hi]])
        columns.append([header.actions[int(a)] for a in start[lo:hi]])
        columns.append([header.actions[int(a)] for a in nxt[lo:hi]])
        for _, name, comp in cols:
            v = inputs[name][lo:hi]
            if comp is not None:
                v = v[:, 0 if comp == "x" else 1]
            if v.dtype == bool:
                columns.append(["true" if b else "false" for b in v])
            else:
                columns.append([repr(float(x)) for x in v])
        rows = list(zip(*columns)) if columns else [()] * (hi - lo)
        yield format_csv(None, rows)
