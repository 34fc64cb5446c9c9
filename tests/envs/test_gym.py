"""The tasks as gymnasium environments: registered on gymnasium's import, check_env clean,
units on the spaces, an .asp program as their policy, and a gymnasium rollout of a
reference program winning exactly the episodes `ldips run` wins on the same seeds."""

from __future__ import annotations

import json
import subprocess
import sys
import warnings

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from conftest import SKETCHES, run_cli  # noqa: E402
import ldips  # noqa: E402
from ldips import api  # noqa: E402
from ldips.envs.gym import ENV_IDS, register_envs  # noqa: E402

REFERENCE = {"soccer-attacker": "attacker_ref.asp", "soccer-deflector": "deflector_ref.asp",
             "highway": "passer_ref.asp", "highway-twoway": "passer_twoway_ref.asp"}
register_envs()


def _needs(task: str) -> None:
    if task.startswith("highway"):
        pytest.importorskip("highway_env")


@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
def test_check_env_passes(env_id: str) -> None:
    from gymnasium.utils.env_checker import check_env

    _needs(ENV_IDS[env_id])
    env = gymnasium.make(env_id, render_mode="rgb_array")
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=".*infinity.*")  # unbounded inputs are what they are
        check_env(env.unwrapped)
    env.close()


@pytest.mark.parametrize("env_id", sorted(ENV_IDS))
def test_spaces_carry_the_tasks_actions_and_units(env_id: str) -> None:
    task = api.get_task(ENV_IDS[env_id])
    _needs(task.name)
    env = gymnasium.make(env_id)
    assert env.action_space == gymnasium.spaces.Discrete(len(task.actions))
    assert env.unwrapped.metadata["actions"] == tuple(task.actions)
    spaces = env.observation_space.spaces
    for spec in task.inputs:
        space = spaces[spec.name]
        if spec.kind == "bool":
            assert space == gymnasium.spaces.Discrete(2)
        else:
            assert isinstance(space, gymnasium.spaces.Box) and space.shape == ((2,) if spec.kind == "vec" else (1,))
            assert space.unit == spec.unit == env.unwrapped.metadata["units"][spec.name]
    assert spaces["start"] == gymnasium.spaces.Discrete(len(task.actions))
    obs, info = env.reset(seed=4)
    assert env.observation_space.contains(obs) and info["outcome"] is None and info["success"] is False
    env.close()


def _gym_outcomes(env_id: str, program: str, seed: int, episodes: int) -> list[str]:
    env = gymnasium.make(env_id)
    policy = ldips.Policy.load(SKETCHES / program, env.unwrapped.metadata["actions"])
    outcomes = []
    obs, _ = env.reset(seed=seed)
    for _ in range(episodes):
        while True:
            obs, reward, terminated, truncated, info = env.step(policy(obs))
            if terminated or truncated:
                assert reward == (1.0 if info["success"] else 0.0)
                assert info["success"] == (info["outcome"] == "success")
                outcomes.append(info["outcome"])
                break
        obs, _ = env.reset()
    env.close()
    return outcomes


@pytest.mark.parametrize("task, seed, episodes", [("soccer-attacker", 11, 16), ("soccer-deflector", 5, 16),
                                                  ("highway", 2020, 4), ("highway-twoway", 7, 4)])
def test_a_gymnasium_rollout_wins_what_ldips_run_wins(task: str, seed: int, episodes: int) -> None:
    _needs(task)
    env_id = next(k for k, v in ENV_IDS.items() if v == task)
    got = _gym_outcomes(env_id, REFERENCE[task], seed, episodes)
    t = api.get_task(task)
    ran = t.run_episodes(api.policy_for_task(SKETCHES / REFERENCE[task], t), episodes, seed)
    assert got == [t.outcomes[int(k)] for k in ran.outcome]  # episode by episode
    r = run_cli("run", "--env", task, str(SKETCHES / REFERENCE[task]), "--seed", str(seed), "--episodes",
                str(episodes), "--workers", "1", "--format", "json")
    assert r.exit_code == 0, r.output
    assert json.loads(r.stdout)["success_rate"] == got.count("success") / episodes


def test_reset_seeds_and_problems() -> None:
    env = gymnasium.make("ldips/SoccerDeflector-v0")
    a, info_a = env.reset(seed=9)
    b, info_b = env.reset(seed=9)
    assert all(np.array_equal(a[k], b[k]) for k in a) and info_a["problem"] == info_b["problem"] == 0
    c, info_c = env.reset()
    assert info_c["problem"] == 1 and not np.array_equal(a["p_r"], c["p_r"])
    d, info_d = env.reset(seed=9, options={"problem": 1})
    assert all(np.array_equal(c[k], d[k]) for k in c)
    with pytest.raises(ValueError, match="action"):
        env.step(7)
    env.close()


@pytest.mark.parametrize("env_id", ["ldips/SoccerAttacker-v0", "ldips/Passer-v0"])
def test_rgb_array_frames(env_id: str) -> None:
    _needs(ENV_IDS[env_id])
    env = gymnasium.make(env_id, render_mode="rgb_array")
    env.reset(seed=1)
    first = env.render()
    for _ in range(5):
        env.step(0)
    later = env.render()
    assert first.dtype == np.uint8 and first.ndim == 3 and first.shape[2] == 3
    assert first.shape == later.shape and not np.array_equal(first, later)  # the scene moved
    env.close()


def test_policy_load_errors_name_the_problem(tmp_path) -> None:  # noqa: ANN001
    with pytest.raises(ValueError, match="E304|holes"):
        ldips.Policy.load(SKETCHES / "attacker.asp")
    with pytest.raises(ValueError, match="actions"):
        ldips.Policy.load(SKETCHES / "attacker_ref.asp", ("Setup", "Wait", "Kick"))
    # Another action order: codes are translated both ways.
    policy = ldips.Policy.load(SKETCHES / "kick_program.asp", ("Kick", "Goto", "Inter"))
    obs = {"p_r": np.zeros(2), "v_r": np.zeros(2), "p_b": np.array([0.1, 0.0]), "v_b": np.zeros(2), "start": 1}
    assert policy(obs) == 0  # Kick: close to the ball and moving with it


def test_gymnasium_make_needs_no_import_of_ldips() -> None:
    """A fresh interpreter: importing gymnasium is enough (the start-up hook registers the ids),
    and importing it did not load numpy-heavy ldips modules before an environment is made."""
    code = ("import sys, gymnasium; assert 'ldips.envs.soccer' not in sys.modules; "
            "env = gymnasium.make('ldips/SoccerAttacker-v0'); print(env.reset(seed=0)[1]['seed'])")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, cwd="/")
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "0"
