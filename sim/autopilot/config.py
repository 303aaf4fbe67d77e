"""Configuration of the autopilot personality (one frozen dataclass, validated on creation).

Everything that a real autopilot keeps in *parameters* (take-off altitude, timeouts, speed
limits) lives in the personality's parameter table instead (:mod:`sim.autopilot.params`),
under the firmware's own names, so MAVLink clients can read and set it; ``param_overrides``
sets some of them at boot. What stays here is what a real autopilot fixes in its build or
its environment: ids, the geodetic origin, rates, and the SITL's own detection thresholds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from sim.autopilot.errors import AutopilotConfigError

__all__ = ["DEFAULT_STREAM_RATES_HZ", "AutopilotConfig"]

DEFAULT_STREAM_RATES_HZ: tuple[tuple[str, float], ...] = (
    ("HEARTBEAT", 1.0),
    ("SYS_STATUS", 2.0),
    ("EXTENDED_SYS_STATE", 2.0),
    ("ATTITUDE", 50.0),
    ("ATTITUDE_QUATERNION", 10.0),
    ("LOCAL_POSITION_NED", 30.0),
    ("GLOBAL_POSITION_INT", 10.0),
    ("GPS_RAW_INT", 5.0),
    ("HOME_POSITION", 0.5),
    ("BATTERY_STATUS", 1.0),
    ("DISTANCE_SENSOR", 10.0),
    ("SYSTEM_TIME", 1.0),
    ("VFR_HUD", 4.0),
    ("EKF_STATUS_REPORT", 2.0),  # ArduPilot only (a firmware's missing_streams stay off)
    ("RC_CHANNELS", 2.0),
    ("SERVO_OUTPUT_RAW", 2.0),
    ("NAV_CONTROLLER_OUTPUT", 2.0),
    ("SCALED_IMU", 2.0),
    ("MISSION_CURRENT", 1.0),  # and at once when the current item changes
)
"""Default telemetry rates by message name (0 = off until SET_MESSAGE_INTERVAL)."""


def _positive(name: str, value: float, hint: str = "") -> None:
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0.0):
        raise AutopilotConfigError(f"{name} must be a positive finite number, got {value}{hint}")


@dataclass(frozen=True)
class AutopilotConfig:
    """Identity, geodetic origin, rates and detection thresholds of the autopilot.

    The local NED frame of the vehicle model is anchored at the geodetic origin
    (``origin_*``: the floor under the model's NED origin; PX4 SITL's default location).
    """

    system_id: int = 1
    component_id: int = 1  # MAVSDK only looks for an autopilot on component 1
    control_rate_hz: float = 50.0  # autopilot loop and telemetry tick
    origin_lat_deg: float = 47.397742
    origin_lon_deg: float = 8.545594
    origin_alt_m: float = 488.0  # AMSL of the floor
    unix_time_at_boot_s: float = 1_700_000_000.0  # SYSTEM_TIME is boot time plus this
    stream_rates_hz: tuple[tuple[str, float], ...] = DEFAULT_STREAM_RATES_HZ
    initial_mode: str | None = None  # None: the personality's boot mode
    param_overrides: tuple[tuple[str, float], ...] = ()
    land_detect_s: float = 1.0  # on the ground this long = landed
    offboard_stream_min_s: float = 1.0  # PX4: setpoints streamed this long before OFFBOARD
    offboard_stream_max_gap_s: float = 0.5  # ... with no gap longer than this (>= 2 Hz)
    manual_timeout_s: float = 0.5  # MANUAL_CONTROL silence longer than this = sticks centred
    manual_deadzone: float = 0.05  # stick fraction treated as centred
    statustext_repeat_s: float = 1.0  # the same STATUSTEXT at most once per this
    takeoff_acceptance_m: float = 0.1
    waypoint_acceptance_m: float = 0.3
    setpoint_max_speed_m_s: float = 50.0  # beyond this a setpoint is rejected, not clamped
    setpoint_max_yaw_rate_rad_s: float = 20.0
    setpoint_max_distance_m: float = 10_000.0
    min_arm_battery_fraction: float = 0.1

    def __post_init__(self) -> None:
        for name in ("system_id", "component_id"):
            value = getattr(self, name)
            if not (isinstance(value, int) and 1 <= value <= 255):
                raise AutopilotConfigError(f"{name} must be an integer in 1..255, got {value}")
        self._check_origin()
        _positive("control_rate_hz", self.control_rate_hz, " (50 is the default)")
        for name in (
            "land_detect_s", "offboard_stream_min_s", "offboard_stream_max_gap_s",
            "manual_timeout_s", "statustext_repeat_s", "takeoff_acceptance_m",
            "waypoint_acceptance_m", "setpoint_max_speed_m_s", "setpoint_max_yaw_rate_rad_s",
            "setpoint_max_distance_m",
        ):  # fmt: skip
            _positive(name, getattr(self, name))
        if not 0.0 <= self.manual_deadzone < 0.5:
            raise AutopilotConfigError(
                f"manual_deadzone must be in [0, 0.5), got {self.manual_deadzone}"
            )
        if not 0.0 <= self.min_arm_battery_fraction < 1.0:
            raise AutopilotConfigError(
                f"min_arm_battery_fraction must be in [0, 1), got {self.min_arm_battery_fraction}"
            )
        self._check_pairs("stream_rates_hz", self.stream_rates_hz, minimum=0.0)
        self._check_pairs("param_overrides", self.param_overrides, minimum=-math.inf)

    def _check_origin(self) -> None:
        lat, lon, alt = self.origin_lat_deg, self.origin_lon_deg, self.origin_alt_m
        if not (math.isfinite(lat) and -85.0 <= lat <= 85.0):
            raise AutopilotConfigError(f"origin_lat_deg must be in [-85, 85], got {lat}")
        if not (math.isfinite(lon) and -180.0 <= lon <= 180.0):
            raise AutopilotConfigError(f"origin_lon_deg must be in [-180, 180], got {lon}")
        if not (math.isfinite(alt) and -500.0 <= alt <= 9000.0):
            raise AutopilotConfigError(f"origin_alt_m must be in [-500, 9000] m AMSL, got {alt}")
        if not (math.isfinite(self.unix_time_at_boot_s) and self.unix_time_at_boot_s >= 0.0):
            raise AutopilotConfigError("unix_time_at_boot_s must be a finite time >= 0")

    @staticmethod
    def _check_pairs(name: str, pairs: object, minimum: float) -> None:
        if not isinstance(pairs, tuple):
            raise AutopilotConfigError(f"{name} must be a tuple of (name, value) pairs")
        for pair in pairs:
            ok = isinstance(pair, tuple) and len(pair) == 2 and isinstance(pair[0], str)
            if not ok or not isinstance(pair[1], int | float):
                raise AutopilotConfigError(f"{name} entries must be (str, number), got {pair!r}")
            if not (math.isfinite(pair[1]) and pair[1] >= minimum):
                raise AutopilotConfigError(f"{name}: {pair[0]} must be finite and >= {minimum}")

    @property
    def control_dt_s(self) -> float:
        return 1.0 / self.control_rate_hz
