"""The helipad evaluation set: frame specifications, ground truth, and a renderer port.

A set is a list of ``FrameSpec``: which camera, where it is (the pad -> camera pose), how
the frame looks, or that it shows no pad but decoys. ``eval_specs`` draws them, seeded;
frame ``i`` comes from child ``i`` of the root seed and its scenario from a fixed cycle, so
the first N frames of a set are the same whatever its size (a small set is a stratified
prefix of the full one).

A ``FrameRenderer`` turns a spec into an ``EvalFrame`` (image and ground truth).
``SynthRenderer`` projects the marker art through plane homographies (``vision.synth``);
the SITL's scene renderer can implement the same port, and ``check_renderer`` is the test
every implementation must pass.

The scenarios, per cycle of 20 frames:

* 9 **downward** (SITL downward camera, 320x240): the vehicle 0.3-8 m above the pad plane
  (log-uniform), tilted up to the tilt limit (one frame in six up to the steep limit)
  towards any heading, yawed any way; the pad placed where a random pixel's ray meets the
  ground, so it sits anywhere in view, and in one frame in four near or across an edge
  (partly outside). Nearly half aim at the nested fiducials rather than the pad centre,
  as the last metres of a descent do; three in twenty show the landing box's walls.
* 6 **forward** (SITL forward camera, 640x360, mounted level): the same altitudes and
  attitudes, the pad on the ground at a range drawn log-uniform up to 15 m; two in five
  show the landing box's walls, which may hide the pad.
* 5 **no pad**: either camera, black squares and frames, H shapes and foreign markers
  (``vision.synth.render_decoys``).

Frames are rendered at twice the resolution and area-averaged (``supersample`` 2).

Every frame varies the ground (colour, texture), the light (gain, offset), blur, sensor
noise and, in three frames of ten, a specular reflection.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import cv2
import numpy as np
from numpy.typing import NDArray

from vision.camera import SITL_DOWNWARD, SITL_FORWARD, CameraModel
from vision.corners import quad_area
from vision.defaults import DEFAULT_FRAMES
from vision.marker import PadLayout, helipad_layout
from vision.synth import Appearance, CameraPose, downward_pose, project_points, render_decoys
from vision.synth import render_pad as _render_pad

__all__ = [
    "DEFAULT_FRAMES",
    "SCENARIOS",
    "EvalFrame",
    "EvalSetConfig",
    "FrameLabels",
    "FrameRenderer",
    "FrameSpec",
    "SynthRenderer",
    "check_renderer",
    "eval_specs",
    "ground_truth",
]

SCENARIOS = ("downward", "forward", "no_pad")
# 9 downward, 6 forward, 5 no-pad, interleaved so that any prefix is balanced.
_SLOTS = tuple("DFDNDFDNDFDNFDNDFDFN")
_NAMES = {"D": "downward", "F": "forward", "N": "no_pad"}
_MAX_DRAWS = 100_000
_QUIET_ZONE = 8.0 / 6.0  # a fiducial with its white quiet zone, in fiducial sides


@dataclass(frozen=True)
class EvalSetConfig:
    """What the evaluation set covers."""

    min_altitude_m: float = 0.3
    max_altitude_m: float = 8.0
    tilt_limit_rad: float = 0.21  # most frames: the autopilot's tilt limit
    steep_tilt_rad: float = 0.52  # some frames (steep_fraction): up to this
    steep_fraction: float = 1.0 / 6.0
    edge_fraction: float = 0.25  # pad frames aimed near or across an edge
    walls_fraction_forward: float = 0.4
    walls_fraction_downward: float = 0.15
    max_forward_range_m: float = 15.0
    reflection_fraction: float = 0.3
    supersample: int = 2

    def __post_init__(self) -> None:
        if not 0.0 < self.min_altitude_m < self.max_altitude_m:
            raise ValueError(
                "altitudes must satisfy 0 < min_altitude_m < max_altitude_m, got "
                f"{self.min_altitude_m} and {self.max_altitude_m}"
            )
        if not 0.0 <= self.tilt_limit_rad <= self.steep_tilt_rad < math.pi / 2:
            raise ValueError("tilts must satisfy 0 <= tilt_limit_rad <= steep_tilt_rad < pi/2")
        for name in ("steep_fraction", "edge_fraction", "reflection_fraction"):
            if not 0.0 <= getattr(self, name) <= 1.0:
                raise ValueError(f"{name} must be in [0, 1], got {getattr(self, name)}")
        if self.supersample < 1:
            raise ValueError(f"supersample must be >= 1, got {self.supersample}")


@dataclass(frozen=True)
class FrameSpec:
    """One evaluation frame, before rendering."""

    index: int
    scenario: str  # one of SCENARIOS
    camera: CameraModel
    pose: CameraPose | None  # pad -> camera; None when the frame shows no pad
    appearance: Appearance
    seed: int  # the renderer's randomness (texture, reflection, noise, decoys)
    altitude_m: float = 0.0  # camera height above the pad plane
    tilt_rad: float = 0.0  # the vehicle's tilt off level
    edge: bool = False  # aimed so that the pad may be partly outside the frame
    decoys: tuple[int, int, int] = (0, 0, 0)  # squares, H shapes, foreign markers


@dataclass(frozen=True)
class FrameLabels:
    """What a frame shows, in pixels of the frame (no pad: ``pad`` False, the rest empty).

    Sizes "across" are a quad's width where it is narrowest (its least caliper width): a
    pad seen at a grazing angle may be wide, but it is not 20 px across. ``readable_px``
    is that size of the largest fiducial wholly in view with its quiet zone, unoccluded
    and facing the camera: what a detector can decode.
    """

    pad: bool
    centre_px: tuple[float, float] | None = None
    corners_px: tuple[tuple[float, float], ...] = ()
    pad_px_across: float = 0.0  # the projected pad's width where it is narrowest
    pad_area_px: float = 0.0  # the projected pad's area
    visible_ids: tuple[int, ...] = ()
    readable_px: float = 0.0
    rvec: tuple[float, float, float] | None = None  # pad -> camera
    tvec_m: tuple[float, float, float] | None = None

    @property
    def distance_m(self) -> float:
        return math.nan if self.tvec_m is None else math.hypot(*self.tvec_m)


@dataclass(frozen=True)
class EvalFrame:
    spec: FrameSpec
    image: NDArray[np.uint8]
    truth: FrameLabels


class FrameRenderer(Protocol):
    """Renders evaluation frames; must pass ``check_renderer``."""

    layout: PadLayout

    def render(self, spec: FrameSpec) -> EvalFrame: ...


class SynthRenderer:
    """Evaluation frames from ``vision.synth``: plane homographies of the marker art."""

    def __init__(self, layout: PadLayout | None = None) -> None:
        self.layout = layout if layout is not None else helipad_layout()

    def render(self, spec: FrameSpec) -> EvalFrame:
        rng = np.random.default_rng(spec.seed)
        if spec.pose is None:
            squares, hs, markers = spec.decoys
            image = render_decoys(spec.camera, rng, squares, hs, markers, spec.appearance)
            return EvalFrame(spec, image, FrameLabels(pad=False))
        image, synth = _render_pad(self.layout, spec.camera, spec.pose, spec.appearance, rng)
        truth = ground_truth(self.layout, spec.camera, spec.pose, synth.visible_ids)
        return EvalFrame(spec, image, truth)


def ground_truth(
    layout: PadLayout, camera: CameraModel, pose: CameraPose, visible_ids: Sequence[int]
) -> FrameLabels:
    """The truth of a frame showing the pad from ``pose``, given which fiducials are wholly
    visible (in view, facing the camera, unoccluded), as the renderer knows them."""
    corners = project_points(camera, pose, layout.pad_corners_m())
    in_front = bool(np.all((pose.rotation @ layout.pad_corners_m().T)[2] + pose.tvec[2] > 0))
    centre = project_points(camera, pose, np.zeros((1, 3)))[0] if pose.tvec[2] > 0 else None
    readable = max((_readable_px(layout, camera, pose, i) for i in visible_ids), default=0.0)
    return FrameLabels(
        pad=True,
        centre_px=None if centre is None else (float(centre[0]), float(centre[1])),
        corners_px=tuple((float(x), float(y)) for x, y in corners),
        pad_px_across=_across_px(corners) if in_front else 0.0,
        pad_area_px=quad_area(corners) if in_front else 0.0,
        visible_ids=tuple(visible_ids),
        readable_px=readable,
        rvec=pose.rvec,
        tvec_m=pose.tvec,
    )


def _readable_px(layout: PadLayout, camera: CameraModel, pose: CameraPose, marker_id: int) -> float:
    """A fiducial's size in px if it lies in view with its quiet zone, else 0.

    The quiet zone is one of the fiducial's cells all round, within its face (the big
    code's white margin is narrower than a cell, and beyond it lies the ground).
    """
    fid = layout.by_id[marker_id]
    face = layout.face(fid.face)
    flat = layout.corners_2d[marker_id]
    centre = flat.mean(axis=0)
    half = np.array([face.width_m, face.height_m]) / 2.0
    quiet = np.clip(centre + _QUIET_ZONE * (flat - centre), -half, half)
    basis = np.column_stack([np.array(face.right), np.array(face.up)])
    quiet_m = np.array(face.centre_m) + quiet @ basis.T
    px = project_points(camera, pose, quiet_m)
    w, h = camera.width_px, camera.height_px
    if not np.all((px >= -0.5) & (px <= [w - 0.5, h - 0.5])):
        return 0.0
    return _across_px(project_points(camera, pose, layout.corners_3d[marker_id]))


def _across_px(quad: NDArray[np.float64]) -> float:
    """How far a convex quad (4x2) reaches across where it is narrowest (its least caliper
    width: over its edges, the farthest any corner lies from that edge's line)."""
    edges = np.roll(quad, -1, axis=0) - quad
    lengths = np.maximum(np.hypot(edges[:, 0], edges[:, 1]), 1e-12)
    rel = quad[None, :, :] - quad[:, None, :]  # corner j relative to edge i's start
    cross = edges[:, None, 0] * rel[:, :, 1] - edges[:, None, 1] * rel[:, :, 0]
    return float(np.min(np.max(np.abs(cross), axis=1) / lengths))


def eval_specs(
    n_frames: int = DEFAULT_FRAMES, seed: int = 0, config: EvalSetConfig = EvalSetConfig()
) -> list[FrameSpec]:
    """The evaluation set's first ``n_frames`` frames for this seed."""
    if n_frames < 1:
        raise ValueError(f"n_frames must be at least 1, got {n_frames}")
    children = np.random.SeedSequence(seed).spawn(n_frames)
    return [_spec(i, np.random.default_rng(c), config) for i, c in enumerate(children)]


def _spec(index: int, rng: np.random.Generator, cfg: EvalSetConfig) -> FrameSpec:
    scenario = _NAMES[_SLOTS[index % len(_SLOTS)]]
    render_seed = int(rng.integers(0, 2**63 - 1))
    if scenario == "no_pad":
        camera = SITL_FORWARD if rng.random() < 0.5 else SITL_DOWNWARD
        decoys = (int(rng.integers(4, 11)), int(rng.integers(2, 6)), int(rng.integers(2, 7)))
        look = _appearance(rng, cfg, walls=False)
        return FrameSpec(index, scenario, camera, None, look, render_seed, decoys=decoys)
    altitude = math.exp(rng.uniform(math.log(cfg.min_altitude_m), math.log(cfg.max_altitude_m)))
    steep = rng.random() < cfg.steep_fraction
    tilt = float(rng.uniform(cfg.tilt_limit_rad, cfg.steep_tilt_rad) if steep else 0.0)
    if not steep:
        tilt = float(cfg.tilt_limit_rad * math.sqrt(rng.random()))  # uniform over the disc
    edge = bool(rng.random() < cfg.edge_fraction)
    if scenario == "downward":
        camera, walls = SITL_DOWNWARD, bool(rng.random() < cfg.walls_fraction_downward)
        pose = _downward(rng, camera, altitude, tilt, edge)
    else:
        camera, walls = SITL_FORWARD, bool(rng.random() < cfg.walls_fraction_forward)
        pose = _forward(rng, camera, altitude, tilt, edge, cfg.max_forward_range_m)
    look = _appearance(rng, cfg, walls)
    return FrameSpec(index, scenario, camera, pose, look, render_seed, altitude, tilt, edge)


def _appearance(rng: np.random.Generator, cfg: EvalSetConfig, walls: bool) -> Appearance:
    """Ground, light, blur, noise and perhaps a reflection, drawn for one frame."""
    heavy_blur = rng.random() < 0.1
    blur = rng.uniform(1.2, 2.0) if heavy_blur else rng.uniform(0.0, 1.2)
    glare = rng.uniform(40.0, 200.0) if rng.random() < cfg.reflection_fraction else 0.0
    ground = rng.integers(40, 191, 3)
    return Appearance(
        ground_bgr=(int(ground[0]), int(ground[1]), int(ground[2])),
        texture=float(rng.uniform(0.0, 60.0)),
        gain=float(math.exp(rng.uniform(math.log(0.4), math.log(1.3)))),
        offset=float(rng.uniform(-30.0, 30.0)),
        noise_std=float(rng.uniform(0.0, 6.0)),
        blur_sigma_px=float(blur),
        glare=float(glare),
        box_walls=walls,
        supersample=cfg.supersample,
    )


def _aim_point(rng: np.random.Generator, layout: PadLayout) -> NDArray[np.float64]:
    """The pad point the camera is aimed at: its centre, or the nested fiducials' centre."""
    top = sorted((f for f in layout.fiducials if f.face == "top"), key=lambda f: -f.side_m)
    if rng.random() < 0.55 or len(top) < 2:
        return np.zeros(3)
    return np.array(top[1].centre_m, dtype=np.float64)


def _target_pixel(rng: np.random.Generator, camera: CameraModel, edge: bool) -> NDArray[np.float64]:
    """Where the aim point appears: well inside, or near or across an edge."""
    size = np.array([camera.width_px, camera.height_px], dtype=np.float64)
    if not edge:
        return rng.uniform(0.15, 0.85, 2) * size
    fraction = rng.uniform(0.0, 1.0, 2)
    axis = int(rng.integers(0, 2))
    fraction[axis] = rng.choice([-1.0, 1.0]) * rng.uniform(0.35, 0.7) + 0.5  # -0.2..0.15, 0.85..1.2
    return fraction * size


def _place(
    rot: NDArray[np.float64],
    eye: NDArray[np.float64],
    camera: CameraModel,
    pixel: NDArray[np.float64],
    aim: NDArray[np.float64],
    max_range_m: float,
) -> CameraPose | None:
    """Move the pad so that its point ``aim`` lies where ``pixel``'s ray meets the ground;
    ``rot`` is pad(world) -> camera, ``eye`` the camera in the world before the move."""
    ray_cam = np.linalg.solve(camera.matrix, np.array([pixel[0], pixel[1], 1.0]))
    ray = rot.T @ ray_cam
    if ray[2] > -1e-3 * np.linalg.norm(ray):
        return None  # at or above the horizon
    hit = eye + (eye[2] / -ray[2]) * ray
    if np.linalg.norm(hit - eye) > max_range_m:
        return None
    origin = hit - np.array([aim[0], aim[1], 0.0])
    return CameraPose.from_matrix(rot, -rot @ (eye - origin))


def _downward(
    rng: np.random.Generator, camera: CameraModel, altitude: float, tilt: float, edge: bool
) -> CameraPose:
    """A downward camera yawed any way and tilted by ``tilt`` towards any heading; the pad
    where the ray of a pixel drawn by ``_target_pixel`` meets the ground."""
    layout = helipad_layout()
    eye = np.array([0.0, 0.0, altitude])
    for _ in range(_MAX_DRAWS):
        yaw, towards = rng.uniform(0.0, 360.0, 2)
        rot = downward_pose(altitude, (0.0, 0.0), yaw, math.degrees(tilt), towards).rotation
        pixel = _target_pixel(rng, camera, edge)
        pose = _place(rot, eye, camera, pixel, _aim_point(rng, layout), math.inf)
        if pose is not None:
            return pose
    raise RuntimeError(f"no downward view of the pad found at {altitude:.2f} m, tilt {tilt:.2f}")


def _forward(
    rng: np.random.Generator,
    camera: CameraModel,
    altitude: float,
    tilt: float,
    edge: bool,
    max_range_m: float,
) -> CameraPose:
    """A level-mounted forward camera on a vehicle tilted by ``tilt`` towards any side; the
    pad on the ground at a range drawn log-uniform from the nearest the camera can see to
    ``max_range_m`` (further if that is all it can see), redrawn until it falls where
    ``edge`` wants it in the image."""
    layout = helipad_layout()
    half_fov = math.atan(camera.width_px / 2.0 / camera.fx_px)
    lowest = min(math.atan(camera.height_px / 2.0 / camera.fy_px) + tilt, math.radians(89.0))
    near = max(0.3, 0.7 * altitude / math.tan(lowest))
    far = max(max_range_m, 3.0 * near)
    eye = np.array([0.0, 0.0, altitude])
    for _ in range(_MAX_DRAWS):
        heading, towards = rng.uniform(0.0, 2.0 * math.pi, 2)
        rot = _forward_rotation(heading, tilt, towards)  # world -> camera
        bearing = heading + rng.uniform(-1.2, 1.2) * half_fov
        ground_range = math.exp(rng.uniform(math.log(near), math.log(far)))
        aim = _aim_point(rng, layout)
        pad_rot = _rodrigues(np.array([0.0, 0.0, rng.uniform(0.0, 2.0 * math.pi)]))
        hit = np.array([ground_range * math.cos(bearing), ground_range * math.sin(bearing), 0.0])
        origin = hit - pad_rot @ aim  # the pad centre in the world
        pose = CameraPose.from_matrix(rot @ pad_rot, rot @ (origin - eye))
        pixel = project_points(camera, pose, aim.reshape(1, 3))[0]
        in_front = float((rot @ (hit - eye))[2]) > 0.05
        if in_front and _wanted(pixel, camera, edge):
            return pose
    raise RuntimeError(f"no forward view of the pad found at {altitude:.2f} m, tilt {tilt:.2f}")


def _wanted(pixel: NDArray[np.float64], camera: CameraModel, edge: bool) -> bool:
    """Whether the aim point's pixel lies well inside (or, for ``edge``, near or across an
    edge of) the image, as ``_target_pixel`` draws them."""
    f = pixel / np.array([camera.width_px, camera.height_px], dtype=np.float64)
    inside = bool(np.all((f >= 0.15) & (f <= 0.85)))
    near = bool(np.all((f >= -0.2) & (f <= 1.2)))
    return inside if not edge else (near and not inside)


def _forward_rotation(heading: float, tilt: float, towards: float) -> NDArray[np.float64]:
    """World -> camera rotation of a level forward camera facing ``heading`` (from +x,
    counter-clockwise), then tilted by ``tilt`` about the horizontal axis that leans the
    optical axis towards world heading ``towards``."""
    z = np.array([math.cos(heading), math.sin(heading), 0.0])  # optical axis
    x = np.array([math.sin(heading), -math.cos(heading), 0.0])  # image right
    y = np.cross(z, x)  # image down
    cam_to_world = np.column_stack([x, y, z])
    axis = np.array([math.sin(towards), -math.cos(towards), 0.0]) * tilt
    tilt_rot = _rodrigues(axis)
    return np.asarray((tilt_rot @ cam_to_world).T, dtype=np.float64)


def _rodrigues(axis_angle: NDArray[np.float64]) -> NDArray[np.float64]:
    rot, _ = cv2.Rodrigues(np.asarray(axis_angle, dtype=np.float64).reshape(3, 1))
    return np.asarray(rot, dtype=np.float64)


def check_renderer(renderer: FrameRenderer, specs: Sequence[FrameSpec]) -> None:
    """The conformance test of the ``FrameRenderer`` port; raises AssertionError.

    Each spec renders to a uint8 BGR frame of its camera's size, the same twice over; pad
    frames carry truth consistent with the spec's pose, no-pad frames carry none.
    """
    for spec in specs:
        frame = renderer.render(spec)
        again = renderer.render(spec)
        cam = spec.camera
        assert frame.spec == spec, f"frame {spec.index}: the spec must come back unchanged"
        assert frame.image.dtype == np.uint8, f"frame {spec.index}: frames must be uint8"
        assert frame.image.shape == (cam.height_px, cam.width_px, 3), (
            f"frame {spec.index}: shape {frame.image.shape}, camera {cam.width_px}x{cam.height_px}"
        )
        assert np.array_equal(frame.image, again.image), f"frame {spec.index}: not repeatable"
        assert frame.truth == again.truth, f"frame {spec.index}: truth not repeatable"
        assert frame.truth.pad == (spec.pose is not None), f"frame {spec.index}: pad flag"
        if spec.pose is None:
            continue
        expected = ground_truth(renderer.layout, cam, spec.pose, frame.truth.visible_ids)
        assert frame.truth.centre_px == expected.centre_px, f"frame {spec.index}: centre"
        assert frame.truth.tvec_m == spec.pose.tvec, f"frame {spec.index}: pose"
        assert set(frame.truth.visible_ids) <= set(renderer.layout.by_id), (
            f"frame {spec.index}: unknown visible ids {frame.truth.visible_ids}"
        )
