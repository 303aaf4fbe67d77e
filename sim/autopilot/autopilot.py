"""The autopilot: a pure state machine that speaks MAVLink messages in simulated time.

``Autopilot(personality, config, model, rng)`` flies a :class:`~sim.vehicle.VehicleModel`
the way PX4 or ArduPilot would. :meth:`Autopilot.step` takes the simulated time and the
messages that arrived since the last call, and returns the messages the autopilot sends:

1. the vehicle model advances tick by tick (``control_rate_hz``, 50 Hz by default) up to
   ``now_s``; each tick runs land detection, auto-disarm, failsafes and the automatic
   behaviours, picks the vehicle command, and emits the telemetry that is due;
2. the incoming messages are handled at the time reached (COMMAND_ACKs, parameter values,
   ping and timesync replies), and the vehicle command is updated at once;
3. STATUSTEXTs for everything worth saying (the same text at most once per
   ``statustext_repeat_s``), HOME_POSITION when home moves, EXTENDED_SYS_STATE when the
   landed state changes.

Nothing here reads a clock, opens a socket or draws randomness except through ``rng``
(only the wind model needs it). Bytes in and out: :class:`sim.autopilot.link.AutopilotLink`.
Ground truth for the SITL's log: :meth:`Autopilot.truth` and :meth:`Autopilot.pop_events`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from gcs.mavlink.dialect import Message, mav
from sim.autopilot import behaviours
from sim.autopilot.ardupilot import ArduPilot
from sim.autopilot.config import AutopilotConfig
from sim.autopilot.errors import AutopilotConfigError, AutopilotError
from sim.autopilot.failsafe import check_setpoint_loss
from sim.autopilot.firmware import Firmware, Personality
from sim.autopilot.flight import AutopilotEvent, FlightState
from sim.autopilot.geo import GeoOrigin
from sim.autopilot.guidance import Gains, Pose
from sim.autopilot.handlers import handle_message
from sim.autopilot.inputs import LandingTarget
from sim.autopilot.mission_flight import mission_status
from sim.autopilot.missions import MissionStore
from sim.autopilot.modes import ModeSpec
from sim.autopilot.params import ParamStore
from sim.autopilot.px4 import Px4
from sim.autopilot.setpoints import SetpointBounds
from sim.autopilot.streams import StreamScheduler
from sim.autopilot.telemetry import STREAMS, Snapshot
from sim.vehicle import VehicleCommand, VehicleModel, VehicleState

__all__ = ["Autopilot", "AutopilotStats", "AutopilotTruth", "firmware_for"]

_STATUSTEXT_LEN = 50


def firmware_for(personality: Personality) -> Firmware:
    if personality == "px4":
        return Px4()
    if personality == "ardupilot":
        return ArduPilot()
    raise AutopilotConfigError(f"personality must be 'px4' or 'ardupilot', got {personality!r}")


@dataclass
class AutopilotStats:
    ticks: int = 0
    messages_handled: int = 0
    handler_errors: int = 0  # a handler raised: a bug, but never a crash (see events)
    statustexts_suppressed: int = 0


class AutopilotTruth(NamedTuple):
    """What is really going on, for the SITL's ground-truth log."""

    time_s: float
    vehicle: VehicleState
    mode: str
    armed: bool
    landed_state: int
    command: VehicleCommand
    home: Pose
    failsafe: str | None
    landing_target: LandingTarget | None


class Autopilot:
    """A PX4- or ArduPilot-like autopilot flying a vehicle model (see the module docstring)."""

    def __init__(
        self,
        personality: Personality,
        config: AutopilotConfig | None = None,
        model: VehicleModel | None = None,
        rng: np.random.Generator | None = None,
        initial_state: VehicleState | None = None,
    ) -> None:
        self.firmware = firmware_for(personality)
        self.config = config if config is not None else AutopilotConfig()
        self.model = model if model is not None else VehicleModel()
        self.rng = rng
        self._steps_per_tick = self._check_rates()
        state = initial_state if initial_state is not None else self.model.initial_state()
        if state.step_index % self._steps_per_tick:
            raise AutopilotConfigError("initial_state must fall on an autopilot tick")
        self.params = self._boot_params()
        self.streams = self._boot_streams(state.time_s + self.config.control_dt_s)
        gains = Gains.of(self.model.config.loop, self.model.config.airframe.climb_tau_s)
        self.flight = FlightState(
            self.firmware, self.params, self.config, gains, state, self._boot_mode()
        )
        self.missions: MissionStore = self.flight.missions  # flown in AUTO / AUTO.MISSION
        c = self.config
        self.setpoint_bounds = SetpointBounds(
            c.setpoint_max_speed_m_s, c.setpoint_max_yaw_rate_rad_s, c.setpoint_max_distance_m
        )
        self.origin = GeoOrigin(c.origin_lat_deg, c.origin_lon_deg, c.origin_alt_m)
        self.peers: dict[tuple[int, int], float] = {}  # (system, component) -> last heartbeat
        self.stats = AutopilotStats()
        self._text_sent_s: dict[str, float] = {}
        self._landed_state_sent: int | None = None
        self._events_read = 0
        self.flight.command = behaviours.vehicle_command(self.flight, self.time_s)

    def _check_rates(self) -> int:
        ratio = self.model.config.rate_hz / self.config.control_rate_hz
        steps = round(ratio)
        if steps < 1 or abs(ratio - steps) > 1e-9:
            raise AutopilotConfigError(
                f"the vehicle rate ({self.model.config.rate_hz} Hz) must be a whole multiple "
                f"of control_rate_hz ({self.config.control_rate_hz} Hz); 200 and 50 work"
            )
        return steps

    def _boot_params(self) -> ParamStore:
        params = self.firmware.new_params(self.config.system_id)
        for name, value in self.config.param_overrides:
            refusal = params.set(name, value)
            if refusal is not None:
                known = ", ".join(spec.name for spec in params.specs)
                raise AutopilotConfigError(f"param_overrides: {refusal} (known: {known})")
        return params

    def _boot_streams(self, first_s: float) -> StreamScheduler:
        rates = dict.fromkeys(STREAMS, 0.0)
        for name, rate in self.config.stream_rates_hz:
            if name not in STREAMS:
                raise AutopilotConfigError(
                    f"stream_rates_hz: unknown message {name!r} (known: {', '.join(STREAMS)})"
                )
            rates[name] = 0.0 if name in self.firmware.missing_streams else rate
        return StreamScheduler(rates, self.config.control_dt_s, first_s)

    def _boot_mode(self) -> ModeSpec:
        name = self.config.initial_mode or self.firmware.boot_mode
        try:
            return self.firmware.mode(name)
        except KeyError:
            known = ", ".join(spec.name for spec in self.firmware.modes)
            raise AutopilotConfigError(f"initial_mode {name!r} unknown (known: {known})") from None

    # -- views ---------------------------------------------------------------------------

    @property
    def personality(self) -> Personality:
        return self.firmware.personality

    @property
    def state(self) -> VehicleState:
        return self.flight.state

    @property
    def time_s(self) -> float:
        return self.flight.state.time_s

    @property
    def mode(self) -> str:
        return self.flight.mode.name

    @property
    def armed(self) -> bool:
        return self.flight.armed

    @property
    def command(self) -> VehicleCommand:
        return self.flight.command

    @property
    def events(self) -> tuple[AutopilotEvent, ...]:
        return tuple(self.flight.events)

    def pop_events(self) -> list[AutopilotEvent]:
        """Events since the last call (all of them stay in :attr:`events`)."""
        new = self.flight.events[self._events_read :]
        self._events_read = len(self.flight.events)
        return new

    def truth(self) -> AutopilotTruth:
        f = self.flight
        return AutopilotTruth(
            self.time_s, f.state, f.mode.name, f.armed, f.landed_state(), f.command, f.home,
            f.failsafe.kind if f.failsafe is not None else None, f.landing_target,
        )  # fmt: skip

    def snapshot(self) -> Snapshot:
        f, s, vehicle = self.flight, self.flight.state, self.model.config
        return Snapshot(
            self.time_s, s, self.firmware, f.mode, f.armed, f.landed_state(),
            f.failsafe is not None, f.armed or f.arm_refusal(self.time_s) is None, f.home,
            self.origin, self.config.unix_time_at_boot_s,
            self.model.ground.surface_down_m(s.north_m, s.east_m),
            vehicle.battery.capacity_mah, vehicle.airframe.weight_n, self.config.system_id,
            mission_status(f),
        )  # fmt: skip

    # -- the step ------------------------------------------------------------------------

    def step(self, now_s: float, incoming: Sequence[Message] = ()) -> list[Message]:
        """Advance to ``now_s`` (simulated seconds since boot), then handle ``incoming``."""
        if not math.isfinite(now_s):
            raise AutopilotError(f"now_s must be a finite time, got {now_s}")
        out: list[Message] = []
        target = math.floor(now_s / self.config.control_dt_s + 1e-6)
        while self.state.step_index // self._steps_per_tick < target:
            self._tick(out)
        for msg in incoming:
            self._handle(msg, out)
        self.flight.command = behaviours.vehicle_command(self.flight, self.time_s)
        self._flush(out)
        return out

    def _tick(self, out: list[Message]) -> None:
        f = self.flight
        f.state = self.model.advance(f.state, f.command, self._steps_per_tick, self.rng)
        now = self.time_s
        f.detect_ground(now)
        f.auto_disarm(now)
        check_setpoint_loss(f, now)
        behaviours.progress(f, now)
        f.command = behaviours.vehicle_command(f, now)
        self.stats.ticks += 1
        due = self.streams.due(now)
        if due:
            snapshot = self.snapshot()
            out.extend(STREAMS[name][1](snapshot) for name in due)
        self._flush(out)

    def _handle(self, msg: Message, out: list[Message]) -> None:
        self.stats.messages_handled += 1
        try:
            out.extend(handle_message(self, msg))
        except Exception as error:
            self.stats.handler_errors += 1
            self.flight.event(self.time_s, "error", f"{msg.get_type()}: {error!r}")

    def _flush(self, out: list[Message]) -> None:
        f = self.flight
        for severity, text in f.notices:
            self._statustext(severity, text, out)
        f.notices.clear()
        out.extend(f.mission_out)
        f.mission_out.clear()
        snapshot = None
        if f.home_changed:
            f.home_changed = False
            snapshot = self.snapshot()
            out.append(STREAMS["HOME_POSITION"][1](snapshot))
        landed_state = f.landed_state()
        if landed_state != self._landed_state_sent:
            self._landed_state_sent = landed_state
            snapshot = snapshot or self.snapshot()
            out.append(STREAMS["EXTENDED_SYS_STATE"][1](snapshot))

    def _statustext(self, severity: int, text: str, out: list[Message]) -> None:
        now = self.time_s
        last = self._text_sent_s.get(text)
        if last is not None and now - last < self.config.statustext_repeat_s:
            self.stats.statustexts_suppressed += 1
            return
        self._text_sent_s[text] = now
        raw = text.encode("ascii", errors="replace")[:_STATUSTEXT_LEN]
        out.append(mav.MAVLink_statustext_message(severity, raw, 0, 0))
