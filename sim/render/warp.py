"""Warping a plane's texture into a canvas: the view, projection, and the masked warp.

A plane's texels reach the image through one homography, ``K (R A + t e3^T)``, where ``A``
maps a texel ``(u, v, 1)`` to the NED point at its centre. A warp only covers the bounding
box of what it draws; a polygon that does not fill the canvas is drawn through a mask.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from sim.render.camera import Camera
from sim.render.clip import Polygon

__all__ = ["Roi", "View", "bbox", "homography", "polygon_covers", "project", "warp_masked"]

Roi = tuple[int, int, int, int]  # x0, y0, x1, y1 (exclusive)


@dataclass(frozen=True, eq=False)
class View:
    """One camera at one instant: ``p_cam = r @ p_ned + t``, the eye in NED, the camera;
    ``area``, when set, the part of the canvas to draw (the rest is left as it was)."""

    r: NDArray[np.float64]
    t: NDArray[np.float64]
    eye: NDArray[np.float64]
    camera: Camera
    area: Roi | None = None

    def to_camera(self, points_ned: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(points_ned @ self.r.T + self.t)

    @property
    def rect(self) -> Roi:
        """The pixels drawn: ``area``, or the whole canvas."""
        if self.area is not None:
            return self.area
        w, h = self.camera.canvas_size_px
        return (0, 0, w, h)


def project(k: NDArray[np.float64], points_cam: NDArray[np.float64]) -> NDArray[np.float64]:
    """Pinhole projection of camera-frame points (Nx3, z > 0) to pixels (Nx2)."""
    focal, centre = _intrinsics(k)
    return np.asarray((points_cam[:, :2] / points_cam[:, 2:3]) * focal + centre)


_INTRINSICS: dict[bytes, tuple[NDArray[np.float64], NDArray[np.float64]]] = {}


def _intrinsics(k: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``[fx, fy]`` and ``[cx, cy]`` of a camera matrix, made once per matrix (a camera's
    canvas matrix is projected through for every polygon of every frame)."""
    key = k.tobytes()
    entry = _INTRINSICS.get(key)
    if entry is None:
        if len(_INTRINSICS) >= 64:
            _INTRINSICS.clear()
        entry = _INTRINSICS[key] = (np.array([k[0, 0], k[1, 1]]), np.array([k[0, 2], k[1, 2]]))
    return entry


def polygon_covers(px: NDArray[np.float64], rect: Roi) -> bool:
    """Whether a convex polygon (Nx2 pixels, either winding) contains the whole of a
    rectangle of pixels (``x0, y0, x1, y1``, exclusive; e.g. the canvas)."""
    x0, y0, x1, y1 = rect[0] - 0.5, rect[1] - 0.5, rect[2] - 0.5, rect[3] - 0.5
    pts = px.tolist()
    sign = 0.0
    for i, (ax, ay) in enumerate(pts):
        bx, by = pts[(i + 1) % len(pts)]
        ex, ey = bx - ax, by - ay
        for cx, cy in ((x0, y0), (x1, y0), (x1, y1), (x0, y1)):
            cross = ex * (cy - ay) - ey * (cx - ax)
            if cross * sign < 0.0:
                return False
            if cross != 0.0:
                sign = cross
    return True


def bbox(px: NDArray[np.float64], rect: Roi) -> Roi | None:
    """The pixels a polygon may touch, clamped to a rectangle (e.g. the canvas); None if
    it misses it."""
    xs, ys = px[:, 0].tolist(), px[:, 1].tolist()  # a few scalars: no array overhead
    if any(map(math.isnan, xs)) or any(map(math.isnan, ys)):
        raise ValueError("cannot convert float NaN to integer")  # as numpy's min gave
    x0, y0 = max(rect[0], math.floor(min(xs))), max(rect[1], math.floor(min(ys)))
    x1, y1 = min(rect[2], math.ceil(max(xs)) + 1), min(rect[3], math.ceil(max(ys)) + 1)
    return None if x1 <= x0 or y1 <= y0 else (x0, y0, x1, y1)


def homography(view: View, texel_to_ned: NDArray[np.float64], roi: Roi) -> NDArray[np.float64]:
    """Texel (u, v, 1) -> pixel of the ROI, through the plane the texels lie on."""
    m = view.r @ texel_to_ned
    m[:, 2] += view.t
    h = view.camera.canvas_k @ m
    h[0] -= roi[0] * h[2]
    h[1] -= roi[1] * h[2]
    return np.asarray(h)


def warp_masked(
    texture: NDArray[np.uint8],
    texel_to_ned: NDArray[np.float64],
    polygon: Polygon,
    view: View,
    border: int,
    canvas: NDArray[np.uint8],
    scratch: NDArray[np.uint8],
    px: NDArray[np.float64] | None = None,
) -> None:
    """Warp a texture onto ``canvas`` inside a clipped polygon (camera frame) only; ``px``:
    the polygon's pixels, when already projected."""
    camera = view.camera
    if px is None:
        px = project(camera.canvas_k, np.array(polygon))
    rect = view.rect
    roi = bbox(px, rect)
    if roi is None:
        return
    x0, y0, x1, y1 = roi
    h = homography(view, texel_to_ned, roi)
    size = (x1 - x0, y1 - y0)
    flags = cv2.INTER_LINEAR
    if polygon_covers(px, rect):  # then roi is rect
        cv2.warpPerspective(
            texture, h, size, dst=canvas[y0:y1, x0:x1], flags=flags, borderMode=border
        )
        return
    mask = camera.mask[y0:y1, x0:x1]
    mask[:] = 0
    cv2.fillConvexPoly(mask, np.rint((px - [x0, y0]) * 16.0).astype(np.int32), 255, cv2.LINE_8, 4)
    part = scratch[y0:y1, x0:x1]
    cv2.warpPerspective(texture, h, size, dst=part, flags=flags, borderMode=border)
    cv2.copyTo(part, mask, canvas[y0:y1, x0:x1])
