"""The bridge's connection against a real mosquitto: the last will after ``kill -9``,
telemetry at its configured rates, and a broker restart that a 50 Hz loop never feels."""

from __future__ import annotations

import asyncio
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).parent))

from mosquitto import MosquittoBroker
from mqtt_helpers import RecordingTarget, listen

from gcs.mqtt import (
    MqttBridge,
    MqttCommander,
    MqttConfig,
    TelemetryRates,
    parse_mqtt_url,
)

ROOT = Path(__file__).resolve().parents[3]
RUNNER = Path(__file__).with_name("bridge_process.py")


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGSTOP], ids=["kill-9", "frozen"])
def test_the_last_will_says_offline_after_kill_9_within_the_keepalive(
    broker: MosquittoBroker, sig: signal.Signals
) -> None:
    """SIGKILL: the kernel closes the socket, the will goes out at once. SIGSTOP (a hung
    process or a dead link): the broker waits for 1.5 x keepalive of silence, then checks
    on its own coarse timer (mosquitto 2.0.11: measured 5.8 s for keepalive 1 s or 2 s)."""
    keepalive_s = 2
    address = parse_mqtt_url(broker.url())
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    proc = subprocess.Popen(
        [sys.executable, str(RUNNER), broker.url(), "killme", str(keepalive_s)],
        stdout=subprocess.PIPE,
        cwd=ROOT,
        env=env,
    )
    try:
        assert proc.stdout is not None
        assert proc.stdout.readline().strip() == b"connected"

        async def main() -> float:
            async with listen(address, "helipad/killme/status") as status:
                await status.wait_for(lambda: status.messages)
                assert status.messages[-1][1]["status"] == "online"  # type: ignore[index]
                killed_at = time.monotonic()
                os.kill(proc.pid, sig)
                await status.wait_for(lambda: len(status.messages) >= 2, timeout_s=15.0)
                elapsed = time.monotonic() - killed_at
                body = status.messages[-1][1]
                assert isinstance(body, dict)
                assert (body["status"], body["reason"]) == ("offline", "connection lost")
                return elapsed

        elapsed = asyncio.run(main())
        if sig == signal.SIGKILL:
            assert elapsed < 1.0, elapsed
        else:
            assert 1.5 * keepalive_s * 0.9 < elapsed < 1.5 * keepalive_s + 5.0, elapsed
        print(f"last will after {sig.name}: {elapsed * 1000:.0f} ms")
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.wait(5)
        if proc.stdout is not None:
            proc.stdout.close()

    async def retained() -> None:  # and it stays retained for later observers
        async with listen(address, "helipad/killme/status") as late:
            await late.wait_for(lambda: late.messages)
            assert late.messages[0][2]
            assert late.messages[0][1]["status"] == "offline"  # type: ignore[index]

    asyncio.run(retained())


def test_telemetry_goes_out_at_the_configured_rates_with_only_the_newest_values(
    broker: MosquittoBroker,
) -> None:
    address = parse_mqtt_url(broker.url())
    rates = TelemetryRates(pose_hz=20.0, state_hz=2.0, vision_hz=0.0, decision_hz=10.0)
    config = MqttConfig(broker=address, vehicle_id="rate", rates=rates)
    duration_s = 2.0

    async def main() -> None:
        async with (
            listen(address, "helipad/rate/telemetry/#") as telemetry,
            MqttBridge(config, RecordingTarget()) as bridge,
        ):
            await bridge.wait_connected(5.0)
            start = time.monotonic()
            seq = 0
            while time.monotonic() - start < duration_s:  # a 100 Hz producer
                seq += 1
                for kind in ("pose", "state", "vision", "decision"):
                    bridge.offer(kind, {"seq": seq})  # type: ignore[arg-type]
                await asyncio.sleep(0.01)
            await asyncio.sleep(0.3)
            pose = telemetry.on("helipad/rate/telemetry/pose")
            state = telemetry.on("helipad/rate/telemetry/state")
            decision = telemetry.on("helipad/rate/telemetry/decision")
            assert telemetry.on("helipad/rate/telemetry/vision") == []  # 0 Hz = off
            print(
                f"in {duration_s} s: pose {len(pose)}, decision {len(decision)}, state {len(state)}"
            )
            assert 20.0 * duration_s * 0.8 <= len(pose) <= 20.0 * duration_s + 2
            assert 10.0 * duration_s * 0.8 <= len(decision) <= 10.0 * duration_s + 2
            assert 3 <= len(state) <= 6
            seqs = [body["seq"] for body in pose]  # type: ignore[index]
            assert seqs == sorted(set(seqs))  # never a stale value after a newer one
            assert seqs[-1] == seq  # the newest one went out
            assert bridge.stats.superseded["pose"] > 0  # intermediate values were dropped
            assert bridge.stats.late["pose"] <= 2

    asyncio.run(asyncio.wait_for(main(), 30))


async def _control_loop(period_s: float, lateness_s: list[float], stop: asyncio.Event) -> None:
    next_t = time.monotonic()
    while not stop.is_set():
        next_t += period_s
        await asyncio.sleep(max(0.0, next_t - time.monotonic()))
        lateness_s.append(time.monotonic() - next_t)


def test_broker_restart_the_bridge_reconnects_and_a_50_hz_loop_is_not_delayed(
    broker: MosquittoBroker,
) -> None:
    address = parse_mqtt_url(broker.url())
    config = MqttConfig(
        broker=address, vehicle_id="restart", keepalive_s=2, reconnect_min_s=0.05,
        reconnect_max_s=0.5,
    )  # fmt: skip
    lateness: list[float] = []
    baseline: list[float] = []

    async def offer_forever(bridge: MqttBridge) -> None:
        n = 0
        while True:
            n += 1
            bridge.offer("pose", {"n": n})
            await asyncio.sleep(0.02)

    async def main() -> None:
        await asyncio.wait_for(_control_loop(0.02, baseline, _stop_after(asyncio.Event(), 1.0)), 5)
        stop = asyncio.Event()
        target = RecordingTarget()
        async with MqttBridge(config, target) as bridge, asyncio.TaskGroup() as tg:
            loop_task = tg.create_task(_control_loop(0.02, lateness, stop), name="control")
            producer = tg.create_task(offer_forever(bridge), name="producer")
            await bridge.wait_connected(5.0)
            async with listen(address, "helipad/restart/telemetry/pose") as before:
                await before.wait_for(lambda: len(before.messages) >= 5)
            await asyncio.to_thread(broker.kill)  # the broker vanishes mid-run
            await asyncio.sleep(0.5)
            assert not bridge.connected
            await asyncio.to_thread(broker.start)
            await bridge.wait_connected(10.0)
            assert bridge.stats.connections == 2
            async with listen(address, "helipad/restart/#") as after:
                await after.wait_for(lambda: len(after.on("helipad/restart/telemetry/pose")) >= 5)
                (status,) = after.on("helipad/restart/status")  # re-published, retained
                assert status["status"] == "online"  # type: ignore[index]
            async with MqttCommander(address, "restart") as cmd:  # re-subscribed to commands
                assert (await cmd.send("hold"))["ok"]
            stop.set()
            producer.cancel()
            await loop_task

    asyncio.run(asyncio.wait_for(main(), 60))
    worst, base_worst = max(lateness) * 1000, max(baseline) * 1000
    print(f"50 Hz loop over a broker restart: {len(lateness)} ticks, worst lateness "
          f"{worst:.2f} ms (baseline without the bridge {base_worst:.2f} ms)")  # fmt: skip
    assert len(lateness) > 50
    assert worst < max(10.0, 3.0 * base_worst), (worst, base_worst)


def _stop_after(stop: asyncio.Event, seconds: float) -> asyncio.Event:
    asyncio.get_running_loop().call_later(seconds, stop.set)
    return stop


def test_no_broker_at_start_the_bridge_keeps_trying_and_connects_when_it_appears(
    tmp_path: Path,
) -> None:
    late_broker = MosquittoBroker(tmp_path / "late")
    address = parse_mqtt_url(late_broker.url())
    config = MqttConfig(broker=address, reconnect_min_s=0.05, reconnect_max_s=0.3)

    async def main() -> None:
        async with MqttBridge(config, RecordingTarget()) as bridge:
            await asyncio.sleep(0.8)
            assert not bridge.connected
            assert bridge.stats.last_error  # why it is not connected, for the status line
            await asyncio.to_thread(late_broker.start)
            await bridge.wait_connected(5.0)

    try:
        asyncio.run(asyncio.wait_for(main(), 30))
    finally:
        late_broker.stop()
