"""Run one MQTT bridge in its own process (for the kill -9 / last-will test).

    python tests/gcs/mqtt/bridge_process.py URL VEHICLE_ID KEEPALIVE_S

Prints ``connected`` once the bridge is online, then one JSON line per command that
reached the target; offers telemetry at 20 Hz until killed.
"""

from __future__ import annotations

import asyncio
import json
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass


@dataclass(frozen=True)
class _Result:
    ok: bool
    message: str = ""


class _PrintingTarget:
    def command(self, name: str, args: Mapping[str, object], now_s: float) -> _Result:
        print(json.dumps({"command": name, "args": dict(args)}), flush=True)
        return _Result(True, "ok")


async def main(url: str, vehicle_id: str, keepalive_s: int) -> None:
    from gcs.mqtt import MqttBridge, MqttConfig

    config = MqttConfig.from_url(url, vehicle_id, keepalive_s=keepalive_s)
    async with MqttBridge(config, _PrintingTarget()) as bridge:
        await bridge.wait_connected(10.0)
        print("connected", flush=True)
        while True:
            bridge.offer("pose", {"t": time.time()})
            await asyncio.sleep(0.05)


if __name__ == "__main__":
    asyncio.run(main(sys.argv[1], sys.argv[2], int(sys.argv[3])))
