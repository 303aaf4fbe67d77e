"""What the cameras see: a textured floor, the landing box with its markers, decals.

A :class:`~sim.render.world_config.WorldConfig` describes the scene; :func:`build_world`
turns it into a :class:`World` holding every pre-rendered texture, with the floor's
randomness drawn from the ``rng`` argument. Geometry is in NED (:mod:`sim.render.frames`).

The landing box stands on the floor: its top, ``height_m`` up, carries the helipad; its
four sides carry the wall markers of :mod:`sim.render.art` on their outer faces, each wall
spanning the floor to the top. Distractors are flat decals lying on the floor.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from sim.render.art import ART_PX_ACROSS_PAD, WALLS, box_layout, face_canvas, wall_centre_pad_m
from sim.render.frames import ned_from_pad
from sim.render.textures import (
    MipChain,
    TiledFloor,
    decal_texture,
    floor_texture,
    mip_chain,
    shade,
    tiled_floor,
)
from sim.render.world_config import DistractorConfig, WorldConfig
from vision.marker import PadLayout

__all__ = [
    "TexturedQuad",
    "World",
    "build_world",
    "world_layout",
]

Vector = NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class TexturedQuad:
    """A flat rectangle of the world with its texture's mip levels.

    ``origin_ned`` is the texture's top-left corner; ``axis_u_ned`` and ``axis_v_ned`` (unit)
    run along its rows and down its columns; ``normal_ned`` points to the side it is seen
    from. Corners are TL, TR, BR, BL of the texture.
    """

    name: str
    origin_ned: Vector
    axis_u_ned: Vector
    axis_v_ned: Vector
    normal_ned: Vector
    width_m: float
    height_m: float
    levels: MipChain

    @functools.cached_property
    def corners_ned(self) -> NDArray[np.float64]:
        o, u, v = self.origin_ned, self.axis_u_ned * self.width_m, self.axis_v_ned * self.height_m
        corners = np.array([o, o + u, o + u + v, o + v])
        corners.flags.writeable = False
        return corners

    @functools.cached_property
    def centre_ned(self) -> NDArray[np.float64]:
        return np.asarray(self.corners_ned.mean(axis=0))

    @functools.cached_property
    def grey_levels(self) -> MipChain:
        """The mip levels in grey (``COLOR_BGR2GRAY``), for grey cameras."""
        grey = [np.asarray(cv2.cvtColor(lv, cv2.COLOR_BGR2GRAY), np.uint8) for lv in self.levels]
        for level in grey:
            level.flags.writeable = False
        return tuple(grey)

    @functools.cached_property
    def radius_m(self) -> float:
        """Radius of the sphere round the quad's centre that holds it."""
        return 0.5 * math.hypot(self.width_m, self.height_m)

    def texel_to_ned(self, level: int) -> NDArray[np.float64]:
        """3x3 ``A`` with ``A @ (u, v, 1)`` = the NED point at the centre of texel (u, v)
        (read-only: one per level, made once)."""
        return self._texel_to_ned[level]

    @functools.cached_property
    def _texel_to_ned(self) -> tuple[NDArray[np.float64], ...]:
        out = []
        for texture in self.levels:
            h, w = texture.shape[:2]
            su, sv = self.width_m / w, self.height_m / h
            a_u, a_v = self.axis_u_ned * su, self.axis_v_ned * sv
            a = np.column_stack([a_u, a_v, self.origin_ned + 0.5 * (a_u + a_v)])
            a.flags.writeable = False
            out.append(a)
        return tuple(out)


@dataclass(frozen=True, eq=False)
class World:
    """A built scene: floor levels, the box's faces, decals and the marker layout."""

    config: WorldConfig
    floor: TiledFloor
    box_faces: tuple[TexturedQuad, ...]  # top first, then the walls
    decals: tuple[TexturedQuad, ...]
    layout: PadLayout
    r_ned_from_pad: NDArray[np.float64]
    pad_origin_ned: NDArray[np.float64]  # the pad centre (the box top's centre)
    box_min_pad: NDArray[np.float64]  # the box's bounds as pad-frame x, y, z ranges
    box_max_pad: NDArray[np.float64]
    pad_corners_ned: NDArray[np.float64]  # 4x3: the art's TL, TR, BR, BL (zeros without a box)
    fiducial_corners_ned: dict[int, NDArray[np.float64]]  # id -> 4x3, ArUco order
    fiducial_face: dict[int, str]  # id -> the box face it is printed on

    @functools.cached_property
    def truth_ids(self) -> tuple[int, ...]:
        """The fiducials of :attr:`truth_points_ned`, in order."""
        return tuple(sorted(self.fiducial_corners_ned))

    @functools.cached_property
    def truth_points_ned(self) -> NDArray[np.float64]:
        """The pad centre, its 4 corners, then 4 corners per fiducial (``truth_ids``)."""
        rows = [self.pad_origin_ned[None, :], self.pad_corners_ned]
        rows += [self.fiducial_corners_ned[i] for i in self.truth_ids]
        points = np.vstack(rows)
        points.flags.writeable = False
        return points

    def pad_to_ned(self, points_pad_m: NDArray[np.float64]) -> NDArray[np.float64]:
        """Pad-frame points (Nx3) in NED."""
        return np.asarray(points_pad_m @ self.r_ned_from_pad.T + self.pad_origin_ned)

    def inside_box(self, point_ned: NDArray[np.float64]) -> bool:
        """Whether a NED point lies inside the box (walls and top included)."""
        if not self.box_faces:
            return False
        p = (self.r_ned_from_pad.T @ (np.asarray(point_ned) - self.pad_origin_ned)).tolist()
        lo, hi = self.box_min_pad.tolist(), self.box_max_pad.tolist()  # scalars: no array overhead
        return all(a <= v <= b for v, a, b in zip(p, lo, hi, strict=True))


def world_layout(config: WorldConfig) -> PadLayout:
    """The marker layout of ``config``'s landing box (what a detector should look for)."""
    box = config.box
    size = (box.size_east_m, box.size_north_m) if box else (0.5, 0.5)
    return box_layout(config.pad_side_m, size, box.height_m if box else 0.3)


def build_world(config: WorldConfig, rng: np.random.Generator) -> World:
    """Pre-render every texture of ``config``; the floor's pattern is drawn from ``rng``."""
    f = config.floor
    grout_px = round(f.grout_width_m / f.texel_m)
    luma = float(np.mean(f.base_bgr))
    period = floor_texture(f.period_px, f.tiles_per_period, grout_px, luma, f.variation, rng)
    floor = tiled_floor(period, f.texel_m, f.base_bgr)
    box = config.box
    layout = world_layout(config)
    r_pad = ned_from_pad(config.box_yaw_rad)
    origin = (
        np.array([box.center_north_m, box.center_east_m, -box.height_m]) if box else np.zeros(3)
    )
    faces = _box_faces(config, layout, r_pad, origin) if box else ()
    if box:
        half = np.array([box.size_east_m / 2, box.size_north_m / 2])
        lo, hi = np.array([-half[0], -half[1], -box.height_m]), np.array([half[0], half[1], 0.0])
    else:
        lo = hi = np.zeros(3)
    decals = tuple(_decal(d) for d in config.distractors)
    by_name = {q.name: q for q in faces}
    pad = _on_face(by_name["top"], layout.corners_2d[-1]) if faces else np.zeros((4, 3))
    fiducials = {
        f.marker_id: _on_face(by_name[f.face], layout.corners_2d[f.marker_id])
        for f in layout.fiducials
        if f.face in by_name
    }
    faces_of = {f.marker_id: f.face for f in layout.fiducials if f.face in by_name}
    return World(
        config, floor, faces, decals, layout, r_pad, origin, lo, hi, pad, fiducials, faces_of
    )


def _box_faces(
    config: WorldConfig, layout: PadLayout, r_pad: NDArray[np.float64], origin: Vector
) -> tuple[TexturedQuad, ...]:
    """The top and the four walls; a wall spans the floor to the top, below the pad."""
    assert config.box is not None
    size_x, size_y, height = config.box.size_east_m, config.box.size_north_m, config.box.height_m
    ppm = ART_PX_ACROSS_PAD / layout.size_m
    light = _light_direction(config, origin)
    up = np.array([0.0, 0.0, 1.0])
    quads = []
    for name in ("top", *WALLS):
        spec = layout.face(name)
        right = np.array(spec.right)
        if name == "top":
            width, tall, centre, res = size_x, size_y, np.zeros(3), ppm
            normal = up
        else:
            normal = np.cross(right, np.array(spec.up))
            width = size_x if abs(normal[1]) > 0.5 else size_y
            centre = wall_centre_pad_m(normal, (size_x, size_y), height)
            tall, res = height, ppm / 2
        grey = face_canvas(layout, name, (width, tall), res, 255)
        normal_ned = r_pad @ normal
        lit = 0.78 + 0.22 * float(normal_ned @ light)
        tint = tuple(min(255.0, c * lit) for c in config.box_bgr)
        texture = mip_chain(shade(grey, (tint[0], tint[1], tint[2])))
        right_ned, up_ned = r_pad @ right, r_pad @ np.array(spec.up)
        corner = origin + r_pad @ centre - right_ned * width / 2 + up_ned * tall / 2
        quads.append(
            TexturedQuad(name, corner, right_ned, -up_ned, normal_ned, width, tall, texture)
        )
    return tuple(quads)


def _on_face(quad: TexturedQuad, points_2d: NDArray[np.float64]) -> NDArray[np.float64]:
    """Face-plane points (metres right and up of the face centre, Nx2) in NED."""
    u, v = quad.axis_u_ned, quad.axis_v_ned
    centre = quad.origin_ned + 0.5 * (u * quad.width_m + v * quad.height_m)
    return np.asarray(centre + points_2d[:, :1] * u - points_2d[:, 1:2] * v)


def _decal(d: DistractorConfig) -> TexturedQuad:
    """A decal lying on the floor, its art's top towards its own yaw, seen from above."""
    c, s = math.cos(d.yaw_rad), math.sin(d.yaw_rad)
    top = np.array([c, s, 0.0])  # art top direction (north at yaw 0)
    right = np.array([-s, c, 0.0])
    centre = np.array([d.north_m, d.east_m, 0.0])
    corner = centre - right * d.size_m / 2 + top * d.size_m / 2
    art = shade(decal_texture(d.kind, d.marker_id), (255.0, 255.0, 255.0))
    return TexturedQuad(
        f"decal:{d.kind}", corner, right, -top, np.array([0.0, 0.0, -1.0]), d.size_m, d.size_m,
        mip_chain(art),
    )  # fmt: skip


def _light_direction(config: WorldConfig, origin: Vector) -> Vector:
    to_light = np.asarray(config.light_ned_m, dtype=np.float64) - origin
    return to_light / max(float(np.linalg.norm(to_light)), 1e-9)
