"""The merge task (``--env highway-merge``): leave a closing lane for a stream of traffic.

Stage: task definition and runner (the :class:`~ldips.envs.base.Task`
contract). Takes a :data:`~ldips.envs.base.BatchPolicy` over the 20 inputs
of ``sketches/merge_ref.asp``, an episode count and a seed; returns outcome
counts (``success``, ``crash``, ``timeout``), recorded decisions or a GIF of
one episode. numpy only: the simulator (:mod:`ldips.envs.highway.merge_sim`,
highway-env) is imported on the first run.

Two lanes along +x. The ego starts in the left lane (lane 0, y = 0), which a
stopped car-sized obstacle closes a few hundred metres ahead; the right lane
(lane 1, y = 4 m) carries a stream of highway-env IDM cars that keep their
lane, with gaps some of which are large enough to merge into. Actions are
highway-env's meta-actions on the ego: ``LANE_RIGHT, IDLE, FASTER, SLOWER``.

:data:`REFERENCE` (``sketches/merge_ref.asp``) is the generating rule: a
time-to-collision rule that ignores the current action. :class:`Demonstrator`
drives that rule as a person would: perception noise, an optional reaction
delay and stochastic switching near each threshold; its random draws are a
pure function of the state it reads (so of the problem and the step) and its
seed, never of batching or workers.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from ldips.envs.base import Batch, BatchPolicy, InputSpec, Job, Tally, Task, Trajectories, begin_batch
from ldips.envs.highway.scenario import FASTER as META_FASTER
from ldips.envs.highway.scenario import IDLE as META_IDLE
from ldips.envs.highway.scenario import LANE_RIGHT as META_LANE_RIGHT
from ldips.envs.highway.scenario import SLOWER as META_SLOWER
from ldips.envs.highway.scenario import CAR_LENGTH_M, TOP_SPEED_MPS, problem_seed
from ldips.envs.highway.task import EpisodeLog

LEFT_LANE, RIGHT_LANE = 0, 1  # highway-env numbers lanes from the left

#: The task's actions, in code order, and the highway-env meta-action of each.
ACTIONS: tuple[str, ...] = ("LANE_RIGHT", "IDLE", "FASTER", "SLOWER")
LANE_RIGHT, IDLE, FASTER, SLOWER = range(4)
META_ACTION = (META_LANE_RIGHT, META_IDLE, META_FASTER, META_SLOWER)
#: The action every episode starts in (``start`` of the first decision).
INITIAL_ACTION = IDLE

#: "No car": a phantom at the sense range that can never be hit -- ahead it
#: drives at highway-env's top speed, behind it stands still.
NO_CAR_FRONT_SPEED_MPS = TOP_SPEED_MPS
NO_CAR_REAR_SPEED_MPS = 0.0

#: highway-env's IDM constants (``IDMVehicle.DISTANCE_WANTED``, ``TIME_WANTED``), restated
#: so that this module need not import it (``merge_sim`` checks they agree).
IDM_DISTANCE_WANTED_M = 10.0
IDM_TIME_WANTED_S = 1.5


@dataclass(frozen=True, slots=True)
class MergeConfig:
    """The merge problem distribution. Lengths in m, speeds in m/s, times in s;
    ranges are ``(low, high)`` of a uniform draw."""

    sim_hz: int = 10
    policy_hz: int = 5
    time_limit_s: float = 30.0
    road_length_m: float = 3000.0  # never reached
    lane_width_m: float = 4.0
    sense_range_m: float = 300.0  # centre distance along x beyond which a car is not seen
    # The ego's cruise set points (MDPVehicle target speeds): down to a standstill.
    ego_speed_grid_mps: tuple[float, float, int] = (0.0, 30.0, 7)
    ego_x0_m: float = 1000.0  # the stream reaches 800 m behind the ego
    ego_speed_mps: tuple[float, float] = (10.0, 23.0)
    closure_m: tuple[float, float] = (250.0, 500.0)  # the closure's centre ahead of the ego's
    # The stream: one speed per problem; centre-to-centre spacings either tight (a
    # factor of the IDM's desired gap at that speed: no room for the rule to merge) or
    # open. It reaches past the closure, and far enough behind that it passes the
    # closure for the whole episode. Often one car is beside the ego.
    stream_speed_mps: tuple[float, float] = (12.0, 20.0)
    open_probability: float = 0.55
    tight_spacing: tuple[float, float] = (1.2, 1.6)  # x the IDM's desired gap (>= 1.2: cruise speeds < 40 m/s)
    open_spacing_m: tuple[float, float] = (75.0, 140.0)
    stream_margin_m: float = 50.0  # beyond what the time limit needs, behind
    stream_past_closure_m: float = 60.0
    beside_probability: float = 0.6
    beside_offset_m: tuple[float, float] = (-12.0, 6.0)  # that car's centre relative to the ego's
    settled_lat_m: float = 0.5  # |offset| from the right lane's centre line that counts as merged


MERGE = MergeConfig()


@dataclass(frozen=True, slots=True)
class MergeScene:
    """The initial state of one episode: the ego, the closure, the stream (rear to front)."""

    ego_x_m: float
    ego_speed_mps: float
    closure_x_m: float
    stream_speed_mps: float  # every car's, at the start
    car_x_m: tuple[float, ...]


def idm_desired_gap_m(speed_mps: float) -> float:
    """highway-env's IDM desired gap (centre to centre) behind a car at the same speed."""
    return IDM_DISTANCE_WANTED_M + speed_mps * IDM_TIME_WANTED_S


def sample_merge(config: MergeConfig, rng: np.random.Generator) -> MergeScene:
    """Draw one problem from ``rng`` (the environment's, seeded by ``problem_seed``)."""
    ego_x = config.ego_x0_m
    v_stream = float(rng.uniform(*config.stream_speed_mps))
    ego_v = float(rng.uniform(*config.ego_speed_mps))
    closure = ego_x + float(rng.uniform(*config.closure_m))
    tight = idm_desired_gap_m(v_stream)

    def spacing() -> float:
        if rng.random() < config.open_probability:
            return float(rng.uniform(*config.open_spacing_m))
        return tight * float(rng.uniform(*config.tight_spacing))

    beside = rng.random() < config.beside_probability
    anchor = ego_x + float(rng.uniform(*config.beside_offset_m)) if beside else ego_x - spacing() * float(rng.random())
    xs = [anchor]
    while xs[-1] <= closure + config.stream_past_closure_m:
        xs.append(xs[-1] + spacing())
    while xs[0] >= closure - v_stream * config.time_limit_s - config.stream_margin_m:
        xs.insert(0, xs[0] - spacing())
    return MergeScene(ego_x, ego_v, closure, v_stream, tuple(xs))


# ---------------------------------------------------------------------------
# Inputs and outcomes

_CARS = {
    "f": "the nearest car ahead in the ego's lane (the closure counts as a stopped car)",
    "b": "the nearest car behind in the ego's lane",
    "rf": "the nearest car ahead in the lane to the ego's right",
    "rr": "the nearest car behind in the lane to the ego's right",
}


def _input_decls() -> dict[str, tuple[str, str, str]]:
    decls = {
        "x": ("num", "m", "ego position along the road"),
        "y": ("num", "m", "ego lateral position (0 left lane, 4 right lane)"),
        "vx": ("num", "m/s", "ego velocity along the road"),
        "vy": ("num", "m/s", "ego lateral velocity (+ towards the right)"),
    }
    for car, what in _CARS.items():
        decls[f"{car}_x"] = ("num", "m", what)
        decls[f"{car}_y"] = ("num", "m", "its lateral position")
        decls[f"{car}_vx"] = ("num", "m/s", "its velocity along the road")
        decls[f"{car}_vy"] = ("num", "m/s", "its lateral velocity")
    return decls


#: Inputs in observation order: name -> (kind, unit, doc).
INPUT_DECLS: dict[str, tuple[str, str, str]] = _input_decls()
INPUT_NAMES: tuple[str, ...] = tuple(INPUT_DECLS)
INPUT_SPECS: tuple[InputSpec, ...] = tuple(InputSpec(k, kind, unit, doc) for k, (kind, unit, doc) in INPUT_DECLS.items())

OUTCOMES: tuple[str, ...] = ("success", "crash", "timeout")
SUCCESS, CRASH, TIMEOUT = range(3)
OUTCOME_DOCS = {
    "success": f"the ego is settled in the right lane (within {MERGE.settled_lat_m:g} m of its centre line) "
               "without a crash",
    "crash": "the ego collided with a car or the closure (highway-env's collision check)",
    "timeout": f"{MERGE.time_limit_s:g} s passed without a merge or a crash (e.g. stopped at the closure)",
}

# ---------------------------------------------------------------------------
# The generating rule and its demonstrator

#: The rule's gap to the cars ahead of and behind the slot it merges into [m], centre to centre.
MERGE_GAP_M = 32.0
#: Inverse time-to-collision thresholds [1/s]: merge when both cars in the right lane are
#: more than 1 s from contact; speed up while the car ahead is more than 2 s away, hold
#: between 1 and 2 s, brake under 1 s.
MERGE_ITTC = 1.0
FASTER_ITTC = 0.5
IDLE_ITTC = 1.0

REFERENCE = f"""\
# The merge task's generating rule (ldips run --env highway-merge): merge right into a
# gap of more than {MERGE_GAP_M:g} m ahead and behind when neither car there is within 1 s of
# contact; otherwise keep the car (or the closure) ahead more than 1-2 s away.
# Inverse times to collision, (closing speed) / (centre distance) in 1/s, stay right
# when the cars move apart (negative) and read safe for the phantoms of missing cars.
# It does not depend on the current action (start).
actions LANE_RIGHT, IDLE, FASTER, SLOWER
{chr(10).join(spec.asp() for spec in INPUT_SPECS)}

if (rf_x - x > {MERGE_GAP_M:g} && x - rr_x > {MERGE_GAP_M:g}
    && (vx - rf_vx) / (rf_x - x) < {MERGE_ITTC:g} && (rr_vx - vx) / (x - rr_x) < {MERGE_ITTC:g}): LANE_RIGHT
elif (vx - f_vx) / (f_x - x) < {FASTER_ITTC:g}: FASTER
elif (vx - f_vx) / (f_x - x) < {IDLE_ITTC:g}: IDLE
else: SLOWER
"""


def _mix(x: np.ndarray) -> np.ndarray:
    """SplitMix64's finaliser (uint64 arrays wrap silently)."""
    x = (x ^ (x >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    x = (x ^ (x >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    return x ^ (x >> np.uint64(31))


def state_keys(inputs: Mapping[str, np.ndarray], seed: int) -> np.ndarray:
    """One uint64 per row: a hash of the bits of all 20 inputs and ``seed``.

    The state at step k of problem i is a function of the problem and the step
    (and of the decisions before, themselves drawn this way), so draws keyed by it
    do not depend on the batch, the worker or the other episodes.
    """
    n = len(np.asarray(inputs["x"]))
    with np.errstate(over="ignore"):
        h = _mix(np.full(n, np.uint64(seed & 0xFFFFFFFFFFFFFFFF) ^ np.uint64(0x9E3779B97F4A7C15)))
        for name in INPUT_NAMES:
            h = _mix(h ^ np.ascontiguousarray(inputs[name], dtype=np.float64).view(np.uint64))
    return h


def uniforms(keys: np.ndarray, stream: int) -> np.ndarray:
    """Uniform draws in (0, 1), one per key, independent across ``stream`` numbers."""
    with np.errstate(over="ignore"):
        h = _mix(keys ^ (np.uint64(stream + 1) * np.uint64(0xD1B54A32D192ED03)))
    return ((h >> np.uint64(11)).astype(np.float64) + 0.5) * 2.0**-53


def normals(keys: np.ndarray, stream: int) -> np.ndarray:
    """Standard normal draws (Box-Muller over two uniform streams)."""
    u1, u2 = uniforms(keys, 2 * stream), uniforms(keys, 2 * stream + 1)
    return np.sqrt(-2.0 * np.log(u1)) * np.cos(2.0 * np.pi * u2)


def _holds(value: np.ndarray, above: bool, threshold: float, spread: float, u: np.ndarray) -> np.ndarray:
    """``value > threshold`` (``above``) or ``value < threshold``, false where ``value`` is not
    finite (as in the language); with ``spread > 0`` it holds with probability
    ``sigmoid(margin / spread)`` instead, ``margin`` the signed distance to the threshold."""
    finite = np.isfinite(value)
    if spread <= 0:
        with np.errstate(invalid="ignore"):
            return finite & ((value > threshold) if above else (value < threshold))
    with np.errstate(invalid="ignore", over="ignore"):
        margin = (value - threshold) if above else (threshold - value)
        p = 1.0 / (1.0 + np.exp(-np.clip(margin / spread, -60.0, 60.0)))
    return finite & (u < p)


#: Which inputs the perception noise touches: the other cars' positions, and every velocity.
_NOISY_POSITIONS = tuple(f"{c}_{a}" for c in _CARS for a in ("x", "y"))
_NOISY_SPEEDS = ("vx", "vy") + tuple(f"{c}_{a}" for c in _CARS for a in ("vx", "vy"))
_NOISE_STREAM = {name: k for k, name in enumerate(_NOISY_POSITIONS + _NOISY_SPEEDS)}
_SWITCH_STREAM = 100  # + comparison index: the switching draws


@dataclass(frozen=True)
class Demonstrator:
    """A person driving :data:`REFERENCE`: a picklable :class:`~ldips.envs.base.StatefulPolicy`.

    * Perception: it reads every other car's ``x`` and ``y`` with Gaussian noise of
      ``position_std_m`` [m] and every velocity component (its own and the others')
      with ``speed_std_mps`` [m/s]; its own position is exact (its frame of reference).
    * Reaction delay: it decides on what it perceived ``reaction_steps`` decisions ago
      (at 5 Hz, 0.2 s a step; the first decisions of an episode use the first state).
    * Switching: each comparison of the rule holds with probability
      ``sigmoid(margin / spread)``: ``gap_spread_m`` [m] for the two gaps,
      ``ittc_spread_per_s`` [1/s] for the four inverse times to collision.

    Every draw is keyed by the true state of the current decision and ``seed``
    (:func:`state_keys`). With every parameter 0 it is the rule exactly. Called
    without ``alive`` (as a plain batch policy, e.g. on recorded rows) it works only
    with ``reaction_steps == 0``.
    """

    position_std_m: float = 1.0
    speed_std_mps: float = 0.5
    reaction_steps: int = 1
    gap_spread_m: float = 2.0
    ittc_spread_per_s: float = 0.05
    seed: int = 0
    gap_m: float = MERGE_GAP_M
    _memory: dict[str, np.ndarray] = field(default_factory=dict, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if min(self.position_std_m, self.speed_std_mps, self.gap_spread_m, self.ittc_spread_per_s) < 0:
            raise ValueError("the demonstrator's noise parameters must be at least 0")
        if self.reaction_steps < 0:
            raise ValueError("reaction_steps must be at least 0")

    def reset(self, episodes: int) -> None:
        depth = self.reaction_steps + 1
        self._memory.clear()
        self._memory["rows"] = np.zeros((episodes, depth, len(INPUT_NAMES)))
        self._memory["count"] = np.zeros(episodes, dtype=np.int64)

    def perceive(self, inputs: Mapping[str, np.ndarray], keys: np.ndarray) -> dict[str, np.ndarray]:
        """The inputs as it perceives them (noise drawn from ``keys``)."""
        seen = {name: np.asarray(inputs[name], dtype=np.float64) for name in INPUT_NAMES}
        for name, stream in _NOISE_STREAM.items():
            std = self.position_std_m if name in _NOISY_POSITIONS else self.speed_std_mps
            if std > 0:
                seen[name] = seen[name] + std * normals(keys, stream)
        return seen

    def __call__(self, start: np.ndarray, inputs: Mapping[str, np.ndarray],
                 alive: np.ndarray | None = None) -> np.ndarray:
        keys = state_keys(inputs, self.seed)
        seen = self.perceive(inputs, keys)
        if self.reaction_steps:
            if alive is None or "rows" not in self._memory:
                raise ValueError("a demonstrator with a reaction delay needs its episodes' history: "
                                 "run it in the simulator (or set reaction_steps=0)")
            seen = self._delayed(seen, np.asarray(alive, dtype=np.int64))
        return self.decide(seen, keys)

    def _delayed(self, seen: dict[str, np.ndarray], alive: np.ndarray) -> dict[str, np.ndarray]:
        rows, count = self._memory["rows"], self._memory["count"]
        depth = rows.shape[1]
        now = np.column_stack([seen[name] for name in INPUT_NAMES])
        rows[alive, count[alive] % depth] = now
        past = np.maximum(count[alive] - self.reaction_steps, 0) % depth
        count[alive] += 1
        then = rows[alive, past]
        return {name: then[:, k] for k, name in enumerate(INPUT_NAMES)}

    def decide(self, seen: Mapping[str, np.ndarray], keys: np.ndarray) -> np.ndarray:
        """The rule on perceived inputs, each comparison switched stochastically."""
        x, vx = seen["x"], seen["vx"]
        gs, ts = self.gap_spread_m, self.ittc_spread_per_s

        def u(k: int) -> np.ndarray:
            return uniforms(keys, _SWITCH_STREAM + k)

        with np.errstate(divide="ignore", invalid="ignore"):
            ahead, behind = seen["rf_x"] - x, x - seen["rr_x"]
            merge = (_holds(ahead, True, self.gap_m, gs, u(0)) & _holds(behind, True, self.gap_m, gs, u(1))
                     & _holds((vx - seen["rf_vx"]) / ahead, False, MERGE_ITTC, ts, u(2))
                     & _holds((seen["rr_vx"] - vx) / behind, False, MERGE_ITTC, ts, u(3)))
            closing = (vx - seen["f_vx"]) / (seen["f_x"] - x)
        faster = _holds(closing, False, FASTER_ITTC, ts, u(4))
        idle = _holds(closing, False, IDLE_ITTC, ts, u(5))
        return np.select([merge, faster, idle], [LANE_RIGHT, FASTER, IDLE], SLOWER).astype(np.int64)


def rule(gap_m: float = MERGE_GAP_M) -> Demonstrator:
    """:data:`REFERENCE` in numpy: the demonstrator with every noise parameter 0."""
    return Demonstrator(position_std_m=0.0, speed_std_mps=0.0, reaction_steps=0, gap_spread_m=0.0,
                        ittc_spread_per_s=0.0, gap_m=gap_m)


# ---------------------------------------------------------------------------
# Episodes

_ENV_POOL: dict[tuple[MergeConfig, str | None], list] = {}


def _envs(config: MergeConfig, n: int, render_mode: str | None = None) -> list:
    """n reusable environments (construction costs a reset)."""
    from ldips.envs.highway.merge_sim import MergeEnv

    pool = _ENV_POOL.setdefault((config, render_mode), [])
    while len(pool) < n:
        pool.append(MergeEnv(config, render_mode=render_mode))
    return pool[:n]


def inputs_from_rows(rows: np.ndarray) -> dict[str, np.ndarray]:
    """Observation rows (n, 20) -> the BatchPolicy input mapping."""
    rows = np.asarray(rows, dtype=np.float64).reshape(-1, len(INPUT_NAMES))
    return {name: np.ascontiguousarray(rows[:, k]) for k, name in enumerate(INPUT_NAMES)}


def _checked(chosen: np.ndarray, n: int) -> np.ndarray:
    chosen = np.asarray(chosen)
    if chosen.shape != (n,):
        raise ValueError(f"policy returned shape {chosen.shape}, expected ({n},)")
    chosen = chosen.astype(np.int64, copy=False)
    if n and (chosen.min() < 0 or chosen.max() >= len(ACTIONS)):
        raise ValueError(f"policy returned an action code outside 0..{len(ACTIONS) - 1}")
    return chosen


def simulate(config: MergeConfig, policy: BatchPolicy, seeds: Sequence[int], *, record: bool = False,
             envs: list | None = None) -> list[EpisodeLog]:
    """One episode per reset seed, in lock-step (one policy call per decision for all
    unfinished episodes); their logs in seed order."""
    n = len(seeds)
    envs = envs if envs is not None else _envs(config, n)
    obs = np.empty((n, len(INPUT_NAMES)), dtype=np.float64)
    for i, seed in enumerate(seeds):
        obs[i] = envs[i].reset(seed=int(seed))[0]
    start = np.full(n, INITIAL_ACTION, dtype=np.int64)
    logs = [EpisodeLog("", 0.0) for _ in range(n)]
    active = np.arange(n)
    decide = begin_batch(policy, n)
    while active.size:
        chosen = _checked(decide(start[active], inputs_from_rows(obs[active]), active.copy()), active.size)
        still = []
        for j, i in enumerate(active.tolist()):
            env, log, action = envs[i], logs[i], int(chosen[j])
            if record:
                log.t.append(float(env.time))
                log.start.append(int(start[i]))
                log.next.append(action)
                log.rows.append(obs[i].copy())
            start[i] = action
            ob, _, terminated, truncated, info = env.step(META_ACTION[action])
            obs[i] = ob
            if terminated or truncated:
                log.outcome, log.duration_s = info["outcome"], float(env.time)
            else:
                still.append(i)
        active = np.asarray(still, dtype=np.int64)
    return logs


def _trajectories(logs: list[EpisodeLog], first_episode: int) -> Trajectories:
    rows = [r for log in logs for r in log.rows]
    return Trajectories(
        episode=np.array([first_episode + e for e, log in enumerate(logs) for _ in log.t], dtype=np.int64),
        t=np.array([t for log in logs for t in log.t], dtype=np.float64),
        start=np.array([s for log in logs for s in log.start], dtype=np.int64),
        next=np.array([s for log in logs for s in log.next], dtype=np.int64),
        inputs=inputs_from_rows(np.vstack(rows) if rows else np.zeros((0, len(INPUT_NAMES)))),
    )


class MergeTask(Task):
    """Merge from a closing lane into a stream of traffic, without a crash (``--env highway-merge``)."""

    name = "highway-merge"
    actions = ACTIONS
    inputs = INPUT_SPECS
    outcomes = OUTCOMES
    outcome_docs = OUTCOME_DOCS
    standard_episodes = 1000
    standard_seed = 2023
    train_seed = 53
    batch_episodes = (1, 40)
    requires = ("gymnasium", "highway_env")
    scenario: MergeConfig = MERGE
    decision_s = 1.0 / MERGE.policy_hz  # one meta-action per policy period

    def simulate_batch(self, policy: BatchPolicy, job: Job, lo: int, hi: int) -> Batch:
        """Problems lo..hi-1 of the stream ``job.seed``, in lock-step."""
        logs = simulate(self.scenario, policy, [problem_seed(job.seed, i) for i in range(lo, hi)], record=job.record)
        return Batch(
            outcome=np.array([OUTCOMES.index(log.outcome) for log in logs], dtype=np.int64),
            end_s=np.array([log.duration_s for log in logs], dtype=np.float64),
            trajectories=_trajectories(logs, lo) if job.record else None,
        )

    def summarize(self, tally: Tally, job: Job) -> dict[str, object]:
        """``mean_episode_s`` and ``mean_merge_s`` (simulated seconds; None without a merge)."""
        return {"mean_episode_s": tally.mean_end_s() or 0.0, "mean_merge_s": tally.mean_end_s([SUCCESS])}

    def render(self, policy: BatchPolicy, seed: int, path: str, *, physics: str | None = None,
               episode: int = 0) -> None:
        """Draw problem ``episode`` of the stream ``seed`` to ``path``: a .gif, or a .png of the last frame."""
        self.prepare(Job(1, seed, physics))
        if os.environ.get("SDL_VIDEODRIVER", "dummy") == "dummy":  # "dummy" gives black frames
            os.environ["SDL_VIDEODRIVER"] = "offscreen"
        from PIL import Image

        from ldips.envs.highway.merge_sim import MergeEnv
        from ldips.envs.highway.task import _caption

        env = MergeEnv(self.scenario, render_mode="rgb_array")
        try:
            frames: list[np.ndarray] = []
            env.frames = frames
            log = simulate(self.scenario, policy, [problem_seed(seed, episode)], envs=[env])[0]
            env.frames = None
        finally:
            env.close()
        images = [Image.fromarray(np.asarray(f, dtype=np.uint8)) for f in frames]
        _caption(images[-1], f"{self.name} seed {seed} episode {episode}: {log.outcome} after {log.duration_s:.1f} s")
        if str(path).lower().endswith(".png"):
            images[-1].save(path)
            return
        shown = images[::2] + ([images[-1]] if (len(images) - 1) % 2 else [])
        shown = [im.convert("P", palette=Image.Palette.ADAPTIVE, colors=64) for im in shown]
        shown[0].save(path, save_all=True, append_images=shown[1:], duration=int(round(2000 / self.scenario.sim_hz)),
                      loop=0, optimize=False)


__all__ = [
    "ACTIONS",
    "Demonstrator",
    "INPUT_NAMES",
    "INPUT_SPECS",
    "MERGE",
    "MergeConfig",
    "MergeScene",
    "MergeTask",
    "REFERENCE",
    "rule",
    "sample_merge",
    "simulate",
    "state_keys",
]
