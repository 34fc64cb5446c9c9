"""EM on unlabeled demonstrations: a generated case end to end, the soft program, bad input, reading them."""

from __future__ import annotations

import csv
import io
import json
import re
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from ldips.api import check_source, wants_em
from ldips.cli import main
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.interp import decide_all
from ldips.lang.parser import parse_text
from ldips.lang.source import SourceFile
from ldips.unlabeled.em import Unlabeled, initial_labels, learn, read_unlabeled
from ldips.unlabeled.soft import comparisons, log_transitions

SKETCH = """\
actions Low, High
input x : num m
input y : num m
observe u : num m/s
motor Low: u ~ normal(0.2, 0.3)
motor High: u ~ normal(1.0, 0.3 m/s)

if start == High || x > ?x: High
else: Low
"""
#: The generating rule: Low until x passes 5 m, then High for good.
THRESHOLD = 5.0


def _demos(seed: int = 0, episodes: int = 6, unit: str = "m/s", start: bool = False) -> tuple[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    head = ["episode", "t[s]", "x[m]", "y[m]", f"u[{unit}]"] + (["start"] if start else [])
    rows, truth = [head], []
    for e in range(episodes):
        x, a, prev = rng.uniform(0, 3), 0, 0
        for k in range(60):
            if a == 0 and x > THRESHOLD:
                a = 1
            u = (0.2 if a == 0 else 1.0) + rng.normal(0, 0.3)
            rows.append([str(e), f"{k * 0.1:.1f}", f"{x:.4f}", f"{rng.uniform(0, 9):.4f}", f"{u:.4f}"]
                        + ([("Low", "High")[prev]] if start else []))
            truth.append(a)
            prev = a
            x += 0.1 * (1.0 + rng.normal(0, 0.1))
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerows(rows)
    return buf.getvalue(), np.array(truth)


def _data(text: str, sketch: str = SKETCH):  # noqa: ANN202
    checked = check_source(SourceFile("s.asp", sketch), Diagnostics())
    assert checked is not None
    diags = Diagnostics()
    return checked, read_unlabeled(checked, SourceFile("d.csv", text), diags, "s.asp"), diags


def _run(tmp_path: Path, text: str, *args: str, sketch: str = SKETCH):  # noqa: ANN202
    (tmp_path / "s.asp").write_text(sketch)
    (tmp_path / "d.csv").write_text(text)
    return CliRunner().invoke(main, ["synth", str(tmp_path / "s.asp"), str(tmp_path / "d.csv"), *args])


def test_em_recovers_the_generating_threshold_and_labels(tmp_path: Path) -> None:
    text, truth = _demos()
    got = _run(tmp_path, text, "-o", str(tmp_path / "p.asp"), "--labels-out", str(tmp_path / "L.csv"),
               "--report", str(tmp_path / "r.json"))
    assert got.exit_code == 0, got.output
    report = json.loads((tmp_path / "r.json").read_text())
    (threshold,) = report["thresholds"]
    low, high = threshold["interval"]
    assert low < THRESHOLD < high
    iterations = report["em"]["iterations"]
    assert iterations and all("loglik" in it and "labels_changed" in it for it in iterations)
    labels = list(csv.DictReader((tmp_path / "L.csv").open()))
    inferred = np.array([r["next"] == "High" for r in labels])
    assert (inferred == truth).mean() >= 0.98
    p = np.array([[float(r["p_Low"]), float(r["p_High"])] for r in labels])
    np.testing.assert_allclose(p.sum(axis=1), 1.0, atol=1e-5)
    assert "iteration 1: log-likelihood" in got.stderr
    # deterministic: the same program and labels again
    again = _run(tmp_path, text, "-o", str(tmp_path / "q.asp"), "--labels-out", str(tmp_path / "M.csv"))
    assert again.exit_code == 0
    assert (tmp_path / "q.asp").read_text() == (tmp_path / "p.asp").read_text()
    assert (tmp_path / "M.csv").read_text() == (tmp_path / "L.csv").read_text()


def test_em_beats_the_observation_model_alone() -> None:
    text, truth = _demos(seed=1)
    _, data, _ = _data(text)
    assert data is not None
    naive = initial_labels(data, "argmax")
    checked = check_source(SourceFile("s.asp", SKETCH), Diagnostics())
    from ldips.api import synthesize

    def m_step(demos, diags):  # noqa: ANN001, ANN202
        done = synthesize(checked, demos, diags, sketch_name="s.asp")
        return None if done is None else (done.result.program, done)

    learned = learn(data, m_step, Diagnostics())
    assert learned is not None
    assert (learned.labels == truth).mean() > (naive == truth).mean() + 0.03
    lls = [it.loglik for it in learned.iterations]
    assert learned.best == int(np.argmax(lls))


def test_a_start_column_is_evidence() -> None:
    text, truth = _demos(seed=2, start=True)
    _, data, diags = _data(text)
    assert data is not None, diags.items
    assert data.known_start is not None
    labels = initial_labels(data, "argmax")
    # with start known, each row's action is the next row's start
    for rows in data.episodes:
        assert np.array_equal(labels[rows[:-1]], truth[rows[:-1]])


def test_a_likelihood_that_gets_worse_keeps_the_better_program() -> None:
    text, _ = _demos(seed=3)
    _, data, _ = _data(text)
    assert data is not None
    good = parse_text(SKETCH.replace("?x", "5"))
    bad = parse_text(SKETCH.replace("?x", "1"))
    given = iter([good, bad, good])

    def m_step(demos, diags):  # noqa: ANN001, ANN202
        f = next(given)
        return f, f

    diags = Diagnostics()
    learned = learn(data, m_step, diags, iterations=3)
    assert learned is not None
    assert len(learned.iterations) == 2 and learned.best == 0 and learned.synthesis is good
    assert [d.code for d in diags.items] == ["W511"]
    assert "worse at iteration 2" in learned.stopped


def test_the_soft_program_at_a_steep_slope_decides_as_the_program() -> None:
    rng = np.random.default_rng(0)
    f = parse_text("actions A, B, C\ninput x : num m\ninput y : num m\n\n"
                   "if start == B && !(x > 1) || y < x: B\nelif x > 2 && start != A: C\nelse: A\n")
    assert f.policy is not None
    env = {"x": rng.uniform(-3, 4, 500), "y": rng.uniform(-3, 4, 500)}
    actions = ("A", "B", "C")
    comps = comparisons(f.policy, env, 500, actions)
    assert len(comps) == 3
    trans = np.exp(log_transitions(f.policy, actions, env, 500, comps, [1e6] * 3))
    np.testing.assert_allclose(trans.sum(axis=2), 1.0)
    for i in range(3):
        want = decide_all(f.policy, actions, env, np.full(500, i))
        assert np.array_equal(np.argmax(trans[:, i], axis=1), want)
        assert np.all(trans[np.arange(500), i, want] > 0.98)


def test_wants_em_only_with_a_model_and_no_next_column() -> None:
    text, _ = _demos()
    sketch = SourceFile("s.asp", SKETCH)
    assert wants_em(sketch, SourceFile("d.csv", text))
    assert not wants_em(sketch, SourceFile("d.csv", "start,next,x[m],y[m],u[m/s]\nLow,Low,1,1,0\n"))
    plain = SKETCH.split("observe")[0] + "\nif x > ?x: High\nelse: Low\n"
    assert not wants_em(SourceFile("s.asp", plain), SourceFile("d.csv", text))


def test_a_missing_command_column_is_a_located_error(tmp_path: Path) -> None:
    text, _ = _demos()
    got = _run(tmp_path, text.replace(",u[m/s]", ",v[m/s]"))
    assert got.exit_code == 1
    assert "E404" in got.stderr and "observed command 'u'" in got.stderr


def test_a_command_column_of_the_wrong_unit_is_an_error(tmp_path: Path) -> None:
    text, _ = _demos(unit="m")
    got = _run(tmp_path, text)
    assert got.exit_code == 1 and "E405" in got.stderr


def test_actions_the_commands_cannot_tell_apart_are_named(tmp_path: Path) -> None:
    text, _ = _demos()
    got = _run(tmp_path, text, sketch=SKETCH.replace("normal(1.0, 0.3 m/s)", "normal(0.2, 0.3)"))
    assert got.exit_code == 1
    assert "E510" in got.stderr and "'Low' and 'High'" in got.stderr and "cannot be told apart" in got.stderr


def test_labels_out_without_anything_to_infer_is_a_usage_error(tmp_path: Path) -> None:
    got = _run(tmp_path, "start,next,x[m],y[m],u[m/s]\nLow,Low,1,1,0\nLow,High,6,1,1\n",
               "--labels-out", str(tmp_path / "L.csv"))
    assert got.exit_code == 2 and not (tmp_path / "L.csv").exists()


def test_check_reads_unlabeled_demonstrations_as_synth_does(tmp_path: Path) -> None:
    text, _ = _demos()
    (tmp_path / "s.asp").write_text(SKETCH)
    (tmp_path / "d.csv").write_text(text)
    ok = CliRunner().invoke(main, ["check", str(tmp_path / "s.asp"), str(tmp_path / "d.csv")])
    assert ok.exit_code == 0, ok.output
    (tmp_path / "e.csv").write_text(text.replace(",u[m/s]", ",u[m]"))
    bad = CliRunner().invoke(main, ["check", str(tmp_path / "s.asp"), str(tmp_path / "e.csv")])
    assert bad.exit_code == 1 and "E405" in bad.stderr


def test_json_output_carries_the_iterations(tmp_path: Path) -> None:
    text, _ = _demos()
    got = _run(tmp_path, text, "--format", "json")
    assert got.exit_code == 0, got.output
    obj = json.loads(got.stdout)
    assert obj["ok"] and obj["em"]["iterations"][0]["iteration"] == 1 and "x >" in obj["program"]


# -- --plot ------------------------------------------------------------------------------------
def test_plot_draws_the_chosen_episode(tmp_path: Path) -> None:
    Image = pytest.importorskip("PIL.Image")
    text, _ = _demos()
    got = _run(tmp_path, text, "--plot", str(tmp_path / "e.png"), "--plot-episode", "2", "-o", str(tmp_path / "p.asp"))
    assert got.exit_code == 0, got.output
    assert f"wrote {tmp_path / 'e.png'} (episode 2)" in got.stderr
    with Image.open(tmp_path / "e.png") as im:
        im.verify()
    with Image.open(tmp_path / "e.png") as im:
        assert im.format == "PNG" and im.size[0] >= 600 and im.size[1] >= 300
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary left beside it
    first = _run(tmp_path, text, "--plot", str(tmp_path / "f.png"))  # default: the first episode
    assert first.exit_code == 0, first.output
    assert (tmp_path / "f.png").read_bytes() != (tmp_path / "e.png").read_bytes()


def test_the_plotted_bands_are_the_inferred_runs() -> None:
    from ldips.unlabeled.plot import runs

    assert runs(np.array([0, 0, 1, 1, 1, 0])) == [(0, 2, 0), (2, 5, 1), (5, 6, 0)]
    assert runs(np.array([2])) == [(0, 1, 2)]
    assert runs(np.array([], dtype=np.int64)) == []


@pytest.mark.parametrize(("args", "message"), [
    (["--plot", "{tmp}/e.png", "--plot-episode", "99"], "has no episode 99; its episodes are 0, 1, 2, 3, 4, 5"),
    (["--plot-episode", "1"], "give --plot FILE.png"),
    (["--plot", "{tmp}/e.txt"], "--plot"),
    (["--plot", "{tmp}/d.csv"], "--plot"),  # an input, without --force
    (["--plot", "{tmp}/e.png", "-o", "{tmp}/e.png"], "--plot"),
])
def test_refused_plots_are_usage_errors_before_any_work(tmp_path: Path, args: list[str], message: str) -> None:
    text, _ = _demos()
    got = _run(tmp_path, text, *(a.format(tmp=tmp_path) for a in args), "--report", str(tmp_path / "r.json"))
    assert got.exit_code == 2, got.output
    assert message in got.stderr and "Traceback" not in got.output
    assert not (tmp_path / "e.png").exists() and not (tmp_path / "r.json").exists()
    assert (tmp_path / "d.csv").read_text() == text


def test_plot_on_labelled_demonstrations_or_without_matplotlib_is_refused(tmp_path: Path,
                                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    labelled = _run(tmp_path, "start,next,x[m],y[m],u[m/s]\nLow,Low,1,1,0\nLow,High,6,1,1\n",
                    "--plot", str(tmp_path / "e.png"))
    assert labelled.exit_code == 2 and "--plot: the demonstrations have action labels" in labelled.stderr
    text, _ = _demos()
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # `import matplotlib` now raises ImportError
    got = _run(tmp_path, text, "--plot", str(tmp_path / "e.png"), "-o", str(tmp_path / "p.asp"))
    assert got.exit_code == 2 and "sim" in got.stderr and "Traceback" not in got.output
    assert not (tmp_path / "e.png").exists() and not (tmp_path / "p.asp").exists()  # refused before EM


# -- --em-init-program ---------------------------------------------------------------------------
#: The generating program (no observation model: an initial program needs none).
TRUTH = SKETCH.split("observe")[0] + "\nif start == High || x > 5.0: High\nelse: Low\n"


def test_an_initial_program_equal_to_the_truth_converges_at_once_to_it(tmp_path: Path) -> None:
    text, truth = _demos()
    (tmp_path / "truth.asp").write_text(TRUTH)
    got = _run(tmp_path, text, "--em-init-program", str(tmp_path / "truth.asp"), "--report", str(tmp_path / "r.json"),
               "--labels-out", str(tmp_path / "L.csv"), "-o", str(tmp_path / "p.asp"))
    assert got.exit_code == 0, got.output
    report = json.loads((tmp_path / "r.json").read_text())
    assert report["em"]["init"] == "program" and len(report["em"]["iterations"]) <= 2
    assert "initial labels from the initial program's E-step" in got.stderr
    (threshold,) = report["thresholds"]
    low, high = threshold["interval"]
    assert low < THRESHOLD < high
    policy = (tmp_path / "p.asp").read_text().split("\n\n")[-1]
    assert re.fullmatch(r"if start == High \|\| x > [0-9.]+: High\nelse: Low", policy.strip()), policy
    labels = list(csv.DictReader((tmp_path / "L.csv").open()))
    assert (np.array([r["next"] == "High" for r in labels]) == truth).mean() >= 0.98


def test_the_initial_program_gives_the_first_labels() -> None:
    """The first M-step learns from the initial program's E-step, not the observation model's labels."""
    text, _ = _demos()
    checked, data, _ = _data(text)
    assert data is not None
    prog = check_source(SourceFile("i.asp", TRUTH), Diagnostics())
    wrong = check_source(SourceFile("w.asp", TRUTH.replace("x > 5.0", "x > 1.0")), Diagnostics())
    assert prog is not None and wrong is not None
    seen = []

    def m_step(demos, diags):  # noqa: ANN001, ANN202
        seen.append(demos.next.copy())
        return None  # stop after the first M-step

    for init in (prog, wrong):
        learn(data, m_step, Diagnostics(), initial=init.file.policy)
    naive = initial_labels(data, "smoothed")
    assert not np.array_equal(seen[0], seen[1])
    assert not np.array_equal(seen[1], naive)


@pytest.mark.parametrize(("program", "message", "place"), [
    (TRUTH.replace("actions Low, High", "actions Low, Mid, High"), "the initial program's actions are Low, Mid, High",
     "i.asp:1:1"),
    (TRUTH.replace("input y : num m", "input z : num m"), "the sketch declares no input 'z'", "i.asp:3:7"),
    (TRUTH.replace("input x : num m", "input x : num s"), "input 'x' is", "i.asp:2:1"),
    (TRUTH.replace("x > 5.0", "x > ?x"), "E304", "i.asp:"),
])
def test_an_initial_program_off_the_sketch_is_a_located_error(tmp_path: Path, program: str, message: str,
                                                              place: str) -> None:
    text, _ = _demos()
    (tmp_path / "i.asp").write_text(program)
    got = _run(tmp_path, text, "--em-init-program", str(tmp_path / "i.asp"), "-o", str(tmp_path / "p.asp"))
    assert got.exit_code == 1, got.output
    assert message in got.stderr and place in got.stderr and "Traceback" not in got.output
    assert not (tmp_path / "p.asp").exists()


def test_em_init_program_with_em_init_or_labelled_demonstrations_is_a_usage_error(tmp_path: Path) -> None:
    (tmp_path / "i.asp").write_text(TRUTH)
    text, _ = _demos()
    both = _run(tmp_path, text, "--em-init-program", str(tmp_path / "i.asp"), "--em-init", "argmax")
    assert both.exit_code == 2 and "give one" in both.stderr
    labelled = _run(tmp_path, "start,next,x[m],y[m],u[m/s]\nLow,Low,1,1,0\nLow,High,6,1,1\n",
                    "--em-init-program", str(tmp_path / "i.asp"))
    assert labelled.exit_code == 2 and "--em-init-program: the demonstrations have action labels" in labelled.stderr


# -- reading: the table EM starts from, errors located in the CSV as written ----------------
def _read(text: str) -> tuple[Unlabeled | None, Diagnostics]:
    _, got, diags = _data(text)
    return got, diags


def _located(diags: Diagnostics) -> list[tuple[str, int, int, int]]:
    return [(d.code, d.span.line, d.span.column, d.span.end_column) for d in diags.items]


def _assert_table(got: Unlabeled | None, x: list[float], y: list[float], start: list[int], nxt: list[int],
                  episode: list[int] | None, known_start: list[int] | None) -> None:
    assert got is not None
    d = got.demos
    assert set(d.inputs) == {"x", "y"}
    np.testing.assert_array_equal(d.inputs["x"], x)
    np.testing.assert_array_equal(d.inputs["y"], y)
    assert d.start.dtype == d.next.dtype == np.int64
    np.testing.assert_array_equal(d.start, start)
    np.testing.assert_array_equal(d.next, nxt)
    if episode is None:
        assert d.episode is None
    else:
        assert d.episode is not None
        np.testing.assert_array_equal(d.episode, episode)
    if known_start is None:
        assert got.known_start is None
    else:
        assert got.known_start is not None
        np.testing.assert_array_equal(got.known_start, known_start)


# The expected tables are those the reader gave when it was fed the CSV with `start`/`next`
# written into it (appended columns: `next` a copy of `start`, else both the first action).
def test_without_start_both_labels_are_the_first_action() -> None:
    got, diags = _read("episode,x[m],y[m],u[m/s]\n0,1,2,0.1\n0,2,3,0.9\n1,3,4,1.1\n")
    assert not diags.items
    _assert_table(got, [1.0, 2.0, 3.0], [2.0, 3.0, 4.0], [0, 0, 0], [0, 0, 0], [0, 0, 1], None)
    assert got is not None
    np.testing.assert_array_equal(got.commands, [[0.1], [0.9], [1.1]])
    assert [e.tolist() for e in got.episodes] == [[0, 1], [2]]
    assert got.demos.line is not None and got.demos.line.tolist() == [2, 3, 4]


def test_with_start_next_is_a_copy_of_start() -> None:
    got, diags = _read("episode,x[m],start,y[m],u[m/s]\n0,1,High,2,0.1\n0,2,Low,3,0.9\n1,3,High,4,1.1\n")
    assert not diags.items
    _assert_table(got, [1.0, 2.0, 3.0], [2.0, 3.0, 4.0], [1, 0, 1], [1, 0, 1], [0, 0, 1], [1, 0, 1])
    assert got is not None and got.demos.next is not got.demos.start


def test_blank_lines_and_spaces_around_start_as_before() -> None:
    got, diags = _read("\n\nx[m],start ,y[m],u[m/s]\n\n1,High,2,0.1\n\n2, Low ,3,0.9\n")
    assert not diags.items
    _assert_table(got, [1.0, 2.0], [2.0, 3.0], [1, 0], [1, 0], None, [1, 0])
    assert got is not None and got.demos.line is not None and got.demos.line.tolist() == [5, 7]


def test_an_unused_column_is_still_a_warning_at_its_place() -> None:
    got, diags = _read("x[m],y[m],z,u[m/s]\n1,2,7,0.1\n2,3,8,0.9\n")
    assert got is not None
    assert _located(diags) == [("W411", 1, 11, 12)]


@pytest.mark.parametrize(("text", "located"), [
    # line 3 is `0,zz,3,0.9`: the bad cell at characters 3-4 (the same as before the change)
    ("episode,x[m],y[m],u[m/s]\n0,1,2,0.1\n0,zz,3,0.9\n1,3,4,1.1\n", [("E401", 3, 3, 5)]),
    ("episode,x[m],start,y[m],u[m/s]\n0,1,High,2,0.1\n0,2,Low,oops,0.9\n", [("E401", 3, 9, 13)]),
    ("x[m],y[m],u[m/s]\n1,2,0.1\n2,3,nan\n", [("E407", 3, 5, 8)]),
    ("x[m],note,y[m],u[m/s]\n1,\"a\nb\",2,0.1\n2,c,q,0.9\n", [("E401", 4, 5, 6), ("W411", 1, 6, 10)]),
    ("x[m],y[m],u[m/s]\r\n1,2,0.1\r\n2,q,0.9\r\n", [("E401", 3, 3, 4)]),
    ("x[m/s],y[m],u[m/s]\n1,2,0.1\n", [("E405", 1, 1, 7)]),
])
def test_an_error_in_a_real_column_is_located_as_before(text: str, located: list[tuple[str, int, int, int]]) -> None:
    got, diags = _read(text)
    assert got is None
    assert _located(diags) == located


def test_errors_name_the_file_as_written() -> None:
    """What the CSV rewritten with placeholder columns got wrong: a quoted cell shifted the
    columns, a bad `start` was reported twice (the second time in the invented `next`), and
    a short row's field counts included the invented columns."""
    got, diags = _read('x[m],y[m],u[m/s]\n"1",2,0.1\n"2",bad,0.9\n')
    assert got is None and _located(diags) == [("E401", 3, 5, 8)]
    got, diags = _read("x[m],start,y[m],u[m/s]\n1,Low,2,0.1\n2,Mid,3,0.9\n")
    assert got is None and _located(diags) == [("E403", 3, 3, 6)]
    got, diags = _read("x[m],start,y[m],u[m/s]\n1,Low,2,0.1\n2,Low,3\n3,Low,4,1\n")
    assert got is None
    assert [(d.code, d.message) for d in diags.items] == [("E406", "row has 3 fields, the header has 4")]


def test_start_components_are_not_a_start_column() -> None:
    got, diags = _read("x[m],start.x,start.y,y[m],u[m/s]\n1,3,4,2,0.1\n")
    assert [d.code for d in diags.items] == ["W411", "W411"]
    _assert_table(got, [1.0], [2.0], [0], [0], None, None)
