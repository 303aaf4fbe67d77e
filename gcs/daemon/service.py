"""The daemon: one asyncio lifetime from video and telemetry to velocity setpoints.

``run_service(config, options)`` opens, in one ``AsyncExitStack``, the flight log, the
vehicle link (its ``.tlog`` tap included), one video source per configured camera and,
when configured, the MQTT bridge; then runs its loops in one ``TaskGroup``, every task
named:

- ``autonomy``: on each new frame of the camera the autonomy asks for (or every
  ``idle_tick_s`` without one) detect → ``Autonomy.step`` → the watchdog's verdict →
  ``vehicle.set_velocity``; vehicle requests go to the ``actions`` queue. Each tick is one
  decision record in the flight log.
- ``actions``: performs take-off, entering velocity control, hold and land, one at a time,
  never blocking a tick; never arms or takes off unless the autonomy asked for it.
- ``vehicle-events``: STATUSTEXT, modes, failsafes, link lost/back → events.
- ``stop``: on the stop event (SIGINT/SIGTERM) performs the configured safe action within
  its deadline, then ends the flight.

The flight ends when the vehicle is on the ground after a landing (or was never flown and
the stop event fires); :class:`ServiceResult` then says how it went.
"""

from __future__ import annotations

import asyncio
import logging
import math
import time
from collections.abc import Awaitable, Callable, Mapping
from contextlib import AsyncExitStack
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from control.autonomy import Autonomy
from control.signals import (
    Authority,
    CameraName,
    Decision,
    Mode,
    Observation,
    Phase,
    Setpoint,
    Telemetry,
    VehicleRequest,
)
from gcs.config import ServiceConfig, to_toml
from gcs.daemon.clock import ScaledClock
from gcs.daemon.perception_config import landing_target, perception_from_config
from gcs.daemon.tap import MavlinkTap
from gcs.daemon.watchdog import Verdict, Watchdog
from gcs.daemon.wiring import build_autonomy, vehicle_config
from gcs.errors import UsageError
from gcs.flightlog import FlightLog, decision_record
from gcs.mqtt import ALL_COMMANDS, MqttBridge, MqttConfig, MqttConfigError, TelemetryRates
from gcs.perception import Sighting
from gcs.pilot import ManualControlSource, MqttPilotSource, PilotMerger, PilotSource
from gcs.vehicle import ManualControl, Vehicle, VehicleError, VehicleEvent, open_vehicle
from gcs.video import Backoff, Frame, FrameSource, open_frame_source

__all__ = ["ServiceOptions", "ServiceResult", "run_service"]

log = logging.getLogger(__name__)

_OURS_MODES = frozenset({"OFFBOARD", "GUIDED"})
_VELOCITY_PHASES = frozenset(
    {Phase.SEARCH, Phase.APPROACH, Phase.SWITCH, Phase.ALIGN, Phase.DESCEND, Phase.LOST}
)


@dataclass
class ServiceOptions:
    """How this run differs from a plain ``helipad run``."""

    speed: float = 1.0  # clock scale (the SITL's --speed)
    autostart: bool = True  # start the mission (take off) as soon as the link is up
    stop: asyncio.Event | None = None  # set by a signal handler: safe action, then end
    connect_timeout_s: float = 20.0
    max_flight_s: float | None = None  # clock seconds; then the safe action
    idle_tick_s: float = 0.1  # clock seconds between ticks when no frame arrives
    seed: int = 0
    pilot_sources: tuple[PilotSource, ...] = ()
    on_tick: Callable[[Decision, Observation | None, Telemetry], None] | None = None
    # called each tick before the pilot is sampled (a simulated pilot watches the camera)
    on_sight: Callable[[CameraName, Observation | None, Telemetry, float], None] | None = None
    on_event: Callable[[str, str], None] | None = None  # (kind, message) for the console
    pad_ne_m: tuple[float, float] | None = None  # the pad, m from the take-off point, if known
    finish: Callable[[], Awaitable[dict[str, object]]] | None = None  # extra summary fields


@dataclass
class ServiceResult:
    flight_dir: Path
    landed: bool
    final_phase: Phase
    flight_s: float
    ticks: int
    events: list[dict[str, Any]] = field(default_factory=list)
    failsafes: list[str] = field(default_factory=list)
    reached: int = 0
    lost: int = 0
    flat_ridges: int = 0
    first_reach: int | None = None
    stopped_by_signal: bool = False
    link_garbage_bytes: int = 0
    error: str | None = None  # the run ended without flying: why
    autonomy_errors: int = 0  # ticks that failed and hovered (each logged with its traceback)
    detector_errors: int = 0  # frames whose detection failed (each logged, "no pad")


class _Flight:
    """The shared state of one run; the loops are its methods."""

    def __init__(
        self,
        cfg: ServiceConfig,
        opts: ServiceOptions,
        flight_log: FlightLog,
        vehicle: Vehicle,
        sources: Mapping[CameraName, FrameSource],
        pilot: PilotMerger,
    ) -> None:
        self.cfg, self.opts, self.log = cfg, opts, flight_log
        self.vehicle, self.sources, self.pilot = vehicle, sources, pilot
        self.clock = ScaledClock(opts.speed, source=self._vehicle_stamp)
        self.autonomy: Autonomy = build_autonomy(cfg, seed=opts.seed)
        self.watchdog = Watchdog(cfg.failsafe, cfg.envelope)
        self.perception = perception_from_config(cfg)
        self.actions: asyncio.Queue[VehicleRequest | str] = asyncio.Queue()
        self.velocity_control = False  # the autopilot is in OFFBOARD / GUIDED for us
        # may the daemon (re-)enter velocity control by itself? After take-off, and after the
        # link returns; not after someone else (a pilot, the autopilot) changed the mode
        self.reenter_allowed = True
        self.link_was_lost = False  # since velocity control was last entered
        self.busy = False  # an action is being performed
        self.took_off = False
        self.landing = False
        self.done = asyncio.Event()
        self.stopped_by_signal = False
        self.last_frame_s: float | None = None  # capture time of the newest frame (clock)
        self.took_off_s: float | None = None  # the frame clock starts at take-off
        self.after_seq: dict[CameraName, int] = dict.fromkeys(CameraName, 0)
        self.ticks = 0
        self.started_s: float | None = None
        self.events: list[dict[str, Any]] = []
        self.failsafes: list[str] = []
        self.last_decision: Decision | None = None
        self.bridge: MqttBridge | None = None
        self.error: str | None = None  # why the run ended without flying, if it did

    def _vehicle_stamp(self) -> tuple[float, float] | None:
        snap = self.vehicle.snapshot()
        stamp, received = snap.telemetry.stamp_s, snap.received_s
        if math.isfinite(stamp) and math.isfinite(received):
            return stamp, received
        return None

    # --- events ----------------------------------------------------------------------

    def event(self, kind: str, message: str, **fields: object) -> None:
        t = self.clock.now_s()
        self.log.write_event(kind, t, message, **fields)
        self.events.append({"kind": kind, "t_s": round(t, 3), "message": message, **fields})
        log.info("%s: %s", kind, message)
        if self.bridge is not None:
            self.bridge.publish_event(kind, t, message=message, **fields)
        if self.opts.on_event is not None:
            self.opts.on_event(kind, message)

    # --- the autonomy tick -------------------------------------------------------------

    async def autonomy_loop(self) -> None:
        if self.opts.autostart:
            result = self.autonomy.start(self.clock.now_s())
            self.event("mission", result.message, ok=result.ok)
        while not self.done.is_set():
            camera = self._camera(self.autonomy.camera)
            frame = await self._next_frame(camera)
            sight = None
            if frame is not None:  # detection off the event loop: the link keeps flowing
                stamp = self._captured_s(frame)
                sight = await asyncio.to_thread(self.perception.look, camera, frame.image, stamp)
            self.tick(sight)
            if sight is not None and self.cfg.link.precision_landing:
                await self._precision_landing(sight)
            await asyncio.sleep(0)

    def _captured_s(self, frame: Frame) -> float:
        """When ``frame`` was captured, in the daemon's clock: the source's own stamp when it
        is the vehicle's time (the SITL's ``X-Timestamp``), else its arrival (decoded)."""
        arrival = self.clock.at_monotonic(frame.arrival_s)
        if frame.source_stamp_s is not None:
            mapped = self.clock.from_vehicle(frame.source_stamp_s)
            # a stamp on another clock (a camera's own) maps far off: the arrival is used;
            # the vehicle clock's offset is a telemetry latency late, hence the tolerance
            if mapped is not None and arrival - 2.0 <= mapped <= arrival + 0.05:
                return min(mapped, arrival)
        return arrival

    async def _precision_landing(self, sight: Sighting) -> None:
        """LANDING_TARGET for the autopilot's own precision landing (``link.precision_landing``)."""
        target = landing_target(sight)
        if target is None or not self.took_off:
            return
        try:
            await self.vehicle.send_landing_target(target)
        except VehicleError as err:
            self.event("vehicle", f"LANDING_TARGET not sent: {err}")

    def _camera(self, wanted: CameraName) -> CameraName:
        if wanted in self.sources:
            return wanted
        return next(iter(self.sources))

    async def _next_frame(self, camera: CameraName) -> Frame | None:
        source = self.sources[camera]
        try:
            async with asyncio.timeout(self.clock.wall_s(self.opts.idle_tick_s)):
                frame = await source.next_frame(self.after_seq[camera])
        except TimeoutError:
            return None
        except Exception as err:  # a finished or broken source: treated as no frame
            self.event("video", f"{camera} source: {err}")
            await self.clock.sleep(self.opts.idle_tick_s)
            return None
        self.after_seq[camera] = frame.seq
        return frame

    def tick(self, sight: Sighting | None) -> None:
        now = self.clock.now_s()
        obs = None if sight is None else sight.observation
        if sight is not None:
            self.last_frame_s = max(sight.stamp_s, self.last_frame_s or -math.inf)
        tel = self.vehicle.latest
        if self.opts.on_sight is not None:
            self.opts.on_sight(self.autonomy.camera, obs, tel, now)
        pilot = self.pilot.sample(now)
        decision = self.autonomy.step(obs, tel, pilot, now)
        airborne = self.took_off and (tel.in_air or not math.isfinite(tel.altitude_m))
        frame_clock = self.last_frame_s
        if self.took_off_s is not None:  # the frame clock starts at take-off
            frame_clock = max(frame_clock or -math.inf, self.took_off_s)
        verdict = self.watchdog.assess(
            now,
            frame_clock,
            tel,
            airborne=airborne and not self.landing,
            camera_needed=decision.mode != Mode.MANUAL,
        )
        sent = self._apply(decision, verdict, tel)
        self.ticks += 1
        self.log.write_decision(
            decision_record(
                decision,
                obs,
                tel,
                now,
                failsafes=sorted(verdict.active),
                streaming=self.vehicle.streaming,
                sent_setpoint=sent,
                frame_s=None if sight is None else sight.stamp_s,
            )
        )
        if self.bridge is not None:
            self.bridge.offer_decision(decision, now)
            self.bridge.offer("pose", tel, now)
            self.bridge.offer("vision", obs if obs is not None else {"found": False}, now)
            self.bridge.offer("state", _state(self, decision, verdict), now)
        if self.opts.on_tick is not None:
            self.opts.on_tick(decision, obs, tel)
        self.last_decision = decision
        self._check_end(decision, tel, now)

    def _apply(self, decision: Decision, verdict: Verdict, tel: Telemetry) -> Setpoint | None:
        """Acts on the tick; returns the setpoint streamed (None: nothing streamed)."""
        for text in decision.events:
            self.event("autonomy", text, phase=str(decision.phase))
        for kind in verdict.started:
            self.failsafes.append(str(kind))
            self.event("failsafe", f"{kind} began", name=str(kind))
        for kind in verdict.ended:
            self.event("failsafe", f"{kind} ended", name=str(kind))
        if not verdict.stream:
            if self.vehicle.streaming:
                self.vehicle.stop_streaming()
                self.velocity_control = False
            return None
        request = verdict.request or decision.request
        if request is not None:
            self._queue(request)
        elif self._wants_velocity(decision, tel):
            self._queue("velocity")
        if self.velocity_control and verdict.request is None:
            sent = verdict.setpoint or decision.setpoint
            self.vehicle.set_velocity(sent)
            return sent
        return None

    def _wants_velocity(self, decision: Decision, tel: Telemetry) -> bool:
        if self.velocity_control or self.busy or not self.took_off or self.landing:
            return False
        if not self.reenter_allowed:
            return False
        flying = decision.phase in _VELOCITY_PHASES or decision.authority == Authority.PILOT
        return flying and tel.in_air and tel.link_ok

    def _queue(self, request: VehicleRequest | str) -> None:
        """Entering velocity control waits its turn; a vehicle request (take-off, hold,
        land: the autonomy's or a failsafe's, possibly asked for once) is never dropped and
        replaces whatever waits, to run after the action in progress."""
        if request == "velocity":
            if self.busy or not self.actions.empty():
                return
        else:
            while not self.actions.empty():
                self.actions.get_nowait()
        self.actions.put_nowait(request)

    def _check_end(self, decision: Decision, tel: Telemetry, now: float) -> None:
        if self.started_s is None and self.took_off:
            self.started_s = now
        on_ground = self.took_off and not tel.in_air and not self.busy
        # landed by us, by the mission, or by the autopilot's own failsafe (then disarmed)
        if on_ground and (decision.phase == Phase.LANDED or self.landing or not tel.armed):
            self.event("flight", "on the ground: flight over", phase=str(decision.phase))
            self.done.set()
        limit = self.opts.max_flight_s
        late = self.started_s is not None and limit is not None and now - self.started_s > limit
        if late and not self.landing:
            self.event("flight", f"flight time limit {limit} s: landing")
            self._queue(VehicleRequest.LAND)

    # --- vehicle actions ---------------------------------------------------------------

    async def actions_loop(self) -> None:
        while True:
            request = await self.actions.get()
            self.busy = True
            try:
                await self._perform(request)
            except VehicleError as err:
                self.event("vehicle", f"{request} failed: {err}")
            finally:
                self.busy = False

    async def _perform(self, request: VehicleRequest | str) -> None:
        v = self.vehicle
        if request == VehicleRequest.TAKEOFF:
            if self.took_off:
                return
            if not await self._cameras_ready():
                return
            altitude = self.autonomy.config.mission.search_altitude_m
            self.event("vehicle", f"arming and taking off to {altitude:g} m")
            await v.take_off(altitude)
            self.took_off = True
            self.took_off_s = self.clock.now_s()
        elif request == "velocity":
            await v.start_velocity_control()
            self.velocity_control = True
            self.link_was_lost = False
            self.event("vehicle", "velocity control: streaming setpoints")
        elif request == VehicleRequest.HOLD:
            self.velocity_control = False
            await v.hold()
            self.event("vehicle", "holding")
        elif request == VehicleRequest.LAND:
            self.velocity_control = False
            self.landing = True
            await v.land()
            self.event("vehicle", "landing")

    async def _cameras_ready(self) -> bool:
        """Wait until every configured camera has delivered a frame (``video.open_timeout_s``
        plus ``read_timeout_s``); a camera that has not is an error that ends the run before
        any arming: a vehicle must not take off blind."""
        video = self.cfg.video
        bound_s = video.open_timeout_s + video.read_timeout_s
        deadline = time.monotonic() + bound_s
        while True:
            silent = [str(c) for c, s in self.sources.items() if s.stats().frames == 0]
            if not silent:
                return True
            if time.monotonic() >= deadline:
                break
            await asyncio.sleep(0.05)
        names = " and ".join(silent)
        self.error = f"no frame from the {names} camera in {bound_s:g} s: not taking off"
        self.event("video", self.error)
        self.done.set()
        return False

    # --- vehicle events and stopping ---------------------------------------------------

    async def vehicle_events_loop(self) -> None:
        async for e in self.vehicle.events():
            self._on_vehicle_event(e)

    def _on_vehicle_event(self, e: VehicleEvent) -> None:
        kind = str(e.kind)
        if kind in ("link_lost", "link_back"):
            self.event("link", e.text or kind, what=kind)
            if kind == "link_lost":
                self.velocity_control = False
                self.link_was_lost = True
            elif not self.landing:
                self.reenter_allowed = True  # resume (never re-arming or taking off)
        elif kind == "mode":
            self.event("vehicle", e.text or kind, what=kind)
            self._on_mode(str(e.text or "").upper())
        elif kind == "garbage":
            self.event("link", e.text or "garbage on the link", what=kind)
        else:
            self.event("vehicle", e.text or kind, what=kind)

    def _on_mode(self, mode: str) -> None:
        """The autopilot changed mode. Ours (OFFBOARD/GUIDED) or during our own action: fine;
        otherwise someone else has the vehicle: stop assuming velocity control, and respect a
        landing (the autopilot's failsafe or a pilot's)."""
        if self.busy or mode in _OURS_MODES:
            return
        if "LAND" in mode or "RTL" in mode:
            self.landing = True
        if not self.velocity_control:
            return  # e.g. PX4's loiter after its take-off: ours to leave
        self.velocity_control = False
        self.reenter_allowed = self.link_was_lost  # a link-loss hold may resume
        if not self.reenter_allowed:
            self.event("vehicle", f"the autopilot left velocity control ({mode}): not resuming")

    async def stop_loop(self) -> None:
        stop = self.opts.stop
        if stop is None:
            await asyncio.Event().wait()
            return
        await stop.wait()
        self.stopped_by_signal = True
        action = self.cfg.failsafe.on_signal
        self.event("signal", f"stop requested: {action}")
        if not self.took_off or not self.vehicle.latest.in_air:
            self.done.set()
            return
        self.velocity_control = False
        try:
            async with asyncio.timeout(self.cfg.failsafe.signal_deadline_s):
                await (self.vehicle.land() if action == "land" else self.vehicle.hold())
            self.event("signal", f"{action} accepted")
        except (TimeoutError, VehicleError) as err:
            self.event("signal", f"{action} not confirmed: {err or 'deadline'}")
        self.done.set()

    async def until_done(self) -> None:
        await self.done.wait()
        raise _FlightOver


def _state(flight: _Flight, decision: Decision, verdict: Verdict) -> dict[str, object]:
    return {
        "phase": str(decision.phase),
        "mode": str(decision.mode),
        "authority": str(decision.authority),
        "camera": str(decision.camera),
        "failsafes": sorted(str(f) for f in verdict.active),
        "streaming": flight.vehicle.streaming,
        "velocity_control": flight.velocity_control,
    }


def mqtt_config(cfg: ServiceConfig) -> MqttConfig | None:
    """The bridge's config from the service config (None: MQTT off)."""
    m = cfg.mqtt
    if not m.url:
        return None
    rate = m.telemetry_rate_hz
    try:
        return MqttConfig.from_url(
            m.url,
            m.vehicle_id,
            topic_root=m.topic_prefix,
            rates=TelemetryRates(pose_hz=rate, state_hz=rate, vision_hz=rate, decision_hz=rate),
            allowed_commands=ALL_COMMANDS if m.accept_commands else frozenset(),
        )
    except MqttConfigError as err:
        raise UsageError(f"--mqtt: {err}") from None


def _pilot_sources(cfg: ServiceConfig) -> list[PilotSource]:
    if not cfg.pilot.joystick:
        return []
    from gcs.pilot.joystick import JoystickConfig, JoystickError, JoystickSource

    p = cfg.pilot
    joy_cfg = JoystickConfig.from_axes(
        p.axes, p.invert, device_index=p.joystick_index, dead_zone=p.dead_zone,
        expo=p.expo, resume_button=p.resume_button,
    )  # fmt: skip
    try:
        return [JoystickSource(joy_cfg)]
    except JoystickError as err:
        raise UsageError(f"joystick: {err}") from None


class _FlightOver(Exception):
    """Ends the task group when the flight is over."""


def _open_sources(cfg: ServiceConfig, stack: AsyncExitStack) -> dict[CameraName, FrameSource]:
    video = cfg.video
    backoff = Backoff(initial_s=video.reconnect_initial_s, max_s=video.reconnect_max_s)
    specs = {CameraName.FORWARD: video.forward, CameraName.DOWN: video.down}
    sources: dict[CameraName, FrameSource] = {}
    for camera, spec in specs.items():
        if spec:
            sources[camera] = open_frame_source(
                spec,
                camera,
                backoff=backoff,
                open_timeout_s=video.open_timeout_s,
                read_timeout_s=video.read_timeout_s,
            )
    return sources


async def run_service(cfg: ServiceConfig, opts: ServiceOptions | None = None) -> ServiceResult:
    """Fly one mission (see the module docstring)."""
    opts = opts or ServiceOptions()
    bridge_cfg = mqtt_config(cfg)
    manual = ManualControlSource(stale_after_s=0.5, resume_button=cfg.pilot.resume_button)
    mqtt_pilot = MqttPilotSource()
    sources: list[PilotSource] = [*_pilot_sources(cfg), manual, *opts.pilot_sources]
    if bridge_cfg is not None:
        sources.append(mqtt_pilot)
    merger = PilotMerger(sources)
    clock_holder: list[ScaledClock] = []

    def on_manual(msg: ManualControl) -> None:
        now = clock_holder[0].now_s() if clock_holder else 0.0
        manual.push_message(msg, now)

    async with AsyncExitStack() as stack:
        flight_log = FlightLog(
            cfg.logging.root,
            config_toml=to_toml(cfg),
            flush_interval_s=cfg.logging.flush_interval_s,
            tlog=cfg.logging.tlog,
        )
        stack.enter_context(flight_log)
        raw_access = cfg.link.backend == "pymavlink"  # MAVSDK handles MANUAL_CONTROL itself
        tap = MavlinkTap(flight_log.write_mavlink) if cfg.logging.tlog else None
        vehicle: Vehicle = await stack.enter_async_context(
            open_vehicle(
                vehicle_config(cfg, speed=opts.speed),
                on_traffic=tap,
                on_manual_control=on_manual if cfg.pilot.manual_control and raw_access else None,
            )
        )
        cameras = _open_sources(cfg, stack)
        for source in cameras.values():
            await stack.enter_async_context(source)
        flight = _Flight(cfg, opts, flight_log, vehicle, cameras, merger)
        clock_holder.append(flight.clock)
        if bridge_cfg is not None:
            flight.bridge = await stack.enter_async_context(
                MqttBridge(bridge_cfg, flight.autonomy, pilot_sink=mqtt_pilot.push,
                           clock=flight.clock.now_s, background=False)
            )  # fmt: skip
        info = await vehicle.wait_connected(opts.connect_timeout_s)
        flight.event("link", f"connected to {info.autopilot} system {info.system_id}")
        if opts.pad_ne_m is not None:
            north, east = opts.pad_ne_m
            flight_log.write_event("pad", 0.0, "pad position", north_m=north, east_m=east)
            flight_log.update_summary(pad={"north_m": north, "east_m": east})
        await _fly(flight)
        result = _result(flight, vehicle)
        if opts.finish is not None:
            extra = await opts.finish()
            flight_log.update_summary(**extra)
        return result


async def _fly(flight: _Flight) -> None:
    try:
        async with asyncio.TaskGroup() as tg:
            tg.create_task(flight.autonomy_loop(), name="autonomy")
            tg.create_task(flight.actions_loop(), name="actions")
            tg.create_task(flight.vehicle_events_loop(), name="vehicle-events")
            tg.create_task(flight.stop_loop(), name="stop")
            tg.create_task(flight.until_done(), name="until-done")
            if flight.bridge is not None:
                tg.create_task(flight.bridge.run(), name="mqtt")
    except* _FlightOver:
        pass
    finally:
        flight.perception.close()


def _result(flight: _Flight, vehicle: Vehicle) -> ServiceResult:
    dev = flight.autonomy.deviation.summary()
    now = flight.clock.now_s()
    started = flight.started_s if flight.started_s is not None else now
    result = ServiceResult(
        flight_dir=flight.log.path,
        landed=flight.took_off and not vehicle.latest.in_air,
        final_phase=flight.autonomy.phase,
        flight_s=round(now - started, 3),
        ticks=flight.ticks,
        events=flight.events,
        failsafes=flight.failsafes,
        reached=int(dev.reached),
        lost=int(dev.lost),
        flat_ridges=int(dev.flat_ridges),
        first_reach=dev.first_reach,
        stopped_by_signal=flight.stopped_by_signal,
        link_garbage_bytes=int(vehicle.counters.bad_bytes),
        error=flight.error,
        autonomy_errors=flight.autonomy.errors,
        detector_errors=flight.perception.errors,
    )
    flight.log.update_summary(
        landed=result.landed,
        final_phase=str(result.final_phase),
        flight_s=result.flight_s,
        reached=result.reached,
        lost=result.lost,
        flat_ridges=result.flat_ridges,
        first_reach=result.first_reach,
        failsafes=result.failsafes,
        stopped_by_signal=result.stopped_by_signal,
        slow_searches={
            "run": flight.perception.deep_runs,
            "adopted": flight.perception.deep_adopted,
        },
        detector_errors=result.detector_errors,
        autonomy_errors=result.autonomy_errors,
        error=flight.error,
        wall_time_unix_s=time.time(),
    )
    return result
