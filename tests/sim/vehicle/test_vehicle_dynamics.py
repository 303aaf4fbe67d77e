"""Dynamics of the calm-air vehicle: step response, top speed, limits, hover hold."""

from __future__ import annotations

import math

import pytest

from sim.vehicle import (
    AirframeConfig,
    Hold,
    PositionNed,
    VehicleModel,
    VehicleModelConfig,
    VehicleState,
    VelocityBody,
    VelocityLoopConfig,
    VelocityNed,
)
from sim.vehicle.command import VehicleCommand


def fly(
    model: VehicleModel, state: VehicleState, command: VehicleCommand, seconds: float
) -> list[VehicleState]:
    """Every state of a flight under one command (calm air needs no rng)."""
    states = []
    for _ in range(model.steps_for(seconds)):
        state = model.step(state, command)
        states.append(state)
    return states


def time_to_fraction(states: list[VehicleState], value: list[float], target: float) -> float:
    for s, v in zip(states, value, strict=True):
        if v >= target:
            return s.time_s
    raise AssertionError(f"never reached {target}")


def test_horizontal_velocity_step_reaches_63_percent_in_about_0_7_s() -> None:
    model = VehicleModel()
    states = fly(model, model.initial_state(height_above_surface_m=1.5), VelocityNed(1.0), 6.0)
    t63 = time_to_fraction(states, [s.v_north_m_s for s in states], 0.632)
    assert t63 == pytest.approx(0.7, abs=0.1)
    assert states[-1].v_north_m_s == pytest.approx(1.0, abs=0.01)
    assert max(s.v_north_m_s for s in states) < 1.02  # the PI loop does not overshoot much


def test_step_response_is_the_same_in_any_direction() -> None:
    model = VehicleModel()
    start = model.initial_state(height_above_surface_m=1.5, yaw_rad=0.7)
    direction = (math.cos(2.0), math.sin(2.0))
    end = model.advance(start, VelocityNed(direction[0], direction[1]), model.steps_for(6.0))
    assert end.v_north_m_s == pytest.approx(direction[0], abs=0.01)
    assert end.v_east_m_s == pytest.approx(direction[1], abs=0.01)


def test_top_speed_at_the_default_tilt_limit_is_about_3_1_m_s() -> None:
    model = VehicleModel()
    assert model.config.airframe.top_speed_m_s() == pytest.approx(3.1, abs=0.01)
    end = model.advance(
        model.initial_state(height_above_surface_m=1.5), VelocityNed(5.0), model.steps_for(20.0)
    )
    assert end.v_north_m_s == pytest.approx(3.1, abs=0.05)
    assert end.pitch_rad == pytest.approx(-0.21, abs=1e-6)
    assert end.down_m == pytest.approx(-1.5, abs=0.02)  # altitude held while tilted


def test_a_larger_tilt_limit_gives_the_drag_balance_speed() -> None:
    airframe = AirframeConfig(max_tilt_rad=0.52)
    config = VehicleModelConfig(airframe=airframe, loop=VelocityLoopConfig(max_speed_m_s=20.0))
    model = VehicleModel(config)
    end = model.advance(
        model.initial_state(height_above_surface_m=2.0), VelocityNed(0.0, 20.0), 200 * 20
    )
    assert end.v_east_m_s == pytest.approx(airframe.top_speed_m_s(), rel=0.01)
    assert end.roll_rad == pytest.approx(0.52, abs=1e-6)


def test_tilt_limit_is_honoured_in_aggressive_manoeuvres() -> None:
    model = VehicleModel()
    state = model.initial_state(height_above_surface_m=2.0)
    tilts = []
    for command in (
        VelocityNed(5.0, -5.0),
        VelocityNed(-5.0, 5.0, yaw_rate_rad_s=3.0),
        VelocityBody(5.0, 5.0, yaw_rate_rad_s=-3.0),
        PositionNed(-30.0, 20.0, -2.0),
    ):
        states = fly(model, state, command, 3.0)
        tilts += [max(abs(s.roll_rad), abs(s.pitch_rad)) for s in states]
        state = states[-1]
    assert max(tilts) <= 0.21 + 1e-12
    assert max(tilts) > 0.2  # the manoeuvres did reach the limit


def test_hover_hold_in_calm_air_drifts_less_than_2_cm_in_10_s() -> None:
    model = VehicleModel()
    state = model.advance(
        model.initial_state(height_above_surface_m=1.5), VelocityNed(2.0, 1.0), 400
    )
    state = model.advance(state, Hold(), model.steps_for(8.0))  # brake and settle
    settled = state.position_ned
    states = fly(model, state, Hold(), 10.0)
    drift = max(math.dist(s.position_ned, settled) for s in states)
    assert drift < 0.02
    assert settled[0] == pytest.approx(state.loop.hold_target[0], abs=0.05)  # type: ignore[index]


def test_hold_captures_the_stopping_point_and_returns_to_it_gently() -> None:
    model = VehicleModel()
    moving = model.advance(model.initial_state(height_above_surface_m=1.5), VelocityNed(2.0), 800)
    states = fly(model, moving, Hold(), 10.0)
    target = states[0].loop.hold_target
    assert target is not None
    overshoot = max(s.north_m for s in states) - target[0]
    assert overshoot < 0.3
    assert states[-1].north_m == pytest.approx(target[0], abs=0.02)


def test_climb_rate_is_limited_to_0_7_m_s_and_lags_0_71_s() -> None:
    model = VehicleModel()
    states = fly(model, model.initial_state(height_above_surface_m=0.5), VelocityNed(0, 0, -3.0), 5)
    climbs = [-s.v_down_m_s for s in states]
    assert max(climbs) <= 0.7 + 1e-9
    assert climbs[-1] == pytest.approx(0.7, abs=0.01)
    t63 = time_to_fraction(states, climbs, 0.632 * 0.7)
    assert t63 == pytest.approx(0.71, abs=0.03)
    descents = [s.v_down_m_s for s in fly(model, states[-1], VelocityNed(0, 0, 3.0), 5)]
    assert max(descents) <= 0.7 + 1e-9


def test_climb_p_gain_shortens_the_climb_response() -> None:
    model = VehicleModel(VehicleModelConfig(loop=VelocityLoopConfig(climb_p_gain=1.0)))
    states = fly(model, model.initial_state(height_above_surface_m=1.0), VelocityNed(0, 0, -0.3), 3)
    climbs = [-s.v_down_m_s for s in states]
    assert time_to_fraction(states, climbs, 0.632 * 0.3) == pytest.approx(0.71 / 2.0, abs=0.05)


def test_yaw_rate_is_limited_and_lags_0_1_s() -> None:
    model = VehicleModel()
    states = fly(
        model, model.initial_state(height_above_surface_m=1.0), VelocityNed(0, 0, 0, 9.0), 2
    )
    rates = [s.yaw_rate_rad_s for s in states]
    assert max(rates) <= 1.75 + 1e-9
    assert rates[-1] == pytest.approx(1.75, abs=1e-3)
    assert time_to_fraction(states, rates, 0.632 * 1.75) == pytest.approx(0.1, abs=0.01)
    assert all(-math.pi <= s.yaw_rad < math.pi for s in states)


def test_body_frame_velocity_follows_the_heading() -> None:
    model = VehicleModel()
    facing_east = model.initial_state(height_above_surface_m=1.0, yaw_rad=math.pi / 2)
    end = model.advance(facing_east, VelocityBody(1.0, 0.5), model.steps_for(6.0))
    assert end.v_east_m_s == pytest.approx(1.0, abs=0.01)  # forward is east
    assert end.v_north_m_s == pytest.approx(-0.5, abs=0.01)  # right is south


def test_position_setpoint_is_reached_with_its_heading() -> None:
    model = VehicleModel()
    start = model.initial_state()
    end = model.advance(start, PositionNed(3.0, -2.0, -1.2, 2.5), model.steps_for(20.0))
    assert end.position_ned == pytest.approx((3.0, -2.0, -1.2), abs=0.02)
    assert end.yaw_rad == pytest.approx(2.5, abs=0.01)
    assert not end.on_ground
