"""Pilot sticks (MANUAL_CONTROL #69) and precision-landing targets (LANDING_TARGET #149).

MANUAL_CONTROL axes: ``x`` forward, ``y`` right, ``r`` yaw (clockwise) in -1000..1000,
``z`` throttle 0..1000 with 500 holding altitude. Values beyond ±1000 are clamped. In the
position-hold manual modes full stick is the personality's manual speed; inside the
dead zone an axis reads zero, and all axes at zero hold position. A pilot who goes silent
for longer than the manual timeout has centred sticks.

LANDING_TARGET is recorded as received, with where it puts the target on the ground
(:func:`target_ground_ne`, for the precision landing): PX4 takes a LOCAL_NED position
(``position_valid`` 1), ArduPilot a body-frame offset (MAV_FRAME_BODY_FRD: a position with
``position_valid`` 1, else the angles and distance), turned with the vehicle's attitude as
it was received; a target older than about 2 s is stale.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from control.geometry import level_from_body
from gcs.mavlink.dialect import Message, mav
from sim.autopilot.firmware import ManualLimits
from sim.vehicle import VehicleState, VelocityBody

__all__ = [
    "LANDING_TARGET_STALE_S",
    "LandingTarget",
    "Sticks",
    "decode_landing_target",
    "decode_sticks",
    "stick_command",
    "target_ground_ne",
]

LANDING_TARGET_STALE_S = 2.0


class Sticks(NamedTuple):
    """Stick fractions: forward, right, yaw in [-1, 1]; climb in [-1, 1] (0 = hold)."""

    time_s: float
    forward: float
    right: float
    climb: float
    yaw: float
    buttons: int = 0


class LandingTarget(NamedTuple):
    time_s: float
    target_num: int
    frame: int
    angle_x_rad: float
    angle_y_rad: float
    distance_m: float
    position: tuple[float, float, float] | None  # when position_valid
    ground_ne: tuple[float, float] | None = None  # local north, east (target_ground_ne)

    def is_fresh(self, now_s: float) -> bool:
        return now_s - self.time_s <= LANDING_TARGET_STALE_S


def _axis(value: float, span: float, deadzone: float) -> float:
    fraction = min(max(value / span, -1.0), 1.0)
    return 0.0 if abs(fraction) < deadzone else fraction


def decode_sticks(msg: Message, now_s: float, deadzone: float) -> Sticks:
    return Sticks(
        now_s,
        _axis(float(msg.x), 1000.0, deadzone),
        _axis(float(msg.y), 1000.0, deadzone),
        _axis(float(msg.z) - 500.0, 500.0, deadzone),
        _axis(float(msg.r), 1000.0, deadzone),
        int(msg.buttons),
    )


def stick_command(sticks: Sticks, limits: ManualLimits) -> VelocityBody | None:
    """Velocity the sticks ask for, or None when they are centred (hold)."""
    if not (sticks.forward or sticks.right or sticks.climb or sticks.yaw):
        return None
    climb = sticks.climb * (limits.up_m_s if sticks.climb > 0.0 else limits.down_m_s)
    return VelocityBody(
        sticks.forward * limits.horizontal_m_s,
        sticks.right * limits.horizontal_m_s,
        -climb,
        sticks.yaw * limits.yaw_rate_rad_s,
    )


def decode_landing_target(msg: Message, now_s: float) -> LandingTarget | None:
    """The target a LANDING_TARGET reports, or None if it holds non-finite numbers."""
    angles = (float(msg.angle_x), float(msg.angle_y), float(msg.distance))
    position = None
    if msg.position_valid:
        position = (float(msg.x), float(msg.y), float(msg.z))
        if not all(math.isfinite(v) for v in position):
            return None
    elif not all(math.isfinite(v) for v in angles):
        return None
    return LandingTarget(now_s, int(msg.target_num), int(msg.frame), *angles, position)


def target_ground_ne(
    target: LandingTarget, personality: str, state: VehicleState
) -> tuple[float, float] | None:
    """Where ``target`` lies (local north, east) as each firmware reads it: PX4 a LOCAL_NED
    position only, ArduPilot a MAV_FRAME_BODY_FRD offset from the vehicle in ``state``
    (its position, else its line of sight ``(-tan(angle_y), tan(angle_x), 1)`` scaled to
    the distance). None for what the firmware would not use."""
    if personality == "px4":
        if target.frame != mav.MAV_FRAME_LOCAL_NED or target.position is None:
            return None
        return target.position[0], target.position[1]
    if target.frame != mav.MAV_FRAME_BODY_FRD:
        return None
    if target.position is not None:
        f, r, d = target.position
    else:
        los = (-math.tan(target.angle_y_rad), math.tan(target.angle_x_rad), 1.0)
        norm = math.sqrt(sum(v * v for v in los))
        f, r, d = (v * target.distance_m / norm for v in los)
    lf, lr, _ = level_from_body(f, r, d, state.roll_rad, state.pitch_rad)
    c, s = math.cos(state.yaw_rad), math.sin(state.yaw_rad)
    north, east = state.north_m + lf * c - lr * s, state.east_m + lf * s + lr * c
    return (north, east) if math.isfinite(north) and math.isfinite(east) else None
