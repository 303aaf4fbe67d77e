"""The closed loop's eyes: render the camera asked for, run the real detector, translate.

:class:`CameraRig` holds the two cameras of the vehicle (``sim.render``'s forward and
downward mounts with the scenario's realism) and one :class:`vision.detect.PadDetector` per
camera, built with the intrinsics the frames are delivered with. :meth:`CameraRig.look`
renders one frame and returns what the autonomy sees (an
:class:`~control.signals.Observation`, or None) and what is true (:class:`Sight`).

The detector runs on every frame in which some fiducial of the pad (facing the camera)
lies wholly inside the image, its shortest side at least :data:`MIN_DECODABLE_PX` long. On
other frames no fiducial can be decoded (ArUco needs all of a marker's border in view, and
a pixel or so per cell), so they count as "no detection" without running the detector unless
``ScenarioConfig.detect_out_of_view`` is set (the detector's whole-frame fallbacks cost
25-40 ms on an empty forward frame, and they would only ever find false positives); such
a frame also resets that camera's track, so the pad's return is found by a fresh search.

``ScenarioConfig.cold_search_every = k`` runs that fresh (full-frame) search on every k-th
frame only while the pad is not tracked (the detector's own track lasts
``max_lost_frames`` frames; within it the ROI search runs on every frame): the cost of a
frame that finds nothing is the full search (17-40 ms), of a tracked one 1.4-2.2 ms.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numpy.typing import NDArray

from control.signals import CameraName, Observation
from sim.closedloop.scenario import ScenarioConfig
from sim.render import (
    DOWNWARD_MOUNT,
    FORWARD_MOUNT,
    Camera,
    CameraConfig,
    Frame,
    World,
    build_world,
    camera_view,
    render,
)
from sim.render.truth import GroundTruth, ground_truth
from sim.vehicle import VehicleState
from vision.detect import Detection, PadDetector

__all__ = [
    "MIN_DECODABLE_PX",
    "CameraRig",
    "Sight",
    "TruthRig",
    "observation_of",
    "pad_offset_of",
    "shared_world",
]

_WORLDS: dict[tuple[int, int], World] = {}
# A fiducial whose shortest side is shorter than this (2/3 px per cell of its 6x6 grid,
# border included) cannot be decoded: a hover straight above the pad decodes its big code
# down to 5 px and never below; in the default flights no code under 6 px was decoded
MIN_DECODABLE_PX = 4.0


def shared_world(config: ScenarioConfig) -> World:
    """The scenario's world, built once per process (its floor texture takes 0.5 s)."""
    key = (id(config.world), config.world_seed)
    world = _WORLDS.get(key)
    if world is None:
        world = build_world(config.world, np.random.default_rng(config.world_seed))
        _WORLDS.clear()  # one scenario at a time: keep memory flat
        _WORLDS[key] = world
    return world


class Sight(NamedTuple):
    """What one frame really showed (from the renderer's ground truth)."""

    camera: CameraName
    time_s: float
    pad_in_view: bool  # the whole pad top inside the image, facing the camera
    pad_visible: bool  # some fiducial wholly inside the image (the pad is detectable)
    true_offset: tuple[float, float] | None  # pad centre, image-normalised, when in front
    detected: bool
    detector_ran: bool


def pad_offset_of(truth: GroundTruth, width_px: int, height_px: int) -> tuple[float, float] | None:
    """The pad centre's true image offset (detection convention), None when behind."""
    centre = truth.pad_center_px
    if centre is None or not all(math.isfinite(c) for c in centre):
        return None
    return (
        (centre[0] + 0.5 - width_px / 2) / (width_px / 2),
        (centre[1] + 0.5 - height_px / 2) / (height_px / 2),
    )


def observation_of(detection: Detection, camera: CameraName, stamp_s: float) -> Observation:
    """A vision detection as the numbers the autonomy tick reads."""
    w, h = detection.image_size
    pose = detection.pose
    return Observation(
        camera=camera,
        u=float(detection.offset[0]),
        v=float(detection.offset[1]),
        area=float(detection.area_px) / float(w * h),
        confidence=float(detection.confidence),
        stamp_s=stamp_s,
        distance_m=float(pose.distance_m) if pose is not None else None,
    )


def _visible(truth: GroundTruth, width_px: int, height_px: int, min_side_px: float = 0.0) -> bool:
    """Whether some fiducial (facing the camera, in front of it) lies wholly in the image,
    with its shortest side at least ``min_side_px`` long."""
    for corners in truth.fiducials_px.values():
        if (
            np.all(corners[:, 0] >= -0.5)
            and np.all(corners[:, 0] <= width_px - 0.5)
            and np.all(corners[:, 1] >= -0.5)
            and np.all(corners[:, 1] <= height_px - 0.5)
            and (min_side_px <= 0.0 or _shortest_side(corners) >= min_side_px)
        ):
            return True
    return False


def _shortest_side(corners: NDArray[np.float64]) -> float:
    d = corners[[1, 2, 3, 0]] - corners
    return float(np.sqrt(d[:, 0] ** 2 + d[:, 1] ** 2).min())


class CameraRig:
    """Both cameras (delivering grey frames), one detector each; the detector of a camera
    not looked at is reset."""

    def __init__(self, config: ScenarioConfig, rng: np.random.Generator) -> None:
        self.config = config
        self.world = shared_world(config)
        # grey frames: the detector reads only grey, and they cost less to render
        self.cameras = {
            CameraName.FORWARD: Camera(CameraConfig(FORWARD_MOUNT, config.realism, True), rng),
            CameraName.DOWN: Camera(CameraConfig(DOWNWARD_MOUNT, config.realism, True), rng),
        }
        self.detectors = {
            name: PadDetector(self.world.layout, cam.model) for name, cam in self.cameras.items()
        }
        self._last: CameraName | None = None
        self._misses = 0  # consecutive frames without a detection (on the current camera)
        self.detector_runs = 0
        self.skipped_searches = 0

    def _due(self, camera: CameraName) -> bool:
        """Whether to run the detector: always while it may still track, else every k-th."""
        every = self.config.cold_search_every
        if every <= 1 or self._misses <= self.detectors[camera].config.max_lost_frames:
            return True
        return (self._misses - self.detectors[camera].config.max_lost_frames) % every == 0

    def look(
        self, camera: CameraName, state: VehicleState, rng: np.random.Generator
    ) -> tuple[Observation | None, Sight, Frame | None]:
        """Render ``camera`` at the vehicle's state and detect the pad in the frame.

        The frame is rendered only when the detector will run on it (the ground truth says
        whether a fiducial is decodable first); otherwise it is None and so is the
        observation, exactly as a rendered frame the detector skipped.
        """
        if camera is not self._last and self._last is not None:
            self.detectors[self._last].reset()
            self._misses = self.detectors[camera].config.max_lost_frames  # a cold camera
        self._last = camera
        cam = self.cameras[camera]
        w, h = cam.model.width_px, cam.model.height_px
        truth = ground_truth(cam.model, camera_view(cam, state), self.world)
        visible = _visible(truth, w, h)
        decodable = visible and _visible(truth, w, h, MIN_DECODABLE_PX)
        run = decodable or self.config.detect_out_of_view
        due = run and self._due(camera)
        frame = render(cam, state, self.world, state.time_s, rng) if due else None
        detection = self.detectors[camera].update(frame.image) if frame is not None else None
        if not run:
            self.detectors[camera].reset()  # nothing decodable in view: the track is gone
        self._misses = 0 if detection is not None else self._misses + 1
        self.detector_runs += int(due)
        self.skipped_searches += int(run and not due)
        stamp = state.time_s if frame is None else frame.time_s
        obs = None if detection is None else observation_of(detection, camera, stamp)
        sight = Sight(camera, stamp, truth.pad_in_view, visible,
                      pad_offset_of(truth, w, h), detection is not None, due)  # fmt: skip
        return obs, sight, frame


class TruthRig:
    """Fast eyes for training: the pad's true image position plus noise, nothing rendered.

    The pad is "detected" when some fiducial lies wholly in the image (as for the rendered
    rig); its offset gets Gaussian noise of ``noise`` (image-normalised), its area is the
    true quadrilateral's. Same interface as :class:`CameraRig` (the frame is None).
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

    def look(
        self, camera: CameraName, state: VehicleState, rng: np.random.Generator
    ) -> tuple[Observation | None, Sight, None]:
        cam = self.cameras[camera]
        w, h = cam.model.width_px, cam.model.height_px
        truth = ground_truth(cam.model, camera_view(cam, state), self.world)
        visible = _visible(truth, w, h)
        offset = pad_offset_of(truth, w, h)
        obs = None
        if visible and offset is not None and truth.pad_corners_px is not None:
            du, dv = rng.normal(0.0, self.noise, 2)
            x, y = truth.pad_corners_px[:, 0], truth.pad_corners_px[:, 1]
            area = 0.5 * abs(float(np.dot(x, np.roll(y, 1)) - np.dot(y, np.roll(x, 1))))
            obs = Observation(camera, float(np.clip(offset[0] + du, -1, 1)),
                              float(np.clip(offset[1] + dv, -1, 1)), area / (w * h), 1.0,
                              state.time_s)  # fmt: skip
        sight = Sight(
            camera, state.time_s, truth.pad_in_view, visible, offset, obs is not None, False
        )
        return obs, sight, None
