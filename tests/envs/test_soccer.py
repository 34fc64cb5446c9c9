"""Tests of the soccer simulator, skills and tasks (``ldips.envs.soccer.task*``)."""

from __future__ import annotations

import pickle
from dataclasses import replace

import numpy as np
import pytest

from ldips.api import check_source, policy_for_task
from ldips.lang.diagnostics import Diagnostics
from ldips.envs import get_task
from ldips.envs.soccer.task import (
    OUTCOMES,
    SUCCESS,
    AttackerRule,
    AttackerTask,
    Constant,
    DeflectorRule,
    DeflectorTask,
    Problems,
)
from ldips.envs.soccer.physics import (
    GOAL,
    IN_PLAY,
    OUT,
    OWN_GOAL,
    PROFILES,
    World,
    advance,
    ball_status,
    get_physics,
)
from ldips.lang.source import SourceFile
from conftest import ROOT

SKETCHES = ROOT / "sketches"
PHYS = PROFILES["default"]


def _world(p_r=(0.0, 0.0), th=0.0, p_b=(1.0, 0.0), v_b=(0.0, 0.0), physics=PHYS) -> World:
    return World.create(np.array([p_r]), np.array([th]), np.array([p_b]), np.array([v_b]), physics)


def _still(world: World):
    n = len(world)
    return np.zeros((n, 2)), world.th_r.copy(), np.zeros(n, dtype=bool)


# ------------------------------------------------------------------ physics


def test_ball_decelerates_to_rest_at_the_stopping_distance():
    s0 = 1.7  # [m/s]
    w = _world(p_r=(-3.0, -2.0), p_b=(0.0, 0.0), v_b=(s0 * 0.6, s0 * 0.8))
    speeds = []
    for _ in range(600):
        advance(w, *_still(w), PHYS)
        speeds.append(float(np.hypot(*w.v_b[0])))
    speeds = np.array(speeds)
    # Speed falls by exactly decel * dt per control step until it is zero, then stays there.
    moving = speeds[speeds > 0]
    assert np.allclose(-np.diff(np.r_[s0, moving]), PHYS.ball_decel_mps2 * PHYS.dt_s)
    assert speeds[-1] == 0.0 and np.all(np.diff(speeds) <= 0)
    travelled = float(np.hypot(*w.p_b[0]))
    assert travelled == pytest.approx(s0**2 / (2 * PHYS.ball_decel_mps2), rel=1e-9)
    # Direction is kept.
    assert w.p_b[0, 1] / w.p_b[0, 0] == pytest.approx(0.8 / 0.6)


def _ball_on_kicker(speed_in: float, armed: bool, th: float = 0.0):
    """A robot at rest and a ball rolling into the middle of its kicker face."""
    h = np.array([np.cos(th), np.sin(th)])
    p_b = h * (PHYS.contact_offset_m + 0.01)
    w = _world(th=th, p_b=p_b, v_b=-h * speed_in)
    kicked, touched = advance(w, np.zeros((1, 2)), np.array([th]), np.array([armed]), PHYS)
    return w, kicked[0], touched[0], h


@pytest.mark.parametrize("th", [0.0, 1.0, -2.5])
def test_kick_sets_the_commanded_speed_along_the_heading(th):
    w, kicked, touched, h = _ball_on_kicker(2.0, armed=True, th=th)
    assert kicked and touched
    # The ball leaves at kick_speed along the heading, whatever it came in
    # with (less the rolling friction of the rest of the control step).
    speed = np.hypot(*w.v_b[0])
    assert PHYS.kick_speed_mps - PHYS.ball_decel_mps2 * PHYS.dt_s - 1e-12 <= speed <= PHYS.kick_speed_mps
    assert np.allclose(w.v_b[0] / speed, h, atol=1e-12)


def test_unarmed_kicker_deflects_and_damps_the_ball():
    w, kicked, touched, h = _ball_on_kicker(2.0, armed=False)
    assert touched and not kicked
    v = w.v_b[0]
    assert np.dot(v, h) > 0  # bounced back out of the face
    assert np.hypot(*v) == pytest.approx(PHYS.kicker_restitution * 2.0, rel=0.05)


def test_deflection_depends_on_the_robot_orientation():
    """The same incoming ball leaves in different directions off differently turned faces."""
    out = []
    for th in (0.3, -0.3):
        h = np.array([np.cos(th), np.sin(th)])
        w = _world(th=th, p_b=h * (PHYS.contact_offset_m + 0.005), v_b=(-2.0, 0.0))
        advance(w, np.zeros((1, 2)), np.array([th]), np.array([False]), PHYS)
        out.append(w.v_b[0].copy())
    assert out[0][1] > 0.05 and out[1][1] < -0.05
    assert out[0][1] == pytest.approx(-out[1][1])


def test_kick_carries_the_robot_velocity():
    """A kicked ball leaves at kick speed relative to the moving robot (kick_velocity_transfer = 1)."""
    w = _world(p_b=(PHYS.contact_offset_m + 0.005, 0.0))
    w.v_r[:] = (1.0, 0.5)
    kicked, _ = advance(w, np.array([[1.0, 0.5]]), np.array([0.0]), np.array([True]), PHYS)
    assert kicked[0]
    expected = np.array([PHYS.kick_speed_mps + 1.0, 0.5])
    speed = np.hypot(*w.v_b[0])
    assert np.allclose(w.v_b[0] / speed, expected / np.hypot(*expected), atol=1e-12)
    assert np.hypot(*expected) - PHYS.ball_decel_mps2 * PHYS.dt_s - 1e-12 <= speed <= np.hypot(*expected)


def test_robot_never_exceeds_its_limits():
    rng = np.random.default_rng(3)
    n = 64
    w = World.create(rng.uniform(-3, 3, (n, 2)), rng.uniform(-3, 3, n), rng.uniform(-4, 4, (n, 2)), np.zeros((n, 2)), PHYS)
    h = PHYS.dt_s
    for _ in range(200):
        v_cmd = rng.normal(0, 10, (n, 2))  # wildly beyond what the robot can do
        th_cmd = rng.uniform(-np.pi, np.pi, n)
        v0, th0 = w.v_r.copy(), w.th_r.copy()
        advance(w, v_cmd, th_cmd, np.zeros(n, dtype=bool), PHYS)
        assert np.all(np.hypot(*w.v_r.T) <= PHYS.robot_max_speed_mps + 1e-9)
        assert np.all(np.hypot(*(w.v_r - v0).T) <= PHYS.robot_max_accel_mps2 * h + 1e-9)
        turn = np.abs((w.th_r - th0 + np.pi) % (2 * np.pi) - np.pi)
        assert np.all(turn <= PHYS.robot_max_turn_radps * h + 1e-9)
        lim = np.array([PHYS.field_length_m, PHYS.field_width_m]) / 2 + PHYS.wall_margin_m
        assert np.all(np.abs(w.p_r) <= lim)


def test_ball_status_goal_mouth_own_goal_and_out():
    hl, rb = PHYS.field_length_m / 2, PHYS.ball_radius_m
    pts = np.array(
        [
            [hl + rb + 0.01, 0.0],  # in the goal
            [hl + rb + 0.01, 0.49],  # inside the mouth, near the post
            [hl + rb + 0.01, 0.51],  # just wide of the post
            [-hl - rb - 0.01, 0.2],  # own goal
            [hl - 0.01, 0.0],  # on the line, not yet over
            [0.0, PHYS.field_width_m / 2 + rb + 0.01],  # over the touch line
        ]
    )
    assert ball_status(pts, PHYS).tolist() == [GOAL, GOAL, OUT, OWN_GOAL, IN_PLAY, OUT]


def _single(task, p_b, v_b, policy, p_r=(0.0, 0.0)):
    problems = Problems(
        p_r=np.array([p_r], float),
        th_r=np.zeros(1),
        p_b=np.array([p_b], float),
        v_b=np.array([v_b], float),
        release_s=np.zeros(1),
        cell=np.zeros(1, dtype=np.int64),
    )
    return task.simulate(policy, problems, PHYS)


def test_a_ball_rolling_into_the_goal_mouth_is_a_success_and_ends_the_episode():
    ep = _single(AttackerTask(), (3.5, 0.2), (2.0, 0.0), Constant(0))
    assert OUTCOMES[ep.outcome[0]] == "success"
    assert ep.end_s[0] < 1.0


def test_a_ball_out_of_the_field_ends_the_episode():
    ep = _single(AttackerTask(), (3.5, 2.5), (0.0, 2.0), Constant(0))
    assert OUTCOMES[ep.outcome[0]] == "out"
    assert ep.end_s[0] < 0.5
    ep = _single(AttackerTask(), (-3.5, 0.0), (-2.0, 0.0), Constant(0))
    assert OUTCOMES[ep.outcome[0]] == "own_goal"


def test_physics_profiles():
    assert AttackerTask().physics_profiles[0] == "default"
    assert set(AttackerTask().physics_profiles) == set(PROFILES)
    real = get_physics("real")
    assert real.latency_steps > 0 and real.ball_decel_mps2 != PHYS.ball_decel_mps2
    with pytest.raises(KeyError):
        get_physics("moon")


def test_latency_delays_commands():
    lagged = replace(PHYS, latency_steps=3)
    w = _world(physics=lagged)
    for step in range(5):
        advance(w, np.array([[1.0, 0.0]]), np.zeros(1), np.zeros(1, dtype=bool), lagged)
        moving = w.v_r[0, 0] > 0
        assert moving == (step >= 3)


# -------------------------------------------------------------------- tasks


@pytest.fixture(scope="module")
def attacker():
    return AttackerTask()


@pytest.fixture(scope="module")
def deflector():
    return DeflectorTask()


def test_registry_returns_the_tasks():
    assert isinstance(get_task("soccer-attacker"), AttackerTask)
    assert isinstance(get_task("soccer-deflector"), DeflectorTask)


def test_attacker_standard_set_covers_every_grid_point_and_direction(attacker):
    pr = attacker.problems(attacker.standard_episodes, attacker.standard_seed)
    assert attacker.standard_episodes == 12_000
    ang = np.round(np.arctan2(pr.v_b[:, 1], pr.v_b[:, 0]) / (2 * np.pi / 10)).astype(int) % 10
    pairs = pr.cell * 10 + ang
    assert len(np.unique(pairs)) == 12_000
    assert np.all(pr.p_r == 0.0)
    assert np.all(np.abs(pr.p_b[:, 0]) < 4.5) and np.all(np.abs(pr.p_b[:, 1]) < 3.0)


def test_deflector_standard_set_size_and_geometry(deflector):
    pr = deflector.problems(deflector.standard_episodes, deflector.standard_seed)
    assert len(pr) == 4800
    assert np.all(np.abs(pr.p_b[:, 0]) <= 4.3 + 1e-12) and np.all(np.abs(pr.p_b[:, 1]) <= 2.8 + 1e-12)
    assert np.all(pr.release_s > 0)


@pytest.mark.parametrize("name", ["soccer-attacker", "soccer-deflector"])
def test_problems_are_fixed_by_seed_and_prefix_stable(name):
    task = get_task(name)
    a, b = task.problems(50, 5), task.problems(120, 5)
    for f in ("p_r", "th_r", "p_b", "v_b", "release_s"):
        assert np.array_equal(getattr(a, f), getattr(b, f)[:50])
    c = task.problems(50, 6)
    assert not np.array_equal(a.v_b, c.v_b)
    # Training problems come from another seed stream than the test set.
    train = task.problems(50, task.train_seed)
    test = task.problems(50, task.standard_seed)
    assert task.train_seed != task.standard_seed and not np.array_equal(train.v_b, test.v_b)


@pytest.mark.parametrize("name", ["soccer-attacker", "soccer-deflector"])
def test_runs_are_deterministic(name):
    """Twice the same, and the same as recorded: the numpy twins of the
    reference programs on 40 problems of seed 11 (outcomes, mean goal time)."""
    task = get_task(name)
    rule = AttackerRule() if name == "soccer-attacker" else DeflectorRule()
    a = task.evaluate(rule, 40, 11)
    b = task.evaluate(rule, 40, 11)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    r = task.run(rule, 40, 11, physics="default")
    want = {"soccer-attacker": 3.5953703703703703, "soccer-deflector": 2.4439814814814813}[name]
    assert dict(r.outcomes) == {"success": 36, "out": 4, "own_goal": 0, "timeout": 0, "no_touch": 0}, r.outcomes
    assert r.extra["mean_goal_time_s"] == pytest.approx(want, rel=1e-9)


@pytest.mark.parametrize("name", ["soccer-attacker", "soccer-deflector"])
def test_batch_and_single_episode_agree_exactly(name):
    task = get_task(name)
    rule = AttackerRule() if name == "soccer-attacker" else DeflectorRule()
    n = 24
    problems = task.problems(n, 2)
    batch = task.simulate(rule, problems, PHYS, record=True)
    assert len(set(batch.end_s.tolist())) > 3  # episodes end at different times
    rows = batch.rows
    for i in range(n):
        one = task.simulate(rule, problems.take(slice(i, i + 1)), PHYS, record=True)
        assert one.outcome[0] == batch.outcome[i]
        assert one.end_s[0] == batch.end_s[i]
        # Every decision and every input value is bit-for-bit the same.
        mine = [(t, r[2][r[0] == i], r[3][r[0] == i], {k: v[r[0] == i] for k, v in r[4].items()}) for r in rows for t in [r[1]]]
        mine = [m for m in mine if len(m[1])]
        assert len(mine) == len(one.rows)
        for (t, start, nxt, inputs), r in zip(mine, one.rows):
            assert t == r[1] and np.array_equal(start, r[2]) and np.array_equal(nxt, r[3])
            for k in inputs:
                assert np.array_equal(inputs[k], r[4][k])


def test_workers_give_the_same_outcomes_and_progress_adds_up(attacker):
    rule = AttackerRule()
    ticks: list[int] = []
    one = attacker.run(rule, 60, 4, progress=ticks.append)
    assert sum(ticks) == 60
    ticks2: list[int] = []
    two = attacker.run(rule, 60, 4, workers=2, progress=ticks2.append)
    assert sum(ticks2) == 60
    assert dict(one.outcomes) == dict(two.outcomes)
    assert sum(one.outcomes.values()) == 60


def test_a_bad_policy_result_is_an_error(attacker):
    with pytest.raises(ValueError):
        attacker.run(lambda start, inputs: np.full(len(start), 7, dtype=np.int64), 3, 0)
    with pytest.raises(ValueError):
        attacker.run(lambda start, inputs: np.zeros(len(start) + 1, dtype=np.int64), 3, 0)


def test_record_rows_are_grouped_by_episode_in_time_order(attacker):
    tr = attacker.record(AttackerRule(), 5, attacker.train_seed)
    assert sorted(set(tr.episode.tolist())) == [0, 1, 2, 3, 4]
    assert np.all(np.diff(tr.episode) >= 0)
    for e in range(5):
        t = tr.t[tr.episode == e]
        assert t[0] == 0.0 and np.all(np.diff(t) > 0)
    assert set(tr.inputs) == {spec.name for spec in attacker.inputs}
    for spec in attacker.inputs:
        assert tr.inputs[spec.name].shape == ((len(tr.episode), 2) if spec.kind == "vec" else (len(tr.episode),))
    # `start` of each row is the previous row's `next` within an episode.
    same = tr.episode[1:] == tr.episode[:-1]
    assert np.array_equal(tr.start[1:][same], tr.next[:-1][same])


# --------------------------------------------------- reference policies (.asp)


def _asp_policy(path: Path | str, task):
    """A program (a path, or `.asp` text) as the task's policy. No skip: the
    reference tests must fail, not vanish, if this entry point breaks."""
    if isinstance(path, str):
        diags = Diagnostics()
        checked = check_source(SourceFile("<perturbed>", path), diags)
        assert checked is not None, [d.message for d in diags]
        return policy_for_task(checked, task)
    return policy_for_task(str(path), task)


@pytest.mark.parametrize(
    "name, stem", [("soccer-attacker", "attacker"), ("soccer-deflector", "deflector")]
)
def test_sketch_headers_match_the_task(name, stem):
    task = get_task(name)
    for f in (f"{stem}.asp", f"{stem}_ref.asp"):
        text = (SKETCHES / f).read_text()
        assert task.header_text() in text, f


@pytest.mark.parametrize(
    "name, stem, rule", [("soccer-attacker", "attacker", AttackerRule()), ("soccer-deflector", "deflector", DeflectorRule())]
)
def test_asp_reference_agrees_with_the_python_rule(name, stem, rule):
    task = get_task(name)
    policy = _asp_policy(SKETCHES / f"{stem}_ref.asp", task)
    pickle.loads(pickle.dumps(policy))
    a = task.evaluate(policy, 60, 9)
    b = task.evaluate(rule, 60, 9)
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])


#: What the reference programs do on the first 200 problems of each standard
#: test set with the default physics. Runs are deterministic for a seed, so the
#: outcome counts are pinned exactly, and with them the mean time to a goal
#: (which moves when any decision moves an episode's end, even where the counts
#: do not). A change here is a change in the simulator, the skills, the runner
#: or the evaluator: review it, then update the numbers from
#: `ldips run --env ENV sketches/STEM_ref.asp --episodes 200 --physics default --format json`.
REFERENCE_200 = {
    "soccer-attacker": ({"success": 173, "out": 27, "own_goal": 0, "timeout": 0, "no_touch": 0}, 3.5075144508670517),
    "soccer-deflector": ({"success": 169, "out": 29, "own_goal": 1, "timeout": 1, "no_touch": 0}, 2.445463510848126),
}


def _fingerprint(task, policy, episodes: int = 200):
    r = task.run(policy, episodes, task.standard_seed, physics="default")
    return dict(r.outcomes), r.extra["mean_goal_time_s"]


def _matches(got, want) -> bool:
    return got[0] == want[0] and got[1] == pytest.approx(want[1], rel=1e-9, abs=1e-12)


def test_attacker_reference_outcomes_are_pinned_and_naive_is_worse(attacker):
    got = _fingerprint(attacker, _asp_policy(SKETCHES / "attacker_ref.asp", attacker))
    assert _matches(got, REFERENCE_200["soccer-attacker"]), got
    always_kick = attacker.run(Constant(2), 200, attacker.standard_seed, physics="default")
    assert always_kick.rate("success") < got[0]["success"] / 200 - 0.3, always_kick.outcomes


def test_deflector_reference_outcomes_are_pinned_and_naive_is_worse(deflector):
    got = _fingerprint(deflector, _asp_policy(SKETCHES / "deflector_ref.asp", deflector))
    assert _matches(got, REFERENCE_200["soccer-deflector"]), got
    # Kicking whenever the ball moves (no Setup) is clearly worse.
    kick_when_moving = lambda s, i: np.where(np.hypot(*i["v_b"].T) > 0.3, 2, 1).astype(np.int64)  # noqa: E731
    naive = deflector.run(kick_when_moving, 200, deflector.standard_seed, physics="default")
    assert naive.rate("success") < got[0]["success"] / 200 - 0.1, naive.outcomes


@pytest.mark.parametrize("name, stem, old, new", [
    # Kick entered at 0.24 m instead of 0.3 m: the same outcome counts, later goals.
    ("soccer-attacker", "attacker", "dist(p_r, p_b) < 0.3 &&", "dist(p_r, p_b) < 0.24 &&"),
    # Kick from 0.48 m instead of 0.6 m: fewer goals, more balls out.
    ("soccer-deflector", "deflector", "dist(p_r, p_b) < 0.6 &&", "dist(p_r, p_b) < 0.48 &&"),
], ids=["attacker-kick-entry", "deflector-kick-distance"])
def test_a_perturbed_reference_fails_the_pinned_outcomes(name, stem, old, new):
    """The pinned check has teeth: a 20% change of one threshold, which the old
    success band (0.80-0.96) let through, is told apart."""
    task = get_task(name)
    text = (SKETCHES / f"{stem}_ref.asp").read_text(encoding="utf-8")
    assert text.count(old) == 1
    got = _fingerprint(task, _asp_policy(text.replace(old, new), task))
    assert not _matches(got, REFERENCE_200[name]), got


# ------------------------------------------------------------------ pictures


def test_render_png_and_heatmap(tmp_path, attacker):
    pytest.importorskip("matplotlib")
    png = tmp_path / "episode.png"
    attacker.render(AttackerRule(), 3, str(png))
    assert png.stat().st_size > 10_000
    heat = tmp_path / "heat.png"
    rate = attacker.heatmap(AttackerRule(), str(heat), episodes=300)
    assert heat.stat().st_size > 10_000
    assert rate.shape == (40, 30)
    tried = ~np.isnan(rate)
    assert 150 < tried.sum() <= 300
    # each point's rate is its wins over its tries, the same 300 episodes as a plain run
    cells = attacker.problems(300, attacker.standard_seed).cell
    assert cells.min() >= 0
    tries = np.bincount(cells, minlength=rate.size).reshape(rate.shape)
    assert np.array_equal(tried, tries > 0)
    wins = rate[tried] * tries[tried]
    assert np.allclose(wins, np.round(wins))
    outcome, _ = attacker.evaluate(AttackerRule(), 300, attacker.standard_seed)
    won = np.bincount(cells[outcome == SUCCESS], minlength=rate.size).reshape(rate.shape)
    assert np.array_equal(np.round(wins).astype(np.int64), won[tried])
    assert 0 < won.sum() < 300


@pytest.mark.slow
def test_render_gif(tmp_path):
    pytest.importorskip("PIL")
    gif = tmp_path / "episode.gif"
    DeflectorTask().render(DeflectorRule(), 0, str(gif))
    from PIL import Image

    with Image.open(gif) as im:
        assert im.n_frames > 10


# ------------------------------------------------------------ long experiments


#: The full standard test sets (default physics, seed 0): README's 89.07% and 87.42%.
REFERENCE_STANDARD = {
    "soccer-attacker": ({"success": 10688, "out": 1273, "own_goal": 39, "timeout": 0, "no_touch": 0}, 3.4747427020958086),
    "soccer-deflector": ({"success": 4196, "out": 570, "own_goal": 1, "timeout": 33, "no_touch": 0}, 2.404957102001907),
}


@pytest.mark.slow
@pytest.mark.parametrize("name, stem", [("soccer-attacker", "attacker"), ("soccer-deflector", "deflector")])
def test_reference_on_the_standard_test_set(name, stem):
    task = get_task(name)
    policy = _asp_policy(SKETCHES / f"{stem}_ref.asp", task)
    r = task.run(policy, task.standard_episodes, task.standard_seed, workers=2, physics="default")
    assert _matches((dict(r.outcomes), r.extra["mean_goal_time_s"]), REFERENCE_STANDARD[name]), (r.outcomes, r.extra)
    assert r.outcomes["success"] == int(np.sum(task.evaluate(policy, task.standard_episodes, task.standard_seed)[0] == SUCCESS))
