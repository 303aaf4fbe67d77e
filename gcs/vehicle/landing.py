"""LANDING_TARGET (#149) in each autopilot's expected frame (pure: values in, message out).

- PX4: MAV_FRAME_LOCAL_NED, ``position_valid`` 1, ``x y z`` the pad's position in the
  autopilot's own local frame (its receiver publishes that as the landing target's pose,
  which AUTO.PRECLAND flies to; no landing-target estimator is needed). The body-frame
  offset is turned into the local frame with the vehicle's whole attitude: ignoring a
  0.1 rad tilt would put the pad 0.1 m off at 1 m.
- ArduPilot (AC_PrecLand companion backend): MAV_FRAME_BODY_FRD, ``position_valid`` 1 with
  ``x y z`` the body-frame offset and ``distance`` its length (> 0); the angles are filled
  in too, as ArduPilot reads them without a position: its line of sight is
  ``(-tan(angle_y), tan(angle_x), 1)``, so ``angle_x = atan(right/down)`` and
  ``angle_y = atan(-forward/down)``. ArduPilot forgets a target after about a second or
  two without updates: send at 10 Hz or more.
"""

from __future__ import annotations

import math
import time
from typing import Any

from control.geometry import level_from_body
from gcs.mavlink.dialect import mav
from gcs.vehicle.port import AutopilotKind, LandingTargetBody, VehicleTelemetry

__all__ = ["PRECLAND", "land_mode", "landing_target_message"]

PRECLAND = "AUTO.PRECLAND"

_VISION_FIDUCIAL = mav.LANDING_TARGET_TYPE_VISION_FIDUCIAL


def land_mode(kind: AutopilotKind, precision: bool) -> str:
    """The mode a landing asks for: PX4's AUTO.PRECLAND for a precision landing, else
    AUTO.LAND; ArduPilot's LAND either way (its precision landing is PLND_ENABLED's)."""
    if kind is AutopilotKind.PX4:
        return PRECLAND if precision else "AUTO.LAND"
    return "LAND"


def landing_target_message(
    kind: AutopilotKind, target: LandingTargetBody, snap: VehicleTelemetry, yaw_rad: float
) -> Any:
    """The LANDING_TARGET for ``target`` given the vehicle's latest telemetry."""
    f, r, d = target.forward_m, target.right_m, target.down_m
    if not all(math.isfinite(v) for v in (f, r, d)) or d <= 0.0:
        raise ValueError(f"landing target {target}: needs finite offsets and down_m > 0")
    distance = math.sqrt(f * f + r * r + d * d)
    angle_x, angle_y = math.atan2(r, d), math.atan2(-f, d)
    usec = int(time.time() * 1e6)
    if kind is AutopilotKind.PX4:
        n0, e0, d0 = snap.local_ned_m
        if not all(math.isfinite(v) for v in (n0, e0, d0, yaw_rad)):
            raise ValueError("landing target for PX4: no local position or heading yet")
        lf, lr, ld = level_from_body(f, r, d, snap.telemetry.roll_rad, snap.telemetry.pitch_rad)
        c, s = math.cos(yaw_rad), math.sin(yaw_rad)
        x, y, z = n0 + lf * c - lr * s, e0 + lf * s + lr * c, d0 + ld
        frame = mav.MAV_FRAME_LOCAL_NED
    else:
        x, y, z = f, r, d
        frame = mav.MAV_FRAME_BODY_FRD
    return mav.MAVLink_landing_target_message(
        usec,
        0,
        frame,
        angle_x,
        angle_y,
        distance,
        0.0,
        0.0,
        x,
        y,
        z,
        [1.0, 0.0, 0.0, 0.0],
        _VISION_FIDUCIAL,
        1,
    )
