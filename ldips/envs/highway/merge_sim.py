"""The merge scene on highway-env: a closing left lane beside a stream of traffic.

Stage: simulator. Takes a :class:`~ldips.envs.highway.merge.MergeConfig` and
an episode seed (``env.reset(seed=...)``); returns a gymnasium environment
whose action is one of highway-env's discrete meta-actions and whose
observation is the 20 ground-truth inputs of the merge task
(:data:`~ldips.envs.highway.merge.INPUT_NAMES`, SI units; see
:func:`sense_vector`).

Two straight lanes along +x: lane 0 (y = 0) on the left, closed by a stopped
car-sized obstacle (the closure), and lane 1 (y = 4 m) on the right, carrying
a stream of highway-env IDM cars that keep their lane. The ego (highway-env's
``MDPVehicle``) starts in the left lane. Physics and traffic are
highway-env's own, through the scalar ``Lean*`` classes of
:mod:`ldips.envs.highway.sim` (same equations; ``MergeEnv(lean=False)``
builds the scene from the stock classes and a test compares the two).

Importing this module imports highway-env and gymnasium (through ``sim``).
"""

from __future__ import annotations

import math

import numpy as np
from gymnasium import spaces

from highway_env.envs.common.abstract import AbstractEnv
from highway_env.envs.common.action import DiscreteMetaAction
from highway_env.envs.common.observation import ObservationType
from highway_env.road.lane import LineType, StraightLane
from highway_env.road.road import Road, RoadNetwork
from highway_env.vehicle.behavior import IDMVehicle
from highway_env.vehicle.controller import MDPVehicle
from highway_env.vehicle.kinematics import Vehicle
from highway_env.vehicle.objects import Obstacle, RoadObject

from ldips.envs.highway.merge import (
    IDM_DISTANCE_WANTED_M,
    IDM_TIME_WANTED_S,
    INPUT_NAMES,
    LEFT_LANE,
    MERGE,
    NO_CAR_FRONT_SPEED_MPS,
    NO_CAR_REAR_SPEED_MPS,
    RIGHT_LANE,
    MergeConfig,
    MergeScene,
    sample_merge,
)
from ldips.envs.highway.sim import (
    LeanEgoVehicle,
    LeanIDMVehicle,
    _AxisLane,
    _LeanNetwork,
    _LeanRoad,
)

CLOSURE_COLOR = (200, 40, 40)

assert (IDM_DISTANCE_WANTED_M, IDM_TIME_WANTED_S) == (IDMVehicle.DISTANCE_WANTED, IDMVehicle.TIME_WANTED)


class Closure(Obstacle):
    """The end of the left lane: a stopped, car-sized obstacle (highway-env ``Obstacle``)."""

    LENGTH = Vehicle.LENGTH
    WIDTH = Vehicle.WIDTH


class _MergeRoad(_LeanRoad):
    """``_LeanRoad`` with the closure (road objects), running the IDM only where it moves anything.

    The stream starts in the IDM's equilibrium: every car at the stream's speed, its
    cruise speed set so that its IDM acceleration behind the next car is 0. A car's
    IDM reads only the vehicle ahead of it in its lane, so a car stays in equilibrium
    (acceleration 0 up to rounding, below 1e-12 m/s^2, and no steering) as long as
    the vehicle ahead of it does and the ego is not between them. The ego disturbs
    the stream only once its centre is within reach of the right lane (where the IDM
    starts to see it), and then only the cars behind it. So a stream car is *moving*
    -- runs highway-env's equations through the lean classes -- from the first step
    at which the ego is within reach and not behind it; until then it advances at its
    speed along its lane centre, which is what those equations give it.
    ``shortcut=False`` runs every car's equations at every step (the tests compare the
    two, and both with highway-env's stock classes).

    Collisions: the pairs that can touch (the ego with every vehicle and the closure,
    moving cars with each other) get ``handle_collisions`` after
    ``RoadObject._is_colliding``'s own spherical pre-check, done without numpy, and,
    for two vehicles heading exactly along x (whose polygons highway-env then
    separates on the y axis), a lateral one. highway-env's ``Road.step`` checks each
    vehicle against the later ones, then against the objects; the order decides
    nothing but the impact of a vehicle that hits two things in one step, and the
    episode ends on any crash.
    """

    ego: Vehicle
    shortcut: bool = True
    reach_y_m: float = 0.0  # the ego's y from which the right lane's cars see it
    _disturbed: bool = False
    _moving: frozenset[int] = frozenset()  # ids of the stream cars that run the IDM
    _acting: list[Vehicle] | None = None

    def _movers(self) -> list[Vehicle]:
        """The vehicles that run highway-env's equations this step, in road order."""
        ego = self.ego
        if not self.shortcut:
            return self.vehicles
        if not self._disturbed and float(ego.position[1]) >= self.reach_y_m:
            self._disturbed = True
        if self._disturbed:
            ex = float(ego.position[0])
            self._moving = self._moving | {id(v) for v in self.vehicles
                                           if v is not ego and float(v.position[0]) <= ex}
        moving = self._moving
        return [v for v in self.vehicles if v is ego or id(v) in moving]

    def act(self) -> None:
        # Nothing moves between act and step: step moves the vehicles that acted.
        self._acting = movers = self._movers()
        if len(movers) == 1:  # the ego alone: it reads no neighbours
            movers[0].act()
            return
        self._xy = {id(v): v.position.tolist() for v in self.vehicles}
        try:
            for vehicle in movers:
                vehicle.act()
        finally:
            self._xy = None

    def step(self, dt: float) -> None:
        movers = self._acting if self._acting is not None else self._movers()
        self._acting = None
        moved = {id(v) for v in movers}
        for vehicle in movers:
            vehicle.step(dt)
        for car in self.vehicles:
            if id(car) not in moved:
                # IDMVehicle.step in equilibrium: no steering, no acceleration, heading 0
                car.timer += dt
                car.position[0] += car.speed * dt
        ego = self.ego
        for i, a in enumerate(movers):
            for b in movers[i + 1:]:
                _collide(a, b, dt)
        for car in self.vehicles:
            if id(car) not in moved:
                _collide(ego, car, dt)
        # A car that does not move is on its lane centre heading along x: _collide would
        # pass it by against the closure in the other lane.
        for obj in self.objects:
            for vehicle in movers:
                _collide(vehicle, obj, dt)


def _collide(a: Vehicle, b: RoadObject, dt: float) -> None:
    """``a.handle_collisions(b)`` unless a pre-check shows highway-env's test would find nothing."""
    ax, ay = a.position.tolist()
    bx, by = b.position.tolist()
    if a.heading == 0.0 and b.heading == 0.0 and abs(by - ay) > (a.WIDTH + b.WIDTH) / 2 + 1e-9:
        return  # are_polygons_intersecting separates them on the y axis (no lateral velocity)
    if math.hypot(bx - ax, by - ay) > (a.diagonal + b.diagonal) / 2 + a.speed * dt:
        return  # RoadObject._is_colliding's own pre-check
    a.handle_collisions(b, dt)


class _Observation(ObservationType):
    """Observation = :func:`sense_vector`, the 20 inputs in ``INPUT_NAMES`` order."""

    def space(self) -> spaces.Space:
        return spaces.Box(-np.inf, np.inf, shape=(len(INPUT_NAMES),), dtype=np.float64)

    def observe(self) -> np.ndarray:
        return sense_vector(self.env)


class MergeEnv(AbstractEnv):
    """Merge from the closing left lane into the right lane's stream, within the time limit.

    Action: a discrete meta-action (0 LANE_LEFT, 1 IDLE, 2 LANE_RIGHT, 3 FASTER, 4 SLOWER)
    every ``1 / policy_hz`` s. ``terminated`` on success or crash, ``truncated`` at the
    time limit; ``info["outcome"]`` is ``None`` or one of ``merge.OUTCOMES``.
    """

    def __init__(
        self,
        scenario: MergeConfig = MERGE,
        render_mode: str | None = None,
        config: dict | None = None,
        lean: bool = True,
        shortcut: bool = True,
    ) -> None:
        self.scenario = scenario
        self.lean = lean  # False: highway-env's stock classes (slow; for checking)
        self.shortcut = shortcut  # False: every car runs the IDM at every step (lean only; for checking)
        self.scene: MergeScene | None = None
        self.closure: Closure | None = None
        self.outcome: str | None = None
        self.frames: list[np.ndarray] | None = None  # set to a list to capture every sim step
        self.decisions = 0
        super().__init__(config=config, render_mode=render_mode)

    @classmethod
    def default_config(cls) -> dict:
        config = super().default_config()
        config.update(
            {
                "simulation_frequency": MERGE.sim_hz,
                "policy_frequency": MERGE.policy_hz,
                "screen_width": 900,
                "screen_height": 160,
                "scaling": 3.0,
                "centering_position": [0.3, 0.5],
            }
        )
        return config

    def configure(self, config: dict | None) -> None:
        super().configure(config)
        scenario = getattr(self, "scenario", MERGE)
        self.config["simulation_frequency"] = scenario.sim_hz
        self.config["policy_frequency"] = scenario.policy_hz

    def define_spaces(self) -> None:
        lo, hi, n = self.scenario.ego_speed_grid_mps
        self.observation_type = _Observation(self)
        self.action_type = DiscreteMetaAction(self, target_speeds=np.linspace(lo, hi, n))
        self.observation_space = self.observation_type.space()
        self.action_space = self.action_type.space()

    def _reset(self) -> None:
        cfg = self.scenario
        self.scene = scene = sample_merge(cfg, self.np_random)
        self.outcome = None
        lane_cls, net_cls, road_cls, ego_cls, car_cls = (
            (_AxisLane, _LeanNetwork, _MergeRoad, LeanEgoVehicle, LeanIDMVehicle)
            if self.lean
            else (StraightLane, RoadNetwork, Road, MDPVehicle, IDMVehicle)
        )
        net = net_cls()
        length, w = cfg.road_length_m, cfg.lane_width_m
        limit = Vehicle.MAX_SPEED
        net.add_lane("a", "b", lane_cls([0, LEFT_LANE * w], [length, LEFT_LANE * w], width=w, speed_limit=limit,
                                        line_types=(LineType.CONTINUOUS_LINE, LineType.STRIPED)))
        net.add_lane("a", "b", lane_cls([0, RIGHT_LANE * w], [length, RIGHT_LANE * w], width=w, speed_limit=limit,
                                        line_types=(LineType.NONE, LineType.CONTINUOUS_LINE)))
        self.road = road_cls(network=net, np_random=self.np_random, record_history=False)
        lo, hi, n = cfg.ego_speed_grid_mps
        ego = ego_cls(self.road, net.get_lane(("a", "b", LEFT_LANE)).position(scene.ego_x_m, 0.0),
                      speed=scene.ego_speed_mps, target_speeds=np.linspace(lo, hi, n))
        self.road.vehicles.append(ego)
        self.vehicle = ego
        right = ("a", "b", RIGHT_LANE)
        lane = net.get_lane(right)
        v = scene.stream_speed_mps
        cars = [car_cls(self.road, lane.position(x, 0.0), heading=lane.heading_at(x), speed=v,
                        target_lane_index=right, target_speed=v, enable_lane_change=False) for x in scene.car_x_m]
        # Each car's cruise speed puts it in the IDM's equilibrium behind the next one
        # (1 - (v / v0)^delta = (s* / s)^2): the stream moves as one until the ego disturbs it.
        for car, ahead in zip(cars, cars[1:]):
            squeeze = (car.desired_gap(car, ahead) / (ahead.position[0] - car.position[0])) ** 2
            car.target_speed = v / (1.0 - squeeze) ** (1.0 / car.DELTA)
        self.road.vehicles.extend(cars)
        if isinstance(self.road, _MergeRoad):
            self.road.ego = ego
            self.road.shortcut = self.shortcut
            self.road.reach_y_m = RIGHT_LANE * w - (w / 2 + 1.0) - 0.5  # IDM's lane margin, and some
        self.closure = Closure(self.road, net.get_lane(("a", "b", LEFT_LANE)).position(scene.closure_x_m, 0.0))
        self.closure.color = CLOSURE_COLOR
        self.road.objects.append(self.closure)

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
        if self.vehicle.crashed:
            return "crash"
        if self.merged():
            return "success"
        if self.time >= self.scenario.time_limit_s - 1e-9:
            return "timeout"
        return None

    def merged(self) -> bool:
        """The ego is settled in the right lane: highway-env places it there and it is
        within ``settled_lat_m`` of the centre line."""
        ego = self.vehicle
        y = float(ego.position[1])
        return ego.lane_index[2] == RIGHT_LANE and abs(y - RIGHT_LANE * self.scenario.lane_width_m) <= \
            self.scenario.settled_lat_m

    def _reward(self, action) -> float:
        return 1.0 if self.outcome == "success" else 0.0

    def _is_terminated(self) -> bool:
        return self.outcome in ("success", "crash")

    def _is_truncated(self) -> bool:
        return self.outcome == "timeout"

    def _info(self, obs, action=None) -> dict:
        return {"outcome": self.outcome, "time": self.time}

    def _automatic_rendering(self) -> None:
        self._capture()

    def _capture(self) -> None:
        if self.frames is not None and self.render_mode == "rgb_array":
            self.frames.append(self.render())


def sense_vector(env: MergeEnv) -> np.ndarray:
    """The 20 inputs (``merge.INPUT_DECLS``) from the simulator's ground truth.

    One pass over the vehicles and the closure. A car is in a lane when its centre
    is within half a lane width plus 1 m of the lane's centre line (highway-env's
    ``Road.neighbour_vehicles`` margin); ahead when its centre is not behind the
    ego's; seen when its centre is at most ``sense_range_m`` from the ego's along x.
    """
    cfg = env.scenario
    ego = env.vehicle
    ex, ey = ego.position.tolist()
    w = cfg.lane_width_m
    reach = w / 2 + 1.0
    rng_m = cfg.sense_range_m
    own = int(ego.lane_index[2])
    right = own + 1  # no lane there once the ego is in the right lane
    # dx and the object, ahead/behind, in the ego's lane and the one to its right
    f_dx = rf_dx = math.inf
    b_dx = rr_dx = -math.inf
    f = b = rf = rr = None
    for obj in env.road.vehicles + env.road.objects:
        if obj is ego:
            continue
        x, y = obj.position.tolist()
        dx = x - ex
        if abs(dx) > rng_m:
            continue
        if abs(y - own * w) <= reach:
            if dx >= 0.0:
                if dx < f_dx:
                    f_dx, f = dx, obj
            elif dx > b_dx:
                b_dx, b = dx, obj
        if right <= RIGHT_LANE and abs(y - right * w) <= reach:
            if dx >= 0.0:
                if dx < rf_dx:
                    rf_dx, rf = dx, obj
            elif dx > rr_dx:
                rr_dx, rr = dx, obj
    speed, heading = float(ego.speed), float(ego.heading)
    out = [ex, ey, speed * math.cos(heading), speed * math.sin(heading)]
    for obj, lane, ahead in ((f, own, True), (b, own, False), (rf, right, True), (rr, right, False)):
        if obj is None:  # a phantom that can never be hit
            out += [ex + rng_m, lane * w, NO_CAR_FRONT_SPEED_MPS, 0.0] if ahead else \
                [ex - rng_m, lane * w, NO_CAR_REAR_SPEED_MPS, 0.0]
        else:
            x, y = obj.position.tolist()
            s, h = float(obj.speed), float(obj.heading)
            out += [x, y, s * math.cos(h), s * math.sin(h)]
    return np.array(out, dtype=np.float64)


__all__ = ["Closure", "MergeEnv", "sense_vector"]
