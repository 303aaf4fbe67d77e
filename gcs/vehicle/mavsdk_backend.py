"""The MAVSDK backend: the native ``mavsdk`` 4.x binding behind the same port.

MAVSDK owns the sockets, the heartbeat and the command protocol; we use its synchronous
API (blocking calls in worker threads, so the event loop never waits on them):

- ``Action`` for arm, disarm, take-off, land and hold; ``Offboard`` for the velocity stream
  (MAVSDK switches PX4 to OFFBOARD and ArduPilot to GUIDED itself).
- ``MavlinkDirect`` subscriptions for the autopilot's HEARTBEAT, STATUSTEXT and telemetry,
  turned into message objects and fed to the same :class:`VehicleState` as the pymavlink
  backend, so telemetry, mode names, events and link-loss detection mean the same here.
  LANDING_TARGET is sent through ``MavlinkDirect`` too.

MAVSDK re-sends the last offboard setpoint at 20 Hz from its own thread, whatever Python
does. The service's watchdog is therefore a thread of its own (not an asyncio task, which
a stalled event loop would stall too): when ``set_velocity`` has not been called for
``setpoint_timeout_s`` it sets zero velocity, after ``stale_hold_after_s`` it commands hold.

Over UDP (``udpin``/``udpout``) MAVSDK's connection is ``raw://``: the bytes travel through
our own socket, read by a thread of its own (a stalled event loop must not stop the
watchdog's zero setpoint reaching the wire, nor MAVSDK's heartbeat), and ``on_traffic``
sees every chunk in and out, as with the pymavlink backend (the daemon's ``.tlog``). A
``udpin`` link answers the address the autopilot's HEARTBEAT came from. Over TCP and
serial MAVSDK opens the link itself and ``on_traffic`` sees nothing (a warning says so).

Refusals map MAVSDK's result to a MAV_RESULT for :class:`CommandRejected`: COMMAND_DENIED*
→ DENIED, UNSUPPORTED → UNSUPPORTED, BUSY → TEMPORARILY_REJECTED, other failures → FAILED;
TIMEOUT, NO_SYSTEM and CONNECTION_ERROR raise :class:`CommandTimeout`. The setpoint rate
is MAVSDK's (20 Hz), not ``setpoint_rate_hz``; MANUAL_CONTROL is not tapped (MAVSDK
handles it).
"""

from __future__ import annotations

import asyncio
import contextlib
import functools
import json
import math
import socket
import threading
import time
from collections.abc import Callable
from typing import Any, TypeVar

from mavsdk import Configuration, LogLevel, Mavsdk, log_subscribe
from mavsdk.plugins.action import Action
from mavsdk.plugins.mavlink_direct import MavlinkDirect, MavlinkMessage
from mavsdk.plugins.offboard import Offboard, VelocityBodyYawspeed
from mavsdk.plugins.param import Param
from mavsdk.system import System

from control.signals import Setpoint
from gcs.mavlink.dialect import mav
from gcs.vehicle.base import ZERO, VehicleBase, log
from gcs.vehicle.config import Endpoint, VehicleConfig, parse_url
from gcs.vehicle.landing import PRECLAND, land_mode, landing_target_message
from gcs.vehicle.mavlink_backend import ARDUPILOT_STREAMS_HZ, OnTraffic
from gcs.vehicle.port import (
    AutopilotKind,
    CommandRejected,
    CommandTimeout,
    ConnectTimeout,
    EventKind,
    LandingTargetBody,
    LinkCounters,
    VehicleError,
    VehicleEvent,
    VehicleInfo,
)

__all__ = ["MavsdkVehicle", "mavsdk_url"]

T = TypeVar("T")
_WANTED = frozenset({
    "HEARTBEAT", "STATUSTEXT", "EVENT", "LOCAL_POSITION_NED", "ATTITUDE", "GLOBAL_POSITION_INT",
    "EXTENDED_SYS_STATE", "DISTANCE_SENSOR", "BATTERY_STATUS", "SYS_STATUS",
    "EKF_STATUS_REPORT",
})  # fmt: skip
_HOLD_MODES = {AutopilotKind.PX4: {"AUTO.LOITER"},
               AutopilotKind.ARDUPILOT: {"BRAKE", "LOITER", "POSHOLD"}}  # fmt: skip
_EXTERNAL = {AutopilotKind.PX4: "OFFBOARD", AutopilotKind.ARDUPILOT: "GUIDED"}
_TIMEOUTS = {"TIMEOUT", "NO_SYSTEM", "CONNECTION_ERROR"}
_WATCHDOG_PERIOD_S = 0.05


def _mavsdk_said(level: LogLevel, message: str, _file: str | None, _line: int) -> bool:
    """MAVSDK's own log, into ours: its debug and info (the autopilot's texts again, which
    the vehicle events already say) at debug, its warnings and errors as warnings. True:
    MAVSDK prints nothing itself (its coloured lines on stderr)."""
    if level >= LogLevel.WARN:
        log.warning("mavsdk: %s", message)
    else:
        log.debug("mavsdk: %s", message)
    return True


def _route_mavsdk_log() -> None:
    log_subscribe(_mavsdk_said)  # once per process is enough; again replaces it


def _precland_command() -> dict[str, Any]:
    """COMMAND_LONG DO_SET_MODE to PX4's AUTO.PRECLAND (custom main 4, sub 9)."""
    params = (1.0, 4.0, 9.0, 0.0, 0.0, 0.0, 0.0)  # MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    return {"command": mav.MAV_CMD_DO_SET_MODE, "confirmation": 0,
            **{f"param{i}": v for i, v in enumerate(params, 1)}}  # fmt: skip


def mavsdk_url(url: str) -> str:
    """Our connection URL as MAVSDK spells it (``udpin://``, ``udpout://``, ``tcpout://``)."""
    e = parse_url(url)
    scheme = {"udpin": "udpin", "udpout": "udpout", "tcp": "tcpout", "serial": "serial"}[e.kind]
    return f"{scheme}://{e.host}:{e.port}"


class _RawUdp:
    """MAVSDK's ``raw://`` bytes over our own UDP socket, on a reader thread of its own.

    ``deliver`` (MAVSDK's ``pass_received_raw_bytes``) gets every datagram; ``send`` is
    called by MAVSDK from its threads. ``tap`` sees both directions, one call at a time.
    """

    def __init__(self, endpoint: Endpoint, deliver: Callable[[bytes], None],
                 tap: OnTraffic | None) -> None:  # fmt: skip
        self.endpoint, self._deliver, self._tap = endpoint, deliver, tap
        self._sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.peer: tuple[str, int] | None = None
        if endpoint.kind == "udpin":
            self._sock.bind((endpoint.host, endpoint.port))
        else:
            self._sock.bind(("0.0.0.0", 0))
            self.peer = (endpoint.host, endpoint.port)
        self._sock.settimeout(0.1)
        self._tap_lock = threading.Lock()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._read, name="vehicle mavsdk input",
                                        daemon=True)  # fmt: skip
        self.bytes_in = self.frames_out = 0

    def start(self) -> None:
        self._thread.start()

    def close(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(2.0)
        self._sock.close()

    def _read(self) -> None:
        while not self._stop.is_set():
            try:
                data, addr = self._sock.recvfrom(65536)
            except TimeoutError:
                continue
            except OSError as exc:  # e.g. ICMP port unreachable while the peer starts
                log.debug("vehicle: MAVSDK UDP receive: %s", exc)
                continue
            self.bytes_in += len(data)
            self._to_tap(data, False)
            if self.endpoint.kind == "udpin" and addr != self.peer and _from_autopilot(data):
                self.peer = (str(addr[0]), int(addr[1]))  # answers go where it talks from
            try:
                self._deliver(data)
            except Exception:  # MAVSDK gone (closing): nothing more to hand over
                log.debug("vehicle: MAVSDK did not take %d bytes", len(data), exc_info=True)

    def send(self, data: bytes) -> None:
        self._to_tap(data, True)
        peer = self.peer
        if peer is None:
            return  # nobody to talk to yet: lost, as over a radio
        try:
            self._sock.sendto(data, peer)
            self.frames_out += 1
        except OSError as exc:
            log.debug("vehicle: MAVSDK UDP send: %s", exc)

    def _to_tap(self, data: bytes, outgoing: bool) -> None:
        if self._tap is None:
            return
        with self._tap_lock:
            try:
                self._tap(data, outgoing, time.time())
            except Exception:
                log.exception("vehicle: on_traffic failed")


def _from_autopilot(datagram: bytes) -> bool:
    """Whether a datagram holds an autopilot's HEARTBEAT (not a ground station's, nor garbage)."""
    parser = mav.MAVLink(None)
    parser.robust_parsing = True
    try:
        messages = parser.parse_buffer(datagram) or []
    except Exception:
        return False
    return any(
        m.get_type() == "HEARTBEAT" and m.autopilot != mav.MAV_AUTOPILOT_INVALID for m in messages
    )


class _DirectMessage:
    """A MavlinkDirect message with the few pymavlink methods :class:`VehicleState` uses."""

    def __init__(self, m: MavlinkMessage) -> None:
        self.__dict__.update(json.loads(m.fields_json))
        self._type, self._sys, self._comp = m.message_name, m.system_id, m.component_id

    def get_type(self) -> str:
        return str(self._type)

    def get_srcSystem(self) -> int:
        return int(self._sys)

    def get_srcComponent(self) -> int:
        return int(self._comp)


def _mav_result(exc: Exception) -> int | None:
    """MAV_RESULT for a MAVSDK error, or None when it means no answer (a timeout)."""
    name = getattr(getattr(exc, "result", None), "name", "FAILED")
    if name in _TIMEOUTS:
        return None
    if name.startswith("COMMAND_DENIED"):
        return int(mav.MAV_RESULT_DENIED)
    if name == "UNSUPPORTED":
        return int(mav.MAV_RESULT_UNSUPPORTED)
    if name == "BUSY":
        return int(mav.MAV_RESULT_TEMPORARILY_REJECTED)
    return int(mav.MAV_RESULT_FAILED)


class MavsdkVehicle(VehicleBase):
    """A :class:`gcs.vehicle.port.Vehicle` over MAVSDK; open with ``async with``."""

    def __init__(self, config: VehicleConfig, on_traffic: OnTraffic | None = None) -> None:
        super().__init__(config)
        self.on_traffic = on_traffic
        self._raw: _RawUdp | None = None
        self._mavsdk: Mavsdk | None = None
        self._system: System | None = None
        self._action: Action | None = None
        self._offboard: Offboard | None = None
        self._direct: MavlinkDirect | None = None
        self._streams_asked = False
        self._loop: asyncio.AbstractEventLoop | None = None
        self._lock = threading.Lock()  # the watchdog's state, shared with its thread
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._messages_in = 0
        self._setpoints_out = 0

    # -- lifetime ---------------------------------------------------------------------
    async def _open(self) -> None:
        self._loop = asyncio.get_running_loop()
        cfg = self.config
        _route_mavsdk_log()
        drone = Mavsdk(Configuration.create_manual(cfg.system_id, cfg.component_id, True))
        self._mavsdk = drone
        try:
            await self._connect(drone)
        except BaseException:
            if self._raw is not None:
                self._raw.close()
            await asyncio.to_thread(drone.destroy)
            raise
        await self._start_tasks()
        self._spawn(self._housekeeping(), "link check")
        self._thread = threading.Thread(target=self._watchdog_thread, name="vehicle watchdog",
                                        daemon=True)  # fmt: skip
        self._thread.start()

    async def _close(self) -> None:
        self._streaming = False
        self._stop.set()
        if self._thread is not None:
            await asyncio.to_thread(self._thread.join, 2.0)
        try:
            await self._stack.aclose()
        finally:
            if self._raw is not None:
                await asyncio.to_thread(self._raw.close)
            if self._mavsdk is not None:
                await asyncio.to_thread(self._mavsdk.destroy)

    async def _connect(self, drone: Mavsdk) -> None:
        """UDP through our own socket (``raw://``, tapped); TCP and serial by MAVSDK."""
        endpoint = parse_url(self.config.url)
        if endpoint.kind not in ("udpin", "udpout"):
            if self.on_traffic is not None:
                log.warning("vehicle: the mavsdk backend taps traffic only over UDP: "
                            "no .tlog for %s", self.config.url)  # fmt: skip
            url = mavsdk_url(self.config.url)
        else:
            try:
                self._raw = _RawUdp(endpoint, drone.pass_received_raw_bytes, self.on_traffic)
            except OSError as exc:
                raise VehicleError(f"cannot open {self.config.url}: {exc}") from exc
            drone.subscribe_raw_bytes_to_be_sent(self._raw.send)
            url = "raw://"
        result = await asyncio.to_thread(drone.add_any_connection, url)
        if int(result) != 0:
            raise VehicleError(f"MAVSDK cannot open {self.config.url}: {result!r}")
        if self._raw is not None:
            self._raw.start()

    async def _housekeeping(self) -> None:
        while True:
            self._check_link(time.monotonic())
            await asyncio.sleep(0.1)

    # -- input (MAVSDK's thread → the event loop) -------------------------------------
    def _on_direct(self, m: MavlinkMessage, _user_data: Any) -> None:
        if m.message_name not in _WANTED or self._loop is None:
            return
        try:
            msg = _DirectMessage(m)
            self._loop.call_soon_threadsafe(self._deliver, msg, time.monotonic())
        except (ValueError, RuntimeError) as exc:  # bad JSON; or the loop has closed
            log.debug("vehicle: MAVSDK message dropped: %s", exc)

    def _deliver(self, msg: _DirectMessage, now: float) -> None:
        self._messages_in += 1
        try:
            self._on_state_message(msg, now)
        except Exception:  # a malformed field must never take the link down
            log.exception("vehicle: error handling %s", msg.get_type())

    # -- the watchdog thread ----------------------------------------------------------
    def _watchdog_thread(self) -> None:
        while not self._stop.wait(_WATCHDOG_PERIOD_S):
            if not self._streaming:
                continue
            now = time.monotonic()
            with self._lock:
                sp, event = self.watchdog.current(now)
                age = self.watchdog.age(now)
                if event is not None:
                    self._offboard_setpoint(sp)
            if event is None:
                continue
            text = f"no setpoint for {age:.2f} s"
            self._threadsafe_emit(VehicleEvent(event, text, now))
            if event is not EventKind.SETPOINT_HOLD or self._landing:
                continue  # stale during our landing: zero streams on, no hold of ours
            self._streaming = False
            # never out of the autopilot's own failsafe: hold only from our own mode
            if self._action and self.in_external_mode():
                try:
                    self._action.hold()
                except Exception as exc:
                    log.error("vehicle: watchdog hold failed: %r", exc)

    def _threadsafe_emit(self, event: VehicleEvent) -> None:
        if self._loop is not None:
            try:
                self._loop.call_soon_threadsafe(self._emit, event)
            except RuntimeError:
                log.warning("vehicle %s: %s (loop closed)", event.kind.value, event.text)

    def _offboard_setpoint(self, sp: Setpoint) -> None:
        if self._offboard is not None:
            deg_s = math.degrees(sp.yaw_rate_rad_s)
            self._offboard.set_velocity_body(
                VelocityBodyYawspeed(sp.forward_m_s, sp.right_m_s, sp.down_m_s, deg_s)
            )
            self._setpoints_out += 1

    # -- the port ---------------------------------------------------------------------
    @property
    def counters(self) -> LinkCounters:
        raw = self._raw
        return LinkCounters(messages_in=self._messages_in, setpoints_out=self._setpoints_out,
                            heartbeats_in=self.state.heartbeats,
                            bytes_in=0 if raw is None else raw.bytes_in,
                            frames_out=0 if raw is None else raw.frames_out)  # fmt: skip

    async def wait_connected(self, timeout_s: float) -> VehicleInfo:
        assert self._mavsdk is not None, "open the vehicle with async with first"
        started = time.monotonic()
        if self._system is None:
            system = await asyncio.to_thread(self._mavsdk.first_autopilot, timeout_s)
            if system is None:
                raise ConnectTimeout(f"MAVSDK found no autopilot on {self.config.url} "
                                     f"in {timeout_s:g} s")  # fmt: skip
            self._system = system
            self._action, self._offboard = Action(system), Offboard(system)
            self._direct = MavlinkDirect(system)
            self._direct.subscribe_message("", self._on_direct)
        if self.config.request_streams and not self._streams_asked:
            with contextlib.suppress(TimeoutError):
                left_s = max(0.1, timeout_s - (time.monotonic() - started))
                await self._wait_until(lambda: self.state.info is not None, left_s)
            if self.state.info is not None and self._kind() is AutopilotKind.ARDUPILOT:
                await self._ask_ardupilot_streams()
        remaining = max(0.1, timeout_s - (time.monotonic() - started))
        return await self._wait_connected(remaining)

    async def _ask_ardupilot_streams(self) -> None:
        """SET_MESSAGE_INTERVAL for the telemetry we use, as the pymavlink backend asks: a
        real ArduCopter streams little but HEARTBEAT on a fresh link, and MavlinkDirect's
        subscriptions ask for nothing (the bundled SITL streams everything anyway)."""
        assert self._direct is not None and self.state.info is not None
        self._streams_asked = True
        info, send = self.state.info, self._direct.send_message
        for msg_id, hz in ARDUPILOT_STREAMS_HZ.items():
            fields = {"target_system": info.system_id, "target_component": info.component_id,
                      "command": mav.MAV_CMD_SET_MESSAGE_INTERVAL, "confirmation": 0,
                      "param1": msg_id, "param2": 1e6 / hz, "param3": 0, "param4": 0,
                      "param5": 0, "param6": 0, "param7": 0}  # fmt: skip
            msg = MavlinkMessage("COMMAND_LONG", self.config.system_id, self.config.component_id,
                                 info.system_id, info.component_id, json.dumps(fields))  # fmt: skip
            try:
                await asyncio.to_thread(send, msg)
            except Exception as exc:  # a stream we do not get shows as missing telemetry
                log.warning("vehicle: asking ArduPilot for message %d failed: %s", msg_id, exc)

    async def _call(self, what: str, command: int, fn: Callable[[], T]) -> T:
        try:
            async with asyncio.timeout(self.config.command_timeout_s):
                return await asyncio.to_thread(fn)
        except TimeoutError:
            raise CommandTimeout(command, f"{what}: no answer in "
                                 f"{self.config.command_timeout_s:g} s") from None  # fmt: skip
        except Exception as exc:
            result = _mav_result(exc)
            if result is None:
                raise CommandTimeout(command, f"{what}: {exc}") from exc
            raise CommandRejected(command, result, f"{what}: {exc}") from exc

    def _plugins(self) -> tuple[Action, Offboard]:
        if self._action is None or self._offboard is None:
            raise ConnectTimeout("no autopilot yet: call wait_connected first")
        return self._action, self._offboard

    async def arm(self) -> None:
        """Once the autopilot reports itself ready (see ``VehicleBase._wait_ready``)."""
        action, _ = self._plugins()
        if not self.state.armed:
            await self._wait_ready(position=True, prearm=True)
            try:
                await self._call("arm", mav.MAV_CMD_COMPONENT_ARM_DISARM, action.arm)
            except CommandRejected as exc:
                raise self._arm_refused(exc) from exc
            await self._confirm(lambda: self.state.armed, "arming")

    async def disarm(self) -> None:
        action, _ = self._plugins()
        if self.state.armed:
            await self._call("disarm", mav.MAV_CMD_COMPONENT_ARM_DISARM, action.disarm)
            await self._confirm(lambda: not self.state.armed, "disarming")

    async def take_off(self, altitude_m: float) -> None:
        if not (math.isfinite(altitude_m) and altitude_m > 0):
            raise ValueError(f"take-off altitude {altitude_m!r}: must be > 0 m")
        action, _ = self._plugins()
        set_alt = mav.MAVLINK_MSG_ID_PARAM_SET
        await self._call("set take-off altitude", set_alt,
                         lambda: action.set_takeoff_altitude(altitude_m))  # fmt: skip
        await self.arm()
        await self._call("take-off", mav.MAV_CMD_NAV_TAKEOFF, action.takeoff)

    async def land(self, centring: bool = False) -> None:
        """NAV_LAND straight from velocity control (no offboard stop first: MAVSDK's stop
        commands a hold, a mode of its own before the landing); the offboard plugin's
        resend, ignored in LAND, keeps PX4's offboard-loss hold away until the landing
        shows. It resends zero velocity, or with ``centring`` (and a stream up) the
        caller's setpoints until the landing shows."""
        action, _ = self._plugins()
        name = land_mode(self._kind(), self.config.precision_landing)
        self._landing = centring and self._streaming
        if not self._landing:
            self._quiet_stream()
        try:
            if self.state.mode != name:
                if name == PRECLAND:  # MAVSDK's Action has no precision landing: PX4's mode
                    send = functools.partial(self._send_direct, "COMMAND_LONG", _precland_command())
                    await self._call("precision land", mav.MAV_CMD_DO_SET_MODE, send)
                else:
                    await self._call("land", mav.MAV_CMD_NAV_LAND, action.land)
                await self._confirm(lambda: self.state.mode == name, f"mode {name}")
        finally:
            self._landing = False
            if self._streaming:
                self._quiet_stream()

    async def hold(self) -> None:
        action, _ = self._plugins()
        modes = _HOLD_MODES[self._kind()]
        self._quiet_stream()
        if self.state.mode not in modes:
            await self._call("hold", mav.MAV_CMD_DO_SET_MODE, action.hold)
            await self._confirm(lambda: self.state.mode in modes, f"mode {'/'.join(modes)}")

    def _quiet_stream(self) -> None:
        """Our stream ends; the plugin's resend of zero velocity goes on (ignored outside
        OFFBOARD / GUIDED)."""
        self._streaming = False
        with self._lock:
            self.watchdog.set(ZERO, time.monotonic())
        self._offboard_setpoint(ZERO)

    async def start_velocity_control(self) -> None:
        _, offboard = self._plugins()
        kind = self._kind()
        now = time.monotonic()
        prestream_s = self.prestream_s
        warm = self._streaming and now - self._stream_started_s >= prestream_s
        if not self._streaming:
            self._stream_started_s = now
        with self._lock:
            self.watchdog.set(ZERO, now)  # a new stream never resumes an old velocity
        self._offboard_setpoint(ZERO)
        if self.state.mode != _EXTERNAL[kind]:
            if kind is AutopilotKind.PX4 and not warm:  # a stream already up needs no wait
                await asyncio.sleep(prestream_s)  # MAVSDK streams at 20 Hz
            await self._call("offboard start", mav.MAV_CMD_DO_SET_MODE, offboard.start)
            name = _EXTERNAL[kind]
            await self._confirm(lambda: self.state.mode == name, f"mode {name}")
        with self._lock:
            self.watchdog.restart(time.monotonic())
        self._streaming = True

    def set_velocity(self, setpoint: Setpoint) -> None:
        with self._lock:
            self.watchdog.set(setpoint, time.monotonic())
            if self._streaming:
                self._offboard_setpoint(self.watchdog.setpoint)

    def stop_streaming(self) -> None:
        """Stops our setpoints. MAVSDK's offboard stop also commands a hold, so it is used
        only while the autopilot is heard and still in our mode: it never takes the
        vehicle out of a mode someone else chose, nor commands a mode in an outage, when
        the mode known is from before it. Otherwise MAVSDK's resend of the last setpoint
        is ended by replacing the plugin (a resent zero would end PX4's offboard-loss
        landing as the link comes back: docs/sitl.md)."""
        if not self._streaming:
            return
        self._streaming = False
        if self._offboard is None:
            return
        if self.in_external_mode() and self.state.link_ok:
            self._offboard.stop_async(lambda result, _ud: None)  # MAVSDK then holds
        else:
            self._silence_offboard()

    def _silence_offboard(self) -> None:
        """Ends MAVSDK's resend of the last setpoint without its stop's hold: the offboard
        plugin goes, and its resend with it; a fresh one waits for the next stream."""
        if self._system is None or self._offboard is None:
            return
        with self._lock:
            self.watchdog.set(ZERO, time.monotonic())
            old, self._offboard = self._offboard, Offboard(self._system)
        old.destroy()

    async def get_param(self, name: str) -> float:
        if self._system is None:
            raise ConnectTimeout("no autopilot yet: call wait_connected first")
        params = Param(self._system)
        return float(await self._call(f"read {name}", mav.MAVLINK_MSG_ID_PARAM_REQUEST_READ,
                                      lambda: params.get_param_float(name)))  # fmt: skip

    async def send_landing_target(self, target: LandingTargetBody) -> None:
        if self._direct is None or self.state.info is None:
            raise ConnectTimeout("no autopilot yet: call wait_connected first")
        msg = landing_target_message(self._kind(), target, self.snapshot(), self.state.yaw_rad)
        fields = {name: getattr(msg, name) for name in msg.get_fieldnames()}
        await self._call("landing target", mav.MAVLINK_MSG_ID_LANDING_TARGET,
                         lambda: self._send_direct("LANDING_TARGET", fields))  # fmt: skip

    def _send_direct(self, name: str, fields: dict[str, Any]) -> None:
        """One message through MavlinkDirect (blocking: call it off the event loop)."""
        info = self.state.info
        if self._direct is None or info is None:
            raise ConnectTimeout("no autopilot yet: call wait_connected first")
        if name == "COMMAND_LONG":
            fields = {"target_system": info.system_id, "target_component": info.component_id,
                      **fields}  # fmt: skip
        direct = MavlinkMessage(name, self.config.system_id, self.config.component_id,
                                info.system_id, info.component_id, json.dumps(fields))  # fmt: skip
        self._direct.send_message(direct)
