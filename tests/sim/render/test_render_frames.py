"""Frame conventions of the cameras: body, camera and pad frames, and their poses."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.render import DOWNWARD_MOUNT, FORWARD_MOUNT, Camera, CameraConfig, VehiclePose, camera_view
from sim.render.frames import ned_from_body, ned_from_pad, rotation_body_from_camera
from sim.vehicle import VehicleModel


def _rotation(m: np.ndarray) -> bool:
    return bool(np.allclose(m @ m.T, np.eye(3)) and np.isclose(np.linalg.det(m), 1.0))


def test_body_rotation_follows_the_vehicle_conventions() -> None:
    assert ned_from_body(0.0, 0.0, math.pi / 2) @ [1, 0, 0] == pytest.approx([0, 1, 0])  # nose east
    assert ned_from_body(0.0, -0.3, 0.0) @ [1, 0, 0] == pytest.approx(
        [math.cos(0.3), 0, math.sin(0.3)]
    )
    assert ned_from_body(0.3, 0.0, 0.0) @ [0, 1, 0] == pytest.approx(
        [0, math.cos(0.3), math.sin(0.3)]
    )
    assert _rotation(ned_from_body(0.2, -0.4, 2.5))


def test_camera_axes_in_the_body() -> None:
    ahead, down = rotation_body_from_camera(0.0), rotation_body_from_camera(math.pi / 2)
    assert ahead @ [0, 0, 1] == pytest.approx([1, 0, 0]) and ahead @ [0, 1, 0] == pytest.approx(
        [0, 0, 1]
    )
    assert down @ [0, 0, 1] == pytest.approx([0, 0, 1])  # looking down ...
    assert down @ [0, -1, 0] == pytest.approx([1, 0, 0])  # ... the image's top towards the nose
    assert all(_rotation(rotation_body_from_camera(t)) for t in (0.0, 0.1, 1.0, math.pi / 2))


def test_pad_frame_on_the_box() -> None:
    r = ned_from_pad(0.0)
    assert r @ [0, 1, 0] == pytest.approx([1, 0, 0])  # art top: north
    assert r @ [1, 0, 0] == pytest.approx([0, 1, 0])  # art right: east
    assert r @ [0, 0, 1] == pytest.approx([0, 0, -1])  # face: up
    assert ned_from_pad(math.pi / 2) @ [0, 1, 0] == pytest.approx([0, 1, 0])  # turned: art top east
    assert _rotation(ned_from_pad(1.1))


def test_the_mount_moves_the_camera_with_the_body() -> None:
    camera = Camera(CameraConfig(FORWARD_MOUNT), np.random.default_rng(0))
    view = camera_view(camera, VehiclePose(1.0, 2.0, -1.5, yaw_rad=math.pi / 2))
    x, y, z = FORWARD_MOUNT.position_body_m
    assert view.eye == pytest.approx([1.0 - y, 2.0 + x, -1.5 + z])
    axis = view.r.T @ [0, 0, 1]  # the optical axis in NED: east, 5 degrees down
    assert axis == pytest.approx([0, math.cos(math.radians(5.0)), math.sin(math.radians(5.0))])


def test_a_vehicle_state_is_a_pose() -> None:
    model = VehicleModel()
    state = model.initial_state(north_m=0.3, east_m=-0.2, yaw_rad=0.5, height_above_surface_m=1.0)
    pose = VehiclePose.of(state)
    assert pose.north_m == 0.3 and pose.down_m == -1.0 and pose.yaw_rad == pytest.approx(0.5)
    down = Camera(CameraConfig(DOWNWARD_MOUNT), np.random.default_rng(0))
    assert camera_view(down, state).eye == pytest.approx(camera_view(down, pose).eye)
