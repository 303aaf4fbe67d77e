"""What differs between PX4 and ArduPilot, behind one small interface.

A :class:`Firmware` knows its HEARTBEAT identity and AUTOPILOT_VERSION capabilities, its
flight modes and their MAVLink encodings, its parameter table, how its parameters turn
into speeds, altitudes and timeouts, and the words it uses in STATUSTEXT. The state machine
(:mod:`sim.autopilot.flight`) is written once against this interface; the two
implementations are :class:`sim.autopilot.px4.Px4` and
:class:`sim.autopilot.ardupilot.ArduPilot`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Mapping
from typing import ClassVar, Literal, NamedTuple

from gcs.mavlink.dialect import mav
from sim.autopilot.modes import ModeSpec
from sim.autopilot.params import ParamSpec, ParamStore

__all__ = ["AltitudeFrame", "Firmware", "ManualLimits", "Personality", "SpeedLimits"]

Personality = Literal["px4", "ardupilot"]
AltitudeFrame = Literal["default", "amsl", "relative"]
"""How a take-off altitude is given: COMMAND_LONG's firmware default, or a COMMAND_INT frame."""


class SpeedLimits(NamedTuple):
    horizontal_m_s: float
    up_m_s: float
    down_m_s: float


class ManualLimits(NamedTuple):
    """Full-stick speeds of the position-hold manual modes."""

    horizontal_m_s: float
    up_m_s: float
    down_m_s: float
    yaw_rate_rad_s: float


class Firmware(ABC):
    """The personality of one autopilot firmware."""

    personality: ClassVar[Personality]
    autopilot_type: ClassVar[int]  # HEARTBEAT autopilot (MAV_AUTOPILOT_*)
    capabilities: ClassVar[int]  # AUTOPILOT_VERSION capabilities (MAV_PROTOCOL_CAPABILITY_*)
    flight_sw_version: ClassVar[int]
    param_specs: ClassVar[tuple[ParamSpec, ...]]
    bytewise_params: ClassVar[bool]
    modes: ClassVar[tuple[ModeSpec, ...]]
    setpoint_frames: ClassVar[frozenset[int]]  # MAV_FRAMEs SET_POSITION_TARGET_LOCAL_NED takes
    boot_mode: ClassVar[str]
    external_mode: ClassVar[str]  # OFFBOARD / GUIDED
    land_mode: ClassVar[str]
    rtl_mode: ClassVar[str]
    takeoff_mode: ClassVar[str | None]  # PX4 AUTO.TAKEOFF; None: take off within the mode
    hold_mode: ClassVar[str]  # where PX4 goes after take-off and on a failsafe
    mission_mode: ClassVar[str]  # AUTO / AUTO.MISSION
    mission_home_item: ClassVar[bool]  # ArduPilot: mission seq 0 is home, never flown
    mission_end_mode: ClassVar[str | None]  # where a finished mission goes (None: stays)
    texts: ClassVar[Mapping[str, str]]  # STATUSTEXT wording, by reason
    # telemetry the firmware does not have (never streamed, refused when asked for)
    missing_streams: ClassVar[frozenset[str]] = frozenset()

    def mode(self, name: str) -> ModeSpec:
        for spec in self.modes:
            if spec.name == name:
                return spec
        raise KeyError(name)

    def mode_for_custom(self, custom_mode: int) -> ModeSpec | None:
        """The mode a HEARTBEAT / SET_MODE ``custom_mode`` encodes, if the SITL has it."""
        for spec in self.modes:
            if spec.custom_mode == custom_mode:
                return spec
        return None

    def text(self, reason: str, **values: object) -> str:
        return self.texts[reason].format(**values)

    served_params: ClassVar[tuple[ParamSpec, ...]] = ()  # served, not flown with
    system_id_param: ClassVar[str]  # the parameter that holds the MAVLink system id

    def new_params(self, system_id: int = 1) -> ParamStore:
        """The parameters the SITL flies with, then the ones it serves, by name."""
        identity = ParamSpec(self.system_id_param, system_id, mav.MAV_PARAM_TYPE_INT32
                             if self.bytewise_params else mav.MAV_PARAM_TYPE_INT16, 1, 255,
                             "this vehicle's MAVLink system id (from the config)")  # fmt: skip
        served = sorted((identity, *self.served_params), key=lambda spec: spec.name)
        return ParamStore((*self.param_specs, *served), self.bytewise_params)

    @abstractmethod
    def mode_for_command(self, param2: float, param3: float) -> ModeSpec | None:
        """The mode MAV_CMD_DO_SET_MODE asks for (param2, param3), if the SITL has it."""

    @abstractmethod
    def setpoint_limits(self, params: ParamStore) -> SpeedLimits:
        """Limits applied to offboard / guided velocity setpoints."""

    @abstractmethod
    def manual_limits(self, params: ParamStore) -> ManualLimits: ...

    @abstractmethod
    def land_speed_m_s(self, params: ParamStore) -> float: ...

    def position_gain_per_s(self, params: ParamStore) -> float | None:
        """The position controller's gain (1/s) of LAND, RTL and flights to a point; None:
        the vehicle model's own (``VelocityLoopConfig.position_p_gain_per_s``)."""
        return None

    @abstractmethod
    def takeoff_speed_m_s(self, params: ParamStore) -> float: ...

    @abstractmethod
    def cruise_speed_m_s(self, params: ParamStore) -> float:
        """Horizontal speed of the return-to-launch leg."""

    @abstractmethod
    def mission_radius_m(self, params: ParamStore) -> float:
        """Default acceptance radius of a mission waypoint."""

    @abstractmethod
    def rtl_height_m(self, params: ParamStore) -> float:
        """Return altitude above home (0: return at the current altitude)."""

    @abstractmethod
    def rtl_loiter_s(self, params: ParamStore) -> float:
        """Hover above home this long before the final descent."""

    def precision_landing_s(self, mode: str, params: ParamStore) -> float | None:
        """Landing in ``mode``: how long a LANDING_TARGET steers the descent after it
        came (None: this landing is not a precision landing)."""
        return None

    def precision_descent_radius_m(self, params: ParamStore) -> float | None:
        """A precision landing first flies over the target at its height and descends once
        within this distance of it (None: it descends at once, correcting on the way)."""
        return None

    @abstractmethod
    def takeoff_height(
        self, params: ParamStore, altitude_m: float, frame: AltitudeFrame, now_amsl_m: float,
        home_amsl_m: float,
    ) -> tuple[float, str | None] | str:  # fmt: skip
        """Target AMSL and an optional notice for a take-off, or the reason it is refused."""

    @abstractmethod
    def auto_disarm_s(self, params: ParamStore, taken_off: bool, landing: bool) -> float | None:
        """Seconds landed before disarming automatically (None: never)."""
