"""The PX4-like personality (PX4 v1.14 multicopter).

- HEARTBEAT ``autopilot`` MAV_AUTOPILOT_PX4 (12); ``custom_mode`` carries the main mode in
  bits 16–23 and the sub mode in bits 24–31 (``px4_custom_mode``).
- Modes: MANUAL 1, ALTCTL 2, POSCTL 3, AUTO 4 (sub TAKEOFF 2, LOITER 3, RTL 5, LAND 6,
  PRECLAND 9), OFFBOARD 6, STABILIZED 7. AUTO.PRECLAND descends over the newest
  LANDING_TARGET (LOCAL_NED position) while it is younger than PLD_BTOUT, first flying
  over it at its height until within PLD_HACC_RAD (PX4's horizontal approach), else where
  it is, as AUTO.LAND (real PX4 would first climb and search for it). Boots in AUTO.LOITER
  ("Hold"), as PX4 SITL does without RC.
- Take-off (MAV_CMD_NAV_TAKEOFF): switches to AUTO.TAKEOFF whether armed or not; the
  target is COMMAND_LONG param7 as AMSL, or MIS_TAKEOFF_ALT above the vehicle when it is
  NaN or lower; when reached, AUTO.LOITER.
- Offboard: OFFBOARD needs the setpoint stream first; after COM_OF_LOSS_T without setpoints
  the vehicle holds (AUTO.LOITER) for COM_FAIL_ACT_T, then runs COM_OBL_RC_ACT (here
  default 4, land: with no RC the real firmware ends up landing or returning too).
- Auto-disarm: COM_DISARM_LAND after landing, COM_DISARM_PRFLT if it never took off.
- Integer parameters use bytewise encoding.
"""

from __future__ import annotations

import math
from types import MappingProxyType
from typing import ClassVar

from gcs.mavlink.dialect import mav
from sim.autopilot.firmware import AltitudeFrame, Firmware, ManualLimits, SpeedLimits
from sim.autopilot.firmware_params import PX4_SERVED
from sim.autopilot.modes import Behaviour, ModeSpec
from sim.autopilot.params import ParamSpec, ParamStore, served_specs

__all__ = ["POSITION_GAIN_PER_S", "Px4", "px4_custom_mode"]

POSITION_GAIN_PER_S = 0.95  # MPC_XY_P's default: LAND, RTL, flights to a point (not holds)

_F, _I = mav.MAV_PARAM_TYPE_REAL32, mav.MAV_PARAM_TYPE_INT32


def px4_custom_mode(main_mode: int, sub_mode: int = 0) -> int:
    """HEARTBEAT ``custom_mode`` of a PX4 main / sub mode."""
    return (main_mode & 0xFF) << 16 | (sub_mode & 0xFF) << 24


_MODES = (
    ModeSpec("MANUAL", px4_custom_mode(1), Behaviour.MANUAL, armable=True),
    ModeSpec("ALTCTL", px4_custom_mode(2), Behaviour.MANUAL, armable=True),
    ModeSpec("POSCTL", px4_custom_mode(3), Behaviour.MANUAL, armable=True),
    ModeSpec("AUTO.TAKEOFF", px4_custom_mode(4, 2), Behaviour.TAKEOFF, armable=True),
    ModeSpec("AUTO.LOITER", px4_custom_mode(4, 3), Behaviour.HOLD, armable=True),
    ModeSpec("AUTO.MISSION", px4_custom_mode(4, 4), Behaviour.MISSION, armable=True),
    ModeSpec("AUTO.RTL", px4_custom_mode(4, 5), Behaviour.RTL, armable=False),
    ModeSpec("AUTO.LAND", px4_custom_mode(4, 6), Behaviour.LAND, armable=False),
    ModeSpec("AUTO.PRECLAND", px4_custom_mode(4, 9), Behaviour.LAND, armable=False),
    ModeSpec("OFFBOARD", px4_custom_mode(6), Behaviour.EXTERNAL, armable=True),
    ModeSpec("STABILIZED", px4_custom_mode(7), Behaviour.MANUAL, armable=True),
)

_PARAMS = (
    ParamSpec("MIS_TAKEOFF_ALT", 2.5, _F, 0.0, 80.0, "take-off altitude above the vehicle, m"),
    ParamSpec("COM_OF_LOSS_T", 1.0, _F, 0.0, 60.0, "offboard setpoint loss timeout, s"),
    ParamSpec("COM_OBL_RC_ACT", 4, _I, 0, 7, "offboard loss action: 3 RTL, 4 land, 5 hold"),
    ParamSpec("COM_FAIL_ACT_T", 5.0, _F, 0.0, 25.0, "hold this long before a failsafe action"),
    ParamSpec("COM_DISARM_LAND", 2.0, _F, -1.0, 20.0, "disarm after landing, s (<= 0 off)"),
    ParamSpec("COM_DISARM_PRFLT", 10.0, _F, -1.0, 20.0, "disarm if no take-off, s (<= 0 off)"),
    ParamSpec("MPC_XY_VEL_MAX", 12.0, _F, 0.0, 20.0, "max horizontal velocity, m/s"),
    ParamSpec("MPC_XY_CRUISE", 5.0, _F, 3.0, 20.0, "horizontal speed in auto modes, m/s"),
    ParamSpec("MPC_Z_VEL_MAX_UP", 3.0, _F, 0.5, 8.0, "max climb rate, m/s"),
    ParamSpec("MPC_Z_VEL_MAX_DN", 1.5, _F, 0.5, 4.0, "max descent rate, m/s"),
    ParamSpec("MPC_TKO_SPEED", 1.5, _F, 1.0, 5.0, "take-off climb rate, m/s"),
    ParamSpec("MPC_LAND_SPEED", 0.7, _F, 0.6, 10.0, "landing descent rate, m/s"),
    ParamSpec("MPC_XY_P", POSITION_GAIN_PER_S, _F, 0.0, 2.0, "horizontal position gain, 1/s"),
    ParamSpec("NAV_ACC_RAD", 2.0, _F, 0.05, 200.0, "mission waypoint acceptance radius, m"),
    ParamSpec("PLD_BTOUT", 5.0, _F, 0.0, 10.0, "precision landing: target lost after, s"),
    ParamSpec("PLD_HACC_RAD", 0.2, _F, 0.0, 10.0, "precision landing: descend within, m"),
    ParamSpec("MPC_VEL_MANUAL", 10.0, _F, 3.0, 20.0, "full-stick horizontal speed, m/s"),
    ParamSpec("MPC_MAN_Y_MAX", 150.0, _F, 0.0, 400.0, "full-stick yaw rate, deg/s"),
    ParamSpec("RTL_RETURN_ALT", 60.0, _F, 0.0, 150.0, "return altitude above home, m"),
    ParamSpec("RTL_LAND_DELAY", 0.0, _F, -1.0, 300.0, "hover above home before landing, s"),
    ParamSpec("NAV_RCL_ACT", 2, _I, 0, 6, "RC loss action (served, unused: no RC)"),
    ParamSpec("NAV_DLL_ACT", 0, _I, 0, 6, "data link loss action (served, unused)"),
    ParamSpec("SYS_HITL", 0, _I, -1, 2, "HITL mode (MAVSDK reads it)"),
)

_TEXTS = MappingProxyType(
    {
        "armed": "Armed by external command",
        "disarmed": "Disarmed by external command",
        "disarmed_landing": "Disarmed by landing",
        "disarmed_preflight": "Disarmed by auto preflight disarming",
        "arm_in_air": "Arming denied: vehicle not landed",
        "arm_mode": "Arming denied: not possible in {mode}",
        "arm_battery": "Arming denied: battery too low",
        "arm_no_offboard": "Arming denied: no offboard signal",
        "disarm_in_air": "Disarming denied: not landed",
        "mode_unknown": "Flight mode not supported",
        "no_mission": "Switching to Mission is currently not available",
        "mode_custom_only": "Only custom flight modes supported",
        "offboard_unavailable": "Switching to Offboard not available",
        "takeoff_not_armed": "Takeoff denied: not armed",
        "takeoff_in_air": "Takeoff denied: already flying",
        "takeoff_mode": "Takeoff denied in {mode}",
        "takeoff_min": "Using minimum takeoff altitude: {height:.2f} m",
        "takeoff_detected": "Takeoff detected",
        "landing_detected": "Landing detected",
        "offboard_lost": "Offboard lost: failsafe hold",
        "failsafe_land": "Failsafe: landing",
        "failsafe_rtl": "Failsafe: returning",
        "forced_disarm": "Disarmed in flight: forced",
    }
)


class Px4(Firmware):
    personality = "px4"
    autopilot_type = mav.MAV_AUTOPILOT_PX4
    capabilities = (
        mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
        | mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
        | mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
        | mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2
        | mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT  # MAVSDK's mission plugin needs it
        | mav.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
        | mav.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
    )
    flight_sw_version = (1 << 24) | (14 << 16) | (0 << 8) | 255  # v1.14.0 official
    param_specs = _PARAMS
    served_params = served_specs(PX4_SERVED)
    system_id_param = "MAV_SYS_ID"
    bytewise_params = True
    modes = _MODES
    setpoint_frames: ClassVar[frozenset[int]] = frozenset(
        {mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_BODY_NED}
    )
    boot_mode = "AUTO.LOITER"
    external_mode = "OFFBOARD"
    land_mode = "AUTO.LAND"
    rtl_mode = "AUTO.RTL"
    takeoff_mode = "AUTO.TAKEOFF"
    hold_mode = "AUTO.LOITER"
    mission_mode = "AUTO.MISSION"
    mission_home_item = False
    mission_end_mode = "AUTO.LOITER"  # over the last point, as PX4 SIH does
    texts = _TEXTS
    missing_streams = frozenset({"EKF_STATUS_REPORT"})  # ArduPilot's dialect only

    def mode_for_command(self, param2: float, param3: float) -> ModeSpec | None:
        main, sub = int(param2), int(param3)
        if main != 4:
            sub = 0  # only AUTO has sub modes the SITL distinguishes (POSCTL sub 0 = POSCTL)
        return self.mode_for_custom(px4_custom_mode(main, sub))

    def setpoint_limits(self, params: ParamStore) -> SpeedLimits:
        g = params.get
        return SpeedLimits(g("MPC_XY_VEL_MAX"), g("MPC_Z_VEL_MAX_UP"), g("MPC_Z_VEL_MAX_DN"))

    def manual_limits(self, params: ParamStore) -> ManualLimits:
        g = params.get
        return ManualLimits(
            g("MPC_VEL_MANUAL"), g("MPC_Z_VEL_MAX_UP"), g("MPC_Z_VEL_MAX_DN"),
            math.radians(g("MPC_MAN_Y_MAX")),
        )  # fmt: skip

    def land_speed_m_s(self, params: ParamStore) -> float:
        return params.get("MPC_LAND_SPEED")

    def position_gain_per_s(self, params: ParamStore) -> float | None:
        return params.get("MPC_XY_P")

    def precision_landing_s(self, mode: str, params: ParamStore) -> float | None:
        return params.get("PLD_BTOUT") if mode == "AUTO.PRECLAND" else None

    def precision_descent_radius_m(self, params: ParamStore) -> float | None:
        return params.get("PLD_HACC_RAD")

    def takeoff_speed_m_s(self, params: ParamStore) -> float:
        return params.get("MPC_TKO_SPEED")

    def cruise_speed_m_s(self, params: ParamStore) -> float:
        return params.get("MPC_XY_CRUISE")

    def rtl_height_m(self, params: ParamStore) -> float:
        return params.get("RTL_RETURN_ALT")

    def mission_radius_m(self, params: ParamStore) -> float:
        return params.get("NAV_ACC_RAD")

    def rtl_loiter_s(self, params: ParamStore) -> float:
        return max(0.0, params.get("RTL_LAND_DELAY"))

    def takeoff_height(
        self, params: ParamStore, altitude_m: float, frame: AltitudeFrame, now_amsl_m: float,
        home_amsl_m: float,
    ) -> tuple[float, str | None] | str:  # fmt: skip
        minimum = params.get("MIS_TAKEOFF_ALT")
        lowest = now_amsl_m + minimum
        if math.isfinite(altitude_m):
            wanted = altitude_m + (home_amsl_m if frame == "relative" else 0.0)
            if wanted >= lowest - 0.1:
                return max(wanted, lowest), None
        return lowest, self.text("takeoff_min", height=minimum)

    def auto_disarm_s(self, params: ParamStore, taken_off: bool, landing: bool) -> float | None:
        delay = params.get("COM_DISARM_LAND" if taken_off else "COM_DISARM_PRFLT")
        return delay if delay > 0.0 else None
