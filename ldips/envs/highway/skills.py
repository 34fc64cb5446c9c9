"""The passer's skills: controllers from the ego's state to a meta-action.

Stage: actuation. Takes the skill the policy chose, the ego's own controller
state (speed, cruise set point, current and target lane) and what it sees in
each lane (:class:`~ldips.envs.highway.sim.LaneView`); returns one of
highway-env's discrete meta-actions (``highway_scenario.LANE_LEFT`` ...
``SLOWER``), applied for the next decision period.

The ego's low-level controller (highway-env's ``MDPVehicle``) tracks a
cruise set point and a target lane; it never brakes for a car ahead. A skill
must: ``Follow`` and ``Return`` slow down for the car ahead, ``Cruise`` and
``Pass`` do not. One meta-action per decision means a lane change and a
speed change take two decisions.

* ``Cruise``: hold the cruise speed in the current lane.
* ``Follow``: stay in lane, keep a safe time gap behind the car ahead.
* ``Pass``: move to the passing lane, then accelerate to the passing speed.
* ``Return``: merge back into the home lane once the slot beside is clear;
  until then drop back behind (or pull ahead of) the home-lane car in the
  way. Once merging, keep a safe gap behind whatever is ahead there.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

from ldips.envs.highway.scenario import (
    FASTER,
    HOME_LANE,
    IDLE,
    LANE_LEFT,
    LANE_RIGHT,
    PASS_LANE,
    SLOWER,
)

#: Action names in code order (``Task.actions``).
SKILLS: tuple[str, ...] = ("Cruise", "Follow", "Pass", "Return")
CRUISE, FOLLOW, PASS, RETURN = range(4)


class _View(Protocol):
    gap_front_m: float
    v_front_mps: float
    gap_rear_m: float
    v_rear_mps: float


@dataclass(frozen=True, slots=True)
class SkillConfig:
    """Set points of the skill controllers."""

    cruise_speed_mps: float = 30.0
    pass_speed_mps: float = 35.0  # the top of the ego's speed grid
    time_gap_s: float = 1.5  # Follow's time headway, as highway-env's IDM
    standstill_gap_m: float = 8.0
    gap_gain_per_s: float = 0.5  # m/s of speed per m of gap error
    deadband_mps: float = 2.5  # half the 5 m/s spacing of the ego's set points
    # Return's own check that the home-lane slot is free: gap >= merge_gap_m +
    # merge_time_s * (closing speed), ahead and behind.
    merge_gap_m: float = 4.0
    merge_time_s: float = 1.0


DEFAULT_SKILLS = SkillConfig()


def follow_speed(view: _View, v_ego_mps: float, cfg: SkillConfig) -> float:
    """Speed [m/s] that closes the gap to the car ahead to ``d0 + T v`` (a simple ACC law)."""
    wanted_m = cfg.standstill_gap_m + cfg.time_gap_s * v_ego_mps
    return view.v_front_mps + cfg.gap_gain_per_s * (view.gap_front_m - wanted_m)


def _track(target_speed_mps: float, wanted_mps: float, cfg: SkillConfig) -> int:
    """The speed meta-action that moves the cruise set point towards ``wanted``."""
    if wanted_mps > target_speed_mps + cfg.deadband_mps:
        return FASTER
    if wanted_mps < target_speed_mps - cfg.deadband_mps:
        return SLOWER
    return IDLE


def skill_action(
    skill: int,
    *,
    v_ego_mps: float,
    set_point_mps: float,
    lane: int,
    target_lane: int,
    views: Sequence[_View],
    cfg: SkillConfig = DEFAULT_SKILLS,
) -> int:
    """The meta-action of ``skill`` in this state.

    ``views[k]`` is what the ego sees in lane k (0 passing, 1 home);
    ``lane`` is the lane the ego is in, ``target_lane`` the one its lateral
    controller steers to; ``set_point_mps`` is its current cruise set point.
    """
    if skill == CRUISE:
        return _track(set_point_mps, cfg.cruise_speed_mps, cfg)
    if skill == FOLLOW:
        # Like highway-env's IDM during a lane change: respect both lanes' leaders.
        wanted = min(
            cfg.cruise_speed_mps,
            follow_speed(views[lane], v_ego_mps, cfg),
            follow_speed(views[target_lane], v_ego_mps, cfg),
        )
        return _track(set_point_mps, wanted, cfg)
    if skill == PASS:
        if target_lane != PASS_LANE:
            return LANE_LEFT
        action = _track(set_point_mps, cfg.pass_speed_mps, cfg)
        return IDLE if action == SLOWER else action  # Pass never brakes
    if skill == RETURN:
        if target_lane != HOME_LANE:
            home = views[HOME_LANE]
            front_clear = home.gap_front_m >= cfg.merge_gap_m + cfg.merge_time_s * max(
                0.0, v_ego_mps - home.v_front_mps
            )
            rear_clear = home.gap_rear_m >= cfg.merge_gap_m + cfg.merge_time_s * max(
                0.0, home.v_rear_mps - v_ego_mps
            )
            if front_clear and rear_clear:
                return LANE_RIGHT
            # Not clear: pull ahead of a car at our rear, else drop back behind the one
            # ahead; never faster than the passing lane allows.
            slot = cfg.pass_speed_mps if front_clear else follow_speed(home, v_ego_mps, cfg)
            wanted = min(slot, follow_speed(views[lane], v_ego_mps, cfg))
            return _track(set_point_mps, wanted, cfg)
        wanted = min(
            cfg.cruise_speed_mps,
            follow_speed(views[lane], v_ego_mps, cfg),
            follow_speed(views[HOME_LANE], v_ego_mps, cfg),
        )
        return _track(set_point_mps, wanted, cfg)
    raise ValueError(f"unknown skill code {skill}")
