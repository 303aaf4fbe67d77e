"""``helipad config init`` / ``show`` through the real CLI in a subprocess."""

from __future__ import annotations

import os
import subprocess
import sys
import tomllib
from pathlib import Path

from gcs.config import ServiceConfig, load_config


def _helipad(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    base = {k: v for k, v in os.environ.items() if not k.startswith("HELIPAD_")}
    return subprocess.run(
        [sys.executable, "-m", "gcs.cli", *args],
        capture_output=True,
        text=True,
        timeout=60,
        env={**base, **(env or {})},
    )


def test_init_writes_a_commented_default_that_loads_back(tmp_path: Path) -> None:
    out = tmp_path / "helipad.toml"
    done = _helipad("config", "init", "--out", str(out))
    assert done.returncode == 0, done.stderr
    text = out.read_text()
    assert text.count("\n# ") > 40  # every key is explained
    assert load_config(out, {}, {}) == ServiceConfig()
    again = _helipad("config", "init", "--out", str(out))
    assert again.returncode == 2 and "--force" in again.stderr
    assert len(again.stderr.strip().splitlines()) == 1
    assert _helipad("config", "init", "--out", str(out), "--force").returncode == 0
    printed = _helipad("config", "init")
    assert printed.returncode == 0 and printed.stdout == text


def test_show_prints_the_effective_config_with_origins(tmp_path: Path) -> None:
    cfg = tmp_path / "c.toml"
    cfg.write_text("[link]\nsetpoint_rate_hz = 30.0\n")
    done = _helipad(
        "config", "show", "--config", str(cfg), env={"HELIPAD_MQTT_URL": "mqtt://127.0.0.1:1883"}
    )
    assert done.returncode == 0, done.stderr
    lines = done.stdout.splitlines()
    assert f"setpoint_rate_hz = 30.0  # from file {cfg}" in lines
    assert 'url = "mqtt://127.0.0.1:1883"  # from env HELIPAD_MQTT_URL' in lines
    assert 'backend = "pymavlink"  # from default' in lines
    data = tomllib.loads(done.stdout)  # the output is TOML itself
    assert data["link"]["setpoint_rate_hz"] == 30.0
    via_env = _helipad("config", "show", "--no-origins", env={"HELIPAD_CONFIG": str(cfg)})
    assert "setpoint_rate_hz = 30.0" in via_env.stdout.splitlines()


def test_show_reports_a_bad_value_in_one_line(tmp_path: Path) -> None:
    cfg = tmp_path / "bad.toml"
    cfg.write_text("[failsafe]\non_signal = 'panic'\n")
    done = _helipad("config", "show", "--config", str(cfg))
    assert done.returncode == 2
    assert done.stderr.strip().splitlines() == [
        f"helipad config show: error: {cfg}: [failsafe] on_signal = 'panic' is not allowed: "
        "use one of hold, land"
    ]
    env_bad = _helipad("config", "show", env={"HELIPAD_VIDEO_FORWAD": "x"})
    assert env_bad.returncode == 2 and "did you mean 'forward'" in env_bad.stderr
