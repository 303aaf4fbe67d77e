"""The daemon's perception from the configuration: each camera's intrinsics and the marker.

- ``[video] forward_calibration`` / ``down_calibration``: a calibration file written by
  ``helipad calibrate`` (OpenCV FileStorage, or a ROS ``camera_info``) replaces the SITL
  camera's intrinsics; ``""`` keeps the SITL's. Frames of another size than the
  calibration's are handled by :class:`gcs.perception.Perception` (same aspect ratio: the
  intrinsics are rescaled; another one: detection without pose, with a warning).
- ``[marker] pad_size_m`` / ``wall_height_m``: the printed pad's side and the landing
  box's wall height, which give every fiducial's size and place (the scale of the pose).
  The defaults are the bundled SITL's landing box (0.5 m pad on a 0.5 m box 0.3 m high).

A missing or unreadable calibration file is a :class:`gcs.config.ConfigError` naming the
key, the file and how to make one; ``helipad run`` builds the perception before it opens
anything, so the error costs nothing but a one-line message.
"""

from __future__ import annotations

from concurrent.futures import Executor

from control.signals import CameraName
from gcs.config import ConfigError, MarkerSection, ServiceConfig, VideoSection
from gcs.perception import SITL_CAMERAS, Perception, Sighting
from gcs.vehicle import LandingTargetBody
from vision.camera import CalibrationError, CameraModel, read_calibration
from vision.marker import PadLayout, default_box_layout

__all__ = [
    "camera_models",
    "describe_perception",
    "landing_target",
    "marker_layout",
    "perception_from_config",
]

_KEYS = {CameraName.FORWARD: "forward_calibration", CameraName.DOWN: "down_calibration"}


def marker_layout(marker: MarkerSection) -> PadLayout:
    """The fiducial layout of a pad ``pad_size_m`` wide on a box as wide, its walls
    ``wall_height_m`` high (the layout ``helipad marker`` prints, and the SITL's box)."""
    return default_box_layout(marker.pad_size_m, marker.wall_height_m)


def camera_models(video: VideoSection) -> dict[CameraName, CameraModel]:
    """Each camera's intrinsics: its calibration file, else the SITL camera's."""
    models = dict(SITL_CAMERAS)
    for camera, key in _KEYS.items():
        path = getattr(video, key)
        if path is None:
            continue
        try:
            models[camera] = read_calibration(path)
        except CalibrationError as err:
            raise ConfigError(
                f"[video] {key}: {err} (write one: helipad calibrate --board chessboard "
                'IMAGES --out camera.yaml, or set it to "" for the SITL camera)',
                f"video.{key}",
            ) from None
    return models


def perception_from_config(
    config: ServiceConfig, *, executor: Executor | None = None
) -> Perception:
    """A fresh perception (one detector per camera and frame size) for one flight; deep
    searches on a worker thread of its own unless ``executor`` says otherwise."""
    return Perception(
        models=camera_models(config.video), layout=marker_layout(config.marker), executor=executor
    )


def landing_target(sighting: Sighting) -> LandingTargetBody | None:
    """The pad relative to the vehicle for LANDING_TARGET, from a downward-camera pose.

    The downward camera looks straight down with the image's top towards the nose, so in
    OpenCV's camera frame (x right, y down the image, z along the optical axis) the body
    axes are forward = -y, right = x, down = z (the camera's small mount offset ignored).
    """
    det = sighting.detection
    if sighting.camera != CameraName.DOWN or det is None or det.pose is None:
        return None
    x, y, z = det.pose.tvec
    return LandingTargetBody(forward_m=-float(y), right_m=float(x), down_m=float(z))


def describe_perception(config: ServiceConfig) -> dict[str, str]:
    """One line per camera and one for the marker, for ``helipad run --check``."""
    models = camera_models(config.video)
    out: dict[str, str] = {}
    for camera, key in _KEYS.items():
        model, path = models[camera], getattr(config.video, key)
        source = f"{path}" if path is not None else "the SITL camera"
        out[f"camera.{camera}"] = (
            f"ok: {source}, {model.width_px}x{model.height_px}, fx {model.fx_px:.1f} px"
        )
    m = config.marker
    out["marker"] = f"ok: pad {m.pad_size_m:g} m, walls {m.wall_height_m:g} m"
    return out
