"""Users' mission clients against the bundled SITL (``helipad sitl`` on udpin, sped up):
pymavlink uploads and flies the small mission of ``mission_flights`` in both
personalities and sees what real ArduCopter and PX4 show (the same checks as
``test_firmware_missions``); MAVSDK's mission plugin uploads, reads back, starts and
follows a mission on the PX4 personality to its end in AUTO.LOITER ("Hold")."""

from __future__ import annotations

import time

import pytest
from mavsdk import ComponentType, Configuration, Mavsdk
from mavsdk.plugins.action import Action
from mavsdk.plugins.mission import Mission, MissionItem, MissionPlan
from mavsdk.plugins.telemetry import FlightMode, Telemetry

from tests.e2e import test_sitl_pymavlink
from tests.e2e.mission_flights import Station, check_observed

SPEED = 4.0


@pytest.mark.parametrize("personality", ["px4", "ardupilot"])
def test_pymavlink_flies_an_uploaded_mission(personality: str) -> None:
    with test_sitl_pymavlink._sitl(personality, "udp", SPEED) as gcs:
        station = Station(gcs.conn)
        seen = station.fly_mission(personality, wall_s=40.0 / SPEED, after_wall_s=2.0 / SPEED)
        check_observed(personality, seen, station.start)


def test_mavsdk_mission_plugin_flies_the_px4_personality() -> None:
    with test_sitl_pymavlink._sitl("px4", "udp", SPEED) as gcs:
        port = gcs.conn.destination_addr[1]
        gcs.conn.close()  # MAVSDK takes over the SITL's link
        drone = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
        try:
            assert drone.add_any_connection(f"udpout://127.0.0.1:{port}") == 0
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
