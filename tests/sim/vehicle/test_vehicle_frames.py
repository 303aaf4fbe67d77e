"""Frame conventions: NED, heading frame, angle wrapping."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from sim.vehicle import VehicleModel, VelocityNed, heading_to_ned, ned_to_heading, wrap_angle_rad

angles = st.floats(-100.0, 100.0, allow_nan=False)
values = st.floats(-1e3, 1e3, allow_nan=False)


@given(angles)
def test_wrap_angle_lands_in_minus_pi_to_pi(a: float) -> None:
    w = wrap_angle_rad(a)
    assert -math.pi <= w < math.pi
    assert math.cos(w) == pytest.approx(math.cos(a), abs=1e-9)
    assert math.sin(w) == pytest.approx(math.sin(a), abs=1e-9)


@given(values, values, angles)
def test_heading_rotation_round_trips(forward: float, right: float, yaw: float) -> None:
    north, east = heading_to_ned(forward, right, yaw)
    back = ned_to_heading(north, east, yaw)
    assert back == pytest.approx((forward, right), abs=1e-9)


def test_yaw_zero_is_north_and_positive_yaw_turns_clockwise() -> None:
    assert heading_to_ned(1.0, 0.0, 0.0) == (1.0, 0.0)
    assert heading_to_ned(1.0, 0.0, math.pi / 2) == pytest.approx((0.0, 1.0))  # nose east
    assert heading_to_ned(0.0, 1.0, 0.0) == (0.0, 1.0)  # right of north is east


def test_forward_flight_pitches_nose_down_and_rightward_flight_rolls_right() -> None:
    model = VehicleModel()
    start = model.initial_state(height_above_surface_m=1.0)
    north = model.advance(start, VelocityNed(2.0), 100)
    east = model.advance(start, VelocityNed(0.0, 2.0), 100)
    assert north.pitch_rad < 0.0 and north.v_north_m_s > 0.0
    assert east.roll_rad > 0.0 and east.v_east_m_s > 0.0
    climbing = model.advance(start, VelocityNed(0.0, 0.0, -0.5), 100)
    assert climbing.down_m < start.down_m and climbing.height_m > 1.0
