"""Frame and unit conventions of the vehicle model (the one module that owns them).

World frame: **NED**, a local tangent plane fixed at the origin of the flying area.
``north_m`` and ``east_m`` are horizontal, ``down_m`` is positive *downwards*; the floor is
the plane ``down_m == 0``, so a vehicle 1.5 m up has ``down_m == -1.5``.

Vehicle reference point: the **foot point**, the lowest point of the landing gear, directly
below the centre of the rotors. A vehicle resting on the floor has ``down_m == 0``; resting
on a 0.3 m box it has ``down_m == -0.3``. The rotor plane sits ``rotor_height_m`` above it.

Body frame: **FRD** (forward, right, down). Attitude is the Z-Y-X Euler sequence
``yaw_rad`` (about down, 0 = nose north, positive clockwise seen from above), then
``pitch_rad`` (positive nose up), then ``roll_rad`` (positive right side down). So a
vehicle accelerates *north* with negative pitch and *east* (at zero yaw) with positive roll.

Heading frame: FRD rotated by yaw only (forward and right stay horizontal). "Body-frame"
velocity setpoints (MAVLink ``MAV_FRAME_BODY_NED`` as PX4 and ArduPilot read it) live here.

Angles are radians, wrapped to ``[-pi, pi)`` by :func:`wrap_angle_rad`; times seconds;
speeds metres per second.
"""

from __future__ import annotations

import math

__all__ = [
    "GRAVITY_M_S2",
    "heading_to_ned",
    "height_m",
    "ned_to_heading",
    "wrap_angle_rad",
]

GRAVITY_M_S2 = 9.80665
_TWO_PI = 2.0 * math.pi


def wrap_angle_rad(angle_rad: float) -> float:
    """The same angle in ``[-pi, pi)``."""
    return (angle_rad + math.pi) % _TWO_PI - math.pi


def heading_to_ned(forward: float, right: float, yaw_rad: float) -> tuple[float, float]:
    """Rotate a horizontal (forward, right) vector of the heading frame into (north, east)."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return c * forward - s * right, s * forward + c * right


def ned_to_heading(north: float, east: float, yaw_rad: float) -> tuple[float, float]:
    """Rotate a horizontal (north, east) vector into the heading frame's (forward, right)."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return c * north + s * east, -s * north + c * east


def height_m(down_m: float) -> float:
    """Height above the floor of a NED down coordinate."""
    return -down_m
