"""Geometry behind two effects: how far the image moves during an exposure, and where
the world's lamp shows as a specular highlight.

Image motion is taken at the image centre from the camera's velocity and rates (the rates
of the Euler angles stand in for the body rates, as they do at small angles): for a point
at depth ``Z`` on the optical axis, ``dx/dt = f (-v_x / Z - w_y)``, ``dy/dt = f (-v_y / Z +
w_x)`` in camera axes. The depth is where the optical axis meets the floor. One uniform
streak stands for the whole image: motion along the optical axis (the forward camera
flying forward) and roll about it, which smear radially or round the centre, add none.

A glossy horizontal surface mirrors the lamp: the highlight is where the camera sees the
lamp's mirror image below that surface. The floor and the box top (the pad) are glossy;
each highlight is drawn only if the ray to it meets its own surface (the floor's not
inside the box's footprint, the top's inside it).
"""

from __future__ import annotations

import numpy as np

from sim.render.clip import NEAR_M
from sim.render.warp import View, project
from sim.render.world import World

__all__ = ["highlights_px", "image_motion_px_s"]

_FAR_DEPTH_M = 30.0
_NEAR_DEPTH_M = 0.05


def image_motion_px_s(
    view: View,
    velocity_ned_m_s: tuple[float, float, float],
    euler_rates_rad_s: tuple[float, float, float],
) -> tuple[float, float]:
    """Image velocity (px/s, x right, y down) at the image centre."""
    camera = view.camera
    omega = camera.r_body_from_camera.T @ np.asarray(euler_rates_rad_s, dtype=np.float64)
    v = view.r @ np.asarray(velocity_ned_m_s, dtype=np.float64)
    axis_down = float(view.r[2, 2])  # the optical axis' NED down component
    height = -float(view.eye[2])
    depth = height / axis_down if axis_down > 1e-3 else _FAR_DEPTH_M
    depth = min(max(depth, _NEAR_DEPTH_M), _FAR_DEPTH_M)
    f = camera.focal_px
    return f * (-v[0] / depth - omega[1]), f * (-v[1] / depth + omega[0])


def highlights_px(view: View, world: World) -> list[tuple[tuple[float, float], bool]]:
    """Canvas pixels of the lamp's mirror images, each with whether the pad mirrors it."""
    lamp = np.asarray(world.config.light_ned_m, dtype=np.float64)
    out = []
    top = -world.config.box.height_m if world.config.box is not None else None
    for surface_down, on_top in ((0.0, False), (top, True)):
        if surface_down is None or view.eye[2] >= surface_down:
            continue  # no box, or the camera is not above this surface
        mirror = lamp.copy()
        mirror[2] = 2.0 * surface_down - lamp[2]
        s = (surface_down - view.eye[2]) / (mirror[2] - view.eye[2])
        hit = view.eye + s * (mirror - view.eye)
        over_box = bool(world.box_faces) and world.inside_box(hit)
        if over_box != on_top:
            continue
        cam = view.to_camera(mirror[None, :])
        if cam[0, 2] <= NEAR_M:
            continue
        px = project(view.camera.canvas_k, cam)[0]
        out.append(((float(px[0]), float(px[1])), on_top))
    return out
