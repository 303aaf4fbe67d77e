"""Odd viewpoints: the sky, the horizon, inside the box, under the floor, against a wall."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.render import (
    DOWNWARD_MOUNT,
    FORWARD_MOUNT,
    Camera,
    CameraConfig,
    RealismConfig,
    VehiclePose,
    World,
    WorldConfig,
    build_world,
    random_distractors,
    render,
)
from sim.render.raster import INSIDE_BGR

SEED = 99
SKY = WorldConfig().sky_bgr


@pytest.fixture(scope="module")
def world() -> World:
    print(f"seed {SEED}")
    decals = random_distractors(np.random.default_rng(SEED), 8)
    return build_world(WorldConfig(distractors=decals), np.random.default_rng(SEED))


def _cam(mount_name: str, realism: RealismConfig | None = None) -> Camera:
    mount = FORWARD_MOUNT if mount_name == "forward" else DOWNWARD_MOUNT
    return Camera(CameraConfig(mount, realism or RealismConfig()), np.random.default_rng(SEED))


def _is_sky(pixels: np.ndarray) -> np.ndarray:
    return np.asarray(np.all(pixels == np.array(SKY, dtype=np.uint8), axis=-1))


def test_looking_up_shows_only_sky(world: World) -> None:
    frame = render(
        _cam("forward"),
        VehiclePose(-2, 0, -1.0, pitch_rad=1.3),
        world,
        0.0,
        np.random.default_rng(1),
    )
    assert _is_sky(frame.image).all()
    assert not frame.truth.pad_in_view


def test_a_level_forward_camera_sees_the_floor_up_to_a_clean_horizon(world: World) -> None:
    """Sky exactly above the horizon, floor below it: nothing behind the camera folds in."""
    camera = _cam("forward")
    for roll in (0.0, 0.3, -0.5):
        pose = VehiclePose(-6.0, 3.0, -1.2, roll_rad=roll, yaw_rad=2.0)
        image = render(camera, pose, world, 0.0, np.random.default_rng(1)).image
        m = camera.model
        ys, xs = np.mgrid[0 : m.height_px, 0 : m.width_px]
        # the NED down component of each pixel's ray (camera tilted, then the body rolled)
        tilt = math.radians(FORWARD_MOUNT.tilt_down_deg)
        x, y = (xs - m.cx_px) / m.fx_px, (ys - m.cy_px) / m.fy_px
        down = math.cos(roll) * (y * math.cos(tilt) + math.sin(tilt)) + math.sin(roll) * x
        above, below = down < -0.01, down > 0.03
        assert above.sum() > 1000 and below.sum() > 1000
        assert _is_sky(image[above]).all()
        assert not _is_sky(image[below]).any()


@pytest.mark.parametrize("mount_name", ["forward", "downward"])
def test_inside_the_box_and_under_the_floor_the_frame_is_dark(
    world: World, mount_name: str
) -> None:
    camera = _cam(mount_name)
    for pose in (VehiclePose(0.0, 0.05, -0.12), VehiclePose(3.0, 0.0, 0.4)):
        frame = render(camera, pose, world, 0.0, np.random.default_rng(1))
        assert np.all(frame.image == np.array(INSIDE_BGR, np.uint8))
        assert not frame.truth.pad_in_view and frame.truth.fiducials_px == {}


def test_landed_on_the_pad_the_downward_camera_sees_the_pad_up_close(world: World) -> None:
    frame = render(
        _cam("downward"), VehiclePose(0.02, 0.0, -0.3), world, 0.0, np.random.default_rng(1)
    )
    assert frame.truth.pad_corners_px is not None and not frame.truth.pad_in_view
    assert frame.image.min() < 30 and frame.image.max() > 200  # black code and white art


def test_a_wall_reaching_behind_the_camera_is_clipped_not_wrapped(world: World) -> None:
    """Right against the south wall, looking along it: the wall fills one side of the view
    and nothing of it appears mirrored on the other."""
    camera = _cam("forward")
    pose = VehiclePose(
        -0.27 - 0.17 * math.cos(1.45), -0.3 - 0.17 * math.sin(1.45), -0.1, yaw_rad=1.45
    )
    frame = render(camera, pose, world, 0.0, np.random.default_rng(1))
    image = frame.image.astype(np.int16)
    w = camera.model.width_px
    left, right = image[:, : w // 5], image[:, -w // 5 :]
    assert left.std() < right.std()  # the plain white wall on the left, the world on the right
    assert np.abs(left.mean(axis=(0, 1)) - np.array(WorldConfig().box_bgr)).max() < 60


def test_random_poses_never_crash(world: World) -> None:
    rng = np.random.default_rng(SEED)
    cameras = [
        _cam("forward", RealismConfig.everything()),
        _cam("downward", RealismConfig.everything()),
    ]
    for i in range(60):
        n, e = rng.uniform(-1.0, 1.0, 2)
        angles = [float(a) for a in rng.uniform(-math.pi, math.pi, 3)]
        motion = [float(v) for v in rng.normal(0.0, 2.0, 6)]
        pose = VehiclePose(float(n), float(e), float(rng.uniform(-4.0, 0.3)), *angles, *motion)
        frame = render(cameras[i % 2], pose, world, i / 30, rng)
        assert frame.image.dtype == np.uint8 and frame.image.flags.c_contiguous
        assert frame.image.shape == (frame.camera_model.height_px, frame.camera_model.width_px, 3)
