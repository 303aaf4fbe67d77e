"""Pinhole camera models with OpenCV distortion, calibration files and default cameras.

Image coordinates follow OpenCV: x to the right, y down, the centre of the top-left pixel
at (0, 0), so the image spans [-0.5, width - 0.5] x [-0.5, height - 0.5]. Distortion
coefficients are in OpenCV's order (k1, k2, p1, p2[, k3[, k4, k5, k6[, s1..s4[, tx, ty]]]]).

Calibration files are OpenCV ``FileStorage`` documents (YAML, JSON or XML, chosen by the
file's extension) with the keys the OpenCV calibration sample writes: ``image_width``,
``image_height``, ``camera_matrix`` and ``distortion_coefficients``, plus an optional
``avg_reprojection_error``. ROS ``camera_info`` files (matrices written as
``{rows, cols, data}`` maps) are read too.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

__all__ = [
    "ARDRONE2_BOTTOM",
    "ARDRONE2_FRONT",
    "SITL_DOWNWARD",
    "SITL_FORWARD",
    "CalibrationError",
    "CameraModel",
    "read_calibration",
    "write_calibration",
]

_DIST_LENGTHS = (0, 4, 5, 8, 12, 14)
_SUFFIXES = (".yaml", ".yml", ".json", ".xml")
_UNDISTORT_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-10)


class CalibrationError(ValueError):
    """A calibration file is missing, unreadable or holds values that make no camera."""


@dataclass(frozen=True)
class CameraModel:
    """Intrinsics of one camera at one image size, plus its lens distortion."""

    width_px: int
    height_px: int
    fx_px: float
    fy_px: float
    cx_px: float
    cy_px: float
    dist_coeffs: tuple[float, ...] = ()
    name: str = ""

    def __post_init__(self) -> None:
        if self.width_px <= 0 or self.height_px <= 0:
            raise ValueError(
                f"camera size must be positive, got {self.width_px}x{self.height_px} px"
            )
        for field, value in (("fx_px", self.fx_px), ("fy_px", self.fy_px)):
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{field} must be a positive focal length in pixels, got {value}")
        if not (math.isfinite(self.cx_px) and math.isfinite(self.cy_px)):
            raise ValueError(f"principal point must be finite, got ({self.cx_px}, {self.cy_px})")
        if len(self.dist_coeffs) not in _DIST_LENGTHS:
            raise ValueError(
                f"dist_coeffs must hold one of {_DIST_LENGTHS} OpenCV coefficients, "
                f"got {len(self.dist_coeffs)}"
            )
        if not all(math.isfinite(c) for c in self.dist_coeffs):
            raise ValueError(f"dist_coeffs must be finite, got {self.dist_coeffs}")

    @classmethod
    def from_diagonal_fov(
        cls, width_px: int, height_px: int, diagonal_fov_deg: float, name: str = ""
    ) -> CameraModel:
        """An ideal pinhole (square pixels, centred, no distortion) with this diagonal FOV."""
        if not 0.0 < diagonal_fov_deg < 180.0:
            raise ValueError(f"diagonal_fov_deg must be in (0, 180), got {diagonal_fov_deg}")
        half_diag = 0.5 * math.hypot(width_px, height_px)
        f = half_diag / math.tan(math.radians(diagonal_fov_deg) / 2.0)
        return cls(width_px, height_px, f, f, (width_px - 1) / 2.0, (height_px - 1) / 2.0, (), name)

    @functools.cached_property
    def matrix(self) -> NDArray[np.float64]:
        """The 3x3 camera matrix K (read-only: copy it to change it)."""
        return _frozen(
            [[self.fx_px, 0.0, self.cx_px], [0.0, self.fy_px, self.cy_px], [0.0, 0.0, 1.0]]
        )

    @functools.cached_property
    def distortion(self) -> NDArray[np.float64]:
        """Distortion coefficients as the (1, N) array OpenCV expects (five zeros if none;
        read-only)."""
        return _frozen([self.dist_coeffs or (0.0,) * 5])

    @property
    def has_distortion(self) -> bool:
        return any(c != 0.0 for c in self.dist_coeffs)

    @property
    def diagonal_fov_deg(self) -> float:
        """Diagonal field of view of the ideal pinhole with these focal lengths."""
        half_w = 0.5 * self.width_px / self.fx_px
        half_h = 0.5 * self.height_px / self.fy_px
        return math.degrees(2.0 * math.atan(math.hypot(half_w, half_h)))

    def undistort_px(self, points_px: NDArray[np.float64]) -> NDArray[np.float64]:
        """Observed pixels (Nx2) -> where an ideal pinhole with the same K would see them."""
        pts = np.asarray(points_px, dtype=np.float64).reshape(-1, 1, 2)
        if not self.has_distortion:
            return pts.reshape(-1, 2).copy()
        out = cv2.undistortPoints(
            pts, self.matrix, self.distortion, R=None, P=self.matrix, criteria=_UNDISTORT_CRITERIA
        )
        return np.asarray(out, dtype=np.float64).reshape(-1, 2)

    def distort_px(self, ideal_px: NDArray[np.float64]) -> NDArray[np.float64]:
        """Ideal pinhole pixels (Nx2) -> where this lens puts them (inverse of undistort_px)."""
        pts = np.asarray(ideal_px, dtype=np.float64).reshape(-1, 2)
        if not self.has_distortion:
            return pts.copy()
        rays = np.column_stack([pts, np.ones(len(pts))]) @ np.linalg.inv(self.matrix).T
        zero = np.zeros(3)
        out, _ = cv2.projectPoints(rays, zero, zero, self.matrix, self.distortion)
        return np.asarray(out, dtype=np.float64).reshape(-1, 2)

    def scaled_to(self, width_px: int, height_px: int) -> CameraModel:
        """The same camera delivering frames of another size (same aspect ratio)."""
        if (width_px, height_px) == (self.width_px, self.height_px):
            return self
        sx, sy = width_px / self.width_px, height_px / self.height_px
        if width_px <= 0 or height_px <= 0 or abs(sx / sy - 1.0) > 0.01:
            raise ValueError(
                f"camera {self.name or '?'} is calibrated at {self.width_px}x{self.height_px}; "
                f"frames of {width_px}x{height_px} have another aspect ratio: recalibrate or "
                "resize the frames"
            )
        return replace(
            self,
            width_px=width_px,
            height_px=height_px,
            fx_px=self.fx_px * sx,
            fy_px=self.fy_px * sy,
            cx_px=(self.cx_px + 0.5) * sx - 0.5,
            cy_px=(self.cy_px + 0.5) * sy - 0.5,
        )


# The SITL cameras: ideal pinholes with the AR.Drone 2.0's nominal fields of view.
SITL_FORWARD = CameraModel.from_diagonal_fov(640, 360, 92.0, "sitl_forward")
SITL_DOWNWARD = CameraModel.from_diagonal_fov(320, 240, 64.0, "sitl_downward")

# AR.Drone 2.0 as streamed by its SDK 2 (both cameras delivered at 640x360), calibrated by
# the ardrone_autonomy ROS driver (AutonomyLab, data/camera_info/ardrone_{front,bottom}.yaml).
ARDRONE2_FRONT = CameraModel(
    640,
    360,
    569.883158064802,
    568.007065238522,
    331.403348466206,
    135.879365106014,
    (-0.526629354780687, 0.274357114262035, 0.0211426202132638, -0.0063942451330052, 0.0),
    "ardrone2_front",
)
ARDRONE2_BOTTOM = CameraModel(
    640,
    360,
    700.490828918144,
    701.654116650887,
    319.508832099787,
    218.740253550967,
    (0.0182389759532889, 0.0520276742502367, 0.00651075732801101, 0.000183496184521575, 0.0),
    "ardrone2_bottom",
)


def write_calibration(
    path: str | Path, camera: CameraModel, reprojection_error_px: float | None = None
) -> Path:
    """Write ``camera`` as an OpenCV calibration file; the format follows the extension."""
    out = Path(path)
    _check_suffix(out)
    storage = cv2.FileStorage(str(out), cv2.FILE_STORAGE_WRITE)
    try:
        storage.write("image_width", camera.width_px)
        storage.write("image_height", camera.height_px)
        storage.write("camera_matrix", camera.matrix)
        storage.write("distortion_coefficients", camera.distortion)
        if reprojection_error_px is not None:
            storage.write("avg_reprojection_error", float(reprojection_error_px))
        if camera.name:
            storage.write("camera_name", camera.name)
    finally:
        storage.release()
    return out


def read_calibration(path: str | Path) -> CameraModel:
    """Read an OpenCV (or ROS camera_info) calibration file; raise CalibrationError if bad."""
    src = Path(path)
    _check_suffix(src)
    if not src.is_file():
        raise CalibrationError(f"{src}: no such calibration file")
    try:
        storage = cv2.FileStorage(str(src), cv2.FILE_STORAGE_READ)
    except (cv2.error, SystemError) as exc:
        cause = " ".join(str(exc.__cause__ or exc).split())  # OpenCV's message, on one line
        raise CalibrationError(f"{src}: not a valid OpenCV calibration file ({cause})") from exc
    try:
        if not storage.isOpened():
            raise CalibrationError(f"{src}: OpenCV could not open the file")
        return _camera_from_storage(storage, src)
    finally:
        storage.release()


def _check_suffix(path: Path) -> None:
    if path.suffix.lower() not in _SUFFIXES:
        raise CalibrationError(
            f"{path}: calibration files must end in one of {', '.join(_SUFFIXES)}"
        )


def _camera_from_storage(storage: cv2.FileStorage, src: Path) -> CameraModel:
    width = _read_number(storage.getNode("image_width"), "image_width", src)
    height = _read_number(storage.getNode("image_height"), "image_height", src)
    k = _read_matrix(storage.getNode("camera_matrix"), "camera_matrix", src)
    if k.shape != (3, 3):
        raise CalibrationError(f"{src}: camera_matrix must be 3x3, got {k.shape}")
    dist_node = storage.getNode("distortion_coefficients")
    dist = (
        ()
        if dist_node.isNone()
        else tuple(
            float(c) for c in _read_matrix(dist_node, "distortion_coefficients", src).ravel()
        )
    )
    name_node = storage.getNode("camera_name")
    name = name_node.string() if name_node.isString() else src.stem
    try:
        return CameraModel(int(width), int(height), k[0, 0], k[1, 1], k[0, 2], k[1, 2], dist, name)
    except ValueError as exc:
        raise CalibrationError(f"{src}: {exc}") from exc


def _read_number(node: cv2.FileNode, key: str, src: Path) -> float:
    if node.isNone() or not (node.isInt() or node.isReal()):
        raise CalibrationError(f"{src}: missing or non-numeric '{key}'")
    return float(node.real())


def _read_matrix(node: cv2.FileNode, key: str, src: Path) -> NDArray[np.float64]:
    """An opencv-matrix node, a ROS {rows, cols, data} map, or a flat/nested sequence."""
    if node.isNone():
        raise CalibrationError(f"{src}: missing '{key}'")
    values: Any
    if node.isMap() and not node.getNode("type_id").isNone():
        values = node.mat()
    elif node.isMap():
        rows = _read_number(node.getNode("rows"), f"{key}.rows", src)
        cols = _read_number(node.getNode("cols"), f"{key}.cols", src)
        flat = _read_sequence(node.getNode("data"), f"{key}.data", src)
        if len(flat) != int(rows) * int(cols):
            raise CalibrationError(f"{src}: '{key}' holds {len(flat)} values, not {rows}x{cols}")
        values = np.array(flat).reshape(int(rows), int(cols))
    else:
        values = np.array(_read_sequence(node, key, src))
    matrix = np.asarray(values, dtype=np.float64)
    if matrix.size == 0 or not np.all(np.isfinite(matrix)):
        raise CalibrationError(f"{src}: '{key}' is empty or not finite")
    return matrix.reshape(3, 3) if key == "camera_matrix" and matrix.size == 9 else matrix


def _read_sequence(node: cv2.FileNode, key: str, src: Path) -> list[float]:
    if not node.isSeq():
        raise CalibrationError(f"{src}: '{key}' must be a matrix or a list of numbers")
    out: list[float] = []
    for i in range(node.size()):
        item = node.at(i)
        if item.isSeq():
            out.extend(_read_sequence(item, key, src))
        elif item.isInt() or item.isReal():
            out.append(float(item.real()))
        else:
            raise CalibrationError(f"{src}: '{key}' holds a non-numeric entry")
    return out


def _frozen(values: object) -> NDArray[np.float64]:
    """A read-only float64 array (shared by every caller of a cached property)."""
    out = np.array(values, dtype=np.float64)
    out.flags.writeable = False
    return out
