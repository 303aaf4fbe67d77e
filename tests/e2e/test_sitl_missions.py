"""Users' mission clients against the bundled SITL (``helipad sitl`` over UDP, sped up):
pymavlink uploads and flies the small mission of ``mission_flights`` in both
personalities and sees what real ArduCopter and PX4 show (the same checks as
``test_firmware_missions``); MAVSDK's mission plugin uploads, starts, follows the
progress and reads the mission back from the PX4 personality."""

from __future__ import annotations

import socket
import subprocess
import sys
import time
from collections.abc import Iterator

import pytest
from mavsdk import ComponentType, Configuration, Mavsdk
from mavsdk.plugins.action import Action
from mavsdk.plugins.mission import Mission, MissionItem, MissionPlan
from mavsdk.plugins.telemetry import FlightMode, Telemetry

from tests.e2e.mission_flights import Station, check_observed

SPEED = 4.0


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _sitl(personality: str, port: int) -> Iterator[None]:
    proc = subprocess.Popen(
        [sys.executable, "-m", "gcs.cli", "sitl", "--personality", personality,
         "--mavlink", f"udpout:127.0.0.1:{port}", "--no-video", "--speed", str(SPEED)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    try:
        assert proc.stdout is not None
        line = proc.stdout.readline()
        assert line.startswith("SITL up"), line
        yield
    finally:
        proc.terminate()
        _, err = proc.communicate(timeout=20)
        assert proc.returncode == 0, err


@pytest.mark.parametrize("personality", ["px4", "ardupilot"])
def test_pymavlink_flies_an_uploaded_mission(personality: str) -> None:
    port = _free_udp_port()
    for _ in _sitl(personality, port):
        station = Station(f"udpin:127.0.0.1:{port}")
        seen = station.fly_mission(personality, wall_s=40.0 / SPEED, after_wall_s=2.0 / SPEED)
        check_observed(personality, seen, station.start)
        station.conn.close()


def test_mavsdk_mission_plugin_flies_the_px4_personality() -> None:
    port = _free_udp_port()
    for _ in _sitl("px4", port):
        drone = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        try:
            assert drone.add_any_connection(f"udpin://127.0.0.1:{port}") == 0
            system = drone.first_autopilot(10.0)
            assert system is not None
            telemetry, action, mission = Telemetry(system), Action(system), Mission(system)
            deadline = time.monotonic() + 10.0
            while not telemetry.health().is_home_position_ok:
                assert time.monotonic() < deadline
                time.sleep(0.05)
            home = telemetry.position()
            lat, lon = home.latitude_deg, home.longitude_deg
            d = 4.0 / 111_319.5
            items = [
                MissionItem(latitude_deg=lat + d, longitude_deg=lon, relative_altitude_m=3.0,
                            speed_m_s=3.0, is_fly_through=False, acceptance_radius_m=0.5),
                MissionItem(latitude_deg=lat + d, longitude_deg=lon + 1.5 * d,
                            relative_altitude_m=3.0, speed_m_s=2.0, is_fly_through=False,
                            loiter_time_s=1.0, acceptance_radius_m=0.5),
            ]  # fmt: skip
            mission.upload_mission(MissionPlan(items))
            assert len(mission.download_mission().mission_items) == 2
            action.arm()
            mission.start_mission()
            deadline = time.monotonic() + 40.0 / SPEED
            while not mission.is_mission_finished():
                assert time.monotonic() < deadline, "the mission did not finish"
                time.sleep(0.05)
            time.sleep(1.0 / SPEED)
            assert telemetry.flight_mode() == FlightMode.HOLD  # PX4: AUTO.LOITER at the end
            assert telemetry.position().relative_altitude_m == pytest.approx(3.0, abs=0.3)
        finally:
            drone.destroy()
