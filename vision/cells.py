"""Checks of a decoded fiducial by mean levels over areas of it, for small or unevenly lit
markers where pixel-by-pixel comparison (``vision.verify``) cannot tell.

* ``nested_darkness``: the code nested in a host must be clearly darker than the white
  art beside it. An H drawn on a square decodes as the big code, but has nothing in its
  crossbar; at 20-40 px the nested code is only a few pixels, yet its mean shows.
* ``cell_contrast``: neighbouring cells of opposite colour must be ordered as in the art,
  each pair by a clear margin. Local comparisons survive a smooth highlight across the
  marker, and a pattern the relit search made up (it turns the inside of large black
  areas white) fails them.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from vision.marker import PadLayout, render_window

__all__ = [
    "MIN_CELL_CONTRAST",
    "MIN_NESTED_DARKNESS",
    "cell_contrast",
    "nested_darkness",
    "prepare_cells",
]

MIN_NESTED_DARKNESS = 0.08
MIN_CELL_CONTRAST = 0.9
_NESTED_FROM_PX = 2.0  # nested fiducials narrower than this are not checked


def prepare_cells(layout: PadLayout) -> None:
    """Work out every fiducial's cell art and nested-code probe now, not at first use."""
    for fid in layout.fiducials:
        _probe(layout, fid.marker_id)
        _cell_art(layout, fid.marker_id)


def nested_darkness(
    grey: NDArray[np.uint8], corners_px: NDArray[np.float64], layout: PadLayout, marker_id: int
) -> float | None:
    """How dark the largest fiducial nested in this one looks, or None if unverifiable.

    The nested square's mean level is compared with white rectangles beside its quiet zone
    that share its surroundings (for the helipad: the rest of the H's crossbar), scaled by
    the host's contrast (those flanks against its black border): about 0.6 for the
    helipad, about 0 for an H painted without the nested code, however thick or placed its
    crossbar. Means over areas stay meaningful when the nested code is only a few pixels
    wide or blurred. None when the host nests nothing with such flanks, the nested code
    would be under ``_NESTED_FROM_PX`` wide, or part of the probe is off the image.
    """
    probe = _probe(layout, marker_id)
    side_px = float(np.mean(np.hypot(*(corners_px[[1, 2, 3, 0]] - corners_px).T)))
    if probe is None or side_px * probe.ratio < _NESTED_FROM_PX:
        return None
    homography = np.asarray(
        cv2.getPerspectiveTransform(
            layout.corners_2d[marker_id].astype(np.float32), corners_px.astype(np.float32)
        ),
        dtype=np.float64,
    )
    span = side_px * probe.ratio
    k = 12 if span > 12 else max(math.ceil(span), 3)  # scalars: no array overhead
    nested = _mean_in(grey, homography, probe.nested, k)
    flanks = [_mean_in(grey, homography, f, k) for f in probe.flanks]
    black = _mean_in(grey, homography, probe.border, k)
    if nested is None or black is None or any(f is None for f in flanks):
        return None
    white = float(np.mean([f for f in flanks if f is not None]))
    if white - black < 8.0:
        return None
    return (white - nested) / (white - black)


@dataclass(frozen=True)
class _Probe:
    """Squares on a host fiducial's face (face metres, 4x2, corner order TL TR BR BL)."""

    ratio: float  # the nested fiducial's side over the host's
    nested: NDArray[np.float64]
    flanks: tuple[NDArray[np.float64], ...]  # white squares beside it
    border: NDArray[np.float64]  # a square on the host's black border


@functools.lru_cache(maxsize=32)
def _probe(layout: PadLayout, marker_id: int) -> _Probe | None:
    host = layout.by_id[marker_id]
    outer = layout.corners_2d[marker_id]
    kids = [
        f
        for f in layout.fiducials
        if f.face == host.face
        and f.side_m < host.side_m
        and _within(layout.corners_2d[f.marker_id], outer)
    ]
    if not kids:
        return None
    kid = max(kids, key=lambda f: f.side_m)
    inner = layout.corners_2d[kid.marker_id]
    flanks = _flanks(layout, host.face, inner)
    if not flanks:
        return None
    # a square in the corner cell of the host's black border (a ring one cell wide)
    corner = outer[0] + (outer.mean(axis=0) - outer[0]) / 6.0
    half = 0.05 * host.side_m * np.array([[-1.0, 1.0], [1.0, 1.0], [1.0, -1.0], [-1.0, -1.0]])
    return _Probe(kid.side_m / host.side_m, inner, flanks, corner + half)


def _flanks(
    layout: PadLayout, face: str, inner: NDArray[np.float64]
) -> tuple[NDArray[np.float64], ...]:
    """Rectangles beside a nested code's quiet zone (as long as the code, half the quiet
    zone wide) that are white art and have the same art just beyond their long sides as
    the code has: an H whose crossbar is thinner or off-centre darkens them as much as the
    code's own square, so only the code itself tells them apart."""
    lo, hi = inner.min(axis=0), inner.max(axis=0)
    side = float(hi[0] - lo[0])
    gap, width = side / 6.0, side * 8.0 / 12.0  # the quiet zone is one code cell wide
    out = []
    for axis in (0, 1):
        across = 1 - axis
        for sign in (1.0, -1.0):
            f_lo, f_hi = lo.copy(), hi.copy()
            start = hi[axis] + gap if sign > 0 else lo[axis] - gap - width
            f_lo[axis], f_hi[axis] = start, start + width
            if _art_mean(layout, face, f_lo, f_hi) != 1.0:
                continue
            if all(
                _art_mean(layout, face, *_beyond(f_lo, f_hi, across, s, gap, side))
                == _art_mean(layout, face, *_beyond(lo, hi, across, s, gap, side))
                for s in (1.0, -1.0)
            ):
                out.append(_rect(f_lo, f_hi))
    return tuple(out)


def _beyond(
    lo: NDArray[np.float64],
    hi: NDArray[np.float64],
    axis: int,
    sign: float,
    gap: float,
    side: float,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A strip past one side of a rectangle, from ``gap`` to ``gap + side / 2`` away."""
    s_lo, s_hi = lo.copy(), hi.copy()
    start = hi[axis] + gap if sign > 0 else lo[axis] - gap - side / 2.0
    s_lo[axis], s_hi[axis] = start, start + side / 2.0
    return s_lo, s_hi


def _rect(lo: NDArray[np.float64], hi: NDArray[np.float64]) -> NDArray[np.float64]:
    """An axis-aligned face rectangle's corners: TL, TR, BR, BL (face y up)."""
    return np.array([[lo[0], hi[1]], [hi[0], hi[1]], [hi[0], lo[1]], [lo[0], lo[1]]])


def _art_mean(
    layout: PadLayout, face: str, lo: NDArray[np.float64], hi: NDArray[np.float64]
) -> float | None:
    """The art's mean over a face rectangle (0 black, 1 white), rounded to 0.01; None if
    it leaves the face."""
    spec = layout.face(face)
    ppm = 48.0 / float(min(hi - lo))
    u0 = int(np.floor((lo[0] + spec.width_m / 2) * ppm))
    v0 = int(np.floor((spec.height_m / 2 - hi[1]) * ppm))
    size = (int(np.ceil((hi[0] - lo[0]) * ppm)), int(np.ceil((hi[1] - lo[1]) * ppm)))
    art, inside = render_window(layout, face, (u0, v0), size, ppm)
    art, inside = art[2:-2, 2:-2], inside[2:-2, 2:-2]
    if not np.all(inside):
        return None
    return round(float(np.mean(art)) / 255.0, 2)


@functools.lru_cache(maxsize=16)
def _sample_corners(k: int) -> NDArray[np.float64]:
    """The corner samples of a k x k grid, homogeneous (read-only)."""
    corners = np.array([[0, 0, 1], [k - 1, 0, 1], [k - 1, k - 1, 1], [0, k - 1, 1]], np.float64)
    corners.flags.writeable = False
    return corners


def _mean_in(
    grey: NDArray[np.uint8], face_to_image: NDArray[np.float64], quad: NDArray[np.float64], k: int
) -> float | None:
    """The mean image level over a face square (k x k samples), None if not in the image."""
    span_x, span_y = (quad[1] - quad[0]) / k, (quad[3] - quad[0]) / k
    canvas_to_face = np.array(
        [
            [span_x[0], span_y[0], quad[0, 0] + 0.5 * (span_x[0] + span_y[0])],
            [span_x[1], span_y[1], quad[0, 1] + 0.5 * (span_x[1] + span_y[1])],
            [0.0, 0.0, 1.0],
        ]
    )
    to_image = face_to_image @ canvas_to_face
    mapped = _sample_corners(k) @ to_image.T
    if any(z <= 0 for z in mapped[:, 2].tolist()):  # scalars: no array overhead
        return None
    xy = mapped[:, :2] / mapped[:, 2:3]
    h, w = grey.shape
    if any(x < 0 or y < 0 or x > w - 1 or y > h - 1 for x, y in xy.tolist()):
        return None
    flags = cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP
    return float(np.mean(cv2.warpPerspective(grey, to_image, (k, k), flags=flags)))


def cell_contrast(
    grey: NDArray[np.uint8], corners_px: NDArray[np.float64], layout: PadLayout, marker_id: int
) -> float | None:
    """The fraction of neighbouring cells of opposite colour (in the art) whose levels in
    the image are ordered as in the art by a clear margin, or None if unverifiable.

    Local comparisons survive a smooth highlight across the marker, which global levels do
    not; a pattern made up by the relit search (which turns the inside of large black
    areas white) fails them. Cells the art does not show as one colour throughout (where
    a nested code sits) are left out.
    """
    art = _cell_art(layout, marker_id)
    means = _cell_means(grey, corners_px)
    if means is None:
        return None
    diffs = []
    for a, b in _NEIGHBOURS:
        if np.isfinite(art[a]) and np.isfinite(art[b]) and art[a] != art[b]:
            white, black = (a, b) if art[a] > art[b] else (b, a)
            diffs.append(means[white] - means[black])
    if len(diffs) < 4:
        return None
    values = np.array(diffs)
    scale = float(np.median(np.abs(values)))
    if scale < 4.0:
        return 0.0
    return float(np.mean(values > 0.25 * scale))


def _neighbours() -> tuple[tuple[tuple[int, int], tuple[int, int]], ...]:
    out = []
    for i in range(6):
        for j in range(6):
            if j < 5:
                out.append(((i, j), (i, j + 1)))
            if i < 5:
                out.append(((i, j), (i + 1, j)))
    return tuple(out)


_NEIGHBOURS = _neighbours()
_CELL_PX = 8


@functools.lru_cache(maxsize=32)
def _cell_art(layout: PadLayout, marker_id: int) -> NDArray[np.float64]:
    """The art's colour (0 or 1) over the central half of each of the marker's 6x6 cells,
    in its own corner order; NaN where it is not one colour."""
    fid = layout.by_id[marker_id]
    face = layout.face(fid.face)
    ppm = 6 * _CELL_PX / fid.side_m
    size = (round(face.width_m * ppm), round(face.height_m * ppm))
    art, _ = render_window(layout, fid.face, (0, 0), size, ppm)
    flat = layout.corners_2d[marker_id]
    art_px = np.column_stack(
        [(flat[:, 0] + face.width_m / 2) * ppm - 0.5, (face.height_m / 2 - flat[:, 1]) * ppm - 0.5]
    )
    n = 6 * _CELL_PX
    canvas = np.array([[0, 0], [n, 0], [n, n], [0, n]], np.float32) - 0.5
    to_art = cv2.getPerspectiveTransform(canvas, art_px.astype(np.float32))
    flags = cv2.INTER_NEAREST | cv2.WARP_INVERSE_MAP
    warped = cv2.warpPerspective(art, to_art, (n, n), flags=flags).astype(np.float64) / 255.0
    q = _CELL_PX // 4
    blocks = warped.reshape(6, _CELL_PX, 6, _CELL_PX)[:, q:-q, :, q:-q]
    lo, hi = blocks.min(axis=(1, 3)), blocks.max(axis=(1, 3))
    return np.where(lo == hi, lo, np.nan)


def _cell_means(
    grey: NDArray[np.uint8], corners_px: NDArray[np.float64]
) -> NDArray[np.float64] | None:
    """The image's mean over the central half of each of the marker's 6x6 cells."""
    n = 6 * _CELL_PX
    h, w = grey.shape
    if np.any(corners_px < 0) or np.any(corners_px > [w - 1, h - 1]):
        return None
    canvas = np.array([[0, 0], [n, 0], [n, n], [0, n]], np.float32) - 0.5
    to_image = cv2.getPerspectiveTransform(canvas, corners_px.astype(np.float32))
    flags = cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP
    warped = cv2.warpPerspective(grey, to_image, (n, n), flags=flags).astype(np.float64)
    q = _CELL_PX // 4
    return np.asarray(warped.reshape(6, _CELL_PX, 6, _CELL_PX)[:, q:-q, :, q:-q].mean(axis=(1, 3)))


def _within(inner: NDArray[np.float64], outer: NDArray[np.float64]) -> bool:
    lo, hi = outer.min(axis=0), outer.max(axis=0)
    return bool(np.all(inner >= lo) and np.all(inner <= hi))
