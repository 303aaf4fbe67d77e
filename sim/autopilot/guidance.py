"""Guidance of the automatic behaviours: velocity commands toward a point, at limited speed.

Take-off, landing and return-to-launch fly velocity commands computed here once per
autopilot tick: proportional on the position error with the vehicle loop's own gains,
limited to the personality's speeds (which come from its parameters). Holds are position
commands, which the vehicle model's own position loop tracks.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from sim.vehicle import PositionNed, VehicleState, VelocityLoopConfig, VelocityNed
from sim.vehicle.frames import wrap_angle_rad

__all__ = [
    "Gains",
    "Pose",
    "altitude_hold_m_s",
    "descend_at",
    "fly_to",
    "hold_pose",
    "stopping_down_m",
    "stopping_pose",
]


class Pose(NamedTuple):
    north_m: float
    east_m: float
    down_m: float
    yaw_rad: float


class Gains(NamedTuple):
    """Proportional gains (1/s) and the hold look-aheads (s), from the vehicle's config."""

    position_per_s: float
    altitude_per_s: float
    yaw_per_s: float
    lookahead_s: float  # horizontal: the velocity loop's response time
    vertical_lookahead_s: float  # the airframe's climb-rate lag

    @classmethod
    def of(cls, loop: VelocityLoopConfig, climb_tau_s: float) -> Gains:
        return cls(
            loop.position_p_gain_per_s,
            loop.altitude_p_gain_per_s,
            loop.yaw_p_gain_per_s,
            loop.hold_lookahead_s,
            climb_tau_s,
        )


def stopping_down_m(state: VehicleState, gains: Gains) -> float:
    """The altitude (NED down) a climb or descent stopped now coasts to."""
    return (
        state.down_m
        if state.on_ground
        else state.down_m + state.v_down_m_s * gains.vertical_lookahead_s
    )


def stopping_pose(state: VehicleState, gains: Gains) -> Pose:
    """Where a hold begun now settles: the stopping point and heading."""
    lookahead = 0.0 if state.on_ground else gains.lookahead_s
    return Pose(
        state.north_m + state.v_north_m_s * lookahead,
        state.east_m + state.v_east_m_s * lookahead,
        stopping_down_m(state, gains),
        state.yaw_rad,
    )


def altitude_hold_m_s(state: VehicleState, down_m: float, limit_m_s: float, gains: Gains) -> float:
    """Climb-rate command (NED, down positive) holding an altitude."""
    vd = gains.altitude_per_s * (down_m - state.down_m)
    return min(max(vd, -limit_m_s), limit_m_s)


def hold_pose(pose: Pose) -> PositionNed:
    return PositionNed(pose.north_m, pose.east_m, pose.down_m, pose.yaw_rad)


def _horizontal(
    state: VehicleState, north_m: float, east_m: float, max_m_s: float, gains: Gains
) -> tuple[float, float]:
    vn = gains.position_per_s * (north_m - state.north_m)
    ve = gains.position_per_s * (east_m - state.east_m)
    speed = math.hypot(vn, ve)
    if speed > max_m_s > 0.0:
        vn, ve = vn * max_m_s / speed, ve * max_m_s / speed
    return vn, ve


def _yaw_rate(state: VehicleState, yaw_rad: float, gains: Gains) -> float:
    return gains.yaw_per_s * wrap_angle_rad(yaw_rad - state.yaw_rad)


def fly_to(
    state: VehicleState,
    target: Pose,
    max_horizontal_m_s: float,
    max_up_m_s: float,
    max_down_m_s: float,
    gains: Gains,
) -> VelocityNed:
    """Toward ``target`` at no more than the given speeds."""
    vn, ve = _horizontal(state, target.north_m, target.east_m, max_horizontal_m_s, gains)
    vd = gains.altitude_per_s * (target.down_m - state.down_m)
    vd = min(max(vd, -max_up_m_s), max_down_m_s)
    return VelocityNed(vn, ve, vd, _yaw_rate(state, target.yaw_rad, gains))


def descend_at(state: VehicleState, over: Pose, speed_m_s: float, gains: Gains) -> VelocityNed:
    """Straight down at ``speed_m_s`` above ``over`` (its altitude is ignored)."""
    vn, ve = _horizontal(state, over.north_m, over.east_m, math.inf, gains)
    return VelocityNed(vn, ve, speed_m_s, _yaw_rate(state, over.yaw_rad, gains))
