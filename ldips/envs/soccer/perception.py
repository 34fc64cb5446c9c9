"""Perception: what the robot's software believes the state is, from delayed, noisy camera frames.

Stage: perception. Takes the true :class:`~ldips.envs.soccer.physics.World`
once per control step and returns a :class:`Seen` state (same fields as the
world's: robot position, velocity, heading; ball position, velocity) that the
policy's inputs and the skills are computed from, while the true state keeps
driving the physics.

The model is an SSL vision pipeline: overhead cameras report robot and ball
positions and the robot's heading ``vision_latency_steps`` control steps late
(exposure, transmission, processing), with Gaussian noise; a tracker
smooths positions and estimates velocities with an alpha-beta filter (a
steady-state constant-velocity Kalman filter), so velocities are noisy and
lag behind changes such as a kick or a bounce. The heading is used as
measured. Nothing here predicts the latency away: the robot's software was
written for the simulator and does not know it is there.

With a profile whose perception is perfect (``Physics.perfect_perception``)
no tracker is made and the skills see the world itself.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ldips.envs import noise
from ldips.envs.soccer.physics import Physics, World, wrap_angle


@dataclass(frozen=True, slots=True)
class Seen:
    """The believed state of a batch (fresh arrays, one row per episode)."""

    p_r: np.ndarray  # (n, 2) [m]
    v_r: np.ndarray  # (n, 2) [m/s]
    th_r: np.ndarray  # (n,) [rad]
    p_b: np.ndarray  # (n, 2) [m]
    v_b: np.ndarray  # (n, 2) [m/s]

    def __len__(self) -> int:
        return len(self.p_r)


@dataclass(slots=True)
class Tracker:
    """Delay line of true states and the filter's estimates, one row per episode.

    Mutable like :class:`World`: :func:`observe` updates it, :meth:`select`
    keeps the rows still running.
    """

    # Frames not yet delivered, oldest first: (p_r (n, 2), th_r (n,), p_b (n, 2)).
    frames: list[tuple[np.ndarray, np.ndarray, np.ndarray]]
    p_r: np.ndarray  # estimates
    v_r: np.ndarray
    th_r: np.ndarray  # the last heading measured
    p_b: np.ndarray
    v_b: np.ndarray

    @classmethod
    def create(cls, world: World) -> Tracker:
        """A tracker that has followed the world up to now: it starts on the true state."""
        return cls([], world.p_r.copy(), world.v_r.copy(), world.th_r.copy(), world.p_b.copy(), world.v_b.copy())

    def select(self, keep: np.ndarray) -> None:
        """Keep only the rows where ``keep`` selects."""
        self.frames = [(p[keep], th[keep], b[keep]) for p, th, b in self.frames]
        self.p_r, self.v_r, self.th_r = self.p_r[keep], self.v_r[keep], self.th_r[keep]
        self.p_b, self.v_b = self.p_b[keep], self.v_b[keep]

    def copy(self) -> Tracker:
        """An independent copy (for look-ahead)."""
        return Tracker(
            [(p.copy(), th.copy(), b.copy()) for p, th, b in self.frames],
            self.p_r.copy(), self.v_r.copy(), self.th_r.copy(), self.p_b.copy(), self.v_b.copy(),
        )


def make_tracker(world: World, physics: Physics) -> Tracker | None:
    """The tracker for ``world`` under ``physics``; ``None`` when perception is perfect."""
    return None if physics.perfect_perception else Tracker.create(world)


def observe(tracker: Tracker, world: World, physics: Physics) -> Seen:
    """This control step's believed state; advances the tracker in place.

    The frame taken now is delivered ``vision_latency_steps`` steps later;
    until the first frame arrives the tracker only predicts (as a real one
    does between frames). Noise is keyed by the step the frame was taken at,
    so it belongs to the episode, not to the batch.
    """
    tracker.frames.append((world.p_r.copy(), world.th_r.copy(), world.p_b.copy()))
    dt, a, b = physics.dt_s, physics.tracker_alpha, physics.tracker_beta
    if len(tracker.frames) <= physics.vision_latency_steps:
        tracker.p_r = tracker.p_r + tracker.v_r * dt
        tracker.p_b = tracker.p_b + tracker.v_b * dt
    else:
        p_r, th_r, p_b = tracker.frames.pop(0)
        # One draw per frame: ball x, y, robot x, y, heading.
        e = noise.normal(world.noise_seed, world.step - physics.vision_latency_steps, noise.SEEN, 5)
        p_b = p_b + physics.ball_vision_sd_m * e[:, 0:2]
        p_r = p_r + physics.robot_vision_sd_m * e[:, 2:4]
        th_r = wrap_angle(th_r + physics.heading_vision_sd_rad * e[:, 4])
        tracker.th_r = th_r
        tracker.p_r, tracker.v_r = _alpha_beta(tracker.p_r, tracker.v_r, p_r, dt, a, b)
        tracker.p_b, tracker.v_b = _alpha_beta(tracker.p_b, tracker.v_b, p_b, dt, a, b)
    return Seen(tracker.p_r.copy(), tracker.v_r.copy(), tracker.th_r.copy(), tracker.p_b.copy(), tracker.v_b.copy())


def _alpha_beta(x: np.ndarray, v: np.ndarray, z: np.ndarray, dt: float, alpha: float, beta: float):  # noqa: ANN202
    """One alpha-beta filter step: predict with constant velocity, correct by the residual."""
    pred = x + v * dt
    r = z - pred
    return pred + alpha * r, v + (beta / dt) * r
