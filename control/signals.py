"""The values that cross into and out of one autonomy tick (the contract between packages).

Pure data, numpy-free. ``gcs`` (the daemon) and ``sim`` (the in-process closed loop) turn
a ``vision`` detection, vehicle telemetry and pilot sticks into these values, call
``control.autonomy.Autonomy.step`` and act on the returned :class:`Decision`.

Frame conventions (this module owns them for ``control``):

- **Image**: ``u`` to the right, ``v`` down, both normalised so the image edges are at
  -1 and +1 and the image centre is 0 (the same as ``vision.detect.Detection.offset``).
- **Body**: ``forward``, ``right``, ``down`` (FRD, as MAVLink's ``MAV_FRAME_BODY_NED``
  velocities); yaw rate positive clockwise seen from above.
- **Local**: ``north``/``east`` metres from the take-off point, ``altitude_m`` above the
  ground under the vehicle (positive up).
- Pilot sticks are deflections in [-1, 1]: ``forward`` (pitch), ``right`` (roll),
  ``up`` (throttle around hover, 0 = hold altitude), ``yaw`` (clockwise).

Every float may arrive as NaN or inf from a broken sensor; the tick treats non-finite
values as missing and never lets them reach a setpoint.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from enum import StrEnum

__all__ = [
    "Authority",
    "CameraName",
    "Decision",
    "Mode",
    "Observation",
    "Phase",
    "PilotInput",
    "Setpoint",
    "Telemetry",
    "VehicleRequest",
    "slowed",
]


class CameraName(StrEnum):
    FORWARD = "forward"
    DOWN = "down"


class Mode(StrEnum):
    """Who flies: the autonomy, the pilot assisted by the field, or the pilot alone."""

    AUTONOMOUS = "autonomous"
    ASSISTIVE = "assistive"
    MANUAL = "manual"


class Authority(StrEnum):
    AUTONOMY = "autonomy"
    PILOT = "pilot"


class Phase(StrEnum):
    """Mission phases."""

    IDLE = "idle"  # on the ground, not started
    TAKEOFF = "takeoff"
    SEARCH = "search"  # climb, yaw scan until the pad is seen
    APPROACH = "approach"  # forward camera, box in the lower-middle cell, until "near"
    SWITCH = "switch"  # camera switch forward -> down
    ALIGN = "align"  # downward camera, centre cell
    DESCEND = "descend"
    LAND = "land"  # the autopilot's own landing over the pad
    LANDED = "landed"
    LOST = "lost"  # pad lost: climb, then back to search
    HOLD = "hold"  # commanded hold (pilot, MQTT, failsafe)
    ABORT = "abort"


class VehicleRequest(StrEnum):
    """A vehicle-level action the shell must perform (beyond streaming the setpoint)."""

    TAKEOFF = "takeoff"  # arm (if needed) and take off to ``Decision.takeoff_altitude_m``
    LAND = "land"  # the autopilot's land mode
    HOLD = "hold"  # the autopilot's hold/loiter (stop streaming)


@dataclass(frozen=True)
class Observation:
    """The pad as one camera saw it in one frame (already translated from ``vision``)."""

    camera: CameraName
    u: float  # pad centre, image-normalised (see module docstring)
    v: float
    area: float  # pad (box) image area / image area, >= 0
    confidence: float  # [0, 1]
    stamp_s: float  # the frame's timestamp (simulated or wall time of the shell)
    distance_m: float | None = None  # camera to pad, when the pose is known


@dataclass(frozen=True)
class Telemetry:
    """What the vehicle reports (NaN where unknown)."""

    stamp_s: float
    altitude_m: float  # above the ground under the vehicle
    north_m: float  # from the take-off point
    east_m: float
    yaw_rad: float  # heading, 0 = north, clockwise
    v_forward_m_s: float
    v_right_m_s: float
    v_down_m_s: float
    armed: bool
    in_air: bool
    battery_fraction: float = float("nan")  # 0..1
    link_ok: bool = True
    # Attitude (NaN when unknown): lets the downward camera's pad offset be corrected for
    # tilt (a 4 degree tilt at 1.2 m moves the pad 8 cm in the image).
    roll_rad: float = float("nan")  # right side down positive
    pitch_rad: float = float("nan")  # nose up positive
    # The link's one-way delay in the autopilot's seconds (half the TIMESYNC round trip; 0:
    # not measured): a command takes this long to act, the telemetry is this old.
    link_delay_s: float = 0.0
    # Whether altitude_m comes from a downward rangefinder (over a raised pad it is then the
    # height above the pad's face). False: above the take-off point (no rangefinder), so
    # over the pad the autonomy takes the pad's height (GuidanceConfig.pad_height_m) off.
    ranged: bool = True


@dataclass(frozen=True)
class PilotInput:
    """One sample of the pilot's sticks, from any source, merged by the shell."""

    forward: float
    right: float
    up: float
    yaw: float
    stamp_s: float
    source: str = "unknown"  # "joystick", "manual_control", "mqtt", "simulated"
    resume_autonomy: bool = False  # the "back to autonomy" button


@dataclass(frozen=True)
class Setpoint:
    """A body-frame velocity setpoint (m/s, rad/s)."""

    forward_m_s: float = 0.0
    right_m_s: float = 0.0
    down_m_s: float = 0.0
    yaw_rate_rad_s: float = 0.0


def slowed(setpoint: Setpoint, limit_m_s: float) -> Setpoint:
    """The setpoint with its horizontal speed scaled down to at most ``limit_m_s``."""
    speed = math.hypot(setpoint.forward_m_s, setpoint.right_m_s)
    if not speed > limit_m_s:
        return setpoint
    k = limit_m_s / speed
    return replace(setpoint, forward_m_s=setpoint.forward_m_s * k, right_m_s=setpoint.right_m_s * k)


@dataclass(frozen=True)
class Decision:
    """The result of one tick: what to stream, and why."""

    setpoint: Setpoint
    phase: Phase
    mode: Mode
    authority: Authority
    camera: CameraName  # the camera the autonomy wants frames from next
    request: VehicleRequest | None = None
    takeoff_altitude_m: float = 1.5
    cell: int | None = None  # image-grid cell of the pad (None = not seen)
    deviation: int = 3  # 0 goal, 1 safe, 2 danger, 3 lost
    rewards: tuple[float, ...] = ()  # one per objective
    reasons: tuple[str, ...] = ()  # why the setpoint is what it is (field, envelope, ...)
    events: tuple[str, ...] = field(default=())  # phase/mode/authority changes this tick
