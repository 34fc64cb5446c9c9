"""The driving passer tasks: scenario, sensing, outcomes, runner, render.

Fast by default (small seeded runs); the standard-test-set experiments are
``@pytest.mark.slow``.
"""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("highway_env")

from ldips.api import check_source, load_asp, policy_for_task, task_header  # noqa: E402
from ldips.lang.diagnostics import Diagnostics  # noqa: E402
from ldips.envs import get_task  # noqa: E402
from ldips.envs.highway.task import PasserTask, TwoWayPasserTask, simulate  # noqa: E402
from ldips.envs.highway.policies import NaivePolicy, ReferencePolicy  # noqa: E402
from ldips.envs.highway.scenario import (  # noqa: E402
    CAR_LENGTH_M,
    HOME_LANE,
    INPUT_NAMES,
    ONE_WAY,
    PASS_LANE,
    TWO_WAY,
    problem_seed,
)
from ldips.envs.highway.skills import FOLLOW, PASS, RETURN  # noqa: E402
from ldips.lang.source import SourceFile  # noqa: E402
from conftest import ROOT

SKETCHES = ROOT / "sketches"
REF = SKETCHES / "passer_ref.asp"
REF2 = SKETCHES / "passer_twoway_ref.asp"
NAIVE = SKETCHES / "passer_naive.asp"

#: No passing-lane traffic at all: only the slow platoon.
EMPTY_PASS_LANE = replace(ONE_WAY, pass_count=(0, 0), beside_probability=0.0)


@pytest.fixture(scope="module")
def task() -> PasserTask:
    return PasserTask()


@pytest.fixture(scope="module")
def ref(task):
    return policy_for_task(REF, task)


def _env(scenario=ONE_WAY, **kwargs):
    from ldips.envs.highway.sim import PasserEnv

    return PasserEnv(scenario, **kwargs)


# -- the task contract ----------------------------------------------------------


def test_registry_builds_both_tasks():
    assert isinstance(get_task("highway"), PasserTask)
    two = get_task("highway-twoway")
    assert isinstance(two, TwoWayPasserTask) and two.scenario.two_way
    assert get_task("highway").standard_episodes == 4960
    assert two.standard_seed != get_task("highway").standard_seed


@pytest.mark.parametrize("name", ["passer.asp", "passer_ref.asp", "passer_twoway_ref.asp",
                                  "passer_naive.asp"])
def test_sketch_headers_are_the_task_header(task, name):
    diags = Diagnostics()
    checked = load_asp(SKETCHES / name, diags)
    assert checked is not None and not diags.errors, [d.message for d in diags.errors]
    expected = task_header(task)
    assert checked.header.actions == expected.actions == ("Cruise", "Follow", "Pass", "Return")
    assert checked.header.inputs == expected.inputs
    if name == "passer.asp":
        assert checked.file.policy is None  # header only: an L3 sketch


def test_task_module_does_not_import_the_simulator():
    code = (
        "import sys, ldips.envs.highway.task as h; h.PasserTask().header_text(); "
        "print('highway_env' in sys.modules, 'gymnasium' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


def test_problem_seeds_are_distinct_streams():
    test = {problem_seed(PasserTask.standard_seed, i) for i in range(500)}
    train = {problem_seed(PasserTask.train_seed, i) for i in range(500)}
    assert len(test) == 500 and not test & train
    assert problem_seed(5, 3) == problem_seed(5, 3)


def test_unknown_physics_profile_is_refused(task, ref):
    with pytest.raises(ValueError, match="physics"):
        task.run(ref, 1, 0, physics="moon")


def test_bad_policy_output_is_refused(task):
    def wrong_shape(start, inputs):
        return np.zeros(len(start) + 1, dtype=np.int64)

    def out_of_range(start, inputs):
        return np.full(len(start), 7, dtype=np.int64)

    with pytest.raises(ValueError, match="shape"):
        task.run(wrong_shape, 2, 0)
    with pytest.raises(ValueError, match="action code"):
        task.run(out_of_range, 2, 0)


# -- the simulator ----------------------------------------------------------------


def test_gymnasium_ids_are_registered():
    import gymnasium as gym

    import ldips.envs.highway.sim  # noqa: F401  (registers the ids)

    env = gym.make("ldips/PasserTwoWayMeta-v0")
    obs, info = env.reset(seed=3)
    assert obs.shape == (len(INPUT_NAMES),) and obs.dtype == np.float64
    assert env.unwrapped.scenario.two_way
    obs2, reward, terminated, truncated, info = env.step(1)  # IDLE
    assert "outcome" in info and obs2.shape == obs.shape
    env.close()


def test_scenario_is_deterministic_by_seed():
    a, b = _env(), _env()
    obs_a, _ = a.reset(seed=11)
    obs_b, _ = b.reset(seed=11)
    assert a.scene == b.scene
    np.testing.assert_array_equal(obs_a, obs_b)
    for action in [3, 1, 0, 1, 1, 3, 1, 2, 4, 1] * 3:
        ra, rb = a.step(action), b.step(action)
        np.testing.assert_array_equal(ra[0], rb[0])
        assert ra[2:] == rb[2:]
    obs_c, _ = a.reset(seed=12)
    assert a.scene != b.scene
    # An unseeded reset would continue the stream; a seeded one starts it again.
    a.reset(seed=11)
    assert a.scene == b.scene


def test_lean_classes_match_stock_highway_env():
    """The scalar re-implementations give highway-env's own trajectories."""
    from ldips.envs.highway.task import _meta_action
    from ldips.envs.highway.skills import DEFAULT_SKILLS

    policy = ReferencePolicy()
    from ldips.envs.highway.task import inputs_from_rows

    for scenario, seed in [(ONE_WAY, 1), (ONE_WAY, 2), (TWO_WAY, 3)]:
        lean, stock = _env(scenario, lean=True), _env(scenario, lean=False)
        obs_l, _ = lean.reset(seed=seed)
        obs_s, _ = stock.reset(seed=seed)
        start = np.array([0])
        worst = 0.0
        for _ in range(60):
            skill = policy(start, inputs_from_rows(obs_l[None, :]))
            start = skill
            act = _meta_action(lean, int(skill[0]), DEFAULT_SKILLS)
            assert act == _meta_action(stock, int(skill[0]), DEFAULT_SKILLS)
            obs_l, _, term_l, trunc_l, info_l = lean.step(act)
            obs_s, _, term_s, trunc_s, info_s = stock.step(act)
            pos_l = np.array([v.position for v in lean.road.vehicles])
            pos_s = np.array([v.position for v in stock.road.vehicles])
            worst = max(worst, float(np.abs(pos_l - pos_s).max()), float(np.abs(obs_l - obs_s).max()))
            assert info_l["outcome"] == info_s["outcome"]
            if term_l or trunc_l:
                break
        assert worst < 1e-9, worst


def test_inputs_are_ground_truth_in_si_units():
    from ldips.envs.highway.sim import sense

    env = _env(EMPTY_PASS_LANE)
    env.reset(seed=4)
    ego = env.vehicle
    first = min(env.slow_vehicles, key=lambda v: v.position[0])
    x = sense(env)
    assert x["v_ego"] == pytest.approx(ego.speed)
    assert x["gap_front"] == pytest.approx(first.position[0] - ego.position[0] - CAR_LENGTH_M)
    assert x["v_front"] == pytest.approx(first.speed)
    assert x["lat"] == pytest.approx(0.0) and x["left"] == 0.0
    # Nothing in the passing lane or behind: phantoms at the sense range.
    assert (x["gap_adj_front"], x["v_adj_front"]) == (400.0, 40.0)
    assert (x["gap_adj_rear"], x["v_adj_rear"]) == (400.0, 0.0)
    assert (x["gap_rear"], x["v_rear"]) == (400.0, 0.0)
    # In the passing lane the lanes swap roles and lat reads one lane width.
    for _ in range(20):
        env.step(0)  # LANE_LEFT, then keep steering there
    x = sense(env)
    assert x["left"] == 1.0 and x["lat"] == pytest.approx(4.0, abs=0.2)
    assert x["gap_adj_front"] == pytest.approx(first.position[0] - ego.position[0] - CAR_LENGTH_M)
    assert x["gap_front"] == 400.0


def test_oncoming_cars_read_as_negative_speeds():
    from ldips.envs.highway.sim import sense

    env = _env(TWO_WAY)
    env.reset(seed=5)
    x = sense(env)
    assert x["v_adj_front"] < 0 and 0 < x["gap_adj_front"] <= 400


# -- outcomes -----------------------------------------------------------------------


def _drive(env, policy, seed, max_steps=400):
    """Run one episode by hand; return (outcomes per step, pass_completed per step)."""
    from ldips.envs.highway.task import _meta_action, inputs_from_rows
    from ldips.envs.highway.skills import DEFAULT_SKILLS

    obs, _ = env.reset(seed=seed)
    start = np.array([0])
    history = []
    for _ in range(max_steps):
        start = policy(start, inputs_from_rows(obs[None, :]))
        obs, _, terminated, truncated, info = env.step(_meta_action(env, int(start[0]), DEFAULT_SKILLS))
        history.append((info["outcome"], env.pass_completed(), env.vehicle.lane_index[2]))
        if terminated or truncated:
            break
    return history


def test_pass_is_detected_when_it_happens():
    env = _env(EMPTY_PASS_LANE)
    history = _drive(env, ReferencePolicy(), seed=21)
    outcomes = [o for o, _, _ in history]
    assert outcomes[-1] == "success" and outcomes[:-1] == [None] * (len(outcomes) - 1)
    # The ego did go out to the passing lane and came back.
    lanes = [lane for _, _, lane in history]
    assert PASS_LANE in lanes and lanes[-1] == HOME_LANE
    # At the end it is ahead of every slow car by the margin, in its lane.
    ego = env.vehicle
    lead = max(v.position[0] for v in env.slow_vehicles)
    assert ego.position[0] - lead >= CAR_LENGTH_M + ONE_WAY.pass_margin_m
    assert abs(ego.position[1] - HOME_LANE * ONE_WAY.lane_width_m) <= ONE_WAY.settled_lat_m


def test_changing_lanes_without_passing_is_not_a_pass():
    """Pull out, come straight back behind the platoon: lane changes, no pass."""

    class OutAndBack:
        def __call__(self, start, inputs):
            t = self.t = getattr(self, "t", -1) + 1
            return np.array([PASS if t < 6 else RETURN if t < 40 else FOLLOW])

    env = _env(EMPTY_PASS_LANE)
    history = _drive(env, OutAndBack(), seed=21)
    lanes = [lane for _, _, lane in history]
    assert PASS_LANE in lanes and lanes[-1] == HOME_LANE
    assert not any(done for _, done, _ in history)
    assert history[-1][0] == "timeout"


def test_crash_and_timeout_are_failures(task):
    def cruise(start, inputs):  # never brakes: runs into the platoon
        return np.zeros(len(start), dtype=np.int64)

    def follow(start, inputs):  # never passes
        return np.full(len(start), FOLLOW, dtype=np.int64)

    crashed = task.run(cruise, 6, 0)
    assert crashed.outcomes["crash"] == 6
    stayed = task.run(follow, 6, 0)
    assert stayed.outcomes["timeout"] == 6
    assert stayed.extra["mean_episode_s"] == pytest.approx(ONE_WAY.time_limit_s)


# -- the runner -------------------------------------------------------------------------


def test_vectorised_and_single_state_paths_agree(task, ref):
    batch = task.record(ref, 6, 17)
    single = task.record(ref, 6, 17, vectorised=False)
    for name in ("episode", "t", "start", "next"):
        np.testing.assert_array_equal(getattr(batch, name), getattr(single, name))
    for name in INPUT_NAMES:
        np.testing.assert_array_equal(batch.inputs[name], single.inputs[name])
    a = task.run(ref, 6, 17)
    b = task.run(ref, 6, 17, vectorised=False)
    assert a.extra["outcome_digest"] == b.extra["outcome_digest"]
    assert a.outcomes == b.outcomes


def test_problems_do_not_depend_on_batching(task, ref):
    whole = task.run(ref, 10, 9, batch_size=10)
    split = task.run(ref, 10, 9, batch_size=3)
    assert whole.extra["outcome_digest"] == split.extra["outcome_digest"]
    # Problem i is problem i however many are run.
    seeds = [problem_seed(9, i) for i in range(10)]
    ten = simulate(task.scenario, ref, seeds)
    four = simulate(task.scenario, ref, seeds[:4])
    assert [log.outcome for log in four] == [log.outcome for log in ten[:4]]
    assert [log.duration_s for log in four] == [log.duration_s for log in ten[:4]]
    assert len({log.outcome for log in ten}) > 1  # a mix, or the digests say little


def test_workers_give_the_same_counts(task, ref):
    one = task.run(ref, 12, 5, batch_size=3)
    two = task.run(ref, 12, 5, batch_size=3, workers=2)
    assert one.extra["outcome_digest"] == two.extra["outcome_digest"]
    assert one.outcomes == two.outcomes
    assert sum(two.outcomes.values()) == 12
    # ... and what they are (deterministic: pinned; see PINNED_50 below).
    assert _matches(_fingerprint(one), ({"success": 8, "crash": 0, "timeout": 4}, 24.083333333333332, 16.125)), one


def test_progress_reports_every_episode(task, ref):
    seen = []
    task.run(ref, 7, 2, batch_size=3, progress=seen.append)
    assert sum(seen) == 7 and len(seen) == 3


def test_record_gives_demonstration_columns(task, ref):
    tr = task.record(ref, 3, task.train_seed)
    n = len(tr.start)
    assert set(tr.inputs) == set(INPUT_NAMES)
    assert tr.inputs["left"].dtype == bool and tr.inputs["v_ego"].dtype == np.float64
    assert all(len(col) == n for col in tr.inputs.values())
    assert sorted(set(tr.episode.tolist())) == [0, 1, 2]
    # Each episode starts in Cruise at t = 0, and start is the previous next.
    for e in range(3):
        rows = np.flatnonzero(tr.episode == e)
        assert tr.t[rows[0]] == 0.0 and tr.start[rows[0]] == 0
        np.testing.assert_array_equal(tr.start[rows[1:]], tr.next[rows[:-1]])
        np.testing.assert_allclose(np.diff(tr.t[rows]), 1 / ONE_WAY.policy_hz)


def test_asp_reference_is_the_python_reference(task, ref):
    """The .asp files and their numpy transcriptions decide alike, state by state."""
    tr = task.record(ReferencePolicy(), 12, 31)
    np.testing.assert_array_equal(ref(tr.start, tr.inputs), tr.next)
    naive = policy_for_task(NAIVE, task)
    np.testing.assert_array_equal(naive(tr.start, tr.inputs), NaivePolicy()(tr.start, tr.inputs))
    two = TwoWayPasserTask()
    tr2 = two.record(ReferencePolicy(twoway=True), 12, 31)
    np.testing.assert_array_equal(policy_for_task(REF2, two)(tr2.start, tr2.inputs), tr2.next)


#: The first 50 problems of the standard test set (default physics): outcome
#: counts and mean simulated durations, pinned (runs are deterministic for a
#: seed). A success band would also pass a reference whose rear-gap check is
#: weakened (42 passes, 1 crash) — see the test below. Review a change, then
#: update from `task.run(policy, 50, task.standard_seed)` (`.outcomes`, `.extra`).
PINNED_50 = {
    "passer_ref.asp": ({"success": 35, "crash": 0, "timeout": 15}, 25.507999999999996, 19.29714285714286),
    "passer_naive.asp": ({"success": 23, "crash": 25, "timeout": 2}, 9.204, 16.034782608695654),
}


def _fingerprint(result):
    return dict(result.outcomes), result.extra["mean_episode_s"], result.extra["mean_pass_s"]


def _matches(got, want) -> bool:
    return got[0] == want[0] and got[1:] == pytest.approx(want[1:], rel=1e-9)


def test_reference_and_naive_outcomes_on_a_small_seeded_set(task, ref):
    """50 standard-test-set problems: the reference near 81% without a crash,
    the naive rule far below with many."""
    n = 50
    r = _fingerprint(task.run(ref, n, task.standard_seed, physics="default"))
    assert _matches(r, PINNED_50["passer_ref.asp"]), r
    naive = _fingerprint(task.run(policy_for_task(NAIVE, task), n, task.standard_seed, physics="default"))
    assert _matches(naive, PINNED_50["passer_naive.asp"]), naive


def test_a_weakened_rear_gap_check_fails_the_pinned_outcomes(task):
    """Pull out with only 0 m and 0.5 s to the car behind (the reference asks
    10 m and 2.5 s): more passes, and a crash — which the reference never has on
    these problems, so any crash fails the pinned check. Problem 28 is the crash;
    29 problems are enough (problems do not depend on how many are run)."""
    text = REF.read_text(encoding="utf-8")
    rear = ("&& gap_adj_rear > 10\n", "gap_adj_rear / (v_adj_rear - v_ego) > 2.5")
    assert all(text.count(part) == 1 for part in rear), "the reference's rear-gap check is not as described"
    weak = text.replace(rear[0], "&& gap_adj_rear > 0\n").replace(rear[1], "gap_adj_rear / (v_adj_rear - v_ego) > 0.5")
    diags = Diagnostics()
    checked = check_source(SourceFile("weak.asp", weak), diags)
    assert checked is not None, [d.message for d in diags]
    r = task.run(policy_for_task(checked, task), 29, task.standard_seed, physics="default")
    assert r.outcomes["crash"] >= 1, r.outcomes
    assert PINNED_50["passer_ref.asp"][0]["crash"] == 0


def test_render_writes_a_gif(tmp_path, task, ref, monkeypatch):
    from PIL import Image

    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")  # must be overridden, or frames are black
    path = tmp_path / "episode.gif"
    task.render(ref, 10, str(path))  # problem 0 of seed 10: a pass in 7.6 s
    with Image.open(path) as gif:
        assert gif.n_frames > 30
        gif.seek(gif.n_frames // 2)
        frame = np.asarray(gif.convert("RGB"), dtype=float)
    assert frame.mean() > 40  # the grey road, not a black frame
    # The ego (highway-env's green) is on screen.
    green = (frame[..., 1] > 150) & (frame[..., 0] < 120) & (frame[..., 2] < 120)
    assert green.sum() > 20
    png = tmp_path / "last.png"
    task.render(ref, 10, str(png))
    assert Image.open(png).size == (900, 160)


# -- the standard test set (slow) ----------------------------------------------------------


#: The 4,960-problem standard sets (default physics): README's 83.7% (crash 0.0%),
#: 48.8% (crash 48.0%) and, with oncoming traffic, 71.5% (crash 1.2%); pinned,
#: with the mean episode and pass durations. Measured with
#: `task.run(policy, task.standard_episodes, task.standard_seed, workers=2)`.
PINNED_STANDARD = {
    "passer_ref.asp": ({"success": 4152, "crash": 0, "timeout": 808}, 23.53661290322581, 20.332755298651254),
    "passer_naive.asp": ({"success": 2420, "crash": 2379, "timeout": 161}, 8.181572580645161, 13.617603305785124),
    "passer_twoway_ref.asp": ({"success": 3544, "crash": 59, "timeout": 1357}, 27.97516129032258, 23.62420993227991),
}


@pytest.mark.slow
@pytest.mark.parametrize("task_cls, program", [(PasserTask, REF), (PasserTask, NAIVE), (TwoWayPasserTask, REF2)],
                         ids=["ref", "naive", "twoway-ref"])
def test_standard_test_set_rates(task_cls, program):
    task = task_cls()
    result = task.run(policy_for_task(program, task), task.standard_episodes,
                      task.standard_seed, workers=2, physics="default")
    assert _matches(_fingerprint(result), PINNED_STANDARD[program.name]), (result.outcomes, result.extra)
    # Under 10 minutes on two idle cores (wall time here depends on the machine's load).
    assert result.extra["cpu_s"] / 2 < 600
