"""The flight's end stops the bridge's loops even when aiomqtt loses the cancellation.

aiomqtt waits for the broker with ``asyncio.wait_for``; on Python 3.11 a cancellation that
meets the broker's answer is dropped and the publish returns. The loop that published went
on, its session's TaskGroup waited for it, and the daemon never exited after its flight
(seen once in about ten runs of the broker-restart flight, always in this loop). The fake
client here publishes as aiomqtt does then, every time.
"""

from __future__ import annotations

import asyncio
import contextlib
import sys
from collections.abc import Callable, Coroutine
from pathlib import Path
from typing import Any

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from mqtt_helpers import RecordingTarget

from gcs.mqtt import MqttBridge, MqttConfig, parse_mqtt_url
from gcs.mqtt.bridge import cancel_requests, keep_cancellation


class _LosingClient:
    """``publish`` blocks until cancelled, then returns as if the broker had answered."""

    def __init__(self) -> None:
        self.publishing = asyncio.Event()
        self.published = 0

    async def publish(
        self, topic: str, payload: bytes | None = None, qos: int = 0, retain: bool = False
    ) -> None:
        self.publishing.set()
        # the answer came with the cancellation: 3.11's wait_for returns it
        with contextlib.suppress(asyncio.CancelledError):
            await asyncio.sleep(3600.0)
        self.published += 1


def _bridge() -> MqttBridge:
    config = MqttConfig(broker=parse_mqtt_url("mqtt://127.0.0.1:1"), vehicle_id="c1")
    return MqttBridge(config, RecordingTarget(), background=False)


def _telemetry(bridge: MqttBridge, client: Any) -> Coroutine[Any, Any, None]:
    bridge.offer("pose", {"north_m": 1.0})
    return bridge._publish_telemetry(client)


def _events(bridge: MqttBridge, client: Any) -> Coroutine[Any, Any, None]:
    bridge.publish_event("phase search->approach")
    return bridge._publish_events(client)


@pytest.mark.parametrize("loop", [_telemetry, _events], ids=["telemetry", "events"])
def test_a_loop_cancelled_in_a_publish_that_loses_it_still_ends(
    loop: Callable[[MqttBridge, Any], Coroutine[Any, Any, None]],
) -> None:
    async def main() -> None:
        bridge, client = _bridge(), _LosingClient()
        task = asyncio.create_task(loop(bridge, client))
        async with asyncio.timeout(5.0):
            await client.publishing.wait()
        task.cancel()
        done, _ = await asyncio.wait({task}, timeout=5.0)
        assert done, "the loop went on after its cancellation was lost"
        assert task.cancelled()
        assert client.published == 1

    asyncio.run(main())


def test_keep_cancellation_raises_for_a_request_more_than_before() -> None:
    async def main() -> None:
        me = asyncio.current_task()
        assert me is not None
        keep_cancellation(0)  # none requested: nothing happens
        with contextlib.suppress(BaseExceptionGroup):  # 3.11 leaves a request behind here
            async with asyncio.TaskGroup() as tg:
                tg.create_task(_fails_soon())
        before = cancel_requests()
        keep_cancellation(before)  # a request left behind is not a new one
        me.cancel()
        with contextlib.suppress(asyncio.CancelledError):  # lost, as in aiomqtt's wait
            await asyncio.sleep(0)
        with pytest.raises(asyncio.CancelledError):
            keep_cancellation(before)
        while me.cancelling():
            me.uncancel()

    asyncio.run(main())


async def _fails_soon() -> None:
    await asyncio.sleep(0.01)
    raise OSError("the broker went away")
