"""Camera calibration from views of a chessboard or a ChArUco board (real OpenCV).

Board sizes count **squares** (``rows`` x ``cols``), as printed; a chessboard's inner
corners, which OpenCV's ``findChessboardCorners`` looks for, are one fewer each way.

* Chessboard: ``cv2.findChessboardCorners`` (adaptive threshold, normalised image, fast
  check), then ``cv2.cornerSubPix`` with a window of a third of the corner spacing.
* ChArUco: ``cv2.aruco.CharucoDetector.detectBoard``; a view needs at least six corners
  that are not all on one line, matched to the board with ``CharucoBoard.matchImagePoints``.

``calibrate_views`` runs ``cv2.calibrateCamera`` (five distortion coefficients) on every
usable view and returns the camera with the RMS reprojection error OpenCV reports.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from vision.camera import CalibrationError, CameraModel
from vision.defaults import BOARDS

__all__ = [
    "BOARDS",
    "BoardSpec",
    "BoardView",
    "CalibrationResult",
    "calibrate_views",
    "chessboard_object_points",
    "find_board",
]

_MIN_CHARUCO_CORNERS = 6
_SUBPIX_CRITERIA = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 40, 1e-3)
_CHESS_FLAGS = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_FAST_CHECK


@dataclass(frozen=True)
class BoardSpec:
    """A calibration board: its kind, squares (rows x cols) and their size."""

    kind: str = "chessboard"
    rows: int = 7
    cols: int = 10
    square_m: float = 0.025
    marker_m: float | None = None  # ChArUco marker side (default 0.7 x square_m)
    dictionary: str = "DICT_5X5_100"  # ChArUco markers, an OpenCV cv2.aruco.DICT_* name

    def __post_init__(self) -> None:
        if self.kind not in BOARDS:
            raise ValueError(f"board must be one of {', '.join(BOARDS)}, got {self.kind!r}")
        if self.rows < 3 or self.cols < 3:
            raise ValueError(
                f"a board needs at least 3x3 squares, got {self.rows}x{self.cols}: "
                "count the squares, not the inner corners"
            )
        if self.rows == self.cols and self.kind == "chessboard":
            raise ValueError(
                f"a {self.rows}x{self.cols} chessboard looks the same turned a quarter: "
                "use one with different numbers of rows and columns"
            )
        if not (math.isfinite(self.square_m) and self.square_m > 0.0):
            raise ValueError(f"square_m must be a positive length in metres, got {self.square_m}")
        if self.marker_m is not None and not 0.0 < self.marker_m < self.square_m:
            raise ValueError(
                f"marker_m must be positive and smaller than square_m, got {self.marker_m}"
            )
        if not hasattr(cv2.aruco, self.dictionary) or not self.dictionary.startswith("DICT_"):
            raise ValueError(
                f"unknown ArUco dictionary {self.dictionary!r}; use an OpenCV name "
                "such as DICT_4X4_50, DICT_5X5_100 or DICT_6X6_250"
            )

    @property
    def inner_corners(self) -> tuple[int, int]:
        """OpenCV's pattern size for a chessboard: inner corners (per row, per column)."""
        return (self.cols - 1, self.rows - 1)

    def charuco_board(self) -> cv2.aruco.CharucoBoard:
        dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, self.dictionary))
        marker = self.marker_m if self.marker_m is not None else 0.7 * self.square_m
        return cv2.aruco.CharucoBoard((self.cols, self.rows), self.square_m, marker, dictionary)


@dataclass(frozen=True)
class BoardView:
    """The board found in one image: object points (metres, board frame) and pixels."""

    name: str
    object_points: NDArray[np.float32]  # N x 3
    image_points: NDArray[np.float32]  # N x 2


@dataclass(frozen=True)
class CalibrationResult:
    camera: CameraModel
    rms_px: float  # RMS reprojection error over every corner of every usable view
    used: tuple[str, ...]
    unusable: tuple[str, ...]  # images where no (or too little) board was found


def chessboard_object_points(board: BoardSpec) -> NDArray[np.float32]:
    """The inner corners in the board's plane (z = 0), in the order OpenCV finds them."""
    nx, ny = board.inner_corners
    grid = np.mgrid[0:nx, 0:ny].T.reshape(-1, 2).astype(np.float32)
    return np.column_stack([grid * board.square_m, np.zeros(len(grid), np.float32)])


def find_board(image: NDArray[np.uint8], board: BoardSpec, name: str = "") -> BoardView | None:
    """The board's corners in one image (colour or grey), or None if it is not there."""
    grey = _grey(image)
    if board.kind == "chessboard":
        return _find_chessboard(grey, board, name)
    return _find_charuco(grey, board, name)


def _grey(image: NDArray[np.uint8]) -> NDArray[np.uint8]:
    if image.ndim == 2:
        return image
    code = cv2.COLOR_BGRA2GRAY if image.shape[2] == 4 else cv2.COLOR_BGR2GRAY
    return np.asarray(cv2.cvtColor(image, code), dtype=np.uint8)


def _find_chessboard(grey: NDArray[np.uint8], board: BoardSpec, name: str) -> BoardView | None:
    found, corners = cv2.findChessboardCorners(grey, board.inner_corners, None, _CHESS_FLAGS)
    if not found or corners is None:
        return None
    pts = np.asarray(corners, np.float32).reshape(-1, 2)
    nx = board.inner_corners[0]
    grid = pts.reshape(-1, nx, 2)
    spacing = min(
        float(np.linalg.norm(np.diff(grid, axis=1), axis=2).min()),
        float(np.linalg.norm(np.diff(grid, axis=0), axis=2).min()),
    )
    half = int(np.clip(round(spacing / 3.0), 2, 11))
    window = (half, half)
    refined = cv2.cornerSubPix(grey, pts.reshape(-1, 1, 2), window, (-1, -1), _SUBPIX_CRITERIA)
    image_points = np.asarray(refined, np.float32).reshape(-1, 2)
    return BoardView(name, chessboard_object_points(board), image_points)


def _find_charuco(grey: NDArray[np.uint8], board: BoardSpec, name: str) -> BoardView | None:
    charuco = board.charuco_board()
    detector = cv2.aruco.CharucoDetector(charuco)
    corners, ids, _, _ = detector.detectBoard(grey)
    if ids is None or corners is None or len(ids) < _MIN_CHARUCO_CORNERS:
        return None
    if charuco.checkCharucoCornersCollinear(ids):
        return None
    detected: Any = corners  # one array of points (OpenCV's stub wants a sequence)
    obj, img = charuco.matchImagePoints(detected, ids)
    if obj is None or len(obj) < _MIN_CHARUCO_CORNERS:
        return None
    return BoardView(
        name,
        np.asarray(obj, np.float32).reshape(-1, 3),
        np.asarray(img, np.float32).reshape(-1, 2),
    )


def calibrate_views(
    views: Sequence[BoardView],
    image_size: tuple[int, int],
    unusable: Sequence[str] = (),
    min_views: int = 5,
    name: str = "calibrated",
) -> CalibrationResult:
    """Calibrate from the boards found; raise CalibrationError if there are too few."""
    if len(views) < min_views:
        raise CalibrationError(
            f"only {len(views)} usable view(s) of the board ({len(unusable)} without one); "
            f"calibration needs at least {min_views}: add images showing the whole board "
            "at several angles, or check --board/--rows/--cols"
        )
    w, h = image_size
    rms, k, dist, _, _ = cv2.calibrateCamera(
        [v.object_points for v in views],
        [v.image_points for v in views],
        (w, h),
        None,
        None,
    )
    coeffs = tuple(float(c) for c in np.ravel(dist))
    try:
        camera = CameraModel(
            w, h, float(k[0, 0]), float(k[1, 1]), float(k[0, 2]), float(k[1, 2]), coeffs, name
        )
    except ValueError as exc:
        raise CalibrationError(f"calibration gave no usable camera: {exc}") from exc
    return CalibrationResult(camera, float(rms), tuple(v.name for v in views), tuple(unusable))
