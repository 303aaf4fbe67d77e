"""LANDING_TARGET from the downward camera: a rendered frame, the real detector, the
conversion to the body frame, checked against where the pad truly is."""

from __future__ import annotations

import math

import numpy as np
import pytest

from control.signals import CameraName
from gcs.daemon.perception_config import landing_target
from gcs.perception import Perception
from sim.render import (
    DOWNWARD_MOUNT,
    Camera,
    CameraConfig,
    RealismConfig,
    VehiclePose,
    WorldConfig,
    build_world,
)


@pytest.mark.parametrize(("north", "east", "yaw_deg"), [(-0.15, 0.1, 0.0), (0.1, -0.12, 90.0)])
def test_the_target_is_where_the_pad_is_in_the_body_frame(
    north: float, east: float, yaw_deg: float
) -> None:
    world = build_world(WorldConfig(), np.random.default_rng(1))
    camera = Camera(CameraConfig(DOWNWARD_MOUNT, RealismConfig()), np.random.default_rng(0))
    box_top = -0.3  # the landing box's top (NED down); the pad is at the origin
    yaw = math.radians(yaw_deg)
    pose = VehiclePose(north, east, box_top - 1.2, 0.0, 0.0, yaw)
    from sim.render import render

    frame = render(camera, pose, world, 0.0, np.random.default_rng(0))
    sight = Perception().look(CameraName.DOWN, frame.image, 0.0)
    target = landing_target(sight)
    assert target is not None, "the pad was not detected"
    # the pad (origin) from the vehicle, rotated into the body frame
    dn, de = -north, -east
    forward = math.cos(yaw) * dn + math.sin(yaw) * de
    right = -math.sin(yaw) * dn + math.cos(yaw) * de
    mount_f, mount_r, mount_d = DOWNWARD_MOUNT.position_body_m
    assert target.forward_m == pytest.approx(forward - mount_f, abs=0.03)
    assert target.right_m == pytest.approx(right - mount_r, abs=0.03)
    assert target.down_m == pytest.approx(1.2 - mount_d, abs=0.05)


def test_no_target_from_the_forward_camera_or_without_a_pose() -> None:
    blank = np.zeros((240, 320, 3), np.uint8)
    assert landing_target(Perception().look(CameraName.DOWN, blank, 0.0)) is None
    assert landing_target(Perception().look(CameraName.FORWARD, blank, 0.0)) is None
