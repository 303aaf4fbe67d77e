"""Decoys for evaluation frames without a pad: squares, H shapes and foreign markers.

Drawn into a float32 grey image, each on a randomly placed, rotated and slightly skewed
quadrilateral; the foreign markers come from other OpenCV dictionaries (5x5, 6x6,
AprilTag 36h11) and from the pad's own dictionary with ids the layout does not use.
"""

from __future__ import annotations

import math
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from vision.marker import helipad_layout

__all__ = ["draw_decoys"]


def draw_decoys(
    grey: NDArray[np.float32],
    rng: np.random.Generator,
    n_squares: int = 6,
    n_h_shapes: int = 3,
    n_markers: int = 4,
) -> None:
    """Draw the decoys into ``grey`` (in place)."""
    scale = min(grey.shape)
    for _ in range(n_squares):
        _draw_square_decoy(grey, rng, scale)
    for _ in range(n_h_shapes):
        _draw_h_decoy(grey, rng, scale)
    for _ in range(n_markers):
        _draw_marker_decoy(grey, rng, scale)


def _random_quad(
    rng: np.random.Generator, shape: tuple[int, int], side: float
) -> NDArray[np.float32]:
    """A randomly placed, rotated and slightly skewed square of about ``side`` pixels."""
    h, w = shape
    centre = rng.uniform([0.1 * w, 0.1 * h], [0.9 * w, 0.9 * h])
    angle = rng.uniform(0, 2 * math.pi)
    unit = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]])
    rot = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    skew = np.eye(2) + rng.uniform(-0.15, 0.15, (2, 2))
    return np.asarray(centre + side * unit @ (rot @ skew).T, dtype=np.float32)


def _paste(grey: NDArray[np.float32], patch: NDArray[Any], quad: NDArray[np.float32]) -> None:
    """Warp a patch (white 255 / black 0) onto the quad, keeping what lies outside it."""
    ph, pw = patch.shape
    src = np.array([[0, 0], [pw, 0], [pw, ph], [0, ph]], dtype=np.float32) - 0.5
    m = cv2.getPerspectiveTransform(src, quad)
    size = (grey.shape[1], grey.shape[0])
    warped = cv2.warpPerspective(patch.astype(np.float32), m, size, flags=cv2.INTER_LINEAR)
    inside = cv2.warpPerspective(np.ones_like(patch, np.float32), m, size, flags=cv2.INTER_LINEAR)
    grey[:] = grey * (1.0 - inside) + warped * inside


def _draw_square_decoy(grey: NDArray[np.float32], rng: np.random.Generator, scale: int) -> None:
    cells = int(rng.integers(4, 9))
    patch = np.full((cells, cells), 255, np.uint8)
    kind = int(rng.integers(0, 3))
    if kind == 0:  # a solid black square on a white margin
        patch[1:-1, 1:-1] = 0
    elif kind == 1:  # a black frame
        patch[1:-1, 1:-1] = 0
        patch[2:-2, 2:-2] = 255
    else:  # a black border round random blotches (a bar code, a tiled floor)
        patch[1:-1, 1:-1] = 0
        patch[2:-2, 2:-2] = rng.integers(0, 2, (cells - 4, cells - 4)).astype(np.uint8) * 255
    side = rng.uniform(0.05, 0.5) * scale
    _paste(
        grey,
        cv2.resize(patch, (cells * 20, cells * 20), interpolation=cv2.INTER_NEAREST),
        _random_quad(rng, grey.shape, side),
    )


def _draw_h_decoy(grey: NDArray[np.float32], rng: np.random.Generator, scale: int) -> None:
    """An 'H' on a square, white on black or black on white, with random proportions."""
    n = 60
    bar = int(rng.integers(8, 16))
    patch = np.full((n, n), 0 if rng.random() < 0.5 else 255, np.uint8)
    ink = 255 - int(patch[0, 0])
    mid = int(rng.integers(20, 40))
    patch[8:-8, 8 : 8 + bar] = ink
    patch[8:-8, n - 8 - bar : n - 8] = ink
    patch[mid - bar // 2 : mid + bar // 2, 8 : n - 8] = ink
    side = rng.uniform(0.1, 0.6) * scale
    _paste(
        grey,
        cv2.resize(patch, (240, 240), interpolation=cv2.INTER_NEAREST),
        _random_quad(rng, grey.shape, side),
    )


def _draw_marker_decoy(grey: NDArray[np.float32], rng: np.random.Generator, scale: int) -> None:
    choices = [
        (cv2.aruco.DICT_5X5_250, 250, 7),
        (cv2.aruco.DICT_6X6_250, 250, 8),
        (cv2.aruco.DICT_APRILTAG_36h11, 587, 8),
        (cv2.aruco.DICT_4X4_1000, 1000, 6),
    ]
    dict_id, count, cells = choices[int(rng.integers(0, len(choices)))]
    dictionary = cv2.aruco.getPredefinedDictionary(dict_id)
    marker_id = int(rng.integers(0, count))
    if dict_id == cv2.aruco.DICT_4X4_1000:
        marker_id = _foreign_id(marker_id)
    bits = cv2.aruco.generateImageMarker(dictionary, marker_id, cells * 20)
    patch = cv2.copyMakeBorder(bits, 20, 20, 20, 20, cv2.BORDER_CONSTANT, value=255)
    side = rng.uniform(0.08, 0.5) * scale * (cells + 2) / cells
    _paste(grey, patch, _random_quad(rng, grey.shape, side))


def _foreign_id(marker_id: int) -> int:
    """An id of the pad's dictionary that the helipad layout does not use."""
    used = set(helipad_layout().by_id)
    while marker_id in used:
        marker_id = (marker_id + 1) % 1000
    return marker_id
