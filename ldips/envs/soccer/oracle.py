"""Corrections by look-ahead: label every visited state with the action most likely to succeed.

Stage: demonstrator. Takes a soccer task, a *base* policy (the program being
corrected: the reference, never the repaired program), a number of episodes,
a problem seed, a physics profile and :class:`Oracle` settings; returns
:class:`~ldips.envs.base.Trajectories` in the format of ``task.record``,
ready for ``ldips.data.demos.to_csv`` (``ldips demos --oracle``).

The episodes run as a user correcting a robot would see them: the robot runs
the base policy (``Oracle.follow="base"``, the default), and at every control
step of every episode the oracle labels the state with the action it judges
best. (``follow="label"`` executes the labels instead: demonstrations by the
oracle itself.)

How a state is judged. The oracle copies the whole simulator state (world,
tracker, latency queues) once per action and per *future*. A future replaces
the episode's noise from this step on by fresh, reproducible draws
(:func:`~ldips.envs.noise.branch_seeds`): the oracle knows the world,
not the dice, and every action meets the same futures. In each copy the
action is taken for this one decision (``commit_s`` 0, the default: the
counterfactual of a correction is "do this now", after which the program
goes on, its current action the one taken) or held for ``commit_s``; then
the base policy takes over, for at most ``horizon_s`` or until the episode
ends. The base policy's action keeps
the state unless another action succeeds in at least ``margin`` more
futures, or as often and more than ``tie_s`` sooner on average; among the
better ones the soonest wins, then the lowest action code. So the labels
differ from the base policy only where the look-ahead shows it clearly
wrong, as a user's corrections would. Before a pass is played (deflector)
the base action stands: the simulator knows where the pass will go, nobody
watching the robot could.

The look-ahead uses the true simulator of the profile given (``real`` for
sim-to-real corrections). Its engine, :class:`Batch`, steps episodes exactly
as ``SoccerTask.simulate`` does (tested: same outcomes, same inputs).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ldips.envs import noise
from ldips.envs.base import BatchPolicy, EpisodesDone, StatefulPolicy, Trajectories
from ldips.envs.soccer.task import (
    MODEL,
    NO_TOUCH,
    OUTCOME_OUT,
    OUTCOME_OWN,
    SUCCESS,
    TIMEOUT,
    Problems,
    SoccerTask,
)
from ldips.envs.soccer.perception import Seen, Tracker, make_tracker, observe
from ldips.envs.soccer.physics import GOAL, IN_PLAY, OWN_GOAL, Physics, World, advance, ball_status, release_ball


@dataclass(frozen=True)
class Oracle:
    """How the oracle judges a state (see the module doc)."""

    # 24 futures resolve a difference of 3 (12.5 points of success) between actions; with 8
    # the corrections were too few and too noisy to move the attacker's thresholds (measured:
    # the repaired reference 65.0% in real with 8 futures and margin 2, 70.3% with these).
    futures: int = 24  # noise futures each action is tried in
    # A tried action is held this long [s] (0: for the one decision it is tried at), then the
    # base policy takes over, its current action the tried one; with several durations each
    # action is tried with every one and judged by its best. Holding an action for a second
    # (the earlier default) judged "Kick now and keep kicking for a second" instead of "Kick
    # now": in the deflector that held Kick on balls still far away, and repair followed the
    # labels to a worse program (71.4% -> 58.9% in real).
    commit_s: tuple[float, ...] = (0.0,)
    # 5 s: the reference attacker scores 3.5 s into an episode on average; past 5 s a future
    # mostly ends with the ball out or at rest, whatever this step chose.
    horizon_s: float = 5.0  # look-ahead [s]; a copy not yet successful by then failed
    margin: int = 3  # extra successful futures needed to overrule the base action
    tie_s: float = 0.25  # mean success times closer than this [s] are a tie
    follow: str = "base"  # which actions the recorded episodes execute: "base" or "label"

    def check(self) -> None:
        """ValueError if a setting is out of range."""
        if self.futures < 1 or self.margin < 1 or self.margin > self.futures:
            raise ValueError("oracle: need 1 <= margin <= futures")
        if not self.commit_s or min(self.commit_s) < 0 or self.horizon_s <= 0 or self.tie_s < 0:
            raise ValueError("oracle: need commit_s (one or more) >= 0, horizon_s > 0, tie_s >= 0")
        if self.follow not in ("base", "label"):
            raise ValueError(f"oracle: follow must be 'base' or 'label', not {self.follow!r}")


@dataclass
class Batch:
    """Running episodes of one soccer task, one row each; stepped in place.

    ``ids`` names each row for the caller. Rows are copied with :meth:`take`,
    stepped with :meth:`sense` then :meth:`act`, and leave when their
    episode ends.
    """

    task: SoccerTask
    physics: Physics
    problems: Problems  # one row per batch row (the pass's release time and velocity)
    world: World
    eye: Tracker | None
    start: np.ndarray  # (n,) current action codes
    touched: np.ndarray  # (n,) the robot has touched the ball
    released: np.ndarray  # (n,) the ball has been played
    ids: np.ndarray  # (n,) the caller's name for each row

    @classmethod
    def begin(cls, task: SoccerTask, problems: Problems, physics: Physics) -> Batch:
        """The episodes of ``problems`` at their start, as ``SoccerTask.simulate`` sets them up."""
        n = len(problems)
        world = World.create(problems.p_r, problems.th_r, problems.p_b, np.zeros((n, 2)), physics, problems.noise_seed)
        released = problems.release_s <= 0.0
        world.v_b[released] = problems.v_b[released]
        return cls(
            task, physics, problems, world, make_tracker(world, physics),
            np.full(n, task.initial_action, dtype=np.int64), np.zeros(n, dtype=bool), released, np.arange(n),
        )

    def __len__(self) -> int:
        return len(self.start)

    @property
    def step(self) -> int:
        return self.world.step

    def take(self, rows: np.ndarray) -> Batch:
        """An independent batch of the given rows (repeats allowed)."""
        world = self.world.copy()
        world.select(rows)
        eye = None
        if self.eye is not None:
            eye = self.eye.copy()
            eye.select(rows)
        return Batch(
            self.task, self.physics, self.problems.take(rows), world, eye, self.start[rows].copy(),
            self.touched[rows].copy(), self.released[rows].copy(), self.ids[rows].copy(),
        )

    def sense(self) -> tuple[World | Seen, dict[str, np.ndarray]]:
        """Begin this step: play the passes that are due; what the robot sees, and the policy's inputs."""
        t = self.step * self.physics.dt_s
        due = ~self.released & (self.problems.release_s <= t + 1e-9)
        if due.any():
            release_ball(self.world, due, self.problems.v_b[due], self.physics, kicked=True)
            self.released[due] = True
        seen = self.world if self.eye is None else observe(self.eye, self.world, self.physics)
        return seen, self.task.inputs_of(seen)

    def act(self, seen: World | Seen, nxt: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Finish this step with actions ``nxt`` (n,); the rows that ended leave.

        Returns (ids, outcome codes, end times [s]) of the episodes that
        ended, including those that reached the time limit.
        """
        task, physics, world = self.task, self.physics, self.world
        n = len(self)
        goal = np.broadcast_to(task.goal, (n, 2))
        v_cmd = np.zeros((n, 2))
        th_cmd = world.th_r.copy()
        armed = np.zeros(n, dtype=bool)
        for action, skill in enumerate(task.skills):
            sel = np.flatnonzero(nxt == action)
            if len(sel):
                cmd = skill(seen.p_r[sel], seen.v_r[sel], seen.th_r[sel], seen.p_b[sel], seen.v_b[sel], goal[: len(sel)], MODEL)
                v_cmd[sel], th_cmd[sel], armed[sel] = cmd.v, cmd.th, cmd.armed
        t = self.step * physics.dt_s
        _, touched = advance(world, v_cmd, th_cmd, armed, physics)
        self.touched |= touched
        status = ball_status(world.p_b, physics)
        done = status != IN_PLAY
        ok = status == GOAL
        if task.requires_touch:
            ok &= self.touched
        code = np.where(ok, SUCCESS, np.where(status == OWN_GOAL, OUTCOME_OWN, OUTCOME_OUT))
        if task.requires_touch:
            code = np.where((status == GOAL) & ~self.touched, NO_TOUCH, code)
        end = np.full(n, t + physics.dt_s)
        if self.step >= int(round(task.time_limit_s * physics.control_hz)):  # time is up for the rest
            code = np.where(done, code, TIMEOUT)
            end = np.where(done, end, task.time_limit_s)
            done = np.ones(n, dtype=bool)
        self.start = np.array(nxt, dtype=np.int64)
        finished = (self.ids[done], code[done], end[done])
        if done.any():
            keep = ~done
            self.world.select(keep)
            if self.eye is not None:
                self.eye.select(keep)
            self.problems = self.problems.take(keep)
            self.start, self.touched = self.start[keep], self.touched[keep]
            self.released, self.ids = self.released[keep], self.ids[keep]
        return finished


def record_corrections(
    task: SoccerTask,
    policy: BatchPolicy,
    episodes: int,
    seed: int,
    physics: Physics,
    oracle: Oracle = Oracle(),
    *,
    problems: Problems | None = None,
    progress: EpisodesDone | None = None,
) -> Trajectories:
    """Oracle-labelled trajectories of the first ``episodes`` problems of ``seed`` (see the module doc).

    ``policy`` is the base policy: what the robot runs and what the
    look-ahead falls back to. ``problems`` replaces the problem set;
    ``progress`` is told how many episodes end at each step.
    """
    oracle.check()
    if isinstance(policy, StatefulPolicy):
        # The look-ahead copies episodes mid-way; a policy's memory cannot be copied with them.
        raise ValueError("the oracle corrects programs and other stateless policies, not a policy with memory")
    problems = task.problems(episodes, seed) if problems is None else problems
    hz = physics.control_hz
    commit = np.array([max(1, int(round(c * hz))) for c in oracle.commit_s], dtype=np.int64)
    horizon = max(1, int(round(oracle.horizon_s * hz)))
    main = Batch.begin(task, problems, physics)
    log: list[tuple[np.ndarray, float, np.ndarray, np.ndarray, dict[str, np.ndarray]]] = []
    while len(main):
        t = main.step * physics.dt_s
        seen, inputs = main.sense()
        base = _actions(policy, main.start, inputs, len(task.actions))
        # Before the pass is played (deflector) nobody watching could know where it will go,
        # though the simulator does: the oracle keeps the program's action there.
        label = base.copy()
        judged = np.flatnonzero(main.released)
        if len(judged):
            label[judged] = _judge(main, judged, seen, base[judged], policy, commit, horizon, oracle)
        log.append((main.ids.copy(), t, main.start.copy(), label, inputs))
        ended, _, _ = main.act(seen, base if oracle.follow == "base" else label)
        if progress is not None and len(ended):
            progress(len(ended))
    if not log:
        none = np.zeros(0, dtype=np.int64)
        return Trajectories(none, np.zeros(0), none, none, {s.name: np.zeros((0, 2)) for s in task.inputs})
    episode = np.concatenate([r[0] for r in log])
    order = np.argsort(episode, kind="stable")  # grouped by episode, in time order
    return Trajectories(
        episode=episode[order],
        t=np.concatenate([np.full(len(r[0]), r[1]) for r in log])[order],
        start=np.concatenate([r[2] for r in log])[order],
        next=np.concatenate([r[3] for r in log])[order],
        inputs={s.name: np.concatenate([r[4][s.name] for r in log])[order] for s in task.inputs},
    )


def _actions(policy: BatchPolicy, start: np.ndarray, inputs: dict[str, np.ndarray], n_act: int) -> np.ndarray:
    nxt = np.asarray(policy(start, inputs))
    if nxt.shape != start.shape or not np.issubdtype(nxt.dtype, np.integer):
        raise ValueError(f"policy returned {nxt.dtype} {nxt.shape}, expected int64 {start.shape}")
    if len(nxt) and (nxt.min() < 0 or nxt.max() >= n_act):
        raise ValueError(f"policy returned an action code outside 0..{n_act - 1}")
    return nxt.astype(np.int64)


def _judge(
    main: Batch, judged: np.ndarray, seen: World | Seen, base: np.ndarray, policy: BatchPolicy, commit: np.ndarray, horizon: int, oracle: Oracle
) -> np.ndarray:
    """Labels for rows ``judged`` of ``main`` (sensed this step, not yet acted); ``base``: their base actions."""
    n, n_act, n_c, k = len(judged), len(main.task.actions), len(commit), oracle.futures
    per = n_act * n_c * k
    rows = np.repeat(judged, per)
    trial = main.take(rows)
    # copy c: state c // per, action (c % per) // (n_c k), hold ((c % per) // k) % n_c, future c % k
    trial.ids = np.arange(n * per)
    tried = (trial.ids % per) // (n_c * k)
    hold = commit[((trial.ids % per) // k) % n_c]
    future = trial.ids % k
    for f in range(k):
        sel = future == f
        trial.world.noise_seed[sel] = noise.branch_seeds(trial.world.noise_seed[sel], main.step, f)
    t0 = main.step
    end = np.full(n * per, np.inf)  # success time of each copy; inf: none
    now: World | Seen | None = Seen(seen.p_r[rows], seen.v_r[rows], seen.th_r[rows], seen.p_b[rows], seen.v_b[rows])
    nxt = tried  # the first step was sensed by the main batch (sensing advances the tracker)
    while len(trial) and trial.step < t0 + horizon:
        if now is None:
            now, inputs = trial.sense()
            held = trial.step < t0 + hold[trial.ids]
            nxt = tried[trial.ids]
            if not held.all():
                nxt = np.where(held, nxt, _actions(policy, trial.start, inputs, n_act))
        ids, codes, ends = trial.act(now, nxt)
        won = codes == SUCCESS
        end[ids[won]] = ends[won]
        now = None
    ok = np.isfinite(end).reshape(n, n_act, n_c, k)
    wins_c = ok.sum(axis=3)
    total = np.where(ok, end.reshape(n, n_act, n_c, k), 0.0).sum(axis=3)
    mean_c = np.divide(total, wins_c, out=np.full(wins_c.shape, np.inf), where=wins_c > 0)
    # Each action by its best hold: most successes, then the soonest.
    best = np.lexsort((mean_c, -wins_c), axis=-1)[..., 0] if n_c > 1 else np.zeros((n, n_act), dtype=np.int64)
    wins = np.take_along_axis(wins_c, best[..., None], axis=2)[..., 0]
    mean_end = np.take_along_axis(mean_c, best[..., None], axis=2)[..., 0]
    return choose(wins, mean_end, base, oracle.margin, oracle.tie_s)


def choose(wins: np.ndarray, mean_end: np.ndarray, base: np.ndarray, margin: int, tie_s: float) -> np.ndarray:
    """Labels from success counts (n, a) and mean success times (n, a) [s] of each action.

    The base action stays unless another succeeds in at least ``margin``
    more futures (then the soonest of the most successful), or as often and
    more than ``tie_s`` sooner on average (then the soonest of those); equal
    times go to the lowest action code.
    """
    label = np.array(base, dtype=np.int64)
    for r in range(len(label)):
        b = label[r]
        top = wins[r].max()
        if top - wins[r, b] >= margin:
            cand = np.flatnonzero(wins[r] == top)
        elif wins[r, b] > 0:
            cand = np.flatnonzero((wins[r] >= wins[r, b]) & (mean_end[r] < mean_end[r, b] - tie_s))
        else:
            continue
        if len(cand):
            label[r] = int(cand[np.argmin(mean_end[r, cand])])
    return label
