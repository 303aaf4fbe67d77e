"""The closed loop's cameras: render a frame, hand it to the one perception path, and say
what was true.

:class:`RenderedCameras` holds the vehicle's two cameras (``sim.render``'s forward and
downward mounts with the scenario's realism) and one :class:`gcs.perception.Perception`,
the same object the daemon detects with, its deep searches run inline (their finds reach
the track with the next frame, as in the daemon when its worker keeps up). Every frame the
flight asks for is rendered and searched; the renderer's ground truth is computed beside it
for the metrics and the simulated pilot only (:class:`FrameTruth`), and never tells the
perception anything.

One saving leaves the answers as they are: while the pad is tracked only the tracked
region is rendered (``render(window=...)``, the same pixels there) and the perception reads
only it; when that does not settle the frame the whole frame is rendered from the same
generator state and searched as usual (``whole_frame_retries`` counts these).

:class:`GroundTruthCameras` is the fast rig for training only: the pad's true image
position plus noise, nothing rendered, nothing detected. Whatever uses it says
``perception: "truth"``.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from control.signals import CameraName, Observation
from gcs.perception import InlineExecutor, Perception, Sighting
from sim.closedloop.scenario import ScenarioConfig
from sim.render import (
    DOWNWARD_MOUNT,
    FORWARD_MOUNT,
    Camera,
    CameraConfig,
    CameraMount,
    RenderedFrame,
    World,
    build_world,
    camera_view,
    render,
)
from sim.render.effects import NoiseBank, noise_bank
from sim.render.truth import GroundTruth, ground_truth
from sim.vehicle import VehicleState
from vision.detect import Detection, NeedsWholeFrame

__all__ = [
    "FrameTruth",
    "GroundTruthCameras",
    "RenderedCameras",
    "is_false_detection",
    "pad_offset_of",
    "shared_world",
]

_WORLDS: dict[tuple[int, int], World] = {}


def shared_world(config: ScenarioConfig) -> World:
    """The scenario's world, built once per process (its floor texture takes 0.5 s)."""
    key = (id(config.world), config.world_seed)
    world = _WORLDS.get(key)
    if world is None:
        world = build_world(config.world, np.random.default_rng(config.world_seed))
        _WORLDS.clear()  # one scenario at a time: keep memory flat
        _WORLDS[key] = world
    return world


_BANKS: dict[tuple[object, ...], NoiseBank] = {}


def _shared_noise(config: ScenarioConfig, camera: CameraConfig) -> NoiseBank | None:
    """The sensor-noise bank of this camera, drawn once per process (from the world seed)
    and shared by its flights: each frame still takes its window at an offset drawn from
    the flight's camera generator, and drawing a bank costs ~30 ms a camera per flight."""
    noise = config.realism.noise
    if noise is None:
        return None
    model = camera.mount.model
    key = (noise, model.width_px, model.height_px, camera.grey, config.world_seed)
    bank = _BANKS.get(key)
    if bank is None:
        rng = np.random.default_rng([config.world_seed, 0x4015E, model.width_px])
        bank = noise_bank(model.height_px, model.width_px, noise, rng, camera.grey)
        if len(_BANKS) >= 4:
            _BANKS.clear()  # one scenario at a time: keep memory flat
        _BANKS[key] = bank
    return bank


def _grey_camera(config: ScenarioConfig, mount: CameraMount, rng: np.random.Generator) -> Camera:
    camera = CameraConfig(mount, config.realism, True)
    return Camera(camera, rng, _shared_noise(config, camera))


class FrameTruth(NamedTuple):
    """What one frame really showed (the renderer's ground truth), and what was detected."""

    camera: CameraName
    time_s: float  # capture time
    pad_in_view: bool  # the whole pad top inside the image, facing the camera
    pad_visible: bool  # some fiducial wholly inside the image (the pad is detectable)
    true_offset: tuple[float, float] | None  # pad centre, image-normalised, when in front
    detected: bool
    false_detection: bool  # detected, but no fiducial in view or a pad width off


def pad_offset_of(truth: GroundTruth, width_px: int, height_px: int) -> tuple[float, float] | None:
    """The pad centre's true image offset (detection convention), None when behind."""
    centre = truth.pad_center_px
    if centre is None or not all(math.isfinite(c) for c in centre):
        return None
    return (
        (centre[0] + 0.5 - width_px / 2) / (width_px / 2),
        (centre[1] + 0.5 - height_px / 2) / (height_px / 2),
    )


def _any_fiducial_in_view(truth: GroundTruth, width_px: int, height_px: int) -> bool:
    """Whether some fiducial facing the camera, in front of it, lies wholly in the image."""
    hi_x, hi_y = width_px - 0.5, height_px - 0.5
    for corners in truth.fiducials_px.values():
        xs, ys = corners[:, 0], corners[:, 1]
        if xs.min() >= -0.5 and xs.max() <= hi_x and ys.min() >= -0.5 and ys.max() <= hi_y:
            return True
    return False


def _pad_width_px(truth: GroundTruth) -> float:
    """The projected pad's longest side (px); inf when a corner is behind the camera."""
    corners = truth.pad_corners_px
    if corners is None:
        return math.inf
    return float(np.max(np.hypot(*(np.roll(corners, -1, axis=0) - corners).T)))


def is_false_detection(detection: Detection | None, truth: GroundTruth, visible: bool) -> bool:
    """A detection while no fiducial is in view, or one whose centre is more than a pad
    width from the true centre."""
    if detection is None:
        return False
    if not visible:
        return True
    centre = truth.pad_center_px
    if centre is None:
        return False
    off = math.hypot(detection.center_px[0] - centre[0], detection.center_px[1] - centre[1])
    return off > _pad_width_px(truth)


class RenderedCameras:
    """Both cameras (delivering grey frames) and the one perception path behind them."""

    def __init__(self, config: ScenarioConfig, rng: np.random.Generator) -> None:
        self.config = config
        self.world = shared_world(config)
        # grey frames: the detector reads only grey, and they cost less to render
        self.cameras = {
            CameraName.FORWARD: _grey_camera(config, FORWARD_MOUNT, rng),
            CameraName.DOWN: _grey_camera(config, DOWNWARD_MOUNT, rng),
        }
        self.perception = Perception(
            models={name: cam.model for name, cam in self.cameras.items()},
            layout=self.world.layout,
            executor=InlineExecutor(),
            strict=True,
        )
        self.whole_frame_retries = 0  # tracked frames rendered again whole
        self.last_frame: RenderedFrame | None = None  # the frame searched last (for tests, plots)

    @property
    def detector_runs(self) -> int:
        return self.perception.frames

    def see(
        self, camera: CameraName, state: VehicleState, rng: np.random.Generator
    ) -> tuple[Observation | None, FrameTruth]:
        """Render ``camera``'s frame at the vehicle state ``state`` (captured at its time)
        and run the perception on it."""
        cam = self.cameras[camera]
        w, h = cam.model.width_px, cam.model.height_px
        t = state.time_s
        sighting = self._look(camera, cam, state, rng)
        frame = self.last_frame
        assert frame is not None
        # where the camera was, as the renderer worked it out for this frame (its area, if
        # any, is not used by the ground truth)
        truth = ground_truth(cam.model, frame.view, self.world)
        visible = _any_fiducial_in_view(truth, w, h)
        det = sighting.detection
        seen = FrameTruth(camera, t, truth.pad_in_view, visible, pad_offset_of(truth, w, h),
                          det is not None, is_false_detection(det, truth, visible))  # fmt: skip
        return sighting.observation, seen

    def _look(
        self, camera: CameraName, cam: Camera, state: VehicleState, rng: np.random.Generator
    ) -> Sighting:
        w, h, t = cam.model.width_px, cam.model.height_px, state.time_s
        window = self.perception.tracked_window(camera, w, h, t)
        if window is not None:
            before = rng.bit_generator.state
            frame = render(cam, state, self.world, t, rng, window=window)
            try:
                sighting = self.perception.look(camera, frame.image, t, window=frame.window)
            except NeedsWholeFrame:
                rng.bit_generator.state = before
                self.whole_frame_retries += 1
            else:
                self.last_frame = frame
                return sighting
        frame = self.last_frame = render(cam, state, self.world, t, rng)
        return self.perception.look(camera, frame.image, t)


class GroundTruthCameras:
    """Fast eyes for training only: the pad's true image position plus noise.

    The pad is "detected" when some fiducial lies wholly in the image; its offset gets
    Gaussian noise of ``noise`` (image-normalised), its area is the true quadrilateral's.
    Nothing is rendered or detected. Same interface as :class:`RenderedCameras`.
    """

    def __init__(
        self, config: ScenarioConfig, rng: np.random.Generator, noise: float = 0.01
    ) -> None:
        self.config = config
        self.world = shared_world(config)
        self.cameras = {
            CameraName.FORWARD: Camera(CameraConfig(FORWARD_MOUNT), None),
            CameraName.DOWN: Camera(CameraConfig(DOWNWARD_MOUNT), None),
        }
        self.noise = noise
        self.detector_runs = 0

    def see(
        self, camera: CameraName, state: VehicleState, rng: np.random.Generator
    ) -> tuple[Observation | None, FrameTruth]:
        cam = self.cameras[camera]
        w, h = cam.model.width_px, cam.model.height_px
        truth = ground_truth(cam.model, camera_view(cam, state), self.world)
        visible = _any_fiducial_in_view(truth, w, h)
        offset = pad_offset_of(truth, w, h)
        obs = None
        if visible and offset is not None and truth.pad_corners_px is not None:
            du, dv = rng.normal(0.0, self.noise, 2)
            x, y = truth.pad_corners_px[:, 0], truth.pad_corners_px[:, 1]
            area = 0.5 * abs(float(np.dot(x, np.roll(y, 1)) - np.dot(y, np.roll(x, 1))))
            obs = Observation(camera, float(np.clip(offset[0] + du, -1, 1)),
                              float(np.clip(offset[1] + dv, -1, 1)), area / (w * h), 1.0,
                              state.time_s)  # fmt: skip
        seen = FrameTruth(
            camera, state.time_s, truth.pad_in_view, visible, offset, obs is not None, False
        )
        return obs, seen
