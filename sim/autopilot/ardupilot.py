"""The ArduPilot-like personality (ArduCopter 4.5).

- HEARTBEAT ``autopilot`` MAV_AUTOPILOT_ARDUPILOTMEGA (3); ``custom_mode`` is the Copter
  mode number: STABILIZE 0, ALT_HOLD 2, GUIDED 4, LOITER 5, RTL 6, LAND 9, POSHOLD 16,
  BRAKE 17. Boots in STABILIZE.
- Arms in STABILIZE, ALT_HOLD, GUIDED, LOITER and POSHOLD. Take-off (MAV_CMD_NAV_TAKEOFF,
  param7 metres above home) needs GUIDED (or LOITER / POSHOLD), armed and landed, and stays
  in the mode.
- GUIDED: a velocity target is dropped after GUID_TIMEOUT without a new one (the vehicle
  stops and holds, still in GUIDED); position targets never time out.
- GCS failsafe (``FS_GCS_ENABLE``, off by default as in the firmware): armed and flying,
  once a HEARTBEAT from ``SYSID_MYGCS`` has been heard and then not for ``FS_GCS_TIMEOUT``,
  the vehicle switches to RTL (1, 3) or LAND (4, 5, 7; RTL for 2 and 6).
- Precision landing: with PLND_ENABLED 1 and PLND_TYPE 1 (companion), LAND descends over
  the newest LANDING_TARGET (MAV_FRAME_BODY_FRD) while it is younger than 2 s.
- Auto-disarm: at once on landing in LAND / RTL, otherwise after DISARM_DELAY on the ground.
- Speeds are in cm/s as the firmware has them; integer parameters are C-cast to float.
"""

from __future__ import annotations

import math
from types import MappingProxyType
from typing import ClassVar

from gcs.mavlink.dialect import mav
from sim.autopilot.firmware import AltitudeFrame, Firmware, ManualLimits, SpeedLimits
from sim.autopilot.firmware_params import ARDUPILOT_SERVED
from sim.autopilot.inputs import LANDING_TARGET_STALE_S
from sim.autopilot.modes import Behaviour, ModeSpec
from sim.autopilot.params import ParamSpec, ParamStore, served_specs

__all__ = ["ArduPilot"]

_F = mav.MAV_PARAM_TYPE_REAL32
_I8, _I16, _I32 = mav.MAV_PARAM_TYPE_INT8, mav.MAV_PARAM_TYPE_INT16, mav.MAV_PARAM_TYPE_INT32
_CM = 0.01

_MODES = (
    ModeSpec("STABILIZE", 0, Behaviour.MANUAL, armable=True),
    ModeSpec("ALT_HOLD", 2, Behaviour.MANUAL, armable=True),
    ModeSpec("AUTO", 3, Behaviour.MISSION, armable=False),
    ModeSpec("GUIDED", 4, Behaviour.EXTERNAL, armable=True, user_takeoff=True),
    ModeSpec("LOITER", 5, Behaviour.MANUAL, armable=True, user_takeoff=True),
    ModeSpec("RTL", 6, Behaviour.RTL, armable=False),
    ModeSpec("LAND", 9, Behaviour.LAND, armable=False),
    ModeSpec("POSHOLD", 16, Behaviour.MANUAL, armable=True, user_takeoff=True),
    ModeSpec("BRAKE", 17, Behaviour.HOLD, armable=False),
)

_PARAMS = (
    ParamSpec("GUID_TIMEOUT", 3.0, _F, 0.1, 5.0, "guided velocity target timeout, s"),
    ParamSpec("WPNAV_SPEED", 1000.0, _F, 20.0, 2000.0, "horizontal speed, cm/s"),
    ParamSpec("WPNAV_SPEED_UP", 250.0, _F, 10.0, 1000.0, "climb rate, cm/s"),
    ParamSpec("WPNAV_RADIUS", 200.0, _F, 5.0, 1000.0, "waypoint acceptance radius, cm"),
    ParamSpec("WPNAV_SPEED_DN", 150.0, _F, 10.0, 500.0, "descent rate, cm/s"),
    ParamSpec("LAND_SPEED", 50, _I16, 30, 200, "final landing descent rate, cm/s"),
    ParamSpec("PSC_POSXY_P", 1.0, _F, 0.5, 2.0, "horizontal position gain, 1/s"),
    ParamSpec("PLND_ENABLED", 0, _I8, 0, 1, "precision landing on (1)"),
    ParamSpec("PLND_TYPE", 0, _I8, 0, 5, "precision landing sensor: 1 companion (LANDING_TARGET)"),
    ParamSpec("PILOT_SPEED_UP", 250, _I16, 50, 500, "full-stick climb rate, cm/s"),
    ParamSpec("PILOT_SPEED_DN", 0, _I16, 0, 500, "full-stick descent rate, cm/s (0: as up)"),
    ParamSpec("PILOT_Y_RATE", 202.5, _F, 1.0, 500.0, "full-stick yaw rate, deg/s"),
    ParamSpec("LOIT_SPEED", 1250.0, _F, 20.0, 3500.0, "full-stick loiter speed, cm/s"),
    ParamSpec("PILOT_TKOFF_ALT", 0.0, _F, 0.0, 1000.0, "take-off altitude, cm (0: none)"),
    ParamSpec("RTL_ALT", 1500, _I32, 0, 300000, "return altitude above home, cm"),
    ParamSpec("RTL_SPEED", 0, _I16, 0, 2000, "return speed, cm/s (0: WPNAV_SPEED)"),
    ParamSpec("RTL_LOIT_TIME", 5000, _I32, 0, 60000, "hover above home before landing, ms"),
    ParamSpec("DISARM_DELAY", 10, _I8, 0, 127, "disarm after this long landed, s (0 off)"),
    ParamSpec(
        "FS_GCS_ENABLE",
        0,
        _I8,
        0,
        7,
        "GCS heartbeat failsafe: 0 off, 1 RTL, 3/4 SmartRTL (RTL/land), 5 land, 7 brake",
    ),
    ParamSpec("FS_GCS_TIMEOUT", 5.0, _F, 2.0, 120.0, "GCS heartbeat failsafe timeout, s"),
    ParamSpec("SYSID_MYGCS", 255, _I16, 1, 255, "the ground station whose heartbeat counts"),
)

_TEXTS = MappingProxyType(
    {
        "armed": "Arming motors",
        "disarmed": "Disarming motors",
        "disarmed_landing": "Disarming motors: landed",
        "disarmed_preflight": "Disarming motors: auto disarm",
        "arm_in_air": "Arm: vehicle is flying",
        "arm_mode": "Arm: Mode not armable",
        "arm_battery": "PreArm: Battery below minimum",
        "arm_no_offboard": "Arm: no guided target",
        "disarm_in_air": "Disarm: vehicle is flying",
        "mode_unknown": "Flight mode change failed",
        "no_mission": "Flight mode change failed",
        "mode_custom_only": "Flight mode change failed",
        "offboard_unavailable": "Flight mode change failed",
        "takeoff_not_armed": "Takeoff: motors not armed",
        "takeoff_in_air": "Takeoff: already flying",
        "takeoff_mode": "Takeoff not possible in {mode}",
        "takeoff_alt": "Takeoff: altitude must be above vehicle",
        "takeoff_detected": "Takeoff detected",
        "landing_detected": "Land complete",
        "guided_timeout": "Guided velocity timeout: stopping",
        "gcs_failsafe": "GCS Failsafe",
        "gcs_failsafe_cleared": "GCS Failsafe Cleared",
        "forced_disarm": "Disarmed in flight: forced",
    }
)


class ArduPilot(Firmware):
    personality = "ardupilot"
    autopilot_type = mav.MAV_AUTOPILOT_ARDUPILOTMEGA
    capabilities = (
        mav.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
        | mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST
        | mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
        | mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
        | mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2
        | mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT  # MAVSDK's mission plugin needs it
        | mav.MAV_PROTOCOL_CAPABILITY_MISSION_FENCE
        | mav.MAV_PROTOCOL_CAPABILITY_MISSION_RALLY
    )
    flight_sw_version = (4 << 24) | (5 << 16) | (0 << 8) | 255  # 4.5.0 official
    param_specs = _PARAMS
    served_params = served_specs(ARDUPILOT_SERVED)
    system_id_param = "SYSID_THISMAV"  # 4.5's name (MAV_SYSID since 4.7)
    bytewise_params = False
    modes = _MODES
    setpoint_frames: ClassVar[frozenset[int]] = frozenset(
        {
            mav.MAV_FRAME_LOCAL_NED, mav.MAV_FRAME_LOCAL_OFFSET_NED,
            mav.MAV_FRAME_BODY_NED, mav.MAV_FRAME_BODY_OFFSET_NED,
        }
    )  # fmt: skip
    boot_mode = "STABILIZE"
    external_mode = "GUIDED"
    land_mode = "LAND"
    rtl_mode = "RTL"
    takeoff_mode = None
    hold_mode = "BRAKE"
    mission_mode = "AUTO"
    mission_home_item = True
    mission_end_mode = None  # stays in AUTO, holding at the last point, as ArduCopter does
    texts = _TEXTS

    def mode_for_command(self, param2: float, param3: float) -> ModeSpec | None:
        return self.mode_for_custom(int(param2))

    def setpoint_limits(self, params: ParamStore) -> SpeedLimits:
        g = params.get
        return SpeedLimits(
            g("WPNAV_SPEED") * _CM, g("WPNAV_SPEED_UP") * _CM, g("WPNAV_SPEED_DN") * _CM
        )

    def manual_limits(self, params: ParamStore) -> ManualLimits:
        g = params.get
        up = g("PILOT_SPEED_UP") * _CM
        down = g("PILOT_SPEED_DN") * _CM or up
        return ManualLimits(g("LOIT_SPEED") * _CM, up, down, math.radians(g("PILOT_Y_RATE")))

    def land_speed_m_s(self, params: ParamStore) -> float:
        return params.get("LAND_SPEED") * _CM

    def position_gain_per_s(self, params: ParamStore) -> float | None:
        return params.get("PSC_POSXY_P")

    def precision_landing_s(self, mode: str, params: ParamStore) -> float | None:
        on = params.get("PLND_ENABLED") == 1 and params.get("PLND_TYPE") == 1
        return LANDING_TARGET_STALE_S if on and mode == "LAND" else None

    def takeoff_speed_m_s(self, params: ParamStore) -> float:
        return params.get("WPNAV_SPEED_UP") * _CM

    def cruise_speed_m_s(self, params: ParamStore) -> float:
        return (params.get("RTL_SPEED") or params.get("WPNAV_SPEED")) * _CM

    def rtl_height_m(self, params: ParamStore) -> float:
        return params.get("RTL_ALT") * _CM

    def mission_radius_m(self, params: ParamStore) -> float:
        return params.get("WPNAV_RADIUS") * _CM

    def rtl_loiter_s(self, params: ParamStore) -> float:
        return params.get("RTL_LOIT_TIME") / 1000.0

    def takeoff_height(
        self, params: ParamStore, altitude_m: float, frame: AltitudeFrame, now_amsl_m: float,
        home_amsl_m: float,
    ) -> tuple[float, str | None] | str:  # fmt: skip
        if not math.isfinite(altitude_m):
            return self.text("takeoff_alt")
        wanted = altitude_m if frame == "amsl" else home_amsl_m + altitude_m
        if wanted <= now_amsl_m:
            return self.text("takeoff_alt")
        return wanted, None

    def auto_disarm_s(self, params: ParamStore, taken_off: bool, landing: bool) -> float | None:
        if landing and taken_off:
            return 0.0
        delay = params.get("DISARM_DELAY")
        return delay if delay > 0.0 else None
