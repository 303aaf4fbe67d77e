"""The daemon flying through the MAVSDK backend: ``helipad fly --backend mavsdk``
as a user runs it (the real CLI in a subprocess, the bundled SITL as its own process, real
MAVLink/UDP through MAVSDK's ``raw://`` connection and the real MJPEG streams) lands on the
pad and leaves its flight folder; and the backend hands every byte it exchanges with the
autopilot to ``on_traffic`` (what the daemon's ``.tlog`` records), both directions.
"""

from __future__ import annotations

import asyncio
import json
import socket
import subprocess
import sys
import time
import tomllib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from gcs.daemon.tap import MavlinkTap
from gcs.vehicle import VehicleConfig
from gcs.vehicle.mavsdk_backend import MavsdkVehicle
from tests.e2e.daemon_flights import REPO, SPEED, flight_dir, policy_args, read_jsonl, read_tlog

pytestmark = pytest.mark.slow

OUR_COMPONENT = 191  # MAV_COMP_ID_ONBOARD_COMPUTER, link.compid's default
MAV_CMD_COMPONENT_ARM_DISARM = 400


@dataclass
class Flown:
    returncode: int
    summary: dict[str, Any]
    flight: Path
    stderr: str


@pytest.fixture(scope="module")
def flown(tmp_path_factory: pytest.TempPathFactory) -> Flown:
    tmp = tmp_path_factory.mktemp("fly-mavsdk")
    logs = tmp / "flights"
    cmd = [sys.executable, "-m", "gcs.cli", "fly", "--backend", "mavsdk", "--json",
           "--speed", f"{SPEED:g}", "--log-dir", str(logs), *policy_args(tmp)]  # fmt: skip
    print(" ".join(cmd))
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, cwd=REPO)
    lines = proc.stdout.strip().splitlines()
    assert lines, f"no summary on stdout; stderr:\n{proc.stderr[-3000:]}"
    return Flown(proc.returncode, json.loads(lines[-1]), flight_dir(logs), proc.stderr)


def test_fly_through_mavsdk_lands_on_the_pad_and_says_so(flown: Flown) -> None:
    s = flown.summary
    assert flown.returncode == 0, (s, flown.stderr[-3000:])
    assert s["backend"] == "mavsdk" and s["personality"] == "px4"
    assert s["landed_on_pad"] is True and s["landed"] is True
    assert 0.0 <= s["touchdown_error_m"] < 1.0, s["touchdown_error_m"]
    assert 10.0 < s["flight_s"] < 180.0 and s["reached"] >= 1
    assert Path(s["report_dir"]).is_dir() and Path(s["flight_dir"]) == flown.flight
    assert "velocity control: streaming setpoints" in flown.stderr  # MAVSDK's offboard


def test_the_flight_folder_has_its_decisions_events_and_config(flown: Flown) -> None:
    summary = json.loads((flown.flight / "summary.json").read_text())
    assert summary["complete"] is True and summary["landed_on_pad"] is True
    decisions = read_jsonl(flown.flight / "decisions.jsonl")
    assert len(decisions) == summary["decisions"] > 100
    phases = [d["phase"] for d in decisions]
    assert "descend" in phases and phases[-1] == "landed", phases[-5:]
    sent = [d["setpoint"] for d in decisions if d["setpoint"] is not None]
    assert any(abs(sp["forward_m_s"]) > 0.05 for sp in sent), "no velocity was ever commanded"
    events = read_jsonl(flown.flight / "events.jsonl")
    assert any(e["kind"] == "link" and "connected to px4" in e["message"] for e in events)
    config = tomllib.loads((flown.flight / "config.toml").read_text())
    assert config["link"]["backend"] == "mavsdk"


def test_the_tlog_holds_mavsdk_traffic_both_ways(flown: Flown) -> None:
    messages = read_tlog(flown.flight / "mavlink.tlog")
    summary = json.loads((flown.flight / "summary.json").read_text())
    assert len(messages) == summary["mavlink_packets"] > 1000
    ours = [m for m in messages if m.get_srcComponent() == OUR_COMPONENT]
    kinds = {m.get_type() for m in ours}
    assert {"HEARTBEAT", "SET_POSITION_TARGET_LOCAL_NED", "COMMAND_LONG"} <= kinds, kinds
    theirs = [m for m in messages if m.get_srcComponent() == 1]
    assert any(m.get_type() == "HEARTBEAT" and m.autopilot == 12 for m in theirs)


# -- the backend's tap on its own (no daemon) ---------------------------------------------


@pytest.fixture()
def sitl() -> Iterator[int]:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:  # a free UDP port
        s.bind(("127.0.0.1", 0))
        port = int(s.getsockname()[1])
    proc = subprocess.Popen(
        [sys.executable, "-m", "gcs.cli", "sitl", "--mavlink", f"udpout:127.0.0.1:{port}",
         "--video-port", "0", "--speed", "1"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=REPO,
    )  # fmt: skip
    assert proc.stdout is not None
    deadline = time.monotonic() + 30.0
    while time.monotonic() < deadline and "downward camera:" not in proc.stdout.readline():
        pass
    try:
        yield port
    finally:
        proc.terminate()
        proc.communicate(timeout=20)


def test_the_mavsdk_backend_taps_every_packet_in_and_out(sitl: int, tmp_path: Path) -> None:
    packets: list[tuple[bytes, float]] = []
    tap = MavlinkTap(lambda packet, unix_s: packets.append((packet, unix_s)))
    chunks = {True: 0, False: 0}

    def on_traffic(raw: bytes, outgoing: bool, unix_s: float) -> None:
        chunks[outgoing] += 1
        tap(raw, outgoing, unix_s)

    config = VehicleConfig(url=f"udpin:127.0.0.1:{sitl}", backend="mavsdk", command_timeout_s=3.0)

    async def main() -> None:
        async with MavsdkVehicle(config, on_traffic=on_traffic) as vehicle:
            info = await vehicle.wait_connected(15.0)
            assert info.system_id == 1
            await vehicle.arm()
            await vehicle.disarm()
            await asyncio.sleep(1.5)  # a heartbeat of ours at 1 Hz
            assert vehicle.counters.bytes_in > 0 and vehicle.counters.frames_out > 0

    asyncio.run(main())
    assert chunks[True] > 0 and chunks[False] > 0
    log = tmp_path / "mavsdk.tlog"
    log.write_bytes(b"".join(int(t * 1e6).to_bytes(8, "big") + p for p, t in packets))
    messages = read_tlog(log)  # as the daemon's .tlog: pymavlink reads it back
    assert len(messages) == len(packets) == tap.packets
    ours = [m for m in messages if m.get_srcComponent() == OUR_COMPONENT]
    assert any(m.get_type() == "HEARTBEAT" for m in ours)
    arms = [m for m in ours if m.get_type() == "COMMAND_LONG"
            and m.command == MAV_CMD_COMPONENT_ARM_DISARM]  # fmt: skip
    assert {m.param1 for m in arms} == {0.0, 1.0}, arms  # arm, then disarm
    acks = [m for m in messages if m.get_type() == "COMMAND_ACK"
            and m.command == MAV_CMD_COMPONENT_ARM_DISARM and m.result == 0]  # fmt: skip
    assert len(acks) >= 2
    assert any(m.get_type() == "HEARTBEAT" and m.autopilot == 12 for m in messages)  # PX4
