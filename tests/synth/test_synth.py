"""Synthesis recovers known rules from generated demonstrations.

Each ground truth labels random states; the synthesized program is judged
on *fresh* rows drawn with another seed, not only on its training rows.
"""

from __future__ import annotations

import importlib.util
import json
import re
import subprocess
import sys

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ldips import api
from ldips.api import check_source
from ldips.cli import main
from ldips.data.demos import to_csv
from ldips.lang.diagnostics import Diagnostics
from ldips.synth.l2.bank import enumerate_features
from ldips.lang.interp import decide_all
from ldips.lang.parser import parse_text
from ldips.lang.checker import check
from ldips.data.score import score
from ldips.synth.l1.solve import And, Atom, AtomIs, Or, Problem, solve
from ldips.lang.source import SourceFile
from ldips.synth.run import Options, synthesize
from ldips.data.synthetic import demonstrate, kick_states
from conftest import checked, ROOT


STOP_GO = """actions Stop, Go
input gap : num m
input v : num m/s
input t_h : num s
"""

KICK_HEADER = """actions Goto, Inter, Kick
input p_r : vec m
input v_r : vec m/s
input p_b : vec m
input v_b : vec m/s
"""
KICK_TRUTH = KICK_HEADER + """
if start == Kick || (dist(p_r, p_b) < 0.2 && norm(v_r - v_b) < 0.5): Kick
elif norm(v_b) > 1: Inter
else: Goto
"""
KICK_SKETCH = KICK_HEADER + """
if start == Kick || (dist(p_r, p_b) < ?x && norm(v_r - v_b) < ?x): Kick
elif ?e > ?x: Inter
else: Goto
"""



def synth_and_test(sketch: str, truth: str, rows: int, *, sampler=None, noise=0.0, options=Options()):
    truth_c, sketch_c = checked(truth), checked(sketch)
    kw = {"sampler": sampler} if sampler else {}
    train = demonstrate(truth_c, rows, seed=11, noise=noise, **kw)
    test = demonstrate(truth_c, 3000, seed=12, **kw)
    result = synthesize(sketch_c, train, options)
    program = checked(result.text)
    _, test_score = api.evaluate(program, test)
    return result, test_score


def test_one_threshold_stop_go_from_a_sketch():
    truth = STOP_GO + "\nif gap < 2.5: Stop\nelse: Go\n"
    result, test = synth_and_test(STOP_GO + "\nif gap < ?x: Stop\nelse: Go\n", truth, 200)
    assert result.training.accuracy == 1.0
    assert test.accuracy >= 0.98
    # max margin + shortest decimal: the round value (a whole line: "2.5" alone would match 12.5)
    assert re.search(r"^if gap < 2\.5: Stop$", result.text, re.M), result.text


def test_one_threshold_stop_go_from_the_header_alone():
    truth = STOP_GO + "\nif gap < 2.5: Stop\nelse: Go\n"
    result, test = synth_and_test(STOP_GO, truth, 300)
    assert result.met and test.accuracy >= 0.98


def test_figure1_kick_rule_from_the_figure1c_sketch():
    result, test = synth_and_test(KICK_SKETCH, KICK_TRUTH, 400, sampler=kick_states)
    assert result.met
    assert test.accuracy >= 0.98
    assert re.search(r"^elif norm\(v_b\) > 1: Inter$", result.text, re.M), result.text


def test_depth3_feature_mixing_three_dimensions():
    truth = STOP_GO + "\nif gap - v * t_h < 1.5: Stop\nelse: Go\n"
    result, test = synth_and_test(STOP_GO + "\nif ?e < ?x: Stop\nelse: Go\n", truth, 400)
    assert result.met
    assert test.accuracy >= 0.98


def test_label_noise_still_recovers_the_rule():
    truth = STOP_GO + "\nif gap / v < 1.2: Stop\nelse: Go\n"
    result, test = synth_and_test(STOP_GO + "\nif ?e < ?x: Stop\nelse: Go\n", truth, 400, noise=0.05,
                                  options=Options(min_accuracy=0.9))
    assert 0.9 <= result.training.accuracy < 1.0
    assert test.accuracy >= 0.98


def test_label_noise_header_alone():
    truth = STOP_GO + "\nif gap < 2.5: Stop\nelse: Go\n"
    result, test = synth_and_test(STOP_GO, truth, 400, noise=0.05, options=Options(min_accuracy=0.9))
    assert test.accuracy >= 0.98


def test_synthesis_is_deterministic():
    truth = checked(KICK_TRUTH)
    train = demonstrate(truth, 300, seed=3, sampler=kick_states)
    a = synthesize(checked(KICK_SKETCH), train).text
    b = synthesize(checked(KICK_SKETCH), train).text
    assert a == b


def _ablation_module():
    """benchmarks/ablation.py, the script behind the README's pruning table."""
    spec = importlib.util.spec_from_file_location("ablation", ROOT / "benchmarks" / "ablation.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


#: README "Pruning ablation": features enumerated at depth 3 with
#: (dimension pruning, signature pruning) = (on, on), (on, off), (off, on), (off, off).
README_ABLATION = {
    "kick (Figure 1)": (2691, 2723, 5781, 5821),
    "soccer attacker": (155, 155, 1779, 1779),
}


@pytest.mark.parametrize("task", sorted(README_ABLATION))
def test_ablation_counts_are_the_readme_table(task):
    """The counts `benchmarks/ablation.py` prints, on its own rows: pruning that
    keeps a duplicate or drops a distinct feature moves them. (The script runs
    the whole synthesis; the count is the enumerator's, so only that runs here:
    a second instead of six. `test_cli_report_counts_features_by_depth` checks
    the same numbers through `ldips synth --report`.)"""
    sketch, train, _test = _ablation_module().rows_for(task)
    counts = tuple(enumerate_features(sketch.header, train.inputs, 3, dim_pruning=dim, sig_pruning=sig).total_enumerated
                   for dim, sig in ((True, True), (True, False), (False, True), (False, False)))
    assert counts == README_ABLATION[task]
    both, dim_only, sig_only, none = counts
    # The normal form already drops most equal-valued rewrites before any value is
    # computed, so signature pruning removes few more (none on the attacker's rows).
    assert both <= dim_only < none and both < sig_only <= none


def test_cli_report_counts_features_by_depth(tmp_path):
    """`ldips synth --report` on the bundled kick demonstrations: features built and
    kept per depth, with and without signature pruning (the public view of L2),
    and without dimension pruning (the README's 7557)."""
    runner = CliRunner()
    got = {}
    for flag in ("", "--no-sig-pruning", "--no-dim-pruning"):
        report = tmp_path / f"r{flag}.json"
        res = runner.invoke(main, ["synth", str(ROOT / "sketches" / "kick.asp"), str(ROOT / "demos" / "kick.csv"),
                                   "--depth", "3", "--report", str(report), *([flag] if flag else [])])
        assert res.exit_code == 0, res.output
        got[flag] = json.loads(report.read_text())["features"]
    sig, nosig, nodim = got[""], got["--no-sig-pruning"], got["--no-dim-pruning"]
    assert (sig["enumerated"], nosig["enumerated"], nodim["enumerated"]) == (2691, 2723, 5781)
    assert nodim["built_by_depth"] == {"1": 4, "2": 62, "3": 7783}  # types only: more combinations
    # What is built does not depend on signature pruning; what is kept does (the
    # normal form drops repeated forms in both: 40 of 46 at depth 2 are new forms).
    assert sig["built_by_depth"] == nosig["built_by_depth"] == {"1": 4, "2": 46, "3": 2968}
    assert sig["kept_by_depth"] == {"1": 4, "2": 40, "3": 2647}
    assert nosig["kept_by_depth"] == {"1": 4, "2": 40, "3": 2679}


def _value_key(f) -> tuple:  # noqa: ANN001
    """What signature pruning compares: dimension and values to float32, NaNs and zeros alike."""
    q = np.asarray(f.values, dtype=np.float32).copy()
    q[np.isnan(q)] = np.nan
    q[q == 0] = 0.0
    return (f.dim, q.tobytes())


@pytest.mark.parametrize("sig", [True, False])
def test_signature_pruning_keeps_one_feature_per_value_vector(sig):
    from ldips.synth.l2.bank import enumerate_features

    truth = checked(KICK_TRUTH)
    train = demonstrate(truth, 150, seed=21, sampler=kick_states)
    fs = enumerate_features(checked(KICK_SKETCH).header, train.inputs, 3, sig_pruning=sig)
    keys = [_value_key(f) for f in fs.scalars]
    duplicates = len(keys) - len(set(keys))
    texts = {f.text for f in fs.scalars}
    # The normal form makes `norm(p_r - p_b)` the same expression as `dist(p_r, p_b)`
    # (the smaller is kept), with signature pruning or without.
    assert "dist(p_r, p_b)" in texts and "norm(p_r - p_b)" not in texts and "norm(p_b - p_r)" not in texts
    if sig:
        assert duplicates == 0
    else:
        # without it, the equal-valued rewrites the normal form does not open remain:
        # `abs(norm(p_r))`, `sqrt(dot(p_r, p_r))`, `dot(p_r, p_r) / norm(p_r)` beside `norm(p_r)`
        assert duplicates > 20
        assert {"norm(p_r)", "abs(norm(p_r))", "sqrt(dot(p_r, p_r))"} <= texts


def _fresh_accuracy(text: str, test) -> float:  # noqa: ANN001
    """Accuracy on fresh rows of a program that need not pass the dimension
    checker (without dimension pruning, synthesis may mix metres and seconds)."""
    f = parse_text(text)
    return float((decide_all(f.policy, f.actions, test.inputs, test.start) == test.next).mean())


def test_dimension_pruning_generalises_better_from_few_demonstrations():
    """The paper's claim on few rows (15, 20 and 30; four seeds each): with dimension
    pruning the program is never dimensionally wrong and predicts fresh rows
    better; without it, a wrong-unit feature that happens to fit often wins.
    Measured: pruning wins on 7 of the 12 training sets (mean gain 0.073), loses
    on none; 7 of the unpruned programs mix units."""
    truth = checked(STOP_GO + "\nif gap - v * t_h < 1.5: Stop\nelse: Go\n")
    sketch = checked(STOP_GO + "\nif ?e < ?x: Stop\nelse: Go\n")
    test = demonstrate(truth, 2000, seed=12)
    wins = losses = ill_formed = 0
    gain = []
    for rows in (15, 20, 30):
        for seed in range(4):
            train = demonstrate(truth, rows, seed=seed)
            with_dims = synthesize(sketch, train).text
            without = synthesize(sketch, train, Options(dim_pruning=False)).text
            checked(with_dims)  # always dimensionally valid
            ill_formed += check_source(SourceFile("<no-dims>", without), Diagnostics()) is None
            a, b = _fresh_accuracy(with_dims, test), _fresh_accuracy(without, test)
            wins += a > b
            losses += a < b
            gain.append(a - b)
    assert wins >= 5 and losses <= 1, (wins, losses)
    assert sum(gain) / len(gain) >= 0.03, gain
    assert ill_formed >= 3, ill_formed  # e.g. `sin(t_h) - v`: what pruning rules out


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(threshold=st.floats(0.3, 3.7), op=st.sampled_from(["<", ">"]), seed=st.integers(0, 10_000))
def test_a_synthesized_program_agrees_with_its_training_rows(threshold, op, seed):
    truth = checked(STOP_GO + f"\nif gap {op} {threshold!r}: Stop\nelse: Go\n")
    train = demonstrate(truth, 80, seed=seed)
    result = synthesize(checked(STOP_GO + "\nif ?e " + op + " ?x: Stop\nelse: Go\n"), train)
    assert result.training.accuracy == 1.0
    # the evaluator, run on the printed program, agrees with the reported score
    program = checked(result.text)
    assert score(api.predict(program, train), train).accuracy == result.training.accuracy


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), k=st.integers(1, 2), mode=st.sampled_from(["and", "or"]),
       ops=st.lists(st.sampled_from(["<", ">"]), min_size=2, max_size=2), noise=st.floats(0, 0.3))
def test_exact_path_matches_z3_optimum(seed, k, mode, ops, noise):
    rng = np.random.default_rng(seed)
    rows = 40
    values = [np.round(rng.uniform(0, 10, rows), 1) for _ in range(k)]
    atoms = tuple(Atom(("x", f"#{i}"), ops[i], values[i]) for i in range(k))
    formula = AtomIs(0) if k == 1 else (And if mode == "and" else Or)(AtomIs(0), AtomIs(1))
    want = rng.random(rows) < 0.5
    weight = rng.integers(1, 4, rows).astype(float)
    problem = Problem(formula, atoms, want, weight)
    fast = solve(problem, engine="exact")
    exact = solve(problem, engine="z3")
    assert fast.score == pytest.approx(exact.score)


def test_cli_synth_check_eval_round_trip(tmp_path):
    truth = checked(KICK_TRUTH)
    train = demonstrate(truth, 300, seed=1, sampler=kick_states)
    (tmp_path / "train.csv").write_text(to_csv(truth.header, train.start, train.next, train.inputs))
    (tmp_path / "s.asp").write_text(KICK_SKETCH)
    runner = CliRunner()
    res = runner.invoke(main, ["synth", str(tmp_path / "s.asp"), str(tmp_path / "train.csv"),
                               "-o", str(tmp_path / "p.asp"), "--report", str(tmp_path / "r.json")])
    assert res.exit_code == 0, res.output
    report = json.loads((tmp_path / "r.json").read_text())
    assert report["features"]["enumerated"] > 0
    assert runner.invoke(main, ["check", str(tmp_path / "p.asp")]).exit_code == 0
    ev = runner.invoke(main, ["eval", str(tmp_path / "p.asp"), str(tmp_path / "train.csv"), "--format", "json"])
    assert json.loads(ev.stdout)["accuracy"] == report["training"]["accuracy"]


def _noisy_stop_go(tmp_path) -> None:  # noqa: ANN001
    """s.asp (a one-threshold sketch) and d.csv (its rule with 10% of the labels flipped) in ``tmp_path``."""
    truth = checked(STOP_GO + "\nif gap < 2: Stop\nelse: Go\n")
    train = demonstrate(truth, 200, seed=2, noise=0.1)
    (tmp_path / "d.csv").write_text(to_csv(truth.header, train.start, train.next, train.inputs))
    (tmp_path / "s.asp").write_text(STOP_GO + "\nif gap < ?x: Stop\nelse: Go\n")


def test_cli_exit_3_writes_the_best_program_marked(tmp_path):
    _noisy_stop_go(tmp_path)
    res = CliRunner().invoke(main, ["synth", str(tmp_path / "s.asp"), str(tmp_path / "d.csv"), "-o", str(tmp_path / "p.asp"),
                                    "--min-accuracy", "1"])
    assert res.exit_code == 3
    text = (tmp_path / "p.asp").read_text()
    assert text.startswith("# ldips synth: best program found; it does NOT meet --min-accuracy 1")
    assert CliRunner().invoke(main, ["check", str(tmp_path / "p.asp")]).exit_code == 0


def test_without_min_accuracy_noisy_demonstrations_give_the_best_program_and_exit_0(tmp_path):
    """Nothing asked, nothing unmet: a noisy recording is not a failure (exit 3 only on request)."""
    _noisy_stop_go(tmp_path)
    res = CliRunner().invoke(main, ["synth", str(tmp_path / "s.asp"), str(tmp_path / "d.csv"), "-o", str(tmp_path / "p.asp"),
                                    "--report", str(tmp_path / "r.json")])
    assert res.exit_code == 0, res.output
    text = (tmp_path / "p.asp").read_text()
    assert "NOT meet" not in text and "NOT meet" not in res.output
    report = json.loads((tmp_path / "r.json").read_text())
    assert report["met_min_accuracy"] is True and 0.8 < report["training"]["accuracy"] < 1.0
    # the same program and the same figures as when the reached accuracy is asked for explicitly
    asked = CliRunner().invoke(main, ["synth", str(tmp_path / "s.asp"), str(tmp_path / "d.csv"),
                                      "--min-accuracy", str(report["training"]["accuracy"])])
    assert asked.exit_code == 0 and asked.stdout == text


def test_report_places_count_the_marker_line_of_a_program_below_min_accuracy(tmp_path):
    """Every threshold place the report gives (the program's list and each
    branch's) points at its number in the written file, marker line included."""
    _noisy_stop_go(tmp_path)
    res = CliRunner().invoke(main, ["synth", str(tmp_path / "s.asp"), str(tmp_path / "d.csv"), "-o",
                                    str(tmp_path / "p.asp"), "--report", str(tmp_path / "r.json"), "--min-accuracy", "1"])
    assert res.exit_code == 3
    lines = (tmp_path / "p.asp").read_text().split("\n")
    report = json.loads((tmp_path / "r.json").read_text())
    places = [(t["program_line"], t["program_column"], t["text"]) for t in report["thresholds"]]
    places += [(t["program_line"], t["program_column"], t["text"]) for b in report["branches"] for t in b["thresholds"]]
    assert len(places) == 2
    for line, column, text in places:
        assert lines[line - 1][column - 1:].startswith(text), (line, column, lines)


def test_cli_refuses_to_overwrite_the_sketch(tmp_path):
    (tmp_path / "s.asp").write_text(STOP_GO + "\nif gap < ?x: Stop\nelse: Go\n")
    truth = checked(STOP_GO + "\nif gap < 2: Stop\nelse: Go\n")
    train = demonstrate(truth, 50, seed=2)
    (tmp_path / "d.csv").write_text(to_csv(truth.header, train.start, train.next, train.inputs))
    before = (tmp_path / "s.asp").read_text()
    res = CliRunner().invoke(main, ["synth", str(tmp_path / "s.asp"), str(tmp_path / "d.csv"), "-o", str(tmp_path / "s.asp")])
    assert res.exit_code == 2
    assert (tmp_path / "s.asp").read_text() == before


def test_unmatchable_hole_dimension_is_a_clear_error(tmp_path):
    (tmp_path / "s.asp").write_text("actions Stop, Go\ninput gap : num m\n\nif ?e - 1 * gap > ?x && sin(?e) > 0: Stop\nelse: Go\n")
    truth = checked("actions Stop, Go\ninput gap : num m\n\nif gap < 2: Stop\nelse: Go\n")
    train = demonstrate(truth, 50, seed=2)
    (tmp_path / "d.csv").write_text(to_csv(truth.header, train.start, train.next, train.inputs))
    res = CliRunner().invoke(main, ["synth", str(tmp_path / "s.asp"), str(tmp_path / "d.csv")])
    assert res.exit_code == 1
    assert "Traceback" not in res.output


def test_contradictory_demonstrations_warn_and_still_synthesize(tmp_path):
    csv = "start,next,gap[m]\nGo,Go,5\nGo,Stop,5\nGo,Stop,1\nGo,Go,6\nStop,Stop,1\n"
    (tmp_path / "d.csv").write_text(csv)
    (tmp_path / "s.asp").write_text("actions Stop, Go\ninput gap : num m\n\nif gap < ?x: Stop\nelse: Go\n")
    res = CliRunner().invoke(main, ["synth", str(tmp_path / "s.asp"), str(tmp_path / "d.csv"), "--min-accuracy", "0.7"])
    assert res.exit_code == 0, res.output
    assert "W412" in res.output


def test_figure1_kick_rule_from_the_header_alone():
    result, test = synth_and_test(KICK_HEADER, KICK_TRUTH, 500, sampler=kick_states)
    assert result.met
    assert test.accuracy >= 0.98


def test_cli_holdout_reports_accuracy_on_held_out_episodes(tmp_path):
    truth = checked(STOP_GO + "\nif gap < 2: Stop\nelse: Go\n")
    train = demonstrate(truth, 300, seed=4)
    episode = np.arange(300) // 30  # ten episodes
    (tmp_path / "d.csv").write_text(to_csv(truth.header, train.start, train.next, train.inputs, episode))
    (tmp_path / "s.asp").write_text(STOP_GO + "\nif gap < ?x: Stop\nelse: Go\n")
    res = CliRunner().invoke(main, ["synth", str(tmp_path / "s.asp"), str(tmp_path / "d.csv"),
                                    "--holdout-episodes", "3", "--format", "json"])
    assert res.exit_code == 0, res.output
    obj = json.loads(res.stdout)
    assert obj["holdout"]["episodes"] == 3 and obj["holdout"]["rows"] == 90
    assert obj["training"]["rows"] == 210
    assert obj["holdout"]["accuracy"] >= 0.95


SHARED = """actions Stop, Slow, Go
input gap : num m
input v : num m/s
"""


def test_named_threshold_shared_by_branches_is_solved_jointly():
    truth = SHARED + "\nif gap < 1: Stop\nelif gap < 3 && v > 1.5: Slow\nelif gap / v < 2 && gap < 3: Slow\nelse: Go\n"
    sketch = SHARED + ("\nif gap < ?x_near: Stop\nelif gap < ?x_far && v > ?x_fast: Slow\n"
                       "elif gap / v < 2 && gap < ?x_far: Slow\nelse: Go\n")
    result, test = synth_and_test(sketch, truth, 300)
    assert result.training.accuracy == 1.0
    assert test.accuracy >= 0.98
    program = result.program.policy
    # one value for ?x_far in both branches
    far = [b.cond.left.right.value for b in program.branches[1:2]] + [program.branches[2].cond.right.right.value]
    assert far[0] == far[1]


def test_solver_timeout_says_so_and_still_finds_a_good_program(tmp_path):
    truth = checked(SHARED + "\nif gap < 1: Stop\nelif gap < 3 && v > 1.5: Slow\nelif gap / v < 2 && gap < 3: Slow\nelse: Go\n")
    train = demonstrate(truth, 300, seed=1)
    (tmp_path / "d.csv").write_text(to_csv(truth.header, train.start, train.next, train.inputs))
    (tmp_path / "s.asp").write_text(SHARED + "\nif gap < ?x_near: Stop\nelif gap < ?x_far && v > ?x_fast: Slow\n"
                                    "elif gap / v < 2 && gap < ?x_far: Slow\nelse: Go\n")
    res = CliRunner().invoke(main, ["synth", str(tmp_path / "s.asp"), str(tmp_path / "d.csv"),
                                    "--solver-timeout", "10", "--min-accuracy", "0.95"])
    assert res.exit_code == 0, res.output
    assert "W501" in res.output and "--solver-timeout" in res.output


def test_demonstrations_of_a_single_action_give_a_valid_constant_program(tmp_path):
    (tmp_path / "d.csv").write_text("start,next,gap[m]\nGo,Go,1\nGo,Go,3\n")
    (tmp_path / "s.asp").write_text("actions Wait, Go\ninput gap : num m\n")
    res = CliRunner().invoke(main, ["synth", str(tmp_path / "s.asp"), str(tmp_path / "d.csv"), "-o", str(tmp_path / "p.asp")])
    assert res.exit_code == 0, res.output
    assert "if true: Go\nelse: Go\n" in (tmp_path / "p.asp").read_text()
    assert CliRunner().invoke(main, ["check", str(tmp_path / "p.asp")]).exit_code == 0


def test_inputs_taken_from_the_csv_are_declared_in_the_program(tmp_path):
    (tmp_path / "s.asp").write_text("actions Wait, Go\n")
    (tmp_path / "d.csv").write_text("start,next,gap[m],v.x[m/s],v.y[m/s]\n"
                                    + "".join(f"Go,{'Wait' if g < 2 else 'Go'},{g},0,1\n" for g in (0.5, 1, 1.5, 2.5, 3, 4)))
    res = CliRunner().invoke(main, ["synth", str(tmp_path / "s.asp"), str(tmp_path / "d.csv"), "-o", str(tmp_path / "p.asp")])
    assert res.exit_code == 0, res.output
    text = (tmp_path / "p.asp").read_text()
    assert "input gap : num m" in text and "input v : vec m/s" in text
    assert CliRunner().invoke(main, ["check", str(tmp_path / "p.asp")]).exit_code == 0


# -- thresholds are printed strictly inside their interval ------------------------------------------
def test_threshold_between_two_decimals_is_not_an_endpoint(tmp_path):
    """Stop at 0.27 m, go at 0.28 m: the two-digit candidate is 0.28, the go row
    itself (0.28 / 0.01 is just above 28), so the printed threshold is 0.275."""
    (tmp_path / "s.asp").write_text("actions Stop, Go\ninput gap : num m\n\nif gap < ?x: Stop\nelse: Go\n")
    (tmp_path / "d.csv").write_text("start,next,gap[m]\nGo,Stop,0.05\nGo,Stop,0.27\nGo,Go,0.28\nGo,Go,0.9\n")
    res = CliRunner().invoke(main, ["synth", str(tmp_path / "s.asp"), str(tmp_path / "d.csv"), "--format", "json"])
    assert res.exit_code == 0, res.output
    obj = json.loads(res.stdout)
    assert obj["program"].endswith("\nif gap < 0.275: Stop\nelse: Go\n"), obj["program"]
    (hole,) = obj["branches"][0]["holes"]
    lo, hi = hole["interval"]
    assert (lo, hi) == (0.27, 0.28) and lo < float(hole["value"]) < hi


# -- division by zero: synthesis and evaluation agree that an infinite side is false ----------------
def test_synthesis_and_eval_agree_on_rows_dividing_by_zero(tmp_path):
    """`gap / v > ?x` on rows with v = 0 (gap / v is inf, or NaN for 0 / 0): the
    language says the comparison is false there. The threshold solver and the
    evaluator implement that rule separately; the reported training accuracy and
    `ldips eval` of the written program must agree."""
    rng = np.random.default_rng(3)
    gap = np.round(rng.uniform(0, 4, 60), 2)
    v = np.round(rng.uniform(0.2, 2, 60), 2)
    v[::6] = 0.0  # ten rows divide by zero
    gap[::12] = 0.0  # five of them 0 / 0
    stop = [vi != 0 and gi / vi > 2 for gi, vi in zip(gap, v)]  # the rule, by the language's semantics
    rows = "".join(f"Go,{'Stop' if s else 'Go'},{g},{vi}\n" for g, vi, s in zip(gap, v, stop))
    (tmp_path / "d.csv").write_text("start,next,gap[m],v[m/s]\n" + rows)
    (tmp_path / "s.asp").write_text("actions Stop, Go\ninput gap : num m\ninput v : num m/s\n\n"
                                    "if gap / v > ?x: Stop\nelse: Go\n")
    runner = CliRunner()
    res = runner.invoke(main, ["synth", str(tmp_path / "s.asp"), str(tmp_path / "d.csv"), "-o", str(tmp_path / "p.asp"),
                               "--format", "json"])
    assert res.exit_code == 0, res.output
    assert json.loads(res.stdout)["training"]["accuracy"] == 1.0
    ev = runner.invoke(main, ["eval", str(tmp_path / "p.asp"), str(tmp_path / "d.csv"), "--format", "json",
                              "--predictions", str(tmp_path / "pred.csv")])
    assert ev.exit_code == 0, ev.output
    assert json.loads(ev.stdout)["accuracy"] == 1.0
    import csv

    predicted = [row["predicted"] for row in csv.DictReader((tmp_path / "pred.csv").read_text().splitlines())]
    assert [predicted[i] for i in range(0, 60, 6)] == ["Go"] * 10


# -- known bugs: failing tests kept visible (strict: they fail loudly once fixed) -------------------
def test_no_dim_pruning_says_when_its_program_does_not_check(tmp_path):
    """Programs ldips synth writes check (ASP_LANGUAGE.md section 6); the ablation
    without dimension pruning can find one that does not (``sin(t_h) - v < -0.3``):
    it is still written, for the ablation, but marked, with W505, and exit 3."""
    truth = checked(STOP_GO + "\nif gap - v * t_h < 1.5: Stop\nelse: Go\n")
    train = demonstrate(truth, 15, seed=0)
    (tmp_path / "d.csv").write_text(to_csv(truth.header, train.start, train.next, train.inputs))
    (tmp_path / "s.asp").write_text(STOP_GO + "\nif ?e < ?x: Stop\nelse: Go\n")
    res = CliRunner().invoke(main, ["synth", str(tmp_path / "s.asp"), str(tmp_path / "d.csv"), "--no-dim-pruning",
                                    "-o", str(tmp_path / "p.asp")])
    written = CliRunner().invoke(main, ["check", str(tmp_path / "p.asp")])
    assert written.exit_code == 1 and "E203" in written.stderr  # the ablation's feature adds a time to a speed
    assert res.exit_code == 3, res.stderr
    assert "warning[W505]" in res.stderr and "E203 at" in res.stderr
    assert (tmp_path / "p.asp").read_text().startswith("# ldips synth --no-dim-pruning: this program is not "
                                                       "dimensionally correct (E203 at")
    # the place the marker gives is the place `ldips check` gives in the written file
    where = re.search(r"E203 at (\d+):(\d+)", (tmp_path / "p.asp").read_text()).groups()
    assert f"p.asp:{where[0]}:{where[1]}: error[E203]" in written.stderr, (where, written.stderr)
    # with dimension pruning the same sketch and rows give a program that checks, exit 0
    ok = CliRunner().invoke(main, ["synth", str(tmp_path / "s.asp"), str(tmp_path / "d.csv"),
                                   "-o", str(tmp_path / "q.asp")])
    assert ok.exit_code == 0 and CliRunner().invoke(main, ["check", str(tmp_path / "q.asp")]).exit_code == 0


# -- determinism -------------------------------------------------------------------------------------
def test_synthesis_with_z3_is_the_same_twice_in_one_process():
    """Z3 works in a context of its own per problem (ldips.synth.l1.solve._z3): in the shared
    main context the second run of the passer sketch returned another of several
    optimal models, so the program depended on what ran before it."""
    # In a fresh interpreter, so that what ran before in this one cannot decide the outcome.
    code = ("import sys\nfrom click.testing import CliRunner\nfrom ldips.cli import main\n"
            "args = ['synth', 'sketches/passer_sketch.asp', 'demos/passer_exact.csv']\n"
            "a, b = (CliRunner().invoke(main, args) for _ in range(2))\n"
            "assert a.exit_code == b.exit_code == 0, (a.output, b.output)\n"
            "sys.stdout.write(a.stdout + '\\0' + b.stdout)\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    first, second = proc.stdout.split("\0")
    assert first == second
