"""Rendered views of calibration boards, through a known camera (to check calibration).

The board's art (``board_art``: squares at ``px`` pixels each, in a white margin one
square wide) is projected through the camera's pinhole matrix from random poses facing
the camera, then lightly blurred and given sensor noise. Lens distortion is not rendered.
"""

from __future__ import annotations

import cv2
import numpy as np
from numpy.typing import NDArray

from vision.calibrate import BoardSpec
from vision.camera import CameraModel

__all__ = ["board_art", "render_board_views"]


def board_art(board: BoardSpec, px: int = 40) -> NDArray[np.uint8]:
    """The board at ``px`` pixels per square, with a white margin one square wide."""
    if board.kind == "charuco":
        size = ((board.cols + 2) * px, (board.rows + 2) * px)
        return np.asarray(board.charuco_board().generateImage(size, marginSize=px), np.uint8)
    cells = (np.indices((board.rows, board.cols)).sum(axis=0) % 2 == 0).astype(np.uint8) * 255
    art = np.kron(cells, np.ones((px, px), np.uint8))
    return np.asarray(cv2.copyMakeBorder(art, px, px, px, px, cv2.BORDER_CONSTANT, value=255))


def render_board_views(
    board: BoardSpec,
    camera: CameraModel,
    n_views: int,
    rng: np.random.Generator,
    px: int = 40,
    noise_std: float = 2.0,
) -> list[NDArray[np.uint8]]:
    """``n_views`` greyscale views, the board filling about half the frame's width, turned
    up to about 30 degrees about each in-plane axis."""
    art = board_art(board, px)
    s = board.square_m / px  # art pixel -> board metres (the margin's corner at -1 square)
    to_board = np.array(
        [[s, 0.0, 0.5 * s - board.square_m], [0.0, s, 0.5 * s - board.square_m], [0, 0, 1]]
    )
    centre = np.array([board.cols, board.rows, 0.0]) * board.square_m / 2.0
    width_m = board.cols * board.square_m
    views = []
    for _ in range(n_views):
        rvec = rng.uniform([-0.5, -0.5, -0.3], [0.5, 0.5, 0.3])
        rot = np.asarray(cv2.Rodrigues(rvec)[0], np.float64)
        depth = width_m * camera.fx_px / (0.5 * camera.width_px) * rng.uniform(0.8, 1.1)
        shift = rng.uniform(-0.1, 0.1, 2) * width_m
        t = np.array([shift[0], shift[1], depth]) - rot @ centre
        homography = camera.matrix @ np.column_stack([rot[:, 0], rot[:, 1], t]) @ to_board
        size = (camera.width_px, camera.height_px)
        img = cv2.warpPerspective(art, homography, size, flags=cv2.INTER_AREA, borderValue=120)
        soft = cv2.GaussianBlur(img, (0, 0), 0.7).astype(np.float64)
        noisy = soft + rng.normal(0.0, noise_std, soft.shape)
        views.append(np.clip(np.rint(noisy), 0, 255).astype(np.uint8))
    return views
