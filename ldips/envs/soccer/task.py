"""Robot-soccer tasks: the attacker and the deflector (``--env soccer-*``).

Stage: task runner. Takes a :data:`~ldips.envs.base.BatchPolicy` (usually an
``.asp`` program compiled by ``ldips.api.policy_for_task``), a number of
episodes and a seed; draws that many problems, simulates them all at once with
:mod:`ldips.envs.soccer.physics`, calls the policy once per control step for
every running episode, turns each chosen action into a skill command
(:mod:`ldips.envs.soccer.skills`) and returns outcome counts
(:class:`~ldips.envs.base.RunResult`) or the recorded decisions
(:class:`~ldips.envs.base.Trajectories`).

Problem sets (see ``docs/soccer.md``):

* **Attacker** — the robot starts at rest at the centre spot facing +x; the
  ball starts on one point of a 40 x 30 grid of cell centres over the whole
  field (0.225 m x 0.2 m cells) and rolls in one of 10 directions
  (``k * 36`` degrees) at a speed drawn uniformly from ``ATTACKER_SPEED_MPS``.
  The 12,000 grid-point x direction pairs are visited in an order shuffled by
  the seed, so the first N problems of a seed are a uniform sample of them and
  N = 12,000 covers every pair once (the standard test set, seed 0).
  Success: a goal in the +x goal within 10 s.
* **Deflector** — the robot starts at rest in the attacking half; a team-mate
  (not simulated) passes the ball to it after a 0.3-1.5 s delay, from a
  sampled position 1.5-3.5 m away at 20-80 degrees off the robot-goal line,
  aimed up to 0.5 m to either side of the robot, fast enough to reach it at
  1.5-3.5 m/s. Success: the robot touches the ball and it then enters the
  +x goal, within 7 s. Standard test set: 4,800 problems, seed 0.

Training problems (``ldips demos``) use ``train_seed``: a different seed
stream, so ball speeds and the order of grid points (attacker) or every
sampled quantity (deflector) differ from the test set's.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ldips.envs.soccer import skills as sk
from ldips.envs.base import (
    Batch,
    BatchPolicy,
    Capability,
    InputSpec,
    Job,
    EpisodesDone,
    Tally,
    Task,
    Trajectories,
    begin_batch,
    concat_trajectories,
    even_shares,
)
from ldips.envs.noise import episode_seeds
from ldips.envs.soccer.perception import Seen, make_tracker, observe
from ldips.envs.soccer.physics import (
    GOAL,
    IN_PLAY,
    OWN_GOAL,
    PROFILES,
    Physics,
    World,
    advance,
    ball_status,
    get_physics,
    heading_vec,
    release_ball,
)

if TYPE_CHECKING:
    from ldips.envs.soccer.oracle import Oracle
    from ldips.infra.executor import Executor

#: The skills always plan with this model of the world.
MODEL = PROFILES["default"]

#: Attacker problem grid: cells along x and y, and rolling directions.
GRID_NX, GRID_NY, N_DIRECTIONS = 40, 30, 10
#: Range of the attacker ball's initial speed [m/s].
ATTACKER_SPEED_MPS = (0.2, 1.2)

#: Deflector sampling ranges.
DEFLECT_ROBOT_X_M = (0.5, 3.0)
DEFLECT_ROBOT_Y_M = (-2.0, 2.0)
DEFLECT_ANGLE_RAD = (np.deg2rad(20.0), np.deg2rad(80.0))  # robot->passer vs. robot->goal
DEFLECT_PASS_DIST_M = (1.5, 3.5)
DEFLECT_ARRIVAL_SPEED_MPS = (1.5, 3.5)  # ball speed when it reaches the robot [m/s]
DEFLECT_MISS_M = 0.5  # the pass is aimed up to this far to either side of the robot
DEFLECT_DELAY_S = (0.3, 1.5)

#: Outcome names, in code order (an episode's outcome is an index).
OUTCOMES = ("success", "out", "own_goal", "timeout", "no_touch")
SUCCESS, OUTCOME_OUT, OUTCOME_OWN, TIMEOUT, NO_TOUCH = range(len(OUTCOMES))
#: What each outcome means (``ldips envs``, ``ldips run --describe``, docs/soccer.md).
OUTCOME_DOCS = {
    "success": "the ball entered the +x goal within the time limit (deflector: after the robot touched it)",
    "out": "the ball wholly crossed a side or goal line outside a goal mouth",
    "own_goal": "the ball entered the robot's own goal (the -x goal)",
    "timeout": "the time limit (attacker 10 s, deflector 7 s) passed with the ball still in play",
    "no_touch": "deflector only: the pass rolled into the +x goal without the robot touching it",
}

_COMMON_INPUTS = (
    InputSpec("p_r", "vec", "m", "robot position"),
    InputSpec("v_r", "vec", "m/s", "robot velocity"),
    InputSpec("h_r", "vec", "1", "robot heading (unit vector)"),
    InputSpec("p_b", "vec", "m", "ball position"),
    InputSpec("v_b", "vec", "m/s", "ball velocity"),
    InputSpec("p_g", "vec", "m", "centre of the goal to score in"),
)


@dataclass(frozen=True)
class Problems:
    """Initial conditions of a set of episodes, one row each."""

    p_r: np.ndarray  # (n, 2) robot start [m]
    th_r: np.ndarray  # (n,) robot start heading [rad]
    p_b: np.ndarray  # (n, 2) ball start [m]
    v_b: np.ndarray  # (n, 2) ball velocity once released [m/s]
    release_s: np.ndarray  # (n,) time the ball starts rolling [s] (0: at once)
    cell: np.ndarray  # (n,) attacker grid cell (ix * GRID_NY + iy), -1 otherwise
    # (n,) uint64: every random draw of an episode (perception, kicks, wheel
    # slip) derives from its own seed, drawn from the problem set's seed by
    # episode index, so no result depends on batching. None: episodes 0..n-1 of seed 0.
    noise_seed: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.noise_seed is None:
            object.__setattr__(self, "noise_seed", episode_seeds(0, len(self.p_r)))

    def __len__(self) -> int:
        return len(self.p_r)

    def take(self, rows: np.ndarray | slice) -> Problems:
        return Problems(*(getattr(self, f)[rows] for f in _PROBLEM_FIELDS))


_PROBLEM_FIELDS = ("p_r", "th_r", "p_b", "v_b", "release_s", "cell", "noise_seed")


@dataclass
class _Episodes:
    """What one simulation returns: outcomes, end times and optionally the decisions."""

    outcome: np.ndarray  # (n,) index into OUTCOMES
    end_s: np.ndarray  # (n,) [s]
    rows: list[tuple[np.ndarray, float, np.ndarray, np.ndarray, dict[str, np.ndarray]]] | None = None
    frames: list[dict[str, np.ndarray]] | None = None


Skill = Callable[..., sk.Command]


class SoccerTask(Task):
    """What the attacker and the deflector share: the simulation loop and its batches."""

    outcomes = OUTCOMES
    #: Batches of 1,000-3,000 episodes: each control step's numpy calls cost
    #: the same for 10 rows or 1,000, and past a few thousand rows the arrays
    #: outgrow the CPU caches (measured: 2,000-4,000 per batch are fastest).
    batch_episodes = (1000, 3000)
    skills: tuple[Skill, ...]
    initial_action: int
    time_limit_s: float
    requires_touch: bool
    physics_profiles = tuple(PROFILES)
    decision_s = MODEL.dt_s  # one decision per control step (60 Hz)
    inputs = _COMMON_INPUTS
    outcome_docs = OUTCOME_DOCS
    draws_with = ("matplotlib",)
    capabilities = frozenset({Capability.CORRECTIONS})

    # -- problems -------------------------------------------------------------

    def problem_blocks(self, seed: int) -> Iterator[Problems]:
        """The problems of seed ``seed`` in order, as consecutive blocks without end
        (``noise_seed`` left at zero: :class:`ProblemReader` sets it by index)."""
        raise NotImplementedError

    def problems(self, episodes: int, seed: int) -> Problems:
        """The first ``episodes`` problems of seed ``seed``."""
        return ProblemReader(self, seed).take(0, episodes)

    @property
    def goal(self) -> np.ndarray:
        """Centre of the goal the robot scores in, (2,) [m]."""
        return np.array([MODEL.field_length_m / 2, 0.0])

    # -- Task API ---------------------------------------------------------------

    def simulate_batch(self, policy: BatchPolicy, job: Job, lo: int, hi: int) -> Batch:
        """Problems lo..hi-1 of (job.episodes, job.seed) as one vectorised batch."""
        problems = _problem_reader(self, job.seed).take(lo, hi)
        ep = self.simulate(policy, problems, get_physics(job.physics), record=job.record, first_episode=lo)
        return Batch(ep.outcome, ep.end_s, _trajectories(ep, self.inputs) if job.record else None)

    def summarize(self, tally: Tally, job: Job) -> dict[str, object]:
        goal_s = tally.mean_end_s([SUCCESS])
        return {"physics": get_physics(job.physics).name,
                "mean_goal_time_s": float("nan") if goal_s is None else goal_s}

    def evaluate(
        self,
        policy: BatchPolicy,
        episodes: int,
        seed: int,
        *,
        workers: int = 1,
        executor: Executor | None = None,
        physics: str | None = None,
        progress: EpisodesDone | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Outcome index (n,) and end time (n,) [s] of each of the problems of ``seed``."""
        eps = self.run_episodes(policy, episodes, seed, workers=workers, executor=executor, physics=physics,
                                progress=progress)
        return eps.outcome, eps.end_s

    def render(self, policy: BatchPolicy, seed: int, path: str, *, physics: str | None = None,
               episode: int = 0) -> None:
        """Draw problem ``episode`` of ``seed``: a .gif animation, or the last frame for any other suffix."""
        from ldips.envs.soccer.render import render_episode

        phys = get_physics(physics)
        problem = ProblemReader(self, seed).take(episode, episode + 1)
        ep = self.simulate(policy, problem, phys, frames=True, first_episode=episode)
        assert ep.frames is not None
        title = f"{self.name}  seed {seed}  episode {episode}  {OUTCOMES[int(ep.outcome[0])]} at {ep.end_s[0]:.2f} s"
        render_episode(ep.frames, self.actions, phys, self.goal, path, title=title)

    def record_corrections(
        self,
        policy: BatchPolicy,
        episodes: int,
        seed: int,
        *,
        physics: str | None = None,
        progress: EpisodesDone | None = None,
        oracle: Oracle | None = None,
        workers: int = 1,
        executor: Executor | None = None,
    ) -> Trajectories:
        """Corrections of ``policy``: every state it visits in the first ``episodes`` problems of
        ``seed``, labelled by a look-ahead oracle (default settings unless ``oracle``) in the
        simulator of ``physics`` (:mod:`ldips.envs.soccer.oracle`; ``ldips demos --oracle``).

        Episodes are spread over ``executor`` (else a local pool of
        ``workers``) in contiguous batches: every draw of an episode, its
        look-ahead futures' included, derives from its own seed, so the rows
        are the same however the episodes are batched."""
        from ldips.envs.soccer.oracle import Oracle
        from ldips.infra.executor import LocalExecutor

        job = (self, policy, episodes, seed, get_physics(physics), Oracle() if oracle is None else oracle)
        ex = executor if executor is not None else LocalExecutor(workers)
        # The look-ahead of every state is itself a batch (episodes x actions x
        # futures copies) whose cost per step is mostly fixed: one unit per
        # worker, so that each steps through the episodes once.
        bounds = even_shares(episodes, ex.workers)

        def tick(index: int, _result: Trajectories) -> None:
            if progress is not None:
                lo, hi = bounds[index]
                progress(hi - lo)

        try:
            parts = ex.map(_corrections_unit, bounds, shared=job, on_result=tick)
        finally:
            if executor is None:
                ex.close()
        return concat_trajectories(parts, [spec.name for spec in self.inputs])

    # -- simulation -------------------------------------------------------------

    def inputs_of(self, world: World | Seen) -> dict[str, np.ndarray]:
        """The policy's inputs for every row of ``world`` (fresh arrays)."""
        n = len(world)
        return {
            "p_r": world.p_r.copy(),
            "v_r": world.v_r.copy(),
            "h_r": heading_vec(world.th_r),
            "p_b": world.p_b.copy(),
            "v_b": world.v_b.copy(),
            "p_g": np.broadcast_to(self.goal, (n, 2)).copy(),
        }

    def simulate(
        self,
        policy: BatchPolicy,
        problems: Problems,
        physics: Physics,
        *,
        record: bool = False,
        frames: bool = False,
        progress: EpisodesDone | None = None,
        first_episode: int = 0,
    ) -> _Episodes:
        """Run every problem to its end; the policy is called once per control step.

        The problems are one batch: a :class:`~ldips.envs.base.StatefulPolicy`
        is reset once and told the batch-local ids (``0..len(problems)-1``)
        of the running episodes at every step.
        Finished episodes leave the batch, so later steps are cheaper. With
        ``record`` the decisions are kept (episode numbers start at
        ``first_episode``); with ``frames`` the full state of every step is.
        """
        roll = Rollout(self, problems, physics, record=record, frames=frames, progress=progress,
                       first_episode=first_episode)
        decide = begin_batch(policy, len(problems), problems.noise_seed)
        while roll.running:
            inputs = roll.observe()
            roll.act(np.asarray(decide(roll.start, inputs, roll.rows.copy())))
        return roll.finish()


class Rollout:
    """Problems of one batch, stepped one control period at a time: :meth:`observe`
    the running episodes' inputs, then :meth:`act` on the actions chosen for them.

    :meth:`SoccerTask.simulate` drives it with a batch policy; the gymnasium
    environments (:mod:`ldips.envs.gym`) drive it one decision at a time. Both
    run the same operations in the same order, so an episode is the same.
    """

    def __init__(self, task: SoccerTask, problems: Problems, physics: Physics, *, record: bool = False,
                 frames: bool = False, progress: EpisodesDone | None = None, first_episode: int = 0) -> None:
        n = len(problems)
        self.task, self.problems, self.physics, self.progress = task, problems, physics, progress
        self.first_episode = first_episode
        self.world = World.create(problems.p_r, problems.th_r, problems.p_b, np.zeros((n, 2)), physics,
                                  problems.noise_seed)
        self.rows = np.arange(n)  # problem index of each row still running
        self.start = np.full(n, task.initial_action, dtype=np.int64)
        self.touched_any = np.zeros(n, dtype=bool)
        self.released = problems.release_s <= 0.0
        self.world.v_b[self.released] = problems.v_b[self.released]  # already rolling when the episode starts
        # What the policy and the skills see (None: the true state itself).
        self.eye = make_tracker(self.world, physics)
        self.outcome = np.full(n, TIMEOUT, dtype=np.int64)
        self.end_s = np.full(n, task.time_limit_s)
        self.steps = int(round(task.time_limit_s * physics.control_hz))
        self.goal = np.broadcast_to(task.goal, (n, 2))
        self.log: list[tuple[np.ndarray, float, np.ndarray, np.ndarray, dict[str, np.ndarray]]] | None = \
            [] if record else None
        self.film: list[dict[str, np.ndarray]] | None = [] if frames else None
        self.step = 0
        self._seen: World | Seen | None = None
        self._inputs: dict[str, np.ndarray] | None = None

    @property
    def running(self) -> bool:
        """Some episode still runs and the time limit has not passed."""
        return self.step < self.steps and len(self.rows) > 0

    @property
    def t(self) -> float:
        """The simulated time of the current step [s]."""
        return self.step * self.physics.dt_s

    def observe(self) -> dict[str, np.ndarray]:
        """The policy's inputs of every running episode at this step (the pass released when due)."""
        world, problems, rows = self.world, self.problems, self.rows
        due = ~self.released[rows] & (problems.release_s[rows] <= self.t + 1e-9)
        if due.any():
            release_ball(world, due, problems.v_b[rows[due]], self.physics, kicked=True)
            self.released[rows[due]] = True
        self._seen = world if self.eye is None else observe(self.eye, world, self.physics)
        self._inputs = self.task.inputs_of(self._seen)
        return self._inputs

    def act(self, nxt: np.ndarray) -> np.ndarray:
        """Run the skills of the chosen actions (codes, one per running episode) for one
        control period; the problem indices of the episodes that ended."""
        seen, inputs, task, world, rows = self._seen, self._inputs, self.task, self.world, self.rows
        assert seen is not None and inputs is not None, "observe() first"
        self._seen = self._inputs = None
        n_actions = len(task.actions)
        if nxt.shape != (len(rows),) or not np.issubdtype(nxt.dtype, np.integer):
            raise ValueError(f"policy returned {nxt.dtype} {nxt.shape}, expected int64 ({len(rows)},)")
        if len(nxt) and (nxt.min() < 0 or nxt.max() >= n_actions):
            raise ValueError(f"policy returned an action code outside 0..{n_actions - 1}")
        nxt = nxt.astype(np.int64, copy=False)
        t, physics = self.t, self.physics
        if self.log is not None:
            self.log.append((rows + self.first_episode, t, self.start.copy(), nxt.copy(), inputs))
        if self.film is not None:  # the true state, as drawn
            truth = inputs if self.eye is None else task.inputs_of(world)
            self.film.append({**truth, "th_r": world.th_r.copy(), "action": nxt.copy(), "t": np.array([t])})
        v_cmd = np.zeros((len(rows), 2))
        th_cmd = world.th_r.copy()
        armed = np.zeros(len(rows), dtype=bool)
        goal = self.goal
        for action, skill in enumerate(task.skills):
            sel = np.flatnonzero(nxt == action)
            if len(sel) == 0:
                continue
            cmd = skill(seen.p_r[sel], seen.v_r[sel], seen.th_r[sel], seen.p_b[sel], seen.v_b[sel], goal[: len(sel)], MODEL)
            v_cmd[sel], th_cmd[sel], armed[sel] = cmd.v, cmd.th, cmd.armed
        _, touched = advance(world, v_cmd, th_cmd, armed, physics)
        self.touched_any[rows] |= touched
        status = ball_status(world.p_b, physics)
        done = status != IN_PLAY
        ended = rows[done]
        if done.any():
            st = status[done]
            ok = st == GOAL
            if task.requires_touch:
                ok &= self.touched_any[ended]
            code = np.where(ok, SUCCESS, np.where(st == OWN_GOAL, OUTCOME_OWN, OUTCOME_OUT))
            if task.requires_touch:
                code = np.where((st == GOAL) & ~self.touched_any[ended], NO_TOUCH, code)
            self.outcome[ended] = code
            self.end_s[ended] = t + physics.dt_s
            if self.film is not None:
                self.film.append({**task.inputs_of(world), "th_r": world.th_r.copy(), "action": nxt.copy(),
                                  "t": np.array([t + physics.dt_s])})
            keep = ~done
            world.select(keep)
            if self.eye is not None:
                self.eye.select(keep)
            self.rows, self.start = rows[keep], nxt[keep]
            if self.progress is not None:
                self.progress(int(done.sum()))
        else:
            self.start = nxt
        self.step += 1
        return ended

    def finish(self) -> _Episodes:
        """Outcomes and end times of every problem (the ones still running timed out)."""
        if self.progress is not None and len(self.rows):
            self.progress(len(self.rows))
        return _Episodes(self.outcome, self.end_s, self.log, self.film)


def _trajectories(ep: _Episodes, specs: tuple[InputSpec, ...]) -> Trajectories:
    """The decisions ``simulate(record=True)`` logged step by step, grouped by episode."""
    assert ep.rows is not None
    if not ep.rows:
        return concat_trajectories([], [spec.name for spec in specs])
    episode = np.concatenate([r[0] for r in ep.rows])
    t = np.concatenate([np.full(len(r[0]), r[1]) for r in ep.rows])
    start = np.concatenate([r[2] for r in ep.rows])
    nxt = np.concatenate([r[3] for r in ep.rows])
    inputs = {spec.name: np.concatenate([r[4][spec.name] for r in ep.rows]) for spec in specs}
    # Group rows by episode, in time order within each (a stable sort keeps it).
    order = np.argsort(episode, kind="stable")
    return Trajectories(
        episode=episode[order],
        t=t[order],
        start=start[order],
        next=nxt[order],
        inputs={k: v[order] for k, v in inputs.items()},
    )


class ProblemReader:
    """Problems ``lo .. hi-1`` of one seed, read forward through :meth:`SoccerTask.problem_blocks`.

    Only the blocks that cover the last range asked for are kept, so a run's
    memory does not grow with its episode count; asking for an earlier range
    starts the blocks again (batches come in ascending order, so that is rare).
    """

    def __init__(self, task: SoccerTask, seed: int) -> None:
        self.task, self.seed = task, seed
        self._restart()

    def _restart(self) -> None:
        self._blocks = self.task.problem_blocks(self.seed)
        self._kept: list[Problems] = []
        self._lo = self._hi = 0  # the kept blocks cover problems _lo .. _hi-1

    def _drop_before(self, lo: int) -> None:
        while self._kept and self._lo + len(self._kept[0]) <= lo:
            self._lo += len(self._kept.pop(0))

    def take(self, lo: int, hi: int) -> Problems:
        if lo < self._lo:
            self._restart()
        self._drop_before(lo)
        while self._hi < hi:
            block = next(self._blocks)
            self._kept.append(block)
            self._hi += len(block)
            self._drop_before(lo)
        if not self._kept:  # no rows asked for (lo == hi)
            empty = {f: np.zeros((0, *shape), dtype) for f, (shape, dtype) in zip(_PROBLEM_FIELDS, _EMPTY)}
            return Problems(**empty, noise_seed=np.zeros(0, dtype=np.uint64))
        # Copies (a simulator may write into its batch's arrays; the kept blocks serve later batches).
        fields = {f: np.concatenate([getattr(b, f) for b in self._kept])[lo - self._lo:hi - self._lo]
                  for f in _PROBLEM_FIELDS[:-1]}
        return Problems(**fields, noise_seed=episode_seeds(self.seed, hi - lo, lo))


#: Shape and type of a row of each problem field but the noise seed (an empty set's arrays).
_EMPTY = (((2,), float), ((), float), ((2,), float), ((2,), float), ((), float), ((), np.int64))


@functools.lru_cache(maxsize=2)
def _cached_reader(task_type: type, name: str, seed: int) -> ProblemReader:
    return ProblemReader(task_type(), seed)


def _problem_reader(task: SoccerTask, seed: int) -> ProblemReader:
    """The problems of ``seed`` for the batches of a run, one reader per process (kept for later batches)."""
    return _cached_reader(type(task), task.name, seed)


# ------------------------------------------------------------------ attacker


class AttackerTask(SoccerTask):
    """The attacker: get to a rolling ball and score (``soccer-attacker``)."""

    name = "soccer-attacker"
    capabilities = frozenset({Capability.HEATMAP, Capability.CORRECTIONS})
    actions = ("Goto", "Inter", "Kick")
    skills = (sk.goto, sk.intercept, sk.attack_kick)
    initial_action = 0
    time_limit_s = 10.0
    requires_touch = False
    standard_episodes = GRID_NX * GRID_NY * N_DIRECTIONS  # 12,000
    standard_seed = 0
    train_seed = 1_000_003

    def problem_blocks(self, seed: int) -> Iterator[Problems]:
        """Grid point x direction pairs in a seeded order, speeds drawn from the same seed.

        Each round of the 12,000 pairs is a block: a fresh order, then its
        speeds, so problem i depends on the seed and i alone (the first 12,000
        are the standard test set at seed 0).
        """
        rng = np.random.default_rng(seed)
        total = self.standard_episodes
        while True:
            pair = rng.permutation(total)
            speed = rng.uniform(*ATTACKER_SPEED_MPS, size=total)
            cell, direction = pair // N_DIRECTIONS, pair % N_DIRECTIONS
            ix, iy = cell // GRID_NY, cell % GRID_NY
            x = -MODEL.field_length_m / 2 + (ix + 0.5) * MODEL.field_length_m / GRID_NX
            y = -MODEL.field_width_m / 2 + (iy + 0.5) * MODEL.field_width_m / GRID_NY
            ang = 2 * np.pi * direction / N_DIRECTIONS
            v = np.stack([np.cos(ang), np.sin(ang)], axis=1) * speed[:, None]
            yield Problems(
                p_r=np.zeros((total, 2)),
                th_r=np.zeros(total),
                p_b=np.stack([x, y], axis=1),
                v_b=v,
                release_s=np.zeros(total),
                cell=cell.astype(np.int64),
                noise_seed=np.zeros(total, dtype=np.uint64),
            )

    def heatmap(
        self,
        policy: BatchPolicy,
        path: str,
        *,
        episodes: int | None = None,
        seed: int | None = None,
        workers: int = 1,
        executor: Executor | None = None,
        physics: str | None = None,
        progress: EpisodesDone | None = None,
    ) -> np.ndarray:
        """Success rate over ball start positions (the paper's Figure 5), drawn to ``path``.

        Runs ``episodes`` problems of ``seed`` (default: the standard test set)
        and returns the (GRID_NX, GRID_NY) success rate per grid point (NaN
        where no problem started there).
        """
        from ldips.envs.soccer.render import draw_heatmap

        episodes = self.standard_episodes if episodes is None else episodes
        seed = self.standard_seed if seed is None else seed
        outcome, _ = self.evaluate(policy, episodes, seed, workers=workers, executor=executor, physics=physics,
                                   progress=progress)
        cells = self.problems(episodes, seed).cell
        wins = np.bincount(cells, weights=(outcome == SUCCESS), minlength=GRID_NX * GRID_NY)
        tries = np.bincount(cells, minlength=GRID_NX * GRID_NY)
        with np.errstate(invalid="ignore", divide="ignore"):
            rate = (wins / tries).reshape(GRID_NX, GRID_NY)
        overall = float(np.mean(outcome == SUCCESS)) if episodes else float("nan")
        draw_heatmap(rate, get_physics(physics), path, title=f"{self.name}: success {overall:.1%} over {episodes} episodes")
        return rate


# ----------------------------------------------------------------- deflector


class DeflectorTask(SoccerTask):
    """The deflector: redirect a pass into the goal with one touch (``soccer-deflector``)."""

    name = "soccer-deflector"
    actions = ("Setup", "Wait", "Kick")
    skills = (sk.setup, sk.wait, sk.deflect_kick)
    initial_action = 1
    time_limit_s = 7.0
    requires_touch = True
    standard_episodes = 4800
    standard_seed = 0
    train_seed = 1_000_003

    def problem_blocks(self, seed: int) -> Iterator[Problems]:
        """Robot start, passer position, pass speed, aim error and delay, all drawn from ``seed``.

        Draws whose passer would stand off the field (closer than 0.2 m to a
        line) are rejected. Candidates are drawn in blocks of a fixed size (a
        block is what they leave), so the first N problems of a seed do not
        depend on how many are asked for.
        """
        rng = np.random.default_rng(seed)
        lim = np.array([MODEL.field_length_m / 2 - 0.2, MODEL.field_width_m / 2 - 0.2])
        while True:
            m = 512
            p_r = np.stack([rng.uniform(*DEFLECT_ROBOT_X_M, m), rng.uniform(*DEFLECT_ROBOT_Y_M, m)], axis=1)
            to_goal = self.goal - p_r
            passer_ang = np.arctan2(to_goal[:, 1], to_goal[:, 0]) + rng.choice([-1.0, 1.0], m) * rng.uniform(
                *DEFLECT_ANGLE_RAD, m
            )
            dist = rng.uniform(*DEFLECT_PASS_DIST_M, m)
            passer = p_r + dist[:, None] * np.stack([np.cos(passer_ang), np.sin(passer_ang)], axis=1)
            miss = rng.uniform(-DEFLECT_MISS_M, DEFLECT_MISS_M, m)
            arrival = rng.uniform(*DEFLECT_ARRIVAL_SPEED_MPS, m)
            # Speed at the passer so that the ball still has `arrival` at the robot.
            speed = np.sqrt(arrival**2 + 2.0 * MODEL.ball_decel_mps2 * dist)
            delay = rng.uniform(*DEFLECT_DELAY_S, m)
            ok = np.all(np.abs(passer) <= lim, axis=1)
            p_r, passer, miss, speed, delay = p_r[ok], passer[ok], miss[ok], speed[ok], delay[ok]
            line = sk.unit(p_r - passer)
            aim_pt = p_r + sk.perp(line) * miss[:, None]
            v = sk.unit(aim_pt - passer) * speed[:, None]
            th0 = np.arctan2(passer[:, 1] - p_r[:, 1], passer[:, 0] - p_r[:, 0])
            n = len(p_r)
            yield Problems(p_r=p_r, th_r=th0, p_b=passer, v_b=v, release_s=delay,
                           cell=np.full(n, -1, dtype=np.int64), noise_seed=np.zeros(n, dtype=np.uint64))


# ------------------------------------------------ reference policies in Python


@dataclass(frozen=True)
class AttackerRule:
    """The attacker reference rule (``sketches/attacker_ref.asp``) in numpy.

    Kept as an independent check of the ``.asp`` evaluator and usable
    without the DSL front end.
    """

    kick_keep_m: float = 0.45
    kick_enter_m: float = 0.3
    kick_rel_speed_mps: float = 0.8
    inter_ball_speed_mps: float = 0.8

    def __call__(self, start: np.ndarray, inputs: Mapping[str, np.ndarray]) -> np.ndarray:
        d = np.hypot(*(inputs["p_r"] - inputs["p_b"]).T)
        rel = np.hypot(*(inputs["v_r"] - inputs["v_b"]).T)
        ball_speed = np.hypot(*inputs["v_b"].T)
        kick = ((start == 2) & (d < self.kick_keep_m)) | ((d < self.kick_enter_m) & (rel < self.kick_rel_speed_mps))
        return np.where(kick, 2, np.where(ball_speed > self.inter_ball_speed_mps, 1, 0)).astype(np.int64)


@dataclass(frozen=True)
class DeflectorRule:
    """The deflector reference rule (``sketches/deflector_ref.asp``) in numpy."""

    kick_m: float = 0.6
    moving_mps: float = 0.3

    def __call__(self, start: np.ndarray, inputs: Mapping[str, np.ndarray]) -> np.ndarray:
        d = np.hypot(*(inputs["p_r"] - inputs["p_b"]).T)
        ball_speed = np.hypot(*inputs["v_b"].T)
        moving = ball_speed > self.moving_mps
        kick = (start == 2) | ((d < self.kick_m) & moving)
        return np.where(kick, 2, np.where(moving, 0, 1)).astype(np.int64)


@dataclass(frozen=True)
class Constant:
    """The naive policy that always chooses the same action."""

    action: int

    def __call__(self, start: np.ndarray, inputs: Mapping[str, np.ndarray]) -> np.ndarray:
        return np.full(len(start), self.action, dtype=np.int64)


def _corrections_unit(shared: tuple[SoccerTask, BatchPolicy, int, int, Physics, Oracle],
                      unit: tuple[int, int]) -> Trajectories:
    """Executor work unit: the oracle's corrections of problems ``lo .. hi-1`` (episode numbers kept)."""
    from ldips.envs.soccer.oracle import record_corrections

    task, policy, episodes, seed, physics, oracle = shared
    lo, hi = unit
    problems = _problem_reader(task, seed).take(lo, hi)
    traj = record_corrections(task, policy, hi - lo, seed, physics, oracle, problems=problems)
    return dataclasses.replace(traj, episode=traj.episode + lo)
