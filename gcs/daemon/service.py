"""The daemon: one asyncio lifetime from video and telemetry to velocity setpoints.

``run_service(config, options)`` opens, in one ``AsyncExitStack``, the flight log, the
vehicle link (its ``.tlog`` tap included), one video source per configured camera and,
when configured, the MQTT bridge; then runs its loops in one ``TaskGroup``, every task
named:

- ``autonomy``: on each new frame of the camera the autonomy asks for (or every
  ``idle_tick_s`` without one) detect → ``Autonomy.step`` → the watchdog's verdict →
  ``vehicle.set_velocity``; vehicle requests go to the ``actions`` queue. Each tick is one
  decision record in the flight log.
- ``actions``: performs what the flight supervisor (``gcs.supervisor``) decides: take-off,
  entering velocity control, hold and land, one at a time, never blocking a tick; never
  arms or takes off unless the autonomy asked for it.
- ``vehicle-events``: STATUSTEXT, modes, failsafes, link lost/back, restarts → events, and
  to the supervisor.
- ``stop``: on the stop event (SIGINT/SIGTERM) performs the configured safe action within
  its deadline, then ends the flight.
- ``mqtt`` and ``web`` (when configured): the MQTT bridge and the operator console. Both
  take commands through one :class:`~gcs.mqtt.CommandDesk` (same checks, replies and
  ``command`` events in the flight log), and the control path only hands them references
  (O(1) offers); each serialises and sends on its own task, dropping what it could not send.
  The console is bound and its task started before the link opens, and the cameras are
  opened before it too: while the daemon waits for the autopilot its status says
  "connecting", the desk refuses every command (``_Run``) and the console shows both
  cameras with what the vision finds on them (``_Preview``: a perception of its own, at
  most ``web.camera_fps`` a camera, dropped when the flight begins); once the autopilot
  answers, the same console shows the flight.

Who has the vehicle is the supervisor's alone: the daemon feeds it every tick, mode change,
link loss and action outcome, performs the actions it returns and streams only what its
``stream`` allows. The flight ends when the supervisor is ``done`` (on the ground after
flying, or the autopilot restarted), or was never flown and the stop event fires;
:class:`ServiceResult` then says how it went.
"""

from __future__ import annotations

import asyncio
import logging
import math
import time
from collections.abc import Awaitable, Callable, Mapping
from contextlib import AsyncExitStack, suppress
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from control.autonomy import Autonomy, CommandResult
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
    slowed,
)
from gcs.config import ServiceConfig, to_toml
from gcs.daemon.clock import ScaledClock, captured_at
from gcs.daemon.perception_config import landing_target, perception_from_config
from gcs.daemon.tap import MavlinkTap
from gcs.daemon.watchdog import Verdict, Watchdog
from gcs.daemon.wiring import build_autonomy, load_policy, vehicle_config
from gcs.errors import UsageError
from gcs.flightlog import FlightLog, decision_record
from gcs.mqtt import (
    ALL_COMMANDS,
    CommandDesk,
    CommandReply,
    MqttBridge,
    MqttConfig,
    MqttConfigError,
    TelemetryRates,
)
from gcs.perception import Sighting
from gcs.pilot import ManualControlSource, MqttPilotSource, PilotMerger, PilotSource
from gcs.supervisor import (
    Action,
    ActionDone,
    ActionFailed,
    Event,
    FailsafeText,
    LinkBack,
    LinkLost,
    ModeSeen,
    Rebooted,
    Request,
    Resume,
    State,
    Stop,
    Stream,
    Supervisor,
    Tick,
)
from gcs.urls import listen_address
from gcs.vehicle import (
    AutopilotKind,
    EventKind,
    ManualControl,
    Vehicle,
    VehicleError,
    VehicleEvent,
    open_vehicle,
)
from gcs.video import Backoff, Frame, FrameSource, FrameStats, open_frame_source
from gcs.web import ConsoleFeed, MessageStore, WebConsole, WebOptions, new_token

__all__ = ["ServiceOptions", "ServiceResult", "StoppedBeforeFlight", "run_service"]

log = logging.getLogger(__name__)

_VELOCITY_PHASES = frozenset(
    {Phase.SEARCH, Phase.APPROACH, Phase.SWITCH, Phase.ALIGN, Phase.DESCEND, Phase.LOST}
)


class StopRequest(asyncio.Event):
    """A stop (``ServiceOptions.stop``) that says who asked: a signal's name, say."""

    by = "a stop request"

    def request(self, by: str) -> None:
        self.by = by
        self.set()


@dataclass
class ServiceOptions:
    """How this run differs from a plain ``helipad run``."""

    speed: float = 1.0  # clock scale (the SITL's --speed)
    autostart: bool = True  # start the mission (take off) as soon as the link is up
    stop: asyncio.Event | None = None  # set by a signal handler: safe action, then end
    connect_timeout_s: float | None = None  # None: the config's link.connect_timeout_s
    max_flight_s: float | None = None  # clock seconds; then the safe action, and
    limit_grace_s: float = 60.0  # this much more with no landing reported: the flight ends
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
    stopped_by: str | None = None  # what asked for the stop (e.g. "SIGTERM")
    link_garbage_bytes: int = 0
    error: str | None = None  # the run ended without flying, or the autopilot restarted: why
    autonomy_errors: int = 0  # ticks that failed and hovered (each logged with its traceback)
    detector_errors: int = 0  # frames whose detection failed (each logged, "no pad")
    supervisor: str = "grounded"  # the supervisor's last state, and why
    supervisor_reason: str = ""
    resumes: int = 0  # times a person gave the vehicle back
    taken_over: str | None = None  # the autopilot's failsafe or someone else had it: why


class _Run:
    """One run as its events, the console and the command desk see it: while the daemon
    waits for the autopilot, a "connecting" status, the cameras' health and every command
    refused; once the link is up, the flight's own (``flight``)."""

    def __init__(self, cfg: ServiceConfig, opts: ServiceOptions, flight_log: FlightLog) -> None:
        self.cfg, self.opts, self.log = cfg, opts, flight_log
        self.timeout_s = opts.connect_timeout_s or cfg.link.connect_timeout_s
        self.since = time.monotonic()  # when the daemon began waiting for the autopilot
        self.flight: _Flight | None = None
        self.events: list[dict[str, Any]] = []
        self.bridge: MqttBridge | None = None
        self.feed: ConsoleFeed | None = None
        self.console_url: str | None = None
        self.sources: Mapping[CameraName, FrameSource] = {}  # opened before the link

    def now_s(self) -> float:
        """The flight's clock; 0 before the flight (what is said while connecting)."""
        return 0.0 if self.flight is None else self.flight.clock.now_s()

    def event(self, kind: str, message: str, **fields: object) -> None:
        t = self.now_s()
        self.log.write_event(kind, t, message, **fields)
        self.events.append({"kind": kind, "t_s": round(t, 3), "message": message, **fields})
        log.info("%s: %s", kind, message)
        if self.bridge is not None:
            self.bridge.publish_event(kind, t, message=message, **fields)
        if self.feed is not None:
            self.feed.event(kind, t, message, fields)
        if self.opts.on_event is not None:
            self.opts.on_event(kind, message)

    def audit_command(self, transport: str, reply: CommandReply) -> None:
        """Every command's reply, whichever transport carried it, in the flight log."""
        said = f": {reply.message}" if reply.message else ""
        self.event(
            "command",
            f"{reply.command} over {transport}: {reply.code.value}{said}",
            command=reply.command,
            transport=transport,
            code=reply.code.value,
            id=reply.request_id,
        )

    def waiting(self) -> dict[str, object]:
        """What the daemon waits on, for how long so far, and for how long at most."""
        waited = time.monotonic() - self.since
        return {"url": self.cfg.link.connect, "waited_s": round(waited, 1),
                "timeout_s": self.timeout_s}  # fmt: skip

    def command(self, name: str, args: Mapping[str, object], now_s: float) -> CommandResult:
        if self.flight is not None:
            return self.flight.command(name, args, now_s)
        w = self.waiting()
        return CommandResult(False, f"no vehicle yet: waiting for the autopilot on {w['url']} "
                             f"({w['waited_s']:.0f} s of {w['timeout_s']:g} s)")  # fmt: skip

    def console_status(self) -> dict[str, object]:
        if self.flight is not None:
            return self.flight.console_status()
        video = {str(c): _video_health(s.stats()) for c, s in self.sources.items()}
        return {"state": "connecting", "phase": "connecting", "connecting": self.waiting(),
                "failsafes": [], "video": video}  # fmt: skip

    def latest_frame(self, camera: CameraName) -> Frame | None:
        source = self.sources.get(camera)
        return None if source is None else source.latest()


class _Preview:
    """The vision on the cameras while the daemon waits for the autopilot, for the console
    alone: each camera's newest frame looked at, at most ``fps`` a second, and offered to the
    feed like a flight's. Its perception is its own (the flight starts cold, as without the
    console), and it stops when the flight begins; a frame it could not look at is skipped."""

    def __init__(self, run: _Run, feed: ConsoleFeed, fps: float) -> None:
        self.run, self.feed, self.period_s = run, feed, 1.0 / max(fps, 0.1)
        self.perception = perception_from_config(run.cfg)
        self._one_at_a_time = asyncio.Lock()  # one perception: one look at a time
        self._task: asyncio.Task[None] | None = None

    def start(self) -> None:
        self._task = asyncio.create_task(self._all(), name="preview")

    async def stop(self) -> None:
        if self._task is not None:
            await _cancel(self._task)
            self._task = None
        self.perception.close()

    async def _all(self) -> None:
        async with asyncio.TaskGroup() as tg:
            for camera, source in self.run.sources.items():
                tg.create_task(self._camera(camera, source), name=f"preview-{camera}")

    async def _camera(self, camera: CameraName, source: FrameSource) -> None:
        after = 0
        while True:
            try:
                frame = await source.next_frame(after)
            except Exception:  # a finished or broken source: its health says why
                await asyncio.sleep(1.0)
                continue
            after = frame.seq
            started = time.monotonic()
            try:
                async with self._one_at_a_time:
                    sight = await asyncio.to_thread(
                        self.perception.look, camera, frame.image, frame.arrival_s
                    )
            except Exception as err:
                log.debug("preview: %s frame %d not looked at: %s", camera, frame.seq, err)
            else:
                self.feed.offer_sight(camera, frame, sight.detection)
            await asyncio.sleep(max(0.0, started + self.period_s - time.monotonic()))


class _Flight:
    """The shared state of one run once the autopilot has answered; the loops are its
    methods."""

    def __init__(
        self,
        run: _Run,
        vehicle: Vehicle,
        sources: Mapping[CameraName, FrameSource],
        pilot: PilotMerger,
    ) -> None:
        self.run = run
        cfg, opts = run.cfg, run.opts
        self.cfg, self.opts, self.log = cfg, opts, run.log
        self.vehicle, self.sources, self.pilot = vehicle, sources, pilot
        self.clock = ScaledClock(opts.speed, source=self._vehicle_stamp)
        self.autonomy: Autonomy = build_autonomy(cfg, seed=opts.seed)
        self.watchdog = Watchdog(cfg.failsafe, cfg.envelope)
        self.perception = perception_from_config(cfg)
        self.supervisor = Supervisor()
        self.actions: asyncio.Queue[Action] = asyncio.Queue()
        self._action_task: asyncio.Task[None] | None = None
        self._limit_land = False  # the flight time limit asks for a landing
        self._resume_pressed = False  # the pilot's resume button, last tick
        self.done = asyncio.Event()
        self.stopped_by_signal = False
        self.stopped_by: str | None = None
        self.last_frame_s: float | None = None  # capture time of the newest frame (clock)
        self.took_off_s: float | None = None  # the frame clock starts at take-off
        self.after_seq: dict[CameraName, int] = dict.fromkeys(CameraName, 0)
        self.ticks = 0
        self.started_s: float | None = None
        self.failsafes: list[str] = []
        self.last_decision: Decision | None = None
        self.last_failsafes: list[str] = []
        self.error: str | None = None  # why the run ended without flying, if it did

    def _vehicle_stamp(self) -> tuple[float, float, float] | None:
        snap = self.vehicle.snapshot()
        stamp, received = snap.telemetry.stamp_s, snap.received_s
        if math.isfinite(stamp) and math.isfinite(received):
            return stamp, received, snap.clock_rate
        return None

    @property
    def bridge(self) -> MqttBridge | None:
        return self.run.bridge

    @property
    def feed(self) -> ConsoleFeed | None:
        return self.run.feed

    @property
    def took_off(self) -> bool:
        return self.supervisor.took_off

    @property
    def landing(self) -> bool:
        return self.supervisor.state is State.LANDING

    # --- the supervisor ---------------------------------------------------------------

    def supervise(self, event: Event) -> None:
        """Feed the supervisor; log what changed; perform what it decides."""
        was = self.supervisor.state
        actions = self.supervisor.on(event)
        for note in self.supervisor.notes:
            self.event("supervisor", note, state=str(self.supervisor.state))
        for action in actions:
            if action is Action.CANCEL:
                if self._action_task is not None:
                    self._action_task.cancel()
                while not self.actions.empty():
                    self.actions.get_nowait()
            elif action is Action.STOP_STREAM:
                self.vehicle.stop_streaming()  # commands no mode
            else:
                self.actions.put_nowait(action)
        if self.supervisor.state is State.DONE and was is not State.DONE:
            reason = self.supervisor.reason
            if self.supervisor.rebooted:
                self.error = f"{reason}: the flight did not end in a landing"
            elif self.supervisor.took_off and not self.supervisor.airborne:
                self.error = f"the take-off was accepted but the vehicle {reason}"
            self.event("flight", f"{reason}: flight over", phase=str(self.autonomy.phase))
            self.done.set()

    # --- events ----------------------------------------------------------------------

    def event(self, kind: str, message: str, **fields: object) -> None:
        self.run.event(kind, message, **fields)

    def console_status(self) -> dict[str, object]:
        """The flight's state for the console (JSON values; called off the tick)."""
        d = self.last_decision
        snap = self.vehicle.snapshot()
        tel, counters, info = snap.telemetry, self.vehicle.counters, self.vehicle.info
        age = asyncio.get_running_loop().time() - snap.received_s
        return {
            "state": "connected",
            "phase": str(self.autonomy.phase),
            "mode": str(d.mode if d is not None else self.autonomy.mode),
            "authority": str(d.authority if d is not None else self.autonomy.authority),
            "camera": str(d.camera if d is not None else self.autonomy.camera),
            "supervisor": str(self.supervisor.state),
            "supervisor_reason": self.supervisor.reason,
            "failsafes": list(self.last_failsafes),
            "streaming": self.vehicle.streaming,
            "took_off": self.took_off,
            "geofence_radius_m": self.autonomy.config.arbiter.envelope.geofence_radius_m,
            "ticks": self.ticks,
            "t_s": round(self.clock.now_s(), 3),
            "link": {
                "ok": tel.link_ok,
                "autopilot": None if info is None else str(info.autopilot),
                "system_id": None if info is None else info.system_id,
                "mode": snap.mode,
                "telemetry_age_s": round(age, 3) if math.isfinite(age) else None,
                "delay_s": round(tel.link_delay_s, 4),
                "messages_in": counters.messages_in,
                "heartbeats_in": counters.heartbeats_in,
                "bad_bytes": counters.bad_bytes,
            },
            "video": {str(c): _video_health(s.stats()) for c, s in self.sources.items()},
            "mqtt": {
                "enabled": self.bridge is not None,
                "connected": self.bridge is not None and self.bridge.connected,
            },
        }

    def latest_frame(self, camera: CameraName) -> Frame | None:
        source = self.sources.get(camera)
        return None if source is None else source.latest()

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
                if self.feed is not None:
                    self.feed.offer_sight(camera, frame, sight.detection)
            self.tick(sight)
            if sight is not None and self.cfg.link.precision_landing:
                await self._precision_landing(sight)
            await asyncio.sleep(0)

    def _captured_s(self, frame: Frame) -> float:
        """When ``frame`` was captured, in the daemon's clock (:func:`captured_at`): the
        source's own stamp when it is the vehicle's time (the SITL's ``X-Timestamp``), less
        the link's delay, else its arrival (decoded)."""
        arrival = self.clock.at_monotonic(frame.arrival_s)
        if frame.source_stamp_s is None:
            return arrival
        mapped = self.clock.from_vehicle(frame.source_stamp_s)
        return captured_at(arrival, mapped, self.vehicle.snapshot().telemetry.link_delay_s)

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
        snap = self.vehicle.snapshot()
        tel = snap.telemetry
        if self.opts.on_sight is not None:
            self.opts.on_sight(self.autonomy.camera, obs, tel, now)
        pilot = self.pilot.sample(now)
        pressed = pilot is not None and pilot.resume_autonomy
        if pilot is not None and pressed and not self._resume_pressed and self.supervisor.final:
            self.supervise(Resume(now, f"the pilot's resume button ({pilot.source})"))
        self._resume_pressed = pressed
        decision = self.autonomy.step(obs, tel, pilot, now, frame=sight is not None)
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
        sent = self._apply(decision, verdict, tel, now)
        self.ticks += 1
        self.last_failsafes = sorted(str(f) for f in verdict.active)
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
                supervisor=str(self.supervisor.state),
                altitude_home_m=snap.relative_altitude_m,
            )
        )
        if self.bridge is not None:
            self.bridge.offer_decision(decision, now)
            self.bridge.offer("pose", tel, now)
            self.bridge.offer("vision", obs if obs is not None else {"found": False}, now)
            self.bridge.offer("state", _state(self, decision, verdict), now)
        if self.feed is not None:
            self.feed.offer_tick(
                now, decision, obs, tel, sent, snap.relative_altitude_m, self.autonomy.estimate
            )
        if self.opts.on_tick is not None:
            self.opts.on_tick(decision, obs, tel)
        self.last_decision = decision

    def _apply(
        self, decision: Decision, verdict: Verdict, tel: Telemetry, now: float
    ) -> Setpoint | None:
        """Acts on the tick; returns the setpoint streamed (None: nothing streamed)."""
        for text in decision.events:
            self.event("autonomy", text, phase=str(decision.phase))
        for kind in verdict.started:
            self.failsafes.append(str(kind))
            self.event("failsafe", f"{kind} began", name=str(kind))
        for kind in verdict.ended:
            self.event("failsafe", f"{kind} ended", name=str(kind))
        self._check_limit(now)
        request = verdict.request or decision.request
        if self._limit_land:
            request = VehicleRequest.LAND
        touchdown = decision.phase == Phase.LAND and self.autonomy.config.mission.camera_touchdown
        flying = (
            decision.phase in _VELOCITY_PHASES
            or touchdown  # the autonomy's own landing flies velocity setpoints to the ground
            or decision.authority == Authority.PILOT
        )
        self.supervise(Tick(
            now, in_air=tel.in_air, armed=tel.armed, link_ok=tel.link_ok,
            wants_velocity=flying, request=_REQUESTS.get(request) if request else None,
            landed=decision.phase == Phase.LANDED,
        ))  # fmt: skip
        stream = self.supervisor.stream
        if stream is Stream.SETPOINT and verdict.request is None:
            sent = verdict.setpoint or decision.setpoint
        elif stream is Stream.CENTRING:  # the autonomy's landing: over the pad until LAND
            ours = decision.phase == Phase.LAND and verdict.request is None
            slow = self.autonomy.config.mission.land_speed_m_s  # its stopping point stays near
            sent = slowed(verdict.setpoint or decision.setpoint, slow) if ours else Setpoint()
        elif stream is Stream.ZERO:
            sent = Setpoint()
        else:
            return None
        self.vehicle.set_velocity(sent)
        return sent

    def _check_limit(self, now: float) -> None:
        if self.started_s is None and self.took_off:
            self.started_s = now
        limit = self.opts.max_flight_s
        if self.started_s is None or limit is None:
            return
        flown = now - self.started_s
        if flown > limit and not self._limit_land and not self.landing:
            self._limit_land = True
            self.event("flight", f"flight time limit {limit} s: landing")
        grace = self.opts.limit_grace_s
        if flown > limit + grace and not self.done.is_set():
            # an autopilot that never reports the landing (PX4 SIH whose estimator diverged
            # after a sensor failure: "in air" on the ground, for ever) ends the flight here
            mode = self.supervisor.mode or "its mode"
            self.error = (
                f"no landing reported {grace:g} s after the flight time limit "
                f"({limit:g} s): the vehicle is left to its autopilot ({mode})"
            )
            self.event("flight", self.error)
            # the limit asked it to land; from now on nothing more is commanded
            self.supervise(Stop(now, "land", "no landing reported after the flight time limit"))
            self.done.set()

    # --- vehicle actions ---------------------------------------------------------------

    async def actions_loop(self) -> None:
        """One supervisor action at a time; each one's outcome goes back to the supervisor.
        The supervisor may cancel the action in flight (a failsafe mode while entering
        velocity control): its outcome is then not reported."""
        while True:
            action = await self.actions.get()
            task = asyncio.create_task(self._perform(action), name=f"action {action}")
            self._action_task = task
            try:
                if not await await_action(task):
                    self.event("vehicle", f"{action} cancelled by the supervisor")
                    continue
            except VehicleError as err:
                self.event("vehicle", f"{action} failed: {err}")
                self.supervise(ActionFailed(self.clock.now_s(), action, str(err)))
                continue
            finally:
                self._action_task = None
            self.supervise(ActionDone(self.clock.now_s(), action))

    async def _perform(self, action: Action) -> None:
        v = self.vehicle
        if action is Action.TAKE_OFF:
            if not await self._cameras_ready():
                raise _NotReady(self.error or "cameras not ready")
            altitude = self.autonomy.config.mission.search_altitude_m
            self.event("vehicle", f"arming and taking off to {altitude:g} m")
            await v.take_off(altitude)  # a failure whose take-off flew anyway: the supervisor
            self.took_off_s = self.clock.now_s()
        elif action is Action.ENTER_VELOCITY:
            await v.start_velocity_control()
            self.event("vehicle", "velocity control: streaming setpoints")
        elif action is Action.HOLD:
            await v.hold()
            self.event("vehicle", "holding")
        elif action is Action.LAND:
            await v.land(centring=True)  # the tick streams while the command is on its way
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
        now = self.clock.now_s()
        if kind in ("link_lost", "link_back", "garbage"):
            self.event("link", e.text or kind, what=kind)
        elif e.kind is EventKind.STATUSTEXT:  # the autopilot's own words, said to be its
            self.event("vehicle", f"autopilot says: {e.text}", what=kind)
        else:
            self.event("vehicle", e.text or kind, what=kind)
        if e.kind is EventKind.MODE:
            self.supervise(ModeSeen(now, str(e.text or "").upper()))
        elif e.kind is EventKind.LINK_LOST:
            self.supervise(LinkLost(now))
        elif e.kind is EventKind.LINK_BACK:
            self.supervise(LinkBack(now))
        elif e.kind is EventKind.FAILSAFE:
            self.supervise(FailsafeText(now, e.text))
        elif e.kind is EventKind.REBOOTED:
            self.supervise(Rebooted(now))

    def command(self, name: str, args: Mapping[str, object], now_s: float) -> CommandResult:
        """An operator command (MQTT): the autonomy's. While the autopilot or someone else
        has the vehicle, ``resume`` gives it back to the daemon, and ``land`` / ``hold`` /
        ``abort`` (a person's explicit word) are performed."""
        result = self.autonomy.command(name, args, now_s)
        if not self.supervisor.final:
            return result
        was = self.supervisor.state
        if name in ("land", "hold", "abort") and result.ok:  # a person's explicit command
            self.supervise(Resume(now_s, f"the {name} command"))
            return result
        if name != "resume":
            return result
        self.supervise(Resume(now_s, "the resume command"))
        return CommandResult(True, f"resumed from {was}: velocity control will be re-entered")

    async def stop_loop(self) -> None:
        stop = self.opts.stop
        if stop is None:
            await asyncio.Event().wait()
            return
        await stop.wait()
        self.stopped_by_signal = True
        self.stopped_by = stop.by if isinstance(stop, StopRequest) else "a stop request"
        action = self.cfg.failsafe.on_signal
        self.event("signal", f"stop requested: {action}", by=self.stopped_by)
        final, owner = self.supervisor.final, self.supervisor.mode
        flying = self.took_off and self.vehicle.latest.in_air
        self.supervise(Stop(self.clock.now_s(), action))  # it commands nothing from now on
        if not flying:
            self.done.set()
            return
        if final:  # the autopilot's failsafe or someone else has it: theirs stands
            stays = f"the vehicle stays in {owner or 'its mode'}: not commanding {action}"
            self.event("signal", stays)
            self.done.set()
            return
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
        "velocity_control": flight.supervisor.state is State.VELOCITY,
        "supervisor": str(flight.supervisor.state),
    }


def _video_health(stats: FrameStats) -> dict[str, object]:
    stale = stats.staleness_s
    return {
        "connected": stats.connected,
        "fps": round(stats.fps, 2),
        "staleness_s": round(stale, 3) if math.isfinite(stale) else None,
        "frames": stats.frames,
        "dropped": stats.dropped,
        "reconnects": stats.reconnects,
        "last_error": stats.last_error,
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


class StoppedBeforeFlight(Exception):
    """A stop (SIGINT, SIGTERM) came while the daemon waited for the autopilot: nothing
    flew and nothing was written."""


class _NotReady(VehicleError):
    """A take-off refused before arming (e.g. a camera gives no frame)."""


_REQUESTS = {
    VehicleRequest.TAKEOFF: Request.TAKEOFF,
    VehicleRequest.HOLD: Request.HOLD,
    VehicleRequest.LAND: Request.LAND,
}


def _cameras(cfg: ServiceConfig) -> dict[CameraName, str]:
    """The configured cameras and their sources' specs."""
    specs = {CameraName.FORWARD: cfg.video.forward, CameraName.DOWN: cfg.video.down}
    return {camera: spec for camera, spec in specs.items() if spec}


def _open_sources(cfg: ServiceConfig) -> dict[CameraName, FrameSource]:
    video = cfg.video
    backoff = Backoff(initial_s=video.reconnect_initial_s, max_s=video.reconnect_max_s)
    return {
        camera: open_frame_source(
            spec,
            camera,
            backoff=backoff,
            open_timeout_s=video.open_timeout_s,
            read_timeout_s=video.read_timeout_s,
        )
        for camera, spec in _cameras(cfg).items()
    }


async def await_action(task: asyncio.Task[None]) -> bool:
    """Wait for an action: True when it finished, False when the supervisor cancelled it.
    When the waiter itself is being cancelled (the flight is over), the action is cancelled
    too and the cancellation goes on, even if the supervisor cancelled the action in the
    same step: swallowing it would leave the loop waiting for the next action forever."""
    try:
        await asyncio.shield(task)
    except asyncio.CancelledError:
        me = asyncio.current_task()
        if not task.cancelled() or (me is not None and me.cancelling()):
            task.cancel()
            raise
        return False
    return True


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
    heard = MessageStore() if cfg.web.listen else None  # the console's MAVLink messages

    async with AsyncExitStack() as stack:
        flight_log = FlightLog(
            cfg.logging.root,
            config_toml=to_toml(cfg),
            flush_interval_s=cfg.logging.flush_interval_s,
            tlog=cfg.logging.tlog,
        )
        stack.enter_context(flight_log)
        run = _Run(cfg, opts, flight_log)

        def on_manual(msg: ManualControl) -> None:
            manual.push_message(msg, run.now_s())

        desk = CommandDesk(run, pilot_sink=mqtt_pilot.push, clock=run.now_s,
                           audit=run.audit_command)  # fmt: skip
        try:
            if heard is not None:  # before the link: it says what the daemon waits for
                await _open_console(run, stack, desk, heard)
            cameras = _open_sources(cfg)
            for source in cameras.values():  # before the link too: the console shows them
                await stack.enter_async_context(source)
            run.sources = cameras
            preview = None
            if run.feed is not None:
                with suppress(UsageError):  # the policy's grid; a bad policy is said later
                    run.feed.grid = load_policy(cfg.autonomy.policy).config.grid
                preview = _Preview(run, run.feed, cfg.web.camera_fps)
                stack.push_async_callback(preview.stop)
                preview.start()
            vehicle = await _connect(run, stack, on_manual, heard)
            flight = run.flight = _Flight(run, vehicle, cameras, merger)
            if run.feed is not None:
                run.feed.grid = flight.autonomy.config.grid
            if bridge_cfg is not None:
                run.bridge = await stack.enter_async_context(
                    MqttBridge(bridge_cfg, run, background=False, desk=desk)
                )
                run.bridge.console_url = run.console_url  # the fleet view links its console
        except BaseException:  # no autopilot, a bad policy, a stop: nothing flew
            flight_log.discard = True  # so no flight folder is left behind
            raise
        info = vehicle.info
        assert info is not None
        flight.event("link", f"connected to {info.autopilot} system {info.system_id}")
        await _align_link_timeout(flight, info.autopilot)
        if opts.pad_ne_m is not None:
            north, east = opts.pad_ne_m
            flight_log.write_event("pad", 0.0, "pad position", north_m=north, east_m=east)
            flight_log.update_summary(pad={"north_m": north, "east_m": east})
        if preview is not None:  # the flight's own perception from here on
            await preview.stop()
        await _fly(flight)
        await _after_touchdown(flight)
        result = _result(flight, vehicle)
        if opts.finish is not None:
            extra = await opts.finish()
            flight_log.update_summary(**extra)
        return result


async def _open_console(
    run: _Run, stack: AsyncExitStack, desk: CommandDesk, heard: MessageStore
) -> None:
    """The console, bound and served now, before the link opens (a port in use stops the
    run before anything flies); its task runs until the run's end."""
    web = run.cfg.web
    assert web.listen is not None
    listen = listen_address(web.listen)
    token = web.token or new_token()
    run.feed = ConsoleFeed(run.console_status, run.latest_frame, tuple(_cameras(run.cfg)),
                           mavlink=heard)  # fmt: skip
    options = WebOptions(listen, token, camera_fps=web.camera_fps,
                         standby_fps=min(web.standby_fps, web.camera_fps),
                         telemetry_hz=web.telemetry_hz,
                         flights_root=run.cfg.logging.root)  # fmt: skip
    console = WebConsole(options, run.feed, desk)
    try:
        await stack.enter_async_context(console)
    except OSError as err:
        raise UsageError(
            f"--web {web.listen}: cannot listen there: {err.strerror or err}"
        ) from None
    stack.push_async_callback(_cancel, asyncio.create_task(console.run(), name="web"))
    run.console_url = console.url
    run.event("web", f"operator console at {console.url}", url=console.url)
    if web.token is None and run.opts.on_event is not None:  # said here only, never logged
        run.opts.on_event(
            "web", f"commander link (token for this run): {console.url}#token={token}"
        )


async def _cancel(task: asyncio.Task[Any]) -> None:
    task.cancel()
    with suppress(asyncio.CancelledError):
        await task


async def _connect(
    run: _Run,
    stack: AsyncExitStack,
    on_manual: Callable[[ManualControl], None],
    heard: MessageStore | None = None,
) -> Vehicle:
    """Open the link and wait for the autopilot (VehicleError when there is none);
    ``heard`` keeps the newest of each message the autopilot sends (the console's)."""
    cfg, flight_log = run.cfg, run.log
    raw_access = cfg.link.backend == "pymavlink"  # MAVSDK handles MANUAL_CONTROL itself
    write = flight_log.write_mavlink if cfg.logging.tlog else None
    on_message = heard.update if heard is not None else None
    tap = MavlinkTap(write, on_message) if write or on_message else None
    vehicle: Vehicle = await stack.enter_async_context(
        open_vehicle(
            vehicle_config(cfg, speed=run.opts.speed),
            on_traffic=tap,
            on_manual_control=on_manual if cfg.pilot.manual_control and raw_access else None,
        )
    )
    stop = run.opts.stop
    if stop is None:
        await vehicle.wait_connected(run.timeout_s)
        return vehicle
    waiting = asyncio.create_task(vehicle.wait_connected(run.timeout_s), name="connect")
    stopping = asyncio.create_task(stop.wait(), name="stop")
    try:
        await asyncio.wait((waiting, stopping), return_when=asyncio.FIRST_COMPLETED)
    finally:
        for task in (stopping, waiting):
            if not task.done():
                await _cancel(task)
    if waiting.cancelled():
        by = getattr(stop, "by", "a stop request")
        run.event("signal", f"stopped by {by} while waiting for the autopilot", by=by)
        raise StoppedBeforeFlight(
            f"stopped by {by} while waiting for the autopilot on {cfg.link.connect}: nothing flew"
        )
    waiting.result()  # its VehicleError (no autopilot) if it ended with one
    return vehicle


# each autopilot's own setpoint-loss timeout: the daemon detects an outage in half of it,
# before the autopilot acts on it, so that the autopilot's hold is known to answer an outage
_SETPOINT_LOSS_PARAM = {AutopilotKind.PX4: "COM_OF_LOSS_T", AutopilotKind.ARDUPILOT: "GUID_TIMEOUT"}
_MIN_LINK_TIMEOUT_S = 0.3  # shorter than this, ordinary jitter would read as an outage


async def _align_link_timeout(flight: _Flight, kind: AutopilotKind) -> None:
    """Link loss after min(``failsafe.link_loss_s``, half the autopilot's own timeout)."""
    name = _SETPOINT_LOSS_PARAM[kind]
    configured = flight.cfg.failsafe.link_loss_s
    for attempt in range(3):  # at connect, not in a hurry: a lossy link gets three deadlines
        try:
            value = await flight.vehicle.get_param(name)
            break
        except VehicleError as err:
            if attempt == 2:
                flight.event("link", f"{name} not read ({err}): link loss after {configured:g} s")
                return
    timeout = configured
    if math.isfinite(value) and value > 0:
        timeout = min(configured, max(_MIN_LINK_TIMEOUT_S, value / 2.0))
    flight.vehicle.set_link_timeout(timeout)
    if math.isfinite(value) and value > 0:  # an outage's zero stream ends before its own
        flight.supervisor.setpoint_loss_s, flight.supervisor.link_timeout_s = value, timeout
    flight.event(
        "link",
        f"link loss after {timeout:g} s of silence on the autopilot's clock ({name} {value:g} s)",
        link_timeout_s=timeout,
    )
    if kind is AutopilotKind.ARDUPILOT:
        await _check_gcs_failsafe(flight)


_GCS_SYSID_PARAMS = ("SYSID_MYGCS", "MAV_GCS_SYSID")  # before and since ArduPilot 4.7


async def _check_gcs_failsafe(flight: _Flight) -> None:
    """ArduPilot keeps GUIDED forever if this daemon dies unless its GCS failsafe watches
    our HEARTBEAT (``FS_GCS_ENABLE`` and ``SYSID_MYGCS``, which ArduPilot 4.7 renamed
    ``MAV_GCS_SYSID``: the old name first, then the new): say so once, at connect."""
    try:
        enabled = await flight.vehicle.get_param("FS_GCS_ENABLE")
    except VehicleError as err:
        flight.event("link", f"ArduPilot's GCS failsafe not read: {err}")
        return
    errors: list[str] = []
    for name in _GCS_SYSID_PARAMS:
        try:
            watched = await flight.vehicle.get_param(name)
            break
        except VehicleError as err:
            errors.append(str(err))
    else:
        flight.event("link", f"ArduPilot's GCS failsafe not read: {'; '.join(errors)}")
        return
    ours = flight.cfg.link.sysid
    if enabled and int(watched) == ours:
        flight.event("link", f"ArduPilot's GCS failsafe watches this daemon (FS_GCS_ENABLE "
                     f"{enabled:g}, {name} {ours})")  # fmt: skip
        return
    why = "is off (FS_GCS_ENABLE 0)" if not enabled else f"watches system {watched:g}, not {ours}"
    fix = f"set FS_GCS_ENABLE 5 and {name} {ours}"
    flight.event("link", f"warning: ArduPilot's GCS failsafe {why}: if this daemon dies in "
                 f"GUIDED the vehicle hovers; {fix}")  # fmt: skip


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


async def _after_touchdown(flight: _Flight, wait_s: float = 4.0) -> None:
    """A touchdown flown under the camera leaves the vehicle armed on the ground in our
    mode until the autopilot's land detector disarms it (PX4: ``COM_DISARM_LAND``, 2 s);
    if it is still armed ``wait_s`` later (its clock), disarm it, as a pilot would."""
    mission = flight.autonomy.config.mission
    if not (mission.camera_touchdown and flight.autonomy.phase is Phase.LANDED):
        return
    vehicle = flight.vehicle
    deadline = flight.clock.now_s() + wait_s
    press = Setpoint(0.0, 0.0, mission.camera_touchdown_m_s, 0.0)  # its detector wants it
    while vehicle.latest.armed and not vehicle.latest.in_air and flight.clock.now_s() < deadline:
        vehicle.set_velocity(press)
        await flight.clock.sleep(0.1)
    if not vehicle.latest.armed:
        flight.event("flight", "the autopilot disarmed after the touchdown")
        return
    if vehicle.latest.in_air:
        flight.event("flight", "in the air again after the touchdown: not disarming")
        return
    try:
        await vehicle.disarm()
    except VehicleError as err:
        flight.event("flight", f"still armed on the ground after the touchdown: {err}")
        return
    flight.event("flight", f"disarmed on the ground ({wait_s:g} s after the touchdown)")


def _result(flight: _Flight, vehicle: Vehicle) -> ServiceResult:
    dev = flight.autonomy.deviation.summary()
    now = flight.clock.now_s()
    started = flight.started_s if flight.started_s is not None else now
    result = ServiceResult(
        flight_dir=flight.log.path,
        landed=flight.took_off and not vehicle.latest.in_air and not flight.supervisor.rebooted,
        final_phase=flight.autonomy.phase,
        flight_s=round(now - started, 3),
        ticks=flight.ticks,
        events=flight.run.events,
        failsafes=flight.failsafes,
        reached=int(dev.reached),
        lost=int(dev.lost),
        flat_ridges=int(dev.flat_ridges),
        first_reach=dev.first_reach,
        stopped_by_signal=flight.stopped_by_signal,
        stopped_by=flight.stopped_by,
        link_garbage_bytes=int(vehicle.counters.bad_bytes),
        error=flight.error,
        autonomy_errors=flight.autonomy.errors,
        detector_errors=flight.perception.errors,
        supervisor=str(flight.supervisor.state),
        supervisor_reason=flight.supervisor.reason,
        resumes=flight.supervisor.resumes,
        taken_over=flight.supervisor.taken_over,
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
        stopped_by=result.stopped_by,
        slow_searches={
            "run": flight.perception.deep_runs,
            "adopted": flight.perception.deep_adopted,
        },
        detector_errors=result.detector_errors,
        autonomy_errors=result.autonomy_errors,
        error=flight.error,
        taken_over=result.taken_over,
        supervisor={
            "state": result.supervisor,
            "reason": result.supervisor_reason,
            "resumes": result.resumes,
            "transitions": [
                {"t_s": round(t, 3), "to": str(to), "why": why}
                for t, to, why in flight.supervisor.history
            ],
        },
        wall_time_unix_s=time.time(),
    )
    return result
