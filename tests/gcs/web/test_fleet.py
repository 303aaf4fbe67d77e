"""The fleet page's side: two vehicles' real MQTT bridges on a real mosquitto, watched by
``FleetWatcher`` and served by ``FleetConsole`` (no daemon): both listed with their phase,
authority, failsafes, alerts and console link; one going offline shows its last will."""

from __future__ import annotations

import asyncio
import contextlib
import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import aiohttp
import pytest

from gcs.mqtt import FleetWatcher, MqttBridge, MqttConfig, parse_mqtt_url
from gcs.urls import Listen
from gcs.web.fleet import FleetConsole

sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "fixtures"))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "mqtt"))
sys.path.insert(0, str(Path(__file__).resolve().parent))
from console_rig import free_port
from mosquitto import MosquittoBroker
from mqtt_helpers import RecordingTarget
from openapi_check import check


def _state(phase: str, failsafes: list[str]) -> dict[str, object]:
    return {"phase": phase, "mode": "autonomous", "authority": "autonomy", "camera": "forward",
            "failsafes": failsafes, "streaming": True}  # fmt: skip


@pytest.fixture(scope="module")
def broker(tmp_path_factory: pytest.TempPathFactory) -> Any:
    b = MosquittoBroker(tmp_path_factory.mktemp("broker"))
    b.start()
    try:
        yield b
    finally:
        b.stop()


def test_the_fleet_lists_every_vehicle_on_the_broker(broker: MosquittoBroker) -> None:
    asyncio.run(_fleet(broker.url()))


async def _until(what: Any, timeout_s: float = 10.0) -> Any:
    for _ in range(int(timeout_s / 0.05)):
        value = await what()
        if value:
            return value
        await asyncio.sleep(0.05)
    raise AssertionError("timed out")


async def _fleet(url: str) -> None:
    address = parse_mqtt_url(url)
    watcher = FleetWatcher(address)
    port = free_port()
    page = FleetConsole(watcher, Listen("127.0.0.1", port), shutdown_s=0.2)
    base = f"http://127.0.0.1:{port}"
    async with contextlib.AsyncExitStack() as stack:
        bridges = {}
        for vid in ("alpha", "bravo"):
            cfg = MqttConfig(broker=address, vehicle_id=vid, keepalive_s=1)
            bridge = MqttBridge(cfg, RecordingTarget())
            bridge.console_url = f"http://127.0.0.1:1{len(bridges)}000/"
            bridges[vid] = await stack.enter_async_context(bridge)
            await bridge.wait_connected(10.0)
        await stack.enter_async_context(page)
        watching = asyncio.create_task(watcher.run())

        async def connected() -> bool:
            return watcher.connected

        await _until(connected)
        bridges["bravo"].publish_event("failsafe", 3.0, message="no_frame began")
        try:
            async with aiohttp.ClientSession() as s:

                async def both() -> list[dict[str, Any]] | None:
                    bridges["alpha"].offer("state", _state("search", []))  # each tick
                    bridges["bravo"].offer("state", _state("approach", ["no_frame"]))
                    async with s.get(base + "/api/v1/fleet") as resp:
                        data = await resp.read()
                        check(base, "get", "/api/v1/fleet", resp.status, resp.content_type, data)
                    vehicles: list[dict[str, Any]] = json.loads(data)["vehicles"]
                    ready = [v for v in vehicles if v["state"] and v["online"]]
                    alerts = any(v["alerts"] for v in vehicles)
                    return vehicles if len(ready) == 2 and alerts else None

                vehicles = await _until(both)
                alpha, bravo = vehicles
                assert (alpha["vehicle_id"], bravo["vehicle_id"]) == ("alpha", "bravo")
                assert alpha["state"]["phase"] == "search" and alpha["alerts"] == []
                assert bravo["state"]["failsafes"] == ["no_frame"]
                assert bravo["alerts"][0]["message"] == "no_frame began"
                assert bravo["console_url"] == "http://127.0.0.1:11000/"
                async with s.get(base + "/") as resp:
                    assert "/static/fleet.js" in await resp.text()
                # a vehicle whose daemon goes away: its status says offline
                await bridges["alpha"].__aexit__(None, None, None)

                async def alpha_offline() -> bool:
                    async with s.get(base + "/api/v1/fleet") as resp:
                        first = (await resp.json())["vehicles"][0]
                    return first["online"] is False and first["status"]["reason"] == "shutdown"

                await _until(alpha_offline)
        finally:
            watching.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await watching


def test_helipad_console_refuses_a_bad_broker_url_in_one_line() -> None:
    r = subprocess.run([sys.executable, "-m", "gcs.cli", "console", "--mqtt", "http://x"],
                       capture_output=True, text=True, timeout=60)  # fmt: skip
    assert r.returncode == 2 and r.stderr.count("\n") == 1, r.stderr
    assert "helipad console: error: --mqtt" in r.stderr
