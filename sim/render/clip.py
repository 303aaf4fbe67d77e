"""Clip polygons against the camera's view volume, before anything is projected.

A plane ``(a, b, c, d)`` keeps camera-frame points with ``a x + b y + c z + d >= 0``. The
view volume is the near plane and the four planes through the camera centre and the image
edges (a margin of a pixel outside them), so a clipped polygon projects inside the image
and a polygon that reaches behind the camera loses that part instead of wrapping round
through infinity. Polygons are small (a quad and a few cut corners): plain Python is faster
here than numpy.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

__all__ = ["NEAR_M", "Plane", "Polygon", "clip_polygon", "depth_plane", "view_planes"]

NEAR_M = 0.005
Plane = tuple[float, float, float, float]
Polygon = list[tuple[float, float, float]]
_EDGE_MARGIN_PX = 1.0


def view_planes(
    k: NDArray[np.float64], width_px: int, height_px: int, near_m: float = NEAR_M
) -> tuple[Plane, ...]:
    """Near, left, right, top and bottom planes of a pinhole ``k`` with this image size."""
    fx, fy, cx, cy = float(k[0, 0]), float(k[1, 1]), float(k[0, 2]), float(k[1, 2])
    m = 0.5 + _EDGE_MARGIN_PX
    left, right = (-m - cx) / fx, (width_px - 1 + m - cx) / fx
    top, bottom = (-m - cy) / fy, (height_px - 1 + m - cy) / fy
    return (
        (0.0, 0.0, 1.0, -near_m),
        (1.0, 0.0, -left, 0.0),
        (-1.0, 0.0, right, 0.0),
        (0.0, 1.0, -top, 0.0),
        (0.0, -1.0, bottom, 0.0),
    )


def depth_plane(depth_m: float, keep_beyond: bool) -> Plane:
    """The plane ``z = depth_m``, keeping the far side or the near side."""
    return (0.0, 0.0, 1.0, -depth_m) if keep_beyond else (0.0, 0.0, -1.0, depth_m)


def clip_polygon(polygon: Polygon, planes: Sequence[Plane]) -> Polygon:
    """Sutherland-Hodgman: the part of a convex polygon on the kept side of every plane."""
    for a, b, c, d in planes:
        if not polygon:
            break
        dist = [a * x + b * y + c * z + d for x, y, z in polygon]
        if min(dist) >= 0.0:
            continue
        out: Polygon = []
        n = len(polygon)
        for i in range(n):
            p, dp = polygon[i], dist[i]
            q, dq = polygon[(i + 1) % n], dist[(i + 1) % n]
            if dp >= 0.0:
                out.append(p)
            if (dp >= 0.0) != (dq >= 0.0):
                s = dp / (dp - dq)
                out.append(
                    (p[0] + s * (q[0] - p[0]), p[1] + s * (q[1] - p[1]), p[2] + s * (q[2] - p[2]))
                )
        polygon = out
    return polygon if len(polygon) >= 3 else []
