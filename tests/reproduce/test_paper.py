"""The paper's numbers (ldips.reproduce.paper) and how the README compares ours with them."""

from __future__ import annotations

import json
import re
from collections import Counter

import pytest
from conftest import ROOT

from ldips.reproduce import paper
from ldips.reproduce.cells import over_seeds
from ldips.reproduce.readme import agrees, comparisons, coverage, section

TABLES_MD = ROOT.parent / "shared" / "PAPER_TABLES.md"


def _markdown_numbers() -> dict[str, Counter]:
    """Per "## Table N" section of PAPER_TABLES.md, every number in its table rows (dashes skipped),
    as the paper prints them: percentages as fractions, counts as integers."""
    out: dict[str, Counter] = {}
    table = None
    for line in TABLES_MD.read_text(encoding="utf-8").splitlines():
        m = re.match(r"## (Table \d)", line)
        if m:
            table = m.group(1)
            out[table] = Counter()
            continue
        if table is None or not line.startswith("|") or set(line) <= set("|-: "):
            continue
        cells = [c.strip() for c in line.strip("|").split("|")][1:]
        if any(c in ("attacker", "enumerated atk", "attacker %", "attacker Ref") for c in cells):
            continue  # the header row
        for c in cells:
            if re.fullmatch(r"[\d,]+", c):
                v = int(c.replace(",", ""))
                out[table][v] += 1
    return out


@pytest.mark.skipif(not TABLES_MD.exists(), reason="../shared/PAPER_TABLES.md is not here")
def test_every_number_of_the_paper_tables_is_transcribed_once():
    want = _markdown_numbers()
    got: dict[str, Counter] = {t: Counter() for t in want}
    for n in paper.numbers():
        if n.value is None:
            continue
        table = n.id.split(" · ")[0]
        got[table][n.value if n.kind == "count" else int(round(100 * n.value))] += 1
    for table in want:
        assert got[table] == want[table], table
    assert sum(sum(c.values()) for c in want.values()) == 71  # 18 + 21 + 16 + 16


def test_paper_ids_are_unique_and_name_their_table():
    ids = [n.id for n in paper.numbers()]
    assert len(ids) == len(set(ids)) == 76  # 71 numbers and 5 dashes
    assert set(paper.by_table()) == {"success_rates", "features_enumerated", "data_efficiency", "sim_to_real"}
    assert paper.success("L3", "attacker") == paper.Number("Table 1 · LDIPS-L3 · attacker", 0.87, "rate")
    assert paper.success("tree_raw", "attacker") is None  # not in the paper
    assert paper.pruned_success("none", "passer").value is None  # the paper's dash
    assert paper.efficiency("lstm_full", "deflector", "examples").value == 440_385


def _success(rate: float, lo: float, hi: float, number: float | None, **extra) -> dict:
    return {"type": "success", "success_rate": rate, "ci95": [lo, hi], "episodes": 100, "seed": 0,
            "physics": "default", "paper": number, "paper_id": "Table 1 · Ref · attacker", **extra}


def test_agreement_is_the_paper_number_inside_our_interval():
    assert agrees(_success(0.87, 0.864, 0.883, 0.864))  # an end is inside
    assert not agrees(_success(0.874, 0.8645, 0.883, 0.86))  # 86 is not in 86.45-88.3: no rounding band
    assert not agrees(_success(0.874, 0.8645, 0.883, 0.89))
    assert agrees({"type": "status", "status": "over_memory", "reason": "r", "paper": None})  # dash, none
    assert not agrees(_success(0.5, 0.4, 0.6, None))  # a dash where we have a number
    assert agrees({"type": "count", "value": 175, "paper": 175})
    assert not agrees({"type": "count", "value": 178, "paper": 175})
    assert not agrees({"type": "count", "value": 175, "truncated": True, "paper": 175})


def test_a_number_over_seeds_has_its_spread_and_a_wide_enough_interval():
    runs = [_success(r, r - 0.05, r + 0.05, None) for r in (0.5, 0.6, 0.7)]
    cell = over_seeds(runs)
    assert cell["success_rate"] == pytest.approx(0.6) and cell["sd"] == pytest.approx(0.1)
    assert cell["per_seed"] == [0.5, 0.6, 0.7]
    # Student's t with 2 degrees of freedom: 0.6 -+ 4.303 * 0.1 / sqrt(3)
    assert cell["ci95"] == pytest.approx([0.6 - 0.24844, 0.6 + 0.24844], abs=1e-4)
    one = over_seeds(runs[:1])
    assert one["sd"] == 0.0 and one["ci95"][0] < 0.5 < one["ci95"][1]  # the Wilson interval of 100 episodes
    failed = {"type": "status", "status": "failed", "reason": "x"}
    assert over_seeds([runs[0], failed]) == failed


def _doc(table: str, cells: dict) -> dict:
    return {"table": table, "title": table, "description": "d", "scale": "tiny", "command": "c",
            "columns": [{"key": "method", "title": "method"}] + [{"key": k, "title": k} for k in cells],
            "rows": [{"key": "reference", "cells": {"method": {"type": "text", "value": "Reference"}, **cells}}],
            "extra_tables": [], "code": [], "notes": [], "plots": [], "data": {}}


def test_the_readme_fails_on_a_difference_without_a_reason_and_on_a_paper_number_left_out(tmp_path):
    from ldips.reproduce import readme

    number = paper.success("reference", "attacker")
    assert number is not None
    cells = {"attacker": {**_success(0.5, 0.45, 0.55, number.value), "paper_id": number.id}}
    (tmp_path / "success_rates.json").write_text(json.dumps(_doc("success_rates", cells)))
    assert [c[:3] for c in comparisons(tmp_path)] == [("success_rates", "reference", "attacker")]
    assert len(coverage(tmp_path)) == 17  # the other 17 of Table 1
    with pytest.raises(KeyError, match="reference"):
        section(tmp_path)
    text = section(tmp_path, strict=False)
    assert "no reason recorded" in text and "Not compared" in text
    readme.WHY[("success_rates", "reference", "attacker")] = "a reason."
    try:
        with pytest.raises(KeyError, match="shown beside no cell"):
            section(tmp_path)  # the reason is there; 17 numbers of Table 1 are still not shown
    finally:
        del readme.WHY[("success_rates", "reference", "attacker")]
