"""Readiness to arm as each firmware reports it (``TelemetryState.readiness``, pure):
ArduPilot's EKF_STATUS_REPORT flags for GUIDED's position, the SYS_STATUS pre-arm health
bit (PX4 sets it only in the health mask), and the pre-arm STATUSTEXTs that say why not."""

from __future__ import annotations

import pytest

from gcs.mavlink.codec import Codec
from gcs.mavlink.dialect import mav
from gcs.vehicle.state import TelemetryState

_CODEC = Codec(1, 1)
_PREARM = mav.MAV_SYS_STATUS_PREARM_CHECK
_EKF_USING_GPS = 0x33F  # what ArduCopter SITL reports once "EKF3 IMU0 is using GPS"
_EKF_NO_GPS = 0xA7  # before that: constant position mode, no absolute position


def _wire(msg: object) -> object:
    (parsed,) = Codec(245, 191).feed_datagram(_CODEC.encode(msg))
    return parsed


def _state(autopilot: int = mav.MAV_AUTOPILOT_ARDUPILOTMEGA) -> TelemetryState:
    s = TelemetryState(3.0)
    s.on_message(_wire(mav.MAVLink_heartbeat_message(2, autopilot, 1, 0, 3, 3)), 0.0)
    return s


def _sys_status(health: int, present: int = 0) -> object:
    return _wire(mav.MAVLink_sys_status_message(present, present, health, 0, 12000, 0, 100,
                                                0, 0, 0, 0, 0, 0, 0, 0, 0))  # fmt: skip


def _ekf(flags: int) -> object:
    return _wire(mav.MAVLink_ekf_status_report_message(flags, 0, 0, 0, 0, 0))


def _position() -> object:
    return _wire(mav.MAVLink_local_position_ned_message(1000, 0, 0, 0, 0, 0, 0))


def test_unknown_until_a_sys_status_and_a_position_arrive() -> None:
    s = _state()
    assert s.readiness(position=False, prearm=True) == "no SYS_STATUS yet: pre-arm state unknown"
    assert s.readiness(position=True, prearm=False) == "no position yet (no LOCAL_POSITION_NED)"
    s.on_message(_position(), 1.0)  # an autopilot without EKF reports (the bundled SITL)
    assert s.readiness(position=True, prearm=False) is None


def test_px4_reports_prearm_only_in_the_health_mask() -> None:
    s = _state(mav.MAV_AUTOPILOT_PX4)
    s.on_message(_position(), 1.0)
    s.on_message(_sys_status(health=0, present=0), 1.0)
    assert s.readiness(position=True, prearm=True) == "pre-arm checks failing (SYS_STATUS)"
    s.on_message(_sys_status(health=_PREARM, present=0), 2.0)
    assert s.readiness(position=True, prearm=True) is None


def test_ardupilot_needs_the_ekf_position_for_guided() -> None:
    s = _state()
    s.on_message(_sys_status(health=_PREARM, present=_PREARM), 1.0)  # healthy in STABILIZE
    s.on_message(_ekf(_EKF_NO_GPS), 1.0)
    why = s.readiness(position=True, prearm=True)
    assert why is not None and "EKF has no position" in why and "0xa7" in why
    assert s.readiness(position=False, prearm=True) is None
    s.on_message(_ekf(_EKF_USING_GPS), 2.0)
    assert s.readiness(position=True, prearm=True) is None


def test_prearm_texts_are_the_recent_distinct_reasons() -> None:
    s = _state()
    for t, text in (
        (1.0, "PreArm: Compass not calibrated"),
        (2.0, "Arming motors"),
        (3.0, "PreArm: Compass not calibrated"),
        (4.0, "Preflight Fail: baro"),
    ):
        s.on_message(_wire(mav.MAVLink_statustext_message(3, text.encode())), t)  # fmt: skip
    assert s.prearm_failures(5.0) == ["PreArm: Compass not calibrated", "Preflight Fail: baro"]
    assert s.prearm_failures(13.5) == ["Preflight Fail: baro"]  # older ones have lapsed


@pytest.mark.parametrize(
    ("text", "failsafe"),
    [
        ("GCS Failsafe", True),  # ArduPilot
        ("Radio Failsafe - Disarming", True),
        ("Failsafe activated", True),  # PX4
        ("Connection to ground station lost", True),
        ("Offboard control lost", True),
        ("PrecLand: Target Lost", False),  # ArduPilot's precision landing, informational
        ("PrecLand: Target Found", False),
        ("EKF3 IMU0 is using GPS", False),
        ("Land complete", False),
    ],
)
def test_which_statustexts_read_as_a_failsafe(text: str, failsafe: bool) -> None:
    from gcs.vehicle.port import EventKind

    s = _state()
    msg = _wire(mav.MAVLink_statustext_message(mav.MAV_SEVERITY_WARNING, text.encode()))
    kinds = {e.kind for e in s.on_message(msg, 1.0)}
    assert EventKind.STATUSTEXT in kinds
    assert (EventKind.FAILSAFE in kinds) is failsafe
