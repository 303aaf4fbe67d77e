"""Camera geometry for control: image offsets to body motion, and the pad on the ground.

Frames as in :mod:`control.signals`: image ``u`` right, ``v`` down in [-1, 1]; body FRD
from the foot point; the *level* frame is the body frame with roll and pitch removed
(forward along the heading, right, down).

A camera is described by the tangents of its half fields of view (so a normalised image
offset ``u`` is the ray slope ``u * tan_half_u``), its tilt below the nose (0 ahead,
90 straight down with the image's top towards the nose) and its position on the body.
The defaults are the simulator's mounts (``sim.render.FORWARD_MOUNT``: 640x360, 92 degrees
diagonal, 5 degrees down, 0.17 m ahead and 0.05 m above the foot point;
``DOWNWARD_MOUNT``: 320x240, 64 degrees diagonal, 0.03 m above the foot point).

**Image motion and body motion.** For both cameras, flying right moves the marker left in
the image and flying forward moves it down (the downward camera's top is the nose; the
forward camera looks at a pad below the horizon). So the body velocity that moves the
marker along the image direction (du, dv) is ``(forward, right) = (dv, -du)``
(:func:`body_from_image`), and a body velocity moves the marker along
``(du, dv) = (-right, forward)`` (:func:`image_from_body`); a clockwise yaw moves the
forward camera's marker left. Scales (which depend on height) are positive and left out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from control.signals import CameraName

__all__ = [
    "DOWN_GEOMETRY",
    "FORWARD_GEOMETRY",
    "CameraGeometry",
    "body_from_image",
    "image_from_body",
    "level_from_body",
    "pad_offset_level",
]


@dataclass(frozen=True)
class CameraGeometry:
    """One camera as control sees it (see the module docstring)."""

    tan_half_u: float  # tan of the half horizontal field of view
    tan_half_v: float  # tan of the half vertical field of view
    tilt_down_deg: float
    position_body_m: tuple[float, float, float]  # FRD from the foot point

    def __post_init__(self) -> None:
        for name in ("tan_half_u", "tan_half_v"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.0 < value < 20.0):
                raise ValueError(f"CameraGeometry.{name} must be a tangent in (0, 20), got {value}")
        if not (math.isfinite(self.tilt_down_deg) and -90.0 <= self.tilt_down_deg <= 90.0):
            raise ValueError(
                f"CameraGeometry.tilt_down_deg must be in [-90, 90], got {self.tilt_down_deg}"
            )
        pos = self.position_body_m
        if len(pos) != 3 or not all(math.isfinite(c) for c in pos):
            raise ValueError(f"CameraGeometry.position_body_m must be 3 finite metres, got {pos}")


def _from_diagonal(width: int, height: int, diagonal_deg: float) -> tuple[float, float]:
    focal = 0.5 * math.hypot(width, height) / math.tan(math.radians(diagonal_deg) / 2.0)
    return 0.5 * width / focal, 0.5 * height / focal


FORWARD_GEOMETRY = CameraGeometry(*_from_diagonal(640, 360, 92.0), 5.0, (0.17, 0.0, -0.05))
DOWN_GEOMETRY = CameraGeometry(*_from_diagonal(320, 240, 64.0), 90.0, (0.0, 0.0, -0.03))


def body_from_image(camera: CameraName, du: float, dv: float) -> tuple[float, float]:
    """(forward, right) body velocity direction that moves the marker along (du, dv)."""
    del camera  # the same for both mounts (module docstring); kept for other mounts
    return dv, -du


def image_from_body(camera: CameraName, forward: float, right: float) -> tuple[float, float]:
    """(du, dv) image direction the marker moves in when the vehicle flies (forward, right)."""
    del camera
    return -right, forward


def _ray_level(
    geom: CameraGeometry, u: float, v: float, roll_rad: float, pitch_rad: float
) -> tuple[float, float, float]:
    """The ray through image point (u, v) in the level frame (not normalised)."""
    x, y = u * geom.tan_half_u, v * geom.tan_half_v
    t = math.radians(geom.tilt_down_deg)
    ct, st = math.cos(t), math.sin(t)
    # R_body_from_camera: x_cam -> right, y_cam (image down) -> (-sin t, 0, cos t),
    # z_cam (optical axis) -> (cos t, 0, sin t).
    bf, br, bd = ct - y * st, x, st + y * ct
    if not (math.isfinite(roll_rad) and math.isfinite(pitch_rad)):
        return bf, br, bd
    return level_from_body(bf, br, bd, roll_rad, pitch_rad)


def level_from_body(
    f: float, r: float, d: float, roll_rad: float, pitch_rad: float
) -> tuple[float, float, float]:
    """A body-frame (forward, right, down) vector in the level frame (roll and pitch
    removed; the yaw-pitch-roll rotation without its yaw). NaN angles count as level."""
    roll = roll_rad if math.isfinite(roll_rad) else 0.0
    pitch = pitch_rad if math.isfinite(pitch_rad) else 0.0
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    return (
        cp * f + sp * sr * r + sp * cr * d,
        cr * r - sr * d,
        -sp * f + cp * sr * r + cp * cr * d,
    )


def pad_offset_level(
    geom: CameraGeometry,
    u: float,
    v: float,
    foot_height_m: float,
    roll_rad: float = math.nan,
    pitch_rad: float = math.nan,
    max_range_m: float = 30.0,
) -> tuple[float, float] | None:
    """The pad centre relative to the foot point, (forward, right) metres in the level frame.

    ``foot_height_m`` is the foot point's height above the pad's plane. Roll and pitch
    (NaN = unknown, taken as level) rotate the ray. None when the ray does not meet the
    plane ahead within ``max_range_m`` or an input is not finite.
    """
    if not (math.isfinite(u) and math.isfinite(v) and math.isfinite(foot_height_m)):
        return None
    f, r, d = _ray_level(geom, u, v, roll_rad, pitch_rad)
    pf, pr, pd = geom.position_body_m
    depth = foot_height_m - pd  # camera height above the pad plane (pd is FRD down)
    if depth <= 0.0 or d <= 1e-6:
        return None
    scale = depth / d
    fwd, right = pf + scale * f, pr + scale * r
    if not (math.isfinite(fwd) and math.isfinite(right)) or math.hypot(fwd, right) > max_range_m:
        return None
    return fwd, right
