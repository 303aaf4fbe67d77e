"""``helipad run`` as a user meets it: the real CLI in a subprocess, the real SITL."""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _helipad(*args: str, env: dict[str, str] | None = None) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "gcs.cli", *args],
        capture_output=True, text=True, timeout=120, env=env,
    )  # fmt: skip


@pytest.fixture()
def sitl() -> Iterator[tuple[int, dict[str, str]]]:
    port = _free_udp_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "gcs.cli", "sitl", "--mavlink", f"udpout:127.0.0.1:{port}",
         "--video-port", "0", "--speed", "1"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    urls: dict[str, str] = {}
    assert proc.stdout is not None
    deadline = time.monotonic() + 30.0
    while len(urls) < 2 and time.monotonic() < deadline:
        line = proc.stdout.readline().strip()
        for camera in ("forward", "downward"):
            if line.startswith(f"{camera} camera:"):
                urls[camera] = line.split(": ", 1)[1]
    try:
        assert len(urls) == 2, "the SITL did not announce its cameras"
        yield port, urls
    finally:
        proc.terminate()
        proc.communicate(timeout=20)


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
