"""From decoded fiducials to the pad: layout consistency, centre and corners, pose.

* **Consistency.** Each fiducial, with the layout, predicts where every other one must
  be. The larger of two (the better measured) predicts the smaller's corners; they agree
  when the worst corner is within ``tolerance_px + tolerance_fraction * side``. The largest
  group that agrees with one anchor wins; the rest are rejected.
* **Centre and corners.** Fiducials on the pad's face give a homography from the pad plane
  to the image (in undistorted pixels when the lens is known), which places the centre and
  corners without knowing the camera. With wall fiducials only, or with intrinsics and only
  the small nested fiducials in view (far extrapolation), the pose does it.
* **Pose.** ``SOLVEPNP_IPPE_SQUARE`` on each square (both of its solutions), moved into
  the pad frame through the layout; the candidate that best reprojects every inlier corner,
  among those that keep the camera above the floor the box stands on, is refined with
  Levenberg-Marquardt over all of them. (One small square's two solutions reproject
  alike; for a wall code the mirrored one puts the camera under the floor.)

Without intrinsics, checks between faces and wall-only estimates use a nominal camera.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from vision.camera import CameraModel
from vision.fiducials import FiducialObservation
from vision.marker import Fiducial, PadLayout

__all__ = [
    "PadFit",
    "PadPose",
    "consistent_subset",
    "estimate_pad",
    "fit_homography",
    "nominal_camera",
    "top_fiducials_px",
]

_NOMINAL_FOV_DEG = 75.0
# With intrinsics, place the pad through the pose (6 unknowns) rather than a homography (8)
# when only fiducials this many times smaller than the pad are seen: it extrapolates better.
_POSE_LEVER = 3.0
_FLOOR_SLACK_M = 0.05  # a camera this far under the floor is not taken for an error


@dataclass(frozen=True)
class PadPose:
    """The pad frame in the camera frame (OpenCV: x_cam = R(rvec) x_pad + tvec)."""

    rvec: tuple[float, float, float]
    tvec: tuple[float, float, float]
    distance_m: float
    reprojection_error_px: float


@dataclass(frozen=True)
class PadFit:
    """Where the pad is in one frame, before the detector dresses it up as a Detection."""

    center_px: tuple[float, float]
    corners_px: NDArray[np.float64]  # 4x2
    inliers: tuple[FiducialObservation, ...]
    fit_error_px: float
    pose: PadPose | None


def nominal_camera(width_px: int, height_px: int) -> CameraModel:
    """A plausible pinhole for frames of this size, for when no calibration is known."""
    return CameraModel.from_diagonal_fov(width_px, height_px, _NOMINAL_FOV_DEG, "nominal")


def estimate_pad(
    observations: list[FiducialObservation],
    layout: PadLayout,
    image_size: tuple[int, int],
    camera: CameraModel | None = None,
    tolerance_px: float = 3.0,
    tolerance_fraction: float = 0.15,
) -> PadFit | None:
    """The pad from this frame's fiducials, or None if none is usable."""
    known = [o for o in observations if o.marker_id in layout.by_id]
    inliers = consistent_subset(known, layout, image_size, camera, tolerance_px, tolerance_fraction)
    if not inliers:
        return None
    model = camera if camera is not None else nominal_camera(*image_size)
    top = [o for o in inliers if o.face == "top"]
    pose = _solve_pose(inliers, layout, model) if camera is not None or not top else None
    lever = layout.size_m / max(layout.by_id[o.marker_id].side_m for o in inliers)
    if top and (pose is None or lever < _POSE_LEVER):
        center, corners, fit = _from_homography(top, layout, camera)
    elif pose is not None:
        pts = np.vstack([np.zeros((1, 3)), layout.pad_corners_m()])
        projected = _project(model, pose, pts)
        center, corners, fit = projected[0], projected[1:], pose.reprojection_error_px
    else:
        return None
    if not (np.all(np.isfinite(corners)) and np.all(np.isfinite(center))):
        return None
    return PadFit(
        (float(center[0]), float(center[1])),
        corners,
        tuple(inliers),
        fit,
        pose if camera is not None else None,
    )


def top_fiducials_px(
    layout: PadLayout, pad_corners_px: NDArray[np.float64]
) -> dict[int, NDArray[np.float64]]:
    """Where each pad-face fiducial lies in an image showing the pad at these corners."""
    pad = layout.corners_2d[-1].astype(np.float32)
    homography = cv2.getPerspectiveTransform(pad, pad_corners_px.astype(np.float32))
    top = [f.marker_id for f in layout.fiducials if f.face == "top"]
    src = np.vstack([layout.corners_2d[i] for i in top]).reshape(-1, 1, 2)
    pts = np.asarray(cv2.perspectiveTransform(src, homography), dtype=np.float64).reshape(-1, 4, 2)
    return dict(zip(top, pts, strict=True))


def consistent_subset(
    observations: list[FiducialObservation],
    layout: PadLayout,
    image_size: tuple[int, int],
    camera: CameraModel | None = None,
    tolerance_px: float = 3.0,
    tolerance_fraction: float = 0.15,
) -> list[FiducialObservation]:
    """The largest group of observations that agrees with the layout (one per id)."""
    if len(observations) <= 1:
        return list(observations)
    model = camera if camera is not None else nominal_camera(*image_size)
    ranked = sorted(observations, key=lambda o: -o.side_px)
    best: list[FiducialObservation] = []
    best_key = (0, 0.0)
    for anchor in ranked:
        group = [anchor]
        for other in ranked:
            if other.marker_id in {g.marker_id for g in group}:
                continue
            if _agree(anchor, other, layout, model, tolerance_px, tolerance_fraction):
                group.append(other)
        key = (len(group), sum(o.side_px for o in group))
        if key > best_key:
            best, best_key = group, key
    return best


def _agree(
    a: FiducialObservation,
    b: FiducialObservation,
    layout: PadLayout,
    camera: CameraModel,
    tolerance_px: float,
    tolerance_fraction: float,
) -> bool:
    big, small = (a, b) if a.side_px >= b.side_px else (b, a)
    fb, fs = layout.by_id[big.marker_id], layout.by_id[small.marker_id]
    if fb.face == fs.face:
        predicted = _predict_same_face(big, fb, fs, layout)
        slack = 1.0
    else:
        predicted = _predict_via_pose(big, fb, fs, camera, layout)
        slack = 3.0  # the pose of one square, and perhaps a nominal camera
    if predicted is None:
        return False
    error = float(np.max(np.linalg.norm(predicted - small.corners, axis=1)))
    return error <= slack * (tolerance_px + tolerance_fraction * small.side_px)


def _predict_same_face(
    obs: FiducialObservation, src: Fiducial, dst: Fiducial, layout: PadLayout
) -> NDArray[np.float64] | None:
    a = layout.corners_2d[src.marker_id].astype(np.float32)
    homography = cv2.getPerspectiveTransform(a, obs.corners.astype(np.float32))
    pts = cv2.perspectiveTransform(layout.corners_2d[dst.marker_id].reshape(-1, 1, 2), homography)
    out = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
    return out if np.all(np.isfinite(out)) else None


def _predict_via_pose(
    obs: FiducialObservation,
    src: Fiducial,
    dst: Fiducial,
    camera: CameraModel,
    layout: PadLayout,
) -> NDArray[np.float64] | None:
    candidates = _square_poses(obs, src, camera)
    if not candidates:
        return None
    above = [c for c in candidates if not _below_floor(*c, layout)]
    rvec, tvec = (above or candidates)[0]
    pts, _ = cv2.projectPoints(dst.corners_m(), rvec, tvec, camera.matrix, camera.distortion)
    out = np.asarray(pts, dtype=np.float64).reshape(-1, 2)
    return out if np.all(np.isfinite(out)) else None


def _square_poses(
    obs: FiducialObservation, fid: Fiducial, camera: CameraModel
) -> list[tuple[NDArray[np.float64], NDArray[np.float64]]]:
    """Both IPPE_SQUARE solutions for one fiducial, as pad -> camera poses, best first."""
    try:
        n, rvecs, tvecs, _ = cv2.solvePnPGeneric(
            fid.object_points_m(),
            obs.corners,
            camera.matrix,
            camera.distortion,
            flags=cv2.SOLVEPNP_IPPE_SQUARE,
        )
    except cv2.error:
        return []
    r_pm = np.array(fid.rotation)  # marker axes in the pad frame
    c_pm = np.array(fid.centre_m)
    out = []
    for rvec, tvec in zip(rvecs[:n], tvecs[:n], strict=True):
        r_cm, _ = cv2.Rodrigues(rvec)
        r_cp = np.asarray(r_cm) @ r_pm.T
        t_cp = np.ravel(tvec) - r_cp @ c_pm
        rvec_cp, _ = cv2.Rodrigues(r_cp)
        out.append((np.asarray(rvec_cp, np.float64).reshape(3, 1), t_cp.reshape(3, 1)))
    return out


def _solve_pose(
    inliers: list[FiducialObservation], layout: PadLayout, camera: CameraModel
) -> PadPose | None:
    obj = np.vstack([layout.corners_3d[o.marker_id] for o in inliers])
    img = np.vstack([o.corners for o in inliers])
    best: tuple[tuple[bool, float], NDArray[np.float64], NDArray[np.float64]] | None = None
    for obs in sorted(inliers, key=lambda o: -o.side_px)[:2]:
        for rvec, tvec in _square_poses(obs, layout.by_id[obs.marker_id], camera):
            # IPPE's two solutions for one small square reproject alike; the mirrored one
            # of a wall code puts the camera under the floor, where no camera can be
            key = (_below_floor(rvec, tvec, layout), _rms(obj, img, rvec, tvec, camera))
            if best is None or key < best[0]:
                best = (key, rvec, tvec)
    if best is None:
        return None
    (_, err), rvec, tvec = best
    if len(inliers) > 1:
        refined = cv2.solvePnPRefineLM(obj, img, camera.matrix, camera.distortion, rvec, tvec)
        rvec, tvec = np.asarray(refined[0], np.float64), np.asarray(refined[1], np.float64)
        err = _rms(obj, img, rvec, tvec, camera)
    r, t = np.ravel(rvec), np.ravel(tvec)
    if not (np.all(np.isfinite(r)) and np.all(np.isfinite(t))) or t[2] <= 0.0:
        return None
    return PadPose(
        (float(r[0]), float(r[1]), float(r[2])),
        (float(t[0]), float(t[1]), float(t[2])),
        float(np.linalg.norm(t)),
        err,
    )


def _below_floor(rvec: NDArray[np.float64], tvec: NDArray[np.float64], layout: PadLayout) -> bool:
    """Whether this pad -> camera pose puts the camera under the floor the box stands on."""
    rot, _ = cv2.Rodrigues(rvec)
    eye = -np.asarray(rot).T @ np.ravel(tvec)
    return bool(eye[2] < -layout.wall_height_m - _FLOOR_SLACK_M)


def _rms(
    obj: NDArray[np.float64],
    img: NDArray[np.float64],
    rvec: NDArray[np.float64],
    tvec: NDArray[np.float64],
    camera: CameraModel,
) -> float:
    pts, _ = cv2.projectPoints(obj, rvec, tvec, camera.matrix, camera.distortion)
    diff = np.asarray(pts, np.float64).reshape(-1, 2) - img
    return float(math.sqrt(np.mean(np.sum(diff**2, axis=1))))


def _project(camera: CameraModel, pose: PadPose, pts: NDArray[np.float64]) -> NDArray[np.float64]:
    out, _ = cv2.projectPoints(
        pts, np.array(pose.rvec), np.array(pose.tvec), camera.matrix, camera.distortion
    )
    return np.asarray(out, dtype=np.float64).reshape(-1, 2)


def _from_homography(
    top: list[FiducialObservation], layout: PadLayout, camera: CameraModel | None
) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """Pad centre, corners and fit residual (px) from the pad-face fiducials' corners."""
    src = np.vstack([layout.corners_2d[o.marker_id] for o in top])
    dst = np.vstack([o.corners for o in top])
    lens = camera is not None and camera.has_distortion
    if lens:
        assert camera is not None
        dst = camera.undistort_px(dst)
    homography = fit_homography(src, dst)
    if homography is None:
        return np.full(2, np.nan), np.full((4, 2), np.nan), math.inf
    fitted = cv2.perspectiveTransform(src.reshape(-1, 1, 2), homography).reshape(-1, 2)
    fit = float(math.sqrt(np.mean(np.sum((fitted - dst) ** 2, axis=1))))
    pad = np.vstack([np.zeros((1, 2)), layout.corners_2d[-1]])
    pts = np.asarray(
        cv2.perspectiveTransform(pad.reshape(-1, 1, 2), homography), dtype=np.float64
    ).reshape(-1, 2)
    if lens:
        assert camera is not None
        pts = camera.distort_px(pts)
    return pts[0], pts[1:], fit


def fit_homography(
    src: NDArray[np.float64], dst: NDArray[np.float64]
) -> NDArray[np.float64] | None:
    """Least-squares plane homography (normalised DLT) mapping src (Nx2) to dst (Nx2)."""
    if len(src) == 4:
        h = cv2.getPerspectiveTransform(src.astype(np.float32), dst.astype(np.float32))
        return np.asarray(h, dtype=np.float64)
    ts, td = _normaliser(src), _normaliser(dst)
    a = _homogeneous(src) @ ts.T
    b = _homogeneous(dst) @ td.T
    rows = np.zeros((2 * len(src), 9))
    rows[0::2, 0:3], rows[0::2, 6:9] = a, -b[:, 0:1] * a
    rows[1::2, 3:6], rows[1::2, 6:9] = a, -b[:, 1:2] * a
    _, sv, vt = np.linalg.svd(rows)
    if sv[-2] < 1e-12:
        return None
    h = np.linalg.inv(td) @ vt[-1].reshape(3, 3) @ ts
    return np.asarray(h / h[2, 2], dtype=np.float64) if abs(h[2, 2]) > 1e-12 else None


def _homogeneous(pts: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.column_stack([pts, np.ones(len(pts))])


def _normaliser(pts: NDArray[np.float64]) -> NDArray[np.float64]:
    """Hartley normalisation: centroid to the origin, mean distance sqrt(2)."""
    centre = pts.mean(axis=0)
    spread = float(np.mean(np.hypot(*(pts - centre).T))) or 1.0
    s = math.sqrt(2.0) / spread
    return np.array([[s, 0.0, -s * centre[0]], [0.0, s, -s * centre[1]], [0.0, 0.0, 1.0]])
