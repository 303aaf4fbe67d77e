"""Check a decoded fiducial against its surroundings on the marker (a context check).

Sixteen bits decode; what surrounds them is known too: the pad's white margin round the
big code, the small code nested in its crossbar, the H's black cells above and below the
small code. An H painted on a dark square, or a copy of one code cut out of context, gets
the bits right and the surroundings wrong.

The image around the fiducial is resampled into the face's own coordinates (through the
homography of its four corners), about 12-40 px per fiducial side, and compared with the
art there: on pixels away from any edge of the art, the image is mapped to [0, 1] with
the fiducial's own black and white levels, and the mean absolute difference from the art
is the score (0 agrees, 1 is the negative). Pixels off the face (the ground) or off the
image do not count; too few pixels left means there is nothing to check.

At that resolution the code nested in a host is only a few pixels; ``vision.cells``
checks it by mean levels over areas instead.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from vision.marker import PadLayout, render_window

__all__ = ["MAX_CONTEXT_SCORE", "context_score", "prepare_context"]

MAX_CONTEXT_SCORE = 0.3
_WINDOW = 1.5  # the window's side, in fiducial sides
_MIN_PIXELS = 12
_KERNEL = np.ones((3, 3), np.uint8)
_CANVAS_PX = tuple(range(12, 41, 4))  # the fiducial's side on the canvas, by its size


def prepare_context(layout: PadLayout) -> None:
    """Build every canvas ``context_score`` can ask for, so none is built mid-flight."""
    for fid in layout.fiducials:
        for n in _CANVAS_PX:
            _canvas(layout, fid.marker_id, n)


def context_score(
    grey: NDArray[np.uint8], corners_px: NDArray[np.float64], layout: PadLayout, marker_id: int
) -> float | None:
    """Disagreement of the fiducial's surroundings with the art, or None if unverifiable."""
    d = corners_px[[1, 2, 3, 0]] - corners_px
    side_px = float(np.sqrt(d[:, 0] ** 2 + d[:, 1] ** 2).mean())
    n = int(min(_CANVAS_PX[-1], max(_CANVAS_PX[0], 4 * round(side_px / 4))))
    canvas = _canvas(layout, marker_id, n)
    homography = cv2.getPerspectiveTransform(
        layout.corners_2d[marker_id].astype(np.float32), corners_px.astype(np.float32)
    )
    observed, valid = _resample(grey, homography @ canvas.to_face, canvas.size)
    flat, ok = observed.ravel(), valid.ravel()
    black, white = canvas.own_black[ok[canvas.own_black]], canvas.own_white[ok[canvas.own_white]]
    if len(black) < 3 or len(white) < 3:
        return None
    lo, hi = float(flat[black].mean()), float(flat[white].mean())
    keep = ok[canvas.context]
    if hi - lo < 8.0 or int(keep.sum()) < _MIN_PIXELS:
        return None
    level = np.clip((flat[canvas.context[keep]] - lo) / (hi - lo), 0.0, 1.0)
    return float(np.abs(level - canvas.expected[keep]).mean())


@dataclass(frozen=True)
class _Canvas:
    """The art round one fiducial, as flat pixel indices of a size x size canvas."""

    size: int
    to_face: NDArray[np.float64]  # canvas pixel -> face metres (homogeneous)
    own_black: NDArray[np.intp]  # on its own code, away from edges
    own_white: NDArray[np.intp]
    context: NDArray[np.intp]  # off its own code (or on codes nested in it), away from edges
    expected: NDArray[np.float64]  # 0 (black) or 1 (white) at each context pixel


@functools.lru_cache(maxsize=256)
def _canvas(layout: PadLayout, marker_id: int, n: int) -> _Canvas:
    fid = layout.by_id[marker_id]
    face = layout.face(fid.face)
    ppm = n / fid.side_m
    size = round(_WINDOW * n)
    centre = layout.corners_2d[marker_id].mean(axis=0)
    u0 = round((centre[0] + face.width_m / 2) * ppm - size / 2)
    v0 = round((face.height_m / 2 - centre[1]) * ppm - size / 2)
    art, inside = render_window(layout, fid.face, (u0, v0), (size, size), ppm)
    white = (art > 127).astype(np.uint8)
    uniform = (cv2.erode(white, _KERNEL) == white) & (cv2.dilate(white, _KERNEL) == white)
    uniform &= cv2.erode(inside.astype(np.uint8), _KERNEL).astype(np.bool_)
    to_face = np.array(
        [
            [1.0 / ppm, 0.0, (u0 + 0.5) / ppm - face.width_m / 2],
            [0.0, -1.0 / ppm, face.height_m / 2 - (v0 + 0.5) / ppm],
            [0.0, 0.0, 1.0],
        ]
    )
    own = _square_mask(layout.corners_2d[marker_id], to_face, size)
    nested = np.zeros_like(own)
    for other in layout.fiducials:
        pts = layout.corners_2d[other.marker_id]
        smaller = other.face == fid.face and other.side_m < fid.side_m
        if smaller and _within(pts, layout.corners_2d[marker_id]):
            grown = pts.mean(axis=0) + (8.0 / 6.0) * (pts - pts.mean(axis=0))
            nested |= _square_mask(grown, to_face, size)
    is_white = white.astype(np.bool_).ravel()
    mine = (own & ~nested & uniform).ravel()
    context = np.flatnonzero((inside & (~own | nested) & uniform).ravel())
    return _Canvas(
        size,
        to_face,
        np.flatnonzero(mine & ~is_white),
        np.flatnonzero(mine & is_white),
        context,
        is_white[context].astype(np.float64),
    )


def _square_mask(
    quad_face: NDArray[np.float64], to_face: NDArray[np.float64], size: int
) -> NDArray[np.bool_]:
    to_canvas = np.linalg.inv(to_face)
    pts = np.column_stack([quad_face, np.ones(4)]) @ to_canvas.T
    pts = pts[:, :2] / pts[:, 2:3]
    mask = np.zeros((size, size), np.uint8)
    cv2.fillConvexPoly(mask, np.round(pts * 16).astype(np.int32), 1, cv2.LINE_8, 4)
    return mask.astype(np.bool_)


def _within(inner: NDArray[np.float64], outer: NDArray[np.float64]) -> bool:
    lo, hi = outer.min(axis=0), outer.max(axis=0)
    return bool(np.all(inner >= lo) and np.all(inner <= hi))


def _resample(
    grey: NDArray[np.uint8], canvas_to_image: NDArray[np.float64], size: int
) -> tuple[NDArray[np.float32], NDArray[np.bool_]]:
    h = w = size
    flags = cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP
    observed = cv2.warpPerspective(grey, canvas_to_image, (w, h), flags=flags)
    mapped = _window_corners(size) @ canvas_to_image.T
    gh, gw = grey.shape
    if all(z > 0 for z in mapped[:, 2].tolist()):  # scalars: no array overhead
        xy = mapped[:, :2] / mapped[:, 2:3]
        if all(0 <= x <= gw - 1 and 0 <= y <= gh - 1 for x, y in xy.tolist()):
            return np.asarray(observed, np.float32), np.ones((h, w), np.bool_)
    mapped_all = _grid(size) @ canvas_to_image.T  # part of the window is off the image
    with np.errstate(divide="ignore", invalid="ignore"):
        x, y = mapped_all[:, 0] / mapped_all[:, 2], mapped_all[:, 1] / mapped_all[:, 2]
    inside = (mapped_all[:, 2] > 0) & (x >= 0) & (y >= 0) & (x <= gw - 1) & (y <= gh - 1)
    return np.asarray(observed, np.float32), inside.reshape(h, w)


@functools.lru_cache(maxsize=64)
def _window_corners(size: int) -> NDArray[np.float64]:
    """The outer corners of a size x size canvas, homogeneous (read-only)."""
    w = h = size
    corners = np.array(
        [[-0.5, -0.5, 1], [w - 0.5, -0.5, 1], [w - 0.5, h - 0.5, 1], [-0.5, h - 0.5, 1]]
    )
    corners.flags.writeable = False
    return corners


@functools.lru_cache(maxsize=64)
def _grid(size: int) -> NDArray[np.float64]:
    ys, xs = np.mgrid[0:size, 0:size]
    return np.column_stack([xs.ravel(), ys.ravel(), np.ones(size * size)]).astype(np.float64)
