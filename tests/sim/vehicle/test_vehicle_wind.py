"""Wind: gust statistics against their configuration, lanes, steady wind."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sim.vehicle import (
    CrossWindLane,
    Hold,
    VehicleModel,
    VehicleModelConfig,
    VehicleModelConfigError,
    VehicleModelError,
    WindConfig,
    WindModel,
)

SEED = 20240611  # every test here draws from np.random.default_rng(SEED + k)
DT = 0.005


def gust_series(model: WindModel, n: int, rng: np.random.Generator) -> np.ndarray:
    """n samples of the air velocity at the origin, one per step."""
    state = model.initial_state(rng)
    gust, lanes = list(state.gust), list(state.lanes)
    noise = rng.standard_normal(n * model.noise_per_step).tolist()
    out = np.empty((n, 3))
    k = model.noise_per_step
    for i in range(n):
        out[i] = model.air_velocity(0.0, 0.0, gust, lanes)
        model.advance(gust, lanes, noise, i * k)
    return out


def lag_autocorrelation(x: np.ndarray, lag: int) -> float:
    x = x - x.mean()
    return float(np.dot(x[:-lag], x[lag:]) / np.dot(x, x))


@pytest.mark.parametrize(("sigma", "tau"), [(0.8, 0.5), (0.3, 2.0)])
def test_gauss_markov_gusts_match_sigma_and_correlation(sigma: float, tau: float) -> None:
    cfg = WindConfig(gust_model="gauss_markov", gust_sigma_m_s=sigma,
                     gust_sigma_down_m_s=sigma / 2, gust_correlation_s=tau)  # fmt: skip
    n = 200_000
    x = gust_series(WindModel(cfg, DT), n, np.random.default_rng(SEED))
    phi = math.exp(-DT / tau)
    # AR(1) sampling errors: var(s)/sigma² ≈ (1 + phi²) / (2 n (1 - phi²)), var(r1) ≈ (1 - phi²) / n
    rel_std_err = math.sqrt((1 + phi**2) / (2 * n * (1 - phi**2)))
    r1_err = math.sqrt((1 - phi**2) / n)
    for axis, expected in ((0, sigma), (1, sigma), (2, sigma / 2)):
        assert x[:, axis].std() == pytest.approx(expected, rel=5 * rel_std_err)
        assert lag_autocorrelation(x[:, axis], 1) == pytest.approx(phi, abs=5 * r1_err)
    lag = round(tau / DT)  # one correlation time later the correlation is 1/e
    assert lag_autocorrelation(x[:, 0], lag) == pytest.approx(math.exp(-1), abs=0.15)
    assert abs(np.corrcoef(x[:, 0], x[:, 1])[0, 1]) < 0.15  # axes are independent


def test_dryden_gusts_have_sigma_and_the_dryden_autocorrelation() -> None:
    sigma, tau = 0.6, 0.4
    cfg = WindConfig(gust_model="dryden", gust_sigma_m_s=sigma, gust_sigma_down_m_s=sigma,
                     gust_correlation_s=tau)  # fmt: skip
    x = gust_series(WindModel(cfg, DT), 200_000, np.random.default_rng(SEED + 1))
    for axis in range(3):
        assert x[:, axis].std() == pytest.approx(sigma, rel=0.1)
    # Dryden lateral: R(t) / sigma² = (1 - t / (2 tau)) exp(-t / tau)
    for t in (0.05, 0.2, 0.4):
        expected = (1 - t / (2 * tau)) * math.exp(-t / tau)
        measured = np.mean([lag_autocorrelation(x[:, a], round(t / DT)) for a in range(3)])
        assert measured == pytest.approx(expected, abs=0.06)


def test_lanes_push_inside_their_region_for_the_configured_fraction_of_time() -> None:
    lane = CrossWindLane(north_min_m=-1.0, north_max_m=1.0, push_east_m_s=1.5,
                         on_probability=0.3, mean_on_s=0.5)  # fmt: skip
    model = WindModel(WindConfig(lanes=(lane,)), DT)
    rng = np.random.default_rng(SEED + 2)
    state = model.initial_state(rng)
    gust, lanes = list(state.gust), list(state.lanes)
    n = 400_000
    noise = rng.standard_normal(n * model.noise_per_step).tolist()
    signs = np.empty(n)
    for i in range(n):
        signs[i] = lanes[0]
        model.advance(gust, lanes, noise, i * 2)
    on = signs != 0.0
    assert on.mean() == pytest.approx(0.3, abs=0.03)
    starts = np.count_nonzero(on[1:] & ~on[:-1])
    assert on.sum() * DT / starts == pytest.approx(0.5, rel=0.1)  # mean push duration
    assert np.mean(signs[on] > 0) == pytest.approx(0.5, abs=0.05)  # both ways, equally
    lanes = [1.0]
    assert model.air_velocity(0.0, 5.0, gust, lanes) == (0.0, 1.5, 0.0)
    assert model.air_velocity(2.0, 5.0, gust, lanes) == (0.0, 0.0, 0.0)  # outside the lane


def test_a_lane_pushes_the_vehicle_sideways_in_hold() -> None:
    lane = CrossWindLane(push_east_m_s=2.0, on_probability=1.0, random_sign=False)
    model = VehicleModel(VehicleModelConfig(wind=WindConfig(lanes=(lane,))))
    rng = np.random.default_rng(SEED + 3)
    state = model.advance(
        model.initial_state(height_above_surface_m=1.0, rng=rng), Hold(), 200, rng
    )
    assert state.wind_east_m_s == 2.0
    assert state.east_m > 0.05  # blown off before the integrators catch up
    settled = model.advance(state, Hold(), 200 * 20, rng)
    assert settled.east_m == pytest.approx(0.0, abs=0.05)  # position hold wins in the end
    assert settled.roll_rad < -0.05  # leaning into the wind


def test_steady_wind_sets_the_drift_and_the_hold_rejects_it() -> None:
    wind = WindConfig(steady_north_m_s=1.0, steady_east_m_s=-0.5)
    model = VehicleModel(VehicleModelConfig(wind=wind))
    idle_air = model.initial_state(height_above_surface_m=1.0)
    assert (idle_air.wind_north_m_s, idle_air.wind_east_m_s) == (1.0, -0.5)
    held = model.advance(idle_air, Hold(), 200 * 30)
    assert math.hypot(held.north_m, held.east_m) < 0.05
    assert held.horizontal_speed_m_s < 0.01


def test_random_wind_needs_an_rng() -> None:
    model = VehicleModel(VehicleModelConfig(wind=WindConfig(gust_model="gauss_markov",
                                                       gust_sigma_m_s=0.5)))  # fmt: skip
    with pytest.raises(VehicleModelError, match="rng"):
        model.step(model.initial_state(), Hold())


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"gust_sigma_m_s": -1.0}, "gust_sigma_m_s"),
        ({"gust_correlation_s": 0.0}, "gust_correlation_s"),
        ({"gust_model": "turbulent"}, "gust_model"),
        ({"steady_east_m_s": math.nan}, "steady_east_m_s"),
    ],
)
def test_wind_config_errors_say_what_to_fix(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(VehicleModelConfigError, match=message):
        WindConfig(**kwargs)  # type: ignore[arg-type]


def test_lane_config_errors_say_what_to_fix() -> None:
    with pytest.raises(VehicleModelConfigError, match="on_probability"):
        CrossWindLane(on_probability=1.5)
    with pytest.raises(VehicleModelConfigError, match="north_min_m < north_max_m"):
        CrossWindLane(north_min_m=2.0, north_max_m=1.0)
