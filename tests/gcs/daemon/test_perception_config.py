"""``perception_from_config``: the cameras' calibration files and the printed marker's size
make the daemon's perception (real OpenCV on rendered frames, calibration files written by
vision's own writer)."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from numpy.typing import NDArray

from control.signals import CameraName
from gcs.config import ConfigError, MarkerSection, ServiceConfig, load_config
from gcs.daemon.perception_config import (
    camera_models,
    describe_perception,
    marker_layout,
    perception_from_config,
)
from gcs.perception import InlineExecutor, Perception, Sighting
from vision.camera import SITL_DOWNWARD, SITL_FORWARD, CameraModel, write_calibration
from vision.marker import PadLayout, default_box_layout
from vision.synth import Appearance, downward_pose, render_pad

LOOK = Appearance(texture=20.0, noise_std=1.5)
SEED = 7  # the renderer's ground texture and noise


def _frame(
    layout: PadLayout, camera: CameraModel, height_m: float, offset_m: tuple[float, float]
) -> tuple[NDArray[np.uint8], float]:
    pose = downward_pose(height_m, offset_m, yaw_deg=20.0)
    image, truth = render_pad(layout, camera, pose, LOOK, np.random.default_rng(SEED))
    assert truth.visible_ids, "the pad must be in view"
    return image, math.hypot(height_m, math.hypot(*offset_m))


def _inline(cfg: ServiceConfig) -> Perception:
    return perception_from_config(cfg, executor=InlineExecutor())


def _look(perception: Perception, image: NDArray[np.uint8], t: float) -> Sighting:
    """The second of two looks at the same frame: a deep search's find has arrived."""
    perception.look(CameraName.DOWN, image, t)
    return perception.look(CameraName.DOWN, image, t + 0.04)


def _config(
    forward_calibration: Path | None = None, down_calibration: Path | None = None
) -> ServiceConfig:
    video = replace(
        ServiceConfig().video,
        forward_calibration=forward_calibration,
        down_calibration=down_calibration,
    )
    return replace(ServiceConfig(), video=video)


def test_without_files_the_cameras_are_the_sitl_cameras_and_the_box_the_sitl_box() -> None:
    cfg = ServiceConfig()
    assert camera_models(cfg.video) == {
        CameraName.FORWARD: SITL_FORWARD,
        CameraName.DOWN: SITL_DOWNWARD,
    }
    assert marker_layout(cfg.marker) == default_box_layout()
    perception = perception_from_config(cfg)
    assert perception.layout == Perception().layout and perception.models == Perception().models


@pytest.mark.parametrize("suffix", [".yaml", ".json", ".xml"])
def test_a_calibration_file_gives_a_pose_at_another_aspect_ratio(
    tmp_path: Path, suffix: str
) -> None:
    # A real downward camera delivering 16:9 frames (the SITL's is 4:3): calibrated at
    # 1280x720 with a little barrel distortion, streaming 640x360 (the rescale rule).
    real = CameraModel(1280, 720, 910.0, 905.0, 652.0, 351.0, (-0.08, 0.02, 0.0, 0.0, 0.0), "cam")
    calibration = write_calibration(tmp_path / f"down{suffix}", real, reprojection_error_px=0.3)
    streamed = real.scaled_to(640, 360)
    layout = marker_layout(MarkerSection())
    image, distance = _frame(layout, streamed, 1.4, (0.15, -0.1))

    calibrated = _inline(_config(down_calibration=calibration))
    sight = _look(calibrated, image, 1.0)
    assert sight.detection is not None and sight.detection.pose is not None
    assert sight.detection.pose.distance_m == pytest.approx(distance, rel=0.03)
    assert sight.observation is not None and sight.observation.distance_m is not None

    sitl = _inline(ServiceConfig())  # 4:3 intrinsics, 16:9 frames
    blind = _look(sitl, image, 1.0)
    assert blind.detection is not None and blind.detection.pose is None


def test_a_forward_calibration_applies_to_the_forward_camera_only(tmp_path: Path) -> None:
    vga = CameraModel.from_diagonal_fov(640, 480, 70.0, "vga")
    path = write_calibration(tmp_path / "forward.yaml", vga)
    models = camera_models(_config(forward_calibration=path).video)
    assert models[CameraName.FORWARD] == replace(vga, dist_coeffs=(0.0,) * 5)
    assert models[CameraName.DOWN] == SITL_DOWNWARD


@pytest.mark.parametrize("pad_size_m", [0.8, 0.25])
def test_the_marker_size_sets_the_scale_of_the_pose(pad_size_m: float) -> None:
    marker = MarkerSection(pad_size_m=pad_size_m, wall_height_m=0.35 * pad_size_m)
    printed = marker_layout(marker)  # what helipad marker --size-m prints
    assert printed.size_m == pad_size_m
    height = 2.5 * pad_size_m
    image, distance = _frame(printed, SITL_DOWNWARD, height, (0.1 * pad_size_m, 0.0))

    right = _inline(replace(ServiceConfig(), marker=marker))
    seen = _look(right, image, 0.0).detection
    assert seen is not None and seen.pose is not None
    assert seen.pose.distance_m == pytest.approx(distance, rel=0.03)

    # the default 0.5 m marker scales the same picture by 0.5 / pad_size_m
    wrong = _inline(ServiceConfig())
    assumed = _look(wrong, image, 0.0).detection
    assert assumed is not None and assumed.pose is not None
    assert assumed.pose.distance_m == pytest.approx(distance * 0.5 / pad_size_m, rel=0.03)


def test_the_wall_markers_follow_the_wall_height() -> None:
    layout = marker_layout(MarkerSection(pad_size_m=0.8, wall_height_m=0.28))
    north = layout.face("north")
    assert north.height_m == pytest.approx(0.28)
    assert north.centre_m == pytest.approx((0.0, 0.4, -0.14))
    assert layout.by_id[199].side_m == pytest.approx(0.28 * 0.8)  # as helipad marker prints


def test_a_missing_calibration_file_is_a_config_error(tmp_path: Path) -> None:
    missing = tmp_path / "gone.yaml"
    with pytest.raises(ConfigError, match=r"\[video\] down_calibration: .*gone.yaml") as info:
        perception_from_config(_config(down_calibration=missing))
    assert info.value.key == "video.down_calibration"
    assert "helipad calibrate" in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize(
    "text",
    [
        "%YAML:1.0\n---\nimage_width: 640\n",  # no camera_matrix
        "not: [valid, yaml\n",
        "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n"
        "camera_matrix: [-1, 0, 320, 0, 500, 240, 0, 0, 1]\n",  # a negative focal length
    ],
)
def test_a_corrupt_calibration_file_is_a_config_error(tmp_path: Path, text: str) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    before = path.read_bytes()
    cfg = load_config(None, {"HELIPAD_VIDEO_FORWARD_CALIBRATION": str(path)}, {})
    with pytest.raises(ConfigError, match=r"\[video\] forward_calibration: .*bad.yaml") as info:
        camera_models(cfg.video)
    assert "\n" not in str(info.value)
    assert path.read_bytes() == before  # nothing lost: the file is left as it was


def test_describe_perception_says_where_the_intrinsics_come_from(tmp_path: Path) -> None:
    path = write_calibration(tmp_path / "down.yaml", CameraModel.from_diagonal_fov(640, 480, 70.0))
    lines = describe_perception(_config(down_calibration=path))
    assert lines["camera.down"].startswith(f"ok: {path}, 640x480")
    assert lines["camera.forward"].startswith("ok: the SITL camera, 640x360")
    assert lines["marker"] == "ok: pad 0.5 m, walls 0.3 m"
