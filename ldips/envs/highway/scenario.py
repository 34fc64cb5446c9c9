"""The driving-passer problem distribution: configuration, inputs, sampling.

Stage: task definition (pure data, numpy only; highway-env is not imported
here, so ``ldips`` can print the task's header without the simulator).

Takes: a :class:`ScenarioConfig` and a ``numpy.random.Generator``.
Returns: a :class:`Scenario` -- the initial state of one episode -- from
:func:`sample_scenario`, which ``highway_sim.PasserEnv`` places on a
highway-env road.

Geometry: two straight lanes along +x, numbered from the left as highway-env
does. Lane 0 (y = 0) is the passing lane, lane 1 (y = 4 m) the ego's home
lane. The ego starts in its home lane behind a platoon of one to three slow
cars; the passing lane carries same-direction traffic (one-way) or oncoming
traffic (two-way).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: Lane indices (highway-env numbers lanes from the left).
PASS_LANE = 0
HOME_LANE = 1

CAR_LENGTH_M = 5.0  # highway-env's Vehicle.LENGTH, every vehicle here
TOP_SPEED_MPS = 40.0  # highway-env's Vehicle.MAX_SPEED

#: "No car": a phantom at the sense range that can never be hit. Ahead it
#: drives at highway-env's top speed (it pulls away), behind it stands still
#: (it never closes in), so gap / closing-speed features stay finite and
#: read "safe".
NO_CAR_FRONT_SPEED_MPS = TOP_SPEED_MPS
NO_CAR_REAR_SPEED_MPS = 0.0


@dataclass(frozen=True, slots=True)
class ScenarioConfig:
    """Everything that defines the passing problem distribution.

    Lengths in m, speeds in m/s, times in s. Ranges are ``(low, high)`` of a
    uniform draw; counts are inclusive integer ranges.
    """

    two_way: bool = False
    sim_hz: int = 10  # integration step 0.1 s; the fastest controller time constant is 0.2 s
    policy_hz: int = 5  # one skill choice (and one meta-action) every 0.2 s
    time_limit_s: float = 40.0
    road_length_m: float = 3000.0  # never reached: 40 s at 40 m/s from x = 300 m is 1,900 m
    lane_width_m: float = 4.0
    sense_range_m: float = 400.0  # bumper gap beyond which a car is not seen
    # The ego's cruise-control set points (highway-env MDPVehicle target speeds).
    # 5 m/s apart, as highway-env's default: SLOWER lowers the set point one step below
    # the *current* speed, so the spacing bounds how hard a skill can brake (~8 m/s^2).
    ego_speed_grid_mps: tuple[float, float, int] = (10.0, 35.0, 6)
    ego_x0_m: float = 300.0
    # The slow platoon in the home lane, ahead of the ego.
    slow_count_weights: tuple[float, ...] = (0.5, 0.3, 0.2)  # P(1 car), P(2), P(3)
    slow_speed_mps: tuple[float, float] = (18.0, 23.0)
    first_gap_m: tuple[float, float] = (15.0, 40.0)  # ego front bumper to the first slow car
    platoon_gap_m: tuple[float, float] = (20.0, 45.0)  # between slow cars, bumper to bumper
    # One-way: same-direction traffic in the passing lane.
    pass_count: tuple[int, int] = (3, 7)
    pass_window_m: tuple[float, float] = (-300.0, 250.0)  # spawn x relative to the ego
    pass_min_spacing_m: float = 25.0  # centre to centre
    pass_speed_mps: tuple[float, float] = (24.0, 34.0)
    # Often a passing-lane car is just overtaking the ego when the episode begins:
    # pulling out at once would hit it.
    beside_probability: float = 0.6
    beside_offset_m: tuple[float, float] = (-12.0, 4.0)  # its x relative to the ego, centres
    beside_speedup_mps: tuple[float, float] = (3.0, 9.0)  # its speed minus the ego's
    # Two-way: oncoming traffic in the passing lane.
    oncoming_count: tuple[int, int] = (4, 7)
    oncoming_window_m: tuple[float, float] = (100.0, 1500.0)  # spawn x relative to the ego
    oncoming_min_spacing_m: float = 100.0
    oncoming_speed_mps: tuple[float, float] = (18.0, 26.0)
    # What counts as a completed pass.
    pass_margin_m: float = 10.0  # ego rear bumper ahead of every slow car's front bumper
    settled_lat_m: float = 0.5  # |lateral offset| from the home-lane centre that counts as back


ONE_WAY = ScenarioConfig()
TWO_WAY = ScenarioConfig(two_way=True)

#: Inputs in observation order: name -> (kind, unit, doc). The single source
#: of the task's header (``sketches/passer.asp`` is checked against it).
INPUT_DECLS: dict[str, tuple[str, str, str]] = {
    "v_ego": ("num", "m/s", "ego speed"),
    "gap_front": ("num", "m", "bumper gap to the car ahead in the ego's lane"),
    "v_front": ("num", "m/s", "its speed along the road (<0 oncoming)"),
    "gap_rear": ("num", "m", "bumper gap to the car behind in the ego's lane"),
    "v_rear": ("num", "m/s", "its speed"),
    "gap_adj_front": ("num", "m", "the same, ahead in the other lane (<0: alongside)"),
    "v_adj_front": ("num", "m/s", "its speed"),
    "gap_adj_rear": ("num", "m", "the same, behind in the other lane"),
    "v_adj_rear": ("num", "m/s", "its speed"),
    "lat": ("num", "m", "offset from the home-lane centre, + towards the passing lane"),
    "left": ("bool", "", "the ego is in the passing lane"),
}
INPUT_NAMES: tuple[str, ...] = tuple(INPUT_DECLS)

OUTCOMES: tuple[str, ...] = ("success", "crash", "timeout")
#: What each outcome means (``ldips envs``, ``ldips run --describe``, docs/highway.md).
OUTCOME_DOCS = {
    "success": "a completed pass: the ego is settled in its home lane with its rear bumper at least 10 m "
               "ahead of every slow car's front bumper, without a crash",
    "crash": "the ego collided with a car (highway-env's collision check)",
    "timeout": "40 s passed without a completed pass or a crash",
}

#: highway-env's DiscreteMetaAction codes (ACTIONS_ALL).
LANE_LEFT, IDLE, LANE_RIGHT, FASTER, SLOWER = 0, 1, 2, 3, 4
META_ACTION_NAMES: tuple[str, ...] = ("LANE_LEFT", "IDLE", "LANE_RIGHT", "FASTER", "SLOWER")


@dataclass(frozen=True, slots=True)
class CarSpec:
    """One non-ego vehicle at reset: lane, x [m], speed [m/s], role."""

    lane: int
    x_m: float
    speed_mps: float
    oncoming: bool = False
    slow: bool = False


@dataclass(frozen=True, slots=True)
class Scenario:
    """The initial state of one episode."""

    ego_x_m: float
    ego_speed_mps: float
    cars: tuple[CarSpec, ...]


def sample_scenario(config: ScenarioConfig, rng: np.random.Generator) -> Scenario:
    """Draw one problem: the slow platoon, the ego behind it, passing-lane traffic."""
    weights = np.asarray(config.slow_count_weights, dtype=float)
    n_slow = 1 + int(rng.choice(len(weights), p=weights / weights.sum()))
    v_slow = float(rng.uniform(*config.slow_speed_mps))
    ego_x = config.ego_x0_m
    cars: list[CarSpec] = []
    x = ego_x + CAR_LENGTH_M + float(rng.uniform(*config.first_gap_m))
    for k in range(n_slow):
        if k:
            x += CAR_LENGTH_M + float(rng.uniform(*config.platoon_gap_m))
        cars.append(CarSpec(HOME_LANE, x, v_slow, slow=True))
    # The ego arrives a little faster than the platoon, like a driver who has just caught up.
    ego_speed = v_slow + float(rng.uniform(0.0, 3.0))

    if config.two_way:
        lo, hi = config.oncoming_count
        xs = _spread(rng, int(rng.integers(lo, hi + 1)), config.oncoming_window_m,
                     config.oncoming_min_spacing_m)
        for dx in xs:
            v = float(rng.uniform(*config.oncoming_speed_mps))
            cars.append(CarSpec(PASS_LANE, ego_x + dx, v, oncoming=True))
    else:
        lo, hi = config.pass_count
        xs = _spread(rng, int(rng.integers(lo, hi + 1)), config.pass_window_m,
                     config.pass_min_spacing_m)
        speeds = rng.uniform(*config.pass_speed_mps, size=len(xs))
        beside = rng.random() < config.beside_probability
        beside_dx = float(rng.uniform(*config.beside_offset_m))
        beside_v = ego_speed + float(rng.uniform(*config.beside_speedup_mps))
        if beside:
            cars.append(CarSpec(PASS_LANE, ego_x + beside_dx, beside_v))
        for dx, v in zip(xs, speeds):
            if beside and abs(dx - beside_dx) < config.pass_min_spacing_m:
                continue  # keep the stream's spacing around the car beside the ego
            cars.append(CarSpec(PASS_LANE, ego_x + dx, float(v)))
    return Scenario(ego_x, ego_speed, tuple(cars))


def _spread(
    rng: np.random.Generator, n: int, window: tuple[float, float], spacing: float
) -> list[float]:
    """n sorted positions in ``window``, at least ``spacing`` apart (uniform order statistics)."""
    low, high = window
    free = high - low - spacing * (n - 1)
    if free < 0:
        raise ValueError("window too short for this many cars")
    u = np.sort(rng.uniform(0.0, free, size=n))
    return [float(low + ui + spacing * i) for i, ui in enumerate(u)]


def problem_seed(seed: int, index: int) -> int:
    """The reset seed of problem ``index`` of the stream ``seed``.

    Child ``index`` of ``SeedSequence(seed)``, so problem i is the same
    whatever the episode count, worker count or batch it runs in.
    """
    child = np.random.SeedSequence(entropy=seed, spawn_key=(index,))
    return int(child.generate_state(1, dtype=np.uint64)[0] >> np.uint64(1))
