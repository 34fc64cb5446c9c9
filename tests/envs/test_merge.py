"""The merge task (``--env highway-merge``): scene, sensing, the rule, its demonstrator, the runner.

Small seeded runs only (an episode of the rule costs a few ms).
"""

from __future__ import annotations

import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

pytest.importorskip("highway_env")

from conftest import SKETCHES, run_cli  # noqa: E402

from ldips.api import load_asp, load_demos, policy_for_task, task_header  # noqa: E402
from ldips.envs import get_task  # noqa: E402
from ldips.envs.highway.merge import (  # noqa: E402
    ACTIONS,
    FASTER,
    IDLE,
    INPUT_NAMES,
    LANE_RIGHT,
    MERGE,
    META_ACTION,
    NO_CAR_FRONT_SPEED_MPS,
    NO_CAR_REAR_SPEED_MPS,
    REFERENCE,
    SLOWER,
    Demonstrator,
    MergeTask,
    inputs_from_rows,
    rule,
    sample_merge,
    simulate,
    state_keys,
)
from ldips.envs.highway.scenario import CAR_LENGTH_M, problem_seed  # noqa: E402
from ldips.lang.diagnostics import Diagnostics  # noqa: E402
from ldips.lang.source import SourceFile  # noqa: E402

REF = SKETCHES / "merge_ref.asp"
HEADER = REFERENCE[REFERENCE.index("actions"):REFERENCE.index("\nif ")]


@pytest.fixture(scope="module")
def task() -> MergeTask:
    return MergeTask()


@pytest.fixture(scope="module")
def ref(task):
    return policy_for_task(REF, task)


@pytest.fixture(scope="module")
def recorded(task):
    """The rule's decisions on 30 training problems."""
    return task.record(rule(), 30, task.train_seed)


def _env(**kwargs):
    from ldips.envs.highway.merge_sim import MergeEnv

    return MergeEnv(**kwargs)


def _program(body: str, header: str = HEADER):
    from ldips.api import check_source

    diags = Diagnostics()
    checked = check_source(SourceFile("p.asp", header + "\n" + body), diags)
    assert checked is not None, [d.message for d in diags]
    return checked


# -- the task contract -----------------------------------------------------------------


def test_registered_with_the_reference_as_its_header(task):
    assert isinstance(get_task("highway-merge"), MergeTask)
    assert REF.read_text(encoding="utf-8") == REFERENCE  # the file is the module's text
    diags = Diagnostics()
    checked = load_asp(REF, diags)
    assert checked is not None and not diags.errors
    expected = task_header(task)
    assert checked.header.actions == expected.actions == ("LANE_RIGHT", "IDLE", "FASTER", "SLOWER")
    assert checked.header.inputs == expected.inputs and len(INPUT_NAMES) == 20
    assert task.standard_seed not in (task.train_seed,) and task.standard_episodes == 1000


def test_task_module_does_not_import_the_simulator():
    code = ("import sys, ldips.envs.highway.merge as m; m.MergeTask().header_text(); "
            "print('highway_env' in sys.modules, 'gymnasium' in sys.modules)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]


def test_bad_policy_output_is_refused(task):
    with pytest.raises(ValueError, match="shape"):
        task.run(lambda start, x: np.zeros(len(start) + 1, dtype=np.int64), 2, 0)
    with pytest.raises(ValueError, match="action code"):
        task.run(lambda start, x: np.full(len(start), 4), 2, 0)


# -- the scene ---------------------------------------------------------------------------


def test_scene_is_a_pure_function_of_the_seed():
    a, b = _env(), _env()
    obs_a, _ = a.reset(seed=11)
    obs_b, _ = b.reset(seed=11)
    assert a.scene == b.scene
    np.testing.assert_array_equal(obs_a, obs_b)
    for action in [3, 3, 1, 2, 1, 4, 3] * 4:
        ra, rb = a.step(action), b.step(action)
        np.testing.assert_array_equal(ra[0], rb[0])
        assert ra[2:] == rb[2:]
    a.reset(seed=12)
    assert a.scene != b.scene
    a.reset(seed=11)
    assert a.scene == b.scene


def test_the_stream_starts_in_equilibrium_and_covers_the_episode():
    rng = np.random.default_rng(5)
    for _ in range(50):
        s = sample_merge(MERGE, rng)
        xs = np.array(s.car_x_m)
        assert np.all(np.diff(xs) > CAR_LENGTH_M) and xs[-1] > s.closure_x_m
        # its rear passes the closure only after the time limit
        assert xs[0] + s.stream_speed_mps * MERGE.time_limit_s < s.closure_x_m
        assert xs[0] > 0  # on the lanes
    env = _env()
    env.reset(seed=3)
    cars = env.road.vehicles[1:]
    assert all(car.target_speed < 40.0 for car in cars)  # below the lane's limit: the equilibrium holds
    for car, ahead in zip(cars, cars[1:]):  # the IDM accelerates no car
        assert abs(car.acceleration(car, ahead)) < 1e-12


def test_lean_shortcut_and_stock_highway_env_give_the_same_trajectories(task):
    """The rigid-stream shortcut and the lean classes change nothing: highway-env's own
    classes, every car's IDM at every step, give the same states (rule and always-merge
    policies, a success, a crash into the closure and crashes into stream cars)."""
    always = policy_for_task(_program("if true: LANE_RIGHT\nelse: IDLE"), task)
    outcomes = set()
    for policy, index in [(rule(), 0), (rule(), 3), (always, 0)]:
        envs = [_env(), _env(shortcut=False), _env(lean=False)]
        obs = [e.reset(seed=problem_seed(task.standard_seed, index))[0] for e in envs]
        start, worst = np.array([IDLE]), 0.0
        while True:
            start = policy(start, inputs_from_rows(obs[0][None]))
            steps = [e.step(META_ACTION[int(start[0])]) for e in envs]
            obs = [s[0] for s in steps]
            states = [np.array([[*v.position, v.speed, v.heading] for v in e.road.vehicles]) for e in envs]
            worst = max(worst, *(float(np.abs(states[0] - s).max()) for s in states[1:]),
                        *(float(np.abs(obs[0] - o).max()) for o in obs[1:]))
            assert len({s[4]["outcome"] for s in steps}) == 1
            if steps[0][2] or steps[0][3]:
                break
        assert worst < 1e-9, worst
        ego = envs[0].vehicle
        hit = [o for o in envs[0].road.vehicles[1:] + envs[0].road.objects if o.crashed]
        outcomes.add((steps[0][4]["outcome"], "closure" if envs[0].closure in hit else "car" if hit else ""))
        assert ego.crashed == (steps[0][4]["outcome"] == "crash")
    assert {("success", ""), ("crash", "closure"), ("crash", "car")} <= outcomes, outcomes


def test_inputs_are_ground_truth_with_phantoms_for_missing_cars():
    from ldips.envs.highway.merge_sim import sense_vector

    env = _env()
    far = next(seed for seed in range(50) if env.reset(seed=seed) and env.scene.closure_x_m - env.scene.ego_x_m
               > MERGE.sense_range_m)
    x = dict(zip(INPUT_NAMES, sense_vector(env)))  # the closure is out of sight: a phantom
    assert (x["f_x"] - x["x"], x["f_y"], x["f_vx"], x["f_vy"]) == (MERGE.sense_range_m, 0.0, NO_CAR_FRONT_SPEED_MPS, 0.0)
    near = next(seed for seed in range(far + 1, 50) if env.reset(seed=seed) and env.scene.closure_x_m - env.scene.ego_x_m
                < MERGE.sense_range_m)
    assert near
    ego, closure = env.vehicle, env.closure
    cars = sorted(env.road.vehicles[1:], key=lambda v: v.position[0])
    x = dict(zip(INPUT_NAMES, sense_vector(env)))
    ex = float(ego.position[0])
    assert (x["x"], x["y"], x["vx"], x["vy"]) == (ex, 0.0, ego.speed, 0.0)
    # The closure is the stopped car ahead in the left lane; nothing behind there.
    assert (x["f_x"], x["f_y"], x["f_vx"], x["f_vy"]) == (closure.position[0], 0.0, 0.0, 0.0)
    assert (x["b_x"], x["b_y"], x["b_vx"], x["b_vy"]) == (ex - MERGE.sense_range_m, 0.0, NO_CAR_REAR_SPEED_MPS, 0.0)
    # The nearest stream cars ahead of and behind the ego, in the right lane.
    ahead = min((c for c in cars if c.position[0] >= ex), key=lambda c: c.position[0])
    behind = max((c for c in cars if c.position[0] < ex), key=lambda c: c.position[0])
    assert (x["rf_x"], x["rf_y"], x["rf_vx"]) == (ahead.position[0], 4.0, ahead.speed)
    assert (x["rr_x"], x["rr_y"], x["rr_vx"]) == (behind.position[0], 4.0, behind.speed)
    # Merged: the stream cars are ahead and behind in the ego's lane; nothing to its right.
    env.road.vehicles[1:] = []  # an empty right lane, so the merge cannot crash
    for _ in range(8):
        env.step(META_ACTION[LANE_RIGHT])
    x = dict(zip(INPUT_NAMES, sense_vector(env)))
    ex = x["x"]
    assert env.vehicle.lane_index[2] == 1 and env.outcome == "success"
    assert (x["f_x"], x["f_y"], x["f_vx"]) == (ex + MERGE.sense_range_m, 4.0, NO_CAR_FRONT_SPEED_MPS)
    assert (x["rf_x"], x["rf_y"], x["rf_vx"], x["rf_vy"]) == (ex + MERGE.sense_range_m, 8.0, NO_CAR_FRONT_SPEED_MPS, 0.0)
    assert (x["rr_x"], x["rr_y"], x["rr_vx"], x["rr_vy"]) == (ex - MERGE.sense_range_m, 8.0, NO_CAR_REAR_SPEED_MPS, 0.0)


def test_outcomes_crash_and_timeout(task):
    def faster(start, x):  # never merges: runs into the closure
        return np.full(len(start), FASTER)

    def slower(start, x):  # stops in the closing lane and waits
        return np.full(len(start), SLOWER)

    assert task.run(faster, 4, 0).outcomes == {"success": 0, "crash": 4, "timeout": 0}
    stopped = task.run(slower, 3, 0)
    assert stopped.outcomes == {"success": 0, "crash": 0, "timeout": 3}
    assert stopped.extra["mean_episode_s"] == pytest.approx(MERGE.time_limit_s)


# -- the runner ------------------------------------------------------------------------


def test_problems_do_not_depend_on_batching_or_workers(task, ref):
    """Problem i is problem i, for the rule and for the (stateful, noisy) demonstrator,
    however the problems are split into batches and over worker processes."""
    from ldips.infra.executor import LocalExecutor

    demo = Demonstrator()  # with its default reaction delay: a stateful policy
    seed = task.standard_seed
    pool = LocalExecutor(2)
    try:
        for policy in (ref, demo):
            whole = task.record(policy, 8, seed, batch_size=8)
            for split in (task.record(policy, 8, seed, batch_size=3),
                          task.record(policy, 8, seed, batch_size=2, executor=pool)):
                for name in ("episode", "t", "start", "next"):
                    np.testing.assert_array_equal(getattr(whole, name), getattr(split, name))
    finally:
        pool.close()
    assert len(set(task.run_episodes(ref, 8, seed).outcome.tolist())) > 1  # a mix, or equal runs say little
    seeds = [problem_seed(seed, i) for i in range(6)]
    six, two = simulate(MERGE, ref, seeds), simulate(MERGE, ref, seeds[:2])
    assert [(g.outcome, g.duration_s) for g in two] == [(g.outcome, g.duration_s) for g in six[:2]]


def test_recorded_decisions_are_demonstration_columns(recorded):
    tr = recorded
    assert set(tr.inputs) == set(INPUT_NAMES) and sorted(set(tr.episode.tolist())) == list(range(30))
    for e in (0, 7):
        rows = np.flatnonzero(tr.episode == e)
        assert tr.t[rows[0]] == 0.0 and tr.start[rows[0]] == IDLE
        np.testing.assert_array_equal(tr.start[rows[1:]], tr.next[rows[:-1]])
        np.testing.assert_allclose(np.diff(tr.t[rows]), 1 / MERGE.policy_hz)
    assert set(tr.next.tolist()) == {LANE_RIGHT, IDLE, FASTER, SLOWER}  # every branch is taken


def test_asp_rule_is_the_python_rule(task, ref, recorded):
    tr = recorded
    np.testing.assert_array_equal(ref(tr.start, tr.inputs), tr.next)
    # ... and whatever the current action: the rule ignores start
    for code in range(len(ACTIONS)):
        np.testing.assert_array_equal(ref(np.full(len(tr.start), code), tr.inputs), tr.next)


#: The first 50 problems of the standard test set: outcome counts and mean simulated
#: durations (episode, merge), pinned (runs are deterministic for a seed). Review a
#: change, then update from ``task.run(policy, 50, task.standard_seed)``.
PINNED_50 = {
    "rule": ({"success": 43, "crash": 7, "timeout": 0}, 6.668, 5.725581395348837),
    "always": ({"success": 26, "crash": 24, "timeout": 0}, 0.82, 1.223076923076923),
    "demonstrator": ({"success": 44, "crash": 6, "timeout": 0}, 6.256, 5.413636363636364),
}


@pytest.mark.parametrize("name", list(PINNED_50))
def test_outcomes_on_a_small_seeded_set(task, ref, name):
    policy = {"rule": ref, "always": policy_for_task(_program("if true: LANE_RIGHT\nelse: IDLE"), task),
              "demonstrator": Demonstrator()}[name]
    r = task.run(policy, 50, task.standard_seed)
    counts, mean_s, merge_s = PINNED_50[name]
    assert dict(r.outcomes) == counts, r.outcomes
    assert (r.extra["mean_episode_s"], r.extra["mean_merge_s"]) == pytest.approx((mean_s, merge_s), rel=1e-9)


# -- the demonstrator --------------------------------------------------------------------


def test_demonstrator_with_every_parameter_zero_is_the_rule(task, ref, recorded):
    tr = recorded
    zero = Demonstrator(position_std_m=0.0, speed_std_mps=0.0, reaction_steps=0, gap_spread_m=0.0,
                        ittc_spread_per_s=0.0, seed=7)
    np.testing.assert_array_equal(zero(tr.start, tr.inputs), tr.next)
    assert replace(zero, seed=0) == rule()
    # Every parameter, alone, makes it differ somewhere; in the simulator too (with a delay).
    for name, value in [("position_std_m", 3.0), ("speed_std_mps", 2.0), ("gap_spread_m", 4.0),
                        ("ittc_spread_per_s", 0.2)]:
        noisy = replace(zero, **{name: value})
        assert (noisy(tr.start, tr.inputs) != tr.next).any(), name
    delayed = replace(zero, reaction_steps=2)
    demo = task.record(delayed, 10, task.train_seed)
    assert not np.array_equal(ref(demo.start, demo.inputs), demo.next)
    # A delayed demonstrator decides now what the rule decided two steps before (first state padded).
    for e in range(10):
        rows = np.flatnonzero(demo.episode == e)
        then = ref(demo.start, demo.inputs)[rows]
        np.testing.assert_array_equal(demo.next[rows[2:]], then[:-2])
        assert (demo.next[rows[:2]] == then[0]).all()


def test_demonstrator_draws_are_a_pure_function_of_the_state(task, recorded):
    """Shuffled, split or repeated, every row gets the same decision; another seed differs."""
    tr = recorded
    demo = Demonstrator(reaction_steps=0, position_std_m=2.0, gap_spread_m=3.0)
    whole = demo(tr.start, tr.inputs)
    order = np.random.default_rng(0).permutation(len(tr.start))
    shuffled = demo(tr.start[order], {k: v[order] for k, v in tr.inputs.items()})
    np.testing.assert_array_equal(shuffled, whole[order])
    head = demo(tr.start[:100], {k: v[:100] for k, v in tr.inputs.items()})
    np.testing.assert_array_equal(head, whole[:100])
    assert (replace(demo, seed=1)(tr.start, tr.inputs) != whole).any()
    keys = state_keys(tr.inputs, 0)
    assert len(set(keys.tolist())) == len(keys)  # every recorded state its own draws


def test_demonstrator_refuses_what_it_cannot_do(recorded):
    with pytest.raises(ValueError, match="at least 0"):
        Demonstrator(position_std_m=-1.0)
    with pytest.raises(ValueError, match="reaction_steps"):
        Demonstrator(reaction_steps=-1)
    with pytest.raises(ValueError, match="history"):
        Demonstrator(reaction_steps=1)(recorded.start, recorded.inputs)


# -- the command line ---------------------------------------------------------------------


def test_run_and_demos_from_the_command_line(tmp_path):
    res = run_cli("run", "--env", "highway-merge", str(REF), "--episodes", "4", "--workers", "1")
    assert res.exit_code == 0, res.output
    assert "highway-merge: success" in res.output
    out = tmp_path / "merge.csv"
    res = run_cli("demos", "--env", "highway-merge", "--policy", str(REF), "-n", "3", "-o", str(out),
                  "--workers", "1")
    assert res.exit_code == 0, res.output
    diags = Diagnostics()
    checked = load_asp(REF, diags)
    assert checked is not None
    demos, _ = load_demos(SourceFile.read(out), checked.header, diags)
    assert demos is not None and not diags.errors and demos.episode is not None
    assert sorted(set(demos.episode.tolist())) == [0, 1, 2]
    np.testing.assert_array_equal(policy_for_task(REF, MergeTask())(demos.start, demos.inputs), demos.next)
    assert "rr_vx : num m/s" in run_cli("envs", "highway-merge").output


@pytest.mark.parametrize("body, header, message", [
    ("if true: Cruise\nelse: Follow", "actions Cruise, Follow\ninput x : num m\n",
     "the highway-merge task's actions are LANE_RIGHT, IDLE, FASTER, SLOWER"),
    ("if gap > 3: LANE_RIGHT\nelse: IDLE", "actions LANE_RIGHT, IDLE, FASTER, SLOWER\ninput gap : num m\n",
     "the highway-merge task provides no input 'gap'"),
    ("if x > 3: LANE_RIGHT\nelse: IDLE", "actions LANE_RIGHT, IDLE, FASTER, SLOWER\ninput x : num s\n",
     "input 'x' is `num m` in the highway-merge task"),
])
def test_a_program_for_another_task_is_refused(tmp_path, body, header, message):
    path = tmp_path / "bad.asp"
    path.write_text(header + "\n" + body + "\n", encoding="utf-8")
    for args in (["run", "--env", "highway-merge", str(path), "--episodes", "1"],
                 ["demos", "--env", "highway-merge", "--policy", str(path), "-n", "1", "-o", str(tmp_path / "o.csv")]):
        res = run_cli(*args)
        assert res.exit_code == 1, res.output
        assert "error[E600]" in res.output and message in res.output
    assert not (tmp_path / "o.csv").exists()


def test_render_draws_the_last_frame(tmp_path, task, ref, monkeypatch):
    from PIL import Image

    monkeypatch.setenv("SDL_VIDEODRIVER", "dummy")  # must be overridden, or frames are black
    png = tmp_path / "last.png"
    task.render(ref, 5, str(png))  # problem 0 of seed 5: a merge after 1.2 s
    with Image.open(png) as im:
        frame = np.asarray(im.convert("RGB"), dtype=float)
    assert frame.shape == (160, 900, 3) and frame.mean() > 40
