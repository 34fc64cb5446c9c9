"""A condition's holes are filled by the search their kind's table entry names
(ldips.lang.holes): a new kind is its entry and its search, with no other change."""

from __future__ import annotations

import pytest

from conftest import checked
from ldips import api
from ldips.data.demos import to_csv
from ldips.data.synthetic import demonstrate
from ldips.lang import holes
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.source import SourceFile
from ldips.synth.fill import Reaching, Searched, search
from ldips.synth.l1.holes import fill_thresholds

HEADER = "actions Stop, Go\ninput gap : num m\ninput v : num m/s\n"
CALLS: list[str] = []


def fill_tolerances(cond, occurrences, rows: Reaching, ctx) -> Searched:  # noqa: ANN001
    """A toy search for a new kind of threshold hole: the threshold search's answer, counted."""
    CALLS.append(",".join(h.text for h in occurrences))
    return fill_thresholds(cond, occurrences, rows, ctx)


def test_a_new_hole_kind_is_its_table_entry_and_its_search(monkeypatch: pytest.MonkeyPatch) -> None:
    tol = holes.HoleKind("t", holes.Role.THRESHOLD, "L1", f"{__name__}:fill_tolerances", "tolerance")
    monkeypatch.setattr(holes, "KINDS", holes.KINDS + (tol,))
    monkeypatch.setitem(holes.BY_LETTER, "t", tol)
    search.cache_clear()
    truth = checked(HEADER + "\nif gap < 2: Stop\nelse: Go\n")
    train = demonstrate(truth, 200, seed=1)
    diags = Diagnostics()
    sketch = api.check_source(SourceFile("s.asp", HEADER + "\nif gap < ?t_stop: Stop\nelse: Go\n"), diags)
    assert sketch is not None, [d.message for d in diags.items]
    assert sketch.hole_dims[("t", "stop")] is not None  # typed as a threshold: the dimension of gap
    demos, _ = api.load_demos(SourceFile("d.csv", to_csv(truth.header, train.start, train.next, train.inputs)),
                              sketch.header, diags)
    assert demos is not None
    done = api.synthesize(sketch, demos, diags, sketch_name="s.asp")
    assert done is not None and CALLS == ["?t_stop"]
    assert done.result.training.accuracy == 1.0 and "\nif gap < " in done.text
    (t,) = done.thresholds
    assert t.hole == "?t_stop" and t.unit == "m" and t.interval is not None
    search.cache_clear()


def test_a_hole_of_an_unknown_letter_is_malformed() -> None:
    diags = Diagnostics()
    assert api.check_source(SourceFile("s.asp", HEADER + "\nif gap < ?t: Stop\nelse: Go\n"), diags) is None
    assert [d.code for d in diags.errors] == ["E103"]
