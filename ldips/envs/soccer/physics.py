"""A vectorised 2-D simulator of a RoboCup SSL Division-B field, one robot and a ball.

Stage: physics. Takes a batch :class:`World` (numpy arrays, one row per
episode) and a batch of robot commands (velocity, heading, kicker armed);
:func:`advance` moves every episode forward by one control step (1/60 s,
integrated in ``substeps`` smaller steps so a fast ball cannot tunnel through
the robot) and returns what happened to the ball (kicked, touched).
:func:`ball_status` says whether the ball is in play, in a goal or out.

Everything physical is a named constant with its unit in :class:`Physics`;
:data:`PROFILES` holds the named physics profiles (``--physics``). Rows never
interact, so a batch of one gives bit-for-bit the same result as the same
episode inside a bigger batch.

Geometry. World frame: origin at the centre spot, +x towards the goal the
robot attacks (at x = +field_length/2), metres. The robot is a disc of radius
``robot_radius_m`` cut flat at ``kicker_offset_m`` in front of its centre: that
flat chord is the kicker (and dribbler) face, its outward normal is the
robot's heading. The ball is a disc of radius ``ball_radius_m``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ldips.envs import noise
#: Values of :func:`ball_status`.
IN_PLAY, GOAL, OWN_GOAL, OUT = 0, 1, 2, 3


@dataclass(frozen=True, slots=True)
class Physics:
    """All physical constants of the simulator, with units in the names."""

    name: str = "default"
    control_hz: float = 60.0  # decisions and skill commands per second
    substeps: int = 4  # physics integration steps per control step
    # Field (SSL Division B).
    field_length_m: float = 9.0
    field_width_m: float = 6.0
    goal_width_m: float = 1.0
    wall_margin_m: float = 0.3  # walls stand this far outside the field lines
    # Robot.
    robot_radius_m: float = 0.09
    kicker_offset_m: float = 0.075  # robot centre to the flat kicker face
    robot_max_speed_mps: float = 2.0
    robot_max_accel_mps2: float = 3.0
    robot_max_turn_radps: float = 6.0
    # Ball.
    ball_radius_m: float = 0.0215
    ball_decel_mps2: float = 0.5  # constant rolling deceleration on carpet
    # Kicker and contacts.
    kick_speed_mps: float = 5.0  # ball speed relative to the robot after a kick
    # Fraction of the robot's own velocity the kicked ball keeps: a kick fired
    # while the robot moves sideways leaves off the heading line.
    kick_velocity_transfer: float = 1.0
    kicker_restitution: float = 0.3  # unarmed front face (dribbler damps the ball)
    body_restitution: float = 0.6  # round side of the robot
    # Commands take effect this many control steps after they were issued
    # (radio + motor latency); 0 means immediately.
    latency_steps: int = 0
    # --- What real robots add (all off in ``default``; see docs/soccer.md). ---
    # Ball: right after a kick the ball slides (it has no spin yet) and
    # decelerates much harder until friction has spun it up to rolling, at
    # `ball_roll_ratio` of its speed (5/7 for a solid sphere); 0 disables it.
    ball_slide_decel_mps2: float = 0.0
    ball_roll_ratio: float = 5.0 / 7.0
    # Passes (deflector): a team-mate's kicker delivers this fraction of the
    # pass speed its software asked for.
    pass_speed_ratio: float = 1.0
    # Kicks: shot-to-shot spread of the kicked speed and direction.
    kick_speed_sd_mps: float = 0.0
    kick_angle_sd_rad: float = 0.0
    # Drive: each episode's robot achieves its own fraction of the commanded
    # velocity, 1 +- `drive_gain_sd` (wheel diameters, motor constants), and
    # every velocity change errs by a random `slip_sd` fraction of its size
    # (wheel slip while accelerating).
    drive_gain_sd: float = 0.0
    slip_sd: float = 0.0
    # Perception (``ldips.envs.soccer.perception``): the policy and the skills
    # see a tracker's estimate of camera measurements this many control steps
    # old, with this much noise, filtered by an alpha-beta filter.
    vision_latency_steps: int = 0
    ball_vision_sd_m: float = 0.0
    robot_vision_sd_m: float = 0.0
    heading_vision_sd_rad: float = 0.0
    tracker_alpha: float = 1.0  # position gain of the filter
    tracker_beta: float = 1.0  # velocity gain of the filter

    @property
    def perfect_perception(self) -> bool:
        """The policy sees the true state, as it is now."""
        return self.vision_latency_steps == 0 and not (
            self.ball_vision_sd_m or self.robot_vision_sd_m or self.heading_vision_sd_rad
        )

    @property
    def dt_s(self) -> float:
        """Control step [s]."""
        return 1.0 / self.control_hz

    @property
    def kicker_half_width_m(self) -> float:
        """Half the length of the flat kicker face [m]."""
        return float(np.sqrt(self.robot_radius_m**2 - self.kicker_offset_m**2))

    @property
    def contact_offset_m(self) -> float:
        """Robot centre to the centre of a ball resting on the kicker face [m]."""
        return self.kicker_offset_m + self.ball_radius_m


#: Named physics profiles. ``default`` is the simulator the reference policies
#: were tuned in. ``real`` stands in for the real robots of a sim-to-real
#: study: every value is within what RoboCup SSL Division-B robots show, and
#: docs/soccer.md gives the reason for each. The robot's software (the skills)
#: keeps planning with ``default``, so under ``real`` its predictions are
#: wrong the way a real robot's are.
PROFILES: dict[str, Physics] = {
    "default": Physics(),
    "real": replace(
        Physics(),
        name="real",
        # Perception: 50 ms from exposure to the tracker, a millimetre and a
        # third of a degree of camera noise, an alpha-beta tracker for velocities.
        vision_latency_steps=3,
        ball_vision_sd_m=0.001,
        robot_vision_sd_m=0.001,
        heading_vision_sd_rad=0.005,
        tracker_alpha=0.6,
        tracker_beta=0.2,
        # Commands: 50 ms of radio and motor-controller latency.
        latency_steps=3,
        # Carpet: a kicked ball slides first, then rolls further than on the
        # simulator's carpet.
        ball_decel_mps2=0.33,
        ball_slide_decel_mps2=3.5,
        # Kicker (and the team-mate's): 64% of the simulated strength, with
        # shot-to-shot spread; the dribbler damps less.
        kick_speed_mps=3.2,
        pass_speed_ratio=0.64,
        kick_speed_sd_mps=0.1,
        kick_angle_sd_rad=0.01,
        kicker_restitution=0.45,
        # Drive: slower, weaker acceleration and turning, a little slip.
        robot_max_speed_mps=1.6,
        robot_max_accel_mps2=2.3,
        robot_max_turn_radps=5.5,
        slip_sd=0.05,
        drive_gain_sd=0.01,
    ),
}


def get_physics(name: str | None) -> Physics:
    """The profile called ``name`` (``None`` means ``default``); KeyError if unknown."""
    if name is None:
        return PROFILES["default"]
    if name not in PROFILES:
        raise KeyError(f"unknown physics profile {name!r}; known: {', '.join(PROFILES)}")
    return PROFILES[name]


@dataclass(slots=True)
class World:
    """The state of a batch of episodes; every array has one row per episode.

    Mutable on purpose: :func:`advance` updates it in place, and
    :meth:`select` keeps the rows of episodes still running.
    """

    p_r: np.ndarray  # (n, 2) robot centre [m]
    v_r: np.ndarray  # (n, 2) robot velocity [m/s]
    th_r: np.ndarray  # (n,) robot heading [rad]
    p_b: np.ndarray  # (n, 2) ball centre [m]
    v_b: np.ndarray  # (n, 2) ball velocity [m/s]
    # Commands issued but not yet applied (latency), oldest first:
    # (velocity (n, 2) [m/s], heading (n,) [rad], armed (n,) bool).
    pending: list[tuple[np.ndarray, np.ndarray, np.ndarray]]
    # Each episode's noise seed, uint64 (n,): all its noise derives from it.
    noise_seed: np.ndarray
    # Speed [m/s] below which the ball rolls; above it, it is still sliding
    # after a kick (0: rolling). Only used with ``ball_slide_decel_mps2``.
    roll_mps: np.ndarray
    # Fraction of the commanded velocity this episode's wheels achieve (n,).
    drive_gain: np.ndarray
    # Control steps simulated so far (the same for every row: rows start together).
    step: int = 0

    @classmethod
    def create(
        cls,
        p_r: np.ndarray,
        th_r: np.ndarray,
        p_b: np.ndarray,
        v_b: np.ndarray,
        physics: Physics,
        noise_seed: np.ndarray | None = None,
    ) -> World:
        """A batch with the robots at rest; latency queues hold 'stand still'.

        ``noise_seed`` (n,) defaults to the seeds of episodes 0..n-1 of seed 0.
        """
        n = len(p_r)
        pending = [
            (np.zeros((n, 2)), np.array(th_r, dtype=float), np.zeros(n, dtype=bool))
            for _ in range(physics.latency_steps)
        ]
        seeds = noise.episode_seeds(0, n) if noise_seed is None else np.asarray(noise_seed, dtype=np.uint64).reshape(n)
        gain = np.ones(n)
        if physics.drive_gain_sd:
            gain = np.clip(1.0 + physics.drive_gain_sd * noise.normal(seeds, 0, noise.DRIVE_GAIN)[:, 0], 0.5, 1.5)
        return cls(
            p_r=np.array(p_r, dtype=float).reshape(n, 2),
            v_r=np.zeros((n, 2)),
            th_r=np.array(th_r, dtype=float).reshape(n),
            p_b=np.array(p_b, dtype=float).reshape(n, 2),
            v_b=np.array(v_b, dtype=float).reshape(n, 2),
            pending=pending,
            noise_seed=seeds,
            roll_mps=np.zeros(n),
            drive_gain=gain,
        )

    def __len__(self) -> int:
        return len(self.p_r)

    def select(self, keep: np.ndarray) -> None:
        """Keep only the rows where ``keep`` (bool (n,) or index array) selects."""
        self.p_r, self.v_r, self.th_r = self.p_r[keep], self.v_r[keep], self.th_r[keep]
        self.p_b, self.v_b = self.p_b[keep], self.v_b[keep]
        self.pending = [(v[keep], th[keep], a[keep]) for v, th, a in self.pending]
        self.noise_seed, self.roll_mps, self.drive_gain = self.noise_seed[keep], self.roll_mps[keep], self.drive_gain[keep]

    def copy(self) -> World:
        """An independent copy (the oracle's look-ahead branches from it)."""
        return World(
            self.p_r.copy(), self.v_r.copy(), self.th_r.copy(), self.p_b.copy(), self.v_b.copy(),
            [(v.copy(), th.copy(), a.copy()) for v, th, a in self.pending],
            self.noise_seed.copy(), self.roll_mps.copy(), self.drive_gain.copy(), self.step,
        )


def release_ball(world: World, rows: np.ndarray, v_b: np.ndarray, physics: Physics, *, kicked: bool) -> None:
    """Set the velocity (k, 2) [m/s] of the balls in ``rows``; ``kicked`` balls start sliding."""
    if kicked and physics.pass_speed_ratio != 1.0:
        v_b = v_b * physics.pass_speed_ratio
    world.v_b[rows] = v_b
    if kicked and physics.ball_slide_decel_mps2:
        world.roll_mps[rows] = physics.ball_roll_ratio * np.hypot(v_b[:, 0], v_b[:, 1])


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Angles wrapped into [-pi, pi)."""
    return (a + np.pi) % (2 * np.pi) - np.pi


def unit(v: np.ndarray) -> np.ndarray:
    """Rows of ``v`` scaled to length 1 (zero rows stay zero)."""
    n = np.hypot(v[..., 0], v[..., 1])[..., None]
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)


def heading_vec(th: np.ndarray) -> np.ndarray:
    """(n, 2) unit vectors of headings ``th`` [rad]."""
    return np.stack([np.cos(th), np.sin(th)], axis=-1)


def advance(
    world: World,
    v_cmd: np.ndarray,
    th_cmd: np.ndarray,
    armed: np.ndarray,
    physics: Physics,
) -> tuple[np.ndarray, np.ndarray]:
    """Move every episode one control step forward, in place.

    Takes the commanded robot velocity (n, 2) [m/s], heading (n,) [rad] and
    kicker state (n,) bool. The robot follows the command within its speed,
    acceleration and turn-rate limits. Returns ``(kicked, touched)``, bool
    (n,): the kicker fired during the step / the ball touched the robot.
    """
    if physics.latency_steps:
        world.pending.append((v_cmd, th_cmd, armed))
        v_cmd, th_cmd, armed = world.pending.pop(0)
    n = len(world)
    kicked = np.zeros(n, dtype=bool)
    touched = np.zeros(n, dtype=bool)
    h = physics.dt_s / physics.substeps
    # Command limits are applied once per control step; dynamics per substep.
    speed = np.hypot(v_cmd[:, 0], v_cmd[:, 1])
    over = speed > physics.robot_max_speed_mps
    v_cmd = np.where(over[:, None], v_cmd * (physics.robot_max_speed_mps / np.maximum(speed, 1e-12))[:, None], v_cmd)
    if physics.drive_gain_sd:
        v_cmd = v_cmd * world.drive_gain[:, None]
    max_dv = physics.robot_max_accel_mps2 * h
    max_dth = physics.robot_max_turn_radps * h
    wall_x = physics.field_length_m / 2 + physics.wall_margin_m - physics.robot_radius_m
    wall_y = physics.field_width_m / 2 + physics.wall_margin_m - physics.robot_radius_m
    if physics.slip_sd:  # one draw per step: (x, y) per substep
        slip = noise.normal(world.noise_seed, world.step, noise.SLIP, 2 * physics.substeps)
    for sub in range(physics.substeps):
        counter = world.step * physics.substeps + sub  # keys this substep's kick noise
        # Robot: accelerate towards the commanded velocity, turn towards the heading.
        dv = v_cmd - world.v_r
        dv_norm = np.hypot(dv[:, 0], dv[:, 1])
        scale = np.minimum(1.0, max_dv / np.maximum(dv_norm, 1e-12))
        if physics.slip_sd:
            # Wheel slip: the velocity change errs in size and direction, in
            # proportion to how hard the robot accelerates.
            step_dv = dv * scale[:, None]
            err = slip[:, 2 * sub : 2 * sub + 2]
            world.v_r = world.v_r + step_dv + err * (physics.slip_sd * dv_norm * scale)[:, None]
        else:
            world.v_r = world.v_r + dv * scale[:, None]
        world.th_r = wrap_angle(world.th_r + np.clip(wrap_angle(th_cmd - world.th_r), -max_dth, max_dth))
        world.p_r = world.p_r + world.v_r * h
        # Walls stop the robot (the ball is out long before it reaches them).
        hit_x = np.abs(world.p_r[:, 0]) > wall_x
        hit_y = np.abs(world.p_r[:, 1]) > wall_y
        world.p_r[:, 0] = np.clip(world.p_r[:, 0], -wall_x, wall_x)
        world.p_r[:, 1] = np.clip(world.p_r[:, 1], -wall_y, wall_y)
        world.v_r[hit_x, 0] = 0.0
        world.v_r[hit_y, 1] = 0.0
        if physics.ball_slide_decel_mps2:
            _slide_or_roll(world, h, physics)
        else:
            # Ball: constant rolling deceleration until it comes to rest.
            s = np.hypot(world.v_b[:, 0], world.v_b[:, 1])
            s_new = np.maximum(0.0, s - physics.ball_decel_mps2 * h)
            ratio = np.divide(s_new, s, out=np.zeros_like(s), where=s > 0)
            v_mean = world.v_b * (0.5 * (1.0 + ratio))[:, None]  # exact for constant deceleration
            stopping = (s > 0) & (s_new == 0)
            if stopping.any():
                # The ball stops within this substep: it travels s^2 / (2 a), not s h / 2.
                t_stop = s[stopping] / physics.ball_decel_mps2
                v_mean[stopping] = world.v_b[stopping] * (0.5 * t_stop / h)[:, None]
            world.p_b = world.p_b + v_mean * h
            world.v_b = world.v_b * ratio[:, None]
        k, t = _contact(world, armed, physics, counter)
        kicked |= k
        touched |= t
    world.step += 1
    return kicked, touched


def _slide_or_roll(world: World, h: float, physics: Physics) -> None:
    """One substep of the two-phase ball: sliding (hard) down to the rolling speed, then rolling."""
    s = np.hypot(world.v_b[:, 0], world.v_b[:, 1])
    sliding = (world.roll_mps > 0) & (s > world.roll_mps)
    s_new = np.where(
        sliding,
        np.maximum(world.roll_mps, s - physics.ball_slide_decel_mps2 * h),
        np.maximum(0.0, s - physics.ball_decel_mps2 * h),
    )
    ratio = np.divide(s_new, s, out=np.zeros_like(s), where=s > 0)
    v_mean = world.v_b * (0.5 * (1.0 + ratio))[:, None]
    stopping = ~sliding & (s > 0) & (s_new == 0)
    if stopping.any():
        t_stop = s[stopping] / physics.ball_decel_mps2
        v_mean[stopping] = world.v_b[stopping] * (0.5 * t_stop / h)[:, None]
    world.p_b = world.p_b + v_mean * h
    world.v_b = world.v_b * ratio[:, None]
    # Reaching the rolling speed (or being slowed below it by a bounce) ends the sliding.
    world.roll_mps = np.where(sliding & (s_new > world.roll_mps), world.roll_mps, 0.0)


def _contact(world: World, armed: np.ndarray, physics: Physics, counter: int) -> tuple[np.ndarray, np.ndarray]:
    """Resolve ball-robot contacts in place; returns (kicked, touched) bool (n,).

    ``counter`` (step and substep) keys the kick's noise.
    """
    c, s = np.cos(world.th_r), np.sin(world.th_r)
    d = world.p_b - world.p_r
    # Ball centre in the robot frame (x along the heading).
    qx = c * d[:, 0] + s * d[:, 1]
    qy = -s * d[:, 0] + c * d[:, 1]
    rb = physics.ball_radius_m
    reach = physics.robot_radius_m + rb
    near = qx * qx + qy * qy < reach * reach
    if not near.any():
        return near, near
    idx = np.flatnonzero(near)
    qx, qy = qx[idx], qy[idx]
    f, R, hw = physics.kicker_offset_m, physics.robot_radius_m, physics.kicker_half_width_m
    qn = np.maximum(np.hypot(qx, qy), 1e-12)
    # Closest point of the robot's outline (disc cut by the face x = f) to the
    # ball centre, and the outward normal there, in the robot frame.
    on_face = (qx >= f - rb) & (np.abs(qy) <= hw) & ((qx >= f) | (f - qx < R - qn))
    on_disc = ~on_face & (R * qx / qn <= f)  # otherwise: a corner of the face
    cx = np.where(on_face, f, np.where(on_disc, R * qx / qn, f))
    cy = np.where(on_face, qy, np.where(on_disc, R * qy / qn, np.sign(qy) * hw))
    nx = np.where(on_face, 1.0, np.where(on_disc, qx / qn, qx - cx))
    ny = np.where(on_face, 0.0, np.where(on_disc, qy / qn, qy - cy))
    gap = np.where(on_face, qx - f, np.where(on_disc, qn - R, np.hypot(qx - cx, qy - cy)))
    nn = np.maximum(np.hypot(nx, ny), 1e-12)
    nx, ny = nx / nn, ny / nn
    hit = gap < rb
    if not hit.any():
        empty = np.zeros(len(world), dtype=bool)
        return empty, empty
    idx, cx, cy, nx, ny, on_face = idx[hit], cx[hit], cy[hit], nx[hit], ny[hit], on_face[hit]
    cw, sw = c[idx], s[idx]
    # Normal back in the world frame; the ball is pushed out to touch the outline.
    n_w = np.stack([cw * nx - sw * ny, sw * nx + cw * ny], axis=1)
    p_contact = world.p_r[idx] + np.stack([cw * cx - sw * cy, sw * cx + cw * cy], axis=1)
    world.p_b[idx] = p_contact + n_w * rb
    v_rob = world.v_r[idx]
    u = world.v_b[idx] - v_rob  # ball velocity relative to the robot
    un = np.sum(u * n_w, axis=1)
    fires = on_face & armed[idx]
    restitution = np.where(on_face, physics.kicker_restitution, physics.body_restitution)
    bounce = np.where(un < 0, (1.0 + restitution) * un, 0.0)
    v_bounce = world.v_b[idx] - n_w * bounce[:, None]
    head = np.stack([cw, sw], axis=1)
    if physics.kick_speed_sd_mps or physics.kick_angle_sd_rad:
        # A real kicker's shots vary in strength (solenoid charge, where on the
        # plate the ball sits) and leave a little off the heading.
        err = noise.normal(world.noise_seed[idx], counter, noise.KICK, 2)
        kick_speed = np.maximum(0.0, physics.kick_speed_mps + physics.kick_speed_sd_mps * err[:, 0])
        off = physics.kick_angle_sd_rad * err[:, 1]
        ce, se = np.cos(off), np.sin(off)
        head = np.stack([cw * ce - sw * se, sw * ce + cw * se], axis=1)
        v_kick = kick_speed[:, None] * head + physics.kick_velocity_transfer * v_rob
    else:
        v_kick = physics.kick_speed_mps * head + physics.kick_velocity_transfer * v_rob
    world.v_b[idx] = np.where(fires[:, None], v_kick, v_bounce)
    if physics.ball_slide_decel_mps2 and fires.any():
        hit = idx[fires]
        world.roll_mps[hit] = physics.ball_roll_ratio * np.hypot(world.v_b[hit, 0], world.v_b[hit, 1])
    kicked = np.zeros(len(world), dtype=bool)
    touched = np.zeros(len(world), dtype=bool)
    kicked[idx[fires]] = True
    touched[idx] = True
    return kicked, touched


def ball_status(p_b: np.ndarray, physics: Physics) -> np.ndarray:
    """IN_PLAY, GOAL (+x goal), OWN_GOAL (-x goal) or OUT, int (n,).

    The ball is out once it has wholly crossed a field line; it is a goal if
    it crossed a goal line with its centre inside the goal mouth.
    """
    rb = physics.ball_radius_m
    half_l, half_w = physics.field_length_m / 2, physics.field_width_m / 2
    x, y = p_b[:, 0], p_b[:, 1]
    past_line = np.abs(x) > half_l + rb
    off_side = np.abs(y) > half_w + rb
    in_mouth = np.abs(y) < physics.goal_width_m / 2
    status = np.full(len(p_b), IN_PLAY, dtype=np.int64)
    status[past_line | off_side] = OUT
    status[past_line & in_mouth & (x > 0)] = GOAL
    status[past_line & in_mouth & (x < 0)] = OWN_GOAL
    return status
