"""The service config's autonomy settings as the autonomy gets them: the touchdown."""

from __future__ import annotations

import pytest

from gcs.config import ConfigError, load_config
from gcs.daemon.wiring import autonomy_config


@pytest.mark.parametrize(
    ("touchdown", "precision", "camera"),
    [
        ("autopilot", False, False),
        ("camera", False, True),
        ("auto", False, True),  # the camera on either autopilot
        ("camera", True, False),  # the autopilot's precision landing is a LAND
        ("auto", True, False),
        ("autopilot", True, False),
    ],
)
def test_the_touchdown_table(touchdown: str, precision: bool, camera: bool) -> None:
    env = {
        "HELIPAD_AUTONOMY_TOUCHDOWN": touchdown,
        "HELIPAD_LINK_PRECISION_LANDING": "true" if precision else "false",
    }
    cfg = load_config(None, env, {})
    mission = autonomy_config(cfg).mission
    assert mission.camera_touchdown is camera


def test_a_wrong_touchdown_is_one_clear_line() -> None:
    with pytest.raises(ConfigError, match="touchdown = 'parachute' is not allowed: use one of"):
        load_config(None, {"HELIPAD_AUTONOMY_TOUCHDOWN": "parachute"}, {})


def test_the_rangefinder_setting_reaches_the_autonomy() -> None:
    cfg = load_config(None, {"HELIPAD_AUTONOMY_RANGEFINDER_SEES_PAD": "false"}, {})
    assert autonomy_config(cfg).guidance.rangefinder_sees_pad is False
    assert autonomy_config(load_config(None, {}, {})).guidance.rangefinder_sees_pad is True
