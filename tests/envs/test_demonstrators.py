"""The human-like demonstrator (``ldips.envs.demonstrators``): any task policy,
with reaction delay, perception noise, hesitation and slips, each off at 0,
deterministic under its seed and the same on any number of workers."""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import replace

import numpy as np
import pytest

from ldips.envs import get_task
from ldips.envs.base import SeededPolicy, Trajectories, begin_batch
from ldips.envs.demonstrators import PROFILES, Demonstrator, Human, demonstrator, parse
from ldips.envs.soccer.task import AttackerRule, DeflectorRule
from conftest import ROOT, run_cli

SKETCHES = ROOT / "sketches"


@pytest.fixture(scope="module")
def attacker():
    return get_task("soccer-attacker")


@pytest.fixture(scope="module")
def deflector():
    return get_task("soccer-deflector")


def _same(a: Trajectories, b: Trajectories) -> bool:
    return (np.array_equal(a.episode, b.episode) and np.array_equal(a.t, b.t) and np.array_equal(a.start, b.start)
            and np.array_equal(a.next, b.next) and all(np.array_equal(a.inputs[k], b.inputs[k]) for k in a.inputs))


def _switch_rows(traj: Trajectories) -> dict[int, list[int]]:
    """Per episode, the row indices (within the episode) where the action changed."""
    out: dict[int, list[int]] = {}
    for e in np.unique(traj.episode):
        rows = np.flatnonzero(traj.episode == e)
        out[int(e)] = [int(i) for i in np.flatnonzero(traj.next[rows] != traj.start[rows])]
    return out


# -- the policy itself when every effect is off -----------------------------------------------------------


@pytest.mark.parametrize("name, rule", [("soccer-attacker", AttackerRule()), ("soccer-deflector", DeflectorRule())])
def test_every_parameter_at_zero_is_the_rule_itself(name, rule):
    task = get_task(name)
    exact = task.record(rule, 6, task.train_seed)
    # Seed and correlation time change nothing while every effect is off.
    off = parse("human:delay=0,hesitation=0,slip=0,tau=0.7,seed=5,"
                + ",".join(f"noise.{k}=0" for k, _ in PROFILES["human"]["soccer"].noise), task)
    assert off.exact
    assert _same(task.record(demonstrator(task, rule, off), 6, task.train_seed), exact)
    assert _same(task.record(demonstrator(task, rule, "exact"), 6, task.train_seed), exact)


@pytest.mark.parametrize("change", ["delay=0.1", "hesitation=0.1", "slip=2", "noise.p_b=0.05"])
def test_each_parameter_alone_changes_the_recording_and_at_zero_does_not(attacker, change):
    rule = AttackerRule()
    exact = attacker.record(rule, 6, attacker.train_seed)
    on = attacker.record(demonstrator(attacker, rule, f"exact:{change}"), 6, attacker.train_seed)
    assert not _same(on, exact), change
    zero = change.split("=")[0] + "=0"
    assert _same(attacker.record(demonstrator(attacker, rule, f"exact:{zero}"), 6, attacker.train_seed), exact)


# -- determinism -----------------------------------------------------------------------------------------


def test_deterministic_under_its_seed_and_other_seeds_differ(deflector):
    rule = DeflectorRule()
    a = deflector.record(demonstrator(deflector, rule, "human"), 8, deflector.train_seed)
    b = deflector.record(demonstrator(deflector, rule, "human"), 8, deflector.train_seed)
    c = deflector.record(demonstrator(deflector, rule, "human:seed=1"), 8, deflector.train_seed)
    assert _same(a, b)
    assert not _same(a, c)


def test_same_rows_on_one_and_two_workers_and_in_any_batch(attacker):
    demo = demonstrator(attacker, AttackerRule(), "human")
    one = attacker.record(demo, 9, attacker.train_seed, workers=1)
    two = attacker.record(demo, 9, attacker.train_seed, workers=2, batch_size=4)
    singles = attacker.record(demo, 9, attacker.train_seed, batch_size=1)
    assert _same(one, two)
    assert _same(one, singles)


def test_runs_agree_with_recordings_and_are_seeded_per_problem(attacker):
    demo = demonstrator(attacker, AttackerRule(), "human")
    whole = attacker.run(demo, 12, attacker.standard_seed)
    chunked = attacker.run(demo, 12, attacker.standard_seed, batch_size=5)
    assert whole.outcomes == chunked.outcomes
    assert whole.extra["outcome_digest"] == chunked.extra["outcome_digest"]


def test_a_simulator_without_episode_seeds_cannot_run_it(attacker):
    demo = demonstrator(attacker, AttackerRule(), "human")
    assert isinstance(demo, SeededPolicy)
    with pytest.raises(ValueError, match="episode seeds"):
        begin_batch(demo, 3)


# -- what each effect does ---------------------------------------------------------------------------------


@pytest.mark.parametrize("k", [1, 6])
def test_a_reaction_delay_shifts_every_first_switch_by_exactly_k_rows(deflector, k):
    rule = DeflectorRule()
    exact = deflector.record(rule, 10, deflector.train_seed)
    late = deflector.record(demonstrator(deflector, rule, f"exact:delay={k * deflector.decision_s!r}"), 10,
                            deflector.train_seed)
    first_exact = {e: rows[0] for e, rows in _switch_rows(exact).items() if rows}
    first_late = {e: rows[0] for e, rows in _switch_rows(late).items() if rows}
    assert first_exact and first_late.keys() == first_exact.keys()
    assert all(first_late[e] == first_exact[e] + k for e in first_exact), (first_exact, first_late)


def test_a_delayed_switch_is_what_the_rule_asked_k_rows_before(attacker):
    """Within one recording (no noise): every switch at row r is the rule's choice
    at row r-k, where the rule first asked for a switch since the last one."""
    k, rule = 4, AttackerRule()
    late = attacker.record(demonstrator(attacker, rule, f"exact:delay={k * attacker.decision_s!r}"), 8,
                           attacker.train_seed)
    intent = rule(late.start, late.inputs)
    checked = 0
    for e in np.unique(late.episode):
        rows = np.flatnonzero(late.episode == e)
        start, nxt, want = late.start[rows], late.next[rows], intent[rows]
        i = 0
        while i < len(rows):
            if want[i] != start[i]:  # the rule asks: the switch is made k rows later, to what it asked
                if i + k >= len(rows):
                    break  # the episode ended first
                assert np.all(nxt[i:i + k] == start[i:i + k]), (e, i)
                assert nxt[i + k] == want[i], (e, i)
                checked += 1
                i += k + 1
            else:
                assert nxt[i] == start[i], (e, i)
                i += 1
    assert checked >= 8


class Probe:
    """A rule that switches from 0 to 1 once ``x`` > 0, and records what it saw."""

    def __init__(self) -> None:
        self.seen: list[np.ndarray] = []

    def __call__(self, start: np.ndarray, inputs: Mapping[str, np.ndarray]) -> np.ndarray:
        self.seen.append(np.array(inputs["x"]))
        return np.where(inputs["x"] > 0, 1, start).astype(np.int64)


def _play(human: Human, episodes: int = 4000, steps: int = 120, dt: float = 0.01, cross_at: int = 20):
    """Episodes where ``x`` rises through 0 at step ``cross_at``: their actions (episodes, steps),
    what the rule saw, and the true ``x``."""
    probe = Probe()
    demo = Demonstrator(probe, human, 2, dt, {"x": "num", "flag": "bool"})
    demo.reset(episodes)
    demo.seed_episodes(np.arange(episodes, dtype=np.uint64) * np.uint64(7919))
    start = np.zeros(episodes, dtype=np.int64)
    alive = np.arange(episodes)
    actions, truth = [], []
    for t in range(steps):
        x = np.full(episodes, (t - cross_at) * 0.01)
        given = {"x": x.copy(), "flag": np.zeros(episodes, dtype=bool)}
        nxt = demo(start, given, alive)
        assert np.array_equal(given["x"], x)  # the caller's state is never altered
        actions.append(nxt)
        truth.append(x)
        start = nxt
    return np.array(actions).T, np.array(probe.seen), np.array(truth)


def test_perception_noise_has_its_sd_and_correlation_and_the_state_stays_true():
    _, seen, truth = _play(Human(noise=(("x", 0.2),), noise_tau_s=0.1))
    err = seen - truth
    assert abs(err.std() - 0.2) < 0.01
    rho = np.corrcoef(err[1:].ravel(), err[:-1].ravel())[0, 1]
    assert abs(rho - np.exp(-0.01 / 0.1)) < 0.02
    _, seen, truth = _play(Human(noise=(("x", 0.2),)))
    err = seen - truth
    assert abs(np.corrcoef(err[1:].ravel(), err[:-1].ravel())[0, 1]) < 0.02


def test_hesitation_waits_its_mean_and_random_delays_are_uniform_per_switch():
    acts, _, _ = _play(Human(hesitation_s=0.1), steps=200)
    first = np.argmax(acts == 1, axis=1)
    wait = (first - 20) * 0.01  # the rule asks from step 21 on (x > 0)
    assert abs(wait.mean() - 0.01 - 0.1) < 0.01  # geometric with p = 1 - exp(-dt/h): mean ~ h
    acts, _, _ = _play(Human(delay_s=(0.02, 0.05)))
    shift = np.argmax(acts == 1, axis=1) - 21
    assert set(np.unique(shift)) == {2, 3, 4, 5}
    assert np.all(np.abs(np.bincount(shift)[2:] / len(shift) - 0.25) < 0.03)


def test_slips_come_at_their_rate_and_switch_to_another_action():
    probe_human = Human(slip_per_s=2.0)
    acts, _, _ = _play(probe_human, steps=15, cross_at=1000)  # the rule never asks: every switch is a slip
    first_slips = (acts[:, 0] == 1).mean()
    assert abs(first_slips - (1 - np.exp(-2.0 * 0.01))) < 0.008
    assert set(np.unique(acts)) == {0, 1}


# -- parameters and profiles ------------------------------------------------------------------------------


def test_parse_reads_profiles_and_replaces_parameters(attacker):
    h = parse("human:delay=0.1-0.2,slip=0.5,noise.p_b=0.07,seed=3", attacker)
    base = PROFILES["human"]["soccer"]
    assert h.delay_s == (0.1, 0.2) and h.slip_per_s == 0.5 and h.seed == 3
    assert dict(h.noise)["p_b"] == 0.07 and dict(h.noise)["v_b"] == dict(base.noise)["v_b"]
    assert h.hesitation_s == base.hesitation_s
    assert parse(h.describe(), attacker) == h  # what describe() prints reads back


@pytest.mark.parametrize("spec, message", [
    ("robot", "unknown demonstrator"),
    ("human:wobble=1", "unknown demonstrator parameter"),
    ("human:delay", "expected key=value"),
    ("human:delay=0.3-0.1", "delay"),
    ("human:slip=-1", "slip"),
    ("human:noise.p_b=abc", "noise.p_b"),
    ("human:noise.q=0.1", "no such input"),
    ("human:seed=1.5", "seed"),
])
def test_bad_specs_are_refused_with_a_message(attacker, spec, message):
    with pytest.raises(ValueError, match=message):
        demonstrator(attacker, AttackerRule(), spec)


def test_a_demonstrator_pickles_and_plays_the_same(attacker):
    import pickle

    demo = demonstrator(attacker, AttackerRule(), "human")
    copy = pickle.loads(pickle.dumps(demo))
    assert copy.human == demo.human
    assert _same(attacker.record(copy, 3, 7), attacker.record(demo, 3, 7))


def test_the_human_profile_fits_every_task():
    from ldips.envs import names

    for name in names():
        task = get_task(name)
        demonstrator(task, lambda s, i: s, "human")  # every noisy input exists and is not a bool


# -- the CLI ----------------------------------------------------------------------------------------------


def test_cli_demos_and_run_take_a_demonstrator(tmp_path):
    out = tmp_path / "d.csv"
    res = run_cli("demos", "--env", "soccer-deflector", "--policy", str(SKETCHES / "deflector_ref.asp"), "-n", "3",
                  "-o", str(out), "--demonstrator", "human:seed=2", "--format", "json", "-q")
    assert res.exit_code == 0, res.output
    doc = json.loads(res.output)
    assert doc["demonstrator"].startswith("exact:delay=0.15-0.3") and "seed=2" in doc["demonstrator"]
    exact = tmp_path / "e.csv"
    assert run_cli("demos", "--env", "soccer-deflector", "--policy", str(SKETCHES / "deflector_ref.asp"), "-n", "3",
                   "-o", str(exact), "-q").exit_code == 0
    assert out.read_text() != exact.read_text()
    res = run_cli("run", "--env", "soccer-deflector", str(SKETCHES / "deflector_ref.asp"), "--episodes", "20",
                  "--demonstrator", "human", "--format", "json", "-q")
    assert res.exit_code == 0, res.output
    assert json.loads(res.output)["demonstrator"].startswith("exact:")


@pytest.mark.parametrize("extra, message", [
    (["--demonstrator", "human:noise.q=1"], "no such input"),
    (["--demonstrator", "nobody"], "unknown demonstrator"),
    (["--demonstrator", "human", "--oracle"], "--oracle and --demonstrator"),
])
def test_cli_refuses_a_bad_demonstrator_as_a_usage_error(tmp_path, extra, message):
    res = run_cli("demos", "--env", "soccer-attacker", "--policy", str(SKETCHES / "attacker_ref.asp"), "-n", "1",
                  "-o", str(tmp_path / "x.csv"), *extra)
    assert res.exit_code == 2, res.output
    assert message in res.output
    assert not (tmp_path / "x.csv").exists()


def test_recordings_log_the_true_state_not_what_the_demonstrator_saw(attacker):
    rule = AttackerRule()
    exact = attacker.record(rule, 5, attacker.train_seed)
    noisy = attacker.record(demonstrator(attacker, rule, "exact:noise.p_b=0.5,noise.v_b=0.5"), 5,
                            attacker.train_seed)
    assert not _same(noisy, exact)
    for e in range(5):  # the first decision of an episode: the state before any action differs
        a, b = np.flatnonzero(exact.episode == e)[0], np.flatnonzero(noisy.episode == e)[0]
        assert all(np.array_equal(exact.inputs[k][a], noisy.inputs[k][b]) for k in exact.inputs)


def test_highway_demonstrations_are_the_same_on_two_workers():
    pytest.importorskip("highway_env")
    task = get_task("highway")
    from ldips.api import policy_for_task

    demo = demonstrator(task, policy_for_task(SKETCHES / "passer_ref.asp", task), "human")
    one = task.record(demo, 3, task.train_seed)
    two = task.record(demo, 3, task.train_seed, workers=2)
    assert _same(one, two)
    exact = task.record(policy_for_task(SKETCHES / "passer_ref.asp", task), 3, task.train_seed)
    assert not _same(one, exact)
