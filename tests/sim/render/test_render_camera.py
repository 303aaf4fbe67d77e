"""The camera test: the real detector finds the pad where the true pose puts it.

Frames of both cameras are rendered from known vehicle poses; ``vision.detect`` finds the
pad's corners, which must lie within 2 px of the ground truth's projection of the pad, with
and without lens distortion. The raw fiducial corners, wall markers included, are checked
against their own truth too.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.render import (
    DOWNWARD_MOUNT,
    FORWARD_MOUNT,
    Camera,
    CameraConfig,
    DistortionConfig,
    RealismConfig,
    RenderedFrame,
    VehiclePose,
    World,
    WorldConfig,
    build_world,
    render,
)
from vision.detect import Detection, PadDetector

SEED = 20261214
TOLERANCE_PX = 2.0

DOWNWARD_POSES = [
    VehiclePose(0.0, 0.0, -1.5),
    VehiclePose(0.15, -0.1, -1.6, yaw_rad=0.7),
    VehiclePose(-0.3, 0.25, -2.5, roll_rad=0.08, pitch_rad=-0.06, yaw_rad=-2.0),
    VehiclePose(0.4, 0.4, -4.0, roll_rad=-0.1, yaw_rad=3.0),
    VehiclePose(0.05, 0.0, -1.7, pitch_rad=0.12, yaw_rad=1.2),
]
FORWARD_POSES = [
    VehiclePose(-1.5, 0.0, -1.5, pitch_rad=-0.3),
    VehiclePose(-2.0, 0.3, -2.0, pitch_rad=-0.4),
    VehiclePose(-1.0, 0.0, -1.2, pitch_rad=-0.5),
    VehiclePose(-2.5, 0.0, -1.0, pitch_rad=-0.1),
    VehiclePose(0.0, -2.0, -1.8, pitch_rad=-0.4, yaw_rad=math.pi / 2),
    VehiclePose(1.8, 1.2, -1.6, roll_rad=0.15, pitch_rad=-0.35, yaw_rad=-2.55),
]


@pytest.fixture(scope="module")
def world() -> World:
    print(f"seed {SEED}")
    return build_world(WorldConfig(), np.random.default_rng(SEED))


def _camera(mount_name: str, distorted: bool) -> Camera:
    mount = DOWNWARD_MOUNT if mount_name == "downward" else FORWARD_MOUNT
    realism = RealismConfig(distortion=DistortionConfig() if distorted else None)
    return Camera(CameraConfig(mount, realism), np.random.default_rng(SEED))


def _detect(frame: RenderedFrame, world: World) -> Detection:
    det = PadDetector(world.layout, frame.camera_model).detect(frame.image)
    assert det is not None, "the detector found no pad"
    return det


def _corner_error_px(det: Detection, frame: RenderedFrame) -> float:
    assert frame.pad_corners_px is not None
    return float(np.linalg.norm(det.corners - frame.pad_corners_px, axis=1).max())


@pytest.mark.parametrize("distorted", [False, True], ids=["pinhole", "distorted"])
@pytest.mark.parametrize(
    ("mount_name", "pose"),
    [("downward", p) for p in DOWNWARD_POSES] + [("forward", p) for p in FORWARD_POSES],
)
def test_detected_pad_corners_match_the_true_pose(
    world: World, mount_name: str, pose: VehiclePose, distorted: bool
) -> None:
    camera = _camera(mount_name, distorted)
    frame = render(camera, pose, world, 1.0, np.random.default_rng(SEED))
    assert frame.truth.pad_in_view
    assert frame.camera_model.has_distortion == distorted
    det = _detect(frame, world)
    assert _corner_error_px(det, frame) <= TOLERANCE_PX


@pytest.mark.parametrize(
    "pose",
    [
        VehiclePose(-2.0, 0.3, -0.6, pitch_rad=-0.05),  # south wall, pad out of sight
        VehiclePose(0.3, -2.2, -0.45, yaw_rad=math.pi / 2 + 0.2),  # west wall
        VehiclePose(-1.4, 1.4, -0.5, pitch_rad=-0.1, yaw_rad=-math.pi / 4),  # two walls
    ],
)
def test_wall_markers_sit_where_the_box_puts_them(world: World, pose: VehiclePose) -> None:
    """Raw fiducial corners (the detector's observations) against their ground truth, and
    the pad placed from the walls alone: they hang below the pad, as a box's sides do, in
    the world and in ``World.layout`` alike."""
    frame = render(_camera("forward", False), pose, world, 0.0, np.random.default_rng(SEED))
    det = _detect(frame, world)
    walls = [o for o in det.fiducials if o.face != "top"]
    assert walls, f"no wall marker found (ids {det.ids})"
    for obs in det.fiducials:
        truth = frame.truth.fiducials_px[obs.marker_id]
        assert np.linalg.norm(obs.corners - truth, axis=1).max() <= 1.0, obs.marker_id
    assert _corner_error_px(det, frame) <= TOLERANCE_PX


def test_the_pad_follows_the_vehicle_as_it_moves_and_yaws(world: World) -> None:
    """Along a drifting, turning descent the detected centre tracks the true one, and the
    image moves the way the frames say: flying north moves the pad down the image, yawing
    right turns it anticlockwise."""
    camera = _camera("downward", False)
    detector = PadDetector(world.layout, camera.model)
    rng = np.random.default_rng(SEED)
    centres = []
    for i in range(12):
        s = i / 11
        pose = VehiclePose(0.25 * s - 0.1, 0.15 * math.sin(3 * s), -2.0 + 0.9 * s, yaw_rad=0.8 * s)
        frame = render(camera, pose, world, i / 30, rng)
        det = detector.update(frame.image)
        assert det is not None and frame.truth.pad_center_px is not None
        assert math.dist(det.center_px, frame.truth.pad_center_px) <= TOLERANCE_PX
        centres.append(det.center_px)
    still = render(camera, VehiclePose(0.0, 0.0, -1.5), world, 0.0, rng).truth
    north = render(camera, VehiclePose(0.2, 0.0, -1.5), world, 0.0, rng).truth
    east = render(camera, VehiclePose(0.0, 0.2, -1.5), world, 0.0, rng).truth
    turned = render(camera, VehiclePose(0.0, 0.0, -1.5, yaw_rad=0.3), world, 0.0, rng).truth
    assert still.pad_center_px is not None and north.pad_center_px is not None
    assert east.pad_center_px is not None and still.pad_corners_px is not None
    assert still.pad_center_px == pytest.approx((camera.model.cx_px, camera.model.cy_px), abs=1e-6)
    assert north.pad_center_px[1] > still.pad_center_px[1] + 20  # pad behind: lower in the image
    assert east.pad_center_px[0] < still.pad_center_px[0] - 20  # pad to the left
    assert turned.pad_corners_px is not None
    top_edge = turned.pad_corners_px[1] - turned.pad_corners_px[0]
    assert math.atan2(top_edge[1], top_edge[0]) == pytest.approx(-0.3, abs=1e-6)  # CCW
