"""The scenario's wind as ArduCopter's SIM_WIND_SPD/SIM_WIND_DIR, on the firmware's clock."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from sim.sitl.firmware_wind import WIND_UPDATE_S, WindParams, wind_from
from sim.sitl.scene import FirmwareState, Scene, SceneConfig, _parser, _wind, main
from sim.vehicle.wind import CrossWindLane, WindConfig

GUSTY = WindConfig(steady_north_m_s=-0.8, steady_east_m_s=0.5, gust_model="gauss_markov",
                   gust_sigma_m_s=0.4, gust_correlation_s=2.0)  # fmt: skip


@pytest.mark.parametrize(
    ("north", "east", "from_deg"),
    [(1.0, 0.0, 180.0), (-1.0, 0.0, 0.0), (0.0, 1.0, 270.0), (0.0, -1.0, 90.0)],
)
def test_the_direction_is_where_the_air_comes_from(
    north: float, east: float, from_deg: float
) -> None:
    speed, got = wind_from(north, east)
    assert speed == pytest.approx(1.0)
    assert got == pytest.approx(from_deg)


def test_steady_wind_is_set_every_update_and_not_between() -> None:
    wind = WindParams(WindConfig(steady_north_m_s=1.0), seed=0)
    times = [i * 0.02 for i in range(101)]  # SIM_STATE at 50 Hz for 2 s
    updates = [(t, wind.due(t, 0.0, 0.0)) for t in times]
    sent = [(t, u) for t, u in updates if u is not None]
    assert [round(t, 2) for t, _ in sent] == [round(k * WIND_UPDATE_S, 2) for k in range(11)]
    for _, u in sent:
        assert (u.speed_m_s, u.from_deg) == pytest.approx((1.0, 180.0))


def test_gusts_have_the_models_spread_and_correlation() -> None:
    wind = WindParams(GUSTY, seed=3)
    north = []
    for k in range(20_000):
        u = wind.due(k * WIND_UPDATE_S, 0.0, 0.0)
        assert u is not None
        north.append(u.air_ned_m_s[0])
    gust = np.asarray(north) - GUSTY.steady_north_m_s
    assert gust.std() == pytest.approx(0.4, rel=0.1)
    lag1 = np.corrcoef(gust[:-1], gust[1:])[0, 1]
    assert lag1 == pytest.approx(math.exp(-WIND_UPDATE_S / 2.0), abs=0.02)


def test_a_gap_in_the_states_steps_the_gusts_as_often_as_if_none_were_missed() -> None:
    every, gappy = WindParams(GUSTY, seed=5), WindParams(GUSTY, seed=5)
    for k in range(6):
        last = every.due(k * WIND_UPDATE_S, 0.0, 0.0)
    gappy.due(0.0, 0.0, 0.0)
    jumped = gappy.due(5 * WIND_UPDATE_S + 0.01, 0.0, 0.0)
    assert last is not None and jumped is not None
    assert jumped.air_ned_m_s == pytest.approx(last.air_ned_m_s)
    assert gappy.due(6 * WIND_UPDATE_S - 0.01, 0.0, 0.0) is None  # the schedule kept
    assert gappy.due(6 * WIND_UPDATE_S, 0.0, 0.0) is not None


def test_a_clock_that_went_back_starts_the_schedule_again() -> None:
    wind = WindParams(GUSTY, seed=1)
    assert wind.due(100.0, 0.0, 0.0) is not None
    assert wind.due(100.1, 0.0, 0.0) is None
    assert wind.due(0.5, 0.0, 0.0) is not None  # the firmware restarted
    assert wind.due(0.6, 0.0, 0.0) is None


@given(st.lists(st.floats(-3.0, 3.0), min_size=2, max_size=40))
def test_the_direction_never_jumps_by_more_than_half_a_turn(easts: list[float]) -> None:
    """SIM_WIND_DIR is low-passed by the firmware as a number: 359 -> 1 must be 361."""
    wind = WindParams(WindConfig(), seed=0)
    dirs = []
    for k, east in enumerate(easts):
        wind.model = WindParams(WindConfig(steady_north_m_s=0.3, steady_east_m_s=east), 0).model
        u = wind.due(k * WIND_UPDATE_S, 0.0, 0.0)
        assert u is not None
        dirs.append(u.from_deg)
        assert u.from_deg % 360 == pytest.approx(wind_from(0.3, east)[1] % 360, abs=1e-6)
    assert all(abs(b - a) <= 180.0 + 1e-9 for a, b in itertools.pairwise(dirs))


def test_a_lane_pushes_only_where_the_vehicle_is() -> None:
    lane = CrossWindLane(east_min_m=-1.0, east_max_m=1.0, push_east_m_s=2.0,
                         on_probability=1.0, random_sign=False)  # fmt: skip
    wind = WindParams(WindConfig(lanes=(lane,)), seed=0)
    inside = wind.due(0.0, 0.0, 0.0)
    outside = wind.due(WIND_UPDATE_S, 0.0, 5.0)
    assert inside is not None and outside is not None
    assert inside.air_ned_m_s[1] == pytest.approx(2.0) and outside.speed_m_s == 0.0


def _sample(t: float) -> FirmwareState:
    return FirmwareState(t, 47.0, 8.0, 500.0, 0.0, 0.0, 0.0, (0.0, 0.0, 0.0))


def test_the_scene_logs_each_update_and_only_ardupilot_flies_it(tmp_path) -> None:  # type: ignore[no-untyped-def]
    log = tmp_path / "truth.jsonl"
    with open(log, "w") as out:
        scene = Scene(SceneConfig("ardupilot", 5772, wind=GUSTY), None, out)
        sent = [scene.wind_update(_sample(k * 0.02)) for k in range(50)]
    assert sum(u is not None for u in sent) == 5
    lines = [ln for ln in log.read_text().splitlines() if '"wind"' in ln]
    assert len(lines) == 5 and '"SIM_WIND_SPD"' in lines[0]
    px4 = Scene(SceneConfig("px4", 19410, wind=GUSTY), None, None)
    assert px4.wind is None and px4.wind_update(_sample(0.0)) is None


def test_the_flags_make_the_wind_and_px4_refuses_them(capsys: pytest.CaptureFixture[str]) -> None:
    args = _parser().parse_args(["--firmware", "ardupilot", "--port", "5772",
                                 "--wind-north", "-0.8", "--gusts", "0.4"])  # fmt: skip
    assert _wind(args) == WindConfig(steady_north_m_s=-0.8, gust_model="gauss_markov",
                                     gust_sigma_m_s=0.4, gust_correlation_s=2.0)  # fmt: skip
    calm = _parser().parse_args(["--firmware", "ardupilot", "--port", "5772"])
    assert _wind(calm) is None
    assert main(["--firmware", "px4", "--port", "19410", "--gusts", "0.4"]) == 2
    assert main(["--firmware", "ardupilot", "--port", "5772", "--gusts", "-1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and "ArduCopter only" in err[0] and "--gusts" in err[1]
