"""The driving passer tasks: ``--env highway`` and ``--env highway-twoway``.

Stage: task runner (the :class:`~ldips.envs.base.Task` contract). Takes a
:data:`~ldips.envs.base.BatchPolicy` over the inputs of ``sketches/passer.asp``,
an episode count and a seed; returns outcome counts (:class:`RunResult`:
``success``, ``crash``, ``timeout``), recorded decisions
(:class:`Trajectories`) or a GIF of one episode.

Problem ``i`` of the stream ``seed`` is the scenario drawn from
``problem_seed(seed, i)``, whatever the batch or worker it runs in. Episodes
run in lock-step batches: every decision period the policy is called once
for all unfinished episodes of the batch (the vectorised path), each
episode's chosen skill picks a meta-action, and each highway-env simulation
advances one period. ``vectorised=False`` runs episodes one at a time with
single-state policy calls; the two give the same outcomes and decisions.

highway-env and gymnasium are imported on first use, not with this module,
so the task's header is available without the simulator.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from ldips.envs.base import (
    Batch,
    BatchPolicy,
    InputSpec,
    Job,
    Tally,
    Task,
    Trajectories,
    begin_batch,
)
from ldips.envs.highway.scenario import (
    INPUT_DECLS,
    INPUT_NAMES,
    ONE_WAY,
    OUTCOME_DOCS,
    OUTCOMES,
    TWO_WAY,
    ScenarioConfig,
    problem_seed,
)
from ldips.envs.highway.skills import CRUISE, DEFAULT_SKILLS, SKILLS, SkillConfig, skill_action

#: The skill every episode starts in (``start`` of the first decision).
INITIAL_SKILL = CRUISE

INPUT_SPECS: tuple[InputSpec, ...] = tuple(
    InputSpec(name, kind, unit, doc) for name, (kind, unit, doc) in INPUT_DECLS.items()
)

#: Episodes per lock-step batch: large enough that a policy call is cheap per
#: episode, small enough that work spreads evenly over worker processes.
BATCH_SIZE = 40

_BOOL_COLUMNS = tuple(k for k, name in enumerate(INPUT_NAMES) if INPUT_DECLS[name][0] == "bool")


def inputs_from_rows(rows: np.ndarray) -> dict[str, np.ndarray]:
    """Observation rows (n, len(INPUT_NAMES)) -> the BatchPolicy input mapping."""
    rows = np.asarray(rows, dtype=np.float64)
    out: dict[str, np.ndarray] = {}
    for k, name in enumerate(INPUT_NAMES):
        column = np.ascontiguousarray(rows[:, k])
        out[name] = column > 0.5 if k in _BOOL_COLUMNS else column
    return out


def _check_actions(chosen: np.ndarray, n: int) -> np.ndarray:
    chosen = np.asarray(chosen)
    if chosen.shape != (n,):
        raise ValueError(f"policy returned shape {chosen.shape}, expected ({n},)")
    chosen = chosen.astype(np.int64, copy=False)
    if n and (chosen.min() < 0 or chosen.max() >= len(SKILLS)):
        raise ValueError(f"policy returned an action code outside 0..{len(SKILLS) - 1}")
    return chosen


# ---------------------------------------------------------------------------
# Episodes


@dataclass
class EpisodeLog:
    """What one episode did: its outcome and (if recorded) every decision."""

    outcome: str
    duration_s: float
    t: list[float] = field(default_factory=list)
    start: list[int] = field(default_factory=list)
    next: list[int] = field(default_factory=list)
    rows: list[np.ndarray] = field(default_factory=list)


_ENV_POOL: dict[tuple[ScenarioConfig, str | None], list] = {}


def _envs(scenario: ScenarioConfig, n: int, render_mode: str | None = None) -> list:
    """n reusable environments for ``scenario`` (construction costs a reset)."""
    from ldips.envs.highway.sim import PasserEnv

    pool = _ENV_POOL.setdefault((scenario, render_mode), [])
    while len(pool) < n:
        pool.append(PasserEnv(scenario, render_mode=render_mode))
    return pool[:n]


def _meta_action(env, skill: int, skills: SkillConfig) -> int:
    ego = env.vehicle
    return skill_action(
        skill,
        v_ego_mps=float(ego.speed),
        set_point_mps=float(ego.target_speed),
        lane=int(ego.lane_index[2]),
        target_lane=int(ego.target_lane_index[2]),
        views=env.views,
        cfg=skills,
    )


def simulate(
    scenario: ScenarioConfig,
    policy: BatchPolicy,
    seeds: Sequence[int],
    *,
    vectorised: bool = True,
    record: bool = False,
    skills: SkillConfig = DEFAULT_SKILLS,
    envs: list | None = None,
) -> list[EpisodeLog]:
    """Run one episode per reset seed; return their logs in seed order.

    The seeds are one batch: a :class:`~ldips.envs.base.StatefulPolicy` is
    reset once and told the batch-local ids (positions in ``seeds``) of the
    unfinished episodes at every decision.

    ``vectorised``: all episodes step in lock-step, one policy call per
    decision period for all unfinished ones. Otherwise one episode after the
    other, one single-state policy call per decision. ``envs``: environments
    to use (default: a per-process pool).
    """
    if not vectorised:
        logs: list[EpisodeLog] = []
        for seed in seeds:
            logs += simulate(scenario, policy, [seed], vectorised=True, record=record,
                             skills=skills, envs=envs)
        return logs
    n = len(seeds)
    envs = envs if envs is not None else _envs(scenario, n)
    obs = np.empty((n, len(INPUT_NAMES)), dtype=np.float64)
    for i, seed in enumerate(seeds):
        obs[i] = envs[i].reset(seed=int(seed))[0]
    start = np.full(n, INITIAL_SKILL, dtype=np.int64)
    logs_or_none: list[EpisodeLog | None] = [None] * n
    pending = [EpisodeLog("", 0.0) for _ in range(n)] if record else None
    active = np.arange(n)
    decide = begin_batch(policy, n, np.asarray(seeds, dtype=np.uint64))
    while active.size:
        chosen = _check_actions(decide(start[active], inputs_from_rows(obs[active]), active.copy()), active.size)
        still = []
        for j, i in enumerate(active.tolist()):
            env = envs[i]
            skill = int(chosen[j])
            if pending is not None:
                log = pending[i]
                log.t.append(float(env.time))
                log.start.append(int(start[i]))
                log.next.append(skill)
                log.rows.append(obs[i].copy())
            start[i] = skill
            ob, _, terminated, truncated, info = env.step(_meta_action(env, skill, skills))
            obs[i] = ob
            if terminated or truncated:
                done = pending[i] if pending is not None else EpisodeLog("", 0.0)
                done.outcome = info["outcome"]
                done.duration_s = float(env.time)
                logs_or_none[i] = done
            else:
                still.append(i)
        active = np.asarray(still, dtype=np.int64)
    return [log for log in logs_or_none if log is not None]


def _trajectories(logs: list[EpisodeLog], first_episode: int) -> Trajectories:
    """The recorded decisions of consecutive episodes ``first_episode, first_episode+1, ...``."""
    episode = np.concatenate(
        [np.full(len(log.t), first_episode + e, dtype=np.int64) for e, log in enumerate(logs)]
    ) if logs else np.zeros(0, dtype=np.int64)
    rows = (
        np.vstack([np.vstack(log.rows) for log in logs if log.rows])
        if any(log.rows for log in logs)
        else np.zeros((0, len(INPUT_NAMES)))
    )
    return Trajectories(
        episode=episode,
        t=np.array([t for log in logs for t in log.t], dtype=np.float64),
        start=np.array([s for log in logs for s in log.start], dtype=np.int64),
        next=np.array([s for log in logs for s in log.next], dtype=np.int64),
        inputs=inputs_from_rows(rows),
    )


# ---------------------------------------------------------------------------
# Tasks


class PasserTask(Task):
    """Pass a slow platoon on a two-lane one-way road (traffic in the passing lane)."""

    name = "highway"
    actions = SKILLS
    inputs = INPUT_SPECS
    standard_episodes = 4960
    standard_seed = 2020
    train_seed = 51  # a different SeedSequence entropy: problems apart from the test set
    physics_profiles = ("default",)
    outcome_docs = OUTCOME_DOCS
    scenario: ScenarioConfig = ONE_WAY
    decision_s = 1.0 / ONE_WAY.policy_hz  # one skill choice every 0.2 s (both roads)
    skills: SkillConfig = DEFAULT_SKILLS

    outcomes = OUTCOMES
    #: Lock-step batches of up to 40 episodes: large enough that a policy call
    #: is cheap per episode, small enough that work spreads evenly over workers.
    batch_episodes = (1, BATCH_SIZE)
    requires = ("gymnasium", "highway_env")
    run_options = ("vectorised",)

    def simulate_batch(self, policy: BatchPolicy, job: Job, lo: int, hi: int) -> Batch:
        """Problems lo..hi-1 of the stream ``job.seed`` in lock-step (option ``vectorised``,
        default True; False: one episode at a time, single-state policy calls)."""
        seeds = [problem_seed(job.seed, i) for i in range(lo, hi)]
        logs = simulate(self.scenario, policy, seeds, vectorised=job.option("vectorised", True),
                        record=job.record, skills=self.skills)
        code = {name: k for k, name in enumerate(OUTCOMES)}
        return Batch(
            outcome=np.array([code[log.outcome] for log in logs], dtype=np.int64),
            end_s=np.array([log.duration_s for log in logs], dtype=np.float64),
            trajectories=_trajectories(logs, lo) if job.record else None,
        )

    def summarize(self, tally: Tally, job: Job) -> dict[str, object]:
        """``mean_episode_s`` and ``mean_pass_s`` (simulated seconds; None without a pass)."""
        return {"mean_episode_s": tally.mean_end_s() or 0.0, "mean_pass_s": tally.mean_end_s([OUTCOMES.index("success")])}

    def render(
        self, policy: BatchPolicy, seed: int, path: str, *, physics: str | None = None, episode: int = 0
    ) -> None:
        """Draw problem ``episode`` of the stream ``seed`` to ``path``: a .gif, or a .png of the last frame."""
        self.prepare(Job(1, seed, physics))
        # highway-env needs a real (offscreen) SDL driver; "dummy" gives black frames.
        if os.environ.get("SDL_VIDEODRIVER", "dummy") == "dummy":
            os.environ["SDL_VIDEODRIVER"] = "offscreen"
        from PIL import Image

        from ldips.envs.highway.sim import PasserEnv

        env = PasserEnv(self.scenario, render_mode="rgb_array")
        try:
            env.frames = []
            frames = env.frames
            log = simulate(self.scenario, policy, [problem_seed(seed, episode)], envs=[env],
                           skills=self.skills)[0]
            env.frames = None
        finally:
            env.close()
        images = [Image.fromarray(np.asarray(f, dtype=np.uint8)) for f in frames]
        label = f"{self.name} seed {seed} episode {episode}: {log.outcome} after {log.duration_s:.1f} s"
        _caption(images[-1], label)
        if str(path).lower().endswith(".png"):
            images[-1].save(path)
            return
        # Every other simulation frame, played at real time.
        step = 2
        dt_ms = int(round(1000 * step / self.scenario.sim_hz))
        shown = images[::step]
        if shown[-1] is not images[-1]:
            shown.append(images[-1])
        shown = [im.convert("P", palette=Image.Palette.ADAPTIVE, colors=64) for im in shown]
        shown[0].save(path, save_all=True, append_images=shown[1:], duration=dt_ms,
                      loop=0, optimize=False)


def _caption(image, text: str) -> None:
    from PIL import ImageDraw

    ImageDraw.Draw(image).text((6, 4), text, fill=(255, 255, 255))


class TwoWayPasserTask(PasserTask):
    """Pass a slow platoon on a two-lane two-way road: the passing lane carries oncoming traffic."""

    name = "highway-twoway"
    standard_seed = 2021
    train_seed = 52
    scenario = TWO_WAY


__all__ = [
    "BATCH_SIZE",
    "EpisodeLog",
    "INITIAL_SKILL",
    "INPUT_SPECS",
    "PasserTask",
    "TwoWayPasserTask",
    "inputs_from_rows",
    "simulate",
]
