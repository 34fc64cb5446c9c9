"""The Python library: programs, demonstrations and results as objects, problems as exceptions.

Takes: `.asp` files (a path or the text), demonstrations as a CSV path or text,
a pandas DataFrame, a dict of numpy arrays (or a numpy structured array) or a
list of records, and synthesis/repair options by name.
Returns: :class:`Program` (``decide`` one state, ``predict`` many), the
:class:`SynthesisResult`, :class:`RepairResult` and :class:`RunResult` of the
commands, whose attribute names are the keys of their ``--format json``
output; input errors raise :class:`ldips.errors.InvalidInput` carrying the
diagnostics, rendered as ``ldips`` prints them.

A thin layer over :mod:`ldips.api`: every table is written as the CSV text the
command line reads (``name[unit]`` columns, a vector as ``name.x``/``name.y``),
so the checks, the messages and their codes are the command line's.
"""

from __future__ import annotations

import csv
import io
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any, Union

from ldips import api
from ldips.errors import InvalidInput, UsageError
from ldips.lang.diagnostics import Diagnostic, Diagnostics
from ldips.lang.source import SourceFile
from ldips.lang.thresholds import Threshold

if TYPE_CHECKING:
    import numpy as np

    from ldips.data.demos import Demos
    from ldips.data.score import Score
    from ldips.envs.base import RunResult as TaskRun
    from ldips.lang.checker import Checked

__all__ = ["Estimator", "Program", "RepairResult", "RunResult", "SynthesisResult", "Table", "evaluate", "load",
           "repair", "run", "synthesize"]

#: Demonstrations as the library takes them: a CSV path (or its text, when it holds a
#: line break), a pandas DataFrame, a mapping of column name to values (a dict of numpy
#: arrays, a numpy structured array) or a sequence of records (dicts). Columns are the
#: CSV's: ``start``, ``next``, optional ``episode`` and ``t``, and one per input, its unit
#: in the name (``speed[m/s]``) or in ``units=``; a vector input is one column of pairs
#: (an ``(n, 2)`` array) or two, ``p.x`` and ``p.y``.
Table = Union[str, Path, Mapping[str, Any], Sequence[Mapping[str, Any]], Any]


#: One column's values: a list, or a numpy array ((n,) or, for a vector, (n, 2)).
Column = Union[Sequence[Any], "np.ndarray"]


# -- programs -------------------------------------------------------------------------------
@dataclass(frozen=True)
class Program:
    """A checked `.asp` file: a complete program (it decides) or a sketch (its holes
    are for :func:`synthesize` to fill). ``str(program)`` is its text."""

    checked: Checked = field(repr=False)
    source: SourceFile = field(repr=False)

    @property
    def name(self) -> str:
        """The file name it was read from (``<program>`` for text)."""
        return self.source.name

    @property
    def text(self) -> str:
        """The `.asp` text as read."""
        return self.source.text

    @property
    def actions(self) -> tuple[str, ...]:
        """The declared actions, in order."""
        return self.checked.header.actions

    @property
    def inputs(self) -> dict[str, str]:
        """Each declared input's type as written in a declaration: ``{"p_b": "vec m", "speed": "num km/h"}``."""
        from ldips.lang.types import Bool, Vec

        units = self.checked.header.unit_of

        def text(name: str, typ: object) -> str:
            kind = "bool" if isinstance(typ, Bool) else "vec" if isinstance(typ, Vec) else "num"
            dim = getattr(typ, "dim", None)
            unit = units[name].text if name in units else dim.unit() if dim is not None else None
            return f"{kind} {unit}" if unit is not None else kind

        return {name: text(name, typ) for name, typ in self.checked.header.inputs}

    @property
    def is_sketch(self) -> bool:
        """It has holes, or no policy at all (then synthesis writes the whole policy)."""
        return not self.checked.file.is_program

    @property
    def thresholds(self) -> tuple[Threshold, ...]:
        """Every number compared with a feature, with its unit and place (``ldips synth --report``'s)."""
        from ldips.lang.thresholds import thresholds

        return thresholds(self.checked.file, self.checked.header.input_types, program_name=self.name,
                          hole_dims=self.checked.hole_dims, units=self.checked.header.unit_of)

    def __str__(self) -> str:
        return self.text

    def _require_program(self, what: str) -> None:
        if self.is_sketch:
            raise UsageError(f"{what}: {self.name} is a sketch (it has holes or no policy); "
                             "ldips.synthesize completes it")

    def decide(self, start: str, **inputs: Any) -> str:
        """The action the program switches to from ``start`` in the state ``inputs``
        (each declared input by name: a number, a pair for a ``vec``, a bool), each in
        its declared unit (``speed=50`` for ``input speed : num km/h``).

        >>> p = load("actions Go, Stop\\ninput d : num m\\nif start == Go && d < 1.5: Stop\\nelse: Go\\n")
        >>> p.decide("Go", d=1.0), p.decide("Go", d=2.0)
        ('Stop', 'Go')

        :class:`ldips.errors.UsageError` naming the input that is missing, not
        declared or of the wrong kind, or the unknown action."""
        import numpy as np

        self._require_program("decide")
        header = self.checked.header
        declared = header.input_types
        missing = [k for k in declared if k not in inputs]
        extra = [k for k in inputs if k not in declared]
        if missing or extra:
            said = [f"missing input{'s' if len(missing) > 1 else ''} {_names(missing)}"] if missing else []
            said += [f"no input {_names(extra)} is declared"] if extra else []
            raise UsageError(f"decide(): {'; '.join(said)} (the program's inputs are {_names(list(declared))})")
        if start not in header.actions:
            raise UsageError(f"decide(): unknown start action {start!r}; the actions are {', '.join(header.actions)}")
        env = {name: _one_value(name, typ, inputs[name]) for name, typ in declared.items()}
        units = header.unit_of  # values are given in the declared units; the program decides in SI
        env = {k: units[k].si(v) if k in units else v for k, v in env.items()}
        from ldips.lang.interp import decide_all

        policy = self.checked.file.policy
        assert policy is not None
        with api.quiet_numerics():
            code = decide_all(policy, header.actions, env, np.array([header.actions.index(start)], dtype=np.int64))
        return header.actions[int(code[0])]

    def predict(self, table: Table, *, units: Mapping[str, str] | None = None) -> np.ndarray:
        """The next action the program decides on every row of ``table`` (a :data:`Table`;
        its ``next`` column may be left out), as an array of action names.

        :class:`ldips.errors.InvalidInput` when the table does not fit the program."""
        import numpy as np

        self._require_program("predict")
        demos = _read_table(table, self, units, next_optional=True)
        return np.array(self.actions)[api.predict(self.checked, demos)]


def _names(names: Sequence[str]) -> str:
    return ", ".join(repr(k) for k in names)


def _one_value(name: str, typ: object, value: Any) -> np.ndarray:
    """One input's value as the (1,) or (1, 2) array the interpreter takes."""
    import numpy as np

    from ldips.lang.types import Bool, Vec

    if isinstance(typ, Bool):
        if not isinstance(value, bool | np.bool_):
            raise UsageError(f"decide(): input {name!r} is a bool, got {value!r}")
        return np.array([bool(value)])
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        arr = np.zeros(0)
    if isinstance(typ, Vec):
        if arr.size != 2:
            raise UsageError(f"decide(): input {name!r} is a vector, a pair (x, y); got {value!r}")
        return arr.reshape(1, 2)
    if arr.size != 1 or isinstance(value, bool | str):
        raise UsageError(f"decide(): input {name!r} is a number; got {value!r}")
    return arr.reshape(1)


def load(program: str | Path) -> Program:
    """A `.asp` file, from its path or its text (a string holding a line break).

    >>> load("actions Go, Stop\\ninput d : num m\\nif start == Go && d < ?x: Stop\\nelse: Go\\n").is_sketch
    True

    :class:`ldips.errors.InvalidInput` (its ``diagnostics``, ``str()`` as ``ldips
    check`` prints them) when it has errors; :class:`ldips.errors.InputError` when the
    file cannot be read. Warnings are kept on nothing: ``ldips check`` shows them."""
    source = _source(program, "<program>")
    diags = Diagnostics()
    checked = api.check_source(source, diags)
    if checked is None:
        raise InvalidInput(diags, {source.name: source})
    return Program(checked, source)


def _source(given: str | Path, name: str) -> SourceFile:
    if isinstance(given, str) and "\n" in given:
        return SourceFile(name, given)
    return api.read_source(given)


def _program(given: Program | str | Path) -> Program:
    return given if isinstance(given, Program) else load(given)


# -- tables ---------------------------------------------------------------------------------
def _read_table(table: Table, program: Program, units: Mapping[str, str] | None, *,
                next_optional: bool = False, name: str | None = None, diags: Diagnostics | None = None) -> Demos:
    """``table`` read against ``program``'s header as the CSV reader reads a file; its
    warnings (W-codes: contradicting rows ...) go to ``diags`` when given."""
    source = _table_source(table, units, next_optional, name)
    own = Diagnostics()
    demos, header = api.load_demos(source, program.checked.header, own)
    if demos is None or own.has_errors:
        raise InvalidInput(own, {source.name: source, program.name: program.source})
    if diags is not None:
        diags.extend(own)
    return demos


def _table_source(table: Table, units: Mapping[str, str] | None, next_optional: bool, name: str | None) -> SourceFile:
    """The CSV text of ``table`` (a :data:`Table`)."""
    if isinstance(table, str | Path):
        if units:
            raise UsageError("units= is for tables given as columns; a CSV file names its units in its header")
        source = _source(table, name or "<csv>")
        return _with_next(source) if next_optional else source
    columns, label = _columns(table)
    if next_optional and "next" not in {_base(c) for c in columns} and "start" in columns:
        columns["next"] = columns["start"]
    head, cols = [], []
    for col, values in columns.items():
        base = _base(col)
        unit = (units or {}).get(base.split(".")[0])
        if unit is not None and "[" not in col:
            col = f"{col}[{unit}]"
        pairs = _pairs(values)
        if pairs is not None:
            stem, _, tail = col.partition("[")
            bracket = f"[{tail}" if tail else ""
            head += [f"{stem}.x{bracket}", f"{stem}.y{bracket}"]
            cols += [[_cell(p[0]) for p in pairs], [_cell(p[1]) for p in pairs]]
        else:
            head.append(col)
            cols.append([_cell(v) for v in values])
    lengths = {len(c) for c in cols}
    if len(lengths) > 1:
        raise UsageError(f"the {label}'s columns have different lengths: "
                         + ", ".join(f"{h} {len(c)}" for h, c in zip(head, cols)))
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(head)
    writer.writerows(zip(*cols))
    return SourceFile(name or f"<{label}>", buf.getvalue())


def _base(column: str) -> str:
    return column.partition("[")[0].strip()


def _columns(table: Any) -> tuple[dict[str, Column], str]:
    """Column name -> values, and what the table is (for messages)."""
    if _is_dataframe(table):
        return {str(c): table[c].tolist() for c in table.columns}, "DataFrame"
    dtype_names = getattr(getattr(table, "dtype", None), "names", None)
    if dtype_names:  # a numpy structured array
        return {str(c): table[c] for c in dtype_names}, "array"
    if isinstance(table, Mapping):
        return {str(k): _values(v) for k, v in table.items()}, "columns"
    if isinstance(table, Sequence) and all(isinstance(r, Mapping) for r in table):
        keys: dict[str, None] = {}
        for r in table:
            keys.update(dict.fromkeys(str(k) for k in r))
        return {k: [r.get(k, "") for r in table] for k in keys}, "records"
    raise UsageError(f"demonstrations are a CSV path or text, a DataFrame, a dict of arrays or a list of "
                     f"records; got {type(table).__name__}")


def _is_dataframe(table: object) -> bool:
    import sys

    pd = sys.modules.get("pandas")  # a DataFrame means pandas is already imported
    return pd is not None and isinstance(table, pd.DataFrame)


def _values(v: Any) -> Column:
    import numpy as np

    if isinstance(v, str) or not hasattr(v, "__len__"):
        raise UsageError(f"a column is a sequence of values, got {v!r}")
    return v if isinstance(v, np.ndarray) else list(v)


def _pairs(values: Column) -> list[Any] | None:
    """The values as (x, y) pairs when the column holds vectors, else None."""
    import numpy as np

    if isinstance(values, np.ndarray):
        return list(values) if values.ndim == 2 and values.shape[1] == 2 else None
    if len(values) and all(isinstance(v, tuple | list | np.ndarray) and len(v) == 2 for v in values):
        return list(values)
    return None


def _cell(v: Any) -> str:
    """A value as a CSV cell the reader reads back exactly (floats by ``repr``)."""
    import numpy as np

    if isinstance(v, bool | np.bool_):
        return "true" if v else "false"
    if isinstance(v, float | np.floating):
        f = float(v)
        return "" if math.isnan(f) else repr(f)
    if isinstance(v, np.integer):
        return str(int(v))
    return str(v)


def _with_next(source: SourceFile) -> SourceFile:
    """A CSV without a ``next`` column given one, a copy of ``start`` (for predicting):
    the other cells keep their places, so messages point where they did."""
    rows = list(csv.reader(io.StringIO(source.text, newline="")))
    if not rows:
        return source
    head = [_base(c) for c in rows[0]]
    if "next" in head or "start" not in head:
        return source
    at = head.index("start")
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow([*rows[0], "next"])
    writer.writerows([*r, r[at] if at < len(r) else ""] if r else r for r in rows[1:])
    return SourceFile(source.name, buf.getvalue())


# -- synthesis ------------------------------------------------------------------------------
@dataclass(frozen=True)
class SynthesisResult:
    """What :func:`synthesize` wrote: the :attr:`program`, its :attr:`thresholds`, and the
    :attr:`report` (``ldips synth --report``'s JSON object, as a dict)."""

    program: Program
    thresholds: tuple[Threshold, ...]
    report: dict[str, object] = field(repr=False)
    #: the program reaches ``min_accuracy`` on the demonstrations (``met_min_accuracy``)
    met_min_accuracy: bool = True
    #: the warnings reading the demonstrations and synthesis reported (W-codes), as ``ldips synth`` finds them
    warnings: tuple[Diagnostic, ...] = ()
    #: scores on the training rows and, with ``holdout=``, on the held-out rows
    training: Score | None = field(default=None, repr=False)
    holdout: Score | None = field(default=None, repr=False)

    @property
    def text(self) -> str:
        """The program as ``ldips synth`` writes it."""
        return self.program.text


def _options(given: Mapping[str, Any]) -> Any:
    """Synthesis options by field name (:class:`ldips.synth.options.Options`), each flag's
    range checked as ``ldips synth`` checks it; :class:`UsageError` naming the option."""
    from ldips.synth.options import Options

    known = {f.name: f for f in fields(Options)}
    unknown = [k for k in given if k not in known]
    if unknown:
        raise UsageError(f"unknown synthesis option {_names(unknown)}; the options are {', '.join(known)}")
    for key, value in given.items():
        flag = known[key].metadata.get("flag")
        if flag is not None and flag.kind in ("int", "float") and value is not None:
            api.check_range(key, value, flag.low, flag.high, whole=flag.kind == "int")
    return Options(**given)


def synthesize(sketch: Program | str | Path, demos: Table, *, units: Mapping[str, str] | None = None,
               holdout: Table | None = None, progress: Callable[[str], None] | None = None,
               **options: Any) -> SynthesisResult:
    """Complete ``sketch`` (a :class:`Program`, a path or `.asp` text) from the
    demonstrations ``demos`` (a :data:`Table`), as ``ldips synth`` does.

    ``options``: those of ``ldips synth`` by their field names (``depth=2``,
    ``timeout_s=30``, ``min_accuracy=0.9``, ``seed=0``, ``cv=0`` ...:
    :class:`ldips.synth.options.Options`); ``holdout``: rows to score the program
    on afterwards (:attr:`SynthesisResult.holdout`); ``progress(text)``: each stage.

    :class:`ldips.errors.InvalidInput` (E500 located at the hole) when the sketch
    cannot be completed; :class:`ldips.errors.UsageError` for an unknown option or
    one out of its range. A program below ``min_accuracy`` is returned with
    ``met_min_accuracy`` false (``ldips synth`` exits 3)."""
    opts = _options(options)
    prog = _program(sketch)
    diags = Diagnostics()
    table = _read_table(demos, prog, units, diags=diags)
    held = _read_table(holdout, prog, units, name="<holdout>", diags=diags) if holdout is not None else None
    done = api.synthesize(prog.checked, table, diags, sketch_name=prog.name, options=opts, progress=progress,
                          holdout=held, output_name="<program>")
    if done is None:
        raise InvalidInput(diags, {prog.name: prog.source})
    written = SourceFile("<program>", done.text)
    checked = api.check_source(written, Diagnostics())
    assert checked is not None, "a synthesized program checks"
    return SynthesisResult(Program(checked, written), done.thresholds, done.as_json(), done.met,
                           tuple(d for d in diags if d.severity == "warning"), done.result.training, done.holdout)


# -- scikit-learn ---------------------------------------------------------------------------
class Estimator:
    """A sketch as a scikit-learn classifier: ``fit(X, y)`` synthesizes the program (X: the
    rows' ``start`` and inputs, a :data:`Table`; y: the ``next`` actions), ``predict(X)``
    decides, ``score(X, y)`` is the accuracy; ``get_params``/``set_params`` make it
    clonable, so ``cross_val_score(Estimator(sketch), X, y, groups=episodes,
    cv=GroupKFold(5))`` judges a sketch on episodes it did not see. scikit-learn itself
    is needed only by its own tools (``__sklearn_tags__`` imports it).

    ``units``: as for :func:`synthesize`; ``options``: synthesis options by name."""

    def __init__(self, sketch: Program | str | Path, units: Mapping[str, str] | None = None, **options: Any) -> None:
        self.sketch = sketch
        self.units = units
        self.options = options

    def get_params(self, deep: bool = True) -> dict[str, Any]:
        """The constructor's arguments by name (scikit-learn's ``clone`` rebuilds from them)."""
        return {"sketch": self.sketch, "units": self.units, **self.options}

    def set_params(self, **params: Any) -> Estimator:
        """Change constructor arguments (``sketch``, ``units``, any synthesis option); ``self``."""
        for key, value in params.items():
            if key in ("sketch", "units"):
                setattr(self, key, value)
            else:
                self.options[key] = value
        return self

    def fit(self, X: Table, y: Sequence[str] | np.ndarray | None = None) -> Estimator:  # noqa: N803 - sklearn's names
        """Synthesize the program from the rows ``X`` labelled ``y`` (None: ``X`` has a
        ``next`` column); sets ``program_``, ``result_`` and ``classes_``."""
        import numpy as np

        self.result_ = synthesize(self.sketch, _labelled(X, y), units=self.units, **self.options)
        self.program_ = self.result_.program
        self.classes_ = np.array(self.program_.actions)
        return self

    def predict(self, X: Table) -> np.ndarray:  # noqa: N803
        """The program's next action on every row of ``X``."""
        if not hasattr(self, "program_"):
            raise UsageError("predict(): fit the estimator first")
        return self.program_.predict(X, units=self.units)

    def score(self, X: Table, y: Sequence[str] | np.ndarray) -> float:  # noqa: N803
        """The fraction of rows of ``X`` whose prediction is ``y`` (``ldips eval``'s accuracy)."""
        import numpy as np

        return float(np.mean(self.predict(X) == np.asarray(y)))

    def __sklearn_tags__(self) -> Any:
        """A classifier that validates its own input (strings, vector columns: not a numeric matrix)."""
        from sklearn.utils import ClassifierTags, Tags, TargetTags

        return Tags(estimator_type="classifier", target_tags=TargetTags(required=True),
                    classifier_tags=ClassifierTags(), no_validation=True)

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items() if v is not None)
        return f"Estimator({args})"


def _labelled(X: Table, y: Sequence[str] | np.ndarray | None) -> Table:  # noqa: N803
    """``X`` with ``y`` as its ``next`` column."""
    if y is None:
        return X
    labels = [str(v) for v in y]
    if _is_dataframe(X):
        frame: Any = X  # a pandas DataFrame (pandas is not a dependency: untyped here)
        return frame.assign(next=labels)
    if isinstance(X, Mapping) or getattr(getattr(X, "dtype", None), "names", None):
        columns, _ = _columns(X)
        return {**columns, "next": labels}
    if isinstance(X, Sequence) and not isinstance(X, str) and all(isinstance(r, Mapping) for r in X):
        if len(X) != len(labels):
            raise UsageError(f"fit(): {len(X)} rows but {len(labels)} labels")
        return [{**r, "next": v} for r, v in zip(X, labels)]
    raise UsageError("fit(X, y): X is a DataFrame, a dict of arrays or a list of records when y is given "
                     "(a CSV has its own next column)")


# -- evaluation and repair ------------------------------------------------------------------
def evaluate(program: Program | str | Path, demos: Table, *, units: Mapping[str, str] | None = None) -> Score:
    """How well ``program`` agrees with ``demos``, as ``ldips eval`` scores it: a
    :class:`ldips.data.score.Score` (``rows``, ``correct``, ``accuracy``,
    ``balanced_accuracy``, ``transitions``: the keys of ``ldips eval --format json``)."""
    prog = _program(program)
    prog._require_program("evaluate")
    return api.evaluate(prog.checked, _read_table(demos, prog, units))[1]


@dataclass(frozen=True)
class RepairResult:
    """What :func:`repair` wrote: the repaired :attr:`program` and the :attr:`report`
    (``ldips repair --report``'s JSON object, as a dict: ``before``, ``after``,
    ``changes``, ``thresholds``, ``extensions``, ``notes`` ...)."""

    program: Program
    report: dict[str, object] = field(repr=False)
    #: the scores on the corrections before and after
    before: Score = field(repr=False)
    after: Score = field(repr=False)
    #: the repaired program reaches ``min_accuracy`` on the corrections
    met: bool = True
    repaired: Any = field(default=None, repr=False, compare=False)  # ldips.repair.fit.Repair

    def report_lines(self) -> list[str]:
        """The report ``ldips repair`` prints: accuracy before and after, each moved
        threshold with its unit and place, each grown condition, the notes."""
        from ldips.repair.fit import report_lines

        return report_lines(self.repaired, self.program.name)


def repair(program: Program | str | Path, corrections: Table, *, units: Mapping[str, str] | None = None,
           only: Sequence[str] | None = None, max_change: float | None = None, extend: bool = False,
           min_gain: float | None = None, depth: int = 2, balanced: bool = False,
           min_accuracy: float = 0.0) -> RepairResult:
    """Move ``program``'s thresholds as little as possible to agree with ``corrections``
    (and, with ``extend``, grow a condition), as ``ldips repair`` does; the options
    are its flags (``only``: ``--only`` names; ``max_change``: a fraction)."""
    prog = _program(program)
    prog._require_program("repair")
    api.check_range("depth", depth, 1, 6, whole=True)
    table = _read_table(corrections, prog, units)
    done = api.repair(prog.checked, table, only=only, max_change=max_change, extend=extend, min_gain=min_gain,
                      depth=depth, balanced=balanced, program_name=prog.name, min_accuracy=min_accuracy)
    source = SourceFile(prog.name, done.text)
    report = done.as_json()
    return RepairResult(Program(done.checked, source), report, done.result.before, done.result.after, done.met,
                        done.result)


# -- simulated tasks --------------------------------------------------------------------------
@dataclass(frozen=True)
class RunResult:
    """The outcome of :func:`run`, its attributes the keys of ``ldips run --format json``:
    ``success_rate``, ``ci95``, ``outcomes``, ``intervals``, ``seconds``, and
    ``<outcome>_rate`` for each outcome the task has (``crash_rate``)."""

    env: str
    program: str
    episodes: int
    seed: int
    outcomes: dict[str, int]
    seconds: float
    #: each outcome's 95% Wilson interval
    intervals: dict[str, tuple[float, float]]
    extra: dict[str, object] = field(default_factory=dict)

    @classmethod
    def of(cls, result: TaskRun, program: str) -> RunResult:
        """From a task's :class:`ldips.envs.base.RunResult`."""
        return cls(result.env, program, result.episodes, result.seed, dict(result.outcomes), result.seconds,
                   {k: result.ci95(k) for k in result.outcomes}, dict(result.extra))

    def rate(self, outcome: str) -> float:
        """The fraction of episodes that ended in ``outcome``."""
        return self.outcomes.get(outcome, 0) / self.episodes if self.episodes else 0.0

    @property
    def success_rate(self) -> float:
        """The fraction of episodes that succeeded."""
        return self.rate("success")

    @property
    def ci95(self) -> tuple[float, float]:
        """The 95% Wilson interval of :attr:`success_rate`."""
        return self.intervals.get("success", (0.0, 1.0))

    def __getattr__(self, name: str) -> float:
        if name.endswith("_rate") and name[:-5] in self.__dict__.get("outcomes", {}):
            return self.rate(name[:-5])
        raise AttributeError(f"{type(self).__name__!r} object has no attribute {name!r}")

    def as_json(self) -> dict[str, object]:
        """The object ``ldips run --format json`` prints (without ``ok``)."""
        return {"env": self.env, "program": self.program, "episodes": self.episodes, "seed": self.seed,
                "success_rate": self.success_rate, "ci95": list(self.ci95),
                **{f"{k}_rate": self.rate(k) for k in self.outcomes},
                "outcomes": dict(self.outcomes), "seconds": self.seconds,
                "intervals": {k: list(v) for k, v in self.intervals.items()}, **self.extra}


def run(program: Program | str | Path, env: str, *, episodes: int | None = None, seed: int | None = None,
        physics: str | None = None, workers: int | None = None) -> RunResult:
    """Run ``program`` as the policy of the simulated task ``env`` (``ldips envs``
    lists them) on ``episodes`` problems of ``seed`` (default: the task's standard
    test set), as ``ldips run`` does. ``workers``: processes (None: this one).

    :class:`ldips.errors.InvalidInput` when the program does not fit the task;
    :class:`ldips.errors.UsageError` for an unknown task, a negative seed or
    episode count; :class:`ldips.errors.MissingExtra` without the simulator."""
    if episodes is not None:
        api.check_range("episodes", episodes, 1, None, whole=True)
    api.check_seed(seed, "seed")
    prog = _program(program)
    task = api.get_task(env)
    api.check_physics(task, physics)
    api.check_simulator(task)
    diags = Diagnostics()
    policy = api.program_for_task(prog.source, task, diags)
    if policy is None:
        raise InvalidInput(diags, {prog.name: prog.source})
    if workers is None:
        result = api.run_task(task, policy, episodes, seed, physics=physics)
    else:
        with api.executor("local", workers) as ex:
            result = api.run_task(task, policy, episodes, seed, executor=ex, physics=physics)
    return RunResult.of(result, prog.name)
