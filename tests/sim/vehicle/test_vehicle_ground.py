"""Ground contact (floor, landing box), ground effect and the battery."""

from __future__ import annotations

import itertools

import pytest

from sim.vehicle import (
    AirframeConfig,
    GroundConfig,
    Hold,
    Idle,
    LandingBoxConfig,
    PositionNed,
    VehicleModel,
    VehicleModelConfig,
    VelocityNed,
    ground_effect_factor,
)

BOX = LandingBoxConfig(center_north_m=2.0, center_east_m=1.0, size_north_m=0.5,
                       size_east_m=0.5, height_m=0.3)  # fmt: skip


def boxed(**airframe: float) -> VehicleModel:
    return VehicleModel(
        VehicleModelConfig(airframe=AirframeConfig(**airframe), ground=GroundConfig(box=BOX))
    )


def test_starts_landed_and_stays_landed_until_asked_to_climb() -> None:
    model = boxed()
    state = model.initial_state(north_m=-1.0)
    assert state.on_ground and state.down_m == 0.0
    for command in (Hold(), VelocityNed(1.0, 1.0, 0.5), PositionNed(-1.0, 0.0, 0.5), Idle()):
        state = model.advance(state, command, 200)
        assert state.on_ground and state.position_ned == (-1.0, 0.0, 0.0)
        assert state.touchdowns == 0
    state = model.advance(state, VelocityNed(0.0, 0.0, -0.5), 200)
    assert not state.on_ground and state.down_m < -0.2


def test_landing_on_the_floor_records_the_touchdown() -> None:
    model = boxed()
    state = model.initial_state(north_m=-1.0, east_m=0.5, height_above_surface_m=1.0)
    state = model.advance(state, VelocityNed(0.0, 0.0, 0.5), model.steps_for(5.0))
    td = state.last_touchdown
    assert state.on_ground and state.touchdowns == 1 and td is not None
    assert td.surface == "floor" and td.down_m == 0.0
    assert (td.north_m, td.east_m) == pytest.approx((-1.0, 0.5), abs=1e-6)
    assert 0.1 < td.speed_m_s < 0.5  # the ground-effect cushion slows the last centimetres
    assert td.vertical_speed_m_s == pytest.approx(td.speed_m_s)
    assert state.down_m == 0.0 and state.velocity_ned == (0.0, 0.0, 0.0)


def test_landing_on_the_box_top_rather_than_the_floor() -> None:
    model = boxed()
    state = model.advance(model.initial_state(), PositionNed(2.1, 0.9, -1.5), 200 * 12)
    state = model.advance(state, VelocityNed(0.0, 0.0, 0.4), model.steps_for(6.0))
    td = state.last_touchdown
    assert state.on_ground and td is not None and td.surface == "box"
    assert td.down_m == -0.3 and state.down_m == -0.3
    assert (td.north_m, td.east_m) == pytest.approx((2.1, 0.9), abs=0.02)
    assert 0 < td.time_s <= state.time_s
    # taking off from the box and landing beside it counts a second touchdown on the floor
    state = model.advance(state, PositionNed(0.0, 0.0, -1.0), 200 * 12)
    state = model.advance(state, VelocityNed(0.0, 0.0, 0.4), model.steps_for(6.0))
    assert state.touchdowns == 2 and state.last_touchdown is not None
    assert state.last_touchdown.surface == "floor"


def test_starting_on_the_box_and_falling_with_motors_off() -> None:
    model = boxed()
    on_box = model.initial_state(north_m=2.0, east_m=1.0)
    assert on_box.down_m == -0.3 and on_box.on_ground
    falling = model.advance(model.initial_state(height_above_surface_m=2.0), Idle(), 400)
    assert falling.on_ground and falling.last_touchdown is not None
    assert falling.last_touchdown.speed_m_s > 4.0  # a hard landing is reported as such


def test_flying_into_a_side_of_the_box_stops_at_the_wall() -> None:
    model = boxed()
    low = model.initial_state(north_m=0.0, east_m=1.0, height_above_surface_m=0.1)
    state = model.advance(low, VelocityNed(1.0), model.steps_for(5.0))
    assert state.north_m <= 1.75 and state.north_m > 1.7
    assert not state.on_ground and state.down_m == pytest.approx(-0.1, abs=0.02)
    high = model.initial_state(north_m=0.0, east_m=1.0, height_above_surface_m=0.6)
    over = model.advance(high, VelocityNed(1.0), model.steps_for(5.0))
    assert over.north_m > 3.0  # above the top it flies over


def test_ground_effect_factor_follows_cheeseman_bennett_and_vanishes_above_2r() -> None:
    r = 0.1
    for z in (0.05, 0.08, 0.12, 0.19):
        assert ground_effect_factor(z, r, 1.5, 2 * r) == pytest.approx(1 / (1 - (r / (4 * z)) ** 2))
    assert ground_effect_factor(0.2, r, 1.5, 2 * r) == 1.0
    assert ground_effect_factor(1.0, r, 1.5, 2 * r) == 1.0
    assert ground_effect_factor(0.026, r, 1.5, 2 * r) == 1.5  # clamped near the pole
    assert ground_effect_factor(0.0, r, 1.5, 2 * r) == 1.5
    heights = [0.03 + 0.01 * i for i in range(20)]
    factors = [ground_effect_factor(z, r, 1.5, 2 * r) for z in heights]
    assert all(a >= b for a, b in itertools.pairwise(factors))


def test_ground_effect_increases_thrust_near_the_floor() -> None:
    model = boxed()
    low = model.advance(model.initial_state(height_above_surface_m=0.02), Hold(), 400)
    high = model.advance(model.initial_state(height_above_surface_m=1.5), Hold(), 400)
    weight = model.config.airframe.weight_n
    assert low.ground_effect > 1.1 and high.ground_effect == 1.0
    assert low.thrust_n == pytest.approx(weight, rel=1e-3)  # delivered thrust holds the weight
    assert low.thrust_n / low.ground_effect < 0.92 * weight  # from less motor thrust
    assert low.battery.current_a < high.battery.current_a


def test_without_the_thrust_trim_ground_effect_lifts_a_low_hover() -> None:
    model = boxed(thrust_trim_rate_per_s=0.0)
    start = model.initial_state(height_above_surface_m=0.03)
    low = model.advance(start, VelocityNed(), 200)
    high = model.advance(model.initial_state(height_above_surface_m=1.0), VelocityNed(), 200)
    assert low.down_m < start.down_m - 0.02  # pushed up by the cushion
    assert high.down_m == pytest.approx(-1.0, abs=1e-9)


def test_battery_drains_with_thrust() -> None:
    model = VehicleModel()
    steps = model.steps_for(30.0)
    off = model.advance(model.initial_state(), Idle(), steps).battery
    landed = model.advance(model.initial_state(), Hold(), steps).battery
    hover = model.advance(model.initial_state(height_above_surface_m=1.5), Hold(), steps).battery
    cruise_start = model.initial_state(height_above_surface_m=1.5)
    cruise = model.advance(cruise_start, VelocityNed(5.0), steps).battery
    assert 1.0 > off.remaining_fraction > landed.remaining_fraction > hover.remaining_fraction
    assert hover.remaining_fraction > cruise.remaining_fraction  # tilted flight needs more thrust
    assert hover.current_a > landed.current_a > off.current_a > 0.0
    assert hover.voltage_v < landed.voltage_v < 12.6
    # about 12 minutes of hover from a full pack
    assert (1.0 - hover.remaining_fraction) / 30.0 * 60.0 == pytest.approx(1 / 13, rel=0.2)


def test_battery_stops_at_empty() -> None:
    from sim.vehicle import BatteryConfig

    model = VehicleModel(VehicleModelConfig(battery=BatteryConfig(capacity_mah=5.0)))
    state = model.advance(model.initial_state(height_above_surface_m=1.0), Hold(), 200 * 10)
    assert state.battery.remaining_fraction == 0.0
    assert state.battery.voltage_v < model.config.battery.empty_voltage_v
