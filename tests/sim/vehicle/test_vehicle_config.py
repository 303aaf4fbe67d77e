"""Config validation: out-of-range values fail fast with a message that says how to fix them."""

from __future__ import annotations

import math

import pytest

from sim.vehicle import (
    AirframeConfig,
    BatteryConfig,
    LandingBoxConfig,
    VehicleModel,
    VehicleModelConfig,
    VehicleModelConfigError,
    VelocityLoopConfig,
)


@pytest.mark.parametrize(
    ("factory", "message"),
    [
        (lambda: AirframeConfig(max_tilt_rad=0.6), r"max_tilt_rad must be in \(0, 0.52\]"),
        (lambda: AirframeConfig(max_tilt_rad=0.0), "max_tilt_rad"),
        (lambda: AirframeConfig(mass_kg=-1.0), "mass_kg must be a positive"),
        (lambda: AirframeConfig(attitude_tau_s=math.nan), "attitude_tau_s"),
        (lambda: AirframeConfig(drag_linear_per_s=0.0, drag_quadratic_per_m=0.0), "top speed"),
        (lambda: AirframeConfig(max_thrust_to_weight=1.0), "max_thrust_to_weight must exceed"),
        (lambda: AirframeConfig(ground_effect_max_factor=0.5), "1 turns ground effect off"),
        (lambda: VelocityLoopConfig(velocity_p_gain_per_s=0.0), "velocity_p_gain_per_s"),
        (lambda: VelocityLoopConfig(velocity_i_gain_per_s2=-1.0), "velocity_i_gain_per_s2"),
        (lambda: BatteryConfig(full_voltage_v=9.0), "must exceed empty_voltage_v"),
        (lambda: LandingBoxConfig(height_m=0.0), "box=None"),
        (lambda: VehicleModelConfig(rate_hz=10.0), r"rate_hz must be in \[50, 5000\]"),
    ],
)
def test_bad_values_are_refused_with_a_fix(factory: object, message: str) -> None:
    with pytest.raises(VehicleModelConfigError, match=message):
        factory()  # type: ignore[operator]


def test_tilt_limit_is_configurable_up_to_0_52() -> None:
    assert AirframeConfig(max_tilt_rad=0.52).top_speed_m_s() > 7.0


def test_matched_loop_gains_cancel_the_drag_pole() -> None:
    airframe = AirframeConfig(drag_linear_per_s=0.4, drag_quadratic_per_m=0.0)
    loop = VelocityLoopConfig.matched(airframe, response_tau_s=0.5)
    assert loop.velocity_p_gain_per_s == 2.0
    assert loop.velocity_i_gain_per_s2 == pytest.approx(0.8)


def test_a_different_rate_gives_the_same_dynamics() -> None:
    from sim.vehicle import VelocityNed

    ends = []
    for rate in (100.0, 200.0, 400.0):
        model = VehicleModel(VehicleModelConfig(rate_hz=rate))
        start = model.initial_state(height_above_surface_m=1.0)
        ends.append(model.advance(start, VelocityNed(1.0, 0.0, -0.3), model.steps_for(2.0)))
    for end in ends[:2]:
        assert end.north_m == pytest.approx(ends[2].north_m, abs=5e-3)
        assert end.down_m == pytest.approx(ends[2].down_m, abs=5e-3)
