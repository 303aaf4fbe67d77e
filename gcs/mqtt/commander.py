"""The other end of the bridge: send commands to one vehicle and await their replies.

Used by the tests, ``bench/bench_mqtt.py`` and any remote tool::

    async with MqttCommander(parse_mqtt_url("mqtt://op:pw@broker"), "helipad1") as cmd:
        reply = await cmd.send("set_mode", {"mode": "assistive"})
        assert reply["ok"], reply["message"]
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import time
import uuid
from collections.abc import Mapping
from types import TracebackType
from typing import Self

import aiomqtt

from .bridge import NO_DELAY
from .commands import encode_command
from .config import BrokerAddress

__all__ = ["MqttCommander", "ReplyTimeout"]


class ReplyTimeout(TimeoutError):
    """No reply arrived within the deadline."""


class MqttCommander:
    """An MQTT client that publishes ``cmd/{name}`` and matches ``cmd/{name}/reply`` by id."""

    def __init__(
        self,
        broker: BrokerAddress,
        vehicle_id: str,
        *,
        topic_root: str = "helipad",
        secret: str | None = None,
        identifier: str | None = None,
    ) -> None:
        self.broker = broker
        self.prefix = f"{topic_root}/{vehicle_id}"
        self.secret = secret
        self._identifier = identifier or f"helipad-commander-{uuid.uuid4().hex[:8]}"
        self._pending: dict[str, asyncio.Future[dict[str, object]]] = {}
        self._client: aiomqtt.Client | None = None
        self._stack = contextlib.AsyncExitStack()

    async def __aenter__(self) -> Self:
        b = self.broker
        client = aiomqtt.Client(
            b.host,
            b.port,
            username=b.username,
            password=b.password,
            identifier=self._identifier,
            socket_options=NO_DELAY,
        )
        await self._stack.enter_async_context(client)
        try:
            await client.subscribe(f"{self.prefix}/cmd/+/reply", qos=1)
            task = asyncio.get_running_loop().create_task(self._replies(client), name="replies")
            self._stack.push_async_callback(_cancel, task)
        except BaseException:
            await self._stack.aclose()
            raise
        self._client = client
        return self

    async def __aexit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self._client = None
        await self._stack.aclose()

    async def _replies(self, client: aiomqtt.Client) -> None:
        with contextlib.suppress(aiomqtt.MqttError):  # disconnected: pending sends time out
            async for message in client.messages:
                if not isinstance(message.payload, bytes):
                    continue
                with contextlib.suppress(ValueError, AttributeError):
                    body = json.loads(message.payload)
                    future = self._pending.get(str(body.get("id")))
                    if future is not None and not future.done():
                        future.set_result(body)

    async def publish_raw(self, name: str, payload: bytes, *, retain: bool = False) -> None:
        """Publish any bytes on ``cmd/{name}`` (tests of malformed input use this)."""
        if self._client is None:
            raise RuntimeError("use MqttCommander as an async context manager")
        await self._client.publish(f"{self.prefix}/cmd/{name}", payload, qos=1, retain=retain)

    async def send_raw(
        self, name: str, payload: bytes, request_id: str, *, timeout_s: float = 5.0
    ) -> dict[str, object]:
        """Publish ``payload`` and wait for the reply carrying ``request_id``."""
        future: asyncio.Future[dict[str, object]] = asyncio.get_running_loop().create_future()
        self._pending[request_id] = future
        try:
            await self.publish_raw(name, payload)
            async with asyncio.timeout(timeout_s):
                return await future
        except TimeoutError:
            raise ReplyTimeout(f"no reply to {name} {request_id} within {timeout_s} s") from None
        finally:
            self._pending.pop(request_id, None)

    async def send(
        self,
        name: str,
        args: Mapping[str, object] | None = None,
        *,
        ttl_s: float = 2.0,
        timeout_s: float = 5.0,
        request_id: str | None = None,
        timestamp_s: float | None = None,
    ) -> dict[str, object]:
        """Send one command (signed if the commander has a secret); the reply as a dict."""
        rid = request_id or uuid.uuid4().hex
        stamp = time.time() if timestamp_s is None else timestamp_s
        payload = encode_command(
            name, args, request_id=rid, timestamp_s=stamp, ttl_s=ttl_s, secret=self.secret
        )
        return await self.send_raw(name, payload, rid, timeout_s=timeout_s)


async def _cancel(task: asyncio.Task[None]) -> None:
    task.cancel()
    with contextlib.suppress(asyncio.CancelledError):
        await task
