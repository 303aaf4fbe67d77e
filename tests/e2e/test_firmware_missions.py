"""The small mission of ``mission_flights`` against real ArduCopter and PX4 SIH (sped up,
one fresh firmware each), checked the way ``test_sitl_missions`` checks the bundled SITL:
the MISSION_ITEM_REACHED order and the ending (ArduCopter holds in AUTO, PX4 switches to
AUTO.LOITER, both over the last point at 3 m). Missing firmware skips, except in CI."""

from __future__ import annotations

import pytest

from gcs.firmware import FirmwareSitl, find_firmware
from gcs.firmware.launch import FirmwareKind
from tests.e2e.daemon_flights import firmware_or_skip
from tests.e2e.mission_flights import Station, check_observed

pytestmark = pytest.mark.slow

SPEED = {"ardupilot": 5.0, "px4": 2.0}  # as test_firmware_conformance runs them


@pytest.mark.parametrize("kind", ["ardupilot", "px4"])
def test_real_firmware_flies_the_mission(kind: FirmwareKind) -> None:
    firmware_or_skip("arducopter" if kind == "ardupilot" else "px4-sih")
    speed = SPEED[kind]
    with FirmwareSitl(find_firmware(kind), speed=speed) as sitl:
        station = Station(sitl.url)
        if kind == "ardupilot":  # about 42 s of its time before its EKF uses GPS
            station.conn.mav.request_data_stream_send(station.system, 1, 0, 4, 1)
            ready = station.pump(90.0 / speed, lambda m: m.get_type() == "STATUSTEXT"
                                 and "is using GPS" in m.text)  # fmt: skip
        else:
            ready = station.pump(30.0 / speed, lambda m: m.get_type() == "SYS_STATUS" and (
                m.onboard_control_sensors_health & 0x10000000))  # fmt: skip
        assert ready is not None, f"{kind} never became ready: {station.seen.texts[-5:]}"
        station.pump(3.0 / speed)  # home and the GPS settle
        seen = station.fly_mission(kind, wall_s=60.0 / speed, after_wall_s=3.0 / speed)
        check_observed(kind, seen, station.start)
        station.conn.close()
        assert sitl.stop() == 0, sitl.log_tail()
