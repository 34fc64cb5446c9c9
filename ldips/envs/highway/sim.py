"""The driving-passer scenario: a lean gymnasium environment on highway-env.

Stage: simulator. Takes a :class:`ScenarioConfig` and an episode seed
(``env.reset(seed=...)``); returns a gymnasium environment whose action is one
of highway-env's discrete meta-actions (``LANE_LEFT, IDLE, LANE_RIGHT,
FASTER, SLOWER``) and whose observation is the ground-truth state the policy
reads (:data:`INPUT_NAMES`, in SI units; see :func:`sense`).

The road is two straight lanes along +x. Lane 0 (y = 0) is the passing lane
on the left, lane 1 (y = 4 m) the ego's home lane on the right; highway-env
numbers lanes from the left, so ``LANE_LEFT`` moves the ego into lane 0. The
ego starts in its home lane behind a short platoon of slow cars that keep
their lane; the passing lane carries traffic in the ego's direction
(:data:`ONE_WAY`) or oncoming traffic (:data:`TWO_WAY`, a two-way road as in
highway-env's ``two-way-v0``).

Physics and traffic are highway-env's own models: the bicycle kinematics of
``Vehicle``, the cascaded lane/speed controllers of ``MDPVehicle`` (ego) and
the IDM of ``IDMVehicle`` (traffic, lane changes disabled). The stock classes
compute with numpy on 2-vectors (about 1.7 ms per simulation step for seven
vehicles, measured here); the ``_Lean*`` subclasses below re-implement the hot
methods with scalar ``math`` for axis-aligned straight lanes -- same
equations, same order of operations; ``PasserEnv(lean=False)`` builds the
scene from the stock classes and ``tests/envs/test_highway.py`` checks that both
give the same trajectories -- which makes the 4,960-episode test set
affordable.

Importing this module imports highway-env and gymnasium and registers the
environment ids ``ldips/PasserMeta-v0`` and ``ldips/PasserTwoWayMeta-v0`` (this
environment, meta-actions in); ``ldips/Passer-v0`` and ``ldips/PasserTwoWay-v0``
are the task with its skills as actions (:mod:`ldips.envs.gym`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
from gymnasium import spaces

import highway_env  # noqa: F401  (registers highway-env's own ids; imports its envs)
from highway_env.envs.common.abstract import AbstractEnv
from highway_env.envs.common.action import DiscreteMetaAction
from highway_env.envs.common.observation import ObservationType
from highway_env.road.lane import LineType, StraightLane
from highway_env.road.road import Road, RoadNetwork
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.controller import ControlledVehicle, MDPVehicle
from highway_env.vehicle.kinematics import Vehicle

from ldips.envs.highway.scenario import (
    CAR_LENGTH_M,
    HOME_LANE,
    INPUT_NAMES,
    META_ACTION_NAMES,
    NO_CAR_FRONT_SPEED_MPS,
    NO_CAR_REAR_SPEED_MPS,
    ONE_WAY,
    PASS_LANE,
    TOP_SPEED_MPS,
    TWO_WAY,
    Scenario,
    ScenarioConfig,
    sample_scenario,
)

# The scenario module restates two highway-env constants so that it need not import it.
assert CAR_LENGTH_M == Vehicle.LENGTH and TOP_SPEED_MPS == Vehicle.MAX_SPEED
assert tuple(DiscreteMetaAction.ACTIONS_ALL.values()) == META_ACTION_NAMES

# ---------------------------------------------------------------------------
# Lean versions of highway-env's lane, road and vehicles

_TWO_PI = 2.0 * math.pi


def _wrap_to_pi(x: float) -> float:
    return ((x + math.pi) % _TWO_PI) - math.pi


def _clip(x: float, low: float, high: float) -> float:
    return low if x < low else high if x > high else x


class _AxisLane(StraightLane):
    """A ``StraightLane`` along +x or -x, with scalar local coordinates."""

    length: float
    heading: float

    def __init__(self, start, end, **kwargs) -> None:
        super().__init__(start, end, **kwargs)
        if start[1] != end[1]:
            raise ValueError("_AxisLane must be parallel to the x axis")
        self._sign = 1.0 if end[0] > start[0] else -1.0
        self._x0 = float(start[0])
        self._y0 = float(start[1])
        self._half_width = self.width / 2
        self.length = float(self.length)
        self.heading = float(self.heading)

    def local_coordinates(self, position) -> tuple[float, float]:
        # StraightLane: dot(p - start, direction), dot(p - start, direction_lateral),
        # with direction = (sign, 0) and direction_lateral = (0, sign).
        x, y = position.tolist()
        return self._sign * (x - self._x0), self._sign * (y - self._y0)

    def on_lane(self, position, longitudinal=None, lateral=None, margin=0) -> bool:
        if longitudinal is None or lateral is None:
            longitudinal, lateral = self.local_coordinates(position)
        return (
            abs(lateral) <= self._half_width + margin
            and -self.VEHICLE_LENGTH <= longitudinal < self.length + self.VEHICLE_LENGTH
        )

    def distance_with_heading(self, position, heading, heading_weight: float = 1.0):
        if heading is None:
            return self.distance(position)
        s, r = self.local_coordinates(position)
        angle = abs(_wrap_to_pi(heading - self.heading))
        return abs(r) + max(s - self.length, 0) + max(0 - s, 0) + heading_weight * angle


class _LeanNetwork(RoadNetwork):
    def get_closest_lane_index(self, position, heading=None):
        if heading is None:
            return super().get_closest_lane_index(position, heading)
        # _AxisLane.distance_with_heading, inlined over the (two or three) lanes.
        x, y = position.tolist()
        best, best_d = None, math.inf
        for _from, to_dict in self.graph.items():
            for _to, lanes in to_dict.items():
                for _id, lane in enumerate(lanes):
                    sign = lane._sign
                    s, r = sign * (x - lane._x0), sign * (y - lane._y0)
                    d = (
                        abs(r) + max(s - lane.length, 0) + max(0 - s, 0)
                        + abs(_wrap_to_pi(heading - lane.heading))
                    )
                    if d < best_d:  # strict: the first minimum, as np.argmin
                        best, best_d = (_from, _to, _id), d
        return best


class _LeanRoad(Road):
    """``Road`` for single-segment axis lanes (no connected-lane search).

    During :meth:`act` no vehicle moves, so the positions are read once and
    the neighbour searches of all IDM vehicles share them.
    """

    _xy: dict[int, tuple[float, float]] | None = None

    def act(self) -> None:
        self._xy = {id(v): v.position.tolist() for v in self.vehicles}
        try:
            for vehicle in self.vehicles:
                vehicle.act()
        finally:
            self._xy = None

    def neighbour_vehicles(self, vehicle, lane_index=None):
        lane_index = lane_index or vehicle.lane_index
        if not lane_index:
            return None, None
        lane = self.network.get_lane(lane_index)
        xy = self._xy if self._xy is not None else {
            id(v): v.position.tolist() for v in self.vehicles
        }
        sign, x0, y0 = lane._sign, lane._x0, lane._y0
        ex = xy[id(vehicle)][0] if id(vehicle) in xy else float(vehicle.position[0])
        s = sign * (ex - x0)
        reach = lane._half_width + 1  # Road.neighbour_vehicles uses on_lane(margin=1)
        s_lo, s_hi = -lane.VEHICLE_LENGTH, lane.length + lane.VEHICLE_LENGTH
        s_front = s_rear = None
        v_front = v_rear = None
        for v in self.vehicles:
            if v is vehicle:
                continue
            x, y = xy[id(v)]
            s_v, lat_v = sign * (x - x0), sign * (y - y0)
            if not (abs(lat_v) <= reach and s_lo <= s_v < s_hi):
                continue
            if s <= s_v and (s_front is None or s_v <= s_front):
                s_front, v_front = s_v, v
            if s_v < s and (s_rear is None or s_v > s_rear):
                s_rear, v_rear = s_v, v
        return v_front, v_rear

    def step(self, dt: float) -> None:
        vehicles = self.vehicles
        for vehicle in vehicles:
            vehicle.step(dt)
        positions = [v.position.tolist() for v in vehicles]
        for i, a in enumerate(vehicles):
            ax, ay = positions[i]
            reach_a = a.diagonal / 2 + a.speed * dt
            for j in range(i + 1, len(vehicles)):
                b = vehicles[j]
                bx, by = positions[j]
                dx, dy = bx - ax, by - ay
                # RoadObject._is_colliding's own spherical pre-check, done here so that
                # far pairs cost no numpy call; near pairs take the stock polygon test.
                if math.sqrt(dx * dx + dy * dy) > reach_a + b.diagonal / 2:
                    continue
                a.handle_collisions(b, dt)


class _ScalarKinematics(ControlledVehicle):
    """Scalar ``Vehicle.step`` and ``ControlledVehicle.steering_control``.

    A mixin placed before ``MDPVehicle`` / ``IDMVehicle``; deriving from their
    common base ``ControlledVehicle`` (which comes after them in the method
    order, so nothing else changes) tells the type checker what ``self`` has."""

    # set by highway-env's constructors (annotations only: no class attributes)
    speed: float
    heading: float
    impact: np.ndarray | None

    def _kinematic_step(self, dt: float) -> None:
        self.clip_actions()
        delta_f = self.action["steering"]
        beta = math.atan(0.5 * math.tan(delta_f))
        speed, heading = self.speed, self.heading
        position = self.position
        position[0] += speed * math.cos(heading + beta) * dt
        position[1] += speed * math.sin(heading + beta) * dt
        if self.impact is not None:
            self.position += self.impact
            self.crashed = True
            self.impact = None
        self.heading = heading + speed * math.sin(beta) / (self.LENGTH / 2) * dt
        self.speed = speed + self.action["acceleration"] * dt
        self.on_state_update()

    def steering_control(self, target_lane_index) -> float:
        target_lane = self.road.network.get_lane(target_lane_index)
        s, r = target_lane.local_coordinates(self.position)
        future_heading = target_lane.heading_at(s + self.speed * self.TAU_PURSUIT)
        lateral_speed_command = -self.KP_LATERAL * r
        speed_nz = _not_zero(self.speed)
        heading_command = math.asin(_clip(lateral_speed_command / speed_nz, -1.0, 1.0))
        heading_ref = future_heading + _clip(heading_command, -math.pi / 4, math.pi / 4)
        heading_rate_command = self.KP_HEADING * _wrap_to_pi(heading_ref - self.heading)
        slip_angle = math.asin(
            _clip(self.LENGTH / 2 / speed_nz * heading_rate_command, -1.0, 1.0)
        )
        steering = math.atan(2 * math.tan(slip_angle))
        return _clip(steering, -self.MAX_STEERING_ANGLE, self.MAX_STEERING_ANGLE)


def _not_zero(x: float, eps: float = 1e-2) -> float:
    if abs(x) > eps:
        return x
    return eps if x >= 0 else -eps


class LeanEgoVehicle(_ScalarKinematics, MDPVehicle):
    """highway-env's ``MDPVehicle`` (meta-actions over cruise set points), scalar hot path."""

    def act(self, action=None) -> None:
        if action is not None:  # once per decision: the stock meta-action logic
            MDPVehicle.act(self, action)
            return
        self.follow_road()
        Vehicle.act(
            self,
            {
                "steering": self.steering_control(self.target_lane_index),
                "acceleration": self.speed_control(self.target_speed),
            },
        )

    def step(self, dt: float) -> None:
        self._kinematic_step(dt)


class LeanIDMVehicle(_ScalarKinematics, IDMVehicle):
    """highway-env's ``IDMVehicle`` (lane changes disabled here), scalar hot path."""

    def act(self, action=None) -> None:
        if self.crashed:
            return
        self.follow_road()
        if self.enable_lane_change:
            self.change_lane_policy()
        steering = self.steering_control(self.target_lane_index)
        front, rear = self.road.neighbour_vehicles(self, self.lane_index)
        acceleration = self.acceleration(self, front, rear)
        if self.lane_index != self.target_lane_index:
            front, rear = self.road.neighbour_vehicles(self, self.target_lane_index)
            acceleration = min(acceleration, self.acceleration(self, front, rear))
        acceleration = _clip(acceleration, -self.ACC_MAX, self.ACC_MAX)
        Vehicle.act(self, {"steering": steering, "acceleration": acceleration})

    def step(self, dt: float) -> None:
        self.timer += dt
        self._kinematic_step(dt)

    def acceleration(self, ego_vehicle, front_vehicle=None, rear_vehicle=None) -> float:
        if not ego_vehicle or not isinstance(ego_vehicle, Vehicle):
            return 0
        target = getattr(ego_vehicle, "target_speed", 0)
        lane = ego_vehicle.lane
        if lane and lane.speed_limit is not None:
            target = _clip(target, 0, lane.speed_limit)
        acc = self.COMFORT_ACC_MAX * (
            1 - (max(ego_vehicle.speed, 0) / abs(_not_zero(target))) ** self.DELTA
        )
        if front_vehicle:
            d = ego_vehicle.lane_distance_to(front_vehicle)
            acc -= self.COMFORT_ACC_MAX * (
                self.desired_gap(ego_vehicle, front_vehicle) / _not_zero(d)
            ) ** 2
        return acc

    def desired_gap(self, ego_vehicle, front_vehicle=None, projected: bool = True) -> float:
        ab = -self.COMFORT_ACC_MAX * self.COMFORT_ACC_MIN
        if projected:
            ce, se = math.cos(ego_vehicle.heading), math.sin(ego_vehicle.heading)
            cf, sf = math.cos(front_vehicle.heading), math.sin(front_vehicle.heading)
            ve, vf = ego_vehicle.speed, front_vehicle.speed
            dv = (ve * ce - vf * cf) * ce + (ve * se - vf * sf) * se
        else:
            dv = ego_vehicle.speed - front_vehicle.speed
        return (
            self.DISTANCE_WANTED
            + ego_vehicle.speed * self.TIME_WANTED
            + ego_vehicle.speed * dv / (2 * math.sqrt(ab))
        )


# Colours for rendering (RGB): the slow platoon stands out from other traffic.
SLOW_COLOR = (230, 120, 40)
ONCOMING_COLOR = (200, 70, 200)  # highway-env draws other IDM cars light blue


# ---------------------------------------------------------------------------
# The environment


class _GroundTruthObservation(ObservationType):
    """Observation = :func:`sense` as a float vector in :data:`INPUT_NAMES` order."""

    def space(self) -> spaces.Space:
        return spaces.Box(-np.inf, np.inf, shape=(len(INPUT_NAMES),), dtype=np.float64)

    def observe(self) -> np.ndarray:
        # The lane views are kept on the env: the skills read them too.
        self.env.views = lane_views(self.env)
        return sense_vector(self.env, self.env.views)


class PasserEnv(AbstractEnv):
    """Pass a slow platoon and return to the home lane, within the time limit.

    Action: a discrete meta-action (0 LANE_LEFT, 1 IDLE, 2 LANE_RIGHT, 3 FASTER,
    4 SLOWER), applied at ``policy_hz``. Observation: the ground-truth inputs.
    ``terminated`` on success or crash, ``truncated`` at the time limit;
    ``info["outcome"]`` is ``None`` or one of ``highway_scenario.OUTCOMES``. Reward is 1 on
    success and 0 otherwise (the tasks here count outcomes, not returns).
    """

    def __init__(
        self,
        scenario: ScenarioConfig = ONE_WAY,
        render_mode: str | None = None,
        config: dict | None = None,
        lean: bool = True,
    ) -> None:
        self.scenario = scenario
        # lean=False builds the scene from highway-env's stock classes (slow; for checking).
        self.lean = lean
        self.scene: Scenario | None = None
        self.slow_vehicles: list[Vehicle] = []
        self.outcome: str | None = None
        self.frames: list[np.ndarray] | None = None  # set to a list to capture every sim step
        self.views: tuple[LaneView, LaneView] | None = None  # lane_views of the current state
        self.decisions = 0  # steps since reset
        super().__init__(config=config, render_mode=render_mode)

    @classmethod
    def default_config(cls) -> dict:
        config = super().default_config()
        config.update(
            {
                "simulation_frequency": ONE_WAY.sim_hz,
                "policy_frequency": ONE_WAY.policy_hz,
                "screen_width": 900,
                "screen_height": 160,
                "scaling": 4.5,
                "centering_position": [0.3, 0.5],
            }
        )
        return config

    def configure(self, config: dict | None) -> None:
        super().configure(config)
        scenario = getattr(self, "scenario", ONE_WAY)
        # The scenario config is the source of truth for the two frequencies.
        self.config["simulation_frequency"] = scenario.sim_hz
        self.config["policy_frequency"] = scenario.policy_hz

    def define_spaces(self) -> None:
        lo, hi, n = self.scenario.ego_speed_grid_mps
        self.observation_type = _GroundTruthObservation(self)
        self.action_type = DiscreteMetaAction(self, target_speeds=np.linspace(lo, hi, n))
        self.observation_space = self.observation_type.space()
        self.action_space = self.action_type.space()

    # -- scene ---------------------------------------------------------------

    def _reset(self) -> None:
        cfg = self.scenario
        self.scene = sample_scenario(cfg, self.np_random)
        self.outcome = None
        lane_cls, net_cls, road_cls, ego_cls, car_cls = (
            (_AxisLane, _LeanNetwork, _LeanRoad, LeanEgoVehicle, LeanIDMVehicle)
            if self.lean
            else (StraightLane, RoadNetwork, Road, MDPVehicle, IDMVehicle)
        )
        net = net_cls()
        length, w = cfg.road_length_m, cfg.lane_width_m
        limit = Vehicle.MAX_SPEED  # no speed limit below highway-env's top speed
        left_line = LineType.CONTINUOUS_LINE
        net.add_lane(
            "a", "b",
            lane_cls([0, 0], [length, 0], width=w, speed_limit=limit,
                      line_types=(left_line, LineType.STRIPED)),
        )
        net.add_lane(
            "a", "b",
            lane_cls([0, w], [length, w], width=w, speed_limit=limit,
                      line_types=(LineType.NONE, LineType.CONTINUOUS_LINE)),
        )
        if cfg.two_way:
            # The oncoming lane lies on top of the passing lane, as in two-way-v0.
            net.add_lane(
                "b", "a",
                lane_cls([length, 0], [0, 0], width=w, speed_limit=limit,
                          line_types=(LineType.NONE, LineType.NONE)),
            )
        self.road = road_cls(network=net, np_random=self.np_random, record_history=False)
        lo, hi, n = cfg.ego_speed_grid_mps
        scene = self.scene
        ego = ego_cls(
            self.road,
            net.get_lane(("a", "b", HOME_LANE)).position(scene.ego_x_m, 0.0),
            speed=scene.ego_speed_mps,
            target_speeds=np.linspace(lo, hi, n),
        )
        self.road.vehicles.append(ego)
        self.vehicle = ego
        self.slow_vehicles = []
        for car in scene.cars:
            if car.oncoming:
                lane_index = ("b", "a", 0)
                lane = net.get_lane(lane_index)
                s = length - car.x_m
            else:
                lane_index = ("a", "b", car.lane)
                lane = net.get_lane(lane_index)
                s = car.x_m
            v = car_cls(
                self.road,
                lane.position(s, 0.0),
                heading=lane.heading_at(s),
                speed=car.speed_mps,
                target_lane_index=lane_index,
                target_speed=car.speed_mps,
                enable_lane_change=False,
            )
            if car.slow:
                v.color = SLOW_COLOR
                self.slow_vehicles.append(v)
            elif car.oncoming:
                v.color = ONCOMING_COLOR
            self.road.vehicles.append(v)

    # -- stepping ------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        self.decisions = 0
        result = super().reset(seed=seed, options=options)
        self._capture()
        return result

    def step(self, action):
        if self.road is None or self.vehicle is None:
            raise RuntimeError("reset() first")
        self.decisions += 1
        # Counted, not summed: 0.2 s steps would drift from the time limit's grid.
        self.time = self.decisions / self.config["policy_frequency"]
        self._simulate(action)
        self.outcome = self._outcome()
        obs = self.observation_type.observe()
        reward = 1.0 if self.outcome == "success" else 0.0
        terminated = self.outcome in ("success", "crash")
        truncated = self.outcome == "timeout"
        info = {"outcome": self.outcome, "time": self.time}
        if self.render_mode == "human":
            self.render()
        self._capture()
        return obs, reward, terminated, truncated, info

    def _outcome(self) -> str | None:
        ego = self.vehicle
        if ego.crashed:
            return "crash"
        if self.pass_completed():
            return "success"
        if self.time >= self.scenario.time_limit_s - 1e-9:
            return "timeout"
        return None

    def pass_completed(self) -> bool:
        """The ego is settled in its home lane, ahead of every slow car by the margin."""
        ego = self.vehicle
        x, y = ego.position.tolist()
        home_y = HOME_LANE * self.scenario.lane_width_m
        if ego.lane_index[2] != HOME_LANE or abs(y - home_y) > self.scenario.settled_lat_m:
            return False
        lead = max(v.position[0] for v in self.slow_vehicles)
        return x - lead >= CAR_LENGTH_M + self.scenario.pass_margin_m

    def _reward(self, action) -> float:
        return 1.0 if self.outcome == "success" else 0.0

    def _is_terminated(self) -> bool:
        return self.outcome in ("success", "crash")

    def _is_truncated(self) -> bool:
        return self.outcome == "timeout"

    def _info(self, obs, action=None) -> dict:
        return {"outcome": self.outcome, "time": self.time}

    def _automatic_rendering(self) -> None:
        # Intermediate simulation frames (all but the last of a decision period).
        self._capture()

    def _capture(self) -> None:
        # Every simulation frame goes to ``frames`` when set, for smooth GIFs.
        if self.frames is not None and self.render_mode == "rgb_array":
            self.frames.append(self.render())


# ---------------------------------------------------------------------------
# Sensing: ground truth -> inputs


@dataclass(frozen=True, slots=True)
class LaneView:
    """Nearest cars ahead of and behind the ego in one lane (phantoms if none)."""

    gap_front_m: float
    v_front_mps: float
    gap_rear_m: float
    v_rear_mps: float


def lane_views(env: PasserEnv) -> tuple[LaneView, LaneView]:
    """What the ego sees in lane 0 (passing) and lane 1 (home), from ground truth.

    A car is in a lane when its centre is within half a lane width plus 1 m
    of the lane centre (so that a car changing lanes counts in both), as in
    highway-env's ``Road.neighbour_vehicles``. Gaps are bumper to bumper
    along x [m]; a car overlapping the ego lengthwise has a negative gap and
    counts as ahead if its centre is not behind the ego's. Speeds are the
    x component of velocity [m/s], negative for oncoming cars.
    """
    cfg = env.scenario
    ego = env.vehicle
    ex = float(ego.position[0])
    reach = cfg.lane_width_m / 2 + 1.0
    rng_m = cfg.sense_range_m
    best: list[list[float]] = []
    for lane in (0, 1):
        best.append([math.inf, NO_CAR_FRONT_SPEED_MPS, math.inf, NO_CAR_REAR_SPEED_MPS])
    for v in env.road.vehicles:
        if v is ego:
            continue
        x, y = v.position.tolist()
        dx = x - ex
        gap = abs(dx) - CAR_LENGTH_M
        if gap > rng_m:
            continue
        vx = v.speed * math.cos(v.heading)
        for lane in (0, 1):
            if abs(y - lane * cfg.lane_width_m) > reach:
                continue
            row = best[lane]
            if dx >= 0.0:
                if gap < row[0]:
                    row[0], row[1] = gap, vx
            elif gap < row[2]:
                row[2], row[3] = gap, vx
    views = []
    for row in best:
        gf, vf, gr, vr = row
        views.append(
            LaneView(
                rng_m if gf == math.inf else gf,
                vf,
                rng_m if gr == math.inf else gr,
                vr,
            )
        )
    return views[0], views[1]


def sense(env: PasserEnv, views: tuple[LaneView, LaneView] | None = None) -> dict[str, float]:
    """The policy inputs (``INPUT_DECLS``) from the simulator's ground truth.

    ``views`` are ``lane_views(env)`` if already computed for this state.
    """
    ego = env.vehicle
    cfg = env.scenario
    pass_view, home_view = views if views is not None else lane_views(env)
    left = ego.lane_index[2] == PASS_LANE
    cur, adj = (pass_view, home_view) if left else (home_view, pass_view)
    return {
        "v_ego": float(ego.speed),
        "gap_front": cur.gap_front_m,
        "v_front": cur.v_front_mps,
        "gap_rear": cur.gap_rear_m,
        "v_rear": cur.v_rear_mps,
        "gap_adj_front": adj.gap_front_m,
        "v_adj_front": adj.v_front_mps,
        "gap_adj_rear": adj.gap_rear_m,
        "v_adj_rear": adj.v_rear_mps,
        "lat": HOME_LANE * cfg.lane_width_m - float(ego.position[1]),
        "left": float(left),
    }


def sense_vector(env: PasserEnv, views: tuple[LaneView, LaneView] | None = None) -> np.ndarray:
    """:func:`sense` as a float64 vector in ``INPUT_NAMES`` order (``left`` as 0/1)."""
    values = sense(env, views)
    return np.array([values[name] for name in INPUT_NAMES], dtype=np.float64)


# ---------------------------------------------------------------------------
# gymnasium registration

ENV_IDS = {"ldips/PasserMeta-v0": ONE_WAY, "ldips/PasserTwoWayMeta-v0": TWO_WAY}


def register_envs() -> None:
    """Register our ids with gymnasium (idempotent)."""
    for env_id, scenario in ENV_IDS.items():
        if env_id not in gym.registry:
            gym.register(
                id=env_id,
                entry_point="ldips.envs.highway.sim:PasserEnv",
                kwargs={"scenario": scenario},
                max_episode_steps=None,  # the env truncates at its own time limit
            )


register_envs()

__all__ = [
    "ENV_IDS",
    "LaneView",
    "LeanEgoVehicle",
    "LeanIDMVehicle",
    "PasserEnv",
    "lane_views",
    "register_envs",
    "sense",
    "sense_vector",
]
