"""``helipad run`` killed with SIGKILL mid-flight beside the bundled ArduPilot: the daemon
cannot land the vehicle any more, so ArduPilot's own GCS failsafe must (``FS_GCS_ENABLE``
5, land, ``SYSID_MYGCS`` = the daemon's system id, as ``helipad fly`` boots it). Without it
the vehicle would hover in GUIDED on its last setpoint's hold forever.

The SITL is its own process (``helipad sitl``), the daemon is the real CLI in another; the
test only reads the SITL's ground truth and the killed daemon's flight folder.
"""

from __future__ import annotations

import asyncio
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from gcs.config import load_config
from gcs.flightlog import read_flight
from gcs.simflight.fly import FlyOptions, SitlProcess, read_truth, sitl_command
from tests.e2e.daemon_flights import REPO, flight_dir, policy_args, wait_for_line

pytestmark = pytest.mark.slow

FS_GCS_TIMEOUT_S = 5.0  # the bundled ArduPilot's default
LAND_WITHIN_S = 60.0  # wall seconds from the kill: the failsafe, then a landing from 1.5 m


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


async def _fly_and_kill(tmp: Path) -> tuple[dict[str, Any], float, Path]:
    port = _free_udp_port()
    truth = tmp / "truth.jsonl"
    sysid = load_config(None, {}, {}).link.sysid
    command = sitl_command(FlyOptions(personality="ardupilot", speed=1.0), port, truth, sysid)
    logs = tmp / "flights"
    async with SitlProcess(command) as sitl:
        cmd = [sys.executable, "-m", "gcs.cli", "run", "--connect", f"udpin:127.0.0.1:{port}",
               "--video", sitl.urls["forward"], "--video-down", sitl.urls["downward"],
               "--start", "--once", "--log-dir", str(logs), *policy_args(tmp)]  # fmt: skip
        daemon = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                  text=True, cwd=REPO,
                                  env={**os.environ, "PYTHONUNBUFFERED": "1"})  # fmt: skip
        try:
            text = "velocity control: streaming setpoints"
            await asyncio.to_thread(wait_for_line, daemon, text, 120.0)
            await asyncio.sleep(2.0)  # well into the flight
            daemon.send_signal(signal.SIGKILL)
            killed = time.monotonic()
            daemon.wait(timeout=10)
        finally:
            if daemon.poll() is None:
                daemon.kill()
                daemon.wait()
        while time.monotonic() - killed < LAND_WITHIN_S:
            record = read_truth(truth)
            if record["touchdown"] is not None:
                return record, time.monotonic() - killed, flight_dir(logs)
            await asyncio.sleep(0.5)
        return read_truth(truth), time.monotonic() - killed, flight_dir(logs)


def test_a_killed_daemon_leaves_the_landing_to_ardupilots_gcs_failsafe(tmp_path: Path) -> None:
    truth, waited, flight = asyncio.run(_fly_and_kill(tmp_path))
    events = [str(e) for e in truth["failsafe_events"]]
    print(f"landed {waited:.1f} s after the kill; {events}")
    assert truth["touchdown"] is not None, f"still flying {waited:.0f} s after the kill: {events}"
    assert any("GCS Failsafe" in e for e in events), events
    assert any(e.startswith("mode: ") and e.endswith(" -> LAND") for e in events), events
    assert waited >= FS_GCS_TIMEOUT_S * 0.9, waited  # the failsafe's own timeout, not sooner
    # the killed daemon's logs read back to their last flushed line, marked not closed
    log = read_flight(flight)
    assert log.decisions and log.torn_lines <= 1, log.torn_lines
    assert log.summary is not None and log.summary["complete"] is False
    assert json.loads((flight / "summary.json").read_text())["complete"] is False
