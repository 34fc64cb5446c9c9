"""A simulated task as a gymnasium environment: one episode, one decision per step.

Takes: a task's ``--env`` name (``ldips envs``), ``render_mode`` (``rgb_array``)
and an optional physics profile.
Returns: :class:`TaskEnv`. Actions are the task's (``Discrete``, in its action
order: ``metadata["actions"]``); an observation is a ``Dict`` with one ``Box``
per input (``num``: shape (1,), ``vec``: (2,), float64; ``bool``:
``Discrete(2)``) and ``start``, the action being executed (the previous one;
the task's initial action at reset). Each input's unit is in
``metadata["units"]`` and on its space (``space.unit``). ``info["outcome"]``
is None until the episode ends, then the task's outcome (``success``,
``out``, ``crash``, ...); ``info["success"]`` says whether it succeeded.
Reward 1 on success, else 0. ``terminated`` when the task decides the
outcome, ``truncated`` at its time limit.

Episodes are the task's problems: ``reset(seed=s)`` starts problem 0 of the
problem set ``s``, each later ``reset()`` the next problem, so N episodes after
``reset(seed=s)`` are ``ldips run --env ENV --seed s --episodes N``'s
(``options={"problem": i}`` starts problem i). An unseeded first reset draws
the set from gymnasium's random generator.
"""

from __future__ import annotations

from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces

from ldips.envs.base import Task

#: Frames per second of ``rgb_array`` videos, per task family.
_FPS = {"soccer": 60, "highway": 15}


class TaskEnv(gymnasium.Env):
    """One of ldips's tasks, stepped one decision at a time (see the module docstring)."""

    metadata: dict[str, Any] = {"render_modes": ["rgb_array"], "render_fps": 60}

    def __init__(self, task: str = "soccer-attacker", render_mode: str | None = None,
                 physics: str | None = None) -> None:
        from ldips import envs

        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r}: the modes are {self.metadata['render_modes']}")
        self.task: Task = envs.get_task(task)
        if physics is not None and physics not in self.task.physics_profiles:
            raise ValueError(f"physics {physics!r}: {task} has {', '.join(self.task.physics_profiles)}")
        self.render_mode = render_mode
        self.physics = physics
        family = "soccer" if task.startswith("soccer") else "highway"
        self.metadata = {**self.metadata, "render_fps": _FPS[family], "task": task,
                         "actions": tuple(self.task.actions),
                         "units": {s.name: s.unit for s in self.task.inputs if s.kind != "bool"},
                         "inputs": {s.name: s.doc for s in self.task.inputs}}
        self.action_space = spaces.Discrete(len(self.task.actions))
        subspaces: dict[str, spaces.Space] = {}
        for spec in self.task.inputs:
            if spec.kind == "bool":
                space: spaces.Space = spaces.Discrete(2)
            else:
                space = spaces.Box(-np.inf, np.inf, shape=(2,) if spec.kind == "vec" else (1,), dtype=np.float64)
                setattr(space, "unit", spec.unit)  # noqa: B010 - the input's unit, on its space
            subspaces[spec.name] = space
        subspaces["start"] = spaces.Discrete(len(self.task.actions))
        self.observation_space = spaces.Dict(subspaces)
        self._episode: _Episode | None = None
        self._set: int | None = None  # the problem set (seed) episodes are drawn from
        self._next = 0  # the problem the next reset starts

    # -- gymnasium API ---------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[dict[str, Any], dict[str, Any]]:
        super().reset(seed=seed)
        if seed is not None:
            self._set, self._next = int(seed), 0
        elif self._set is None:
            self._set, self._next = int(self.np_random.integers(0, 2**31 - 1)), 0
        if options and "problem" in options:
            self._next = int(options["problem"])
        problem = self._next
        self._next += 1
        if self._episode is not None:
            self._episode.close()
        self._episode = _episode(self.task, self._set, problem, self.physics, self.render_mode == "rgb_array")
        return self._observation(), {"outcome": None, "success": False, "problem": problem, "seed": self._set}

    def step(self, action: Any) -> tuple[dict[str, Any], float, bool, bool, dict[str, Any]]:
        if self._episode is None:
            raise RuntimeError("reset() first")
        if self._episode.outcome is not None:
            raise RuntimeError("the episode is over: reset() first")
        code = int(action)
        if not 0 <= code < len(self.task.actions):
            raise ValueError(f"action {action!r}: the actions are 0..{len(self.task.actions) - 1}")
        self._episode.act(code)
        outcome = self._episode.outcome
        success = outcome == "success"
        info = {"outcome": outcome, "success": success, "t": self._episode.t}
        terminated = outcome is not None and outcome != "timeout"
        truncated = outcome == "timeout"
        return self._observation(), 1.0 if success else 0.0, terminated, truncated, info

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array" or self._episode is None:
            return None
        return self._episode.frame()

    def close(self) -> None:
        if self._episode is not None:
            self._episode.close()
            self._episode = None

    # -- observations ------------------------------------------------------------------
    def _observation(self) -> dict[str, Any]:
        assert self._episode is not None
        values = self._episode.inputs
        obs: dict[str, Any] = {}
        for spec in self.task.inputs:
            v = values[spec.name]
            if spec.kind == "bool":
                obs[spec.name] = int(bool(v))
            else:
                obs[spec.name] = np.asarray(v, dtype=np.float64).reshape(2 if spec.kind == "vec" else 1)
        obs["start"] = int(self._episode.start)
        return obs


class _Episode:
    """One running episode of a task family: its inputs, start, outcome and picture."""

    inputs: dict[str, Any]
    start: int
    outcome: str | None
    t: float

    def act(self, action: int) -> None:
        raise NotImplementedError

    def frame(self) -> np.ndarray:
        raise NotImplementedError

    def close(self) -> None:
        pass


def _episode(task: Task, seed: int, problem: int, physics: str | None, frames: bool) -> _Episode:
    from ldips.envs.soccer.task import SoccerTask

    if isinstance(task, SoccerTask):
        return _SoccerEpisode(task, seed, problem, physics, frames)
    return _HighwayEpisode(task, seed, problem, frames)


class _SoccerEpisode(_Episode):
    """A soccer problem in the task's own stepper (:class:`ldips.envs.soccer.task.Rollout`)."""

    def __init__(self, task: Any, seed: int, problem: int, physics: str | None, frames: bool) -> None:
        from ldips.envs.soccer.physics import get_physics
        from ldips.envs.soccer.task import OUTCOMES, Rollout

        self.names = OUTCOMES
        problems = _soccer_problems(task, seed, problem + 1).take(slice(problem, problem + 1))
        self.physics = get_physics(physics)
        self.roll = Rollout(task, problems, self.physics, frames=frames)
        self.outcome = None
        self.t = 0.0
        self._observe()

    def _observe(self) -> None:
        roll = self.roll
        if roll.running:
            self.inputs = {k: v[0] for k, v in roll.observe().items()}
            self.start = int(roll.start[0])
        self.t = roll.t
        if roll.film is not None and len(roll.film) > 1:
            del roll.film[:-1]  # only the latest state is drawn

    def act(self, action: int) -> None:
        roll = self.roll
        ended = roll.act(np.array([action], dtype=np.int64))
        self.start = action
        if len(ended):
            self.outcome = self.names[int(roll.outcome[0])]
        elif not roll.running:  # the time limit passed with the ball in play
            self.outcome = self.names[int(roll.finish().outcome[0])]
        self._observe()

    def frame(self) -> np.ndarray:
        from ldips.envs.gym.draw import soccer_frame

        film = self.roll.film
        state = film[-1] if film else None
        world = self.roll.world
        if state is None or (self.outcome is None and len(self.roll.rows)):
            state = {"p_r": world.p_r.copy(), "th_r": world.th_r.copy(), "p_b": world.p_b.copy(),
                     "action": np.array([self.start])}
        return soccer_frame(state, self.physics, self.roll.task.goal)


_PROBLEM_SETS: dict[tuple[type, int], Any] = {}


def _soccer_problems(task: Any, seed: int, at_least: int) -> Any:
    """The first ``at_least`` problems of ``seed`` or more (drawn in doubling blocks, kept)."""
    key = (type(task), seed)
    have = _PROBLEM_SETS.get(key)
    if have is None or len(have) < at_least:
        size = max(at_least, 2 * len(have) if have is not None else 64)
        if len(_PROBLEM_SETS) > 8:
            _PROBLEM_SETS.clear()
        _PROBLEM_SETS[key] = have = task.problems(size, seed)
    return have


class _HighwayEpisode(_Episode):
    """A passer problem: highway-env's simulation under the task's skills."""

    def __init__(self, task: Any, seed: int, problem: int, frames: bool) -> None:
        import os

        from ldips.envs.highway.scenario import INPUT_NAMES, problem_seed
        from ldips.envs.highway.task import INITIAL_SKILL, inputs_from_rows

        if frames and os.environ.get("SDL_VIDEODRIVER", "dummy") == "dummy":
            os.environ["SDL_VIDEODRIVER"] = "offscreen"  # highway-env draws black frames with "dummy"
        from ldips.envs.highway.sim import PasserEnv

        self.task = task
        self.names = INPUT_NAMES
        self._rows = inputs_from_rows
        self.env = PasserEnv(task.scenario, render_mode="rgb_array" if frames else None)
        obs, _ = self.env.reset(seed=problem_seed(seed, problem))
        self.start = INITIAL_SKILL
        self.outcome = None
        self.t = 0.0
        self._set(obs)

    def _set(self, obs: np.ndarray) -> None:
        self.inputs = {k: v[0] for k, v in self._rows(np.asarray(obs)[None, :]).items()}

    def act(self, action: int) -> None:
        from ldips.envs.highway.task import _meta_action

        obs, _, terminated, truncated, info = self.env.step(_meta_action(self.env, action, self.task.skills))
        self.start = action
        self.t = float(self.env.time)
        self._set(obs)
        if terminated or truncated:
            self.outcome = str(info["outcome"])

    def frame(self) -> np.ndarray:
        return np.asarray(self.env.render(), dtype=np.uint8)

    def close(self) -> None:
        self.env.close()
