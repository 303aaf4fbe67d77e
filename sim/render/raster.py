"""Draw a world into a camera's canvas: sky, floor, decals, the box, in painter's order.

Every surface is a plane, so its texture reaches the image through one homography
(``cv2.warpPerspective``), warped only over the bounding box of what it covers.

* A quad wholly in front of the camera is warped with ``BORDER_TRANSPARENT``: pixels that
  fall outside its texture keep what is under them, and its edges blend (anti-aliased).
* A quad reaching behind the near plane is first clipped to the view volume
  (:mod:`sim.render.clip`); the clipped polygon is filled into a mask, the texture warped
  into a scratch buffer and copied through the mask, so nothing behind the camera wraps
  round into view.
* The floor, the haze and the sky come first (:mod:`sim.render.floor`), then the decals
  lying on the floor, then the box.

The box is convex, so its visible faces never overlap: back faces are skipped and no
sorting is needed. A face filling the whole canvas hides everything else, which is then
not drawn. A view with an ``area`` draws only that rectangle of the canvas (each warp's
box clipped to it), with the same pixels there as a whole canvas up to rounding.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

from sim.render.clip import NEAR_M, clip_polygon
from sim.render.effects import grey_of
from sim.render.floor import draw_floor
from sim.render.warp import View, bbox, homography, polygon_covers, project, warp_masked
from sim.render.world import TexturedQuad, World

__all__ = ["INSIDE_BGR", "draw_scene"]

INSIDE_BGR = (38, 38, 42)  # what a camera inside the box (or under the floor) sees
_INSIDE_GREY = grey_of(INSIDE_BGR)


def draw_scene(world: World, view: View) -> None:
    """Render ``world`` into ``view.camera.canvas`` (the ideal pinhole image; grey for a
    grey camera, whose textures are the grey versions of the colour ones), only inside
    ``view.area`` when it is set."""
    x0, y0, x1, y1 = view.rect
    canvas = view.camera.canvas[y0:y1, x0:x1]
    if view.eye[2] >= -1e-4 or world.inside_box(view.eye):
        canvas[:] = _INSIDE_GREY if view.camera.grey else INSIDE_BGR
        return
    faces = [q for q in world.box_faces if _facing(q, view)]
    for face in faces:
        if _covers_canvas(face, view):
            _draw_quad(face, view)
            return
    draw_floor(world, view)
    for decal in world.decals:
        if _facing(decal, view):
            _draw_quad(decal, view)
    for face in faces:
        _draw_quad(face, view)


def _facing(quad: TexturedQuad, view: View) -> bool:
    """Whether the quad shows its face to the camera and may be in its view."""
    if float((view.eye - quad.origin_ned) @ quad.normal_ned) <= 1e-5:
        return False
    x, y, z = (view.r @ quad.centre_ned + view.t).tolist()  # scalars: no array overhead
    r = quad.radius_m
    for a, b, c, d in view.camera.planes:  # a sphere wholly outside one plane is out of view
        if a * x + b * y + c * z + d < -r * math.sqrt(a * a + b * b + c * c):
            return False
    return True


def _covers_canvas(quad: TexturedQuad, view: View) -> bool:
    cam = view.to_camera(quad.corners_ned)
    if cam[:, 2].min() <= NEAR_M:
        return False
    return polygon_covers(project(view.camera.canvas_k, cam), view.rect)


def _level(quad: TexturedQuad, px: NDArray[np.float64]) -> int:
    """The coarsest mip level with at least one texel per pixel, by area (a face seen
    edge-on is minified along its short side and magnified along its long one)."""
    d = px[[1, 2, 3, 2]] - px[[0, 3, 0, 1]]  # the four sides at once
    top, bottom, left, right = np.hypot(d[:, 0], d[:, 1]).tolist()
    need = max(top, bottom) * max(left, right)
    level = 0
    for k, tex in enumerate(quad.levels):
        if tex.shape[0] * tex.shape[1] >= need:
            level = k
    return level


def _draw_quad(quad: TexturedQuad, view: View) -> None:
    """A quad in front: a transparent-border warp; one reaching behind: clipped, masked."""
    cam = view.to_camera(quad.corners_ned)
    camera = view.camera
    levels = quad.grey_levels if camera.grey else quad.levels
    if cam[:, 2].min() > NEAR_M:
        px = project(camera.canvas_k, cam)
        roi = bbox(px, view.rect)
        if roi is None:
            return
        level = _level(quad, px)
        x0, y0, x1, y1 = roi
        h = homography(view, quad.texel_to_ned(level), roi)
        cv2.warpPerspective(
            levels[level], h, (x1 - x0, y1 - y0), dst=camera.canvas[y0:y1, x0:x1],
            flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_TRANSPARENT,
        )  # fmt: skip
        return
    polygon = clip_polygon([(float(p[0]), float(p[1]), float(p[2])) for p in cam], camera.planes)
    if polygon:
        warp_masked(
            levels[0], quad.texel_to_ned(0), polygon, view, cv2.BORDER_CONSTANT,
            camera.canvas, camera.scratch,
        )  # fmt: skip
