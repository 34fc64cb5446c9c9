"""Synthesis with an executor: the cross-validation folds' paths
grown by a local pool or by Ray give the same program, byte for byte, and the
same report as growing them in this process.

The tables of the small bundled problems are below
:data:`ldips.synth.l3.predicates.PARALLEL_CELLS` (where shipping them would cost more
than the search), so the tests lower it to 0 to make the executor do the
work, and count its maps to be sure it did.
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import pytest

from ldips import api
from ldips.synth.l3 import predicates
from ldips.lang.diagnostics import Diagnostics
from ldips.infra.executor import LocalExecutor
from ldips.synth.run import Options, synthesize

from conftest import ROOT, run_cli

HEADER = ROOT / "sketches/kick_header.asp"
DEMOS = ROOT / "demos/kick.csv"


def _problem():  # noqa: ANN202 - (Checked, Demos)
    diags = Diagnostics()
    checked = api.load_asp(HEADER, diags)
    table, header = api.load_demos_for(checked.header, DEMOS, diags)
    assert table is not None and not diags.has_errors, [d.message for d in diags]
    if header is not None and header is not checked.header:
        from dataclasses import replace

        checked = replace(checked, header=header)
    return checked, table


class Counting(LocalExecutor):
    """A local pool that counts the units it was given."""

    def __init__(self, workers: int) -> None:
        super().__init__(workers)
        self.units = 0

    def map(self, fn, units, **kw):  # noqa: ANN001, ANN003, ANN201
        units = list(units)
        self.units += len(units)
        return super().map(fn, units, **kw)


def _report(result) -> dict:  # noqa: ANN001
    """The result's JSON without its timings (they differ from run to run)."""
    out = result.as_json()
    out.pop("seconds")
    return out


def test_a_pool_writes_the_same_program_as_one_process(monkeypatch):
    checked, table = _problem()
    alone = synthesize(checked, table, Options())
    assert alone.cross_validation is not None  # folds were searched: there was work to spread
    monkeypatch.setattr(predicates, "PARALLEL_CELLS", 0)
    with Counting(2) as pool:
        began = time.monotonic()
        pooled = synthesize(checked, table, Options(), executor=pool)
        wall = time.monotonic() - began
        assert pool.units > 0, "the pool grew no path"
        assert pool._pool is not None  # the units ran in worker processes, not inline
    assert pooled.text == alone.text
    assert _report(pooled) == _report(alone)
    # the layers' times still add up to no more than the run's wall time (the
    # workers' own clocks, which overlap, are shares of it), none negative
    assert 0 < sum(pooled.seconds.values()) <= wall, (pooled.seconds, wall)
    assert min(pooled.seconds.values()) >= 0, pooled.seconds


def test_work_done_elsewhere_is_charged_in_the_shares_it_took_of_the_wall_time():
    """Two workers spent 0.8 s of their own clocks (half in L1) during 0.2 s of
    the run's wall time in L3: L1 is charged 0.1 s, taken from L3, so the
    layers still add up to the wall time."""
    from ldips.synth.budget import Budget

    budget = Budget.start(60.0)
    began = time.monotonic()
    with budget.layer("L3"):
        time.sleep(0.2)
        budget.absorb([{"L1": 0.3, "L3": 0.1}, {"L1": 0.1, "L3": 0.3}], 0.2)
    wall = time.monotonic() - began
    assert budget.seconds["L1"] == pytest.approx(0.1)
    assert 0.1 <= budget.seconds["L3"] <= wall - 0.1
    assert sum(budget.seconds.values()) <= wall


def test_small_tables_stay_in_this_process():
    checked, table = _problem()
    with Counting(2) as pool:
        synthesize(checked, table, Options(), executor=pool)
        assert pool.units == 0 and pool._pool is None


def test_ray_writes_the_same_program(monkeypatch):
    pytest.importorskip("ray", reason="Ray is not installed here (pip install 'ldips[ray]')")
    from ldips.infra.executor import RayExecutor

    checked, table = _problem()
    alone = synthesize(checked, table, Options())
    monkeypatch.setattr(predicates, "PARALLEL_CELLS", 0)
    monkeypatch.delenv("RAY_ADDRESS", raising=False)
    with RayExecutor(workers=2, address="local") as ray:
        on_ray = synthesize(checked, table, Options(), executor=ray)
    assert on_ray.text == alone.text
    assert _report(on_ray) == _report(alone)


def test_cli_workers_give_the_same_program_and_report(tmp_path, monkeypatch):
    monkeypatch.setattr(predicates, "PARALLEL_CELLS", 0)
    outs = {}
    for w in ("1", "2"):
        (tmp_path / w).mkdir()
        monkeypatch.chdir(tmp_path / w)  # the same file names: the report names the program's file
        run_cli("synth", str(HEADER), str(DEMOS), "-o", "p.asp", "--report", "r.json", "--workers", w, "--quiet")
        report = json.loads(Path("r.json").read_text())
        for timing in ("seconds", "seconds_total", "seconds_breakdown"):
            report.pop(timing)
        outs[w] = (Path("p.asp").read_bytes(), report)
    assert outs["1"][0] == outs["2"][0]
    assert outs["1"][1] == outs["2"][1]
