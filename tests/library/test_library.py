"""The Python library (ldips.load, synthesize, evaluate, repair, run; Program.decide/predict):
its answers are the command line's, its errors LdipsErrors carrying the diagnostics."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

import ldips
from ldips.errors import InvalidInput, LdipsError, UsageError
from conftest import ROOT, run_cli

KICK = ROOT / "sketches" / "kick.asp"
KICK_PROGRAM = ROOT / "sketches" / "kick_program.asp"
KICK_CSV = ROOT / "demos" / "kick.csv"
KICK_TEST = ROOT / "demos" / "kick_test.csv"
TOY = "actions Go, Stop\ninput d : num m\ninput v : vec m/s\ninput ok : bool\n" \
      "if start == Go && d < 1.5 && ok: Stop\nelif norm(v) > 2: Stop\nelse: Go\n"


def test_all_names_resolve_and_are_documented() -> None:
    for name in ldips.__all__:
        value = getattr(ldips, name)
        if name not in ("__version__", "Table"):  # Table: a type alias, documented in ldips.library
            assert getattr(value, "__doc__", None), name
    assert {"load", "synthesize", "evaluate", "repair", "run", "Program", "LdipsError"} <= set(ldips.__all__)
    from ldips import library

    for name in library.__all__:
        assert name in ldips.__all__, name


def test_import_stays_light() -> None:
    code = "import ldips, sys; print(sorted(m for m in sys.modules if m.split('.')[0] in ('numpy', 'lark', 'pandas')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


# -- load ---------------------------------------------------------------------------------
def test_load_path_and_text() -> None:
    p = ldips.load(KICK_PROGRAM)
    assert not p.is_sketch and p.actions == ("Goto", "Inter", "Kick")
    assert p.inputs == {"p_r": "vec m", "v_r": "vec m/s", "p_b": "vec m", "v_b": "vec m/s"}
    assert [t.text for t in p.thresholds] == ["0.2", "0.5", "1"]
    assert ldips.load(KICK.read_text()).is_sketch
    assert str(ldips.load(TOY)) == TOY


def test_load_errors_render_as_the_cli_prints_them(tmp_path) -> None:
    bad = tmp_path / "bad.asp"
    bad.write_text("actions Go, Stop\nif start == Go && d < 1: Stop\nelse: Go\n")
    with pytest.raises(InvalidInput) as info:
        ldips.load(bad)
    e = info.value
    assert isinstance(e, LdipsError) and e.exit_status == 1
    assert [d.code for d in e.errors] == ["E200"] and e.span is not None and e.span.line == 2
    cli = run_cli("check", str(bad))
    assert str(e) == cli.stderr.rstrip("\n")
    with pytest.raises(ldips.InputError):
        ldips.load(tmp_path / "missing.asp")


# -- decide / predict ---------------------------------------------------------------------
def test_decide_one_state() -> None:
    p = ldips.load(TOY)
    assert p.decide("Go", d=1.0, v=(0, 0), ok=True) == "Stop"
    assert p.decide("Go", d=1.0, v=(0, 0), ok=False) == "Go"
    assert p.decide("Stop", d=9.0, v=np.array([3.0, 0.0]), ok=False) == "Stop"
    assert p.decide("Stop", d=9.0, v=[1.0, 1.0], ok=False) == "Go"


@pytest.mark.parametrize("inputs, says", [
    ({"d": 1.0, "ok": True}, "missing input 'v'"),
    ({"d": 1.0, "v": (0, 0), "ok": True, "w": 2}, "no input 'w' is declared"),
    ({"d": "near", "v": (0, 0), "ok": True}, "input 'd' is a number"),
    ({"d": 1.0, "v": 3.0, "ok": True}, "input 'v' is a vector"),
    ({"d": 1.0, "v": (0, 0), "ok": 1}, "input 'ok' is a bool"),
])
def test_decide_names_the_bad_input(inputs: dict[str, object], says: str) -> None:
    with pytest.raises(UsageError, match=says):
        ldips.load(TOY).decide("Go", **inputs)


def test_decide_unknown_action_and_sketch() -> None:
    with pytest.raises(UsageError, match="unknown start action 'Fly'"):
        ldips.load(TOY).decide("Fly", d=1.0, v=(0, 0), ok=True)
    with pytest.raises(UsageError, match="sketch"):
        ldips.load(KICK).decide("Goto", p_r=(0, 0), v_r=(0, 0), p_b=(0, 0), v_b=(0, 0))


def test_predict_agrees_with_eval_predictions(tmp_path) -> None:
    pd = pytest.importorskip("pandas")
    p = ldips.load(KICK_PROGRAM)
    frame = pd.read_csv(KICK_TEST)
    want = p.predict(KICK_TEST)
    out = tmp_path / "pred.csv"
    assert run_cli("eval", str(KICK_PROGRAM), str(KICK_TEST), "--predictions", str(out)).exit_code == 0
    assert list(want) == list(pd.read_csv(out)["predicted"])
    assert list(p.predict(frame)) == list(want)
    # without the next column, as records, and as a dict of (n, 2) arrays with units given
    assert list(p.predict(frame.drop(columns=["next"]))) == list(want)
    assert list(p.predict(frame.head(5).to_dict("records"))) == list(want[:5])
    cols = {"start": frame["start"].to_numpy()}
    for v in ("p_r", "v_r", "p_b", "v_b"):
        cols[v] = frame[[c for c in frame.columns if c.startswith(v + ".")]].to_numpy()
    units = {"p_r": "m", "p_b": "m", "v_r": "m/s", "v_b": "m/s"}
    assert list(p.predict(cols, units=units)) == list(want)


def test_table_unit_mismatch_is_a_located_error() -> None:
    p = ldips.load(TOY)
    with pytest.raises(InvalidInput) as info:
        p.predict({"start": ["Go"], "d[s]": [1.0], "v": np.zeros((1, 2)), "ok": [True]})
    assert [d.code for d in info.value.errors] == ["E405"]
    assert "d[s]" in str(info.value)


def test_table_of_the_wrong_kind() -> None:
    with pytest.raises(UsageError, match="got int"):
        ldips.load(TOY).predict(3)
    with pytest.raises(UsageError, match="different lengths"):
        ldips.load(TOY).predict({"start": ["Go", "Go"], "d": [1.0], "v": np.zeros((2, 2)), "ok": [True, True]})


# -- synthesize / evaluate / repair ---------------------------------------------------------
def test_synthesize_from_a_dataframe_is_the_cli_program() -> None:
    pd = pytest.importorskip("pandas")
    r = ldips.synthesize(KICK, pd.read_csv(KICK_CSV))
    cli = run_cli("synth", "--quiet", str(KICK), str(KICK_CSV))
    assert r.text == cli.stdout
    assert r.met_min_accuracy and r.report["met_min_accuracy"] is True
    assert [t.text for t in r.thresholds] == ["0.2", "0.5", "1"]
    assert [t.unit for t in r.thresholds] == ["m", "m/s", "m/s"]
    assert r.report["thresholds"] == [t.as_json() for t in r.thresholds]
    assert ldips.evaluate(r.program, KICK_TEST).accuracy == 1.0


def test_synthesize_holdout_and_options() -> None:
    r = ldips.synthesize(KICK, KICK_CSV, holdout=KICK_TEST, depth=2, min_accuracy=1.0)
    assert r.holdout is not None and r.holdout.rows == 2000 and r.holdout.accuracy == 1.0
    with pytest.raises(UsageError, match="unknown synthesis option 'deepth'"):
        ldips.synthesize(KICK, KICK_CSV, deepth=2)
    with pytest.raises(UsageError, match=r"depth 0: must be an integer in 1..6"):
        ldips.synthesize(KICK, KICK_CSV, depth=0)
    with pytest.raises(UsageError, match="seed -1"):
        ldips.synthesize(KICK, KICK_CSV, seed=-1)


def test_synthesize_that_cannot_complete_raises_e500() -> None:
    with pytest.raises(InvalidInput) as info:
        ldips.synthesize(KICK, {"start": ["Goto"], "next": ["Kick"], "p_r": [(0, 0)], "v_r": [(0, 0)],
                                "p_b": [(0, 0)], "v_b": [(0, 0)]})
    assert [d.code for d in info.value.errors] == ["E500"]
    assert str(info.value).startswith(f"{KICK}:11:")


def test_evaluate_is_eval_json() -> None:
    score = ldips.evaluate(KICK_PROGRAM, KICK_TEST)
    cli = json.loads(run_cli("eval", "--format", "json", str(KICK_PROGRAM), str(KICK_TEST)).stdout)
    assert {k: cli[k] for k in ("rows", "correct", "accuracy", "balanced_accuracy")} == \
        {"rows": score.rows, "correct": score.correct, "accuracy": score.accuracy,
         "balanced_accuracy": score.balanced_accuracy}
    with pytest.raises(InvalidInput) as info:
        ldips.evaluate(KICK_PROGRAM, {"start": ["Goto"], "next": ["Fly"]})
    assert "E403" in {d.code for d in info.value.errors}
    with pytest.raises(UsageError, match="sketch"):
        ldips.evaluate(KICK, KICK_TEST)


def test_repair_is_the_function_after_the_stage_is_imported(tmp_path) -> None:
    """``import ldips.repair.fit`` (the CLI's repair, any test of it) makes the package
    attribute ``ldips.repair`` the stage's package: it must still be the library's repair."""
    import importlib

    importlib.import_module("ldips.repair.fit")
    moved = tmp_path / "moved.asp"
    moved.write_text(KICK_PROGRAM.read_text().replace("< 0.2 &&", "< 0.1 &&"))
    assert ldips.repair(moved, KICK_CSV).after.accuracy == ldips.library.repair(moved, KICK_CSV).after.accuracy


def test_repair_moves_a_threshold_as_the_cli_does(tmp_path) -> None:
    moved = tmp_path / "moved.asp"
    moved.write_text(KICK_PROGRAM.read_text().replace("< 0.2 &&", "< 0.1 &&"))
    r = ldips.repair(moved, KICK_CSV)
    cli = run_cli("repair", str(moved), str(KICK_CSV))
    assert r.program.text == cli.stdout
    assert r.after.accuracy > r.before.accuracy and r.met
    assert r.report["after"] == r.after.as_json()
    assert any("0.1" in line for line in r.report_lines())


# -- run --------------------------------------------------------------------------------------
def test_run_attributes_are_the_json_keys() -> None:
    pytest.importorskip("gymnasium")
    program = ROOT / "sketches" / "attacker_ref.asp"
    r = ldips.run(program, "soccer-attacker", episodes=4, seed=3)
    cli = json.loads(run_cli("run", "--env", "soccer-attacker", str(program), "--episodes", "4", "--seed", "3",
                             "--format", "json", "--quiet").stdout)
    obj = r.as_json()
    for key in cli:
        # times; the CLI uses every core; the CLI's --demonstrator (none asked: null)
        if key not in ("ok", "seconds", "cpu_s", "workers", "diagnostics", "demonstrator"):
            assert obj[key] == cli[key], key
    assert r.success_rate == cli["success_rate"] and list(r.ci95) == cli["ci95"]
    for k in r.outcomes:
        assert getattr(r, f"{k}_rate") == cli[f"{k}_rate"]
    with pytest.raises(AttributeError):
        _ = r.flying_rate


def test_run_refuses_bad_seeds_and_tasks() -> None:
    program = ROOT / "sketches" / "attacker_ref.asp"
    with pytest.raises(UsageError, match="seed -1"):
        ldips.run(program, "soccer-attacker", episodes=2, seed=-1)
    with pytest.raises(UsageError, match="unknown task"):
        ldips.run(program, "chess")
    with pytest.raises(InvalidInput) as info:
        ldips.run(KICK_PROGRAM, "highway", episodes=1)
    assert {d.code for d in info.value.errors} == {"E600"}


# -- the scikit-learn estimator -------------------------------------------------------------
def test_estimator_in_scikit_learn_cross_validation() -> None:
    pd = pytest.importorskip("pandas")
    sklearn = pytest.importorskip("sklearn")
    from sklearn.base import clone
    from sklearn.model_selection import GroupKFold, cross_val_score

    frame = pd.read_csv(KICK_CSV)
    X, y = frame.drop(columns=["next"]), frame["next"]
    est = ldips.Estimator(KICK, depth=2)
    twin = clone(est)
    assert twin.get_params() == est.get_params() == {"sketch": KICK, "units": None, "depth": 2}
    assert sklearn.base.is_classifier(est)
    scores = cross_val_score(est, X, y, groups=frame["episode"], cv=GroupKFold(3))
    assert list(scores) == [1.0, 1.0, 1.0]
    test = pd.read_csv(KICK_TEST)
    est.fit(X, y)
    assert list(est.classes_) == ["Goto", "Inter", "Kick"]
    assert est.score(test.drop(columns=["next"]), test["next"]) == 1.0
    assert est.program_.text == ldips.synthesize(KICK, KICK_CSV, depth=2).text


def test_estimator_fit_learns_from_its_labels() -> None:
    # y decides what is learned: labels that say "Kick" nowhere give a program that never kicks
    pd = pytest.importorskip("pandas")
    frame = pd.read_csv(KICK_CSV)
    frame = frame[frame["start"] != "Kick"]
    relabelled = frame["next"].replace({"Kick": "Goto"})
    est = ldips.Estimator(KICK, depth=2, min_accuracy=0.0).set_params(cv=0)
    assert est.get_params()["cv"] == 0
    est.fit(frame.drop(columns=["next"]), relabelled)
    assert "Kick" not in set(est.predict(frame.drop(columns=["next"])))
    with pytest.raises(UsageError, match="fit the estimator first"):
        ldips.Estimator(KICK).predict(frame)


def test_table_warnings_reach_the_synthesis_result() -> None:
    pd = pytest.importorskip("pandas")
    frame = pd.read_csv(KICK_CSV)
    twin = frame.iloc[[0]].copy()
    twin["next"] = "Kick" if twin["next"].iloc[0] != "Kick" else "Goto"  # the same state, another action
    r = ldips.synthesize(KICK, pd.concat([frame, twin]), min_accuracy=0.0)
    assert "W412" in {d.code for d in r.warnings}  # contradicting rows, as ldips synth warns
