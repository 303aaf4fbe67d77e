"""Frames to observations: one tracking detector per camera.

The detector (``vision.detect.PadDetector``) tracks between frames, so each camera keeps its
own; it looks for the bundled landing box's marker layout (for the pose's scale).
Intrinsics default to the SITL's cameras, rescaled to the frame's size; a calibration file
(``helipad calibrate``) replaces them for a real camera.

A frame's cost is bounded: ``look`` runs the tracker and, when the track is lost, only the
cheap whole-frame passes (``PadDetector.update_quick``). The slow ones (full resolution,
sharpened, relit, enlarged) run on one worker thread on the newest such frame, and what
they find is handed to the track at the next ``look`` of that camera: a re-acquisition
that needs them arrives a frame or two later instead of holding up every tick behind it.
"""

from __future__ import annotations

import logging
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from control.signals import CameraName, Observation
from gcs.vehicle import LandingTargetBody
from sim.closedloop.perception import observation_of
from sim.render import WorldConfig, world_layout
from vision.camera import SITL_DOWNWARD, SITL_FORWARD, CameraModel
from vision.cells import prepare_cells
from vision.detect import Detection, PadDetector
from vision.marker import PadLayout
from vision.verify import prepare_context

__all__ = ["Eyes", "Sight", "landing_target"]

log = logging.getLogger(__name__)

_DEFAULT_MODELS = {CameraName.FORWARD: SITL_FORWARD, CameraName.DOWN: SITL_DOWNWARD}


@dataclass(frozen=True)
class Sight:
    """What one frame showed: the detection (or None) and the observation for the tick."""

    camera: CameraName
    detection: Detection | None
    observation: Observation | None


# a slow search's result older than this is dropped (the pad has moved on)
DEEP_MAX_AGE_S = 0.5


@dataclass
class _Camera:
    """One camera's detector and its slow search in flight, if any."""

    detector: PadDetector
    pending: Future[Detection | None] | None = None
    pending_stamp_s: float = 0.0
    frames_since: int = 0  # frames looked at since the pending search's frame


@dataclass
class Eyes:
    """Per-camera detectors; ``look`` turns a frame into a :class:`Sight`.

    ``background=False`` runs every search inline (``PadDetector.update``), as the
    simulation does. ``deep_runs`` / ``deep_adopted`` count the slow searches started and
    those whose find became the track. ``close`` stops the worker.
    """

    models: dict[CameraName, CameraModel] = field(default_factory=lambda: dict(_DEFAULT_MODELS))
    # the bundled SITL's landing box (0.5 m pad on a 0.5 x 0.5 x 0.3 m box): a real box
    # carries the same art, `helipad marker --size-m 0.5`
    layout: PadLayout = field(default_factory=lambda: world_layout(WorldConfig()))
    background: bool = True
    deep_runs: int = 0
    deep_adopted: int = 0
    _cameras: dict[tuple[CameraName, int, int], _Camera] = field(default_factory=dict)
    _worker: ThreadPoolExecutor | None = None

    def __post_init__(self) -> None:
        prepare_cells(self.layout)  # the detector's art checks, before the first frame
        prepare_context(self.layout)

    def look(self, camera: CameraName, image: NDArray[np.uint8], stamp_s: float) -> Sight:
        slot = self._camera(camera, image)
        try:
            detection = self._detect(slot, image, stamp_s)
        except Exception:  # a detector bug must not end the flight: this frame shows nothing
            log.exception("detector failed on a %s frame %s", camera, image.shape)
            detection = None
        obs = None if detection is None else observation_of(detection, camera, stamp_s)
        return Sight(camera, detection, obs)

    def close(self) -> None:
        """Stop the slow-search worker (a search in progress finishes on its own)."""
        if self._worker is not None:
            self._worker.shutdown(wait=False, cancel_futures=True)
            self._worker = None

    def _detect(self, slot: _Camera, image: NDArray[np.uint8], stamp_s: float) -> Detection | None:
        if not self.background:
            return slot.detector.update(image)
        self._collect(slot, stamp_s)
        detection, deferred = slot.detector.update_quick(image)
        slot.frames_since += 1
        if deferred and slot.pending is None:
            if self._worker is None:
                self._worker = ThreadPoolExecutor(1, thread_name_prefix="helipad-deep-search")
            slot.pending = self._worker.submit(slot.detector.search_deep, image)
            slot.pending_stamp_s, slot.frames_since = stamp_s, 0
            self.deep_runs += 1
        return detection

    def _collect(self, slot: _Camera, stamp_s: float) -> None:
        """Hand a finished slow search's find to the track (if still fresh)."""
        pending = slot.pending
        if pending is None or not pending.done():
            return
        slot.pending = None
        try:
            found = pending.result()
        except Exception:
            log.exception("slow detector search failed")
            return
        fresh = stamp_s - slot.pending_stamp_s <= DEEP_MAX_AGE_S
        if found is not None and fresh and slot.detector.adopt(found, slot.frames_since):
            self.deep_adopted += 1

    def _camera(self, camera: CameraName, image: NDArray[np.uint8]) -> _Camera:
        h, w = image.shape[:2]
        key = (camera, w, h)
        if key not in self._cameras:
            model: CameraModel | None = self.models[camera]
            if model is not None and (model.width_px, model.height_px) != (w, h):
                try:
                    model = model.scaled_to(w, h)
                except ValueError as err:  # another aspect ratio: no intrinsics, no pose
                    log.warning("%s camera %dx%d: %s; detecting without pose", camera, w, h, err)
                    model = None
            self._cameras[key] = _Camera(PadDetector(self.layout, camera=model))
        return self._cameras[key]


def landing_target(sight: Sight) -> LandingTargetBody | None:
    """The pad relative to the vehicle for LANDING_TARGET, from a downward-camera pose.

    The downward camera looks straight down with the image's top towards the nose, so in
    OpenCV's camera frame (x right, y down the image, z along the optical axis) the body
    axes are forward = -y, right = x, down = z (the camera's small mount offset ignored).
    """
    det = sight.detection
    if sight.camera != CameraName.DOWN or det is None or det.pose is None:
        return None
    x, y, z = det.pose.tvec
    return LandingTargetBody(forward_m=-float(y), right_m=float(x), down_m=float(z))
