"""SET_POSITION_TARGET_LOCAL_NED (#84): decoding, validation, and the vehicle command.

``type_mask`` bits that are set mark fields to *ignore* (bits 0–2 position, 3–5 velocity,
6–8 acceleration, 9 force, 10 yaw, 11 yaw rate). Supported: a full position and/or a full
velocity, with yaw or yaw rate or neither, e.g. velocity + yaw rate 0x5C7 (MAVSDK's body
velocity), velocity + yaw 0x9C7 (MAVSDK's NED velocity), velocity only 0xDC7, position +
yaw 0x9F8, position only 0xDF8. Partial position or velocity groups, accelerations and the
legacy bits above 11 are rejected.

Frames: LOCAL_NED (1) — absolute position, NED velocity; LOCAL_OFFSET_NED (7) — position
relative to the vehicle; BODY_NED (8) and BODY_OFFSET_NED (9) — position offset and
velocity in the heading frame (forward, right, down), yaw relative in 9. Which frames a
personality takes is :attr:`sim.autopilot.firmware.Firmware.setpoint_frames`.

A setpoint is *rejected* (never clamped) when a field it uses is NaN or infinite or beyond
the sanity bounds; finite values within them are clamped to the personality's speed limits,
and then to the vehicle's own. Position and velocity together fly to the position (the
velocity feed-forward is not modelled); yaw rate with a position target is ignored.
"""

from __future__ import annotations

import math
from typing import NamedTuple

from gcs.mavlink.dialect import Message, mav
from sim.autopilot.firmware import SpeedLimits
from sim.vehicle import PositionNed, VehicleCommand, VehicleState, VelocityBody, VelocityNed
from sim.vehicle.frames import heading_to_ned, wrap_angle_rad

__all__ = ["ResolvedSetpoint", "SetpointBounds", "decode_setpoint", "setpoint_command"]

_POS, _VEL, _ACC = 0x007, 0x038, 0x1C0
_YAW, _YAW_RATE = 0x400, 0x800
_KNOWN_BITS = 0xFFF
_BODY_FRAMES = frozenset({mav.MAV_FRAME_BODY_NED, mav.MAV_FRAME_BODY_OFFSET_NED})
_OFFSET_FRAMES = _BODY_FRAMES | {mav.MAV_FRAME_LOCAL_OFFSET_NED}
_MAX_YAW_RAD = 100.0


class SetpointBounds(NamedTuple):
    """Sanity bounds: a setpoint beyond them is rejected."""

    speed_m_s: float
    yaw_rate_rad_s: float
    distance_m: float


class ResolvedSetpoint(NamedTuple):
    """A validated setpoint, resolved against the vehicle state when it arrived."""

    time_s: float
    frame: int
    position_ned: tuple[float, float, float] | None
    velocity: tuple[float, float, float] | None  # NED, or (forward, right, down) if body
    body: bool
    yaw_rad: float | None  # absolute heading target
    yaw_rate_rad_s: float | None

    @property
    def is_velocity(self) -> bool:
        """A velocity target (ArduPilot times these out; position targets never)."""
        return self.position_ned is None


def _group(mask: int, bits: int, name: str) -> bool | str:
    """Whether a field group is used, or why its mask is not supported."""
    ignored = mask & bits
    if ignored == bits:
        return False
    if ignored == 0:
        return True
    return f"partial {name} mask"


def _mask_usage(mask: int) -> tuple[bool, bool] | str:
    if mask & ~_KNOWN_BITS:
        return f"type_mask 0x{mask:X} unsupported"
    if mask & _ACC != _ACC:
        return "accelerations unsupported"
    position, velocity = _group(mask, _POS, "position"), _group(mask, _VEL, "velocity")
    for used in (position, velocity):
        if isinstance(used, str):
            return used
    if not (position or velocity):
        return "no position or velocity"
    return bool(position), bool(velocity)


def _finite(msg: Message, names: tuple[str, ...]) -> str | None:
    for name in names:
        if not math.isfinite(getattr(msg, name)):
            return f"{name} is {getattr(msg, name)}"
    return None


def _check_bounds(msg: Message, used: tuple[bool, bool], bounds: SetpointBounds) -> str | None:
    position, velocity = used
    names = (("x", "y", "z") if position else ()) + (("vx", "vy", "vz") if velocity else ())
    names += () if msg.type_mask & _YAW else ("yaw",)
    names += () if msg.type_mask & _YAW_RATE else ("yaw_rate",)
    bad = _finite(msg, names)
    if bad is not None:
        return bad
    if velocity and math.sqrt(msg.vx**2 + msg.vy**2 + msg.vz**2) > bounds.speed_m_s:
        return "speed out of range"
    if not msg.type_mask & _YAW_RATE and abs(msg.yaw_rate) > bounds.yaw_rate_rad_s:
        return "yaw rate out of range"
    if not msg.type_mask & _YAW and abs(msg.yaw) > _MAX_YAW_RAD:
        return "yaw out of range"
    if position and max(abs(msg.x), abs(msg.y), abs(msg.z)) > bounds.distance_m:
        return "position out of range"
    return None


def _clamp_velocity(
    v: tuple[float, float, float], limits: SpeedLimits
) -> tuple[float, float, float]:
    a, b, down = v
    norm = math.hypot(a, b)
    if norm > limits.horizontal_m_s:
        a, b = a * limits.horizontal_m_s / norm, b * limits.horizontal_m_s / norm
    return a, b, min(max(down, -limits.up_m_s), limits.down_m_s)


def _resolve_position(msg: Message, state: VehicleState) -> tuple[float, float, float]:
    if msg.coordinate_frame not in _OFFSET_FRAMES:
        return float(msg.x), float(msg.y), float(msg.z)
    dn, de = float(msg.x), float(msg.y)
    if msg.coordinate_frame in _BODY_FRAMES:
        dn, de = heading_to_ned(dn, de, state.yaw_rad)
    return state.north_m + dn, state.east_m + de, state.down_m + float(msg.z)


def decode_setpoint(
    msg: Message,
    now_s: float,
    state: VehicleState,
    frames: frozenset[int],
    limits: SpeedLimits,
    bounds: SetpointBounds,
) -> ResolvedSetpoint | str:
    """The setpoint a SET_POSITION_TARGET_LOCAL_NED asks for, or why it is rejected."""
    if msg.coordinate_frame not in frames:
        return f"frame {msg.coordinate_frame} unsupported"
    used = _mask_usage(int(msg.type_mask))
    if isinstance(used, str):
        return used
    problem = _check_bounds(msg, used, bounds)
    if problem is not None:
        return problem
    position = _resolve_position(msg, state) if used[0] else None
    velocity = None
    if used[1]:
        velocity = _clamp_velocity((float(msg.vx), float(msg.vy), float(msg.vz)), limits)
    yaw = None if msg.type_mask & _YAW else float(msg.yaw)
    if yaw is not None and msg.coordinate_frame == mav.MAV_FRAME_BODY_OFFSET_NED:
        yaw += state.yaw_rad
    rate = None if (msg.type_mask & _YAW_RATE or yaw is not None) else float(msg.yaw_rate)
    if position is not None and yaw is None:
        yaw = state.yaw_rad  # hold the heading it had when the target arrived
    body = msg.coordinate_frame in _BODY_FRAMES
    return ResolvedSetpoint(now_s, int(msg.coordinate_frame), position, velocity, body, yaw, rate)


def setpoint_command(
    sp: ResolvedSetpoint, state: VehicleState, yaw_gain_per_s: float
) -> VehicleCommand:
    """The vehicle command that tracks a setpoint from the current state."""
    if sp.position_ned is not None:
        heading = sp.yaw_rad if sp.yaw_rad is not None else state.yaw_rad
        return PositionNed(*sp.position_ned, wrap_angle_rad(heading))
    if sp.yaw_rad is not None:
        rate = yaw_gain_per_s * wrap_angle_rad(sp.yaw_rad - state.yaw_rad)
    else:
        rate = sp.yaw_rate_rad_s or 0.0
    a, b, down = sp.velocity if sp.velocity is not None else (0.0, 0.0, 0.0)
    if sp.body:
        return VelocityBody(a, b, down, rate)
    return VelocityNed(a, b, down, rate)
