"""Config: defaults, TOML file, environment and override precedence; validation messages
that say how to fix a value; unknown keys with a hint; the default TOML loads back."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from control.signals import Mode
from gcs.config import (
    SECTIONS,
    ConfigError,
    ServiceConfig,
    default_toml,
    load_config,
    resolve_config,
    to_toml,
)


def test_default_toml_loads_back_to_the_defaults(tmp_path: Path) -> None:
    path = tmp_path / "helipad.toml"
    path.write_text(default_toml())
    assert load_config(path, {}, {}) == ServiceConfig()
    text = default_toml()
    for section, cls in SECTIONS.items():
        assert f"[{section}]" in text
        for f in dataclasses.fields(cls):
            assert f"\n{f.name} = " in text, f.name
            assert f.metadata.get("help"), f"{section}.{f.name} has no help text"


def test_a_changed_config_round_trips_through_toml(tmp_path: Path) -> None:
    cfg = load_config(
        None,
        {},
        {
            "link.backend": "mavsdk",
            "link.setpoint_rate_hz": 50.0,
            "autonomy.mode": "assistive",
            "autonomy.policy": "/tmp/p.policy",
            "mqtt.url": "mqtt://127.0.0.1:1883",
            "pilot.axes": (0, 1, 2, 3),
            "pilot.invert": (False, False, False, True),
            "video.down": "",
            "failsafe.on_signal": "hold",
        },
    )
    path = tmp_path / "c.toml"
    path.write_text(to_toml(cfg))
    again = load_config(path, {}, {})
    assert again == cfg
    assert again.video.down is None and again.autonomy.mode is Mode.ASSISTIVE
    assert again.autonomy.policy == Path("/tmp/p.policy")


def test_precedence_default_file_env_flag(tmp_path: Path) -> None:
    path = tmp_path / "c.toml"
    path.write_text(
        '[link]\nsetpoint_rate_hz = 30.0\nconnect = "tcp:127.0.0.1:5760"\n'
        "[envelope]\nmax_speed_m_s = 2\n"
    )
    env = {
        "HELIPAD_LINK_SETPOINT_RATE_HZ": "40",
        "HELIPAD_PILOT_INVERT": "no,yes,off,1",
        "PATH": "/usr/bin",
        "HELIPAD_CONFIG": "ignored",
    }
    resolved = resolve_config(path, env, {"link.setpoint_rate_hz": 50, "link.sysid": None})
    cfg = resolved.config
    assert cfg.link.setpoint_rate_hz == 50.0 and isinstance(cfg.link.setpoint_rate_hz, float)
    assert cfg.link.connect == "tcp:127.0.0.1:5760"
    assert cfg.envelope.max_speed_m_s == 2.0
    assert cfg.pilot.invert == (False, True, False, True)
    assert cfg.link.sysid == 1  # None override = flag not given
    assert resolved.origins["link.setpoint_rate_hz"] == "flag"
    assert resolved.origins["link.connect"] == f"file {path}"
    assert resolved.origins["pilot.invert"] == "env HELIPAD_PILOT_INVERT"
    assert resolved.origins["link.sysid"] == "default"


@pytest.mark.parametrize(
    ("toml", "expect"),
    [
        (
            "[link]\nsetpoint_rate_hz = 500\n",
            r"setpoint_rate_hz = 500.0 is out of range: use 2\.\.100 Hz",
        ),
        (
            "[link]\nsetpont_rate_hz = 5\n",
            r"unknown key 'setpont_rate_hz' in \[link\] \(did you mean 'setpoint_rate_hz'\?\)",
        ),
        ("[lnk]\nconnect = 'x'\n", r"unknown section \[lnk\] \(did you mean 'link'\?\)"),
        (
            "[link]\nbackend = 'mavsd'\n",
            r"backend = 'mavsd' is not allowed: use one of pymavlink, mavsdk",
        ),
        ("[link]\nsysid = 'one'\n", r"sysid = 'one': must be an integer"),
        ("[autonomy]\ngrid = 7\n", r"grid = 7 is not allowed: use one of 5, 10"),
        ("[autonomy]\nmode = 'auto'\n", r"use one of autonomous, assistive, manual"),
        ("[failsafe]\nsafe_altitude_m = 20\n", r"above \[envelope\] max_altitude_m = 10.0"),
        (
            "[failsafe]\nno_frame_climb_s = 0.2\n",
            r"no_frame_climb_s = 0.2 is out of range: use 0.5\.\.60 s",
        ),
        ("[pilot]\naxes = [1, 2]\n", r"give 4 axis numbers"),
        ("[mqtt]\nurl = 'tcp://x'\n", r"the scheme must be mqtt:// or mqtts://"),
        ("link = 3\n", r"link must be a table"),
        ("[link\n", r"not valid TOML"),
    ],
)
def test_bad_values_in_a_file_say_where_and_how_to_fix(
    tmp_path: Path, toml: str, expect: str
) -> None:
    path = tmp_path / "bad.toml"
    path.write_text(toml)
    with pytest.raises(ConfigError, match=expect) as info:
        load_config(path, {}, {})
    assert str(path) in str(info.value)
    assert "\n" not in str(info.value)


def test_bad_values_from_env_and_flags_name_their_origin() -> None:
    with pytest.raises(
        ConfigError, match=r"environment variable HELIPAD_VIDEO_READ_TIMEOUT_S: .*0.1\.\.120"
    ):
        load_config(None, {"HELIPAD_VIDEO_READ_TIMEOUT_S": "0"}, {})
    with pytest.raises(
        ConfigError, match=r"HELIPAD_LINK_SETPONT_RATE_HZ: unknown key .*did you mean"
    ):
        load_config(None, {"HELIPAD_LINK_SETPONT_RATE_HZ": "5"}, {})
    with pytest.raises(ConfigError, match=r"HELIPAD_LOGGING_TLOG = 'maybe': must be true or false"):
        load_config(None, {"HELIPAD_LOGGING_TLOG": "maybe"}, {})
    with pytest.raises(ConfigError, match=r"^flag: \[link\] sysid = 300 is out of range"):
        load_config(None, {}, {"link.sysid": 300})
    with pytest.raises(
        ConfigError, match=r"flag for link\.conect: unknown key .*did you mean 'connect'"
    ):
        load_config(None, {}, {"link.conect": "udpin:0.0.0.0:1"})
    with pytest.raises(ConfigError, match="does not exist"):
        load_config(Path("/no/such/helipad.toml"), {}, {})


def test_sections_validate_when_built_directly() -> None:
    with pytest.raises(ConfigError, match=r"\[envelope\] max_speed_m_s = nan"):
        dataclasses.replace(ServiceConfig().envelope, max_speed_m_s=float("nan"))
    with pytest.raises(ConfigError, match=r"give at least one camera"):
        dataclasses.replace(ServiceConfig().video, forward=None, down=None)


def test_docs_list_every_key_with_its_default() -> None:
    from gcs.config import format_value

    docs = (Path(__file__).resolve().parents[3] / "docs" / "daemon.md").read_text()
    cfg = ServiceConfig()
    for section, cls in SECTIONS.items():
        assert f"**`[{section}]`**" in docs
        for f in dataclasses.fields(cls):
            value = format_value(getattr(getattr(cfg, section), f.name)).replace("|", "\\|")
            assert f"| `{f.name}` | `{value}` |" in docs, f"docs/daemon.md: {section}.{f.name}"
