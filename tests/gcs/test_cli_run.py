"""``helipad run`` as a user meets it: the real CLI in a subprocess, the real SITL."""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from gcs.config import ConfigError, load_config


def _helipad(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "gcs.cli", *args],
        capture_output=True, text=True, timeout=120, env=env,
    )  # fmt: skip


def test_check_verifies_link_video_and_policy(sitl: tuple[int, dict[str, str]]) -> None:
    port, urls = sitl
    out = _helipad("run", "--check", "--json", "--connect", f"udpin:127.0.0.1:{port}",
                   "--video", urls["forward"], "--video-down", urls["downward"])  # fmt: skip
    assert out.returncode == 0, out.stdout + out.stderr
    report = json.loads(out.stdout)
    assert report["ok"] is True
    assert report["link"].startswith("ok: px4")
    assert report["video.forward"] == "ok: 640x360"
    assert report["video.down"] == "ok: 320x240"


def test_check_fails_on_a_missing_video_file(
    sitl: tuple[int, dict[str, str]], tmp_path: Path
) -> None:
    port, _urls = sitl
    missing = tmp_path / "nothing.mp4"
    out = _helipad("run", "--check", "--json", "--connect", f"udpin:127.0.0.1:{port}",
                   "--video", str(missing), "--video-down", "")  # fmt: skip
    assert out.returncode == 1, out.stdout + out.stderr
    report = json.loads(out.stdout)
    assert report["ok"] is False and report["link"].startswith("ok")
    assert report["video.forward"].startswith("FAIL")


def test_a_bad_setting_is_one_line_and_exit_2() -> None:
    env = {**os.environ, "HELIPAD_LINK_SETPOINT_RATE_HZ": "5000"}
    out = _helipad("run", "--check", env=env)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "setpoint_rate_hz" in lines[0], out.stderr


def test_a_camera_that_never_delivers_a_frame_stops_the_run_before_arming(
    sitl: tuple[int, dict[str, str]], tmp_path: Path
) -> None:
    """A vehicle must not take off blind: the downward stream's URL answers nothing, so the
    daemon says which camera gave no frame, never arms, and exits 1."""
    port, urls = sitl
    env = {**os.environ, "HELIPAD_VIDEO_OPEN_TIMEOUT_S": "1", "HELIPAD_VIDEO_READ_TIMEOUT_S": "1",
           "HELIPAD_LOGGING_ROOT": str(tmp_path / "flights")}  # fmt: skip
    out = _helipad("run", "--start", "--once", "--json", "--connect", f"udpin:127.0.0.1:{port}",
                   "--video", urls["forward"], "--video-down", "http://127.0.0.1:9/down.mjpg",
                   env=env)  # fmt: skip
    assert out.returncode == 1, out.stdout + out.stderr
    summary = json.loads(out.stdout)
    assert summary["landed"] is False
    assert summary["error"].startswith("no frame from the down camera in 2 s")
    assert "helipad: no frame from the down camera" in out.stderr
    events = (Path(summary["flight_dir"]) / "events.jsonl").read_text()
    assert "no frame from the down camera" in events
    assert "arming and taking off" not in events  # the daemon's line before it arms


BAD_URLS = [
    ("--connect", "bogus://x"),
    ("--connect", "udpin:127.0.0.1"),
    ("--connect", "udpin:127.0.0.1:99999"),
    ("--video", "http://[::1"),
    ("--video", "http://127.0.0.1:notaport/f.mjpg"),
    ("--video", "http://127.0.0.1:70000/f.mjpg"),
    ("--mqtt", "mqtt://127.0.0.1:99999"),
]


def test_a_malformed_url_is_one_line_and_exit_2_before_anything_opens(tmp_path: Path) -> None:
    """Checked when the config loads: ``run``, ``run --check`` and ``config show`` all refuse
    it (a typo under a restart-on-failure unit must not become a restart loop). Every form
    is refused by the loader; the CLI is tried with one URL of each kind."""
    for flag, url in BAD_URLS:
        key = {"--connect": "link.connect", "--video": "video.forward", "--mqtt": "mqtt.url"}
        with pytest.raises(ConfigError, match=re.escape(repr(url))):
            load_config(None, {}, {key[flag]: url})
    logs = tmp_path / "flights"
    for (flag, url), extra in zip(BAD_URLS[2:5], ((), ("--check",), ()), strict=True):
        out = _helipad("run", flag, url, "--log-dir", str(logs), *extra)
        lines = out.stderr.strip().splitlines()
        assert out.returncode == 2, (flag, url, extra, out.stderr)
        assert len(lines) == 1 and url in lines[0] and "Traceback" not in out.stderr, lines
    out = _helipad("config", "show", env={**os.environ, "HELIPAD_MQTT_URL": BAD_URLS[-1][1]})
    assert out.returncode == 2 and len(out.stderr.strip().splitlines()) == 1, out.stderr
    assert not logs.exists(), "a refused start left a log folder"


def test_no_autopilot_leaves_no_flight_folder(tmp_path: Path) -> None:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    logs = tmp_path / "flights"
    env = {**os.environ, "HELIPAD_LINK_CONNECT_TIMEOUT_S": "1"}
    out = _helipad("run", "--start", "--once", "--connect", f"udpin:127.0.0.1:{port}",
                   "--log-dir", str(logs), env=env)  # fmt: skip
    assert out.returncode == 1, out.stderr
    assert "no autopilot heartbeat" in out.stderr and "Traceback" not in out.stderr
    assert not logs.exists(), list(logs.rglob("*"))
