"""Tests for control.guidance: the centring law and the approach's integral."""

from __future__ import annotations

import math

import pytest

from control.fuzzy_control import SpeedConfig
from control.guidance import (
    CentringConfig,
    GuidanceConfig,
    approach_integral,
    approach_move,
    centring_move,
)
from control.safety import FieldConfig

G = GuidanceConfig(approach_ki_per_s=0.5)
GOAL_V = 0.5


def test_centring_integral_builds_against_a_steady_offset_and_is_clamped() -> None:
    cfg = CentringConfig()
    integral = (0.0, 0.0)
    for _ in range(2000):
        _, integral = centring_move(cfg, (0.1, -0.1), (0.0, 0.0), integral, 0.1, 1.0, 0.8)
    assert integral[0] == pytest.approx(cfg.integral_limit_m_s)
    assert integral[1] == pytest.approx(-cfg.integral_limit_m_s)


def test_centring_moves_towards_the_pad_and_respects_the_cap() -> None:
    move, _ = centring_move(CentringConfig(), (0.2, 0.0), (0.0, 0.0), (0.0, 0.0), 0.03, 1.0, 0.1)
    assert move.forward_m_s > 0.0 and move.right_m_s == 0.0
    assert move.speed_m_s <= 0.1 + 1e-12


def test_approach_integral_pushes_forward_while_the_marker_is_above_the_goal_row() -> None:
    i = 0.0
    for _ in range(100):
        i = approach_integral(G, i, GOAL_V - 0.1, GOAL_V, 0.1)
    assert 0.0 < i <= G.approach_integral_limit_m_s
    # past the goal row: the forward push is dropped at once
    assert approach_integral(G, i, GOAL_V + 0.05, GOAL_V, 0.1) <= 0.0


def test_approach_integral_is_frozen_far_from_the_goal_and_ignores_bad_input() -> None:
    far = GOAL_V - G.approach_integral_band - 0.2
    assert approach_integral(G, 0.1, far, GOAL_V, 0.1) == 0.1
    assert approach_integral(G, 0.1, math.nan, GOAL_V, 0.1) == 0.1
    assert approach_integral(G, math.inf, GOAL_V, GOAL_V, 0.1) == 0.0


def test_approach_move_adds_the_forward_bias() -> None:
    args = (G, FieldConfig(), SpeedConfig(), (0.0, 0.3), (0.0, GOAL_V), 0.0)
    plain, biased = approach_move(*args), approach_move(*args, 0.2)
    assert biased.forward_m_s == pytest.approx(plain.forward_m_s + 0.2)
    assert biased.right_m_s == plain.right_m_s
    assert approach_move(*args, math.nan) == plain


def test_guidance_config_validation() -> None:
    with pytest.raises(ValueError, match="approach_ki_per_s"):
        GuidanceConfig(approach_ki_per_s=-1.0)


def test_level_image_offset_removes_the_tilt() -> None:
    from control.geometry import DOWN_GEOMETRY, pad_offset_level
    from control.guidance import level_image_offset

    assert level_image_offset(0.3, -0.5, 0.0, 0.0) == pytest.approx((0.3, -0.5))
    assert level_image_offset(0.3, -0.5, math.nan, math.nan) == pytest.approx((0.3, -0.5))
    # nose down: the camera looks back, so the point at the image centre lies behind (v > 0)
    u, v = level_image_offset(0.0, 0.0, 0.0, math.radians(-5.0)) or (0.0, 0.0)
    assert u == pytest.approx(0.0) and v == pytest.approx(math.tan(math.radians(5)) / 0.375, 1e-2)
    # right side down: the camera looks left, the centre point lies left (u < 0)
    u, v = level_image_offset(0.0, 0.0, math.radians(5.0), 0.0) or (0.0, 0.0)
    assert u < -0.15 and v == pytest.approx(0.0, abs=1e-9)
    # agrees with the metric ground offset at any height
    off = pad_offset_level(DOWN_GEOMETRY, 0.4, 0.2, 1.5, 0.05, -0.08)
    lu, lv = level_image_offset(0.4, 0.2, 0.05, -0.08) or (0.0, 0.0)
    assert off is not None
    depth = 1.5 + 0.03
    assert lu == pytest.approx(off[1] / depth / DOWN_GEOMETRY.tan_half_u)
    assert lv == pytest.approx(-off[0] / depth / DOWN_GEOMETRY.tan_half_v)
    assert level_image_offset(math.nan, 0.0, 0.0, 0.0) is None


def test_marker_rate_follows_the_body_velocity() -> None:
    from control.guidance import marker_rate

    du, dv = marker_rate(0.3, 0.0, 1.2) or (0.0, 0.0)
    assert du == pytest.approx(0.0) and dv > 0.0  # forward moves the marker down
    du, dv = marker_rate(0.0, 0.3, 1.2) or (0.0, 0.0)
    assert du < 0.0 and dv == pytest.approx(0.0)  # right moves it left
    slow = marker_rate(0.3, 0.0, 2.4) or (0.0, 0.0)
    assert (marker_rate(0.3, 0.0, 1.2) or (0, 0))[1] > slow[1] > 0.0  # higher: slower
    assert marker_rate(math.nan, 0.0, 1.2) is None
    assert marker_rate(0.3, 0.0, -1.0) is None


@pytest.mark.parametrize(
    ("ranged", "sees_pad", "face"),
    [(True, True, 0.8), (True, False, 0.5), (False, True, 0.5), (False, False, 0.5)],
)
def test_the_height_over_the_pads_face_takes_the_box_off_unless_a_rangefinder_sees_it(
    ranged: bool, sees_pad: bool, face: float
) -> None:
    """One rule for the autonomy and the velocity fix's replay bench: 0.8 m reported over
    a 0.3 m box is 0.8 m above its face only from a rangefinder that sees the box."""
    g = GuidanceConfig(pad_height_m=0.3, rangefinder_sees_pad=sees_pad)
    assert g.face_height_m(0.8, ranged) == pytest.approx(face)
