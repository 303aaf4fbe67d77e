"""Every vehicle on a broker, as its bridge publishes it: the fleet view's MQTT side.

:class:`FleetWatcher` subscribes to ``{root}/+/status`` (retained: a vehicle that is
offline, or started before the watcher, is known at once), ``{root}/+/telemetry/state`` and
``{root}/+/events``, and keeps the newest of each per vehicle id; it reconnects with the
bridge's backoff when the broker goes away. It only reads: it publishes nothing.
"""

from __future__ import annotations

import asyncio
import json
import logging
import math
import random
import ssl
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field

import aiomqtt

from gcs.retry import Backoff

from .bridge import cancel_requests, keep_cancellation
from .config import BrokerAddress

__all__ = ["FleetWatcher", "VehicleView"]

log = logging.getLogger("gcs.mqtt.fleet")

_ALERTS = frozenset({"failsafe", "signal"})  # event kinds shown as alerts


@dataclass
class VehicleView:
    """One vehicle as the broker tells it."""

    vehicle_id: str
    status: dict[str, object] | None = None
    state: dict[str, object] | None = None
    events: deque[dict[str, object]] = field(default_factory=lambda: deque(maxlen=20))
    last_seen_unix: float = math.nan

    def json(self, now_unix: float) -> dict[str, object]:
        status = self.status or {}
        alerts = [e for e in self.events if e.get("event") in _ALERTS or "lost" in str(e)]
        age = now_unix - self.last_seen_unix
        return {
            "vehicle_id": self.vehicle_id,
            "online": status.get("status") == "online",
            "status": self.status,
            "state": self.state,
            "alerts": alerts[-5:],
            "events": list(self.events)[-10:],
            "seen_s_ago": round(age, 1) if math.isfinite(age) else None,
            "console_url": status.get("console_url"),
        }


class FleetWatcher:
    """The vehicles publishing under ``topic_root`` on one broker (run :meth:`run`)."""

    def __init__(
        self,
        broker: BrokerAddress,
        topic_root: str = "helipad",
        *,
        wall_clock: Callable[[], float] = time.time,
        reconnect_min_s: float = 0.2,
        reconnect_max_s: float = 5.0,
    ) -> None:
        self.broker = broker
        self.topic_root = topic_root
        self.vehicles: dict[str, VehicleView] = {}
        self.connected = False
        self.last_error = ""
        self._wall = wall_clock
        self._backoff = Backoff(reconnect_min_s, reconnect_max_s)
        self._rng = random.Random()

    def fleet(self) -> list[dict[str, object]]:
        now = self._wall()
        return [self.vehicles[v].json(now) for v in sorted(self.vehicles)]

    def handle(self, topic: str, payload: bytes) -> None:
        """One message: ``{root}/{vehicle}/status``, ``…/telemetry/state`` or ``…/events``."""
        parts = topic.split("/")
        if len(parts) < 3 or parts[0] != self.topic_root:
            return
        vehicle, kind = parts[1], "/".join(parts[2:])
        try:
            body = json.loads(payload)
        except (ValueError, UnicodeDecodeError):
            return  # not ours to judge: shown as nothing
        if not isinstance(body, dict):
            return
        view = self.vehicles.setdefault(vehicle, VehicleView(vehicle))
        if kind == "status":
            view.status = body
        elif kind == "telemetry/state":
            view.state = body
        elif kind == "events":
            view.events.append(body)
        else:
            return
        view.last_seen_unix = self._wall()

    async def run(self) -> None:
        """Connect, subscribe, keep the views; reconnect with backoff until cancelled."""
        failures = 0
        while True:
            try:
                await self._session()
                failures = 0
            except (aiomqtt.MqttError, OSError, TimeoutError) as err:
                self.last_error = f"{type(err).__name__}: {err}"
                log.warning("MQTT %s: %s", self.broker.redacted(), self.last_error)
            finally:
                self.connected = False
            failures += 1
            await asyncio.sleep(self._backoff.delay_s(failures, self._rng))

    async def _session(self) -> None:
        before = cancel_requests()
        b = self.broker
        tls = ssl.create_default_context() if b.tls else None
        async with aiomqtt.Client(
            b.host, b.port, username=b.username, password=b.password, tls_context=tls,
            identifier=f"helipad-console-{self._rng.getrandbits(32):08x}", clean_session=True,
        ) as client:  # fmt: skip
            for kind in ("status", "telemetry/state", "events"):
                await client.subscribe(f"{self.topic_root}/+/{kind}", qos=1)
                keep_cancellation(before)  # or the loop below never ends
            self.connected = True
            async for message in client.messages:
                payload = message.payload if isinstance(message.payload, bytes) else b""
                self.handle(message.topic.value, payload)
