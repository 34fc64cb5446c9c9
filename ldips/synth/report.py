"""What a synthesis run reports, and the program it writes.

Takes: the reports the stages make (one per sketch branch, one for the
thresholds of every branch solved jointly, one per transition of a policy
written from a header), the program tree synthesis built with its numbers'
records (:class:`~ldips.synth.l1.atoms.Fitted`), and comment lines to
write above it.
Returns: :class:`Written` — the text, the program with every node at its
place in that text, and its thresholds with units, places and intervals —
and each report as JSON, its thresholds placed in that same text.

The program is printed once: :func:`ldips.lang.pretty.layout` gives the
places the parser would, and synthesis's numbers are found in the tree by
identity, so nothing is parsed back, no line number is corrected for the
comments above, and no two records are matched by place.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from ldips.lang import nodes as n
from ldips.lang.checker import Checked
from ldips.lang.pretty import layout, number
from ldips.lang.scaled import to_si, to_written
from ldips.lang.source import NO_SPAN, Span
from ldips.lang.thresholds import Threshold, finite_or_none, thresholds
from ldips.synth.l1.atoms import Fitted


# -- what a hole was filled with ---------------------------------------------------------------
@dataclass(frozen=True)
class HoleFill:
    """What one hole was filled with (a threshold's value, a feature, a predicate) and where
    the hole is first written in its condition."""

    key: n.HoleKey
    value: str  # as printed
    span: Span = NO_SPAN
    interval: tuple[float, float] | None = None
    engine: str = ""

    @property
    def hole(self) -> str:
        return n.key_text(self.key)

    @property
    def place(self) -> str:
        """``?e@11:6``."""
        return f"{self.hole}@{self.span.line}:{self.span.column}"

    @staticmethod
    def of(t: Fitted) -> HoleFill:
        """The fill of the ``?x`` a threshold fills."""
        assert t.hole is not None
        return HoleFill(t.hole, number(t.value), t.span, t.interval, t.engine)

    def as_json(self) -> dict[str, object]:
        return {"hole": self.hole, "key": list(self.key), "value": self.value, "engine": self.engine,
                "interval": list(self.interval) if self.interval else None,
                "line": self.span.line or None, "column": self.span.column or None}


# -- reports: one kind per way a part of the program was found ------------------------------
@dataclass(frozen=True, kw_only=True)
class _Decided:
    """The rows a report's condition decides: ``positives`` (demonstrated with its
    action) and ``negatives`` of the rows reaching it, the weight of those it decides
    as demonstrated of ``total``; the candidates tried; the numbers it wrote and the
    holes' fills."""

    positives: int
    negatives: int
    correct: float
    total: float
    tried: int = 0
    thresholds: tuple[Fitted, ...] = ()
    fills: tuple[HoleFill, ...] = ()  # what the sketch's holes were filled with

    @property
    def accuracy(self) -> float:
        return self.correct / self.total if self.total else 1.0

    @property
    def choice(self) -> str:
        """What a search chose beyond the condition, for the summary ("" when nothing)."""
        return ""


@dataclass(frozen=True, kw_only=True)
class SketchBranch(_Decided):
    """A branch of the sketch, its holes filled by ``layer``'s search."""

    index: int  # 0-based: the sketch's and the program's branch
    action: str
    condition: str  # as filled, printed
    layer: str

    @property
    def heading(self) -> str:
        return f"branch {self.index + 1} -> {self.action}"

    @property
    def program_branch(self) -> int | None:
        return self.index


@dataclass(frozen=True, kw_only=True)
class JointThresholds(_Decided):
    """Every branch's thresholds solved at once (a named hole shared by branches)."""

    layer = "L1"
    heading = "every branch at once (a named hole shared by branches)"
    program_branch = None


@dataclass(frozen=True)
class HeldOut:
    """A transition's cross-validated decisions: recall, false alarms and F1."""

    recall: float
    false_alarms: int
    f1: float
    atoms: int | None = None  # the predicate's atoms (Occam's choice)
    larger_f1: float | None = None  # the held-out F1 of the best larger predicate judged


@dataclass(frozen=True, kw_only=True)
class TransitionBranch(_Decided):
    """A branch ``start == START && P: ACTION`` of a policy written from a header alone."""

    index: int  # 0-based: the transition's place among the reports (the branch as learned)
    start: str
    action: str
    condition: str  # P, printed
    #: the branch of the written program that holds this condition (the policy is
    #: simplified after its branches are learned: identical conditions merged, branches
    #: deciding nothing dropped), None where the simplification folded it away
    branch: int | None = None
    mode: str | None = None  # the value of the boolean input splitting the start action (``left``, ``!left``)
    held_out: HeldOut | None = None  # with folds, of the chosen configuration and size
    weights: str = ""  # the class weighting chosen (plain, intermediate, balanced)
    depth: int = 0  # the feature depth chosen
    borrowed: str | None = None  # the transition whose condition this branch took
    layer = "L3"

    @property
    def heading(self) -> str:
        return f"{self.start}{f' ({self.mode})' if self.mode else ''} -> {self.action}"

    @property
    def program_branch(self) -> int | None:
        return self.branch

    @property
    def choice(self) -> str:
        """What was chosen and how it fared held out, for the summary."""
        out = ""
        if self.held_out is not None:
            h = self.held_out
            out = (f"; held out: recall {h.recall:.2f}, {h.false_alarms} false alarm(s), F1 {h.f1:.2f}"
                   f" ({self.weights} weights, depth {self.depth})")
            if h.atoms is not None and h.larger_f1 is not None:
                out += f"; {h.atoms} atom(s) chosen, the best larger F1 {h.larger_f1:.2f}"
        if self.borrowed:
            out += f"; condition borrowed from {self.borrowed}"
        if self.branch is None:
            out += "; not in the program (it decides no training row)"
        return out


BranchReport = SketchBranch | JointThresholds | TransitionBranch


def report_json(r: BranchReport, written: Written) -> dict[str, object]:
    """A report as ``--report`` writes it, its thresholds placed in ``written``."""
    match r:
        case SketchBranch():
            index, start, mode, action, condition, fills = r.index, None, None, r.action, r.condition, r.fills
            cv, weights, depth, borrowed, branch = None, None, None, None, None
        case JointThresholds():
            index, start, mode, action, condition, fills = 0, None, None, "(all branches, jointly)", "", r.fills
            cv, weights, depth, borrowed, branch = None, None, None, None, None
        case TransitionBranch():
            index, start, mode, action, condition, fills = r.index, r.start, r.mode, r.action, r.condition, ()
            cv = None if r.held_out is None else {
                "recall": r.held_out.recall, "false_alarms": r.held_out.false_alarms, "f1": r.held_out.f1,
                "atoms": r.held_out.atoms, "larger_f1": r.held_out.larger_f1}
            weights, depth, borrowed, branch = r.weights, r.depth, r.borrowed, r.branch
    return {
        "index": index, "start": start, "mode": mode, "action": action, "condition": condition,
        "layer": r.layer, "positives": r.positives, "negatives": r.negatives,
        "accuracy": r.accuracy, "candidates_tried": r.tried,
        "holes": [_fill_json(f, written) for f in fills],
        "thresholds": [fitted_json(t, written.first.get(id(t.node))) for t in r.thresholds],
        "cross_validation": cv, "class_weights": weights, "feature_depth": depth, "borrowed_from": borrowed,
        "program_branch": branch,
    }


def _fill_json(f: HoleFill, written: Written) -> dict[str, object]:
    """A hole's fill; a ``?x`` written in a unit other than SI with its value as written."""
    out = f.as_json()
    for t in written.thresholds:
        if t.shown is not None and t.hole is not None and (t.line, t.column) == (f.span.line, f.span.column):
            out = {**out, "value": t.text, "unit": t.unit,
                   "interval": None if f.interval is None else [t.written(float(x)) for x in f.interval]}
            break
    return out


def fitted_json(f: Fitted, t: Threshold | None) -> dict[str, object]:
    """A number synthesis wrote, with ``t``, the threshold where it first stands in the program
    (value, unit and interval as written there; ``si`` beside them where that unit is not SI)."""
    program = t.place if t is not None else NO_SPAN
    dim = t.dim if t is not None else None
    where = f.span if f.span != NO_SPAN else program
    shown = t is not None and t.shown is not None

    def written(x: float) -> float:
        return t.written(x) if t is not None else x

    si = {"si": {"value": f.value, "unit": None if dim is None else dim.unit(),
                 "interval": None if f.interval is None else [finite_or_none(float(x)) for x in f.interval]}}
    return {
        "hole": None if f.hole is None else n.key_text(f.hole), "key": None if f.hole is None else list(f.hole),
        "value": written(f.value), "text": number(written(f.value)),
        "unit": t.unit if t is not None and shown else None if dim is None else dim.unit(),
        "dimension": None if dim is None else dim.describe(),
        "feature": t.feature if t is not None else "", "op": t.op if t is not None else "",
        # where the hole is in the sketch; for a threshold L3 wrote, where it is in the program
        "line": where.line or None, "column": where.column or None,
        "in": "sketch" if f.span != NO_SPAN else "program",
        "program_line": program.line or None, "program_column": program.column or None,
        "interval": None if f.interval is None else [finite_or_none(written(float(x))) for x in f.interval],
        "engine": f.engine,
        **(si if shown else {}),
    }


# -- the written program ------------------------------------------------------------------------
@dataclass(frozen=True)
class Written:
    """A program as written: the text, the program with every policy node at its place in
    that text, and its thresholds in reading order."""

    text: str
    program: n.AspFile
    thresholds: tuple[Threshold, ...]
    #: id of a Fitted's node in the built tree -> the threshold where it first stands
    first: Mapping[int, Threshold]


def write(program: n.AspFile, sketch: Checked, fitted: Sequence[Fitted], *, above: Sequence[str] = (),
          sketch_name: str = "", program_name: str = "") -> Written:
    """``program`` (the tree synthesis built from ``sketch``) written below the comment lines
    ``above``, with its thresholds: units from the header, holes and their places from the
    sketch, intervals from the records ``fitted`` of the numbers synthesis made."""
    head = "".join(f"{line}\n" for line in above)
    header = sketch.header
    # printed with its numbers in the units they are written in; held (and placed) in SI
    body, located = layout(to_written(program, header), keep_header_text=True, above=head.count("\n"))
    located = to_si(located, header)
    by_node = {id(f.node): f for f in fitted}
    built: dict[int, int] = {}  # id of a located node -> id of the built node it stands for
    intervals: dict[int, tuple[float, float]] = {}
    if program.policy is not None and located.policy is not None:
        for b, placed in zip(program.policy.branches, located.policy.branches):
            for node, twin in zip(n.walk(b.cond), n.walk(placed.cond)):
                built[id(twin)] = id(node)
                f = by_node.get(id(node))
                if f is not None and f.interval is not None:
                    intervals[id(twin)] = (float(f.interval[0]), float(f.interval[1]))
    found = thresholds(located, sketch.header.input_types, sketch=sketch.file, sketch_name=sketch_name,
                       program_name=program_name, intervals=intervals, hole_dims=sketch.hole_dims,
                       units=header.unit_of)
    first: dict[int, Threshold] = {}
    for t in found:
        if t.node is not None and id(t.node) in built:
            first.setdefault(built[id(t.node)], t)
    return Written(head + body, located, found, first)
