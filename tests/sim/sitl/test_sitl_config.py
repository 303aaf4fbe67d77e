"""What SitlConfig builds: the vehicle's wind and the cameras' realism and frame timing."""

from __future__ import annotations

import pytest

from sim.sitl.config import SitlConfig, SitlConfigError
from sim.sitl.settings import sitl_config
from sim.vehicle import CrossWindLane


def test_wind_settings_reach_the_vehicle_model() -> None:
    lane = CrossWindLane(north_min_m=-1.0, north_max_m=1.0, push_east_m_s=2.0)
    cfg = SitlConfig(wind_north_m_s=1.0, gust_sigma_m_s=0.5, gust_model="dryden",
                     gust_correlation_s=0.7, lanes=(lane,))  # fmt: skip
    wind = cfg.vehicle_model().config.wind
    assert (wind.steady_north_m_s, wind.gust_model, wind.gust_sigma_m_s) == (1.0, "dryden", 0.5)
    assert wind.gust_correlation_s == 0.7 and wind.lanes == (lane,)
    assert SitlConfig(gust_model="dryden").wind_config().gust_model == "none"  # no sigma


def test_realism_and_frame_timing_are_separate_switches() -> None:
    assert SitlConfig().realism_config().timing is None
    everything = SitlConfig(realism=True).realism_config()
    assert everything.noise is not None and everything.timing is not None
    assert (everything.timing.drop_probability, everything.timing.late_probability) == (0.02, 0.05)
    timing = SitlConfig(drop_probability=0.1, late_delay_s=(0.2, 0.3)).realism_config()
    assert timing.noise is None and timing.timing is not None
    assert timing.timing.drop_probability == 0.1 and timing.timing.late_probability == 0.0
    assert timing.timing.late_delay_s == (0.2, 0.3)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"gust_model": "karman"}, "--gust-model must be gauss_markov or dryden"),
        ({"late_probability": 1.5}, "--late-frames must be between 0 and 1"),
        ({"frame_latency_s": -1.0}, "--frame-latency must be a finite number >= 0"),
        ({"camera_hz": 0.0}, "--camera-hz must be above 0"),
        ({"video_port": 70000}, "--video-port must be 0..65535"),
        ({"personality": "inav"}, "--personality must be px4 or ardupilot"),
        ({"wind_east_m_s": float("nan")}, "wind_east_m_s must be a finite number"),
    ],
)
def test_bad_values_name_the_flag(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(SitlConfigError, match=message):
        SitlConfig(**kwargs)  # type: ignore[arg-type]


@pytest.mark.parametrize(
    ("speed", "from_deg", "north", "east"),
    [(2.0, 0.0, -2.0, 0.0), (2.0, 90.0, 0.0, -2.0), (1.0, 180.0, 1.0, 0.0), (1.0, 270.0, 0.0, 1.0)],
)
def test_wind_is_said_as_a_speed_and_where_it_blows_from(
    speed: float, from_deg: float, north: float, east: float
) -> None:
    cfg = sitl_config({"wind": speed, "wind_from": from_deg})
    assert cfg.wind_north_m_s == pytest.approx(north, abs=1e-12)
    assert cfg.wind_east_m_s == pytest.approx(east, abs=1e-12)


@pytest.mark.parametrize(
    ("settings", "message"),
    [({"wind": -1.0}, "--wind must be a speed >= 0"),
     ({"wind": 1.0, "wind_from": float("inf")}, "--wind-from must be a finite number")],
)  # fmt: skip
def test_bad_wind_names_its_flag(settings: dict[str, object], message: str) -> None:
    with pytest.raises(SitlConfigError, match=message):
        sitl_config(settings)
