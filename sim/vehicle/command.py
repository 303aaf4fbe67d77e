"""What the autopilot personality asks the vehicle to do.

A command is one of five small frozen values, all held until the next command arrives:

- :class:`Idle` — motors stopped (disarmed). In the air the vehicle falls.
- :class:`Hold` — hover where you are: the target is captured when the hold begins (the
  horizontal stopping point ``position + velocity * hold_lookahead_s``, the current altitude
  and heading; on the ground, the spot it stands on) and kept while Hold is repeated.
- :class:`PositionNed` — fly to and hold a pose (north, east, down, yaw).
- :class:`VelocityNed` — velocity in NED plus a yaw rate.
- :class:`VelocityBody` — velocity in the heading frame (forward, right, down) plus a yaw
  rate, re-rotated by the current heading every step (as MAV_FRAME_BODY_NED streams are).

Any finite number is accepted and clamped to the vehicle's limits (speed, climb rate, yaw
rate, tilt). **NaN and infinity are rejected**: the constructor raises
:class:`~sim.vehicle.errors.VehicleCommandError`, so a command the vehicle holds never
contains one. The autopilot on the wire turns a rejected setpoint into a hold.

A landed vehicle stays on the ground until a command asks it to climb (a climb-rate
setpoint, or a target above it): that is its take-off.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

from sim.vehicle.errors import VehicleCommandError

__all__ = ["Hold", "Idle", "PositionNed", "VehicleCommand", "VelocityBody", "VelocityNed"]


def _check_finite(command: object) -> None:
    for f in fields(command):  # type: ignore[arg-type]
        value = getattr(command, f.name)
        if not math.isfinite(value):
            raise VehicleCommandError(
                f"{type(command).__name__}.{f.name} must be finite, got {value}; "
                "the command is rejected (send Hold to stop)"
            )


@dataclass(frozen=True, slots=True)
class Idle:
    """Motors stopped."""


@dataclass(frozen=True, slots=True)
class Hold:
    """Hover at the stopping point and heading captured when the hold begins."""


@dataclass(frozen=True, slots=True)
class PositionNed:
    """Fly to and hold this pose (NED, foot point; yaw 0 = north)."""

    north_m: float = 0.0
    east_m: float = 0.0
    down_m: float = 0.0
    yaw_rad: float = 0.0

    def __post_init__(self) -> None:
        _check_finite(self)


@dataclass(frozen=True, slots=True)
class VelocityNed:
    """Velocity in NED (down positive) and a yaw rate (positive clockwise from above)."""

    v_north_m_s: float = 0.0
    v_east_m_s: float = 0.0
    v_down_m_s: float = 0.0
    yaw_rate_rad_s: float = 0.0

    def __post_init__(self) -> None:
        _check_finite(self)


@dataclass(frozen=True, slots=True)
class VelocityBody:
    """Velocity in the heading frame (forward, right, down) and a yaw rate."""

    v_forward_m_s: float = 0.0
    v_right_m_s: float = 0.0
    v_down_m_s: float = 0.0
    yaw_rate_rad_s: float = 0.0

    def __post_init__(self) -> None:
        _check_finite(self)


VehicleCommand = Idle | Hold | PositionNed | VelocityNed | VelocityBody
