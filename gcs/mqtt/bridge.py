"""The MQTT bridge: status, telemetry and events out; commands in, replies out.

Topics, under ``{root}/{vehicle_id}/`` (root ``helipad`` by default):

=========================  =====  ======  ==============================================
topic                      QoS    retain  content
=========================  =====  ======  ==============================================
``status``                 1      yes     ``{"status": "online", ...}``; the last will
                                          (and a clean exit) set ``"offline"``
``telemetry/{kind}``       0      no      newest value of pose/state/vision/decision at
                                          its configured rate
``events``                 1      no      phase, mode, authority changes, failsafes
``cmd/{name}``             1      never   commands (see :mod:`gcs.mqtt.commands`)
``cmd/{name}/reply``       1      no      the reply to each command, same ``id``
=========================  =====  ======  ==============================================

The control path only calls the non-blocking ``offer*``/``publish_event`` methods. The
bridge's own task (:meth:`MqttBridge.run`) connects, publishes and serves commands; when
the broker goes away it reconnects with exponential backoff, re-publishes the retained
status and re-subscribes. It catches only the broker's and the network's errors
(``aiomqtt.MqttError``, ``OSError``, ``TimeoutError``); anything else is a bug and ends
the task.

Usage on its own::

    async with MqttBridge(config, target=autonomy_adapter, pilot_sink=pilot.mqtt.push) as bridge:
        ...  # each tick: bridge.offer("pose", telemetry, now_s); bridge.offer_decision(d, now_s)

The daemon opens it with ``background=False`` and runs ``bridge.run()`` as the ``mqtt``
task of its own TaskGroup.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import random
import socket
import ssl
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from types import TracebackType
from typing import Self

import aiomqtt

from control.signals import Decision
from gcs.retry import Backoff

from .commands import CommandReply, CommandTarget, ReplyCode
from .config import MqttConfig
from .desk import CommandDesk, PilotSink
from .telemetry import TELEMETRY_KINDS, TelemetryKind, TelemetrySlots, to_json_bytes

__all__ = [
    "NO_DELAY",
    "BridgeStats",
    "MqttBridge",
    "PilotSink",
    "cancel_requests",
    "keep_cancellation",
]

log = logging.getLogger("gcs.mqtt")

_CLOSE_TIMEOUT_S = 1.0
# Without it Nagle holds a reply behind the PUBACK just written, until the broker's delayed
# ACK (~40 ms on Linux): round trips go from ~1 ms to ~90 ms.
NO_DELAY = ((socket.IPPROTO_TCP, socket.TCP_NODELAY, 1),)


@dataclass
class BridgeStats:
    """Counters for tests, benchmarks and the daemon's status line."""

    connected: bool = False
    connections: int = 0
    disconnects: int = 0
    published: dict[str, int] = field(default_factory=lambda: dict.fromkeys(TELEMETRY_KINDS, 0))
    superseded: dict[str, int] = field(default_factory=lambda: dict.fromkeys(TELEMETRY_KINDS, 0))
    late: dict[str, int] = field(default_factory=lambda: dict.fromkeys(TELEMETRY_KINDS, 0))
    events_published: int = 0
    replies: dict[str, int] = field(default_factory=lambda: {c.value: 0 for c in ReplyCode})
    last_error: str = ""


class MqttBridge:
    """One vehicle's MQTT presence. Off the control path: offers are O(1) stores."""

    def __init__(
        self,
        config: MqttConfig,
        target: CommandTarget,
        *,
        pilot_sink: PilotSink | None = None,
        clock: Callable[[], float] = time.monotonic,
        wall_clock: Callable[[], float] = time.time,
        background: bool = True,
        desk: CommandDesk | None = None,
    ) -> None:
        """``clock`` gives the ``now_s`` passed to the target and stamped on pilot input
        (use the daemon's tick clock); ``wall_clock`` (Unix time) checks command expiry.
        ``desk``: the command layer shared with other transports (then ``target``,
        ``pilot_sink`` and ``clock`` are the desk's); by default one of its own."""
        self.config = config
        self.background = background
        self.desk = desk or CommandDesk(
            target, pilot_sink=pilot_sink, clock=clock, wall_clock=wall_clock
        )
        self._wall = wall_clock
        self.console_url: str | None = None  # the vehicle's operator console, if it serves one
        self.slots = TelemetrySlots(config.event_queue_size)
        self.stats = BridgeStats()
        self._wakeup_events = asyncio.Event()
        self._connected = asyncio.Event()
        self._stopping = False  # run() was cancelled: no reconnect, whatever the client says
        self._task: asyncio.Task[None] | None = None
        self._rng = random.Random()
        p = config.prefix
        self.status_topic = f"{p}/status"
        self.events_topic = f"{p}/events"
        self.command_filter = f"{p}/cmd/+"
        self.telemetry_topics: dict[str, str] = {k: f"{p}/telemetry/{k}" for k in TELEMETRY_KINDS}

    # ---- the control path's side: never blocks, never raises for I/O reasons ----

    def offer(self, kind: TelemetryKind, value: object, now_s: float = math.nan) -> None:
        """The newest ``pose``/``state``/``vision``/``decision`` (any dataclass or mapping)."""
        self.slots.offer(kind, value, now_s)

    def offer_decision(self, decision: Decision, now_s: float = math.nan) -> None:
        """The tick's decision; its ``events`` also go to the ``events`` topic (QoS 1)."""
        self.slots.offer("decision", decision, now_s)
        for event in decision.events:
            self.publish_event(
                event,
                now_s,
                phase=decision.phase.value,
                mode=decision.mode.value,
                authority=decision.authority.value,
            )

    def publish_event(self, event: str, now_s: float = math.nan, **details: object) -> None:
        """Queue one event for the ``events`` topic (call on the event loop's thread)."""
        self.slots.push_event({"event": event, "stamp_s": now_s, **details})
        self._wakeup_events.set()

    # ---- lifecycle ----

    @property
    def connected(self) -> bool:
        return self._connected.is_set()

    async def wait_connected(self, timeout_s: float) -> None:
        async with asyncio.timeout(timeout_s):
            await self._connected.wait()

    async def __aenter__(self) -> Self:
        """Runs :meth:`run` in a task of its own until the exit, unless ``background`` is
        False: then the caller runs it in its own TaskGroup (the daemon does)."""
        if self.background:
            name = f"mqtt-bridge-{self.config.vehicle_id}"
            self._task = asyncio.get_running_loop().create_task(self.run(), name=name)
        return self

    async def __aexit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        task, self._task = self._task, None
        if task is None:
            return
        task.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await task

    async def run(self) -> None:
        """Connect, serve, reconnect with backoff -- until cancelled. The broker's and the
        network's errors are retried; any other error is a bug and ends the task (in the
        daemon's TaskGroup: the flight's safe exit)."""
        failures = 0
        while True:
            started = time.monotonic()
            try:
                await self._session()
            except* _NETWORK_ERRORS as group:  # the broker or the network: retried
                self.stats.last_error = _describe(group)
                log.warning("MQTT %s: %s", self.config.broker.redacted(), self.stats.last_error)
            finally:
                if self._connected.is_set():
                    self.stats.disconnects += 1
                self._connected.clear()
                self.stats.connected = False
            if self._stopping:  # cancelled, and the client's exit error replaced the
                raise asyncio.CancelledError  # cancellation: retrying would never end
            lasted_s = time.monotonic() - started
            failures = 1 if lasted_s > self.config.reconnect_max_s else failures + 1
            await asyncio.sleep(self._backoff_s(failures))

    def _backoff_s(self, failures: int) -> float:
        c = self.config
        return Backoff(c.reconnect_min_s, c.reconnect_max_s).delay_s(failures, self._rng)

    def _status(self, status: str, reason: str = "") -> bytes:
        c = self.config
        body = {
            "status": status,
            "vehicle_id": c.vehicle_id,
            "client_id": c.effective_client_id,
            "timestamp_s": round(self._wall(), 3),
            "commands": sorted(c.allowed_commands),
            "signed_commands": c.command_secret is not None,
            "telemetry_hz": c.rates.as_dict(),
        }
        if reason:
            body["reason"] = reason
        if self.console_url is not None:
            body["console_url"] = self.console_url
        return to_json_bytes(body)

    def _client(self) -> aiomqtt.Client:
        c, b = self.config, self.config.broker
        tls_context = None
        if b.tls:
            cafile = str(c.ca_file) if c.ca_file is not None else None
            tls_context = ssl.create_default_context(cafile=cafile)
        will = aiomqtt.Will(
            self.status_topic, self._status("offline", "connection lost"), qos=1, retain=True
        )
        return aiomqtt.Client(
            b.host,
            b.port,
            username=b.username,
            password=b.password,
            identifier=c.effective_client_id,
            will=will,
            keepalive=c.keepalive_s,
            timeout=c.connect_timeout_s,
            tls_context=tls_context,
            clean_session=True,
            logger=log,
            socket_options=NO_DELAY,
        )

    async def _session(self) -> None:
        before = cancel_requests()
        async with self._client() as client:
            try:
                online = self._status("online")
                await client.publish(self.status_topic, online, qos=1, retain=True)
                await client.subscribe(self.command_filter, qos=1)
                keep_cancellation(before)
                self.stats.connections += 1
                self.stats.connected = True
                self._connected.set()
                where = self.config.broker.redacted()
                log.info("MQTT connected to %s as %s", where, client.identifier)
                async with asyncio.TaskGroup() as tg:
                    tg.create_task(self._serve_commands(client), name="mqtt-commands")
                    tg.create_task(self._publish_telemetry(client), name="mqtt-telemetry")
                    tg.create_task(self._publish_events(client), name="mqtt-events")
            except asyncio.CancelledError:
                self._stopping = True  # the flight is over (see run)
                raise
            finally:
                await self._say_offline(client)

    async def _say_offline(self, client: aiomqtt.Client) -> None:
        """On a clean exit (no will is sent then) mark the vehicle offline, within a bound."""
        if not self._connected.is_set():
            return
        with contextlib.suppress(aiomqtt.MqttError, TimeoutError):
            async with asyncio.timeout(_CLOSE_TIMEOUT_S):
                payload = self._status("offline", "shutdown")
                await client.publish(self.status_topic, payload, qos=1, retain=True)

    # ---- the three tasks of one connection ----

    async def _publish_telemetry(self, client: aiomqtt.Client) -> None:
        periods = {k: 1.0 / hz for k, hz in self.config.rates.as_dict().items() if hz > 0.0}
        if not periods:
            await asyncio.Event().wait()  # nothing to publish: idle until cancelled
        due = dict.fromkeys(periods, time.monotonic())
        while True:
            now = time.monotonic()
            for kind, period in periods.items():
                if now < due[kind]:
                    continue
                item = self.slots.take(kind)
                if item is not None:
                    value, superseded = item
                    await _publish(client, self.telemetry_topics[kind], to_json_bytes(value), 0)
                    self.stats.published[kind] += 1
                    self.stats.superseded[kind] += superseded
                due[kind] += period
                if due[kind] < now:  # fell a whole period behind: count it, do not burst
                    self.stats.late[kind] += 1
                    due[kind] = now + period
            await asyncio.sleep(max(0.0, min(due.values()) - time.monotonic()))

    async def _publish_events(self, client: aiomqtt.Client) -> None:
        events = self.slots.events
        while True:
            while events:
                await _publish(client, self.events_topic, to_json_bytes(events[0]), 1)
                events.popleft()  # only once the broker has it: a reconnect re-sends it
                self.stats.events_published += 1
            self._wakeup_events.clear()
            if not events:
                await self._wakeup_events.wait()

    async def _serve_commands(self, client: aiomqtt.Client) -> None:
        async for message in client.messages:
            name = message.topic.value.rsplit("/", 1)[-1]
            payload = message.payload if isinstance(message.payload, bytes) else b""
            reply = self.handle(name, payload, retained=message.retain)
            await _publish(
                client, f"{self.config.prefix}/cmd/{name}/reply", reply.to_json(self._wall()), 1
            )

    # ---- commands (synchronous: decoding and the target call never await) ----

    def handle(self, name: str, payload: bytes, *, retained: bool = False) -> CommandReply:
        """Check one command and execute it if valid; the reply to send (public for tests)."""
        reply = self.desk.handle(name, payload, self.config, transport="mqtt", retained=retained)
        self.stats.replies[reply.code.value] += 1
        return reply


async def _publish(client: aiomqtt.Client, topic: str, payload: bytes, qos: int) -> None:
    """``client.publish`` in one of a session's loops (each a task of its own, begun with
    no cancellation requested), keeping a cancellation that comes as it completes."""
    await client.publish(topic, payload, qos=qos)
    keep_cancellation(0)


def cancel_requests() -> int:
    """The current task's cancellation requests not yet taken back (0 outside a task)."""
    task = asyncio.current_task()
    return 0 if task is None else task.cancelling()


def keep_cancellation(before: int) -> None:
    """Raise the cancellation an aiomqtt call swallowed (call right after one).

    aiomqtt waits for the broker with ``asyncio.wait_for``, which on Python 3.11 returns the
    result when a cancellation and the completion meet, and drops the cancellation: the loop
    that published would go on, and the session's TaskGroup (the flight's end) would wait
    for it forever. Found as a daemon that never exited after its flight. ``before`` is
    :func:`cancel_requests` when the caller began: a request more is one that was lost
    (counted, not absolute: 3.11's TaskGroup leaves a request behind on its task when a
    child fails while it exits, as a session's does when the broker goes away)."""
    if cancel_requests() > before:
        raise asyncio.CancelledError


# what a broker going away or a network failing raises (ssl.SSLError is an OSError)
_NETWORK_ERRORS = (aiomqtt.MqttError, OSError, TimeoutError)


def _describe(exc: BaseException) -> str:
    if isinstance(exc, BaseExceptionGroup):
        return "; ".join(_describe(e) for e in exc.exceptions)
    return f"{type(exc).__name__}: {exc}"
