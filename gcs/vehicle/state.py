"""What the link knows about the vehicle, updated from decoded MAVLink messages (no I/O).

:class:`TelemetryState` takes pymavlink messages and the caller's clock (``now_s``) and keeps
the newest telemetry, the autopilot's identity, mode and armed state, and the link's
liveness; it returns the :class:`VehicleEvent` each message or clock check causes.

The autopilot is the first HEARTBEAT sender whose ``autopilot`` is PX4 (12) or
ArduPilot (3); heartbeats from anyone else (other ground stations) are ignored.

Liveness is timed on the autopilot's clock and tolerates packet loss: the link is lost when
*no* message from the autopilot (60 or more a second, not only its 1 Hz HEARTBEAT) has
arrived for ``link_timeout_s`` of the autopilot's time, the silence measured in wall time
and scaled by the autopilot's measured clock rate (a SITL that runs at half its nominal
speed counts half). It is back with the next message (a HEARTBEAT reports its mode first).
Only a message whose ``time_boot_ms`` is newer than any before of its kind counts (a
duplicate, a reordered or a replayed one is dropped, telemetry and all); a run of messages
far behind the newest, each newer than the last, is an autopilot restart: the REBOOTED
event. The link's one-way delay (``link_delay_s``, in the telemetry) is half the median of
the last TIMESYNC round trips the backend measures.
"""

from __future__ import annotations

import math
import statistics
from typing import Any

from control.signals import Telemetry
from gcs.mavlink.dialect import mav
from gcs.vehicle.port import (
    AutopilotKind,
    EventKind,
    LandedState,
    VehicleEvent,
    VehicleInfo,
    VehicleTelemetry,
)

__all__ = ["ARDUPILOT_MODES", "PX4_MODES", "TelemetryState", "body_velocity", "mode_name"]

PX4_MODES: dict[tuple[int, int], str] = {
    (1, 0): "MANUAL", (2, 0): "ALTCTL", (3, 0): "POSCTL", (3, 1): "POSCTL.ORBIT",
    (4, 1): "AUTO.READY", (4, 2): "AUTO.TAKEOFF", (4, 3): "AUTO.LOITER", (4, 4): "AUTO.MISSION",
    (4, 5): "AUTO.RTL", (4, 6): "AUTO.LAND", (4, 8): "AUTO.FOLLOW", (4, 9): "AUTO.PRECLAND",
    (5, 0): "ACRO", (6, 0): "OFFBOARD", (7, 0): "STABILIZED", (8, 0): "RATTITUDE",
}  # fmt: skip
ARDUPILOT_MODES: dict[int, str] = {
    0: "STABILIZE", 1: "ACRO", 2: "ALT_HOLD", 3: "AUTO", 4: "GUIDED", 5: "LOITER", 6: "RTL",
    7: "CIRCLE", 9: "LAND", 11: "DRIFT", 13: "SPORT", 14: "FLIP", 15: "AUTOTUNE",
    16: "POSHOLD", 17: "BRAKE", 18: "THROW", 19: "AVOID_ADSB", 20: "GUIDED_NOGPS",
    21: "SMART_RTL", 22: "FLOWHOLD", 23: "FOLLOW", 24: "ZIGZAG", 25: "SYSTEMID",
    26: "AUTOROTATE", 27: "AUTO_RTL",
}  # fmt: skip
_FAILSAFE_WORDS = ("failsafe", "offboard lost", "timeout", "link lost", "lost")
# ... but not the precision landing's word of its target (ArduPilot "PrecLand: Target Lost")
_NOT_FAILSAFE = ("precland", "target lost")
# STATUSTEXT that says why the autopilot will not arm: ArduPilot "PreArm: ..." and
# "Arm: ...", PX4 "Preflight Fail: ..." and "Arming denied: ...".
_PREARM_PREFIXES = ("prearm", "arm:", "preflight fail", "arming denied")
_PREARM_TEXTS_S = 10.0  # how long a pre-arm STATUSTEXT stays part of the reason (wall s)
# ArduPilot's EKF may give GUIDED its position: attitude, horizontal and vertical velocity,
# relative and absolute horizontal and absolute vertical position, and not in constant
# position mode (no GPS yet).
_EKF_POSITION = (
    mav.EKF_ATTITUDE | mav.EKF_VELOCITY_HORIZ | mav.EKF_VELOCITY_VERT | mav.EKF_POS_HORIZ_REL
    | mav.EKF_POS_HORIZ_ABS | mav.EKF_POS_VERT_ABS
)  # fmt: skip
_RANGE_FRESH_S = 0.5
_ROUND_TRIPS = 8  # TIMESYNC round trips kept for the link's delay
_RATE_WINDOW_S = 2.0  # wall seconds between the samples of the autopilot's clock rate
_REBOOT_JUMP_S = 1.0  # a boot clock this far back ...
_REBOOT_RUN = 5  # ... in this many messages in a row, each newer than the last: a restart
_STAMPED = frozenset({"LOCAL_POSITION_NED", "ATTITUDE", "GLOBAL_POSITION_INT"})
_DOWNWARD = mav.MAV_SENSOR_ROTATION_PITCH_270
_NAN = math.nan


def mode_name(kind: AutopilotKind, custom_mode: int) -> str:
    if kind is AutopilotKind.PX4:
        main, sub = (custom_mode >> 16) & 0xFF, (custom_mode >> 24) & 0xFF
        return PX4_MODES.get((main, sub), PX4_MODES.get((main, 0), f"PX4({main},{sub})"))
    return ARDUPILOT_MODES.get(custom_mode, f"MODE({custom_mode})")


def body_velocity(v_north: float, v_east: float, yaw_rad: float) -> tuple[float, float]:
    """NED horizontal velocity → (forward, right) in the yaw-rotated body frame."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    return v_north * c + v_east * s, -v_north * s + v_east * c


def _kind_of(autopilot: int) -> AutopilotKind | None:
    if autopilot == mav.MAV_AUTOPILOT_PX4:
        return AutopilotKind.PX4
    if autopilot == mav.MAV_AUTOPILOT_ARDUPILOTMEGA:
        return AutopilotKind.ARDUPILOT
    return None


class TelemetryState:
    """Newest vehicle telemetry and link liveness (see the module docstring)."""

    def __init__(self, link_timeout_s: float, clock_speed: float = 1.0) -> None:
        self.link_timeout_s = link_timeout_s  # the autopilot's seconds
        self.clock_speed = clock_speed  # autopilot seconds per wall second, until measured
        self.clock_rate: float | None = None  # measured from time_boot_ms
        self._rate_anchor: tuple[float, float] | None = None  # (boot_s, now_s)
        self.last_message_s = -math.inf  # when the newest message arrived (the caller's clock)
        self.newest_stamp_s = -math.inf  # the autopilot's newest time_boot_ms, s
        self._newest: dict[str, float] = {}  # ... per message kind
        self._behind: dict[str, list[float]] = {}  # stamps far behind the newest, in a row
        self.reboots = 0
        self.info: VehicleInfo | None = None
        self.custom_mode: int | None = None
        self.mode = ""
        self.armed = False
        self.landed = LandedState.UNDEFINED
        self.link_ok = False
        self._mode_due = False  # heard again: the next HEARTBEAT reports its mode, even unchanged
        self.last_heartbeat_s = -math.inf
        self.heartbeats = 0
        self.boot_s = _NAN
        self.local_ned = (_NAN, _NAN, _NAN)
        self.vel_ned = (_NAN, _NAN, _NAN)
        self.origin_ned: tuple[float, float, float] | None = None
        self.yaw_rad = self.roll_rad = self.pitch_rad = _NAN
        self.relative_alt_m = _NAN
        self.home_amsl_m = _NAN
        self.range_m, self.range_s = _NAN, -math.inf
        self.battery = _NAN
        self.received_s = _NAN
        self.position_updates = 0
        self.prearm_ok: bool | None = None  # SYS_STATUS health MAV_SYS_STATUS_PREARM_CHECK
        self.ekf_flags: int | None = None  # EKF_STATUS_REPORT (ArduPilot)
        self.prearm_texts: list[tuple[float, str]] = []  # (when, STATUSTEXT), newest last
        self.round_trips_s: list[float] = []  # the last TIMESYNC round trips (wall s)

    # -- messages ---------------------------------------------------------------------
    def on_message(self, msg: Any, now_s: float) -> list[VehicleEvent]:
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            return self._heartbeat(msg, now_s)
        if self.info is not None and msg.get_srcSystem() != self.info.system_id:
            return []
        stamp = _boot_stamp(msg) if kind in _STAMPED else None
        if stamp is None and self._confirming():
            return []  # a restart is being confirmed: its state messages wait for it
        events: list[VehicleEvent] = []
        if stamp is not None:
            verdict, events = self._stamped(kind, stamp, now_s)
            if verdict == "stale":
                return []  # a duplicate, a reordered or a replayed message: nothing new
        elif self.newest_stamp_s == -math.inf:
            self.last_message_s = now_s  # an autopilot without stamped telemetry
        events = self._back(now_s, kind) + events if self.last_message_s == now_s else events
        if kind == "STATUSTEXT":
            return events + self._statustext(msg, now_s)
        if kind == "EVENT":
            return events + self._event(msg, now_s)
        handler = _TELEMETRY.get(kind)
        if handler is not None:
            handler(self, msg, now_s)
        return events

    def _stamped(self, kind: str, stamp: float, now_s: float) -> tuple[str, list[VehicleEvent]]:
        """Liveness from the autopilot's own clock: only a message newer than any before of
        its kind shows that the autopilot is heard now. A run of messages far behind the
        newest, each newer than the last, is a restart."""
        newest = self._newest.get(kind, -math.inf)
        behind = self._behind.setdefault(kind, [])
        if stamp > newest:
            unseen = self._unseen_outage(kind, stamp, now_s)
            self._newest[kind] = stamp
            self.newest_stamp_s = max(self.newest_stamp_s, stamp)
            self.last_message_s = now_s
            behind.clear()
            if kind == "LOCAL_POSITION_NED":
                self._rate_sample(stamp, now_s)
            return "fresh", unseen
        if stamp >= newest - _REBOOT_JUMP_S or (behind and stamp <= behind[-1]):
            return "stale", []
        behind.append(stamp)
        if len(behind) < _REBOOT_RUN:
            return "stale", []
        self.reboots += 1
        self._newest = {kind: stamp}
        self._behind = {}
        self.newest_stamp_s = stamp
        self.last_message_s = now_s
        self._rate_anchor = (stamp, now_s)
        text = f"the autopilot restarted (boot clock {newest:.1f} s -> {stamp:.1f} s)"
        return "fresh", [VehicleEvent(EventKind.REBOOTED, text, now_s)]

    def _unseen_outage(self, kind: str, stamp: float, now_s: float) -> list[VehicleEvent]:
        """LINK_LOST and LINK_BACK at once when the autopilot's own clock ran more than
        ``link_timeout_s`` since the last message heard, the link still counted up: a silence
        measured at the pace from before it, by an autopilot that sped up during it (a SITL
        on a loaded machine: 4.7 wall s of silence at a pace of 0.1 read 0.47 s, while it ran
        1.5 s of its time and its offboard-loss hold came in it)."""
        gap = stamp - self.newest_stamp_s
        if not (self.link_ok and math.isfinite(gap) and gap > self.link_timeout_s):
            return []
        text = (f"no message from the autopilot for {gap:.2f} s of its clock (seen from its "
                "next message)")  # fmt: skip
        lost = VehicleEvent(EventKind.LINK_LOST, text, now_s)
        self.link_ok = False
        return [lost, *self._back(now_s, kind)]

    def _confirming(self) -> bool:
        """Stamps far behind the newest have arrived and no fresh one since: a restart, or
        replayed traffic. Until that is decided (a few messages), unstamped messages (a
        HEARTBEAT saying disarmed, a landed state) are dropped: a restarted autopilot must
        not read as a landing."""
        return any(self._behind.values())

    def _back(self, now_s: float, what: str) -> list[VehicleEvent]:
        if self.link_ok or self.heartbeats == 0 or self.info is None:
            return []
        self.link_ok = True
        self._mode_due = True
        return [VehicleEvent(EventKind.LINK_BACK, f"the autopilot heard again ({what})", now_s)]

    def _rate_sample(self, stamp: float, now_s: float) -> None:
        """The autopilot's clock rate, over windows of ``_RATE_WINDOW_S`` wall seconds."""
        anchor = self._rate_anchor
        if anchor is None:
            self._rate_anchor = (stamp, now_s)
        elif now_s - anchor[1] >= _RATE_WINDOW_S:
            rate = (stamp - anchor[0]) / (now_s - anchor[1])
            if 0.01 < rate < 100.0:
                self.clock_rate = rate
            self._rate_anchor = (stamp, now_s)

    @property
    def rate(self) -> float:
        """Autopilot seconds per wall second (measured, else the nominal speed)."""
        return self.clock_rate if self.clock_rate is not None else self.clock_speed

    def round_trip(self, seconds: float) -> None:
        """One TIMESYNC round trip (wall seconds, from our request to its answer)."""
        if math.isfinite(seconds) and seconds >= 0.0:
            self.round_trips_s = [*self.round_trips_s[-(_ROUND_TRIPS - 1) :], seconds]

    @property
    def link_delay_s(self) -> float:
        """The link's one-way delay in the autopilot's seconds: half the median of the last
        round trips (a late answer on a busy loop moves it little), 0 before the first."""
        if not self.round_trips_s:
            return 0.0
        return 0.5 * statistics.median(self.round_trips_s) * self.rate

    def _heartbeat(self, msg: Any, now_s: float) -> list[VehicleEvent]:
        kind = _kind_of(int(msg.autopilot))
        if kind is None or msg.type == mav.MAV_TYPE_GCS:
            return []
        sysid, compid = msg.get_srcSystem(), msg.get_srcComponent()
        if self.info is None:
            self.info = VehicleInfo(kind, sysid, compid, int(msg.type))
        elif (sysid, compid) != (self.info.system_id, self.info.component_id):
            return []
        if self._confirming():
            return []
        events: list[VehicleEvent] = []
        self.heartbeats += 1
        self.last_heartbeat_s = now_s
        unstamped = self.newest_stamp_s == -math.inf  # else liveness is the stamps'
        if unstamped:
            self.last_message_s = now_s
        custom = int(msg.custom_mode)
        name = mode_name(self.info.autopilot, custom)
        if self.heartbeats == 1:
            self.link_ok = True
        elif unstamped:  # liveness is the HEARTBEAT's: "back" first, its mode just after
            events += self._back(now_s, f"HEARTBEAT, {name}")
        if custom != self.custom_mode or self._mode_due:  # after an outage: said again
            self._mode_due = False
            self.custom_mode = custom
            self.mode = name
            events.append(VehicleEvent(EventKind.MODE, self.mode, now_s))
        armed = bool(msg.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)
        if armed != self.armed:
            self.armed = armed
            kind_ = EventKind.ARMED if armed else EventKind.DISARMED
            events.append(VehicleEvent(kind_, self.mode, now_s))
        return events

    def _statustext(self, msg: Any, now_s: float) -> list[VehicleEvent]:
        text = str(msg.text).rstrip("\x00")
        severity = int(msg.severity)
        events = [VehicleEvent(EventKind.STATUSTEXT, text, now_s, severity)]
        if text.lower().startswith(_PREARM_PREFIXES):
            self.prearm_texts = [(t, x) for t, x in self.prearm_texts if x != text][-4:]
            self.prearm_texts.append((now_s, text))
        lower = text.lower()
        if any(w in lower for w in _FAILSAFE_WORDS) and not any(w in lower for w in _NOT_FAILSAFE):
            events.append(VehicleEvent(EventKind.FAILSAFE, text, now_s, severity))
        return events

    def _event(self, msg: Any, now_s: float) -> list[VehicleEvent]:
        """A PX4 event, in the words of its metadata: said as a STATUSTEXT would be, and
        an arming check's failure kept as a pre-arm reason."""
        from gcs.mavlink.px4_events import default_catalog, severity_of

        decoded = default_catalog().decode(int(msg.id), bytes(bytearray(msg.arguments)))
        if decoded.summary:
            return []  # the checks' bookkeeping: each failing check comes as its own event
        severity = severity_of(int(msg.log_levels))
        events = [VehicleEvent(EventKind.STATUSTEXT, decoded.message, now_s, severity)]
        if decoded.group == "arming_check":
            text = f"Preflight Fail: {decoded.message}"
            self.prearm_texts = [(t, x) for t, x in self.prearm_texts if x != text][-4:]
            self.prearm_texts.append((now_s, text))
        if decoded.name.startswith("commander_failsafe_enter"):
            events.append(VehicleEvent(EventKind.FAILSAFE, decoded.message, now_s, severity))
        return events

    def readiness(self, *, position: bool, prearm: bool) -> str | None:
        """None when the autopilot reports itself ready, else why not (one line).

        ``position``: the autopilot has a position: its EKF_STATUS_REPORT says so when it
        sends one (ArduPilot), else a LOCAL_POSITION_NED has come (ArduPilot sends none
        before its EKF uses GPS; PX4 sends no EKF report).
        ``prearm``: SYS_STATUS health carries MAV_SYS_STATUS_PREARM_CHECK (PX4 reports it
        only there, not in the present or enabled masks; ArduPilot in all three)."""
        flags = self.ekf_flags
        no_position = flags is not None and (
            flags & _EKF_POSITION != _EKF_POSITION or flags & mav.EKF_CONST_POS_MODE
        )
        if position and no_position:
            return f"the EKF has no position yet (EKF_STATUS_REPORT flags {flags:#x})"
        if position and flags is None and self.position_updates == 0:
            return "no position yet (no LOCAL_POSITION_NED)"
        if prearm and self.prearm_ok is None:
            return "no SYS_STATUS yet: pre-arm state unknown"
        if prearm and not self.prearm_ok:
            return "pre-arm checks failing (SYS_STATUS)"
        return None

    def prearm_failures(self, now_s: float) -> list[str]:
        """The autopilot's recent STATUSTEXTs about why it will not arm, oldest first."""
        return [text for t, text in self.prearm_texts if now_s - t <= _PREARM_TEXTS_S]

    def silence_s(self, now_s: float) -> float:
        """How long the autopilot has been silent, in the autopilot's seconds."""
        return (now_s - self.last_message_s) * self.rate

    def check_link(self, now_s: float) -> list[VehicleEvent]:
        """LINK_LOST once the autopilot has been silent for ``link_timeout_s`` (its time)."""
        silent = self.silence_s(now_s)
        if self.link_ok and silent > self.link_timeout_s:
            self.link_ok = False
            text = f"no message from the autopilot for {silent:.2f} s (its clock)"
            return [VehicleEvent(EventKind.LINK_LOST, text, now_s)]
        return []

    # -- telemetry out ----------------------------------------------------------------
    def snapshot(self, now_s: float) -> VehicleTelemetry:
        n, e, d = self.local_ned
        o = self.origin_ned if self.origin_ned is not None else self.local_ned
        vn, ve, vd = self.vel_ned
        forward, right = body_velocity(vn, ve, self.yaw_rad)
        fresh_range = now_s - self.range_s <= _RANGE_FRESH_S
        range_m = self.range_m if fresh_range else _NAN
        # Above home (GLOBAL_POSITION_INT), else above the autopilot's local origin: never
        # "above where we first heard it", which reads 0 after a restart in flight.
        relative = self.relative_alt_m if math.isfinite(self.relative_alt_m) else -d
        altitude = range_m if math.isfinite(range_m) else relative
        in_air = self.landed in (LandedState.IN_AIR, LandedState.TAKEOFF, LandedState.LANDING)
        t = Telemetry(
            stamp_s=self.boot_s, altitude_m=altitude, north_m=n - o[0], east_m=e - o[1],
            yaw_rad=self.yaw_rad, v_forward_m_s=forward, v_right_m_s=right, v_down_m_s=vd,
            armed=self.armed, in_air=in_air, battery_fraction=self.battery, link_ok=self.link_ok,
            roll_rad=self.roll_rad, pitch_rad=self.pitch_rad, link_delay_s=self.link_delay_s,
            ranged=math.isfinite(range_m),
        )  # fmt: skip
        rate = self.clock_rate if self.clock_rate is not None else _NAN
        return VehicleTelemetry(
            t, self.received_s, self.mode, self.landed, relative, range_m, self.local_ned, rate
        )


def _boot_stamp(msg: Any) -> float | None:
    value = getattr(msg, "time_boot_ms", None)
    return None if value is None else float(value) / 1000.0


def _local_position(s: TelemetryState, msg: Any, now_s: float) -> None:
    s.local_ned = (float(msg.x), float(msg.y), float(msg.z))
    s.vel_ned = (float(msg.vx), float(msg.vy), float(msg.vz))
    s.boot_s = msg.time_boot_ms / 1000.0
    if not s.armed or s.origin_ned is None:
        s.origin_ned = s.local_ned  # until arming: where the vehicle stands
    s.received_s = now_s
    s.position_updates += 1


def _attitude(s: TelemetryState, msg: Any, now_s: float) -> None:
    s.yaw_rad = float(msg.yaw) % (2.0 * math.pi)
    s.roll_rad, s.pitch_rad = float(msg.roll), float(msg.pitch)


def _global_position(s: TelemetryState, msg: Any, now_s: float) -> None:
    s.relative_alt_m = msg.relative_alt / 1000.0
    s.home_amsl_m = (msg.alt - msg.relative_alt) / 1000.0


def _extended(s: TelemetryState, msg: Any, now_s: float) -> None:
    s.landed = LandedState(msg.landed_state) if 0 <= msg.landed_state <= 4 else LandedState(0)


def _distance(s: TelemetryState, msg: Any, now_s: float) -> None:
    if msg.orientation != _DOWNWARD:
        return
    d_m = msg.current_distance / 100.0
    if msg.min_distance <= msg.current_distance <= msg.max_distance:
        s.range_m, s.range_s = d_m, now_s


def _battery(s: TelemetryState, msg: Any, now_s: float) -> None:
    if 0 <= msg.battery_remaining <= 100:
        s.battery = msg.battery_remaining / 100.0


def _sys_status(s: TelemetryState, msg: Any, now_s: float) -> None:
    _battery(s, msg, now_s)
    s.prearm_ok = bool(msg.onboard_control_sensors_health & mav.MAV_SYS_STATUS_PREARM_CHECK)


def _ekf_status(s: TelemetryState, msg: Any, now_s: float) -> None:
    s.ekf_flags = int(msg.flags)


_TELEMETRY = {
    "LOCAL_POSITION_NED": _local_position,
    "ATTITUDE": _attitude,
    "GLOBAL_POSITION_INT": _global_position,
    "EXTENDED_SYS_STATE": _extended,
    "DISTANCE_SENSOR": _distance,
    "BATTERY_STATUS": _battery,
    "SYS_STATUS": _sys_status,
    "EKF_STATUS_REPORT": _ekf_status,
}
