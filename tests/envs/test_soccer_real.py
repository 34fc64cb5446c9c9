"""Tests of the ``real`` soccer profile (noise, perception, physics) and the corrections oracle."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest
from click.testing import CliRunner

from ldips.cli import main
from ldips.envs.soccer.task import SUCCESS, AttackerRule, AttackerTask, DeflectorRule, DeflectorTask
from ldips.envs import noise
from ldips.envs.soccer.oracle import Batch, Oracle, choose, record_corrections
from ldips.envs.soccer.physics import PROFILES, World, advance, get_physics, release_ball
from conftest import ROOT

REAL = get_physics("real")
DEFAULT = get_physics("default")


# ------------------------------------------------------------------- noise


def test_noise_is_a_pure_function_of_seed_counter_and_stream():
    seeds = noise.episode_seeds(7, 5)
    a = noise.normal(seeds, 3, noise.KICK, 3)
    assert a.shape == (5, 3)
    # Same draw for an episode alone, inside a batch or in another order.
    assert np.array_equal(noise.normal(seeds[2:3], 3, noise.KICK, 3), a[2:3])
    assert np.array_equal(noise.normal(seeds[::-1], 3, noise.KICK, 3), a[::-1])
    # Other counters, streams and problem-set seeds give other draws.
    assert not np.allclose(noise.normal(seeds, 4, noise.KICK, 3), a)
    assert not np.allclose(noise.normal(seeds, 3, noise.SLIP, 3), a)
    assert not np.array_equal(noise.episode_seeds(8, 5), seeds)
    # Prefix-stable: the first episodes of a set keep their seeds however many are drawn.
    assert np.array_equal(noise.episode_seeds(7, 9)[:5], seeds)


def test_noise_is_standard_normal_and_uniform():
    seeds = noise.episode_seeds(0, 20_000)
    z = noise.normal(seeds, 0, noise.SEEN, 2)
    assert abs(z.mean()) < 0.03 and abs(z.std() - 1.0) < 0.03
    assert abs(np.corrcoef(z[:, 0], z[:, 1])[0, 1]) < 0.03
    u = noise.uniform(seeds, 0, noise.SEEN)
    assert 0.0 < u.min() and u.max() < 1.0 and abs(u.mean() - 0.5) < 0.01


# --------------------------------------------------------------- the profile


def test_default_profile_switches_every_real_effect_off():
    assert DEFAULT.perfect_perception and not REAL.perfect_perception
    for f in ("ball_slide_decel_mps2", "kick_speed_sd_mps", "kick_angle_sd_rad", "drive_gain_sd", "slip_sd",
              "vision_latency_steps", "ball_vision_sd_m", "robot_vision_sd_m", "heading_vision_sd_rad"):
        assert getattr(DEFAULT, f) == 0, f
    assert DEFAULT.pass_speed_ratio == 1.0
    # Real robots are slower, weaker and later than the simulator, never the other way round.
    assert REAL.robot_max_speed_mps < DEFAULT.robot_max_speed_mps
    assert REAL.robot_max_accel_mps2 < DEFAULT.robot_max_accel_mps2
    assert REAL.kick_speed_mps < DEFAULT.kick_speed_mps and REAL.pass_speed_ratio < 1.0
    assert REAL.latency_steps > 0 and REAL.vision_latency_steps > 0


@pytest.mark.parametrize("name", ["soccer-attacker", "soccer-deflector"])
def test_default_physics_ignores_the_noise_seeds(name):
    """Under ``default`` nothing is random: other noise seeds give bit-for-bit the same episodes."""
    task = AttackerTask() if name == "soccer-attacker" else DeflectorTask()
    rule = AttackerRule() if name == "soccer-attacker" else DeflectorRule()
    problems = task.problems(30, 3)
    other = replace(problems, noise_seed=noise.episode_seeds(99, 30))
    a = task.simulate(rule, problems, DEFAULT)
    b = task.simulate(rule, other, DEFAULT)
    assert np.array_equal(a.outcome, b.outcome) and np.array_equal(a.end_s, b.end_s)
    c = task.simulate(rule, other, REAL)
    d = task.simulate(rule, problems, REAL)
    assert not np.array_equal(c.end_s, d.end_s)  # under real the seeds matter


@pytest.mark.parametrize("name", ["soccer-attacker", "soccer-deflector"])
def test_real_is_deterministic_under_a_seed_and_independent_of_batching(name):
    task = AttackerTask() if name == "soccer-attacker" else DeflectorTask()
    rule = AttackerRule() if name == "soccer-attacker" else DeflectorRule()
    one = task.run_episodes(rule, 40, 5, physics="real", record=True)
    again = task.run_episodes(rule, 40, 5, physics="real", record=True)
    small = task.run_episodes(rule, 40, 5, physics="real", batch_size=7)
    for other in (again, small):
        assert np.array_equal(one.outcome, other.outcome) and np.array_equal(one.end_s, other.end_s)
    assert one.trajectories is not None and again.trajectories is not None
    for k, v in one.trajectories.inputs.items():
        assert np.array_equal(v, again.trajectories.inputs[k])
    # One episode alone sees the same noise as in the batch.
    problems = task.problems(40, 5)
    alone = task.simulate(rule, problems.take(slice(13, 14)), REAL)
    assert alone.outcome[0] == one.outcome[13] and alone.end_s[0] == one.end_s[13]


def test_real_perception_lags_and_is_noisy():
    task = AttackerTask()
    problems = task.problems(5, 0)
    seen = task.simulate(AttackerRule(), problems, REAL, record=True, frames=True)
    assert seen.rows is not None and seen.frames is not None
    # Step 10: what the policy saw differs from the true state it was drawn in (frames).
    inputs, truth = seen.rows[10][4], seen.frames[10]
    err = np.hypot(*(inputs["p_b"] - truth["p_b"]).T)
    assert np.all(err > 0) and np.all(err < 0.2)


def test_a_kicked_ball_slides_then_rolls():
    w = World.create(np.zeros((1, 2)), np.zeros(1), np.ones((1, 2)), np.zeros((1, 2)), REAL)
    release_ball(w, np.array([True]), np.array([[3.0, 0.0]]), REAL, kicked=True)
    speeds = []
    for _ in range(60):
        advance(w, np.zeros((1, 2)), np.zeros(1), np.zeros(1, dtype=bool), REAL)
        speeds.append(float(np.hypot(*w.v_b[0])))
    drop = -np.diff([3.0 * REAL.pass_speed_ratio, *speeds]) * REAL.control_hz
    assert drop[0] == pytest.approx(REAL.ball_slide_decel_mps2, rel=1e-6)  # sliding
    assert drop[-1] == pytest.approx(REAL.ball_decel_mps2, rel=1e-6)  # rolling
    assert w.roll_mps[0] == 0.0


def test_real_hurts_the_references():
    """A cheap check of the direction (the standard sets are measured in README / results)."""
    for task, rule in ((AttackerTask(), AttackerRule()), (DeflectorTask(), DeflectorRule())):
        sim = task.run(rule, 300, 0).rate("success")
        real = task.run(rule, 300, 0, physics="real").rate("success")
        assert real < sim - 0.05, task.name


# ------------------------------------------------------------------- oracle


def test_choose_keeps_the_base_action_unless_another_is_clearly_better():
    base = np.array([0, 0, 0, 1, 2])
    wins = np.array([[4, 5, 3], [2, 6, 6], [0, 0, 0], [3, 3, 3], [1, 2, 2]])
    mean_end = np.array([[2.0, 2.1, 3.0], [2.0, 3.0, 1.5], [np.inf] * 3, [2.0, 2.0, 1.0], [1.0, 6.0, 5.0]])
    got = choose(wins, mean_end, base, margin=2, tie_s=0.25)
    # row 0: one more win, no sooner, is not enough; row 1: two tied best, the sooner (Kick);
    # row 2: nothing succeeds, keep; row 3: as many wins, 1 s sooner; row 4: the base is soonest.
    assert got.tolist() == [0, 2, 0, 2, 2]
    # As often and more than tie_s sooner overrules the base; within tie_s it does not.
    sooner = choose(np.array([[3, 3, 0]]), np.array([[2.0, 1.5, np.inf]]), np.array([0]), 2, 0.25)
    close = choose(np.array([[3, 3, 0]]), np.array([[2.0, 1.8, np.inf]]), np.array([0]), 2, 0.25)
    assert sooner.tolist() == [1] and close.tolist() == [0]


def test_the_oracle_engine_steps_episodes_as_the_simulator_does():
    task = DeflectorTask()
    problems = task.problems(12, 4)
    ref = task.simulate(DeflectorRule(), problems, REAL, record=True)
    batch = Batch.begin(task, problems, REAL)
    outcome = np.full(12, -1)
    end = np.zeros(12)
    rows: list[tuple[np.ndarray, dict[str, np.ndarray]]] = []
    while len(batch):
        seen, inputs = batch.sense()
        rows.append((batch.ids.copy(), inputs))
        ids, codes, ends = batch.act(seen, DeflectorRule()(batch.start, inputs))
        outcome[ids], end[ids] = codes, ends
    assert np.array_equal(outcome, ref.outcome) and np.array_equal(end, ref.end_s)
    assert ref.rows is not None and len(rows) == len(ref.rows)
    for (ids, inputs), r in zip(rows, ref.rows):
        assert np.array_equal(ids, r[0])
        for k in inputs:
            assert np.array_equal(inputs[k], r[4][k])


CHEAP = Oracle(futures=2, commit_s=(0.1, 0.3), horizon_s=1.5, margin=1)


def test_oracle_labels_follow_the_base_policy_and_are_deterministic():
    task = DeflectorTask()
    a = record_corrections(task, DeflectorRule(), 2, 11, REAL, CHEAP)
    b = record_corrections(task, DeflectorRule(), 2, 11, REAL, CHEAP)
    assert np.array_equal(a.next, b.next) and np.array_equal(a.start, b.start)
    # The recorded states are exactly those the base policy visits.
    run = task.run_episodes(DeflectorRule(), 2, 11, physics="real", record=True)
    assert run.trajectories is not None
    assert np.array_equal(a.episode, run.trajectories.episode) and np.array_equal(a.start, run.trajectories.start)
    for k, v in a.inputs.items():
        assert np.array_equal(v, run.trajectories.inputs[k])
    # Some labels differ from the base policy's decisions (that is what corrections are), most do not.
    differ = a.next != run.trajectories.next
    assert 0 < differ.sum() < 0.8 * len(differ)


def test_oracle_corrections_are_the_same_on_a_pool():
    """Episodes spread over 2 workers (one unit each): the same rows, labels and order as one process
    (problems 0 and 1 of seed 11 on the pool against both in one batch, so a unit's episode
    numbering, problem rows and noise seeds all have to be right)."""
    from ldips.infra.executor import LocalExecutor

    task, rule = DeflectorTask(), DeflectorRule()
    alone = record_corrections(task, rule, 2, 11, REAL, CHEAP)  # one batch, as before batching
    done: list[int] = []
    with LocalExecutor(2) as pool:
        pooled = task.record_corrections(rule, 2, 11, physics="real", oracle=CHEAP, executor=pool,
                                         progress=done.append)
        assert pool._pool is not None  # the units ran in worker processes
    assert sum(done) == 2 and len(np.unique(pooled.episode)) == 2
    assert np.array_equal(alone.episode, pooled.episode) and np.array_equal(alone.t, pooled.t)
    assert np.array_equal(alone.start, pooled.start) and np.array_equal(alone.next, pooled.next)
    for k, v in alone.inputs.items():
        assert np.array_equal(v, pooled.inputs[k])


def test_oracle_refuses_bad_settings():
    with pytest.raises(ValueError):
        record_corrections(DeflectorTask(), DeflectorRule(), 1, 0, REAL, Oracle(futures=2, margin=3))
    with pytest.raises(ValueError):
        Oracle(follow="nobody").check()


# ---------------------------------------------------------------------- CLI


def test_cli_demos_oracle_writes_corrections(tmp_path, monkeypatch):
    from ldips.envs.soccer import oracle as soccer_oracle
    # The CLI's path through the api with the default oracle, its look-ahead cut short (seconds, not a minute).
    monkeypatch.setattr(soccer_oracle, "Oracle", lambda: CHEAP)
    out = tmp_path / "c.csv"
    r = CliRunner().invoke(main, ["demos", "--env", "soccer-deflector", "--policy", str(ROOT / "sketches/deflector_ref.asp"),
                                  "-n", "1", "-o", str(out), "--physics", "real", "--oracle", "-q"])
    assert r.exit_code == 0, r.output
    text = out.read_text()
    assert text.splitlines()[0].startswith("episode,t[s],start,next")
    assert "corrected trajectories" in r.output


def test_cli_demos_oracle_is_refused_where_there_is_none(tmp_path):
    r = CliRunner().invoke(main, ["demos", "--env", "highway", "--policy", str(ROOT / "sketches/passer_ref.asp"),
                                  "-n", "1", "-o", str(tmp_path / "c.csv"), "--oracle"])
    assert r.exit_code == 2
    assert "oracle" in r.output and "Traceback" not in r.output


# ------------------------------------------------- repair on runs recorded in `real`


@pytest.mark.parametrize("task, moved", [
    ("attacker", {"0.45": 0.9, "0.3": 0.5, "0.8": 1.1}),
    ("deflector", {"0.6": 0.3}),
])
def test_repair_on_the_hand_demonstrators_runs_recovers_its_thresholds(tmp_path, task, moved):
    """The bundled runs in `real` of the hand-corrected program (Table 4): repair of the
    reference moves exactly the thresholds the hand program retuned, to its values
    (within the interval that decides the runs alike), and writes only those numbers."""
    ref = ROOT / "sketches" / f"{task}_ref.asp"
    out = tmp_path / "fixed.asp"
    res = CliRunner().invoke(main, ["repair", str(ref), str(ROOT / "demos" / f"{task}_real_hand.csv"),
                                    "-o", str(out), "--format", "json"])
    assert res.exit_code == 0, res.output
    report = json.loads(res.stdout)
    got = {f"{c['old']:g}": c for c in report["changes"]}
    assert set(got) == set(moved), report["changes"]
    for old, want in moved.items():
        lo, hi = got[old]["interval"]  # every value in it decides the runs alike
        assert lo <= want <= hi and lo <= got[old]["new"] <= hi, (old, got[old], want)
    assert report["after"]["accuracy"] == 1.0 and report["before"]["accuracy"] < 0.95
    before, after = ref.read_text().splitlines(), out.read_text().splitlines()
    assert len(before) == len(after) and sum(a != b for a, b in zip(before, after)) == 1
