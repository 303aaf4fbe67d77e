"""Every Vehicle backend × SITL personality passes ``check_vehicle`` over real loopback
sockets, the SITL (``helipad sitl``) running as a subprocess at 4× real time: pymavlink over
UDP, TCP and serial (a pseudo-terminal whose other end a relay thread bridges to the SITL's
UDP, as a telemetry radio would), MAVSDK over UDP. The pymavlink UDP run is also fuzzed:
random and mutated datagrams hit the vehicle's socket throughout the flight, which must
carry on regardless.
The link is cut by stopping the SITL process (SIGSTOP) and restored with SIGCONT.
"""

from __future__ import annotations

import asyncio
import os
import select
import signal
import socket
import subprocess
import sys
import threading
import time
import tty
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Literal

import numpy as np
import pytest

from control.signals import Setpoint
from gcs.mavlink.codec import Codec
from gcs.mavlink.dialect import mav
from gcs.vehicle import AutopilotKind, EventKind, Vehicle, VehicleConfig, open_vehicle
from gcs.vehicle.conformance import SitlHarness, check_vehicle, read_truth_record, truth_file
from gcs.vehicle.mavlink_backend import MavlinkVehicle
from sim.autopilot.inputs import decode_landing_target

SPEED = 4.0
LINK_TIMEOUT_S = 1.0


def _free_port(kind: int) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class Sitl:
    proc: subprocess.Popen[str]
    personality: str
    truth: Path
    url: str  # how the vehicle connects
    close_link: Callable[[], None] = field(default=lambda: None)

    def harness(self) -> SitlHarness:
        return SitlHarness(
            AutopilotKind(self.personality), truth_file(self.truth), SPEED,
            pause=lambda: os.kill(self.proc.pid, signal.SIGSTOP),
            resume=lambda: os.kill(self.proc.pid, signal.SIGCONT),
            link_timeout_s=LINK_TIMEOUT_S,
        )  # fmt: skip


def _serial_radio(port: int) -> tuple[str, Callable[[], None]]:
    """A pseudo-terminal for the vehicle (its device name) whose other end is bridged to
    UDP ``port``, where the SITL sends: bytes from the tty are cut into MAVLink frames (one
    datagram each), datagrams are written to the tty. Returns the name and a closer."""
    from pymavlink.dialects.v20 import ardupilotmega as mavlink

    master, slave = os.openpty()
    tty.setraw(slave)  # no echo before the vehicle opens it
    udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    udp.bind(("127.0.0.1", port))
    stop = threading.Event()
    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True
    sitl: list[tuple[str, int]] = []

    def run() -> None:
        while not stop.is_set():
            ready, _, _ = select.select([master, udp.fileno()], [], [], 0.1)
            if udp.fileno() in ready:
                data, addr = udp.recvfrom(65536)
                sitl[:] = [addr]
                os.write(master, data)
            if master in ready:
                for msg in parser.parse_buffer(os.read(master, 4096)) or []:
                    if sitl and not isinstance(msg, mavlink.MAVLink_bad_data):
                        udp.sendto(msg.get_msgbuf(), sitl[0])

    thread = threading.Thread(target=run, name="serial-radio", daemon=True)
    thread.start()

    def close() -> None:
        stop.set()
        thread.join(2.0)
        for fd in (master, slave):
            os.close(fd)
        udp.close()

    return os.ttyname(slave), close


def _start(personality: str, transport: str, tmp_path: Path) -> Sitl:
    truth = tmp_path / "truth.jsonl"
    close_link: Callable[[], None] = lambda: None  # noqa: E731
    if transport == "udp":
        port = _free_port(socket.SOCK_DGRAM)
        link, url = f"udpout:127.0.0.1:{port}", f"udpin:127.0.0.1:{port}"
    elif transport == "serial":
        port = _free_port(socket.SOCK_DGRAM)
        device, close_link = _serial_radio(port)
        link, url = f"udpout:127.0.0.1:{port}", f"serial:{device}:115200"
    else:
        port = _free_port(socket.SOCK_STREAM)
        link, url = f"tcpin:127.0.0.1:{port}", f"tcp:127.0.0.1:{port}"
    proc = subprocess.Popen(
        [sys.executable, "-m", "gcs.cli", "sitl", "--personality", personality,
         "--mavlink", link, "--no-video", "--speed", str(SPEED), "--truth", str(truth)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    if transport == "tcp":  # wait until it listens
        deadline = time.monotonic() + 15.0
        while proc.stdout is not None and "SITL up" not in proc.stdout.readline():
            assert time.monotonic() < deadline and proc.poll() is None, "SITL did not start"
    return Sitl(proc, personality, truth, url, close_link)


def _stop(sitl: Sitl) -> None:
    os.kill(sitl.proc.pid, signal.SIGCONT)  # never leave it stopped
    sitl.proc.terminate()
    _, err = sitl.proc.communicate(timeout=20)
    sitl.close_link()
    assert sitl.proc.returncode == 0, err


Backend = Literal["pymavlink", "mavsdk"]
Case = tuple[Backend, str, "Sitl"]
CASES: list[tuple[Backend, str, str]] = [
    ("pymavlink", "udp", "px4"), ("pymavlink", "udp", "ardupilot"),
    ("pymavlink", "tcp", "px4"),  # TCP carries ArduPilot in test_sitl_pymavlink
    ("pymavlink", "serial", "px4"),
    ("mavsdk", "udp", "px4"), ("mavsdk", "udp", "ardupilot"),
]  # fmt: skip


@pytest.fixture(params=CASES, ids=["-".join(c) for c in CASES])
def case(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[Case]:
    backend, transport, personality = request.param
    sitl = _start(personality, transport, tmp_path)
    try:
        yield backend, transport, sitl
    finally:
        _stop(sitl)


def _config(backend: Backend, url: str) -> VehicleConfig:
    return VehicleConfig(
        url=url, backend=backend, link_timeout_s=LINK_TIMEOUT_S, offboard_prestream_s=0.3,
        stale_hold_after_s=None, mode_confirm_s=2.0, command_timeout_s=3.0,
    )  # fmt: skip


class _Tap:
    """Our outgoing LANDING_TARGETs, decoded by the SITL's own codec and decoder."""

    def __init__(self) -> None:
        self.codec = Codec(1, 1)
        self.frames: list[int] = []

    def __call__(self, raw: bytes, outgoing: bool, t_s: float) -> None:
        if outgoing:
            for msg in self.codec.feed_datagram(raw):
                if msg.get_type() == "LANDING_TARGET":
                    target = decode_landing_target(msg, 0.0)
                    if target is not None and target.position is not None:
                        self.frames.append(target.frame)


async def _fuzz(port: int, seed: int) -> int:
    """Random and mutated datagrams at the vehicle's socket until cancelled."""
    rng = np.random.default_rng(seed)
    frame = Codec(1, 1).encode(mav.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3))
    sent = 0
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        while True:
            if sent % 2:
                data = rng.bytes(int(rng.integers(1, 300)))
            else:
                copies = []
                for _ in range(int(rng.integers(1, 4))):  # every copy corrupted
                    mutated = bytearray(frame)
                    for i in rng.integers(0, len(mutated), size=int(rng.integers(1, 4))):
                        mutated[i] ^= int(rng.integers(1, 256))
                    copies.append(bytes(mutated))
                data = b"".join(copies)
            s.sendto(data, ("127.0.0.1", port))
            sent += 1
            await asyncio.sleep(0.005)


async def _fly(backend: Backend, transport: str, sitl: Sitl) -> None:
    harness = sitl.harness()
    tap = _Tap() if backend == "pymavlink" else None
    expected = mav.MAV_FRAME_LOCAL_NED if sitl.personality == "px4" else mav.MAV_FRAME_BODY_FRD
    if tap is not None:
        harness.landing_target_ok = lambda: len(tap.frames) >= 5 and set(tap.frames) == {expected}
    async with open_vehicle(_config(backend, sitl.url), on_traffic=tap) as vehicle:
        if backend == "pymavlink" and transport == "udp":
            assert isinstance(vehicle, MavlinkVehicle) and vehicle.local_port is not None
            await _fuzzed_flight(vehicle, harness, seed=1234)
        else:
            await check_vehicle(vehicle, harness)
    print("; ".join(harness.log))


async def _fuzzed_flight(vehicle: MavlinkVehicle, harness: SitlHarness, seed: int) -> None:
    print(f"fuzz seed {seed}")
    garbage: list[str] = []

    async def collect() -> None:
        async for event in vehicle.events():
            if event.kind is EventKind.GARBAGE:
                garbage.append(event.text)

    assert vehicle.local_port is not None
    async with asyncio.TaskGroup() as tg:
        fuzzer = tg.create_task(_fuzz(vehicle.local_port, seed), name="fuzzer")
        collector = tg.create_task(collect(), name="garbage events")
        try:
            await check_vehicle(vehicle, harness)  # the flight carries on
        finally:
            fuzzer.cancel()
            collector.cancel()
    c = vehicle.counters
    assert c.bad_bytes > 10_000 and c.bad_frames > 100, c
    flight_s = 20.0
    assert 3 <= len(garbage) <= flight_s + 5, garbage  # logged, at most once a second


def test_vehicle_conformance(case: Case) -> None:
    backend, transport, sitl = case
    asyncio.run(_fly(backend, transport, sitl))


async def _airborne(vehicle: Vehicle, sitl: Sitl) -> None:
    await vehicle.wait_connected(15.0)
    await vehicle.take_off(1.5)
    deadline = time.monotonic() + 20.0 / SPEED
    while vehicle.latest.altitude_m < 1.4:
        assert time.monotonic() < deadline, "no take-off"
        await asyncio.sleep(0.02)
    await vehicle.start_velocity_control()


@pytest.mark.parametrize(
    ("backend", "personality"), [("pymavlink", "px4"), ("mavsdk", "ardupilot")]
)
def test_exceptional_exit_commands_hold(backend: Backend, personality: str, tmp_path: Path) -> None:
    """An exception in the body of ``async with`` holds the vehicle before the link closes.

    For MAVSDK the event loop is first blocked for 1.5 s with the vehicle moving: MAVSDK
    keeps repeating 1 m/s on its own thread, and only the backend's watchdog thread (not a
    task of the stalled loop) brings the velocity to zero.
    """
    sitl = _start(personality, "udp", tmp_path)
    harness = sitl.harness()

    async def main() -> None:
        with pytest.raises(RuntimeError, match="daemon bug"):
            async with open_vehicle(_config(backend, sitl.url)) as vehicle:
                await _airborne(vehicle, sitl)
                for _ in range(20):
                    vehicle.set_velocity(Setpoint(forward_m_s=1.0))
                    await asyncio.sleep(0.025)
                if backend == "mavsdk":
                    time.sleep(1.5)  # a stalled event loop
                    speed = harness.truth().vel_ned_m_s[0]
                    assert abs(speed) < 0.15, f"still moving at {speed:.2f} m/s"
                raise RuntimeError("daemon bug")
        hold = "AUTO.LOITER" if personality == "px4" else "BRAKE"
        await asyncio.sleep(0.3)
        assert read_truth_record(sitl.truth)["mode"] == hold

    try:
        asyncio.run(main())
    finally:
        _stop(sitl)
