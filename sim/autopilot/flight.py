"""The flight state machine: arming, modes, take-off, landing, land detection, auto-disarm.

:class:`FlightState` holds everything the autopilot knows about the flight; its methods (and
the per-tick functions of ``behaviours`` and ``failsafe``) change it, each given the
simulated time ``now_s``. Requests from the ground
(arm, mode, take-off, land, return) return a :class:`CommandVerdict` — the MAV_RESULT and, when
refused, the reason — and queue human-readable :class:`Notice` s (the STATUSTEXTs) and
:class:`AutopilotEvent` s (the ground truth the SITL logs). What the vehicle is told to do
each tick is :mod:`sim.autopilot.behaviours`; setpoint-loss failsafes are
:mod:`sim.autopilot.failsafe`.

Land detection: the vehicle is *landed* once it has rested on a surface for
``land_detect_s`` (at once when disarmed); it is airborne as soon as it leaves it. Home is
where the vehicle booted, moved to where it arms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, NamedTuple

from gcs.mavlink.dialect import Message, mav
from sim.autopilot import mission_flight
from sim.autopilot.config import AutopilotConfig
from sim.autopilot.firmware import AltitudeFrame, Firmware
from sim.autopilot.guidance import Gains, Pose, stopping_pose
from sim.autopilot.inputs import LandingTarget, Sticks
from sim.autopilot.missions import MissionStore, px4_item_check
from sim.autopilot.modes import Behaviour, ModeSpec
from sim.autopilot.params import ParamStore
from sim.autopilot.sequencer import MissionRun
from sim.autopilot.setpoints import ResolvedSetpoint
from sim.vehicle import Idle, VehicleCommand, VehicleState

__all__ = ["ActiveFailsafe", "AutopilotEvent", "CommandVerdict", "FlightState", "Notice", "RtlPlan"]

_ACCEPTED = mav.MAV_RESULT_ACCEPTED
_DENIED = mav.MAV_RESULT_DENIED
_INFO, _WARNING = mav.MAV_SEVERITY_INFO, mav.MAV_SEVERITY_WARNING
_CRITICAL = mav.MAV_SEVERITY_CRITICAL


class AutopilotEvent(NamedTuple):
    """Something that happened, for the ground-truth log."""

    time_s: float
    kind: str  # armed, disarmed, mode, takeoff, landed, failsafe, rejected, param, error
    text: str


class Notice(NamedTuple):
    """A STATUSTEXT to send."""

    severity: int
    text: str


class CommandVerdict(NamedTuple):
    result: int  # MAV_RESULT
    reason: str | None = None


@dataclass
class RtlPlan:
    phase: Literal["climb", "return", "loiter", "land"]
    start: Pose  # where the return began
    down_m: float  # return altitude (NED)
    loiter_until_s: float = math.inf


@dataclass
class ActiveFailsafe:
    kind: str
    started_s: float
    action_at_s: float | None  # when the hold ends and the action runs; None once run


class FlightState:
    """Mutable flight state of one autopilot."""

    def __init__(
        self,
        firmware: Firmware,
        params: ParamStore,
        config: AutopilotConfig,
        gains: Gains,
        state: VehicleState,
        mode: ModeSpec,
    ) -> None:
        self.fw, self.params, self.config, self._gains = firmware, params, config, gains
        self.state = state
        self.mode = mode
        self.armed = False
        self.armed_at_s = state.time_s
        self.taken_off = False  # since arming
        self.ground_since_s: float | None = state.time_s if state.on_ground else None
        self.landed = state.on_ground
        self.landed_since_s = state.time_s
        self.home = stopping_pose(state, self.gains)
        self.home_changed = True
        self.hold: Pose | None = None
        self.takeoff: Pose | None = None
        self.land_over: Pose | None = None
        self.rtl: RtlPlan | None = None
        self.setpoint: ResolvedSetpoint | None = None
        self.stream_start_s: float | None = None
        self.last_setpoint_s: float | None = None
        self.failsafe: ActiveFailsafe | None = None
        self.gcs_heartbeat_s: float | None = None  # the newest HEARTBEAT from SYSID_MYGCS
        self.gcs_failsafe = False  # ArduPilot's GCS failsafe is latched
        self.sticks: Sticks | None = None
        self.manual_down_m: float | None = None  # altitude held while the throttle is centred
        self.landing_target: LandingTarget | None = None
        self.precision_over = False  # this landing descends over a landing target
        self.precision_descending = False  # ... and is near enough over it to descend
        self.missions = (  # mission, fence, rally as uploaded
            MissionStore(item_check=px4_item_check, keep_partial=False)
            if firmware.personality == "px4"
            else MissionStore()
        )
        self.mission: MissionRun | None = None  # the mission being flown (or paused)
        self.mission_restarted = False  # ArduPilot: a landed mission back at its start
        self.mission_out: list[Message] = []  # MISSION_ITEM_REACHED, MISSION_CURRENT
        self.command: VehicleCommand = Idle()
        self.notices: list[Notice] = []
        self.events: list[AutopilotEvent] = []
        self._refused_s: dict[str, float] = {}

    @property
    def gains(self) -> Gains:
        """The guidance gains, the position gain the firmware's parameter where it has one
        (ArduPilot ``PSC_POSXY_P``, PX4 ``MPC_XY_P``; read at every use, so a PARAM_SET applies
        at once)."""
        gain = self.fw.position_gain_per_s(self.params)
        return self._gains if gain is None else self._gains._replace(position_per_s=gain)

    # -- bookkeeping -------------------------------------------------------------------

    def notice(self, severity: int, text: str) -> None:
        self.notices.append(Notice(severity, text))

    def event(self, now_s: float, kind: str, text: str) -> None:
        self.events.append(AutopilotEvent(now_s, kind, text))

    def refuse(self, now_s: float, reason: str, result: int = _DENIED) -> CommandVerdict:
        """A refusal: its verdict, a STATUSTEXT, and an event (repeats within a second: once)."""
        self.notice(_WARNING, reason)
        last = self._refused_s.get(reason)
        if last is None or now_s - last >= self.config.statustext_repeat_s:
            self._refused_s[reason] = now_s
            self.event(now_s, "rejected", reason)
        return CommandVerdict(result, reason)

    @property
    def behaviour(self) -> Behaviour:
        return self.mode.behaviour

    @property
    def landing(self) -> bool:
        """Descending to land (LAND, or the last leg of a return)."""
        if self.behaviour is Behaviour.LAND:
            return True
        mission = self.mission if self.behaviour is Behaviour.MISSION else None
        if mission is not None and mission.phase == "land":
            return True
        returning = self.behaviour in (Behaviour.RTL, Behaviour.MISSION)
        return returning and self.rtl is not None and self.rtl.phase == "land"

    def landed_state(self) -> int:
        """EXTENDED_SYS_STATE ``landed_state``."""
        if self.landed or (not self.armed and self.state.on_ground):
            return int(mav.MAV_LANDED_STATE_ON_GROUND)
        if self.armed and self.takeoff is not None:
            return int(mav.MAV_LANDED_STATE_TAKEOFF)
        if self.armed and self.landing:
            return int(mav.MAV_LANDED_STATE_LANDING)
        return int(mav.MAV_LANDED_STATE_IN_AIR)

    def stream_ok(self, now_s: float) -> bool:
        """PX4: setpoints have streamed (>= 2 Hz) long enough to enter OFFBOARD."""
        c = self.config
        if self.stream_start_s is None or self.last_setpoint_s is None:
            return False
        fresh = now_s - self.last_setpoint_s <= c.offboard_stream_max_gap_s
        long_enough = now_s - self.stream_start_s >= c.offboard_stream_min_s - 0.5 * c.control_dt_s
        return fresh and long_enough

    def amsl_m(self, down_m: float) -> float:
        return self.config.origin_alt_m - down_m

    # -- land detection and auto-disarm ------------------------------------------------

    def detect_ground(self, now_s: float) -> None:
        """Update the land detector from the vehicle state (once per tick)."""
        if not self.state.on_ground:
            self.ground_since_s = None
            if self.landed:
                self.landed = False
                if self.armed:
                    self.taken_off = True
                    self.notice(_INFO, self.fw.text("takeoff_detected"))
                    self.event(now_s, "takeoff", "left the ground")
            return
        if self.ground_since_s is None:
            self.ground_since_s = now_s
        rested = now_s - self.ground_since_s >= self.config.land_detect_s - 1e-9
        if not self.landed and (rested or not self.armed):
            self.landed, self.landed_since_s = True, now_s
            self.takeoff = None
            if self.armed:
                self.notice(_INFO, self.fw.text("landing_detected"))
            self.event(now_s, "landed", f"landed on {self._surface()}")

    def _surface(self) -> str:
        touchdown = self.state.last_touchdown
        return touchdown.surface if touchdown is not None else "floor"

    def auto_disarm(self, now_s: float) -> None:
        if not (self.armed and self.landed):
            return
        delay = self.fw.auto_disarm_s(self.params, self.taken_off, self.landing)
        since = max(self.landed_since_s, self.armed_at_s)
        if delay is not None and now_s - since >= delay - 1e-9:
            reason = "disarmed_landing" if self.taken_off else "disarmed_preflight"
            self._disarm(now_s, self.fw.text(reason))

    # -- arming ------------------------------------------------------------------------

    def arm(self, now_s: float, force: bool) -> CommandVerdict:
        if self.armed:
            return CommandVerdict(_ACCEPTED)
        if not force:
            reason = self.arm_refusal(now_s)
            if reason is not None:
                return self.refuse(now_s, reason)
        self.armed, self.armed_at_s, self.taken_off = True, now_s, False
        self.hold = None
        if self.landed:
            self.home, self.home_changed = stopping_pose(self.state, self.gains), True
        self.notice(_INFO, self.fw.text("armed"))
        self.event(now_s, "armed", f"armed in {self.mode.name}" + (" (forced)" if force else ""))
        return CommandVerdict(_ACCEPTED)

    def arm_refusal(self, now_s: float) -> str | None:
        """Why arming would be refused now (None: the pre-arm checks pass)."""
        if not self.landed:
            return self.fw.text("arm_in_air")
        if not self.mode.armable:
            return self.fw.text("arm_mode", mode=self.mode.name)
        px4_offboard = self.fw.personality == "px4" and self.behaviour is Behaviour.EXTERNAL
        if px4_offboard and not self.stream_ok(now_s):
            return self.fw.text("arm_no_offboard")
        if self.state.battery.remaining_fraction < self.config.min_arm_battery_fraction:
            return self.fw.text("arm_battery")
        return None

    def disarm(self, now_s: float, force: bool) -> CommandVerdict:
        if not self.armed:
            return CommandVerdict(_ACCEPTED)
        if not self.landed and not force:
            return self.refuse(now_s, self.fw.text("disarm_in_air"))
        text = self.fw.text("disarmed" if self.landed else "forced_disarm")
        self._disarm(now_s, text)
        return CommandVerdict(_ACCEPTED)

    def _disarm(self, now_s: float, text: str) -> None:
        self.armed = False
        self.takeoff = self.hold = self.failsafe = None
        self.command = Idle()
        self.notice(_INFO if self.landed else _CRITICAL, text)
        self.event(now_s, "disarmed", text)
        mission_flight.on_disarmed(self)

    # -- modes -------------------------------------------------------------------------

    def request_mode(self, now_s: float, spec: ModeSpec) -> CommandVerdict:
        """A mode change asked for from the ground (the mode it is in already: a no-op)."""
        external = spec.behaviour is Behaviour.EXTERNAL
        if spec.behaviour is Behaviour.MISSION and not mission_flight.has_mission(self):
            return self.refuse(now_s, self.fw.text("no_mission"))
        if external and self.fw.personality == "px4" and not self.stream_ok(now_s):
            reason = self.fw.text("offboard_unavailable")
            return self.refuse(now_s, reason, mav.MAV_RESULT_TEMPORARILY_REJECTED)
        self.failsafe = None  # whoever gets a mode takes over from a failsafe
        if spec != self.mode:
            self.enter(now_s, spec)
        return CommandVerdict(_ACCEPTED)

    def enter(self, now_s: float, spec: ModeSpec, *, hold: Pose | None = None) -> None:
        """Switch mode (requests, failsafes and mode progress all end here)."""
        if spec != self.mode:
            self.event(now_s, "mode", f"{self.mode.name} -> {spec.name}")
        self.mode = spec
        self.hold, self.land_over, self.rtl, self.manual_down_m = hold, None, None, None
        self.precision_over = self.precision_descending = False
        if spec.behaviour is not Behaviour.TAKEOFF:
            self.takeoff = None
        if spec.behaviour is Behaviour.EXTERNAL and self.fw.personality == "ardupilot":
            self.setpoint = None  # GUIDED starts from a hold at the stopping point
        if spec.behaviour is Behaviour.LAND:
            self.land_over = stopping_pose(self.state, self.gains)
        elif spec.behaviour is Behaviour.RTL:
            self.rtl = self.rtl_plan()
        elif spec.behaviour is Behaviour.MISSION:
            mission_flight.resume_mission(self, now_s)
        elif spec.behaviour is Behaviour.TAKEOFF and self.takeoff is None:
            self.takeoff = self._takeoff_pose(math.nan, "default", notify=True)

    def rtl_plan(self) -> RtlPlan:
        start = stopping_pose(self.state, self.gains)
        if self.landed:
            return RtlPlan("land", start, start.down_m)
        height = self.fw.rtl_height_m(self.params)
        down = min(self.home.down_m - height, start.down_m) if height > 0.0 else start.down_m
        phase: Literal["climb", "return"] = "climb" if down < start.down_m else "return"
        return RtlPlan(phase, start, down)

    # -- take-off, landing, return -----------------------------------------------------

    def _takeoff_pose(self, altitude_m: float, frame: AltitudeFrame, notify: bool) -> Pose | None:
        """Where a take-off goes; None (with a notice) if the firmware refuses it."""
        s = self.state
        answer = self.fw.takeoff_height(
            self.params, altitude_m, frame, self.amsl_m(s.down_m), self.amsl_m(self.home.down_m)
        )
        if isinstance(answer, str):
            return None
        target_amsl, note = answer
        if note is not None and notify:
            self.notice(_INFO, note)
        return Pose(s.north_m, s.east_m, self.config.origin_alt_m - target_amsl, s.yaw_rad)

    def request_takeoff(
        self, now_s: float, altitude_m: float, frame: AltitudeFrame
    ) -> CommandVerdict:
        if self.fw.takeoff_mode is not None:  # PX4: AUTO.TAKEOFF, armed or not
            self.failsafe = None
            self.takeoff = self._takeoff_pose(altitude_m, frame, notify=True)
            self.enter(now_s, self.fw.mode(self.fw.takeoff_mode))
            return CommandVerdict(_ACCEPTED)
        reason = self._user_takeoff_refusal()
        if reason is not None:
            return self.refuse(now_s, reason)
        pose = self._takeoff_pose(altitude_m, frame, notify=False)
        if pose is None:
            return self.refuse(now_s, self.fw.text("takeoff_alt"))
        self.takeoff, self.hold, self.setpoint = pose, None, None
        self.event(now_s, "takeoff", f"take-off to {-pose.down_m:.2f} m")
        return CommandVerdict(_ACCEPTED)

    def _user_takeoff_refusal(self) -> str | None:
        if not self.armed:
            return self.fw.text("takeoff_not_armed")
        if not self.landed:
            return self.fw.text("takeoff_in_air")
        if not self.mode.user_takeoff:
            return self.fw.text("takeoff_mode", mode=self.mode.name)
        return None

    def request_land(self, now_s: float) -> CommandVerdict:
        return self.request_mode(now_s, self.fw.mode(self.fw.land_mode))

    def request_rtl(self, now_s: float) -> CommandVerdict:
        return self.request_mode(now_s, self.fw.mode(self.fw.rtl_mode))

    # -- inputs ------------------------------------------------------------------------

    def on_setpoint(self, now_s: float, setpoint: ResolvedSetpoint | str) -> None:
        """A SET_POSITION_TARGET_LOCAL_NED, decoded (or the reason it was rejected)."""
        active = self.armed and self.behaviour is Behaviour.EXTERNAL
        if isinstance(setpoint, str):
            self.refuse(now_s, f"ResolvedSetpoint rejected: {setpoint}")
            if active and self.setpoint is not None:
                self.setpoint, self.hold = None, None  # hold at the stopping point
            return
        if self.fw.personality == "px4":  # PX4 keeps the stream alive in any mode
            last = self.last_setpoint_s
            if last is None or now_s - last > self.config.offboard_stream_max_gap_s:
                self.stream_start_s = now_s
            self.last_setpoint_s = now_s
            self.setpoint = setpoint
        elif self.behaviour is Behaviour.EXTERNAL:  # ArduPilot: GUIDED only
            self.setpoint, self.takeoff = setpoint, None
        else:
            return
        if active:
            self.hold = None
