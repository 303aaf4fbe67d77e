"""Frames to observations: the one perception path of the daemon and of every simulation.

:class:`Perception` holds one tracking detector (``vision.detect.PadDetector``) per camera
and frame size and turns each frame the camera produces into a :class:`Sighting`: the
detection (or None) and the :class:`~control.signals.Observation` the autonomy tick reads,
stamped with the time the frame was captured. The daemon (``gcs.daemon``) feeds it the
frames of its video sources; the closed-loop simulator (``sim.closedloop``) feeds it the
frames its renderer draws. Nothing else decides whether a frame is looked at.

Rules, the same everywhere:

- **Every frame is searched.** The tracker's region first; when the track is lost, the
  cheap whole-frame passes (``PadDetector.update_quick``). The slow passes (full
  resolution, sharpened, relit, enlarged) run as a *deep search* on the newest frame that
  needed them, at most one at a time per camera, spaced by ``deep_interval_s`` of frame
  time, the spacing doubling after each deep search that finds nothing up to
  ``deep_max_interval_s`` (a pad gone for seconds is most likely out of view, and the
  cheap passes still search every frame); what it finds is handed to the track at that
  camera's next frame (``PadDetector.adopt``), unless it is older than
  :data:`DEEP_MAX_AGE_S`. A detection or a camera switch resets the spacing.
  Where the deep search runs is the caller's choice of executor: a worker thread in the
  daemon (the tick never waits for it), inline in the simulator (the find arrives with
  the next frame, as it does in the daemon when the worker keeps up).
- **A camera that was not looked at on the previous frame starts cold**: its track is
  forgotten, so a camera switch never follows a stale track.
- **A detector error is this frame's "no pad"** (logged with its traceback and counted in
  ``errors``); it never ends a flight. ``strict=True`` (tests, simulations) re-raises it.

A renderer that can draw part of a frame may pass only the tracked region
(``window=tracked_window(...)``): the detector reads only that region, and when the frame
cannot be settled from it :class:`~vision.detect.NeedsWholeFrame` is raised with nothing
changed, and the same frame is to be passed whole. The answer is the whole frame's.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping
from concurrent.futures import Executor, Future, ThreadPoolExecutor
from dataclasses import dataclass, field
from typing import Any, TypeVar

import numpy as np
from numpy.typing import NDArray

from control.signals import CameraName, Observation
from vision.camera import SITL_DOWNWARD, SITL_FORWARD, CameraModel
from vision.cells import prepare_cells
from vision.detect import Detection, NeedsWholeFrame, PadDetector
from vision.fiducials import Rect
from vision.marker import PadLayout, default_box_layout
from vision.verify import prepare_context

__all__ = [
    "DEEP_INTERVAL_S",
    "DEEP_MAX_AGE_S",
    "DEEP_MAX_INTERVAL_S",
    "SITL_CAMERAS",
    "InlineExecutor",
    "Perception",
    "Sighting",
    "observation_of",
]

log = logging.getLogger(__name__)

SITL_CAMERAS: Mapping[CameraName, CameraModel] = {
    CameraName.FORWARD: SITL_FORWARD,
    CameraName.DOWN: SITL_DOWNWARD,
}
# a deep search's find older than this (frame time) is dropped: the pad has moved on
DEEP_MAX_AGE_S = 0.5
# deep searches of a lost track start this far apart (frame time) and back off to at most
# DEEP_MAX_INTERVAL_S; its frames still get the tracker's and the cheap passes every frame.
# A deep search costs 50-80 ms on this project's SITL frames (one core of a desktop CPU).
DEEP_INTERVAL_S = 0.1
DEEP_MAX_INTERVAL_S = 0.8

_T = TypeVar("_T")


@dataclass(frozen=True)
class Sighting:
    """What one frame showed: the detection (or None) and the observation for the tick."""

    camera: CameraName
    stamp_s: float  # when the frame was captured, in the caller's clock
    detection: Detection | None
    observation: Observation | None


class InlineExecutor(Executor):
    """Runs each submitted call at once, on the caller's thread (deterministic)."""

    def submit(self, fn: Callable[..., _T], /, *args: Any, **kwargs: Any) -> Future[_T]:
        future: Future[_T] = Future()
        try:
            future.set_result(fn(*args, **kwargs))
        except Exception as exc:  # handed to whoever reads the future
            future.set_exception(exc)
        return future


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


@dataclass
class _Camera:
    """One camera's detector at one frame size and its deep search in flight, if any."""

    detector: PadDetector
    pending: Future[Detection | None] | None = None
    pending_stamp_s: float = 0.0
    next_deep_s: float = -math.inf  # frame time from which the next deep search may start
    misses: int = 0  # deep searches in a row that found nothing
    frames_since: int = 0  # frames looked at since the pending search's frame


@dataclass
class Perception:
    """Per-camera detectors; :meth:`look` turns a frame into a :class:`Sighting`.

    ``executor`` runs the deep searches: None starts one worker thread when the first is
    needed (the daemon); :class:`InlineExecutor` runs them on the caller's thread (the
    simulator). Counters: ``frames``, ``deep_runs`` and ``deep_adopted`` (deep searches
    started and those whose find became the track), ``errors`` (detector failures).
    :meth:`close` stops a worker thread of its own.
    """

    models: Mapping[CameraName, CameraModel | None] = field(
        default_factory=lambda: dict(SITL_CAMERAS)
    )
    layout: PadLayout = field(default_factory=default_box_layout)
    executor: Executor | None = None
    deep_interval_s: float = DEEP_INTERVAL_S
    deep_max_interval_s: float = DEEP_MAX_INTERVAL_S
    strict: bool = False
    frames: int = 0
    deep_runs: int = 0
    deep_adopted: int = 0
    errors: int = 0
    _cameras: dict[tuple[CameraName, int, int], _Camera] = field(default_factory=dict)
    _last_camera: CameraName | None = None
    _own_worker: ThreadPoolExecutor | None = None

    def __post_init__(self) -> None:
        if not (math.isfinite(self.deep_interval_s) and self.deep_interval_s >= 0.0):
            raise ValueError(f"deep_interval_s must be >= 0, got {self.deep_interval_s}")
        if not (
            math.isfinite(self.deep_max_interval_s)
            and self.deep_max_interval_s >= self.deep_interval_s
        ):
            raise ValueError(
                f"deep_max_interval_s must be >= deep_interval_s, got {self.deep_max_interval_s}"
            )
        prepare_cells(self.layout)  # the detector's art checks, before the first frame
        prepare_context(self.layout)

    def tracked_window(
        self, camera: CameraName, width_px: int, height_px: int, stamp_s: float
    ) -> Rect | None:
        """The part of this camera's next frame the tracked search reads first (None: the
        whole frame is needed). A finished deep search is handed to the track first."""
        if camera is not self._last_camera:
            return None
        slot = self._slot(camera, width_px, height_px)
        self._collect(slot, stamp_s)
        return slot.detector.tracked_window(width_px, height_px)

    def look(
        self,
        camera: CameraName,
        image: NDArray[np.uint8],
        stamp_s: float,
        window: Rect | None = None,
    ) -> Sighting:
        """Detect the pad in this frame of ``camera`` captured at ``stamp_s``.

        With ``window`` the frame is right only there (see the module docstring): raises
        :class:`NeedsWholeFrame`, with nothing changed, when that is not enough.
        """
        h, w = image.shape[:2]
        if camera is not self._last_camera:
            self._start_cold(camera)
        slot = self._slot(camera, w, h)
        try:
            detection = self._detect(slot, image, stamp_s, window)
        except NeedsWholeFrame:
            raise
        except Exception:  # a detector bug must not end the flight: this frame shows nothing
            if self.strict:
                raise
            self.errors += 1
            log.exception("detector failed on a %s frame %s", camera, image.shape)
            detection = None
        self._last_camera = camera
        self.frames += 1
        slot.frames_since += 1
        obs = None if detection is None else observation_of(detection, camera, stamp_s)
        return Sighting(camera, stamp_s, detection, obs)

    def close(self) -> None:
        """Stop the deep-search worker of its own (a search in progress finishes alone)."""
        if self._own_worker is not None:
            self._own_worker.shutdown(wait=False, cancel_futures=True)
            self._own_worker = None

    def _detect(
        self, slot: _Camera, image: NDArray[np.uint8], stamp_s: float, window: Rect | None
    ) -> Detection | None:
        self._collect(slot, stamp_s)
        if window is not None:
            return slot.detector.update_within(image, window)
        detection, deferred = slot.detector.update_quick(image)
        if detection is not None:
            slot.misses, slot.next_deep_s = 0, -math.inf
        elif deferred and slot.pending is None and stamp_s >= slot.next_deep_s - 1e-9:
            slot.pending = self._deep_executor().submit(slot.detector.search_deep, image)
            slot.pending_stamp_s, slot.frames_since = stamp_s, 0
            spacing = self.deep_interval_s * 2.0 ** min(slot.misses, 30)
            slot.next_deep_s = stamp_s + min(spacing, self.deep_max_interval_s)
            self.deep_runs += 1
        return detection

    def _deep_executor(self) -> Executor:
        if self.executor is not None:
            return self.executor
        if self._own_worker is None:
            self._own_worker = ThreadPoolExecutor(1, thread_name_prefix="helipad-deep-search")
        return self._own_worker

    def _collect(self, slot: _Camera, stamp_s: float) -> None:
        """Hand a finished deep search's find to the track (if still fresh)."""
        pending = slot.pending
        if pending is None or not pending.done():
            return
        slot.pending = None
        try:
            found = pending.result()
        except Exception:
            if self.strict:
                raise
            self.errors += 1
            log.exception("deep detector search failed")
            return
        if found is None:
            slot.misses += 1
            return
        fresh = stamp_s - slot.pending_stamp_s <= DEEP_MAX_AGE_S
        slot.misses, slot.next_deep_s = 0, -math.inf
        if fresh and slot.detector.adopt(found, slot.frames_since):
            self.deep_adopted += 1

    def _start_cold(self, camera: CameraName) -> None:
        """A switch to ``camera``: its detectors forget their tracks and deep searches."""
        for (name, _, _), slot in self._cameras.items():
            if name is camera:
                slot.detector.reset()
                slot.pending, slot.misses, slot.next_deep_s = None, 0, -math.inf

    def _slot(self, camera: CameraName, w: int, h: int) -> _Camera:
        key = (camera, w, h)
        if key not in self._cameras:
            model = self.models.get(camera)
            if model is not None and (model.width_px, model.height_px) != (w, h):
                try:
                    model = model.scaled_to(w, h)
                except ValueError as err:  # another aspect ratio: no intrinsics, no pose
                    log.warning("%s camera %dx%d: %s; detecting without pose", camera, w, h, err)
                    model = None
            self._cameras[key] = _Camera(PadDetector(self.layout, camera=model))
        return self._cameras[key]
