"""Evaluation frames from the SITL's own scene renderer: ``vision.evalset``'s renderer port.

:class:`SitlEvalRenderer` implements :class:`vision.evalset.FrameRenderer`. It renders a
:class:`~vision.evalset.FrameSpec` with the same code that draws the SITL's camera streams
(:func:`sim.render.raster.draw_scene`): a textured floor with decals, and the landing box
whose top carries the pad and whose four walls carry the wall codes.

- **Pad frames.** The spec's pad -> camera pose is placed on the box top. The box is as wide
  as the pad and as tall as the layout's walls, and it always has its walls, as in the SITL:
  the spec's ``box_walls`` flag does not remove them. Its floor is one of a few pre-built
  floors (grey concrete, green, brown, pale), the nearest to the spec's ground colour and
  texture. A few decals lie round the box.
- **No-pad frames.** The floor is one of a few worlds with no box but many decals: black
  squares and frames, checkerboards, plain "H" letters and foreign ArUco markers. The
  camera looks at a decal from a pose drawn from the spec's seed (downward camera from
  0.3-5 m; forward camera from 0.5-6 m away), since the spec has no pose.

The spec's light, reflection, blur and noise are then applied to the rendered image as
``vision.synth`` applies them: gain and offset, a soft highlight, Gaussian blur, Gaussian
noise. Worlds are built once per renderer, on first use (about a second each).
Ground truth comes from ``vision.evalset.ground_truth``. Its visible fiducials are those
the SITL's own truth (:mod:`sim.render.truth`) has in front of the camera, facing it, and
wholly inside the image; the box is convex, so nothing hides them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from sim.render.camera import Camera, CameraConfig, CameraMount
from sim.render.raster import draw_scene
from sim.render.realism import DistortionConfig, RealismConfig
from sim.render.truth import ground_truth as sitl_truth
from sim.render.warp import View
from sim.render.world import World, build_world
from sim.render.world_config import BGR, FloorConfig, WorldConfig, random_distractors
from sim.vehicle.ground import LandingBoxConfig
from vision.camera import CameraModel
from vision.evalset import EvalFrame, FrameLabels, FrameSpec, ground_truth
from vision.marker import DEFAULT_PAD_SIZE_M, PadLayout, helipad_layout
from vision.synth import Appearance, CameraPose

__all__ = ["FLOORS", "SitlEvalRenderer"]


@dataclass(frozen=True)
class _Floor:
    bgr: BGR
    variation: float
    tiles: int


FLOORS = (  # the pre-built floors: (B, G, R), brightness variation, tiles per 4 m
    _Floor((134, 134, 134), 0.12, 8),  # grey concrete
    _Floor((80, 118, 92), 0.30, 4),  # green, coarse
    _Floor((62, 88, 128), 0.40, 16),  # brown, busy
    _Floor((176, 178, 170), 0.06, 8),  # pale, plain
)
_NO_PAD_WORLDS = 3
_DECALS_NO_PAD = 28


def _floor_config(floor: _Floor) -> FloorConfig:
    return FloorConfig(base_bgr=floor.bgr, variation=floor.variation, tiles_per_period=floor.tiles)


def _nearest_floor(look: Appearance) -> int:
    """The pre-built floor closest to the spec's ground colour and texture."""

    def distance(floor: _Floor) -> float:
        colour = math.dist(floor.bgr, look.ground_bgr) / 255.0
        return colour + abs(floor.variation - look.texture / 150.0)

    return min(range(len(FLOORS)), key=lambda i: distance(FLOORS[i]))


class SitlEvalRenderer:
    """Evaluation frames drawn by the SITL's renderer (see the module docstring)."""

    def __init__(self, pad_size_m: float = DEFAULT_PAD_SIZE_M, seed: int = 0) -> None:
        nominal = helipad_layout(pad_size_m)
        self.pad_size_m = pad_size_m
        self.box = LandingBoxConfig(size_north_m=pad_size_m, size_east_m=pad_size_m,
                                    height_m=nominal.wall_height_m)  # fmt: skip
        self.seed = seed
        self._pad_worlds: dict[int, World] = {}
        self._empty_worlds: dict[int, World] = {}
        self._cameras: dict[CameraModel, Camera] = {}
        self.layout: PadLayout = self._pad_world(0).layout

    # -- worlds and cameras ------------------------------------------------------------

    def _pad_world(self, k: int) -> World:
        if k not in self._pad_worlds:
            rng = np.random.default_rng([self.seed, 1, k])
            decals = random_distractors(rng, 6, radius_m=4.0, keep_clear_m=1.2)
            config = WorldConfig(box=self.box, pad_size_m=self.pad_size_m,
                                 floor=_floor_config(FLOORS[k]), distractors=decals)  # fmt: skip
            self._pad_worlds[k] = build_world(config, rng)
        return self._pad_worlds[k]

    def _empty_world(self, k: int) -> World:
        if k not in self._empty_worlds:
            rng = np.random.default_rng([self.seed, 2, k])
            decals = random_distractors(rng, _DECALS_NO_PAD, radius_m=3.0, keep_clear_m=0.0)
            floor = _floor_config(FLOORS[k % len(FLOORS)])
            self._empty_worlds[k] = build_world(
                WorldConfig(box=None, floor=floor, distractors=decals), rng
            )
        return self._empty_worlds[k]

    def _camera(self, model: CameraModel) -> Camera:
        if model not in self._cameras:
            realism = RealismConfig(distortion=DistortionConfig() if model.has_distortion else None)
            mount = CameraMount(model, (0.0, 0.0, 0.0), 90.0, model.name or "eval")
            self._cameras[model] = Camera(CameraConfig(mount, realism))
        return self._cameras[model]

    # -- the port ----------------------------------------------------------------------

    def render(self, spec: FrameSpec) -> EvalFrame:
        rng = np.random.default_rng(spec.seed)
        camera = self._camera(spec.camera)
        if spec.pose is None:
            world = self._empty_world(int(rng.integers(_NO_PAD_WORLDS)))
            view = _view(camera, world, _no_pad_pose(spec, world, rng))
            image = _look(_draw(view, world), spec.appearance, rng)
            return EvalFrame(spec, image, FrameLabels(pad=False))
        world = self._pad_world(_nearest_floor(spec.appearance))
        view = _view(camera, world, spec.pose)
        image = _look(_draw(view, world), spec.appearance, rng)
        truth = sitl_truth(camera.model, view, world)
        w, h = camera.model.width_px, camera.model.height_px
        visible = tuple(
            marker_id for marker_id, px in sorted(truth.fiducials_px.items())
            if np.all(px >= 0.0) and np.all(px <= [w - 1, h - 1])
        )  # fmt: skip
        return EvalFrame(spec, image, ground_truth(self.layout, spec.camera, spec.pose, visible))


def _view(camera: Camera, world: World, pose: CameraPose) -> View:
    """The view of a camera at a pad -> camera pose (pad frame: on the box top, or the
    floor's origin in a world without a box)."""
    r = pose.rotation @ world.r_ned_from_pad.T
    t = np.array(pose.tvec) - r @ world.pad_origin_ned
    return View(r, t, -r.T @ t, camera)


def _draw(view: View, world: World) -> NDArray[np.uint8]:
    draw_scene(world, view)
    camera = view.camera
    if camera.remap is None:
        return camera.canvas.copy()
    remap = camera.remap
    return np.asarray(cv2.remap(camera.canvas, remap.map1, remap.map2, cv2.INTER_LINEAR), np.uint8)


def _no_pad_pose(spec: FrameSpec, world: World, rng: np.random.Generator) -> CameraPose:
    """A camera looking at one of the world's decals (pad frame = the floor, z up)."""
    decal = world.config.distractors[int(rng.integers(len(world.config.distractors)))]
    target = np.array([decal.east_m, decal.north_m, 0.0]) + np.append(rng.uniform(-0.3, 0.3, 2), 0)
    if math.atan(spec.camera.width_px / 2.0 / spec.camera.fx_px) > math.radians(35.0):  # forward
        height = math.exp(rng.uniform(math.log(0.3), math.log(3.0)))
        reach = math.exp(rng.uniform(math.log(0.5), math.log(6.0)))
        bearing = rng.uniform(0.0, 2.0 * math.pi)
        eye = target + np.array([reach * math.cos(bearing), reach * math.sin(bearing), height])
        return CameraPose.look_at(tuple(eye), tuple(target), roll_deg=rng.uniform(-12.0, 12.0))
    height = math.exp(rng.uniform(math.log(0.3), math.log(5.0)))
    lean = height * math.tan(rng.uniform(0.0, 0.3))
    side = rng.uniform(0.0, 2.0 * math.pi)
    eye = target + np.array([lean * math.cos(side), lean * math.sin(side), height])
    yaw = rng.uniform(0.0, 2.0 * math.pi)
    return CameraPose.look_at(tuple(eye), tuple(target), up_hint=(math.cos(yaw), math.sin(yaw), 0))


def _look(
    image: NDArray[np.uint8], look: Appearance, rng: np.random.Generator
) -> NDArray[np.uint8]:
    """The spec's light, reflection, blur and noise, in ``vision.synth``'s order."""
    out: NDArray[np.float32] = image.astype(np.float32) * np.float32(look.gain)
    out += np.float32(look.offset)
    h, w = image.shape[:2]
    if look.glare > 0.0:
        cx, cy = rng.uniform(0.2, 0.8) * w, rng.uniform(0.2, 0.8) * h
        sx, sy = rng.uniform(0.05, 0.2) * w, rng.uniform(0.05, 0.2) * h
        ys, xs = np.mgrid[0:h, 0:w].astype(np.float32)
        blob = look.glare * np.exp(-(((xs - cx) / sx) ** 2 + ((ys - cy) / sy) ** 2))
        out += blob.astype(np.float32)[..., None]
    if look.blur_sigma_px > 0.0:
        out = np.asarray(cv2.GaussianBlur(out, (0, 0), look.blur_sigma_px), np.float32)
    if look.noise_std > 0.0:
        out += np.float32(look.noise_std) * rng.standard_normal(out.shape, dtype=np.float32)
    return np.asarray(np.clip(np.rint(out), 0, 255), dtype=np.uint8)
