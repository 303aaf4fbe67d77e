"""Construction: config validation with messages that say how to fix the value."""

from __future__ import annotations

import math

import pytest

from sim.autopilot import Autopilot, AutopilotConfig, AutopilotConfigError, AutopilotError
from sim.vehicle import VehicleModel, VehicleModelConfig


@pytest.mark.parametrize(
    ("fields", "words"),
    [
        ({"system_id": 0}, "system_id"),
        ({"component_id": 256}, "component_id"),
        ({"control_rate_hz": 0.0}, "control_rate_hz"),
        ({"origin_lat_deg": 95.0}, "origin_lat_deg"),
        ({"origin_alt_m": math.nan}, "origin_alt_m"),
        ({"land_detect_s": -1.0}, "land_detect_s"),
        ({"manual_deadzone": 0.7}, "manual_deadzone"),
        ({"stream_rates_hz": (("ATTITUDE", -1.0),)}, "ATTITUDE"),
        ({"stream_rates_hz": [("ATTITUDE", 1.0)]}, "tuple"),
        ({"param_overrides": (("X", math.inf),)}, "finite"),
    ],
)
def test_bad_config_values_are_refused(fields: dict[str, object], words: str) -> None:
    with pytest.raises(AutopilotConfigError, match=words):
        AutopilotConfig(**fields)  # type: ignore[arg-type]


def test_unknown_names_are_refused_at_construction() -> None:
    with pytest.raises(AutopilotConfigError, match="known:"):
        Autopilot("px4", AutopilotConfig(stream_rates_hz=(("NOT_A_MESSAGE", 1.0),)))
    with pytest.raises(AutopilotConfigError, match="initial_mode 'GUIDED' unknown"):
        Autopilot("px4", AutopilotConfig(initial_mode="GUIDED"))
    with pytest.raises(AutopilotConfigError, match="personality"):
        Autopilot("inav")  # type: ignore[arg-type]


def test_vehicle_rate_must_be_a_multiple_of_the_control_rate() -> None:
    model = VehicleModel(VehicleModelConfig(rate_hz=210.0))
    with pytest.raises(AutopilotConfigError, match="whole multiple"):
        Autopilot("px4", model=model)
    Autopilot("px4", AutopilotConfig(control_rate_hz=100.0), VehicleModel())  # 200 / 100 is fine


def test_initial_mode_and_system_id() -> None:
    ap = Autopilot("ardupilot", AutopilotConfig(system_id=7, initial_mode="GUIDED"))
    assert ap.mode == "GUIDED" and ap.config.system_id == 7
    assert ap.personality == "ardupilot"


def test_now_must_be_finite() -> None:
    ap = Autopilot("px4")
    with pytest.raises(AutopilotError):
        ap.step(math.nan)
    ap.step(-1.0)  # time never runs backwards: nothing advances
    assert ap.time_s == 0.0


def test_truth_and_events_for_the_ground_truth_log() -> None:
    ap = Autopilot("px4")
    ap.step(1.0)
    truth = ap.truth()
    assert truth.time_s == pytest.approx(1.0)
    assert truth.mode == "AUTO.LOITER" and not truth.armed
    assert truth.failsafe is None and truth.landing_target is None
    assert ap.pop_events() == [] and ap.events == ()
