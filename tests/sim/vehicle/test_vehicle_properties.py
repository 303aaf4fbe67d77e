"""Property tests: any finite command sequence keeps the vehicle sane; NaN is rejected.

NaN and infinity are *rejected*: constructing a command with one raises
VehicleCommandError, so the vehicle never holds one (the autopilot turns that into a hold).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st

from sim.vehicle import (
    AirframeConfig,
    CrossWindLane,
    GroundConfig,
    Hold,
    Idle,
    LandingBoxConfig,
    PositionNed,
    VehicleCommandError,
    VehicleModel,
    VehicleModelConfig,
    VelocityBody,
    VelocityNed,
    WindConfig,
)
from sim.vehicle.command import VehicleCommand

MAX_TILT = 0.3
MODEL = VehicleModel(
    VehicleModelConfig(
        airframe=AirframeConfig(max_tilt_rad=MAX_TILT),
        wind=WindConfig(
            gust_model="gauss_markov",
            gust_sigma_m_s=0.5,
            lanes=(CrossWindLane(push_east_m_s=3.0, on_probability=0.3),),
        ),
        ground=GroundConfig(box=LandingBoxConfig(center_north_m=1.0)),
    )
)

finite = st.floats(allow_nan=False, allow_infinity=False)
modest = st.floats(-5.0, 5.0, allow_nan=False)
any_value = st.one_of(finite, modest)
commands: st.SearchStrategy[VehicleCommand] = st.one_of(
    st.just(Hold()),
    st.just(Idle()),
    st.builds(VelocityNed, any_value, any_value, any_value, any_value),
    st.builds(VelocityBody, any_value, any_value, any_value, any_value),
    st.builds(PositionNed, any_value, any_value, any_value, any_value),
)


@settings(max_examples=60, deadline=None)
@given(
    plan=st.lists(st.tuples(commands, st.integers(1, 60)), min_size=1, max_size=12),
    seed=st.integers(0, 2**32 - 1),
    start_height=st.sampled_from([0.0, 0.05, 1.0]),
)
# found by hypothesis: two body commands near the float maximum, turned while yawing,
# overflowed into the NED setpoint (NaN position and attitude a step later)
@example(plan=[(VelocityBody(1.7974721356476008e308, 1.7974721628188385e308, 0.0, 1.0), 2)],
         seed=0, start_height=0.05)  # fmt: skip
def test_any_finite_commands_keep_the_state_finite_and_within_limits(
    plan: list[tuple[VehicleCommand, int]], seed: int, start_height: float
) -> None:
    rng = np.random.default_rng(seed)
    state = MODEL.initial_state(height_above_surface_m=start_height, rng=rng)
    limits = MODEL.config.airframe
    for command, steps in plan:
        for _ in range(steps):
            state = MODEL.step(state, command, rng)
            floats = [v for v in state[:20] if isinstance(v, float)]
            assert all(math.isfinite(v) for v in floats)
            assert abs(state.roll_rad) <= MAX_TILT and abs(state.pitch_rad) <= MAX_TILT
            assert abs(state.yaw_rate_rad_s) <= limits.max_yaw_rate_rad_s
            assert -math.pi <= state.yaw_rad < math.pi
            surface = MODEL.ground.surface_down_m(state.north_m, state.east_m)
            assert state.down_m <= surface
            if state.on_ground:
                assert state.down_m == surface
            assert 0.0 <= state.battery.remaining_fraction <= 1.0


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("kind", [VelocityNed, VelocityBody, PositionNed])
def test_non_finite_commands_are_rejected(kind: type, bad: float) -> None:
    for field in range(4):
        values = [0.0] * 4
        values[field] = bad
        with pytest.raises(VehicleCommandError, match="must be finite"):
            kind(*values)
