"""Ground truth of a frame: where the pad and every fiducial really are in the image.

Points are projected through the camera model the frame was delivered with (its lens
distortion included when the frame has it), so they compare directly with a detector's
output. ``pad_rvec``/``pad_tvec`` are the pad frame in the camera frame, OpenCV's
convention (``x_cam = R(rvec) x_pad + tvec``), as :class:`vision.detect.Detection` reports.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from sim.render.clip import NEAR_M
from sim.render.warp import View
from sim.render.world import World
from vision.camera import CameraModel

__all__ = ["GroundTruth", "ground_truth"]

Points = NDArray[np.float64]
_ZERO = np.zeros(3)


@dataclass(frozen=True, eq=False)
class GroundTruth:
    """What a frame shows, exactly. Pad fields are None without a box (or behind the camera)."""

    camera_position_ned: tuple[float, float, float]
    r_camera_from_ned: Points  # 3x3
    pad_rvec: tuple[float, float, float] | None
    pad_tvec: tuple[float, float, float] | None
    pad_corners_px: Points | None  # 4x2: the art's TL, TR, BR, BL; None if any is behind
    pad_center_px: tuple[float, float] | None
    pad_in_view: bool  # all corners inside the image and the pad's face towards the camera
    fiducials_px: dict[int, Points]  # fiducials wholly in front of the camera, facing it


def ground_truth(model: CameraModel, view: View, world: World) -> GroundTruth:
    """Project the world's pad and fiducials into a frame of ``model`` seen from ``view``."""
    position = (float(view.eye[0]), float(view.eye[1]), float(view.eye[2]))
    if not world.box_faces:
        return GroundTruth(position, view.r, None, None, None, None, False, {})
    cam = view.to_camera(world.truth_points_ned)  # centre, 4 pad corners, 4 per fiducial
    in_front = cam[:, 2] > NEAR_M
    px = np.full((len(cam), 2), np.nan)
    if in_front.any():
        projected, _ = cv2.projectPoints(
            cam[in_front].reshape(-1, 1, 3), _ZERO, _ZERO, model.matrix, model.distortion
        )
        px[in_front] = np.asarray(projected, dtype=np.float64).reshape(-1, 2)
    hidden = view.eye[2] >= -1e-4 or world.inside_box(view.eye)
    corners = px[1:5] if in_front[1:5].all() else None
    centre = (float(px[0, 0]), float(px[0, 1])) if in_front[0] else None
    facing = _facing_faces(view, world)
    in_view = corners is not None and not hidden and "top" in facing and _inside(model, corners)
    fiducials: dict[int, Points] = {}
    if not hidden:
        for i, marker_id in enumerate(world.truth_ids):
            rows = slice(5 + 4 * i, 9 + 4 * i)
            if world.fiducial_face[marker_id] in facing and in_front[rows].all():
                fiducials[marker_id] = px[rows].copy()
    rvec, _ = cv2.Rodrigues(view.r @ world.r_ned_from_pad)
    r, t = np.ravel(rvec), cam[0]
    return GroundTruth(
        position, view.r, (float(r[0]), float(r[1]), float(r[2])),
        (float(t[0]), float(t[1]), float(t[2])), corners, centre, bool(in_view), fiducials,
    )  # fmt: skip


def _facing_faces(view: View, world: World) -> set[str]:
    return {
        q.name for q in world.box_faces if float((view.eye - q.origin_ned) @ q.normal_ned) > 1e-5
    }


def _inside(model: CameraModel, px: Points) -> bool:
    return bool(np.all(px >= -0.5) and np.all(px <= [model.width_px - 0.5, model.height_px - 0.5]))
