"""Telemetry content and rates; SET_MESSAGE_INTERVAL, REQUEST_MESSAGE, PING, TIMESYNC."""

from __future__ import annotations

import math

import pytest
from autopilot_harness import Gcs, command_long, velocity_ned

from sim.autopilot import AutopilotConfig, mav
from sim.autopilot.firmware import Personality
from sim.autopilot.geo import GeoOrigin, ned_to_geodetic

ORIGIN = GeoOrigin(47.397742, 8.545594, 488.0)


def count(gcs: Gcs, name: str, since: float) -> int:
    return sum(1 for t, m in gcs.received if t > since and m.get_type() == name)


def test_default_rates(personality: Personality) -> None:
    gcs = Gcs(personality)
    gcs.run(10.0)
    expected = {
        "HEARTBEAT": 1, "SYS_STATUS": 2, "ATTITUDE": 50, "ATTITUDE_QUATERNION": 10,
        "LOCAL_POSITION_NED": 30, "GLOBAL_POSITION_INT": 10, "GPS_RAW_INT": 5,
        "BATTERY_STATUS": 1, "DISTANCE_SENSOR": 10, "SYSTEM_TIME": 1, "VFR_HUD": 4,
    }  # fmt: skip
    for name, rate in expected.items():
        assert count(gcs, name, 0.0) == pytest.approx(rate * 10, abs=1), name
    assert count(gcs, "EXTENDED_SYS_STATE", 0.0) >= 20
    assert count(gcs, "HOME_POSITION", 0.0) >= 5


def test_only_ardupilot_reports_its_ekf_and_it_is_ready() -> None:
    """EKF_STATUS_REPORT is ArduPilot's (its dialect): the bundled ArduPilot streams it
    with the flags ArduCopter reports once its EKF uses GPS; the bundled PX4 has none and
    refuses to stream or send it, as PX4 does."""
    ardupilot = Gcs("ardupilot")
    ardupilot.run(5.0)
    reports = [m for _, m in ardupilot.received if m.get_type() == "EKF_STATUS_REPORT"]
    assert len(reports) == pytest.approx(10, abs=1)
    assert {m.flags for m in reports} == {0x33F}
    px4 = Gcs("px4")
    px4.run(5.0)
    assert count(px4, "EKF_STATUS_REPORT", 0.0) == 0
    ekf = mav.MAVLINK_MSG_ID_EKF_STATUS_REPORT
    assert px4.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, ekf, 1e5).result == mav.MAV_RESULT_DENIED
    assert px4.command(mav.MAV_CMD_REQUEST_MESSAGE, ekf).result == mav.MAV_RESULT_DENIED
    px4.run(1.0)
    assert count(px4, "EKF_STATUS_REPORT", 0.0) == 0


def test_set_message_interval_changes_disables_and_restores_a_rate() -> None:
    gcs = Gcs("px4")
    set_interval = mav.MAV_CMD_SET_MESSAGE_INTERVAL
    attitude = mav.MAVLINK_MSG_ID_ATTITUDE
    assert gcs.command(set_interval, attitude, 100_000).result == mav.MAV_RESULT_ACCEPTED
    start = gcs.t
    gcs.run(4.0)
    assert count(gcs, "ATTITUDE", start) == pytest.approx(40, abs=1)
    (reply,) = gcs.of_type("MESSAGE_INTERVAL", gcs.exchange(command_long(510, attitude)))
    assert (reply.message_id, reply.interval_us) == (attitude, 100_000)

    assert gcs.command(set_interval, attitude, -1).result == mav.MAV_RESULT_ACCEPTED
    start = gcs.t
    gcs.run(2.0)
    assert count(gcs, "ATTITUDE", start) == 0
    (reply,) = gcs.of_type("MESSAGE_INTERVAL", gcs.exchange(command_long(510, attitude)))
    assert reply.interval_us == -1

    assert gcs.command(set_interval, attitude, 0).result == mav.MAV_RESULT_ACCEPTED
    start = gcs.t
    gcs.run(2.0)
    assert count(gcs, "ATTITUDE", start) == pytest.approx(100, abs=1)


def test_set_message_interval_can_raise_a_rate_up_to_the_tick() -> None:
    gcs = Gcs("ardupilot")
    position = mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT
    gcs.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, position, 1000)  # 1 kHz asked
    start = gcs.t
    gcs.run(2.0)
    assert count(gcs, "GLOBAL_POSITION_INT", start) == pytest.approx(100, abs=1)  # 50 Hz


def test_set_message_interval_for_a_message_not_streamed_is_denied() -> None:
    gcs = Gcs("px4")
    ack = gcs.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_HIL_STATE, 1e5)
    assert ack.result == mav.MAV_RESULT_DENIED
    ack = gcs.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, math.nan, 1e5)
    assert ack.result == mav.MAV_RESULT_DENIED
    ack = gcs.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, mav.MAVLINK_MSG_ID_ATTITUDE, -5)
    assert ack.result == mav.MAV_RESULT_DENIED


def test_stream_rates_are_configurable() -> None:
    config = AutopilotConfig(stream_rates_hz=(("HEARTBEAT", 2.0), ("ATTITUDE", 0.0)))
    gcs = Gcs("px4", config)
    gcs.run(5.0)
    assert count(gcs, "HEARTBEAT", 0.0) == 10
    assert count(gcs, "ATTITUDE", 0.0) == 0
    assert count(gcs, "VFR_HUD", 0.0) == 0  # not listed: off


@pytest.mark.parametrize(
    ("msg_id", "name"),
    [
        (mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION, "AUTOPILOT_VERSION"),
        (mav.MAVLINK_MSG_ID_HOME_POSITION, "HOME_POSITION"),
        (mav.MAVLINK_MSG_ID_BATTERY_STATUS, "BATTERY_STATUS"),
        (mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, "EXTENDED_SYS_STATE"),
    ],
)
def test_request_message_answers_with_ack_then_the_message(msg_id: int, name: str) -> None:
    gcs = Gcs("ardupilot")
    replies = gcs.exchange(command_long(mav.MAV_CMD_REQUEST_MESSAGE, msg_id))
    kinds = [m.get_type() for m in replies if m.get_type() in ("COMMAND_ACK", name)]
    assert kinds == ["COMMAND_ACK", name]
    assert replies[kinds.index("COMMAND_ACK")].result == mav.MAV_RESULT_ACCEPTED


def test_request_message_for_something_unavailable_is_denied() -> None:
    gcs = Gcs("px4")
    ack = gcs.command(mav.MAV_CMD_REQUEST_MESSAGE, 397)  # COMPONENT_METADATA
    assert ack.result == mav.MAV_RESULT_DENIED


def test_request_autopilot_capabilities() -> None:
    gcs = Gcs("px4")
    replies = gcs.exchange(command_long(mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1))
    assert gcs.of_type("AUTOPILOT_VERSION", replies)


def test_ping_is_echoed_to_the_sender() -> None:
    gcs = Gcs("px4")
    (pong,) = gcs.of_type("PING", gcs.exchange(mav.MAVLink_ping_message(123456, 42, 0, 0)))
    assert (pong.time_usec, pong.seq) == (123456, 42)
    assert (pong.target_system, pong.target_component) == (255, 190)
    assert not gcs.of_type("PING", gcs.exchange(mav.MAVLink_ping_message(1, 43, 1, 1)))


def test_timesync_request_is_answered_with_the_autopilot_clock() -> None:
    gcs = Gcs("ardupilot")
    gcs.run(2.0)
    (reply,) = gcs.of_type("TIMESYNC", gcs.exchange(mav.MAVLink_timesync_message(0, 777)))
    assert reply.ts1 == 777
    assert reply.tc1 == pytest.approx(2.0e9, abs=1e6)
    assert not gcs.of_type("TIMESYNC", gcs.exchange(mav.MAVLink_timesync_message(5, 777)))


def test_position_telemetry_is_consistent_with_the_true_state(personality: Personality) -> None:
    gcs = Gcs(personality)
    gcs.take_off(2.0)
    gcs.start_external()
    gcs.stream = velocity_ned(0.8, -0.6)
    gcs.run(3.0)
    s = gcs.ap.state
    local = gcs.last("LOCAL_POSITION_NED")
    assert (local.x, local.y, local.z) == pytest.approx((s.north_m, s.east_m, s.down_m), abs=0.05)
    assert (local.vx, local.vy) == pytest.approx((0.8, -0.6), abs=0.05)
    glob = gcs.last("GLOBAL_POSITION_INT")
    lat, lon, alt = ned_to_geodetic(ORIGIN, local.x, local.y, local.z)
    assert glob.lat == pytest.approx(lat * 1e7, abs=10)  # about 1 mm per unit
    assert glob.lon == pytest.approx(lon * 1e7, abs=10)
    assert glob.alt == pytest.approx(alt * 1000.0, abs=50)
    assert glob.relative_alt == pytest.approx(-local.z * 1000.0, abs=50)  # home is the floor
    assert (glob.vx, glob.vy) == pytest.approx((80, -60), abs=5)
    gps = gcs.last("GPS_RAW_INT")
    assert gps.fix_type == mav.GPS_FIX_TYPE_3D_FIX and gps.satellites_visible >= 6
    assert gps.vel == pytest.approx(100, abs=5)
    assert gps.cog == pytest.approx((math.degrees(math.atan2(-0.6, 0.8)) % 360) * 100, abs=100)
    att = gcs.last("ATTITUDE")
    assert att.pitch < 0.0 and att.roll < 0.0  # north and west: nose down, left side down
    quat = gcs.last("ATTITUDE_QUATERNION")
    assert math.hypot(quat.q1, quat.q2, quat.q3, quat.q4) == pytest.approx(1.0)
    rng = gcs.last("DISTANCE_SENSOR")
    assert rng.orientation == mav.MAV_SENSOR_ROTATION_PITCH_270
    assert rng.current_distance == pytest.approx(-s.down_m * 100, abs=3)
    home = gcs.last("HOME_POSITION")
    assert (home.latitude, home.longitude, home.altitude) == (
        round(ORIGIN.lat_deg * 1e7), round(ORIGIN.lon_deg * 1e7), 488_000,
    )  # fmt: skip
    hud = gcs.last("VFR_HUD")
    assert hud.groundspeed == pytest.approx(1.0, abs=0.05)
    assert hud.alt == pytest.approx(488.0 + 2.0, abs=0.1)


def test_time_stamps_follow_simulated_time() -> None:
    gcs = Gcs("px4")
    gcs.run(3.0)
    for t, m in gcs.received:
        if m.get_type() == "ATTITUDE":
            assert m.time_boot_ms == round(t * 1000)
    sys_time = gcs.last("SYSTEM_TIME")
    assert sys_time.time_unix_usec == round((1_700_000_000 + sys_time.time_boot_ms / 1000) * 1e6)


def test_battery_drains_in_flight() -> None:
    gcs = Gcs("ardupilot")
    gcs.take_off(1.5)
    gcs.run(30.0)
    battery = gcs.last("BATTERY_STATUS")
    assert 90 <= battery.battery_remaining < 100
    assert battery.current_consumed > 0
    assert battery.voltages[0] == pytest.approx(gcs.ap.state.battery.voltage_v * 1000, abs=2)
    assert battery.current_battery > 300  # more than 3 A hovering


def test_sys_status_says_the_fence_is_healthy(personality: Personality) -> None:
    """A client that reads the geofence bit (MAVProxy's "fence breach" on connect) finds
    the fence present, enabled and healthy: the bundled SITL has none to breach."""
    gcs = Gcs(personality)
    gcs.run(1.0)
    status = [m for _, m in gcs.received if m.get_type() == "SYS_STATUS"][-1]
    fence = mav.MAV_SYS_STATUS_GEOFENCE
    present, enabled = (
        status.onboard_control_sensors_present,
        status.onboard_control_sensors_enabled,
    )
    assert present & fence and enabled & fence and status.onboard_control_sensors_health & fence


def test_imu_servos_rc_and_nav_output_follow_the_state(personality: Personality) -> None:
    """What ground stations draw besides position: an IMU that reads 1 g and the heading's
    magnetic field, motors at about mid PWM in a hover and stopped when disarmed, no RC
    receiver, the controller's attitude."""
    gcs = Gcs(personality)
    gcs.run(1.0)
    servo = gcs.of_type("SERVO_OUTPUT_RAW")[-1]
    assert servo.servo1_raw == servo.servo4_raw == 1000  # disarmed
    rc = gcs.of_type("RC_CHANNELS")[-1]
    assert rc.chancount == 0 and rc.chan1_raw == 65535
    gcs.take_off(1.5)
    gcs.run(3.0)
    imu = gcs.of_type("SCALED_IMU")[-1]
    assert imu.zacc == pytest.approx(-1000, abs=80)  # hovering: 1 g of thrust
    yaw = gcs.ap.state.yaw_rad
    assert math.atan2(-imu.ymag, imu.xmag) == pytest.approx(yaw, abs=0.05)
    servo = gcs.of_type("SERVO_OUTPUT_RAW")[-1]
    assert 1400 <= servo.servo1_raw <= 1600
    nav = gcs.of_type("NAV_CONTROLLER_OUTPUT")[-1]
    assert nav.nav_bearing == round(math.degrees(yaw)) % 360 and abs(nav.nav_roll) < 5
