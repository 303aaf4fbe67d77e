"""The MAVSDK backend hands every byte it exchanges with the autopilot to ``on_traffic``
(what the daemon's ``.tlog`` records), both directions. (``helipad fly --backend mavsdk``
flying the bundled SITL onto the pad is in ``test_daemon_fly``.)
"""

from __future__ import annotations

import asyncio
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest

from gcs.daemon.tap import MavlinkTap
from gcs.vehicle import VehicleConfig
from gcs.vehicle.mavsdk_backend import MavsdkVehicle
from tests.e2e.daemon_flights import REPO, read_tlog

pytestmark = pytest.mark.slow

OUR_COMPONENT = 191  # MAV_COMP_ID_ONBOARD_COMPUTER, link.compid's default
MAV_CMD_COMPONENT_ARM_DISARM = 400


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
