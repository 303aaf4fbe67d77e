"""The floor, the haze beyond it and the sky, drawn first into a camera's canvas.

The floor is an infinite plane, cut by the view volume (:mod:`sim.render.clip`) so nothing
behind the camera wraps into view. It is drawn in grey, in depth bands: each band from
the mip level whose texels match its pixels' footprint (:func:`footprint_m`), far to near,
through a mask unless it fills the canvas, from a period-aligned origin that keeps the
band inside the tiled texture buffer (else with OpenCV's slower wrap-around border).
Beyond ``haze_distance_m`` the floor is its mean grey. The grey floor is then tinted into
the colour canvas, and the sky filled above the horizon.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

from sim.render.clip import Plane, Polygon, clip_polygon, depth_plane
from sim.render.effects import grey_of
from sim.render.warp import View, bbox, polygon_covers, project, warp_masked
from sim.render.world import World

__all__ = ["depth_for_m", "draw_floor", "footprint_m"]

_FAR_FLOOR_M = 1.0e4  # the floor polygon's half-size: its edge is below the horizon by < 1 px
_BAND_OVERLAP = 1.02  # depth bands overlap a little so their masks leave no seam


def draw_floor(world: World, view: View) -> None:
    """Floor, haze and sky into ``view.camera.canvas``."""
    camera = view.camera
    x0, y0, x1, y1 = rect = view.rect
    floor = _floor_polygon(view)
    if not floor:
        camera.canvas[y0:y1, x0:x1] = _sky(world, camera.grey)
        return
    near = clip_polygon(floor, [depth_plane(world.config.floor.haze_distance_m, False)])
    covered = bool(near) and polygon_covers(project(camera.canvas_k, np.array(near)), rect)
    direct = camera.grey and world.floor.tint_luts is None  # the grey floor is the image
    grey = camera.canvas if direct else camera.floor_canvas
    if not covered:
        grey[y0:y1, x0:x1] = world.floor.mean_grey
    if near:
        for polygon, level in reversed(_bands(world, view, near)):
            _draw_band(world, view, polygon, level, grey)
    if not direct:
        _tint(world, grey[y0:y1, x0:x1], camera.canvas[y0:y1, x0:x1])
    if not polygon_covers(project(camera.canvas_k, np.array(floor)), rect):
        _fill_sky(world, view)


def _tint(world: World, grey: NDArray[np.uint8], canvas: NDArray[np.uint8]) -> None:
    """The grey floor in its colour (or, into a grey canvas, its colour's grey level)."""
    tint, grey_tint = world.floor.tint_luts, world.floor.grey_tint_lut
    if canvas.ndim == 2:
        assert grey_tint is not None  # a neutral floor is drawn straight into a grey canvas
        cv2.LUT(grey, grey_tint, dst=canvas)
    elif tint is None:
        cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR, dst=canvas)
    else:  # three one-channel lookups beat one three-channel one
        cv2.merge(
            [cv2.LUT(grey, tint[0]), cv2.LUT(grey, tint[1]), cv2.LUT(grey, tint[2])], dst=canvas
        )


def _sky(world: World, grey: bool) -> int | tuple[int, int, int]:
    return grey_of(world.config.sky_bgr) if grey else world.config.sky_bgr


def _floor_polygon(view: View) -> Polygon:
    e = view.eye
    r = _FAR_FLOOR_M
    square = np.array([[e[0] + a * r, e[1] + b * r, 0.0] for a, b in _SQUARE])
    cam = view.to_camera(square)
    return clip_polygon([(float(p[0]), float(p[1]), float(p[2])) for p in cam], view.camera.planes)


_SQUARE = ((1.0, -1.0), (1.0, 1.0), (-1.0, 1.0), (-1.0, -1.0))


def _fill_sky(world: World, view: View) -> None:
    """Fill the canvas above the horizon (rays pointing up) with the sky colour."""
    camera = view.camera
    k, (w, h) = camera.canvas_k, camera.canvas_size_px
    corners = [
        ((x - k[0, 2]) / k[0, 0], (y - k[1, 2]) / k[1, 1], 1.0)
        for x, y in ((-1, -1), (w, -1), (w, h), (-1, h))
    ]
    up = -view.r[:, 2]  # NED up, in the camera frame
    sky = clip_polygon(corners, [(float(up[0]), float(up[1]), float(up[2]), 0.0)])
    if sky:
        px = project(k, np.array(sky))
        fixed = np.rint(px * 16.0).astype(np.int32)
        cv2.fillConvexPoly(camera.canvas, fixed, _sky(world, camera.grey), cv2.LINE_8, 4)


def footprint_m(depth_m: float, focal_px: float, height_m: float) -> float:
    """The floor's metres per pixel at a camera depth, by area: ``depth / focal``, widened
    by ``1 / sqrt(cos(incidence))`` where ``cos(incidence) ~ height / depth`` (the floor
    seen at a slant is foreshortened along the view)."""
    return depth_m / focal_px * math.sqrt(max(1.0, depth_m / height_m))


def depth_for_m(metres_per_px: float, focal_px: float, height_m: float) -> float:
    """The camera depth at which :func:`footprint_m` reaches ``metres_per_px``."""
    depth = metres_per_px * focal_px
    if depth <= height_m:
        return depth
    return float((metres_per_px * focal_px * math.sqrt(height_m)) ** (2.0 / 3.0))


def _bands(world: World, view: View, near: Polygon) -> list[tuple[Polygon, int]]:
    """The near floor cut at the depths where the mip level changes, near band first."""
    texels = world.floor.texel_m
    f, h = view.camera.focal_px, max(-float(view.eye[2]), 1e-3)
    zs = [p[2] for p in near]
    lo = world.floor.level_for(footprint_m(min(zs), f, h))
    hi = world.floor.level_for(footprint_m(max(zs), f, h))
    if lo == hi:
        return [(near, lo)]
    out = []
    for level in range(lo, hi + 1):
        planes: list[Plane] = []
        if level > lo:
            planes.append(depth_plane(depth_for_m(texels[level], f, h), True))
        if level < hi:
            planes.append(depth_plane(depth_for_m(texels[level + 1], f, h) * _BAND_OVERLAP, False))
        band = clip_polygon(near, planes)
        if band:
            out.append((band, level))
    return out


def _draw_band(
    world: World, view: View, polygon: Polygon, level: int, grey: NDArray[np.uint8]
) -> None:
    """One depth band of the floor into ``grey``, from a tile origin that keeps it inside
    the buffer."""
    floor, camera = world.floor, view.camera
    points = np.array(polygon)
    px = project(camera.canvas_k, points)
    if bbox(px, view.rect) is None:
        return  # not in the part of the canvas drawn
    texture, s = floor.levels[level], floor.texel_m[level]
    period_m = floor.period_px[level] * s
    ned = (points - view.t) @ view.r  # back to NED: r is orthonormal
    north0 = period_m * math.ceil(float(ned[:, 0].max()) / period_m)
    east0 = period_m * math.floor(float(ned[:, 1].min()) / period_m)
    reach_m = (texture.shape[0] - 2) * s
    fits = float(ned[:, 1].max()) - east0 < reach_m and north0 - float(ned[:, 0].min()) < reach_m
    texel_to_ned = np.array(
        [[0.0, -s, north0 - 0.5 * s], [s, 0.0, east0 + 0.5 * s], [0.0, 0.0, 0.0]]
    )
    border = cv2.BORDER_CONSTANT if fits else cv2.BORDER_WRAP
    warp_masked(texture, texel_to_ned, polygon, view, border, grey, camera.floor_scratch, px)
