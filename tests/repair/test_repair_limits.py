"""Which thresholds repair moves and how far: a shifted threshold comes back from
a handful of corrections, the others stay; ``--only`` and ``--max-change`` in
the library (``api.repair``) and through the command line."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from ldips import api
from ldips.lang.checker import check
from ldips.data.demos import to_csv
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.parser import parse
from ldips.errors import UsageError
from ldips.repair.fit import Limits, repair
from ldips.lang.source import SourceFile
from ldips.data.synthetic import demonstrate
from conftest import checked, recorded_runs, run_cli as run, SKETCHES

HEADER = "actions Stop, Go\ninput gap : num m\ninput v : num m/s\n\n"
# The simulator's rule; on the robot the gap threshold is 2.6 m, the speed's the same.
SIM = HEADER + "if gap < 2 || v > 1.5: Stop  # tuned in simulation\nelse: Go\n"
ROBOT = HEADER + "if gap < 2.6 || v > 1.5: Stop\nelse: Go\n"



def corrections(truth: str, rows: int, seed: int, gap=(0.0, 4.0), v=(0.0, 2.0)):  # noqa: ANN001, ANN201
    ranges = {"gap": gap, "v": v}
    return demonstrate(checked(truth), rows, seed=seed,
                       sampler=lambda h, k, rng: {name: rng.uniform(*ranges[name], k) for name, _ in h.inputs})


@pytest.fixture
def files(tmp_path: Path) -> tuple[str, str]:
    (tmp_path / "p.asp").write_text(SIM)
    d = corrections(ROBOT, 300, seed=2)
    (tmp_path / "d.csv").write_text(to_csv(checked(ROBOT).header, d.start, d.next, d.inputs))
    return str(tmp_path / "p.asp"), str(tmp_path / "d.csv")


# -- the threshold comes back; the others stay -----------------------------------------------------
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_shifted_threshold_is_repaired_back_from_a_handful_of_rows(seed: int) -> None:
    """Ten corrections near the robot's boundary: the threshold returns within the
    gap the rows leave (never more than 0.25 m from 2.6 m), the speed threshold
    keeps its text."""
    demos = corrections(ROBOT, 10, seed=seed, gap=(1.8, 3.4), v=(0.0, 1.4))
    fixed = repair(checked(SIM), demos)
    (change,) = fixed.changes
    assert change.old == 2 and abs(change.new - 2.6) < 0.25
    stop = demos.inputs["gap"][demos.next == 0]
    go = demos.inputs["gap"][demos.next == 1]
    assert stop.max() < change.new < go.min()  # decides every correction as demonstrated
    assert fixed.after.accuracy == 1.0 and fixed.before.accuracy < 1.0
    assert "v > 1.5: Stop  # tuned in simulation" in fixed.text
    # the repair generalises: fresh states labelled by the robot's rule
    test = corrections(ROBOT, 4000, seed=99)
    assert api.evaluate(checked(fixed.text), test)[1].accuracy > 0.97


def test_thresholds_that_need_not_move_do_not() -> None:
    """Three thresholds, corrections that only the middle one gets wrong: one change."""
    text = HEADER + "if gap < 1: Stop\nelif v > 1.5 && gap < 3: Stop\nelif v > 1.9: Stop\nelse: Go\n"
    robot = text.replace("v > 1.5", "v > 1.2")
    fixed = repair(checked(text), corrections(robot, 400, seed=4))
    assert [(c.old, c.comparison) for c in fixed.changes] == [(1.5, "v > 1.5")]
    assert 1.15 < fixed.changes[0].new < 1.25
    assert fixed.text == text.replace("v > 1.5", f"v > {fixed.changes[0].new!r}")


def test_repair_is_deterministic(files: tuple[str, str]) -> None:
    prog, csv = files
    outs = [run("repair", prog, csv, "--format", "json").stdout for _ in range(2)]
    assert outs[0] == outs[1]


# -- --only ---------------------------------------------------------------------------------------------
def test_only_restricts_the_moves_in_the_library() -> None:
    two = HEADER + "if gap < 2 || v > 1.5: Stop\nelse: Go\n"
    robot = two.replace("gap < 2", "gap < 2.6").replace("v > 1.5", "v > 1.2")
    demos = corrections(robot, 400, seed=5)
    both = repair(checked(two), demos)
    assert {c.feature for c in both.changes} == {"gap", "v"}
    for only in (["gap"], ["gap < 2"], ["5:10"], [" g a p "], ["p.asp:5:10"], ["gap < 2 m"]):
        fixed = repair(checked(two), demos, limits=Limits(only=tuple(only)))
        assert [c.feature for c in fixed.changes] == ["gap"], only
        assert "v > 1.5" in fixed.text
        assert fixed.after.accuracy < both.after.accuracy
    by_place = repair(checked(two), demos, limits=Limits(only=("5:19",)))  # the 1.5
    assert [c.feature for c in by_place.changes] == ["v"]
    with pytest.raises(UsageError):
        repair(checked(two), demos, limits=Limits(only=("1.5 m/s < v",)))  # the wrong way round
    assert [c.feature for c in repair(checked(two), demos, limits=Limits(only=("v > 1.5 m/s",))).changes] == ["v"]
    assert repair(checked(two), demos, limits=Limits(only=("gap", "v"))).changes == both.changes


def test_only_through_the_cli(files: tuple[str, str]) -> None:
    prog, csv = files
    r = run("repair", prog, csv, "--only", "v", "--format", "json")
    assert r.exit_code == 0
    obj = json.loads(r.stdout)
    # the gap threshold stays; only the speed's may move (and does, to win what it can)
    assert [t["movable"] for t in obj["thresholds"]] == [False, True]
    assert [c["feature"] for c in obj["changes"]] in ([], ["v"]) and "gap < 2 ||" in obj["program"]
    r = run("repair", prog, csv, "--only", "dist(p_r, p_b)")
    assert r.exit_code == 2
    assert r.stderr.splitlines() == [
        f"ldips: error: --only 'dist(p_r, p_b)' names no threshold of {prog} (give a compared feature, a "
        "comparison, or LINE:COL); its thresholds are: 5:10 gap < 2; 5:19 v > 1.5"]
    r = run("repair", prog, csv, "--only", "5:1", "--format", "json")
    assert r.exit_code == 2 and "is the place of no threshold" in json.loads(r.stdout)["error"]
    r = run("repair", prog, csv, "--only", "gap", "--only", "5:19")
    assert r.exit_code == 0 and "thresholds moved: 1 of 2 that may move" in r.stderr


# -- --max-change ---------------------------------------------------------------------------------------
def test_max_change_bounds_each_move() -> None:
    demos = corrections(ROBOT, 300, seed=6)
    free = repair(checked(SIM), demos)
    assert free.changes[0].new > 2.5
    bounded = repair(checked(SIM), demos, limits=Limits(max_change=0.1))
    (change,) = bounded.changes
    assert 2.0 < change.new <= 2.2  # 10% of 2 m
    assert free.before.correct < bounded.after.correct < free.after.correct
    assert repair(checked(SIM), demos, limits=Limits(max_change=0.5)).changes == free.changes


def test_max_change_of_a_threshold_at_zero_is_relative_to_the_feature_spread() -> None:
    at_zero = HEADER + "if v > 0: Stop\nelse: Go\n"
    robot = at_zero.replace("v > 0", "v > 0.6")
    demos = corrections(robot, 300, seed=7)  # v uniform on [0, 2]: spread about 0.58 m/s
    spread = float(np.std(demos.inputs["v"]))
    (change,) = repair(checked(at_zero), demos, limits=Limits(max_change=0.5)).changes
    assert 0.2 < change.new <= 0.5 * spread
    assert 0.55 < repair(checked(at_zero), demos).changes[0].new < 0.65


def test_max_change_through_the_cli(files: tuple[str, str]) -> None:
    prog, csv = files
    r = run("repair", prog, csv, "--max-change", "0.1", "--format", "json")
    assert r.exit_code == 0
    changes = {c["feature"]: c for c in json.loads(r.stdout)["changes"]}
    assert 2 < changes["gap"]["new"] <= 2.2 and changes["gap"]["unit"] == "m"
    assert all(abs(c["new"] - c["old"]) <= 0.1 * abs(c["old"]) + 1e-12 for c in changes.values())
    for bad in ("0", "-0.5", "nan", "two"):
        r = run("repair", prog, csv, "--max-change", bad)
        assert r.exit_code == 2 and "--max-change" in r.stderr, bad
    with pytest.raises(api.UsageError, match="--max-change"):
        api.repair(checked(SIM), corrections(ROBOT, 20, seed=1), max_change=float("inf"))


# -- the library entry point ------------------------------------------------------------------------
def test_api_repair_gives_a_checked_program_to_run() -> None:
    demos = corrections(ROBOT, 300, seed=8)
    done = api.repair(checked(SIM), demos, only=["gap"], max_change=0.5, extend=False)
    assert done.result.after.accuracy == 1.0
    _, again = api.evaluate(done.checked, demos)
    assert again == done.result.after
    assert done.units == ("m",)
    assert done.text == done.result.text and done.checked.file == done.result.program
    with pytest.raises(api.UsageError, match="names no threshold"):
        api.repair(checked(SIM), demos, only=["speed"])


# -- in the simulator ------------------------------------------------------------------------------------
def test_shifted_attacker_thresholds_come_back_from_ten_simulated_runs(tmp_path: Path) -> None:
    """The reference attacker with two thresholds shifted records ten runs in the
    soccer simulator; repairing the reference from them moves exactly those two
    back (within a few millimetres / mm/s: the runs bound them tightly), leaves the
    other two as written, and edits only their lines."""
    ref = SKETCHES / "attacker_ref.asp"
    source = ref.read_text()
    truth = source.replace("dist(p_r, p_b) < 0.3 &&", "dist(p_r, p_b) < 0.2 &&").replace(
        "norm(v_b) > 0.8", "norm(v_b) > 0.5")
    csv = recorded_runs(tmp_path, truth, source)
    r = run("repair", str(tmp_path / "attacker.asp"), csv, "-o", str(tmp_path / "fixed.asp"), "--format", "json")
    assert r.exit_code == 0, r.output
    obj = json.loads(r.stdout)
    moved = {(c["feature"], c["old"]): c["new"] for c in obj["changes"]}
    assert set(moved) == {("dist(p_r, p_b)", 0.3), ("norm(v_b)", 0.8)}
    assert abs(moved["dist(p_r, p_b)", 0.3] - 0.2) < 0.01 and abs(moved["norm(v_b)", 0.8] - 0.5) < 0.01
    assert obj["after"]["accuracy"] == 1.0 and obj["before"]["accuracy"] < 0.5
    fixed = (tmp_path / "fixed.asp").read_text()
    changed = [i for i, (a, b) in enumerate(zip(source.splitlines(), fixed.splitlines())) if a != b]
    assert changed == [11, 12] and len(fixed.splitlines()) == len(source.splitlines())
    assert "dist(p_r, p_b) < 0.45" in fixed.splitlines()[11]  # the Kick-hold threshold need not move


# -- --balanced -------------------------------------------------------------------------------------------
def test_balanced_weighs_the_rare_action_up(tmp_path: Path) -> None:
    """Two Stop rows (1.5 m, 1.7 m) around three Go rows, ten more Go rows far out:
    counting rows, the threshold moves just past 1.5 m (one Stop wrong); each
    action weighing the same, losing a Stop row costs more than the three Go
    rows, so 2 m (in (1.7 m, 3 m)) need not move."""
    rows = [("Stop", 1.5), ("Stop", 1.7), ("Go", 1.55), ("Go", 1.6), ("Go", 1.65)] + \
        [("Go", 3 + i / 10) for i in range(10)]
    csv = "start,next,gap[m],v[m/s]\n" + "".join(f"Go,{a},{g},1\n" for a, g in rows)
    (tmp_path / "p.asp").write_text(SIM.replace(" || v > 1.5", ""))
    (tmp_path / "d.csv").write_text(csv)
    p, d = str(tmp_path / "p.asp"), str(tmp_path / "d.csv")
    plain = json.loads(run("repair", p, d, "--format", "json").stdout)
    (change,) = plain["changes"]
    assert 1.5 < change["new"] <= 1.55 and plain["after"]["correct"] == 14
    balanced = json.loads(run("repair", p, d, "--balanced", "--format", "json").stdout)
    assert balanced["changes"] == [] and balanced["program"] == (tmp_path / "p.asp").read_text()
    assert balanced["after"]["correct"] == 12
