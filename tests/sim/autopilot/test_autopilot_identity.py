"""What a client sees first: HEARTBEAT, custom_mode encodings, AUTOPILOT_VERSION, SYS_STATUS."""

from __future__ import annotations

import itertools

import pytest
from autopilot_harness import ARDUPILOT_MODES, PX4_MODES, Gcs, command_long, velocity_ned

from sim.autopilot import mav, px4_custom_mode
from sim.autopilot.firmware import Personality


def test_px4_heartbeat_comes_from_component_1_as_a_px4_quadrotor() -> None:
    gcs = Gcs("px4")
    gcs.run(3.0)
    beats = gcs.of_type("HEARTBEAT")
    assert {(b.get_srcSystem(), b.get_srcComponent()) for b in beats} == {(1, 1)}
    hb = beats[-1]
    assert hb.type == mav.MAV_TYPE_QUADROTOR
    assert hb.autopilot == mav.MAV_AUTOPILOT_PX4
    assert hb.base_mode & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.custom_mode == (4 << 16) | (3 << 24)  # boots in AUTO.LOITER (Hold)
    assert hb.system_status == mav.MAV_STATE_STANDBY
    assert hb.mavlink_version == 3


def test_ardupilot_heartbeat_is_an_ardupilotmega_quadrotor_in_stabilize() -> None:
    gcs = Gcs("ardupilot")
    gcs.run(1.0)
    hb = gcs.heartbeat()
    assert (hb.get_srcSystem(), hb.get_srcComponent()) == (1, 1)
    assert hb.type == mav.MAV_TYPE_QUADROTOR
    assert hb.autopilot == mav.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert hb.custom_mode == mav.COPTER_MODE_STABILIZE


def test_heartbeat_is_1_hz_and_is_sent_without_being_asked() -> None:
    gcs = Gcs("px4")
    gcs.run(10.0)
    times = [t for t, m in gcs.received if m.get_type() == "HEARTBEAT"]
    assert len(times) == 10
    assert all(b - a == pytest.approx(1.0) for a, b in itertools.pairwise(times))


@pytest.mark.parametrize("name", sorted(PX4_MODES))
def test_px4_custom_mode_puts_main_mode_in_bits_16_23_and_sub_mode_in_24_31(name: str) -> None:
    gcs = Gcs("px4")
    if name == "OFFBOARD":
        gcs.stream = velocity_ned(0.0)
        gcs.run(1.2)
    if name == "AUTO.MISSION":
        gcs.upload_waypoint()
    ack = gcs.set_mode(name)
    assert ack.result == mav.MAV_RESULT_ACCEPTED
    gcs.run(1.1)
    main, sub = PX4_MODES[name]
    assert gcs.heartbeat().custom_mode == px4_custom_mode(main, sub) == (main << 16) | (sub << 24)
    assert gcs.ap.mode == name


@pytest.mark.parametrize("name", sorted(ARDUPILOT_MODES))
def test_ardupilot_custom_mode_is_the_copter_mode_number(name: str) -> None:
    gcs = Gcs("ardupilot")
    if name == "AUTO":
        gcs.upload_waypoint()
    assert gcs.set_mode(name).result == mav.MAV_RESULT_ACCEPTED
    gcs.run(1.1)
    assert gcs.heartbeat().custom_mode == ARDUPILOT_MODES[name]
    assert gcs.ap.mode == name


def test_armed_heartbeat_has_safety_armed_and_active(personality: Personality) -> None:
    gcs = Gcs(personality)
    if personality == "ardupilot":
        gcs.set_mode("GUIDED")
    assert gcs.arm().result == mav.MAV_RESULT_ACCEPTED
    gcs.run(1.1)
    hb = gcs.heartbeat()
    assert hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.base_mode & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert hb.system_status == mav.MAV_STATE_ACTIVE


@pytest.mark.parametrize(
    ("personality", "encoding"),
    [
        ("px4", mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE),
        ("ardupilot", mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST),
    ],
)
def test_autopilot_version_capabilities(personality: Personality, encoding: int) -> None:
    gcs = Gcs(personality)
    request = command_long(mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    replies = gcs.exchange(request)
    acks = gcs.of_type("COMMAND_ACK", replies)
    assert [a.result for a in acks] == [mav.MAV_RESULT_ACCEPTED]
    assert acks[0].target_system == 255 and acks[0].target_component == 190
    (version,) = gcs.of_type("AUTOPILOT_VERSION", replies)
    assert version.get_srcComponent() == 1
    caps = version.capabilities
    for bit in (
        mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2,
        mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT,
        mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED,
        encoding,
    ):
        assert caps & bit, f"capability bit {bit} missing"
    assert not caps & mav.MAV_PROTOCOL_CAPABILITY_FTP  # not implemented, not claimed
    assert caps & mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT  # the mission protocol, flown in AUTO
    assert version.flight_sw_version != 0 and version.uid != 0


def test_sys_status_reports_healthy_gps_and_prearm(personality: Personality) -> None:
    gcs = Gcs(personality)
    gcs.run(1.0)
    status = gcs.last("SYS_STATUS")
    for bit in (
        mav.MAV_SYS_STATUS_SENSOR_3D_GYRO,
        mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL,
        mav.MAV_SYS_STATUS_SENSOR_3D_MAG,
        mav.MAV_SYS_STATUS_SENSOR_GPS,
    ):
        assert status.onboard_control_sensors_present & bit
        assert status.onboard_control_sensors_enabled & bit
        assert status.onboard_control_sensors_health & bit
    armable = bool(status.onboard_control_sensors_health & mav.MAV_SYS_STATUS_PREARM_CHECK)
    assert armable == gcs.ap.flight.mode.armable
    assert status.battery_remaining == 100
    assert 12000 < status.voltage_battery < 12700


def test_sys_status_prearm_bit_clears_in_a_mode_that_cannot_arm() -> None:
    gcs = Gcs("ardupilot")
    gcs.set_mode("LAND")
    gcs.run(1.0)
    health = gcs.last("SYS_STATUS").onboard_control_sensors_health
    assert not health & mav.MAV_SYS_STATUS_PREARM_CHECK
    gcs.set_mode("GUIDED")
    gcs.run(1.0)
    assert gcs.last("SYS_STATUS").onboard_control_sensors_health & mav.MAV_SYS_STATUS_PREARM_CHECK
