"""Synthesis at scale: folds by episode, longer
predicates, programs that generalize, rare transitions that borrow, modes
split by a boolean input, budgets and progress. Each case is judged on fresh
rows, not on the rows it was trained on."""

from __future__ import annotations

import json
import sys

import numpy as np
import pytest
from click.testing import CliRunner
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import checked, ROOT
from ldips import api
from ldips.synth.budget import Step
from ldips.lang.checker import check
from ldips.cli import main
from ldips.data.demos import Demos, to_csv
from ldips.lang.diagnostics import Diagnostics
from ldips.lang.parser import parse_text
from ldips.data.score import score
from ldips.synth.run import Options, synthesize
from ldips.data.synthetic import demonstrate, kick_states
from ldips.data.folds import Tally, fold_count, folds, lead_in, successors

sys.path.insert(0, str(ROOT / "benchmarks"))
import bench_rare  # noqa: E402

KICK = "actions Goto, Inter, Kick\ninput p_r : vec m\ninput v_r : vec m/s\ninput p_b : vec m\ninput v_b : vec m/s\n"
KICK_TRUTH = KICK + ("\nif start == Kick || (dist(p_r, p_b) < 0.2 && norm(v_r - v_b) < 0.5): Kick\n"
                     "elif norm(v_b) > 1: Inter\nelse: Goto\n")
FOUR = "actions Stop, Go\ninput a : num m\ninput b : num m\ninput c : num s\ninput d : num s\ninput e : num m/s\n"



def with_episodes(d: Demos, size: int) -> Demos:
    ep = np.arange(d.n, dtype=np.int64) // size
    return Demos(d.name, d.actions, d.inputs, d.start, d.next, ep, None)


# -- folds -----------------------------------------------------------------------------------------
def test_folds_keep_each_episode_whole_and_are_seeded():
    d = with_episodes(demonstrate(checked(KICK_TRUTH), 300, 1, sampler=kick_states), 20)  # 15 episodes
    f = folds(d, 5, seed=0)
    assert f is not None and set(f.tolist()) == {0, 1, 2, 3, 4}
    for e in np.unique(d.episode):
        assert len(set(f[d.episode == e].tolist())) == 1
    assert np.array_equal(f, folds(d, 5, seed=0)) and not np.array_equal(f, folds(d, 5, seed=1))
    assert np.bincount(np.array([f[d.episode == e][0] for e in np.unique(d.episode)])).tolist() == [3] * 5


def test_fold_count_defaults_to_five_with_enough_episodes():
    d = demonstrate(checked(KICK_TRUTH), 30, 1, sampler=kick_states)
    assert fold_count(with_episodes(d, 15), None) == 0  # 2 episodes: too few
    assert fold_count(with_episodes(d, 10), None) == 3  # 3 episodes: leave one out
    assert fold_count(with_episodes(d, 6), None) == 5
    assert fold_count(with_episodes(d, 3), None) == 5
    assert fold_count(with_episodes(d, 3), 0) == 0
    assert fold_count(with_episodes(d, 10), 8) == 3  # capped by the episodes


# -- longer predicates -----------------------------------------------------------------------------
def test_a_five_atom_condition_from_the_header_alone():
    truth = checked(FOUR + "\nif a < 3 && b > 1 && c < 4 && d > 1.5 && e < 1.5: Stop\nelse: Go\n")
    train, fresh = demonstrate(truth, 1200, 3), demonstrate(truth, 3000, 4)
    result = synthesize(checked(FOUR), train, Options(depth=1, cv=0))
    assert result.training.accuracy == 1.0
    assert len(result.branches[0].thresholds) + len(result.branches[1].thresholds) >= 5  # beyond the old three
    assert api.evaluate(checked(result.text), fresh)[1].accuracy >= 0.99


@settings(max_examples=10, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(x=st.floats(0.5, 3.5), y=st.floats(0.5, 3.5), seed=st.integers(0, 10_000), mode=st.sampled_from(["&&", "||"]))
def test_a_synthesized_policy_agrees_with_its_training_rows_where_the_truth_is_expressible(x, y, seed, mode):
    truth = checked(FOUR + f"\nif a < {x!r} {mode} b > {y!r}: Stop\nelse: Go\n")
    train = demonstrate(truth, 150, seed)
    result = synthesize(checked(FOUR), train, Options(depth=1, cv=0))
    assert result.training.accuracy == 1.0
    assert score(api.predict(checked(result.text), train), train).accuracy == 1.0


# -- programs that generalize ----------------------------------------------------------------------
def test_a_rare_transition_borrows_the_condition_learned_for_the_same_action():
    truth = checked(KICK_TRUTH)
    d = demonstrate(truth, 400, 2, sampler=kick_states)
    goto_kick = np.flatnonzero((d.start == 0) & (d.next == 2))
    keep = np.ones(d.n, dtype=bool)
    keep[goto_kick[3:]] = False  # Goto -> Kick: three training rows
    result = synthesize(checked(KICK), d.subset(keep))
    (b,) = [b for b in result.branches if b.start == "Goto" and b.action == "Kick"]
    assert b.borrowed == "Inter -> Kick"
    fresh = api.evaluate(checked(result.text), demonstrate(truth, 3000, 99, sampler=kick_states))[1]
    (t,) = [t for t in fresh.transitions if (t.start, t.next) == ("Goto", "Kick")]
    assert t.correct == t.n  # every fresh Goto -> Kick row


TWO_MODES = "actions A, B, C\ninput d : num m\n"
TWO_MODES_TRUTH = TWO_MODES + "\nif start == B && d < 2: A\nelif start == B: B\nelif start == C && d < 3: A\nelse: C\n"


def two_modes(seed: int, switches: int = 24, stays: int = 36) -> Demos:
    """B -> A below 2 m, C -> A below 3 m, ``switches`` rows each (the same
    count), every mode's rows clear of both thresholds (B's d < 1 or d > 3,
    C's d < 2 or d > 4): either condition decides either mode's training rows."""
    rng = np.random.default_rng(seed)
    d, start, nxt = [], [], []
    for code, below, above in ((1, 1.0, 3.0), (2, 2.0, 4.0)):
        d += [rng.uniform(0, below, switches), rng.uniform(above, 5, stays)]
        start.append(np.full(switches + stays, code))
        nxt += [np.zeros(switches, dtype=np.int64), np.full(stays, code)]
    order = rng.permutation(2 * (switches + stays))
    return Demos("<t>", ("A", "B", "C"), {"d": np.concatenate(d)[order]}, np.concatenate(start)[order],
                 np.concatenate(nxt)[order], np.arange(order.shape[0], dtype=np.int64) // 6, None)


def test_transitions_with_as_many_examples_keep_their_own_conditions():
    """Borrowing takes a condition learned from *more* examples: between two
    transitions of 24 rows each, where either's condition fits the other's
    training rows, neither borrows (they would swap their conditions)."""
    result = synthesize(checked(TWO_MODES), two_modes(0), Options(min_accuracy=0.0, depth=1))
    got = {(b.start, b.action): b for b in result.branches}
    assert set(got) == {("B", "A"), ("C", "A")}
    assert [got[k].borrowed for k in sorted(got)] == [None, None]
    assert [[t.value for t in got[k].thresholds] for k in sorted(got)] == [[2.0], [3.0]]
    assert got["B", "A"].positives == got["C", "A"].positives == 24


def test_two_modes_with_equal_switch_counts_decide_fresh_rows_as_demonstrated(tmp_path):
    """End to end: the program synthesized from the header decides fresh rows
    over the whole range (inside both modes' training gaps) as the truth does."""
    truth = checked(TWO_MODES_TRUTH)
    train = two_modes(1)
    (tmp_path / "h.asp").write_text(TWO_MODES)
    (tmp_path / "train.csv").write_text(to_csv(truth.header, train.start, train.next, train.inputs, train.episode))
    rng = np.random.default_rng(2)
    start = np.repeat([1, 2], 200)
    d = rng.uniform(0, 5, 400)
    nxt = np.where(d < np.where(start == 1, 2.0, 3.0), 0, start)
    (tmp_path / "fresh.csv").write_text(to_csv(truth.header, start, nxt, {"d": d}))
    res = CliRunner().invoke(main, ["synth", str(tmp_path / "h.asp"), str(tmp_path / "train.csv"), "--depth", "1",
                                    "-o", str(tmp_path / "p.asp")])
    assert res.exit_code == 0, res.output
    ev = CliRunner().invoke(main, ["eval", str(tmp_path / "p.asp"), str(tmp_path / "fresh.csv"), "--format", "json"])
    assert ev.exit_code == 0, ev.output
    obj = json.loads(ev.stdout)
    assert obj["accuracy"] == 1.0, (tmp_path / "p.asp").read_text()


def test_a_boolean_input_splits_a_start_action_into_modes():
    """One atom per predicate cannot say "Turn if ok and near, or if not ok and
    fast"; split by ``ok``, each mode needs one: the split is taken."""
    header = "actions Drive, Turn\ninput gap : num m\ninput speed : num m/s\ninput ok : bool\n"
    truth = checked(header + "\nif start == Drive && ok && gap < 1.5: Turn\n"
                             "elif start == Drive && !ok && speed > 1.2: Turn\nelif start == Drive: Drive\nelse: Turn\n")
    train = with_episodes(demonstrate(truth, 600, 5), 30)
    result = synthesize(checked(header), train, Options(depth=1, predicate_depth=1))
    assert {b.mode for b in result.branches} == {"ok", "!ok"}
    # Turn rows stay Turn wherever gap and speed are: the start test the rows show unneeded goes,
    # and the two modes' stays are one branch
    body = result.text.split("\n\n", 1)[1]
    assert body == ("if ok && gap < 1.5: Turn\nelif !ok && speed > 1.2: Turn\nelif start != Turn: Drive\n"
                    "else: Turn\n"), body
    assert api.evaluate(checked(result.text), demonstrate(truth, 3000, 6))[1].accuracy >= 0.99
    # each mode's report names its program branch, so the summary lists its threshold under it
    written = result.write()
    lines = written.text.splitlines()
    for b in result.branches:
        assert b.program_branch is not None and b.thresholds
        line = lines[written.first[id(b.thresholds[0].node)].place.line - 1]
        assert line.startswith(("if ", "elif ")) and f"{b.mode} && " in line
    done = api.synthesize(checked(header), train, Diagnostics(), sketch_name="h.asp",
                          options=Options(depth=1, predicate_depth=1))
    assert done is not None
    rows, rest = done.branch_rows()
    assert not rest and len(rows) == 2 and all(len(r.thresholds) == 1 for r in rows)


def test_without_folds_a_rare_switch_still_gets_the_atoms_it_needs(tmp_path):
    """--cv 0 on the attacker's header: Goto -> Kick has 9 rows among 832; the
    second atom it needs decides 8 more of them, under 1% of the 832 (the old
    noise guard refused it and 8 of the 9 were missed)."""
    text = (ROOT / "sketches" / "attacker.asp").read_text()
    (tmp_path / "h.asp").write_text(text[: text.index("\nif ") + 1])
    res = CliRunner().invoke(main, ["synth", str(tmp_path / "h.asp"), str(ROOT / "demos" / "attacker_exact.csv"),
                                    "--cv", "0", "--format", "json"])
    assert res.exit_code == 0, res.output
    obj = json.loads(res.stdout)
    (t,) = [t for t in obj["training"]["transitions"] if (t["start"], t["next"]) == ("Goto", "Kick")]
    assert t["n"] == 9 and t["correct"] == 9


def test_rare_noisy_switches_are_found_in_held_out_episodes():
    """A small bench_rare: the default (cross-validated) program finds most
    held-out changes; the plain one without folds misses many."""
    sketch = checked(bench_rare.HEADER)
    train, test = bench_rare.demos(6, 1, 0.02), bench_rare.demos(6, 2, 0.02)
    got = {}
    for name, opt in (("plain", Options(cv=0, min_accuracy=0.0, depth=2)),
                      ("default", Options(min_accuracy=0.0, depth=2))):
        result = synthesize(sketch, train, opt)
        predicted = api.predict(checked(result.text), test)
        got[name] = bench_rare.changes_found(predicted, test)
    total, found, alarms = got["default"]
    # found without flooding: a row-exact held-out measure chose a condition firing
    # many rows early here (all found, ~45 false alarms in bench_rare's full run)
    assert found >= 0.8 * total and alarms <= 0.2 * total
    assert found > got["plain"][1]


def test_a_switch_a_few_rows_early_finds_the_change_and_is_no_false_alarm():
    # rows 0-5 one episode (row 5's successor is in another), 6-8 another
    after = np.array([1, 2, 3, 4, 5, -1, 7, 8, -1])
    wanted = np.array([0, 0, 0, 0, 1, 0, 0, 0, 1], dtype=bool)
    every = np.ones(9, dtype=bool)
    early = np.array([0, 1, 0, 0, 0, 0, 1, 0, 0], dtype=bool)  # 3 and 2 rows before the switches
    assert Tally.near(early, wanted, every, after) == Tally(2, 0, 0)
    assert Tally.of(early, wanted) == Tally(0, 2, 2)  # row by row: two misses, two false alarms
    too_early = np.array([1, 0, 0, 0, 0, 0, 0, 0, 0], dtype=bool)  # 4 rows before
    assert Tally.near(too_early, wanted, every, after) == Tally(0, 1, 2)
    late = np.array([0, 0, 0, 0, 0, 1, 0, 0, 0], dtype=bool)  # after the switch: a miss and a false alarm
    assert Tally.near(late, wanted, every, after) == Tally(0, 1, 2)
    # a chain broken by another episode (row 5 -> 6 not linked): no credit across it
    assert Tally.near(np.eye(9, dtype=bool)[5], wanted, every, after) == Tally(0, 1, 2)
    # rows not judged count for nothing; without links it is row by row
    assert Tally.near(early, wanted, np.arange(9) >= 6, after) == Tally(1, 0, 0)
    assert Tally.near(early, wanted, every, np.full(9, -1)) == Tally.of(early, wanted)
    assert lead_in(wanted, after).tolist() == [0, 1, 1, 1, 0, 0, 1, 1, 0]


def test_successors_link_consecutive_rows_of_one_episode_among_the_rows_given():
    d = Demos("<t>", ("A", "B"), {}, np.zeros(8, dtype=np.int64), np.zeros(8, dtype=np.int64),
              np.array([0, 0, 0, 1, 1, 1, 1, 2]), None)
    rows = np.array([0, 1, 2, 3, 5, 6, 7])  # row 4 is another start action's
    assert successors(rows, d).tolist() == [1, 2, -1, -1, 5, -1, -1]
    assert successors(rows, Demos("<t>", ("A", "B"), {}, d.start, d.next, None, None)).tolist() == [-1] * 7


def test_the_summary_gives_cross_validated_figures_from_paths_never_grown_on_their_fold(tmp_path, monkeypatch):
    """Every path judged on a fold was grown on the other folds' episodes only
    (and on all of them): checked on the grow jobs themselves, since a leak
    can only ever make the cross-validated figure look better."""
    from ldips.synth.l3 import predicates

    truth = checked(KICK_TRUTH)
    d = with_episodes(demonstrate(truth, 300, 7, sampler=kick_states), 10)
    (tmp_path / "d.csv").write_text(to_csv(truth.header, d.start, d.next, d.inputs, d.episode))
    (tmp_path / "h.asp").write_text(KICK)
    calls = []
    grow_all = predicates.grow_all

    def recording(c, jobs, *args, **kwargs):  # noqa: ANN001, ANN002, ANN003, ANN202
        calls.append((np.asarray(c.rows).copy(), list(jobs)))
        return grow_all(c, jobs, *args, **kwargs)

    monkeypatch.setattr(predicates, "grow_all", recording)
    res = CliRunner().invoke(main, ["synth", str(tmp_path / "h.asp"), str(tmp_path / "d.csv"), "--format", "json"])
    assert res.exit_code in (0, 3), res.output
    obj = json.loads(res.stdout)
    assert obj["cross_validation"]["folds"] == 5
    assert {"start", "next", "n", "correct"} <= set(obj["cross_validation"]["transitions"][0])
    fold = folds(d, 5, seed=0)
    assert fold is not None and calls
    jobs_seen = 0
    for rows, jobs in calls:
        by_config: dict[object, list] = {}
        for job in jobs:
            by_config.setdefault(job.config, []).append(job)
        for group in by_config.values():
            # the rows of the branch: every one is trained on by all jobs but its fold's
            branch = np.logical_or.reduce([job.train for job in group])
            branch_folds = set(fold[rows[branch]].tolist())
            assert len(branch_folds) >= 2 and len(group) == len(branch_folds)
            held_out = []
            for job in group:
                trained = set(fold[rows[job.train]].tolist())
                (f,) = branch_folds - trained  # exactly one fold is held out of each job ...
                held_out.append(f)
                # ... and every other row of the branch is trained on
                assert np.array_equal(job.train, branch & (fold[rows] != f))
                # folds are by episode: no episode is on both sides
                assert not set(d.episode[rows[job.train]].tolist()) & set(d.episode[rows[branch & (fold[rows] == f)]].tolist())
                jobs_seen += 1
            assert sorted(held_out) == sorted(branch_folds)  # each fold held out once per configuration
    assert jobs_seen >= 10
    l3 = [b for b in obj["branches"] if b["layer"] == "L3"]
    assert l3 and all({"recall", "false_alarms", "f1"} <= set(b["cross_validation"]) for b in l3)
    off = CliRunner().invoke(main, ["synth", str(tmp_path / "h.asp"), str(tmp_path / "d.csv"), "--cv", "0",
                                    "--format", "json"])
    assert json.loads(off.stdout)["cross_validation"] is None


def test_cross_validation_judges_each_episode_by_what_the_others_teach():
    """Two episodes that switch on opposite sides of one threshold: a predicate
    fitted to either decides the other wrong, so the cross-validated accuracy
    is near 0 (trained on both, any predicate gets about half right; a fold
    that leaked its own episode into training would score that)."""
    header = "actions Stop, Go\ninput x : num m\n"
    rng = np.random.default_rng(3)
    x = np.concatenate([rng.uniform(0, 1, 60), rng.uniform(0, 1, 60)])
    episode = np.repeat([0, 1], 60)
    stop = np.where(episode == 0, x < 0.5, x >= 0.5)
    d = Demos("<t>", ("Stop", "Go"), {"x": x}, np.ones(120, dtype=np.int64), np.where(stop, 0, 1).astype(np.int64),
              episode, None)
    result = synthesize(checked(header), d, Options(cv=2, min_accuracy=0.0, depth=1))
    assert result.cross_validation is not None and result.cross_validation.folds == 2
    assert result.cross_validation.score.accuracy < 0.2, result.cross_validation.score
    assert result.training.accuracy >= 0.5


# -- budgets and progress --------------------------------------------------------------------------
def test_a_timeout_shorter_than_the_search_gives_the_best_program_so_far_marked(tmp_path, monkeypatch):
    monkeypatch.chdir(ROOT)
    out = tmp_path / "p.asp"
    res = CliRunner().invoke(main, ["synth", "sketches/passer.asp", "demos/passer.csv", "--timeout", "0.1",
                                    "-o", str(out), "--format", "json"])
    # nothing asked, so nothing unmet: exit 0, the program marked and the warning given
    assert res.exit_code == 0, res.output
    obj = json.loads(res.stdout)
    assert obj["budget_exhausted"] is True
    text = out.read_text()
    assert "--timeout budget (0.1 s) ran out" in text.splitlines()[0]
    assert CliRunner().invoke(main, ["check", str(out)]).exit_code == 0
    assert any("--timeout" in d["message"] for d in obj["diagnostics"])
    # an accuracy asked for and not reached in time: exit 3, both marks
    res = CliRunner().invoke(main, ["synth", "sketches/passer.asp", "demos/passer.csv", "--timeout", "0.1",
                                    "--min-accuracy", "1", "-o", str(out), "--force"])
    assert res.exit_code == 3, res.output
    first, second = out.read_text().splitlines()[:2]
    assert "does NOT meet --min-accuracy 1" in first and "--timeout budget (0.1 s) ran out" in second


def test_progress_off_a_terminal_is_a_line_every_few_seconds_and_quiet_is_silent():
    import io

    now = [0.0]

    def shown(tty: bool, quiet: bool, steps) -> str:  # noqa: ANN001
        buf = io.StringIO()
        with api.Progress("ldips synth", None, unit="", stream=buf, tty=tty, quiet=quiet, every_s=5.0,
                          clock=lambda: now[0]) as p:
            draw = api._synthesis_steps(p)
            for t, step in steps:
                now[0] = t
                draw(step)
        return buf.getvalue()

    now[0] = 0.0
    plain = shown(False, False, [(t, Step("Follow -> Pass", 2, 5, t)) for t in (1.0, 3.0, 5.5, 6.0, 11.0)])
    assert plain.splitlines() == ["ldips synth: Follow -> Pass; 2/5 searches (40%), 6 s, about 8 s left",
                                  "ldips synth: Follow -> Pass; 2/5 searches (40%), 11 s, about 16 s left",
                                  "ldips synth: Follow -> Pass; 2/5 searches (40%), 11 s, about 16 s left (done)"]
    now[0] = 0.0
    assert shown(False, True, [(99.0, Step("x", 1, 2, 99.0))]) == ""
    now[0] = 0.0
    bar = shown(True, False, [(2.0, Step("Follow -> Pass", 1, 4, 2.0))])
    assert "\r\x1b[Kldips synth: [#####...............] Follow -> Pass; 1/4 searches (25%), 2 s, about 6 s left" in bar


@pytest.mark.parametrize("quiet", [True, False])
def test_synth_quiet_writes_no_progress(tmp_path, quiet):
    truth = checked(KICK_TRUTH)
    d = demonstrate(truth, 100, 7, sampler=kick_states)
    (tmp_path / "d.csv").write_text(to_csv(truth.header, d.start, d.next, d.inputs))
    (tmp_path / "h.asp").write_text(KICK)
    args = ["synth", str(tmp_path / "h.asp"), str(tmp_path / "d.csv"), "--cv", "0"] + (["-q"] if quiet else [])
    res = CliRunner().invoke(main, args)
    assert res.exit_code in (0, 3)
    assert "ldips synth:" not in res.stderr.replace("ldips synth: best program", "")


# -- the headline target (slow: about 3 minutes) -----------------------------------------------------
@pytest.mark.slow
def test_the_passer_from_its_header_alone_passes_within_8_points_of_the_reference(tmp_path, monkeypatch):
    """L3 from sketches/passer.asp and the 20 exact recordings of the reference, run on
    the first 1,000 standard problems beside the reference (80.3% vs 83.7% measured)."""
    monkeypatch.chdir(ROOT)
    out = tmp_path / "passer.asp"
    res = CliRunner().invoke(main, ["synth", "sketches/passer.asp", "demos/passer_exact.csv", "-o", str(out), "-q"])
    assert res.exit_code in (0, 3), res.output

    def success(program: str) -> float:
        r = CliRunner().invoke(main, ["run", "--env", "highway", program, "--episodes", "1000", "--workers", "1",
                                      "--format", "json", "-q"])
        assert r.exit_code == 0, r.output
        return float(json.loads(r.stdout)["success_rate"])

    assert success("sketches/passer_ref.asp") - success(str(out)) <= 0.08
