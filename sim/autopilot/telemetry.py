"""Telemetry messages, each a pure function of one :class:`Snapshot` of the autopilot.

:data:`STREAMS` maps each streamable message name to its id and builder; the scheduler
(:mod:`sim.autopilot.streams`) decides when each is sent. Units follow the MAVLink
definitions (mm, cm/s, centidegrees, mV, cA); angles are the vehicle's (radians, NED).
AUTOPILOT_VERSION is built here too, but only ever sent on request.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import NamedTuple

from gcs.mavlink.dialect import Message, mav
from sim.autopilot.firmware import Firmware
from sim.autopilot.geo import GeoOrigin, euler_to_quaternion, ned_to_geodetic
from sim.autopilot.guidance import Pose
from sim.autopilot.mission_flight import MissionStatus, mission_current
from sim.autopilot.modes import ModeSpec, base_mode
from sim.vehicle import VehicleState

__all__ = ["STREAMS", "Snapshot", "autopilot_version", "home_position"]

_U16_MAX, _I16_MAX = 65535, 32767
_RANGE_MIN_CM, _RANGE_MAX_CM = 10, 600  # downward ultrasound, as the AR.Drone's
_SENSORS = (
    mav.MAV_SYS_STATUS_SENSOR_3D_GYRO | mav.MAV_SYS_STATUS_SENSOR_3D_ACCEL
    | mav.MAV_SYS_STATUS_SENSOR_3D_MAG | mav.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
    | mav.MAV_SYS_STATUS_SENSOR_GPS | mav.MAV_SYS_STATUS_SENSOR_LASER_POSITION
    | mav.MAV_SYS_STATUS_SENSOR_ANGULAR_RATE_CONTROL
    | mav.MAV_SYS_STATUS_SENSOR_ATTITUDE_STABILIZATION | mav.MAV_SYS_STATUS_SENSOR_YAW_POSITION
    | mav.MAV_SYS_STATUS_SENSOR_Z_ALTITUDE_CONTROL
    | mav.MAV_SYS_STATUS_SENSOR_XY_POSITION_CONTROL | mav.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
    | mav.MAV_SYS_STATUS_SENSOR_BATTERY | mav.MAV_SYS_STATUS_AHRS
    | mav.MAV_SYS_STATUS_GEOFENCE  # no fence of its own, so never breached: healthy
)  # fmt: skip


class Snapshot(NamedTuple):
    """What telemetry reports at one instant."""

    time_s: float
    state: VehicleState
    firmware: Firmware
    mode: ModeSpec
    armed: bool
    landed_state: int
    critical: bool  # a failsafe is latched
    prearm_ok: bool
    home: Pose
    origin: GeoOrigin
    unix_time_at_boot_s: float
    surface_down_m: float  # NED down of the surface below the vehicle
    battery_capacity_mah: float
    weight_n: float
    system_id: int
    mission: MissionStatus

    @property
    def boot_ms(self) -> int:
        return round(self.time_s * 1000.0) & 0xFFFFFFFF

    @property
    def boot_us(self) -> int:
        return round(self.time_s * 1e6)

    def geodetic(self, north_m: float, east_m: float, down_m: float) -> tuple[int, int, int]:
        """(lat degE7, lon degE7, alt mm AMSL)."""
        lat, lon, alt = ned_to_geodetic(self.origin, north_m, east_m, down_m)
        return round(lat * 1e7), round(lon * 1e7), round(alt * 1000.0)


def _clip(value: float, low: int, high: int) -> int:
    return int(min(max(round(value), low), high))


def _heading_cdeg(yaw_rad: float) -> int:
    return round(math.degrees(yaw_rad) * 100.0) % 36000


def heartbeat(s: Snapshot) -> Message:
    if s.critical:
        status = mav.MAV_STATE_CRITICAL
    else:
        status = mav.MAV_STATE_ACTIVE if s.armed else mav.MAV_STATE_STANDBY
    return mav.MAVLink_heartbeat_message(
        mav.MAV_TYPE_QUADROTOR, s.firmware.autopilot_type, base_mode(s.mode, s.armed),
        s.mode.custom_mode, status, 3,
    )  # fmt: skip


def sys_status(s: Snapshot) -> Message:
    b = s.state.battery
    health = _SENSORS | (mav.MAV_SYS_STATUS_PREARM_CHECK if s.prearm_ok else 0)
    return mav.MAVLink_sys_status_message(
        _SENSORS, _SENSORS, health, 200, _clip(b.voltage_v * 1000.0, 0, _U16_MAX - 1),
        _clip(b.current_a * 100.0, 0, _I16_MAX), _clip(b.remaining_fraction * 100.0, 0, 100),
        0, 0, 0, 0, 0, 0, 0, 0, 0,
    )  # fmt: skip


def extended_sys_state(s: Snapshot) -> Message:
    return mav.MAVLink_extended_sys_state_message(mav.MAV_VTOL_STATE_UNDEFINED, s.landed_state)


def attitude(s: Snapshot) -> Message:
    v = s.state
    return mav.MAVLink_attitude_message(
        s.boot_ms, v.roll_rad, v.pitch_rad, v.yaw_rad,
        v.roll_rate_rad_s, v.pitch_rate_rad_s, v.yaw_rate_rad_s,
    )  # fmt: skip


def attitude_quaternion(s: Snapshot) -> Message:
    v = s.state
    q = euler_to_quaternion(v.roll_rad, v.pitch_rad, v.yaw_rad)
    return mav.MAVLink_attitude_quaternion_message(
        s.boot_ms, *q, v.roll_rate_rad_s, v.pitch_rate_rad_s, v.yaw_rate_rad_s, [0.0] * 4
    )


def local_position_ned(s: Snapshot) -> Message:
    v = s.state
    return mav.MAVLink_local_position_ned_message(
        s.boot_ms, v.north_m, v.east_m, v.down_m, v.v_north_m_s, v.v_east_m_s, v.v_down_m_s
    )


def global_position_int(s: Snapshot) -> Message:
    v = s.state
    lat, lon, alt = s.geodetic(v.north_m, v.east_m, v.down_m)
    relative_mm = round((s.home.down_m - v.down_m) * 1000.0)
    cm = [_clip(x * 100.0, -_I16_MAX, _I16_MAX) for x in v.velocity_ned]
    return mav.MAVLink_global_position_int_message(
        s.boot_ms, lat, lon, alt, relative_mm, *cm, _heading_cdeg(v.yaw_rad)
    )


def gps_raw_int(s: Snapshot) -> Message:
    v = s.state
    lat, lon, alt = s.geodetic(v.north_m, v.east_m, v.down_m)
    speed = v.horizontal_speed_m_s
    cog = _heading_cdeg(math.atan2(v.v_east_m_s, v.v_north_m_s)) if speed > 0.2 else _U16_MAX
    return mav.MAVLink_gps_raw_int_message(
        s.boot_us, mav.GPS_FIX_TYPE_3D_FIX, lat, lon, alt, 80, 120,
        _clip(speed * 100.0, 0, _U16_MAX - 1), cog, 12, alt, 500, 800, 200, 0, 0,
    )  # fmt: skip


def home_position(s: Snapshot) -> Message:
    h = s.home
    lat, lon, alt = s.geodetic(h.north_m, h.east_m, h.down_m)
    q = list(euler_to_quaternion(0.0, 0.0, h.yaw_rad))
    return mav.MAVLink_home_position_message(
        lat, lon, alt, h.north_m, h.east_m, h.down_m, q, 0.0, 0.0, 0.0, s.boot_us
    )


def battery_status(s: Snapshot) -> Message:
    b = s.state.battery
    used_mah = (1.0 - b.remaining_fraction) * s.battery_capacity_mah
    remaining = _clip(b.remaining_fraction * 100.0, 0, 100)
    charge = mav.MAV_BATTERY_CHARGE_STATE_OK
    if remaining < 5:
        charge = mav.MAV_BATTERY_CHARGE_STATE_CRITICAL
    elif remaining < 15:
        charge = mav.MAV_BATTERY_CHARGE_STATE_LOW
    cells = [_clip(b.voltage_v * 1000.0, 0, _U16_MAX - 1)] + [_U16_MAX] * 9
    return mav.MAVLink_battery_status_message(
        0, mav.MAV_BATTERY_FUNCTION_ALL, mav.MAV_BATTERY_TYPE_LIPO, _I16_MAX, cells,
        _clip(b.current_a * 100.0, 0, _I16_MAX), round(used_mah), -1, remaining, 0, charge,
        [0, 0, 0, 0], 0, 0,
    )  # fmt: skip


def distance_sensor(s: Snapshot) -> Message:
    v = s.state
    tilt = max(math.cos(v.roll_rad) * math.cos(v.pitch_rad), 0.1)
    range_cm = (s.surface_down_m - v.down_m) / tilt * 100.0
    current = _clip(range_cm, _RANGE_MIN_CM, _RANGE_MAX_CM)
    if range_cm > _RANGE_MAX_CM:
        current = _RANGE_MAX_CM + 1  # out of range: nothing below within reach
    return mav.MAVLink_distance_sensor_message(
        s.boot_ms, _RANGE_MIN_CM, _RANGE_MAX_CM, current, mav.MAV_DISTANCE_SENSOR_ULTRASOUND, 0,
        mav.MAV_SENSOR_ROTATION_PITCH_270, 255, 0.0, 0.0, [0.0] * 4, 0,
    )  # fmt: skip


def system_time(s: Snapshot) -> Message:
    unix_us = round((s.unix_time_at_boot_s + s.time_s) * 1e6)
    return mav.MAVLink_system_time_message(unix_us, s.boot_ms)


def vfr_hud(s: Snapshot) -> Message:
    v = s.state
    air = math.hypot(v.v_north_m_s - v.wind_north_m_s, v.v_east_m_s - v.wind_east_m_s)
    throttle = round(100.0 * _throttle(s))
    heading = _heading_cdeg(v.yaw_rad) // 100
    alt = s.origin.alt_m - v.down_m
    return mav.MAVLink_vfr_hud_message(
        air, v.horizontal_speed_m_s, heading, throttle, alt, -v.v_down_m_s
    )


def _throttle(s: Snapshot) -> float:
    """Collective thrust as a fraction of full (hover at about a half, as VFR_HUD says)."""
    v = s.state
    return min(max(0.5 * v.thrust_n / (s.weight_n * v.ground_effect), 0.0), 1.0)


def rc_channels(s: Snapshot) -> Message:
    """No RC receiver: no channels (unused ones are UINT16_MAX), RSSI unknown."""
    return mav.MAVLink_rc_channels_message(s.boot_ms, 0, *[_U16_MAX] * 18, 255)


def servo_output_raw(s: Snapshot) -> Message:
    """The four motors' PWM: 1000 µs stopped (disarmed), up to 2000 µs at full thrust."""
    pwm = 1000 + round(1000.0 * _throttle(s)) if s.armed else 1000
    return mav.MAVLink_servo_output_raw_message(s.boot_us & 0xFFFFFFFF, 0, *[pwm] * 4, *[0] * 12)


def nav_controller_output(s: Snapshot) -> Message:
    """Attitude and heading as the controller's demand (the bundled SITL tracks them
    closely); no waypoint: distance, altitude, airspeed and cross-track errors 0."""
    v = s.state
    heading = round(math.degrees(v.yaw_rad)) % 360
    return mav.MAVLink_nav_controller_output_message(
        math.degrees(v.roll_rad), math.degrees(v.pitch_rad), heading, heading, 0, 0.0, 0.0, 0.0
    )


_EARTH_FIELD_MGAUSS = (200.0, 0.0, 430.0)  # north, east, down: mid-latitude, no declination


def scaled_imu(s: Snapshot) -> Message:
    """Accelerometer (the thrust's specific force; mG), gyros (body rates; mrad/s) and
    magnetometer (the earth's field in the body frame; mGauss), from the true state."""
    v = s.state
    accel_z = -1000.0 * v.thrust_n / s.weight_n if not v.on_ground else -1000.0
    cr, sr = math.cos(v.roll_rad), math.sin(v.roll_rad)
    cp, sp = math.cos(v.pitch_rad), math.sin(v.pitch_rad)
    cy, sy = math.cos(v.yaw_rad), math.sin(v.yaw_rad)
    n, e, d = _EARTH_FIELD_MGAUSS
    x1, y1 = cy * n + sy * e, -sy * n + cy * e  # yaw
    x2, z2 = cp * x1 - sp * d, sp * x1 + cp * d  # pitch
    y3, z3 = cr * y1 + sr * z2, -sr * y1 + cr * z2  # roll
    ints = [_clip(x, -_I16_MAX, _I16_MAX) for x in (
        0.0, 0.0, accel_z, 1000.0 * v.roll_rate_rad_s, 1000.0 * v.pitch_rate_rad_s,
        1000.0 * v.yaw_rate_rad_s, x2, y3, z3,
    )]  # fmt: skip
    return mav.MAVLink_scaled_imu_message(s.boot_ms, *ints, 2500)


# ArduPilot's EKF_STATUS_REPORT flags once its EKF uses GPS (what ArduCopter SITL reports):
# attitude, velocities, relative and absolute horizontal and absolute vertical position,
# and the predicted positions; never constant-position mode (the bundled EKF is ready from
# boot)
_EKF_READY = (
    mav.EKF_ATTITUDE | mav.EKF_VELOCITY_HORIZ | mav.EKF_VELOCITY_VERT | mav.EKF_POS_HORIZ_REL
    | mav.EKF_POS_HORIZ_ABS | mav.EKF_POS_VERT_ABS | mav.EKF_PRED_POS_HORIZ_REL
    | mav.EKF_PRED_POS_HORIZ_ABS
)  # fmt: skip


def ekf_status_report(s: Snapshot) -> Message:
    """ArduPilot's EKF health: ready, with small variances (ratios of their limits)."""
    return mav.MAVLink_ekf_status_report_message(_EKF_READY, 0.05, 0.05, 0.05, 0.02, 0.0)


def autopilot_version(s: Snapshot) -> Message:
    fw = s.firmware
    uid = 0x4845_4C49_0000_0000 | s.system_id  # "HELI" + system id
    return mav.MAVLink_autopilot_version_message(
        fw.capabilities, fw.flight_sw_version, 0, 0, 0,
        [0] * 8, [0] * 8, [0] * 8, 0, 0, uid, [0] * 18,
    )  # fmt: skip


Builder = Callable[[Snapshot], Message]

STREAMS: dict[str, tuple[int, Builder]] = {
    "HEARTBEAT": (mav.MAVLINK_MSG_ID_HEARTBEAT, heartbeat),
    "SYS_STATUS": (mav.MAVLINK_MSG_ID_SYS_STATUS, sys_status),
    "EXTENDED_SYS_STATE": (mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE, extended_sys_state),
    "ATTITUDE": (mav.MAVLINK_MSG_ID_ATTITUDE, attitude),
    "ATTITUDE_QUATERNION": (mav.MAVLINK_MSG_ID_ATTITUDE_QUATERNION, attitude_quaternion),
    "LOCAL_POSITION_NED": (mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED, local_position_ned),
    "GLOBAL_POSITION_INT": (mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, global_position_int),
    "GPS_RAW_INT": (mav.MAVLINK_MSG_ID_GPS_RAW_INT, gps_raw_int),
    "HOME_POSITION": (mav.MAVLINK_MSG_ID_HOME_POSITION, home_position),
    "BATTERY_STATUS": (mav.MAVLINK_MSG_ID_BATTERY_STATUS, battery_status),
    "DISTANCE_SENSOR": (mav.MAVLINK_MSG_ID_DISTANCE_SENSOR, distance_sensor),
    "SYSTEM_TIME": (mav.MAVLINK_MSG_ID_SYSTEM_TIME, system_time),
    "VFR_HUD": (mav.MAVLINK_MSG_ID_VFR_HUD, vfr_hud),
    "EKF_STATUS_REPORT": (mav.MAVLINK_MSG_ID_EKF_STATUS_REPORT, ekf_status_report),
    "RC_CHANNELS": (mav.MAVLINK_MSG_ID_RC_CHANNELS, rc_channels),
    "SERVO_OUTPUT_RAW": (mav.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW, servo_output_raw),
    "NAV_CONTROLLER_OUTPUT": (mav.MAVLINK_MSG_ID_NAV_CONTROLLER_OUTPUT, nav_controller_output),
    "SCALED_IMU": (mav.MAVLINK_MSG_ID_SCALED_IMU, scaled_imu),
    "MISSION_CURRENT": (mav.MAVLINK_MSG_ID_MISSION_CURRENT, lambda s: mission_current(s.mission)),
}
"""Streamable telemetry: name -> (message id, builder)."""
