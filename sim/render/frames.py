"""Frame conventions of the renderer: the one module that owns the camera's frames.

It extends :mod:`sim.vehicle.frames`, which owns the world and body frames:

* **World**: NED, the floor at ``down_m == 0`` (see :mod:`sim.vehicle.frames`).
* **Body**: FRD (forward, right, down) at the vehicle's foot point; attitude is the
  Z-Y-X Euler sequence yaw, pitch, roll of :mod:`sim.vehicle.frames`.
* **Camera**: OpenCV's: x right and y down in the image, z forward along the optical axis.
  A camera is mounted by its position in the body frame and its tilt below the body's
  forward axis: 0 looks straight ahead, 90 degrees straight down with the image's top edge
  towards the nose (as the AR.Drone's bottom camera).
* **Pad**: :mod:`vision.marker`'s: origin at the pad centre, x towards the art's right edge,
  y towards its top edge, z out of the printed face. On the landing box the pad lies on the
  top face, art top towards the box's own north (NED north at ``box_yaw_rad == 0``; the box
  turns clockwise seen from above for a positive yaw, as the vehicle does).

Rotations are named by their frames, ``R_a_from_b`` maps vectors of frame b into frame a
(``v_a = R_a_from_b @ v_b``); a transform ``(R_a_from_b, t)`` maps points,
``p_a = R_a_from_b @ p_b + t``.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from sim.vehicle.frames import heading_to_ned, ned_to_heading, wrap_angle_rad

__all__ = [
    "Matrix",
    "camera_from_ned",
    "heading_to_ned",
    "ned_from_body",
    "ned_from_pad",
    "ned_to_heading",
    "rotation_body_from_camera",
    "wrap_angle_rad",
]

Matrix = NDArray[np.float64]


def ned_from_body(roll_rad: float, pitch_rad: float, yaw_rad: float) -> Matrix:
    """``R_ned_from_body`` of a Z-Y-X (yaw, pitch, roll) attitude."""
    cr, sr = math.cos(roll_rad), math.sin(roll_rad)
    cp, sp = math.cos(pitch_rad), math.sin(pitch_rad)
    cy, sy = math.cos(yaw_rad), math.sin(yaw_rad)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def rotation_body_from_camera(tilt_down_rad: float) -> Matrix:
    """``R_body_from_camera`` of a camera looking ``tilt_down_rad`` below the nose.

    Its columns are the camera's axes in the body frame: x = right; y and z turn in the
    forward-down plane (z = forward at tilt 0, down at tilt pi/2, where y points aft so the
    image's top edge is towards the nose).
    """
    c, s = math.cos(tilt_down_rad), math.sin(tilt_down_rad)
    return np.array([[0.0, -s, c], [1.0, 0.0, 0.0], [0.0, c, s]])


def ned_from_pad(box_yaw_rad: float) -> Matrix:
    """``R_ned_from_pad`` for a pad lying face up on a box turned by ``box_yaw_rad``."""
    c, s = math.cos(box_yaw_rad), math.sin(box_yaw_rad)
    return np.array([[-s, c, 0.0], [c, s, 0.0], [0.0, 0.0, -1.0]])


def camera_from_ned(
    position_ned_m: tuple[float, float, float],
    attitude_rad: tuple[float, float, float],
    mount_position_body_m: tuple[float, float, float],
    r_body_from_camera: Matrix,
) -> tuple[Matrix, NDArray[np.float64], NDArray[np.float64]]:
    """The camera of a vehicle at a pose: ``(R_camera_from_ned, t, camera position NED)``.

    ``position_ned_m`` is the foot point, ``attitude_rad`` is (roll, pitch, yaw); a world
    point maps into the camera frame as ``R @ p_ned + t``.
    """
    r_ned_body = ned_from_body(*attitude_rad)
    eye = np.asarray(position_ned_m, dtype=np.float64) + r_ned_body @ np.asarray(
        mount_position_body_m, dtype=np.float64
    )
    r_cam_ned = r_body_from_camera.T @ r_ned_body.T
    return r_cam_ned, -r_cam_ned @ eye, eye
