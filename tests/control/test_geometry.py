"""Tests for control.geometry: camera descriptions, image/body motion, ground projection."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from control.geometry import (
    DOWN_GEOMETRY,
    FORWARD_GEOMETRY,
    CameraGeometry,
    body_from_image,
    image_from_body,
    pad_offset_level,
)
from control.signals import CameraName, Setpoint, slowed
from tests.control.kinematic import project
from vision.camera import SITL_DOWNWARD, SITL_FORWARD


def test_defaults_match_the_simulator_intrinsics() -> None:
    for geom, model in ((FORWARD_GEOMETRY, SITL_FORWARD), (DOWN_GEOMETRY, SITL_DOWNWARD)):
        assert geom.tan_half_u == pytest.approx(0.5 * model.width_px / model.fx_px, rel=1e-6)
        assert geom.tan_half_v == pytest.approx(0.5 * model.height_px / model.fy_px, rel=1e-6)


def test_mounts_match_the_simulator() -> None:
    from sim.render import DOWNWARD_MOUNT, FORWARD_MOUNT

    assert FORWARD_GEOMETRY.position_body_m == FORWARD_MOUNT.position_body_m
    assert FORWARD_GEOMETRY.tilt_down_deg == FORWARD_MOUNT.tilt_down_deg
    assert DOWN_GEOMETRY.position_body_m == DOWNWARD_MOUNT.position_body_m
    assert DOWN_GEOMETRY.tilt_down_deg == DOWNWARD_MOUNT.tilt_down_deg


def test_design_mapping_image_to_body() -> None:
    # image right -> body right; image up -> forward
    for cam in CameraName:
        f, r = body_from_image(cam, 1.0, 0.0)
        assert (f, r) == (0.0, -1.0)  # a force moving the marker right = flying left
        assert body_from_image(cam, 0.0, -1.0) == (-1.0, -0.0)
        assert image_from_body(cam, *body_from_image(cam, 0.3, -0.7)) == pytest.approx((0.3, -0.7))


@pytest.mark.parametrize("camera", list(CameraName))
def test_image_from_body_matches_projection(camera: CameraName) -> None:
    geom = DOWN_GEOMETRY if camera == CameraName.DOWN else FORWARD_GEOMETRY
    pad_f, pad_r, h = (0.2, 0.1, 1.0) if camera == CameraName.DOWN else (2.0, 0.3, 1.0)
    before = project(geom, pad_f, pad_r, h)
    assert before is not None
    for vf, vr in ((1.0, 0.0), (0.0, 1.0), (-1.0, 0.0), (0.0, -1.0)):
        after = project(geom, pad_f - 0.01 * vf, pad_r - 0.01 * vr, h)
        assert after is not None
        du, dv = image_from_body(camera, vf, vr)
        moved = (after[0] - before[0], after[1] - before[1])
        assert moved[0] * du + moved[1] * dv > 0.0  # the predicted direction


@given(st.floats(-0.95, 0.95), st.floats(-0.95, 0.95), st.floats(0.3, 5.0))
def test_downward_offset_inverts_the_projection(u: float, v: float, h: float) -> None:
    off = pad_offset_level(DOWN_GEOMETRY, u, v, h)
    assert off is not None
    pf, pr, pd = DOWN_GEOMETRY.position_body_m
    back = project(DOWN_GEOMETRY, off[0] - pf, off[1] - pr, h - pd)
    assert back == pytest.approx((u, v), abs=1e-9)


def test_forward_projection_ground_distance() -> None:
    # marker on the optical axis: the ray 5 degrees down meets the plane at h / tan(5 deg)
    off = pad_offset_level(FORWARD_GEOMETRY, 0.0, 0.0, 1.0)
    assert off is not None
    assert off[0] == pytest.approx(0.17 + 1.05 / math.tan(math.radians(5.0)))
    assert pad_offset_level(FORWARD_GEOMETRY, 0.0, -1.0, 1.0) is None  # above the horizon


def test_tilt_correction() -> None:
    # nose 5 degrees up: the downward camera's centre looks h tan(5 deg) ahead
    off = pad_offset_level(DOWN_GEOMETRY, 0.0, 0.0, 1.0, 0.0, math.radians(5.0))
    assert off is not None
    assert off[0] == pytest.approx(1.03 * math.tan(math.radians(5.0)), rel=1e-6)
    off = pad_offset_level(DOWN_GEOMETRY, 0.0, 0.0, 1.0, math.radians(5.0), 0.0)
    assert off is not None
    assert off[1] == pytest.approx(-1.03 * math.tan(math.radians(5.0)), rel=1e-6)


def test_bad_inputs_give_none() -> None:
    assert pad_offset_level(DOWN_GEOMETRY, math.nan, 0.0, 1.0) is None
    assert pad_offset_level(DOWN_GEOMETRY, 0.0, 0.0, -1.0) is None
    assert pad_offset_level(DOWN_GEOMETRY, 0.0, 0.0, math.inf) is None


def test_geometry_validation() -> None:
    with pytest.raises(ValueError, match="tangent"):
        CameraGeometry(0.0, 0.5, 90.0, (0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match="tilt"):
        CameraGeometry(0.5, 0.5, 120.0, (0.0, 0.0, 0.0))


@given(st.floats(-5, 5), st.floats(-5, 5), st.floats(-1, 1), st.floats(-1, 1), st.floats(0, 2))
def test_slowed_caps_the_horizontal_speed_and_keeps_its_direction(
    f: float, r: float, d: float, y: float, limit: float
) -> None:
    sp = Setpoint(f, r, d, y)
    out = slowed(sp, limit)
    speed = math.hypot(f, r)
    assert math.hypot(out.forward_m_s, out.right_m_s) <= min(speed, limit) + 1e-9
    assert (out.down_m_s, out.yaw_rate_rad_s) == (d, y)
    if speed <= limit:
        assert out == sp
    else:  # same direction
        assert math.isclose(out.forward_m_s * r, out.right_m_s * f, abs_tol=1e-9)
