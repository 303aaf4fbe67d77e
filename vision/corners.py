"""Sub-pixel corners of a decoded square fiducial.

The corners OpenCV returns come from a polygon fitted to a thresholded contour: off by up
to a pixel, and by several at the blunt corners of a marker seen at a shallow angle, where
a corner detector cannot tell along which edge to slide. So for markers big enough, each
of the four outer edges is located instead: at points along its middle 70 %, the image is
sampled across the edge and the point half-way from its dark to its light level found
to a fraction of a pixel; a line is fitted through those points, and neighbouring lines
meet at the corners.
The profiles stay within half a code cell of the edge, inside the black border on one side
and the white quiet zone on the other. Small markers fall back to ``cornerSubPix``.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

__all__ = ["quad_area", "quad_inside", "quad_side", "refine_corners"]

_EDGE_REFINE_FROM_PX = 16.0  # narrower markers have too few edge pixels for line fitting
_STEP_PX = 0.25  # sampling step across an edge
_SUBPIX_CRITERIA = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 30, 0.01)
_NEXT = [1, 2, 3, 0]


def quad_inside(quad: NDArray[np.float64], w: int, h: int, margin: float) -> bool:
    """Whether a 4x2 quadrilateral lies ``margin`` px inside a ``w`` x ``h`` image."""
    xs: list[float] = quad[:, 0].tolist()  # a few scalars: no array overhead
    ys: list[float] = quad[:, 1].tolist()
    return (
        min(xs) >= margin
        and min(ys) >= margin
        and max(xs) <= w - 1 - margin
        and max(ys) <= h - 1 - margin
    )


def quad_side(quad: NDArray[np.float64]) -> float:
    """Mean side length of a 4x2 quadrilateral."""
    (x0, y0), (x1, y1), (x2, y2), (x3, y3) = quad.tolist()  # scalars: no array overhead
    return 0.25 * (
        math.hypot(x1 - x0, y1 - y0)
        + math.hypot(x2 - x1, y2 - y1)
        + math.hypot(x3 - x2, y3 - y2)
        + math.hypot(x0 - x3, y0 - y3)
    )


def quad_area(quad: NDArray[np.float64]) -> float:
    """Area of a 4x2 quadrilateral (shoelace formula, either orientation)."""
    x, y = quad[:, 0], quad[:, 1]
    return 0.5 * abs(float(x @ y[_NEXT] - y @ x[_NEXT]))


def refine_corners(grey: NDArray[np.uint8], quad: NDArray[np.float64]) -> NDArray[np.float64]:
    """Refined corners (4x2) of a dark square on a light quiet zone; the input if refining
    fails or would move a corner implausibly far."""
    widths = _widths(quad)
    cell = float(widths.min()) / 6.0
    if cell * 6.0 >= _EDGE_REFINE_FROM_PX:
        refined = _from_edges(grey, quad, widths / 6.0)
        if refined is not None:
            return refined
    return _subpix(grey, quad, cell)


def _widths(quad: NDArray[np.float64]) -> NDArray[np.float64]:
    """For each edge k (corner k to k+1), the quad's extent perpendicular to it."""
    d = quad[_NEXT] - quad
    unit = d / np.maximum(np.hypot(d[:, 0], d[:, 1]), 1e-9)[:, None]
    normal = np.column_stack([-unit[:, 1], unit[:, 0]])
    far = (quad[[2, 3, 0, 1]] + quad[[3, 0, 1, 2]]) / 2.0 - quad  # to the opposite edge
    return np.asarray(np.abs(np.sum(far * normal, axis=1)), dtype=np.float64)


def _from_edges(
    grey: NDArray[np.uint8], quad: NDArray[np.float64], cells: NDArray[np.float64]
) -> NDArray[np.float64] | None:
    """All four edges at once: sample profiles, find half-way points, fit lines, meet."""
    a, b = quad, quad[_NEXT]
    length = np.hypot(*(b - a).T)
    along = (b - a) / np.maximum(length, 1e-9)[:, None]
    normal = np.column_stack([along[:, 1], -along[:, 0]])
    outward = np.sign(np.sum(normal * ((a + b) / 2 - quad.mean(axis=0)), axis=1))
    normal *= np.where(outward == 0, 1.0, outward)[:, None]  # dark (inside) to light
    reach = min(max(0.45 * float(cells.min()), 1.0), 6.0)  # scalars: no array overhead
    offsets = np.arange(-reach, reach + 1e-9, _STEP_PX)
    count = int(min(max(float(length.min()) / 3, 6.0), 24.0))
    t = np.linspace(0.15, 0.85, count)
    stations = a[:, None, :] + t[None, :, None] * (b - a)[:, None, :]  # 4 x n x 2
    pts = stations[:, :, None, :] + offsets[None, None, :, None] * normal[:, None, None, :]
    flat = pts.reshape(4 * count, len(offsets), 2).astype(np.float32)
    profile = np.asarray(cv2.remap(grey, flat[..., 0], flat[..., 1], cv2.INTER_LINEAR), np.float64)
    lo, hi = profile.min(axis=1), profile.max(axis=1)
    level = (lo + hi) / 2.0
    first = np.argmax(profile >= level[:, None], axis=1)  # first reaching half-way up
    ok = (first > 0) & (hi - lo > 10.0) & (profile[:, -1] > profile[:, 0])
    rows = np.arange(len(first))
    j = np.maximum(first, 1)
    below, over = profile[rows, j - 1], profile[rows, j]
    frac = np.clip((level - below) / np.maximum(over - below, 1e-9), 0.0, 1.0)
    where = offsets[j - 1] + frac * _STEP_PX
    edge = stations.reshape(-1, 2) + where[:, None] * np.repeat(normal, count, axis=0)
    fitted = _fit_lines(edge.reshape(4, count, 2), ok.reshape(4, count))
    if fitted is None:
        return None
    corners = _meet(*fitted)
    limit = max(1.5, 0.5 * float(cells.min()))
    if not np.all(np.isfinite(corners)) or np.any(np.hypot(*(corners - quad).T) > 3 * limit):
        return None
    return corners


def _fit_lines(
    pts: NDArray[np.float64], ok: NDArray[np.bool_]
) -> tuple[NDArray[np.float64], NDArray[np.float64]] | None:
    """Total least squares through each edge's valid points (``pts`` 4 x n x 2, ``ok``
    4 x n): the centroids and the principal directions (4 x 2 each); None when an edge
    has fewer than 4 points."""
    n = ok.sum(axis=1)
    if int(n.min()) < 4:
        return None
    weight = ok[..., None].astype(np.float64)
    centre = (pts * weight).sum(axis=1) / n[:, None]
    d = (pts - centre[:, None, :]) * weight
    sxx = (d[..., 0] ** 2).sum(axis=1)
    syy = (d[..., 1] ** 2).sum(axis=1)
    sxy = (d[..., 0] * d[..., 1]).sum(axis=1)
    angle = 0.5 * np.arctan2(2.0 * sxy, sxx - syy)
    return centre, np.column_stack([np.cos(angle), np.sin(angle)])


def _meet(centre: NDArray[np.float64], direction: NDArray[np.float64]) -> NDArray[np.float64]:
    """Corner k where line k-1 meets line k (NaN where they are parallel)."""
    p0, pd = centre[[3, 0, 1, 2]], direction[[3, 0, 1, 2]]
    q0, qd = centre, direction
    det = qd[:, 0] * pd[:, 1] - pd[:, 0] * qd[:, 1]
    r = q0 - p0
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(np.abs(det) < 1e-9, np.nan, (qd[:, 0] * r[:, 1] - qd[:, 1] * r[:, 0]) / det)
    return np.asarray(p0 + s[:, None] * pd, dtype=np.float64)


def _subpix(grey: NDArray[np.uint8], pts: NDArray[np.float64], cell: float) -> NDArray[np.float64]:
    half = 1 if cell < 2.8 else min(6, max(2, round(0.3 * cell)))
    h, w = grey.shape
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    if lo[0] < half + 1 or lo[1] < half + 1 or hi[0] > w - half - 2 or hi[1] > h - half - 2:
        return pts
    start = pts.astype(np.float32).reshape(-1, 1, 2)
    refined = cv2.cornerSubPix(grey, start, (half, half), (-1, -1), _SUBPIX_CRITERIA)
    out = np.asarray(refined, dtype=np.float64).reshape(4, 2)
    # a corner that wandered off by more than a cell is not refined, it is lost: keep the raw one
    bad = np.hypot(*(out - pts).T) > max(1.5, cell)
    out[bad] = pts[bad]
    return out
