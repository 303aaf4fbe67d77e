"""MAVSDK (the native ``mavsdk`` 4.x binding, an independent client) flies the SITL process
over real UDP, for both personalities: discover, arm, take off to 1.5 m, offboard/GUIDED
NED velocity 1 m/s north for 3 s (≈ 3 m), body-frame velocity with a yaw rate, stop, land,
disarm. The SITL runs as ``helipad sitl`` in a subprocess, at 2× real time.
"""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import pytest
from mavsdk import ComponentType, Configuration, Mavsdk
from mavsdk.plugins.action import Action
from mavsdk.plugins.offboard import Offboard, VelocityBodyYawspeed, VelocityNedYaw
from mavsdk.plugins.telemetry import FlightMode, LandedState, Telemetry

SPEED = 2.0


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def sim_sleep(seconds: float) -> None:
    time.sleep(seconds / SPEED)


def wait_for(predicate: Callable[[], bool], sim_timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + sim_timeout_s / SPEED
    while not predicate():
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.02)


@pytest.fixture(params=["px4", "ardupilot"])
def sitl(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[tuple[str, int, Path]]:
    port = _free_udp_port()
    truth = tmp_path / "truth.jsonl"
    proc = subprocess.Popen(
        [sys.executable, "-m", "gcs.cli", "sitl", "--personality", request.param,
         "--mavlink", f"udpout:127.0.0.1:{port}", "--no-video", "--speed", str(SPEED),
         "--truth", str(truth)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()  # discovery is timed from here: the SITL is up
        assert line.startswith("SITL up"), line + proc.stderr.read() if proc.stderr else line
        yield request.param, port, truth
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=20)
        assert proc.returncode == 0, err  # SIGTERM is a clean shutdown


def _truth_north(truth: Path) -> float:
    lines = [json.loads(line) for line in truth.read_text().splitlines() if line]
    poses = [r for r in lines if r["kind"] == "pose"]
    return float(poses[-1]["pos_ned_m"][0])


def test_mavsdk_flies_the_sitl_over_udp(sitl: tuple[str, int, Path]) -> None:
    _personality, port, truth = sitl
    drone = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    try:
        assert drone.add_any_connection(f"udpin://127.0.0.1:{port}") == 0
        started = time.monotonic()
        system = drone.first_autopilot(10.0)
        assert system is not None, "MAVSDK found no autopilot"
        assert time.monotonic() - started < 5.0  # discovered within 5 s of the SITL being up
        telemetry, action, offboard = Telemetry(system), Action(system), Offboard(system)
        wait_for(lambda: all(vars(telemetry.health()).values()), 20.0, "healthy")
        action.set_takeoff_altitude(1.5)
        action.arm()
        action.takeoff()
        wait_for(lambda: telemetry.position().relative_altitude_m > 1.4, 20.0, "take-off")
        sim_sleep(2.0)
        assert telemetry.position().relative_altitude_m == pytest.approx(1.5, abs=0.15)

        offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 0.0))
        sim_sleep(1.5)  # the stream first: PX4 wants it before OFFBOARD
        offboard.start()
        wait_for(lambda: telemetry.flight_mode() == FlightMode.OFFBOARD, 5.0, "offboard")
        north0 = telemetry.position_velocity_ned().position.north_m
        offboard.set_velocity_ned(VelocityNedYaw(1.0, 0.0, 0.0, 0.0))
        sim_sleep(3.0)
        offboard.set_velocity_ned(VelocityNedYaw(0.0, 0.0, 0.0, 0.0))
        sim_sleep(4.0)
        moved = telemetry.position_velocity_ned().position.north_m - north0
        assert moved == pytest.approx(3.0, rel=0.2)

        yaw0 = telemetry.heading().heading_deg
        offboard.set_velocity_body(VelocityBodyYawspeed(0.5, 0.0, 0.0, 30.0))
        sim_sleep(3.0)
        offboard.set_velocity_body(VelocityBodyYawspeed(0.0, 0.0, 0.0, 0.0))
        sim_sleep(2.0)
        turned = (telemetry.heading().heading_deg - yaw0 + 540.0) % 360.0 - 180.0
        assert turned == pytest.approx(90.0, abs=25.0)

        offboard.stop()
        action.land()
        wait_for(lambda: telemetry.landed_state() == LandedState.ON_GROUND, 30.0, "landing")
        action.disarm()
        wait_for(lambda: not telemetry.armed(), 10.0, "disarm")
        assert _truth_north(truth) > -5.0 + 2.0  # the ground truth saw the flight north
    finally:
        drone.destroy()
