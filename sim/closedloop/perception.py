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
frame that finds nothing is the full search (17-40 ms), of a tracked one about 1 ms.

Two more savings leave the detector's answers as they are (or nearly):

- a frame whose largest fiducial in view is under :data:`MIN_DEEP_SEARCH_PX` gets only the
  detector's quick passes (``update_quick``: the tracked region and the cheap whole-frame
  searches), as the daemon's tick does; its slow passes (~20 ms) almost never find such
  codes;
- while the pad is tracked, only the tracked region is rendered (``render(window=...)``,
  the same pixels there) and the detector reads only it (``update_within``); when that
  does not settle the frame, the whole frame is rendered from the same generator state
  and detected as usual (``whole_frame_retries`` counts these, ~7 % of the frames
  searched).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from control.signals import CameraName, Observation
from sim.closedloop.scenario import ScenarioConfig
from sim.render import (
    DOWNWARD_MOUNT,
    FORWARD_MOUNT,
    Camera,
    CameraConfig,
    CameraMount,
    Frame,
    World,
    build_world,
    camera_view,
    render,
)
from sim.render.effects import NoiseBank, noise_bank
from sim.render.truth import GroundTruth, ground_truth
from sim.vehicle import VehicleState
from vision.detect import Detection, NeedsWholeFrame, PadDetector

__all__ = [
    "MIN_DECODABLE_PX",
    "MIN_DEEP_SEARCH_PX",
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
# A frame whose largest fiducial wholly in view is shorter than this gets only the
# detector's quick passes (the tracked region, the cheap whole-frame searches), as the
# daemon's tick does: in 8 default flights the slow passes (sharpened, relit, enlarged;
# ~20 ms on a 320x240 frame) ran on 170 such frames and found the pad in 5
MIN_DEEP_SEARCH_PX = 12.0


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


def _largest_visible_side(truth: GroundTruth, width_px: int, height_px: int) -> float:
    """The longest shortest side (px) of the fiducials facing the camera, in front of it,
    that lie wholly in the image; -1 when there is none."""
    best = -1.0
    hi_x, hi_y = width_px - 0.5, height_px - 0.5
    for corners in truth.fiducials_px.values():
        (x0, y0), (x1, y1), (x2, y2), (x3, y3) = corners.tolist()
        if (
            min(x0, x1, x2, x3) >= -0.5
            and max(x0, x1, x2, x3) <= hi_x
            and min(y0, y1, y2, y3) >= -0.5
            and max(y0, y1, y2, y3) <= hi_y
        ):
            side = min(
                math.hypot(x1 - x0, y1 - y0),
                math.hypot(x2 - x1, y2 - y1),
                math.hypot(x3 - x2, y3 - y2),
                math.hypot(x0 - x3, y0 - y3),
            )
            best = max(best, side)
    return best


class CameraRig:
    """Both cameras (delivering grey frames), one detector each; the detector of a camera
    not looked at is reset."""

    def __init__(self, config: ScenarioConfig, rng: np.random.Generator) -> None:
        self.config = config
        self.world = shared_world(config)
        # grey frames: the detector reads only grey, and they cost less to render
        self.cameras = {
            CameraName.FORWARD: _grey_camera(config, FORWARD_MOUNT, rng),
            CameraName.DOWN: _grey_camera(config, DOWNWARD_MOUNT, rng),
        }
        self.detectors = {
            name: PadDetector(self.world.layout, cam.model) for name, cam in self.cameras.items()
        }
        self._last: CameraName | None = None
        self._misses = 0  # consecutive frames without a detection (on the current camera)
        self.detector_runs = 0
        self.skipped_searches = 0
        self.whole_frame_retries = 0  # tracked frames rendered again whole (see _detect)

    def _due(self, camera: CameraName) -> bool:
        """Whether to run the detector: always while it may still track, else every k-th."""
        every = self.config.cold_search_every
        if every <= 1 or self._misses <= self.detectors[camera].config.max_lost_frames:
            return True
        return (self._misses - self.detectors[camera].config.max_lost_frames) % every == 0

    def _detect(
        self, camera: CameraName, state: VehicleState, rng: np.random.Generator, largest: float
    ) -> tuple[Frame, Detection | None]:
        """Render and detect. While the pad is tracked, first only the tracked region is
        rendered; when the detector needs more of the frame than that (it lost the pad
        there), the whole frame is rendered from the same generator state (same draws,
        same pixels) and detected as usual."""
        cam, detector = self.cameras[camera], self.detectors[camera]
        w, h = cam.model.width_px, cam.model.height_px
        window = detector.tracked_window(w, h)
        if window is not None:
            before = rng.bit_generator.state
            frame = render(cam, state, self.world, state.time_s, rng, window=window)
            if frame.window is None:  # the camera renders whole frames only
                return frame, self._update(detector, frame, largest)
            try:
                return frame, detector.update_within(frame.image, frame.window)
            except NeedsWholeFrame:
                rng.bit_generator.state = before
                self.whole_frame_retries += 1
        frame = render(cam, state, self.world, state.time_s, rng)
        return frame, self._update(detector, frame, largest)

    @staticmethod
    def _update(detector: PadDetector, frame: Frame, largest: float) -> Detection | None:
        if largest >= MIN_DEEP_SEARCH_PX:
            return detector.update(frame.image)
        # only tiny codes in view: the slow whole-frame passes are left out
        return detector.update_quick(frame.image)[0]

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
        largest = _largest_visible_side(truth, w, h)
        visible = largest >= 0.0
        decodable = largest >= MIN_DECODABLE_PX
        run = decodable or self.config.detect_out_of_view
        due = run and self._due(camera)
        frame, detection = self._detect(camera, state, rng, largest) if due else (None, None)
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
        visible = _largest_visible_side(truth, w, h) >= 0.0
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
