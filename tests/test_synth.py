"""Synthesis recovers known rules from generated demonstrations (issue 3).

Each ground truth labels random states; the synthesized program is judged
on *fresh* rows drawn with another seed, not only on its training rows.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from ldips import api
from ldips.cli import main
from ldips.demos import to_csv
from ldips.diagnostics import Diagnostics
from ldips.parser import parse_text
from ldips.checker import check
from ldips.score import score
from ldips.solve import Atom, Problem, solve
from ldips.synth import Options, synthesize
from ldips.synthetic import demonstrate, kick_states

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


def checked(text: str):
    diags = Diagnostics()
    c = check(parse_text(text), "<test>", diags)
    assert c is not None, [d.message for d in diags.items]
    return c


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
    assert "2.5" in result.text  # max margin + shortest decimal: the round value


def test_one_threshold_stop_go_from_the_header_alone():
    truth = STOP_GO + "\nif gap < 2.5: Stop\nelse: Go\n"
    result, test = synth_and_test(STOP_GO, truth, 300)
    assert result.met and test.accuracy >= 0.98


def test_figure1_kick_rule_from_the_figure1c_sketch():
    result, test = synth_and_test(KICK_SKETCH, KICK_TRUTH, 400, sampler=kick_states)
    assert result.met
    assert test.accuracy >= 0.98
    assert "norm(v_b) > 1" in result.text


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


def test_ablation_counts_move_in_the_expected_direction():
    truth = checked(KICK_TRUTH)
    train = demonstrate(truth, 200, seed=5, sampler=kick_states)
    counts = {}
    for dim in (True, False):
        for sig in (True, False):
            opts = Options(dim_pruning=dim, sig_pruning=sig, depth=3)
            counts[(dim, sig)] = synthesize(checked(KICK_SKETCH), train, opts).features.total_enumerated
    both, dim_only, sig_only, none = counts[(True, True)], counts[(True, False)], counts[(False, True)], counts[(False, False)]
    assert both < dim_only < none
    assert both < sig_only < none


def test_dimension_pruning_is_never_worse_on_fresh_rows():
    truth = STOP_GO + "\nif gap - v * t_h < 1.5: Stop\nelse: Go\n"
    sketch = STOP_GO + "\nif ?e < ?x: Stop\nelse: Go\n"
    _, with_dims = synth_and_test(sketch, truth, 300)
    _, without = synth_and_test(sketch, truth, 300, options=Options(dim_pruning=False))
    assert with_dims.accuracy >= without.accuracy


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
    formula = ("atom", 0) if k == 1 else (mode, ("atom", 0), ("atom", 1))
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


def test_cli_exit_3_writes_the_best_program_marked(tmp_path):
    truth = checked(STOP_GO + "\nif gap < 2: Stop\nelse: Go\n")
    train = demonstrate(truth, 200, seed=2, noise=0.1)
    (tmp_path / "d.csv").write_text(to_csv(truth.header, train.start, train.next, train.inputs))
    (tmp_path / "s.asp").write_text(STOP_GO + "\nif gap < ?x: Stop\nelse: Go\n")
    res = CliRunner().invoke(main, ["synth", str(tmp_path / "s.asp"), str(tmp_path / "d.csv"), "-o", str(tmp_path / "p.asp")])
    assert res.exit_code == 3
    text = (tmp_path / "p.asp").read_text()
    assert text.startswith("# ldips synth: best program found; it does NOT meet")
    assert CliRunner().invoke(main, ["check", str(tmp_path / "p.asp")]).exit_code == 0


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
