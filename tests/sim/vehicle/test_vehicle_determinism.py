"""The same seed gives the same flight, bit for bit; batching does not change it."""

from __future__ import annotations

import numpy as np

from sim.vehicle import (
    CrossWindLane,
    GroundConfig,
    Hold,
    LandingBoxConfig,
    PositionNed,
    VehicleModel,
    VehicleModelConfig,
    VehicleState,
    VelocityBody,
    VelocityNed,
    WindConfig,
)
from sim.vehicle.command import VehicleCommand

SEED = 7
PLAN: list[tuple[VehicleCommand, int]] = [
    (VelocityNed(0.0, 0.0, -0.7), 300),
    (VelocityBody(1.5, -0.5, 0.0, 0.8), 400),
    (Hold(), 300),
    (PositionNed(2.0, 1.0, -1.0, 1.0), 500),
    (VelocityNed(0.0, 0.0, 0.6), 600),
]


def windy(gust_model: str) -> VehicleModel:
    wind = WindConfig(
        steady_north_m_s=0.5,
        gust_model=gust_model,  # type: ignore[arg-type]
        gust_sigma_m_s=0.6,
        gust_sigma_down_m_s=0.2,
        gust_correlation_s=0.8,
        lanes=(CrossWindLane(north_min_m=0.5, north_max_m=1.5, on_probability=0.4),),
    )
    ground = GroundConfig(box=LandingBoxConfig(center_north_m=2.0, center_east_m=1.0))
    return VehicleModel(VehicleModelConfig(wind=wind, ground=ground))


def flight(model: VehicleModel, seed: int, batched: bool) -> list[VehicleState]:
    rng = np.random.default_rng(seed)
    state = model.initial_state(rng=rng)
    states = [state]
    for command, steps in PLAN:
        if batched:
            state = model.advance(state, command, steps, rng)
            states.append(state)
        else:
            for _ in range(steps):
                state = model.step(state, command, rng)
            states.append(state)
    return states


def test_same_seed_same_flight_bit_for_bit() -> None:
    for gust_model in ("gauss_markov", "dryden"):
        a = flight(windy(gust_model), SEED, batched=True)
        b = flight(windy(gust_model), SEED, batched=True)
        assert a == b  # NamedTuple equality compares every float exactly
        assert a[-1].touchdowns >= 1  # the flight did land


def test_a_different_seed_gives_a_different_flight() -> None:
    a = flight(windy("gauss_markov"), SEED, batched=True)
    b = flight(windy("gauss_markov"), SEED + 1, batched=True)
    assert a[2].position_ned != b[2].position_ned


def test_advancing_in_blocks_equals_stepping_one_by_one() -> None:
    model = windy("dryden")
    assert flight(model, SEED, batched=True) == flight(model, SEED, batched=False)


def test_the_model_does_not_touch_global_random_state() -> None:
    np.random.seed(123)
    before = np.random.get_state()[1].copy()  # type: ignore[index]
    flight(windy("gauss_markov"), SEED, batched=True)
    after = np.random.get_state()[1]  # type: ignore[index]
    assert (before == after).all()


def test_time_is_the_step_count_times_dt() -> None:
    model = VehicleModel()
    state = model.advance(model.initial_state(), Hold(), 12345)
    assert state.step_index == 12345
    assert state.time_s == 12345 * model.dt_s
