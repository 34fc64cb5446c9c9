"""Skills: the small controllers an action-selection policy chooses among.

Stage: control. Each skill takes the rows of a batch that chose it (robot and
ball state as (k, 2) / (k,) arrays, the aim point of the kick) and returns a
:class:`Command` for those rows: commanded velocity [m/s], heading [rad] and
whether the kicker is armed. The physics then enforces the robot's limits.

Skills plan with a *model* of the physics (always the ``default`` profile);
the world they act in may be a different profile, which is what makes their
predictions wrong on the ``real`` profile.

Attacker: :func:`goto` (drive to a point behind the ball on the ball-goal
line), :func:`intercept` (meet a rolling ball at the earliest reachable
point of its predicted path), :func:`attack_kick` (final approach and kick).
Deflector: :func:`setup` (move onto the incoming ball's path, oriented to
send it to the target), :func:`wait` (stay put, face the ball),
:func:`deflect_kick` (one-touch kick: armed, heading from the ball to the
target, drive the kicker at the ball).

Kicks do not compensate for the robot's own velocity (see
``Physics.kick_velocity_transfer``): kicking while moving fast across the
heading sends the ball off-line, so *when* to kick matters.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ldips.envs.soccer.physics import Physics, unit, wrap_angle

#: Robot centre behind the ball centre when lined up for a kick [m].
BEHIND_M = 0.22
#: Sideways clearance when Goto drives around the ball [m].
DETOUR_M = 0.35
#: Speed of the final approach of a kick, relative to the ball [m/s].
KICK_APPROACH_MPS = 1.0
#: How far past the contact point the kick approach aims, so it hits firmly [m].
KICK_THROUGH_M = 0.1
#: Sideways offset from the ball-target line at which the kick approach stops moving forward [m].
KICK_LATERAL_M = 0.08
#: The kicker is armed only if the heading is this close to the aim [rad].
KICK_ALIGN_RAD = 0.04
#: The deflector's kicker is armed within this heading error [rad] (the
#: shot is shorter than the attacker's, and the ball comes in fast).
DEFLECT_ALIGN_RAD = 0.12
#: Proportional gain near a target, so arrival does not chatter [1/s].
ARRIVE_GAIN_PER_S = 5.0
#: Fraction of the braking deceleration used when planning an arrival.
BRAKE_FRACTION = 0.7
#: Look-ahead of the interception search: times [s] at which the ball's
#: predicted position is tested for reachability.
INTERCEPT_TIMES_S = np.arange(0.0, 4.0 + 1e-9, 1.0 / 30.0)


@dataclass(frozen=True, slots=True)
class Command:
    """What a skill asks of the robot, for k rows."""

    v: np.ndarray  # (k, 2) velocity [m/s]
    th: np.ndarray  # (k,) heading [rad]
    armed: np.ndarray  # (k,) bool


def angle_of(v: np.ndarray) -> np.ndarray:
    """Heading [rad] of (k, 2) vectors."""
    return np.arctan2(v[:, 1], v[:, 0])


def perp(u: np.ndarray) -> np.ndarray:
    """(k, 2) vectors rotated by +90 degrees."""
    return np.stack([-u[:, 1], u[:, 0]], axis=1)


def drive_to(
    p_r: np.ndarray, target: np.ndarray, v_ff: np.ndarray, model: Physics, max_speed_mps: float | None = None
) -> np.ndarray:
    """Velocity [m/s] that brings the robot to ``target`` and then moves with ``v_ff``.

    The speed towards the target is what still allows braking to rest there
    (``sqrt(2 a d)``), at most the robot's top speed (or ``max_speed_mps``).
    """
    d = target - p_r
    dist = np.hypot(d[:, 0], d[:, 1])
    top = model.robot_max_speed_mps if max_speed_mps is None else max_speed_mps
    brake = np.sqrt(2.0 * BRAKE_FRACTION * model.robot_max_accel_mps2 * dist)
    speed = np.minimum(np.minimum(top, brake), ARRIVE_GAIN_PER_S * dist)
    return v_ff + unit(d) * speed[:, None]


def ball_path(p_b: np.ndarray, v_b: np.ndarray, t_s: np.ndarray, model: Physics) -> np.ndarray:
    """Predicted ball positions (k, m, 2) at times ``t_s`` (m,) [s] from now."""
    s = np.hypot(v_b[:, 0], v_b[:, 1])[:, None]
    tt = np.minimum(t_s[None, :], s / model.ball_decel_mps2)
    travel = s * tt - 0.5 * model.ball_decel_mps2 * tt * tt  # [m]
    return p_b[:, None, :] + unit(v_b)[:, None, :] * travel[..., None]


def reach_time_s(dist_m: np.ndarray, model: Physics) -> np.ndarray:
    """Time [s] a robot starting at rest needs to cover ``dist_m`` and stop."""
    v, a = model.robot_max_speed_mps, model.robot_max_accel_mps2 * BRAKE_FRACTION
    cruise = dist_m > v * v / a
    return np.where(cruise, dist_m / v + v / a, 2.0 * np.sqrt(dist_m / a))


def free_ball_velocity(p_r: np.ndarray, p_b: np.ndarray, v_b: np.ndarray, model: Physics) -> np.ndarray:
    """The ball's velocity as a feed-forward term, zero while the ball touches the robot.

    A ball the robot is pushing moves because of the robot; following its
    velocity would be positive feedback that runs the pair off the field.
    """
    gap = np.hypot(*(p_b - p_r).T) - (model.robot_radius_m + model.ball_radius_m)
    return np.where((gap > 0.01)[:, None], v_b, 0.0)


def aim(p_b: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Unit vectors from ball positions (..., 2) to the aim point(s)."""
    return unit(target - p_b)


# --------------------------------------------------------------------- attacker


def goto(p_r, v_r, th_r, p_b, v_b, target, model: Physics) -> Command:
    """Drive to the point BEHIND_M behind the ball on the ball-target line.

    A robot on the wrong side of the ball first drives round it (a waypoint
    DETOUR_M to the side) instead of pushing it away.
    """
    u = aim(p_b, target)
    side_dir = perp(u)
    rel = p_r - p_b
    along = np.sum(rel * u, axis=1)
    side = np.sum(rel * side_dir, axis=1)
    goal_pt = p_b - u * BEHIND_M
    blocked = (along > -0.5 * BEHIND_M) & (np.abs(side) < DETOUR_M)
    sign = np.where(side >= 0, 1.0, -1.0)[:, None]
    detour = p_b + side_dir * sign * DETOUR_M - u * BEHIND_M
    point = np.where(blocked[:, None], detour, goal_pt)
    # No feed-forward of the ball's motion: Goto is for a ball at rest (or
    # nearly); a rolling ball is Inter's job.
    return Command(drive_to(p_r, point, np.zeros_like(v_b), model), angle_of(u), np.zeros(len(p_r), dtype=bool))


def intercept(p_r, v_r, th_r, p_b, v_b, target, model: Physics) -> Command:
    """Meet a rolling ball at the earliest point of its predicted path the robot can reach in time.

    The robot aims to be BEHIND_M behind the predicted ball, on its line to
    the target and facing the target, when the ball gets there; if no point
    of the look-ahead is reachable in time, it heads for the last one (where
    the ball comes to rest, or is at the end of the horizon).
    """
    path = ball_path(p_b, v_b, INTERCEPT_TIMES_S, model)  # (k, m, 2)
    u = unit(target[:, None, :] - path)
    spot = path - u * BEHIND_M
    dist = np.hypot(spot[..., 0] - p_r[:, None, 0], spot[..., 1] - p_r[:, None, 1])
    ok = reach_time_s(dist, model) <= INTERCEPT_TIMES_S[None, :]
    first = np.where(ok.any(axis=1), ok.argmax(axis=1), len(INTERCEPT_TIMES_S) - 1)
    rows = np.arange(len(p_r))
    point = spot[rows, first]
    return Command(drive_to(p_r, point, np.zeros_like(v_b), model), angle_of(u[rows, first]), np.zeros(len(p_r), dtype=bool))


def attack_kick(p_r, v_r, th_r, p_b, v_b, target, model: Physics) -> Command:
    """Final approach: drive the kicker through the ball, armed once aligned with the target.

    The robot closes the sideways offset from the ball-target line while it
    moves forward along that line at up to KICK_APPROACH_MPS relative to the
    ball, slower the further it is off the line (and backwards, away from the
    ball, when it is more than KICK_LATERAL_M off it). It does not go round the
    ball, so a kick started from the wrong side knocks the ball away with the
    robot's body.
    """
    u = aim(p_b, target)
    side_dir = perp(u)
    rel = p_r - p_b
    lateral = np.sum(rel * side_dir, axis=1)  # [m] off the ball-target line
    forward = KICK_APPROACH_MPS * np.clip(1.0 - np.abs(lateral) / KICK_LATERAL_M, -1.0, 1.0)
    v_ff = free_ball_velocity(p_r, p_b, v_b, model)
    v = v_ff + u * forward[:, None] - side_dir * (ARRIVE_GAIN_PER_S * lateral)[:, None]
    th = angle_of(u)
    armed = np.abs(wrap_angle(th_r - th)) < KICK_ALIGN_RAD
    return Command(v, th, armed)


# -------------------------------------------------------------------- deflector


def wait(p_r, v_r, th_r, p_b, v_b, target, model: Physics) -> Command:
    """Stop where the robot is and face the ball."""
    return Command(np.zeros_like(v_r), angle_of(p_b - p_r), np.zeros(len(p_r), dtype=bool))


def _contact_point(p_r, th_r, p_b, v_b, model: Physics) -> np.ndarray:
    """Where the ball's path passes the robot's kicker, or where the ball stops if sooner."""
    u = unit(v_b)
    kicker = p_r + np.stack([np.cos(th_r), np.sin(th_r)], axis=1) * model.contact_offset_m
    s2 = np.sum(v_b * v_b, axis=1)
    rest_m = s2 / (2.0 * model.ball_decel_mps2)
    ahead = np.clip(np.sum((kicker - p_b) * u, axis=1), 0.0, rest_m)
    return p_b + u * ahead[:, None]


def setup(p_r, v_r, th_r, p_b, v_b, target, model: Physics) -> Command:
    """Move the kicker onto the ball's path, heading from there to the target; kicker not armed."""
    c = _contact_point(p_r, th_r, p_b, v_b, model)
    u = aim(c, target)
    point = c - u * model.contact_offset_m
    return Command(drive_to(p_r, point, np.zeros_like(v_b), model), angle_of(u), np.zeros(len(p_r), dtype=bool))


def deflect_kick(p_r, v_r, th_r, p_b, v_b, target, model: Physics) -> Command:
    """One-touch kick: kicker armed, lunging onto the ball's path.

    The heading is the line from where the ball is *now* to the target, so
    the kick is only well aimed once the ball is close to the robot; the
    lunge (KICK_THROUGH_M up the ball's path towards the ball, at full speed)
    adds the robot's velocity to the kicked ball.
    """
    c = _contact_point(p_r, th_r, p_b, v_b, model)
    u = aim(p_b, target)
    point = c - u * model.contact_offset_m - unit(v_b) * KICK_THROUGH_M
    v = drive_to(p_r, point, np.zeros_like(v_b), model)
    th = angle_of(u)
    armed = np.abs(wrap_angle(th_r - th)) < DEFLECT_ALIGN_RAD
    return Command(v, th, armed)
