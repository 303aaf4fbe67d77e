"""What a firmware flight's wind is: ArduCopter the scenario's, gusts included, set by
the scene; PX4 SIH the steady part. The command line the scene gets is the one it parses."""

from __future__ import annotations

from types import SimpleNamespace

import pytest

from gcs.simflight.firmware import firmware_params, scene_command
from gcs.simflight.fly import FlyOptions, flight_scenario
from sim.closedloop.scenario import draw_flight
from sim.sitl.scene import _parser, _wind


@pytest.mark.parametrize("seed", [0, 3])
def test_arducopter_boots_without_its_own_turbulence_and_the_scene_flies_the_gusts(
    seed: int,
) -> None:
    opts = FlyOptions(personality="ardupilot", seed=seed)
    params, said = firmware_params("ardupilot", opts, 1)
    assert params["SIM_WIND_T"] == 1.0 and params["SIM_WIND_TURB"] == 0.0
    assert "gusts 0.4 m/s over 2 s" in said and "SIM_WIND_SPD/DIR" in said
    argv = scene_command(SimpleNamespace(kind="ardupilot", truth_port=5772), opts, None)  # type: ignore[arg-type]
    args = _parser().parse_args(argv[3:])
    scenario = draw_flight(flight_scenario(opts), seed).vehicle.wind
    wind = _wind(args)
    assert wind is not None
    assert wind.steady_north_m_s == pytest.approx(scenario.steady_north_m_s, abs=1e-4)
    assert wind.steady_east_m_s == pytest.approx(scenario.steady_east_m_s, abs=1e-4)
    assert (wind.gust_sigma_m_s, wind.gust_correlation_s, wind.gust_model) == (
        scenario.gust_sigma_m_s, scenario.gust_correlation_s, scenario.gust_model)  # fmt: skip


def test_px4_sih_gets_the_steady_wind_as_parameters_and_the_scene_none() -> None:
    opts = FlyOptions(personality="px4", seed=0)
    params, said = firmware_params("px4", opts, 1)
    assert set(params) == {"SIH_WIND_N", "SIH_WIND_E"} and "no gusts" in said
    argv = scene_command(SimpleNamespace(kind="px4", truth_port=19410), opts, None)  # type: ignore[arg-type]
    assert "--gusts" not in argv and _wind(_parser().parse_args(argv[3:])) is None
