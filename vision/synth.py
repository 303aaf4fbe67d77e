"""Render evaluation frames with ground truth: the marker art seen by a camera, or decoys.

Each face of the landing box is a plane, so its art reaches the image through one
homography. The ground comes first, then the faces turned to the camera (the box is
convex, so they never overlap; its walls hang below the pad, down to the ground), all
supersampled and area-averaged; then lens distortion, brightness, glare, blur and noise
are applied in that order. This is
a stand-in for the SITL's scene renderer, for tests and evaluation sets.

Poses are ``pad -> camera`` transforms in OpenCV's convention (x_cam = R x_pad + t, the
camera looking along its +z axis, x right, y down in the image).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import cv2
import numpy as np
from numpy.typing import NDArray

from vision.camera import CameraModel
from vision.corners import quad_area
from vision.decoys import draw_decoys
from vision.marker import Face, PadLayout, render_face

__all__ = [
    "Appearance",
    "CameraPose",
    "Truth",
    "downward_pose",
    "project_points",
    "render_decoys",
    "render_pad",
]

_ART_BASE_PX = 360  # every cell edge of the top face falls on a pixel at multiples of this
_NEAR_M = 1e-3
_TEXTURE_WIDTH_PX = 640


@dataclass(frozen=True)
class CameraPose:
    """Where the camera is: the pad -> camera rotation (Rodrigues vector) and translation."""

    rvec: tuple[float, float, float]
    tvec: tuple[float, float, float]

    @property
    def rotation(self) -> NDArray[np.float64]:
        rot, _ = cv2.Rodrigues(np.array(self.rvec, dtype=np.float64))
        return np.asarray(rot, dtype=np.float64)

    @classmethod
    def from_matrix(cls, rotation: NDArray[np.float64], tvec: NDArray[np.float64]) -> CameraPose:
        rvec, _ = cv2.Rodrigues(np.asarray(rotation, dtype=np.float64))
        r, t = np.ravel(rvec), np.ravel(tvec)
        return cls((float(r[0]), float(r[1]), float(r[2])), (float(t[0]), float(t[1]), float(t[2])))

    @classmethod
    def look_at(
        cls,
        eye_m: tuple[float, float, float],
        target_m: tuple[float, float, float] = (0.0, 0.0, 0.0),
        up_hint: tuple[float, float, float] = (0.0, 0.0, 1.0),
        roll_deg: float = 0.0,
    ) -> CameraPose:
        """A camera at ``eye_m`` (pad frame) looking at ``target_m``, image-up near ``up_hint``."""
        eye, target = np.array(eye_m, dtype=np.float64), np.array(target_m, dtype=np.float64)
        z = target - eye
        if np.linalg.norm(z) < 1e-9:
            raise ValueError("eye and target coincide")
        z /= np.linalg.norm(z)
        x = np.cross(z, np.array(up_hint, dtype=np.float64))
        if np.linalg.norm(x) < 1e-9:  # looking along the hint: pick any perpendicular
            x = np.cross(z, np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.eye(3)[1])
        x /= np.linalg.norm(x)
        y = np.cross(z, x)
        rows = np.array([x, y, z])
        roll = math.radians(roll_deg)
        spin = np.array(
            [[math.cos(roll), -math.sin(roll), 0], [math.sin(roll), math.cos(roll), 0], [0, 0, 1]]
        )
        rot = spin @ rows
        return cls.from_matrix(rot, -rot @ eye)


def downward_pose(
    height_m: float,
    offset_m: tuple[float, float] = (0.0, 0.0),
    yaw_deg: float = 0.0,
    tilt_deg: float = 0.0,
    tilt_towards_deg: float = 0.0,
) -> CameraPose:
    """A camera ``height_m`` above the pad plane at ``offset_m``, looking down.

    At yaw 0 the art's top edge is at the top of the image; ``yaw_deg`` turns the camera
    about its optical axis, counter-clockwise seen from above, so the pad appears turned
    clockwise. The camera is then tilted by ``tilt_deg`` off vertical, its optical axis
    leaning towards the pad-frame heading ``tilt_towards_deg`` (0 = +x, 90 = +y).
    """
    yaw, tilt, towards = map(math.radians, (yaw_deg, tilt_deg, tilt_towards_deg))
    down = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]])  # pad -> camera
    spin = np.array(
        [[math.cos(yaw), -math.sin(yaw), 0], [math.sin(yaw), math.cos(yaw), 0], [0, 0, 1]]
    )
    axis = np.array([math.sin(towards), -math.cos(towards), 0.0]) * tilt
    tilt_rot, _ = cv2.Rodrigues(axis)
    cam_to_pad = np.asarray(tilt_rot) @ (spin @ down).T
    rot = cam_to_pad.T
    eye = np.array([offset_m[0], offset_m[1], height_m])
    return CameraPose.from_matrix(rot, -rot @ eye)


@dataclass(frozen=True)
class Appearance:
    """How a frame looks beyond its geometry."""

    ground_bgr: tuple[int, int, int] = (70, 110, 90)
    texture: float = 0.0  # amplitude (grey levels) of a random multi-scale ground texture
    gain: float = 1.0  # brightness multiplier, applied before clipping
    offset: float = 0.0  # brightness offset in grey levels
    noise_std: float = 0.0  # Gaussian noise, grey levels
    blur_sigma_px: float = 0.0
    glare: float = 0.0  # peak of a soft specular highlight added over the pad, 0..255
    box_walls: bool = False  # draw the landing box's walls (with their fiducials)
    supersample: int = 3


@dataclass(frozen=True)
class Truth:
    """Ground truth of a rendered frame (all in pixels of the output image)."""

    centre_px: tuple[float, float] | None  # None when the pad centre is behind the camera
    corners_px: NDArray[np.float64]  # 4x2, pad corners TL, TR, BR, BL of the art
    pad_px_across: float  # square root of the projected pad area (0 if behind the camera)
    fiducials_px: dict[int, NDArray[np.float64]]  # id -> 4x2 corners, all in front
    visible_ids: tuple[int, ...]  # fiducials wholly inside the image and facing the camera


def project_points(
    camera: CameraModel, pose: CameraPose, points_m: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Project pad-frame points (Nx3) to pixels (Nx2), with the camera's distortion."""
    pts = np.asarray(points_m, dtype=np.float64).reshape(-1, 1, 3)
    img, _ = cv2.projectPoints(
        pts, np.array(pose.rvec), np.array(pose.tvec), camera.matrix, camera.distortion
    )
    return np.asarray(img, dtype=np.float64).reshape(-1, 2)


def render_pad(
    layout: PadLayout,
    camera: CameraModel,
    pose: CameraPose,
    appearance: Appearance = Appearance(),
    rng: np.random.Generator | None = None,
) -> tuple[NDArray[np.uint8], Truth]:
    """A BGR frame of the pad (and box walls if asked) from ``pose``, with its ground truth."""
    ss = max(1, int(appearance.supersample))
    size = (camera.width_px * ss, camera.height_px * ss)
    k_ss = _supersampled_matrix(camera, ss)
    grey = _ground(size, appearance, rng)
    colour_mask = np.zeros((size[1], size[0]), dtype=np.uint8)
    face_map = np.zeros((size[1], size[0]), dtype=np.uint8)  # 1 + index of the face seen
    faces = [layout.face("top")]
    if appearance.box_walls:  # a convex box: only faces turned to the camera show, and
        faces = [f for f in layout.faces if _facing(pose, f)]  # they never overlap
    for face in faces:
        drawn = _draw_face(grey, colour_mask, layout, face, pose, k_ss)
        face_map[drawn] = 1 + layout.faces.index(face)
    image = _finish(grey, colour_mask, camera, ss, appearance, rng)
    truth = _truth(layout, camera, pose, appearance.box_walls)
    visible = tuple(i for i in truth.visible_ids if _unoccluded(layout, i, truth, face_map, ss))
    return image, replace(truth, visible_ids=visible)


def render_decoys(
    camera: CameraModel,
    rng: np.random.Generator,
    n_squares: int = 6,
    n_h_shapes: int = 3,
    n_markers: int = 4,
    appearance: Appearance = Appearance(),
) -> NDArray[np.uint8]:
    """A BGR frame with no pad: black squares and frames, H shapes and foreign markers.

    The foreign markers come from other OpenCV dictionaries (5x5, 6x6, AprilTag 36h11) and
    from the pad's own dictionary with ids the layout does not use.
    """
    w, h = camera.width_px, camera.height_px
    grey = _ground((w, h), appearance, rng)
    plain = grey.copy()
    draw_decoys(grey, rng, n_squares, n_h_shapes, n_markers)
    neutral = (np.abs(grey - plain) > 0.5).astype(np.uint8) * 255
    return _finish(grey, neutral, camera, 1, appearance, rng)


def _ground(
    size: tuple[int, int], appearance: Appearance, rng: np.random.Generator | None
) -> NDArray[np.float32]:
    """The ground: its mean grey, plus a random texture (octaves of smoothed noise)."""
    w, h = size
    grey = np.full((h, w), float(np.mean(appearance.ground_bgr)), dtype=np.float32)
    if appearance.texture <= 0.0:
        return grey
    if rng is None:
        raise ValueError("a ground texture needs an rng: pass rng=np.random.default_rng(seed)")
    # The octaves are summed at most _TEXTURE_WIDTH_PX wide (the finest has 256 cells across),
    # then enlarged once: a supersampled frame's texture costs little more than a plain one.
    tw = min(w, _TEXTURE_WIDTH_PX)
    th = max(1, round(h * tw / w))
    texture = np.zeros((th, tw), dtype=np.float32)
    for cells in (4, 16, 64, 256):
        coarse = rng.uniform(-1.0, 1.0, (max(2, cells * h // w), cells)).astype(np.float32)
        texture += cv2.resize(coarse, (tw, th), interpolation=cv2.INTER_CUBIC)
    if (tw, th) != (w, h):
        texture = np.asarray(
            cv2.resize(texture, (w, h), interpolation=cv2.INTER_LINEAR), np.float32
        )
    grey += appearance.texture / 2.0 * texture
    return grey


def _supersampled_matrix(camera: CameraModel, ss: int) -> NDArray[np.float64]:
    k = camera.matrix.copy()
    k[0, 0] *= ss
    k[1, 1] *= ss
    k[0, 2] = (camera.cx_px + 0.5) * ss - 0.5
    k[1, 2] = (camera.cy_px + 0.5) * ss - 0.5
    return k


def _facing(pose: CameraPose, face: Face) -> bool:
    """Whether the camera is on the printed side of the face's plane."""
    rot, t = pose.rotation, np.array(pose.tvec)
    centre_cam = rot @ np.array(face.centre_m) + t
    return float((rot @ face.normal) @ centre_cam) < 0.0


def _draw_face(
    grey: NDArray[np.float32],
    colour_mask: NDArray[np.uint8],
    layout: PadLayout,
    face: Face,
    pose: CameraPose,
    k: NDArray[np.float64],
) -> NDArray[np.bool_]:
    """Draw one face over what is there; return where it was drawn."""
    nothing = np.zeros(grey.shape, dtype=np.bool_)
    rot, t = pose.rotation, np.array(pose.tvec)
    corners_cam = _face_corners_in_camera(face, rot, t)
    polygon = _clip_near(corners_cam)
    if len(polygon) < 3:
        return nothing
    facing = _facing(pose, face)
    poly_px = (k @ polygon.T).T
    poly_px = poly_px[:, :2] / poly_px[:, 2:3]
    if np.any(np.abs(poly_px) > 1e6):
        return nothing
    mask = np.zeros(grey.shape, dtype=np.uint8)
    cv2.fillPoly(mask, [np.round(poly_px * 16).astype(np.int32)], 255, cv2.LINE_8, 4)
    drawn = mask > 0
    if not facing:  # the plain back of the printed pad, seen from below
        grey[drawn] = 200.0
        colour_mask[drawn] = 255
        return nothing
    px_per_m = _art_resolution(poly_px, face)
    art = render_face(layout, face.name, px_per_m)
    homography = (
        k
        @ np.column_stack(
            [rot @ np.array(face.right), rot @ np.array(face.up), rot @ np.array(face.centre_m) + t]
        )
        @ _art_to_face(face, px_per_m)
    )
    warped = cv2.warpPerspective(
        np.asarray(art), homography, (grey.shape[1], grey.shape[0]), flags=cv2.INTER_LINEAR
    )
    grey[drawn] = warped[drawn]
    colour_mask[drawn] = 255
    return drawn


def _face_corners_in_camera(
    face: Face, rot: NDArray[np.float64], t: NDArray[np.float64]
) -> NDArray[np.float64]:
    return np.asarray((rot @ face.corners_m().T).T + t, dtype=np.float64)


def _clip_near(points: NDArray[np.float64]) -> NDArray[np.float64]:
    """Clip a convex polygon (camera frame, Nx3) to z >= near (Sutherland-Hodgman)."""
    out: list[NDArray[np.float64]] = []
    n = len(points)
    for i in range(n):
        a, b = points[i], points[(i + 1) % n]
        a_in, b_in = a[2] >= _NEAR_M, b[2] >= _NEAR_M
        if a_in:
            out.append(a)
        if a_in != b_in:
            s = (_NEAR_M - a[2]) / (b[2] - a[2])
            out.append(a + s * (b - a))
    return np.array(out, dtype=np.float64).reshape(-1, 3)


def _art_resolution(poly_px: NDArray[np.float64], face: Face) -> float:
    """Art pixels per metre: about one per (supersampled) image pixel, from a fixed ladder."""
    edges = np.linalg.norm(np.roll(poly_px, -1, axis=0) - poly_px, axis=1)
    needed = float(edges.max()) / max(face.width_m, face.height_m) * face.width_m
    for k in (1, 2, 4, 8, 16):  # capped: a 5760 px pad is 33 MB, and renders are cached
        if _ART_BASE_PX * k >= needed:
            break
    return _ART_BASE_PX * k / face.width_m


def _art_to_face(face: Face, px_per_m: float) -> NDArray[np.float64]:
    """Art pixel (u, v, 1) -> face metres (a right, b up, 1) from the face centre."""
    s = 1.0 / px_per_m
    return np.array(
        [[s, 0.0, 0.5 * s - face.width_m / 2], [0.0, -s, face.height_m / 2 - 0.5 * s], [0, 0, 1]]
    )


def _finish(
    grey: NDArray[np.float32],
    colour_mask: NDArray[np.uint8],
    camera: CameraModel,
    ss: int,
    appearance: Appearance,
    rng: np.random.Generator | None,
) -> NDArray[np.uint8]:
    """Downsample, distort, colour, light, blur and add noise; return uint8 BGR."""
    size = (camera.width_px, camera.height_px)
    if ss > 1:
        grey = np.asarray(cv2.resize(grey, size, interpolation=cv2.INTER_AREA), np.float32)
        colour_mask = np.asarray(
            cv2.resize(colour_mask, size, interpolation=cv2.INTER_AREA), np.uint8
        )
    if camera.has_distortion:
        grey, colour_mask = _distort(grey, colour_mask, camera)
    ground = np.array(appearance.ground_bgr, dtype=np.float32) / max(
        1.0, float(np.mean(appearance.ground_bgr))
    )
    alpha = (colour_mask.astype(np.float32) / 255.0)[..., None]
    bgr = grey[..., None] * (alpha + (1.0 - alpha) * ground[None, None, :])
    bgr = bgr * appearance.gain + appearance.offset
    if appearance.glare > 0.0:
        bgr += _glare(size, appearance.glare, rng)[..., None]
    if appearance.blur_sigma_px > 0.0:
        bgr = cv2.GaussianBlur(bgr, (0, 0), appearance.blur_sigma_px)
    if appearance.noise_std > 0.0:
        if rng is None:
            raise ValueError("noise needs an rng: pass rng=np.random.default_rng(seed)")
        bgr = bgr + appearance.noise_std * rng.standard_normal(bgr.shape, dtype=np.float32)
    return np.asarray(np.clip(np.rint(bgr), 0, 255), dtype=np.uint8)


def _distort(
    grey: NDArray[np.float32], mask: NDArray[np.uint8], camera: CameraModel
) -> tuple[NDArray[np.float32], NDArray[np.uint8]]:
    """Resample an ideal pinhole image into the camera's distorted image."""
    ys, xs = np.mgrid[0 : camera.height_px, 0 : camera.width_px].astype(np.float64)
    ideal = camera.undistort_px(np.stack([xs.ravel(), ys.ravel()], axis=1))
    maps = ideal.astype(np.float32).reshape(camera.height_px, camera.width_px, 2)
    out = cv2.remap(grey, maps, None, cv2.INTER_LINEAR, borderValue=float(np.median(grey)))
    out_mask = cv2.remap(mask, maps, None, cv2.INTER_LINEAR)
    return np.asarray(out, np.float32), np.asarray(out_mask, np.uint8)


def _glare(
    size: tuple[int, int], peak: float, rng: np.random.Generator | None
) -> NDArray[np.float32]:
    w, h = size
    gen = rng if rng is not None else np.random.default_rng(0)
    cx, cy = gen.uniform(0.2, 0.8) * w, gen.uniform(0.2, 0.8) * h
    sx, sy = gen.uniform(0.05, 0.2) * w, gen.uniform(0.05, 0.2) * h
    ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)
    return np.asarray(peak * np.exp(-(((xs - cx) / sx) ** 2 + ((ys - cy) / sy) ** 2)), np.float32)


def _truth(layout: PadLayout, camera: CameraModel, pose: CameraPose, walls: bool) -> Truth:
    rot, t = pose.rotation, np.array(pose.tvec)
    corners = layout.pad_corners_m()
    in_front = bool(np.all((rot @ corners.T).T[:, 2] + t[2] > _NEAR_M))
    centre_z = float(t[2])
    centre = project_points(camera, pose, np.zeros((1, 3)))[0] if centre_z > _NEAR_M else None
    corners_px = project_points(camera, pose, corners)
    across = math.sqrt(quad_area(corners_px)) if in_front else 0.0
    fiducials: dict[int, NDArray[np.float64]] = {}
    visible: list[int] = []
    for fid in layout.fiducials:
        if fid.face != "top" and not walls:
            continue
        pts = fid.corners_m()
        cam = (rot @ pts.T).T + t
        if np.any(cam[:, 2] <= _NEAR_M):
            continue
        px = project_points(camera, pose, pts)
        fiducials[fid.marker_id] = px
        normal = rot @ np.array(fid.rotation)[:, 2]
        facing = float(normal @ cam.mean(axis=0)) < 0.0
        inside = np.all((px >= 0) & (px <= [camera.width_px - 1, camera.height_px - 1]))
        if facing and inside:
            visible.append(fid.marker_id)
    return Truth(
        (float(centre[0]), float(centre[1])) if centre is not None else None,
        corners_px,
        across,
        fiducials,
        tuple(visible),
    )


def _unoccluded(
    layout: PadLayout, marker_id: int, truth: Truth, face_map: NDArray[np.uint8], ss: int
) -> bool:
    """Whether points just inside the fiducial's corners show its own face."""
    fid = layout.by_id[marker_id]
    want = 1 + [f.name for f in layout.faces].index(fid.face)
    px = truth.fiducials_px[marker_id]
    inner = px + 0.1 * (px.mean(axis=0) - px)
    h, w = face_map.shape
    for x, y in (inner + 0.5) * ss - 0.5:
        xi, yi = min(max(round(x), 0), w - 1), min(max(round(y), 0), h - 1)
        if face_map[yi, xi] != want:
            return False
    return True
