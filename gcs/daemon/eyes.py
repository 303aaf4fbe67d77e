"""Frames to observations: one tracking detector per camera.

The detector (``vision.detect.PadDetector``) tracks between frames, so each camera keeps its
own; it looks for the bundled landing box's marker layout (for the pose's scale).
Intrinsics default to the SITL's cameras, rescaled to the frame's size; a calibration file
(``helipad calibrate``) replaces them for a real camera.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from control.signals import CameraName, Observation
from gcs.vehicle import LandingTargetBody
from sim.closedloop.perception import observation_of
from sim.render import WorldConfig, world_layout
from vision.camera import SITL_DOWNWARD, SITL_FORWARD, CameraModel
from vision.detect import Detection, PadDetector
from vision.marker import PadLayout

__all__ = ["Eyes", "Sight", "landing_target"]

log = logging.getLogger(__name__)

_DEFAULT_MODELS = {CameraName.FORWARD: SITL_FORWARD, CameraName.DOWN: SITL_DOWNWARD}


@dataclass(frozen=True)
class Sight:
    """What one frame showed: the detection (or None) and the observation for the tick."""

    camera: CameraName
    detection: Detection | None
    observation: Observation | None


@dataclass
class Eyes:
    """Per-camera detectors; ``look`` turns a frame into a :class:`Sight`."""

    models: dict[CameraName, CameraModel] = field(default_factory=lambda: dict(_DEFAULT_MODELS))
    # the bundled SITL's landing box (0.5 m pad on a 0.5 x 0.5 x 0.3 m box): a real box
    # carries the same art, `helipad marker --size-m 0.5`
    layout: PadLayout = field(default_factory=lambda: world_layout(WorldConfig()))
    _detectors: dict[tuple[CameraName, int, int], PadDetector] = field(default_factory=dict)

    def look(self, camera: CameraName, image: NDArray[np.uint8], stamp_s: float) -> Sight:
        detector = self._detector(camera, image)
        try:
            detection = detector.update(image)
        except Exception:  # a detector bug must not end the flight: this frame shows nothing
            log.exception("detector failed on a %s frame %s", camera, image.shape)
            detection = None
        obs = None if detection is None else observation_of(detection, camera, stamp_s)
        return Sight(camera, detection, obs)

    def _detector(self, camera: CameraName, image: NDArray[np.uint8]) -> PadDetector:
        h, w = image.shape[:2]
        key = (camera, w, h)
        if key not in self._detectors:
            model: CameraModel | None = self.models[camera]
            if model is not None and (model.width_px, model.height_px) != (w, h):
                try:
                    model = model.scaled_to(w, h)
                except ValueError as err:  # another aspect ratio: no intrinsics, no pose
                    log.warning("%s camera %dx%d: %s; detecting without pose", camera, w, h, err)
                    model = None
            self._detectors[key] = PadDetector(self.layout, camera=model)
        return self._detectors[key]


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
