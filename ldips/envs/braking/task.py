"""The braking task: a car on a straight road, a stop line ahead (``--env braking``).

Stage: task runner. Takes a batch policy, an episode count and a seed; draws
that many problems (stop line, speed limit, braking deceleration, initial
speed), simulates them in lock-step with numpy and returns outcome counts or
the recorded decisions.

The car accelerates at :data:`ACCEL_MPS2` (``Accelerate``), holds its speed
(``Cruise``) or brakes at the problem's ``decMax`` (``Brake``), decided every
:data:`DT_S`. An episode ends when the car comes to a halt (success: halted
before the line and at most :data:`WINDOW_M` short of it; ``short``: further
back; ``overshoot``: past the line) or passes the line by :data:`PAST_M`
(``overshoot``), or after :data:`TIME_LIMIT_S` (``timeout``).

The right moment to brake is a depth-4 quantity: braking at ``decMax`` stops
the car within ``sq(vel) / (2 decMax)``, so the reference brakes once
``(target - pos) * decMax / sq(vel)`` falls below a constant a little above
1/2. Two inputs are distractors (``clock``, ``lat``).

:class:`Demonstrator` is a stochastic demonstrator of that rule: it switches
with a probability that is a logistic function of the same quantity, so it
brakes a little early or late, as a person does. Its random draws are a pure
function of the problem (its stop line, limit and deceleration), the step
and the demonstrator's seed, so recordings do not depend on batching or workers.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from ldips.envs.base import Batch, BatchPolicy, InputSpec, Job, Task, Trajectories, begin_batch

DT_S = 0.05  # [s] between decisions
ACCEL_MPS2 = 2.5  # [m/s^2] Accelerate
TIME_LIMIT_S = 60.0
WINDOW_M = 8.0  # [m] a halt at most this far before the line is a success
PAST_M = 5.0  # [m] past the line by this much: the episode ends (overshoot)

#: Problem ranges: stop line [m], speed limit [m/s], braking deceleration [m/s^2],
#: initial speed as a fraction of the limit.
TARGET_M = (40.0, 150.0)
V_MAX_MPS = (8.0, 16.0)
DEC_MAX_MPS2 = (2.0, 5.0)
V0_FRACTION = (0.0, 0.5)

ACTIONS = ("Accelerate", "Cruise", "Brake")
ACCELERATE, CRUISE, BRAKE = range(3)
OUTCOMES = ("success", "short", "overshoot", "timeout")
SUCCESS, SHORT, OVERSHOOT, TIMEOUT = range(4)
OUTCOME_DOCS = {
    "success": f"the car halted before the stop line, at most {WINDOW_M:g} m short of it",
    "short": f"the car halted more than {WINDOW_M:g} m before the line",
    "overshoot": "the car passed the stop line",
    "timeout": f"{TIME_LIMIT_S:g} s passed without a halt",
}
INPUTS = (
    InputSpec("pos", "num", "m", "position along the road"),
    InputSpec("vel", "num", "m/s", "speed"),
    InputSpec("target", "num", "m", "position of the stop line"),
    InputSpec("decMax", "num", "m/s^2", "the deceleration Brake applies"),
    InputSpec("vMax", "num", "m/s", "speed limit"),
    InputSpec("clock", "num", "s", "time since the episode began (a distractor)"),
    InputSpec("lat", "num", "m", "lateral offset in the lane (a distractor)"),
)


@dataclass(frozen=True)
class Problems:
    """Initial conditions, one row per episode."""

    target: np.ndarray  # [m]
    v_max: np.ndarray  # [m/s]
    dec_max: np.ndarray  # [m/s^2]
    v0: np.ndarray  # [m/s]
    sway: np.ndarray  # (n, 2): amplitude [m] and phase [rad] of the lateral distractor

    def __len__(self) -> int:
        return len(self.target)


def problems(episodes: int, seed: int, first: int = 0) -> Problems:
    """Problems ``first .. first + episodes - 1`` of ``seed``: each drawn from its own stream."""
    rows = []
    for i in range(first, first + episodes):
        rng = np.random.default_rng([seed, i])
        v_max = rng.uniform(*V_MAX_MPS)
        rows.append((rng.uniform(*TARGET_M), v_max, rng.uniform(*DEC_MAX_MPS2), v_max * rng.uniform(*V0_FRACTION),
                     rng.uniform(0.0, 0.5), rng.uniform(0.0, 2 * np.pi)))
    a = np.array(rows, dtype=np.float64).reshape(-1, 6)
    return Problems(a[:, 0], a[:, 1], a[:, 2], a[:, 3], a[:, 4:6])


def reference_text() -> str:
    """The reference program (``sketches/braking_ref.asp`` is this text)."""
    return REFERENCE


REFERENCE = """\
# The braking task's reference (ldips run --env braking): brake once the
# remaining distance is close to the stopping distance sq(vel) / (2 decMax).
actions Accelerate, Cruise, Brake
input pos : num m                # position along the road
input vel : num m/s              # speed
input target : num m             # position of the stop line
input decMax : num m/s^2         # the deceleration Brake applies
input vMax : num m/s             # speed limit
input clock : num s              # time since the episode began (a distractor)
input lat : num m                # lateral offset in the lane (a distractor)

if start == Brake || (target - pos) * decMax / sq(vel) < 0.55: Brake
elif start == Cruise || vel > vMax: Cruise
else: Accelerate
"""
#: The reference's braking constant (dimensionless).
BRAKE_RATIO = 0.55


def _mix(x: np.ndarray) -> np.ndarray:
    """SplitMix64's finaliser (uint64 arrays wrap silently)."""
    x = np.asarray(x, dtype=np.uint64)
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


def draws(inputs: Mapping[str, np.ndarray], seed: int, stream: int) -> np.ndarray:
    """Uniform draws in (0, 1), one per row, a pure function of the row's problem
    (its stop line, limit and deceleration bits), its step (from ``clock``), the seed and the stream."""
    key = np.uint64(((seed & 0xFFFFFFFF) << 8) | (stream & 0xFF))
    h = _mix(np.asarray(inputs["target"], dtype=np.float64).view(np.uint64) ^ key)
    h = _mix(h ^ np.asarray(inputs["vMax"], dtype=np.float64).view(np.uint64))
    h = _mix(h ^ np.asarray(inputs["decMax"], dtype=np.float64).view(np.uint64))
    step = np.rint(np.asarray(inputs["clock"], dtype=np.float64) / DT_S).astype(np.int64).astype(np.uint64)
    h = _mix(h ^ (step * np.uint64(0x9E3779B97F4A7C15)))
    return ((h >> np.uint64(11)).astype(np.float64) + 0.5) * 2.0**-53


@dataclass(frozen=True)
class Demonstrator:
    """A person driving the reference rule: picklable, stateless (a :data:`BatchPolicy`).

    Each step in Accelerate or Cruise it brakes with probability
    ``sigmoid((brake_ratio - r) / brake_spread)``, ``r = (target - pos) * decMax / vel^2``,
    so it brakes within a few hundredths of ``brake_ratio`` either side; in
    Accelerate it settles into Cruise with probability
    ``sigmoid((vel - vMax) / cruise_spread_mps)``. Brake and Cruise are kept
    as the reference keeps them. ``brake_spread = 0`` (and
    ``cruise_spread_mps = 0``) is the reference itself.
    """

    brake_ratio: float = BRAKE_RATIO
    brake_spread: float = 0.01
    cruise_spread_mps: float = 0.1
    seed: int = 0

    def __call__(self, start: np.ndarray, inputs: Mapping[str, np.ndarray]) -> np.ndarray:
        vel = np.asarray(inputs["vel"], dtype=np.float64)
        with np.errstate(all="ignore"):
            r = (inputs["target"] - inputs["pos"]) * inputs["decMax"] / (vel * vel)
            brake_p = _step_probability(self.brake_ratio - r, self.brake_spread)
            cruise_p = _step_probability(vel - inputs["vMax"], self.cruise_spread_mps)
        brake = np.isfinite(r) & (draws(inputs, self.seed, 1) < brake_p)
        cruise = draws(inputs, self.seed, 2) < cruise_p
        out = np.where(start == CRUISE, CRUISE, np.where(cruise, CRUISE, ACCELERATE))
        out = np.where(brake, BRAKE, out)
        return np.where(start == BRAKE, BRAKE, out).astype(np.int64)


def _step_probability(margin: np.ndarray, spread: float) -> np.ndarray:
    """``sigmoid(margin / spread)``; a step (margin > 0) when ``spread`` is 0."""
    if spread <= 0:
        return np.where(margin > 0, 1.0, 0.0)
    return 1.0 / (1.0 + np.exp(-np.clip(margin / spread, -60.0, 60.0)))


class BrakingTask(Task):
    """Drive to a stop line and halt at most a few metres before it."""

    name = "braking"
    actions = ACTIONS
    inputs = INPUTS
    outcomes = OUTCOMES
    outcome_docs = OUTCOME_DOCS
    standard_episodes = 2000
    standard_seed = 0
    train_seed = 1
    batch_episodes = (200, 2000)
    decision_s = DT_S

    def simulate_batch(self, policy: BatchPolicy, job: Job, lo: int, hi: int) -> Batch:
        probs = problems(hi - lo, job.seed, lo)
        outcome, end_s, rows = simulate(policy, probs, record=job.record)
        traj = None
        if job.record:
            traj = _trajectories(rows, lo)
        return Batch(outcome, end_s, traj)

    def render(self, policy: BatchPolicy, seed: int, path: str, *, physics: str | None = None,
               episode: int = 0) -> None:
        """Problem ``episode`` of ``seed``: speed and the remaining distance over time, with the action shaded."""
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        probs = problems(1, seed, episode)
        outcome, end_s, rows = simulate(policy, probs, record=True)
        t = np.array([r[1] for r in rows])
        nxt = np.array([int(r[3][0]) for r in rows])
        gap = np.array([float(probs.target[0] - r[4]["pos"][0]) for r in rows])
        vel = np.array([float(r[4]["vel"][0]) for r in rows])
        fig, ax = plt.subplots(figsize=(7, 3.5))
        ax.plot(t, gap, label="target - pos [m]")
        ax.plot(t, vel, label="vel [m/s]")
        colours = ("#dde8f7", "#eeeeee", "#f7dddd")
        for k in range(len(t)):
            ax.axvspan(t[k], t[k] + DT_S, color=colours[nxt[k]], lw=0)
        ax.set_xlabel("t [s]")
        ax.set_title(f"braking  seed {seed}  episode {episode}  {OUTCOMES[int(outcome[0])]} at {end_s[0]:.1f} s")
        ax.legend(loc="upper right")
        fig.tight_layout()
        fig.savefig(path, format="png")
        plt.close(fig)


Row = tuple[np.ndarray, float, np.ndarray, np.ndarray, dict[str, np.ndarray]]


def simulate(policy: BatchPolicy, probs: Problems, *, record: bool = False) -> tuple[np.ndarray, np.ndarray, list[Row]]:
    """Outcome code (n,) and end time (n,) [s] of each problem, and the decisions
    (batch-local episode, t, start, next, inputs) when ``record``."""
    n = len(probs)
    step_policy = begin_batch(policy, n)
    pos = np.zeros(n)
    vel = probs.v0.copy()
    action = np.full(n, ACCELERATE, dtype=np.int64)
    outcome = np.full(n, TIMEOUT, dtype=np.int64)
    end_s = np.full(n, TIME_LIMIT_S)
    alive = np.ones(n, dtype=bool)
    rows: list[Row] = []
    steps = int(round(TIME_LIMIT_S / DT_S))
    for k in range(steps):
        ids = np.flatnonzero(alive)
        if ids.size == 0:
            break
        t = k * DT_S
        amp, phase = probs.sway[ids, 0], probs.sway[ids, 1]
        inputs = {
            "pos": pos[ids].copy(), "vel": vel[ids].copy(), "target": probs.target[ids].copy(),
            "decMax": probs.dec_max[ids].copy(), "vMax": probs.v_max[ids].copy(), "clock": np.full(ids.size, t),
            "lat": amp * np.sin(0.4 * t + phase),
        }
        start = action[ids]
        nxt = np.asarray(step_policy(start, inputs, ids), dtype=np.int64)
        if record:
            rows.append((ids, t, start.copy(), nxt.copy(), inputs))
        acc = np.select([nxt == ACCELERATE, nxt == BRAKE], [ACCEL_MPS2, -probs.dec_max[ids]], 0.0)
        v_new = np.maximum(vel[ids] + acc * DT_S, 0.0)
        pos[ids] += 0.5 * (vel[ids] + v_new) * DT_S
        vel[ids] = v_new
        action[ids] = nxt
        gap = probs.target[ids] - pos[ids]
        halted = (v_new <= 0.0) & (nxt == BRAKE)
        past = gap < -PAST_M
        done = halted | past
        code = np.where(past | (gap < 0), OVERSHOOT, np.where(gap > WINDOW_M, SHORT, SUCCESS))
        outcome[ids[done]] = code[done]
        end_s[ids[done]] = t + DT_S
        alive[ids[done]] = False
    return outcome, end_s, rows


def _trajectories(rows: list[Row], first: int) -> Trajectories:
    episode = np.concatenate([r[0] for r in rows]) + first
    t = np.concatenate([np.full(len(r[0]), r[1]) for r in rows])
    start = np.concatenate([r[2] for r in rows])
    nxt = np.concatenate([r[3] for r in rows])
    inputs = {spec.name: np.concatenate([r[4][spec.name] for r in rows]) for spec in INPUTS}
    order = np.argsort(episode, kind="stable")
    return Trajectories(episode[order], t[order], start[order], nxt[order], {k: v[order] for k, v in inputs.items()})
