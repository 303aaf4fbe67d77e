"""The pymavlink backend (default): pymavlink's dialect as the codec, our own asyncio I/O.

One task group per open link runs: the transport (TCP reader/reconnect), housekeeping
(our HEARTBEAT and a TIMESYNC request at ``heartbeat_hz``, link-loss checks at 10 Hz;
the TIMESYNC answers time the link's round trip) and the setpoint stream
owner (SET_POSITION_TARGET_LOCAL_NED, MAV_FRAME_BODY_NED, type mask 0x5C7, at
``setpoint_rate_hz`` on absolute deadlines). Incoming bytes are decoded in the transport's
callback; garbage and malformed frames are dropped, counted and logged (at most once a
second), and nothing in the input path can raise into the event loop.

Commands are COMMAND_LONG with COMMAND_ACK, one in flight at a time, re-sent every
``command_retry_s`` until ``command_timeout_s``; IN_PROGRESS waits without re-sending,
TEMPORARILY_REJECTED is retried, any other refusal raises :class:`CommandRejected`.
Mode changes (DO_SET_MODE) are confirmed from the HEARTBEAT.
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import time
from collections.abc import Callable
from typing import Any

from control.signals import Setpoint
from gcs.mavlink.codec import Codec
from gcs.mavlink.dialect import mav
from gcs.retry import Pace
from gcs.vehicle.base import ZERO, VehicleBase, log
from gcs.vehicle.config import VehicleConfig, parse_url
from gcs.vehicle.landing import PRECLAND as _PRECLAND
from gcs.vehicle.landing import land_mode, landing_target_message
from gcs.vehicle.port import (
    AutopilotKind,
    CommandRejected,
    CommandTimeout,
    EventKind,
    LandingTargetBody,
    LinkCounters,
    ManualControl,
    VehicleEvent,
    VehicleInfo,
)
from gcs.vehicle.state import ARDUPILOT_MODES, PX4_MODES
from gcs.vehicle.transport import Transport, UdpTransport, open_transport

__all__ = ["ARDUPILOT_STREAMS_HZ", "MavlinkVehicle", "OnManualControl", "OnTraffic"]

OnTraffic = Callable[[bytes, bool, float], None]
OnManualControl = Callable[[ManualControl], None]

_TYPE_MASK_VEL_YAWRATE = 0x5C7
# name -> number for DO_SET_MODE: the one mode table of each autopilot, read backwards
_PX4_MODES = {name: key for key, name in PX4_MODES.items()}  # (main, sub)
_ARDU_MODES = {name: number for number, name in ARDUPILOT_MODES.items()}
_EXTERNAL = {AutopilotKind.PX4: "OFFBOARD", AutopilotKind.ARDUPILOT: "GUIDED"}
_HOLD = {AutopilotKind.PX4: "AUTO.LOITER", AutopilotKind.ARDUPILOT: "BRAKE"}
ARDUPILOT_STREAMS_HZ = {  # asked of ArduPilot, which streams little on a fresh link by default
    mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 30.0, mav.MAVLINK_MSG_ID_ATTITUDE: 30.0,
    mav.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 10.0, mav.MAVLINK_MSG_ID_EXTENDED_SYS_STATE: 5.0,
    mav.MAVLINK_MSG_ID_DISTANCE_SENSOR: 10.0, mav.MAVLINK_MSG_ID_BATTERY_STATUS: 1.0,
    mav.MAVLINK_MSG_ID_SYS_STATUS: 2.0, mav.MAVLINK_MSG_ID_EKF_STATUS_REPORT: 2.0,
}  # fmt: skip


def result_name(result: int) -> str:
    entry = mav.enums["MAV_RESULT"].get(result)
    return str(entry.name) if entry is not None else f"MAV_RESULT {result}"


class MavlinkVehicle(VehicleBase):
    """A :class:`gcs.vehicle.port.Vehicle` over pymavlink's codec; open with ``async with``."""

    def __init__(
        self,
        config: VehicleConfig,
        on_traffic: OnTraffic | None = None,
        on_manual_control: OnManualControl | None = None,
    ) -> None:
        super().__init__(config)
        self.on_traffic = on_traffic
        self.on_manual_control = on_manual_control
        self.endpoint = parse_url(config.url)
        self.codec = Codec(config.system_id, config.component_id)
        self._transport: Transport | None = None
        self._acks: dict[int, asyncio.Future[tuple[int, int]]] = {}
        self._timesyncs: dict[int, float] = {}  # our TIMESYNC requests: ts1 -> when sent
        self._params: dict[str, asyncio.Future[float]] = {}
        self._command_lock = asyncio.Lock()
        self._streaming = False
        self._starting = False
        self._setpoints_out = 0
        self._garbage_logged_s = -math.inf
        self._garbage_seen = 0
        self._t0 = time.monotonic()
        self._streams_asked_s = -math.inf

    # -- lifetime ---------------------------------------------------------------------
    async def _open(self) -> None:
        self._transport = await self._stack.enter_async_context(
            open_transport(self.endpoint, self._on_bytes)
        )
        await self._start_tasks()
        self._spawn(self._transport.run(), "transport")
        self._spawn(self._housekeeping(), "housekeeping")
        self._spawn(self._stream(), "setpoint stream")

    async def _close(self) -> None:
        self._streaming = False
        await self._stack.aclose()

    @property
    def local_port(self) -> int | None:
        """Our UDP port (udpin/udpout), e.g. for a test that pushes bytes at it."""
        t = self._transport
        return t.local_port if isinstance(t, UdpTransport) else None

    # -- input ------------------------------------------------------------------------
    def _on_bytes(self, data: bytes, addr: tuple[str, int] | None) -> None:
        now = time.monotonic()
        try:
            if self.on_traffic is not None:
                self.on_traffic(data, False, time.time())
            bad_before = self.codec.stats.bad_bytes
            transport = self._transport
            stream = transport is not None and transport.is_stream
            messages = self.codec.feed(data) if stream else self.codec.feed_datagram(data)
            for msg in messages:
                self._on_message(msg, now, addr)
            if self.codec.stats.bad_bytes != bad_before:
                self._garbage(now)
        except Exception:  # the input path must never take the link down
            log.exception("vehicle: error handling %d received bytes", len(data))

    def _on_message(self, msg: Any, now: float, addr: tuple[str, int] | None) -> None:
        had_info = self.state.info is not None
        self._on_state_message(msg, now)
        info = self.state.info
        from_autopilot = info is not None and msg.get_srcSystem() == info.system_id
        udp_in = isinstance(self._transport, UdpTransport) and self.endpoint.kind == "udpin"
        if from_autopilot and addr is not None and udp_in:
            assert isinstance(self._transport, UdpTransport)
            self._transport.peer = addr  # answers go where the autopilot talks from
        kind = msg.get_type()
        if info is not None and not had_info:
            self._on_connected(info)
        elif kind == "HEARTBEAT" and from_autopilot and not self.state.link_ok:
            self._heartbeat_in_outage(now)
        if kind == "COMMAND_ACK" and from_autopilot:
            self._on_ack(msg)
        elif kind == "TIMESYNC" and from_autopilot and msg.tc1 != 0:
            sent = self._timesyncs.pop(int(msg.ts1), None)  # an answer to one of ours
            if sent is not None:
                self.state.round_trip(now - sent)
        elif kind == "PARAM_VALUE" and from_autopilot:
            future = self._params.get(str(msg.param_id).rstrip("\x00"))
            if future is not None and not future.done():
                future.set_result(float(msg.param_value))
        elif kind == "MANUAL_CONTROL" and self.on_manual_control is not None:
            sample = ManualControl(int(msg.x), int(msg.y), int(msg.z), int(msg.r),
                                   int(msg.buttons), msg.get_srcSystem(), now)  # fmt: skip
            self.on_manual_control(sample)

    def _on_ack(self, msg: Any) -> None:
        if msg.target_system not in (0, self.config.system_id):
            return
        future = self._acks.get(int(msg.command))
        if future is not None and not future.done():
            future.set_result((int(msg.result), int(msg.progress)))

    def _garbage(self, now: float) -> None:
        if now - self._garbage_logged_s < 1.0:
            return
        self._garbage_logged_s = now
        stats = self.codec.stats
        dropped = stats.bad_bytes - self._garbage_seen
        self._garbage_seen = stats.bad_bytes
        text = f"dropped {dropped} malformed bytes ({stats.bad_frames} bad frames so far)"
        self._emit(VehicleEvent(EventKind.GARBAGE, text, now))

    def _heartbeat_in_outage(self, now: float) -> None:
        """The autopilot's HEARTBEAT but none of its telemetry: a rebooted ArduPilot
        streams little by default, so the telemetry streams are asked for again (at most
        once a second)."""
        info = self.state.info
        if info is None or info.autopilot is not AutopilotKind.ARDUPILOT:
            return
        if now - self._streams_asked_s >= 1.0 and self.config.request_streams:
            self._streams_asked_s = now
            for msg_id, hz in ARDUPILOT_STREAMS_HZ.items():
                self._command_send(mav.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / hz)

    def _on_connected(self, info: VehicleInfo) -> None:
        log.info("vehicle: %s system %d component %d", info.autopilot.value, info.system_id,
                 info.component_id)  # fmt: skip
        if info.autopilot is AutopilotKind.ARDUPILOT and self.config.request_streams:
            for msg_id, hz in ARDUPILOT_STREAMS_HZ.items():
                self._command_send(mav.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1e6 / hz)

    # -- output -----------------------------------------------------------------------
    def _send(self, msg: Any) -> None:
        frame = self.codec.encode(msg)
        if self._transport is not None:
            self._transport.send(frame)
        if self.on_traffic is not None:
            try:
                self.on_traffic(frame, True, time.time())
            except Exception:
                log.exception("vehicle: on_traffic failed")

    def _target(self) -> tuple[int, int]:
        info = self.state.info
        return (info.system_id, info.component_id) if info is not None else (1, 1)

    def _command_send(self, command: int, *params: float, confirmation: int = 0) -> None:
        p = [*params, *([0.0] * (7 - len(params)))]
        self._send(mav.MAVLink_command_long_message(*self._target(), command, confirmation, *p))

    def _heartbeat(self) -> None:
        kind = mav.MAV_TYPE_ONBOARD_CONTROLLER
        if self.config.heartbeat_type == "gcs":
            kind = mav.MAV_TYPE_GCS
        self._send(mav.MAVLink_heartbeat_message(kind, mav.MAV_AUTOPILOT_INVALID, 0, 0,
                                                 mav.MAV_STATE_ACTIVE, 3))  # fmt: skip

    def _timesync(self, now: float) -> None:
        """A TIMESYNC request (tc1 0, ts1 our clock in ns); PX4 and ArduPilot answer with
        ts1 echoed. Requests unanswered for a few seconds are forgotten (a lost one)."""
        stamp = time.monotonic_ns()
        self._timesyncs = {k: t for k, t in self._timesyncs.items() if now - t < 5.0}
        self._timesyncs[stamp] = now
        self._send(mav.MAVLink_timesync_message(0, stamp))

    async def _housekeeping(self) -> None:
        next_beat = 0.0
        while True:
            now = time.monotonic()
            if now >= next_beat:
                self._heartbeat()
                self._timesync(now)
                next_beat = now + 1.0 / self.config.heartbeat_hz
            self._check_link(now)
            await asyncio.sleep(0.1)

    async def _stream(self) -> None:
        pace = Pace(1.0 / self.config.setpoint_rate_hz, time.monotonic())
        while True:
            await asyncio.sleep(pace.wait_s(time.monotonic()))
            if self._streaming:
                self._stream_tick(time.monotonic())

    def _stream_tick(self, now: float) -> None:
        if self._starting:
            self._send_setpoint(self.watchdog.setpoint)
            return
        sp, event = self.watchdog.current(now)
        if event is not None:
            age = self.watchdog.age(now)
            self._emit(VehicleEvent(event, f"no setpoint for {age:.2f} s", now))
            if event is EventKind.SETPOINT_HOLD and not self._landing:
                self._streaming = False
                if self.in_external_mode():  # never out of the autopilot's own failsafe
                    self._spawn(self._watchdog_hold(), "watchdog hold")
                return
        self._send_setpoint(sp)

    def _send_setpoint(self, sp: Setpoint) -> None:
        boot_ms = int((time.monotonic() - self._t0) * 1000) & 0xFFFFFFFF
        self._send(mav.MAVLink_set_position_target_local_ned_message(
            boot_ms, *self._target(), mav.MAV_FRAME_BODY_NED, _TYPE_MASK_VEL_YAWRATE,
            0.0, 0.0, 0.0, sp.forward_m_s, sp.right_m_s, sp.down_m_s, 0.0, 0.0, 0.0,
            0.0, sp.yaw_rate_rad_s,
        ))  # fmt: skip
        self._setpoints_out += 1

    async def _watchdog_hold(self) -> None:
        try:
            await self.hold()
        except Exception as exc:
            log.error("vehicle: watchdog hold failed: %r", exc)

    # -- the port: state --------------------------------------------------------------
    @property
    def counters(self) -> LinkCounters:
        s = self.codec.stats
        return LinkCounters(s.bytes_in, s.messages_in, s.bad_frames, s.bad_bytes,
                            s.unknown_messages, s.frames_out, self._setpoints_out,
                            self.state.heartbeats)  # fmt: skip

    async def wait_connected(self, timeout_s: float) -> VehicleInfo:
        return await self._wait_connected(timeout_s)

    # -- the port: commands -----------------------------------------------------------
    async def command(
        self, command: int, *params: float, effect: Callable[[], bool] | None = None
    ) -> None:
        """COMMAND_LONG with ACK, retries and a deadline (see the module docstring).
        ``effect``: how the command shows in telemetry (armed, the mode): once it does, the
        command counts as accepted and is not sent again, even if no COMMAND_ACK came (on a
        lossy link the answer is lost as often as the command)."""
        async with self._command_lock:
            future: asyncio.Future[tuple[int, int]] = asyncio.get_running_loop().create_future()
            self._acks[command] = future
            try:
                await self._command_retries(command, params, future, effect)
            finally:
                self._acks.pop(command, None)

    async def _command_retries(
        self,
        command: int,
        params: tuple[float, ...],
        future: asyncio.Future[tuple[int, int]],
        effect: Callable[[], bool] | None,
    ) -> None:
        loop = asyncio.get_running_loop()
        deadline = loop.time() + self.config.command_timeout_s
        result, attempt, resend = -1, 0, True
        while loop.time() < deadline:
            if attempt and _shows(command, attempt, effect):
                return
            if resend:
                self._command_send(command, *params, confirmation=min(attempt, 255))
                attempt += 1
            wait_s = min(self.config.command_retry_s, max(0.0, deadline - loop.time()))
            try:  # asyncio.timeout: 3.11's wait_for can drop a cancellation as the ack comes
                async with asyncio.timeout(wait_s):
                    result, _ = await asyncio.shield(future)
            except TimeoutError:
                resend = True
                continue
            if result == mav.MAV_RESULT_ACCEPTED:
                return
            future = self._acks[command] = loop.create_future()
            resend = result != mav.MAV_RESULT_IN_PROGRESS
            if result not in (mav.MAV_RESULT_TEMPORARILY_REJECTED, mav.MAV_RESULT_IN_PROGRESS):
                break
            if resend:
                await asyncio.sleep(min(self.config.command_retry_s, deadline - loop.time()))
        if result < 0 and _shows(command, attempt, effect):
            return
        name = _command_name(command)
        if result < 0:
            timeout_s = self.config.command_timeout_s
            what = f"{name}: no COMMAND_ACK in {timeout_s:g} s ({attempt} tries)"
            raise CommandTimeout(command, what)
        raise CommandRejected(command, result, f"{name}: {result_name(result)}")

    async def set_mode(self, name: str) -> None:
        """DO_SET_MODE by mode name (see ``gcs.vehicle.state``), confirmed from the HEARTBEAT."""
        if self.state.mode == name:
            return
        shows = self._in_mode(name)
        if self._kind() is AutopilotKind.PX4:
            main, sub = _PX4_MODES[name]
            await self.command(mav.MAV_CMD_DO_SET_MODE, 1, main, sub, effect=shows)
        else:
            await self.command(mav.MAV_CMD_DO_SET_MODE, 1, _ARDU_MODES[name], effect=shows)
        await self._confirm(shows, f"mode {name}")

    async def arm(self) -> None:
        """Once the autopilot reports itself ready (ArduPilot: the EKF's position for
        GUIDED first, then the pre-arm checks, which depend on the mode)."""
        if self._kind() is AutopilotKind.ARDUPILOT:
            if not self.state.armed:
                await self._wait_ready(position=True, prearm=False)
            await self.set_mode("GUIDED")
        if not self.state.armed:
            await self._wait_ready(position=True, prearm=True)
            try:
                await self.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1, effect=self._armed)
            except CommandRejected as exc:
                raise self._arm_refused(exc) from exc
            await self._confirm(self._armed, "arming")

    def _armed(self) -> bool:
        return self.state.armed

    def _in_mode(self, name: str) -> Callable[[], bool]:
        return lambda: self.state.mode == name

    async def disarm(self) -> None:
        self._streaming = False
        if self.state.armed:
            await self.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0)
            await self._confirm(lambda: not self.state.armed, "disarming")

    async def take_off(self, altitude_m: float) -> None:
        if not (math.isfinite(altitude_m) and altitude_m > 0):
            raise ValueError(f"take-off altitude {altitude_m!r}: must be > 0 m")
        if self._kind() is AutopilotKind.ARDUPILOT:
            await self.arm()
            await self.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, math.nan, math.nan, math.nan,
                               altitude_m)  # fmt: skip
            return
        # PX4 takes MIS_TAKEOFF_ALT as the minimum (and the default) take-off height. Set
        # before arming: PX4 disarms a vehicle left armed on the ground (COM_DISARM_PRFLT,
        # 10 s), and on a lossy link the echo can take the whole command deadline.
        await self.set_param("MIS_TAKEOFF_ALT", altitude_m)
        await self.arm()
        nan = math.nan
        await self.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, nan, nan, nan, nan,
                           effect=self._in_mode("AUTO.TAKEOFF"))  # fmt: skip

    async def set_param(self, name: str, value: float) -> None:
        """PARAM_SET (REAL32) until the PARAM_VALUE echo shows it, within the command deadline."""
        message = mav.MAVLink_param_set_message(
            *self._target(), name.encode(), value, mav.MAV_PARAM_TYPE_REAL32
        )
        echoed = await self._param_exchange(name, message, mav.MAVLINK_MSG_ID_PARAM_SET, "echo")
        if not math.isclose(echoed, value, rel_tol=1e-6, abs_tol=1e-6):
            raise CommandRejected(mav.MAVLINK_MSG_ID_PARAM_SET, mav.MAV_RESULT_DENIED,
                                  f"{name} = {value:g} refused (stays {echoed:g})")  # fmt: skip

    async def get_param(self, name: str) -> float:
        """PARAM_REQUEST_READ until its PARAM_VALUE arrives, within the command deadline."""
        message = mav.MAVLink_param_request_read_message(*self._target(), name.encode(), -1)
        return await self._param_exchange(
            name, message, mav.MAVLINK_MSG_ID_PARAM_REQUEST_READ, "answer"
        )

    async def _param_exchange(self, name: str, message: Any, msg_id: int, what: str) -> float:
        """Send ``message`` every ``command_retry_s`` until a PARAM_VALUE for ``name``."""
        async with self._command_lock:
            future: asyncio.Future[float] = asyncio.get_running_loop().create_future()
            self._params[name] = future
            try:
                async with asyncio.timeout(self.config.command_timeout_s):
                    while True:
                        self._send(message)
                        with contextlib.suppress(TimeoutError):
                            async with asyncio.timeout(self.config.command_retry_s):
                                return await asyncio.shield(future)
            except TimeoutError:
                raise CommandTimeout(msg_id, f"{name}: no PARAM_VALUE {what}") from None
            finally:
                self._params.pop(name, None)

    async def land(self, centring: bool = False) -> None:
        """NAV_LAND, confirmed from the HEARTBEAT. The stream goes on until then: a stream
        that stopped first would let PX4's offboard-loss hold come before the landing (a
        lossy link can take a few tries to carry the command). It streams zero velocity,
        or with ``centring`` (and a stream up) the caller's setpoints, which turn to zero
        when they go stale but never to a hold of the watchdog's own (a mode before the
        LAND): a zero stream drifts with the wind for as long as the tries take, and the
        autopilot then lands where the vehicle has drifted to."""
        name = land_mode(self._kind(), self.config.precision_landing)
        try:
            if self.state.mode != name:
                self._landing = centring and self._streaming
                if not self._landing:
                    self._zero_on_purpose()
                landing = self._in_mode(name)
                if name == _PRECLAND:
                    main, sub = _PX4_MODES[name]
                    await self.command(mav.MAV_CMD_DO_SET_MODE, 1, main, sub, effect=landing)
                else:
                    nan = math.nan
                    await self.command(mav.MAV_CMD_NAV_LAND, 0, 0, 0, nan, nan, nan, nan,
                                       effect=landing)  # fmt: skip
                await self._confirm(landing, f"mode {name}")
        finally:
            self._streaming = self._starting = self._landing = False

    async def hold(self) -> None:
        """The autopilot's hold mode (zero velocity streams until it shows, as for land)."""
        try:
            if self.state.mode != _HOLD[self._kind()]:
                self._zero_on_purpose()
            await self.set_mode(_HOLD[self._kind()])
        finally:
            self._streaming = self._starting = False

    def _zero_on_purpose(self) -> None:
        """Zero velocity until the mode shows, streamed on purpose: the setpoint watchdog
        raises no staleness (its hold would be a mode of its own before ours)."""
        self.watchdog.set(ZERO, time.monotonic())
        self._starting = True

    async def start_velocity_control(self) -> None:
        kind = self._kind()
        now = time.monotonic()
        if not self._streaming:
            self._stream_started_s = now
            self.watchdog.set(ZERO, now)  # a new stream never resumes an old velocity
            self._streaming = True
        self._starting = True  # zero velocity is streamed on purpose: no staleness events
        try:
            if kind is AutopilotKind.PX4 and self.state.mode != "OFFBOARD":
                wait_s = self._stream_started_s + self.prestream_s - now
                if wait_s > 0:
                    await asyncio.sleep(wait_s)
            await self.set_mode(_EXTERNAL[kind])
        finally:
            self._starting = False
            self.watchdog.restart(time.monotonic())

    def set_velocity(self, setpoint: Setpoint) -> None:
        """Stored for the stream; a changed value also goes out at once (the 50 Hz stream
        is the keep-alive), so a new decision reaches the wire without waiting a slot."""
        previous = self.watchdog.setpoint
        self.watchdog.set(setpoint, time.monotonic())
        if self._streaming and not self._starting and self.watchdog.setpoint != previous:
            self._send_setpoint(self.watchdog.setpoint)

    def stop_streaming(self) -> None:
        self._streaming = False

    async def send_landing_target(self, target: LandingTargetBody) -> None:
        snap = self.state.snapshot(time.monotonic())
        self._send(landing_target_message(self._kind(), target, snap, self.state.yaw_rad))


def _shows(command: int, attempt: int, effect: Callable[[], bool] | None) -> bool:
    """Whether the command's effect shows in telemetry (logged: its ACK was not heard)."""
    if effect is None or not effect():
        return False
    log.info("%s: its effect shows, no COMMAND_ACK heard (%d tries)",
             _command_name(command), attempt)  # fmt: skip
    return True


def _command_name(command: int) -> str:
    entry = mav.enums["MAV_CMD"].get(command)
    return str(entry.name) if entry is not None else f"MAV_CMD {command}"
