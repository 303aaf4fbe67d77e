"""Shared pieces of the MQTT tests: a recording command target and a topic listener."""

from __future__ import annotations

import asyncio
import contextlib
import json
from collections.abc import AsyncIterator, Mapping
from dataclasses import dataclass, field

import aiomqtt

from control.signals import PilotInput
from gcs.mqtt import BrokerAddress


@dataclass(frozen=True)
class Result:
    ok: bool
    message: str = ""


@dataclass
class RecordingTarget:
    """A CommandTarget that records what reached it; ``refuse`` names commands it says no to."""

    refuse: frozenset[str] = frozenset()
    fail: frozenset[str] = frozenset()
    calls: list[tuple[str, dict[str, object], float]] = field(default_factory=list)

    def command(self, name: str, args: Mapping[str, object], now_s: float) -> Result:
        if name in self.fail:
            raise RuntimeError(f"{name} blew up")
        self.calls.append((name, dict(args), now_s))
        if name in self.refuse:
            return Result(False, f"{name} refused in this phase")
        return Result(True, f"{name} accepted")


@dataclass
class PilotRecorder:
    samples: list[PilotInput] = field(default_factory=list)

    def __call__(self, sample: PilotInput) -> None:
        self.samples.append(sample)


class Listener:
    """Subscribes to topic filters and collects (topic, json, retain) in order."""

    def __init__(self, client: aiomqtt.Client) -> None:
        self.client = client
        self.messages: list[tuple[str, object, bool]] = []
        self._arrived = asyncio.Event()

    async def _pump(self) -> None:
        with contextlib.suppress(aiomqtt.MqttError):
            async for m in self.client.messages:
                raw = m.payload if isinstance(m.payload, bytes) else b""
                try:
                    body: object = json.loads(raw)
                except ValueError:
                    body = raw
                self.messages.append((m.topic.value, body, m.retain))
                self._arrived.set()

    def on(self, topic: str) -> list[object]:
        return [body for t, body, _ in self.messages if t == topic]

    async def wait_for(self, predicate: object, timeout_s: float = 5.0) -> None:
        assert callable(predicate)
        async with asyncio.timeout(timeout_s):
            while not predicate():
                self._arrived.clear()
                await self._arrived.wait()


@contextlib.asynccontextmanager
async def listen(
    broker: BrokerAddress, *filters: str, identifier: str | None = None
) -> AsyncIterator[Listener]:
    client = aiomqtt.Client(
        broker.host,
        broker.port,
        username=broker.username,
        password=broker.password,
        identifier=identifier,
    )
    async with client:
        for f in filters:
            await client.subscribe(f, qos=1)
        listener = Listener(client)
        task = asyncio.get_running_loop().create_task(listener._pump(), name="listener")
        try:
            yield listener
        finally:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task
