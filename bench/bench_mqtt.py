"""The MQTT bridge against a real mosquitto on loopback.

    .venv/bin/python bench/bench_mqtt.py [--commands 500] [--seconds 10]

1. Command round trip: an ``MqttCommander`` publishes ``cmd/hold`` (QoS 1) and waits for
   ``cmd/hold/reply``; the bridge decodes, checks and calls a target in between. Median,
   p95, p99 over ``--commands`` sequential commands (goal: median <= 5 ms).
2. Telemetry at configured rates (pose 50 Hz, decision 50 Hz, vision 30 Hz, state 5 Hz)
   while a producer offers every kind at 100 Hz: the rate a subscriber receives, and how
   often the publisher fell a whole period behind.
3. The control path: the cost of ``offer`` + ``offer_decision`` per tick while the bridge
   publishes, and the lateness of a 50 Hz loop with the bridge running vs without it.
"""

from __future__ import annotations

import argparse
import asyncio
import statistics
import sys
import tempfile
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import aiomqtt

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "fixtures"))

from mosquitto import MosquittoBroker  # type: ignore[import-not-found]  # noqa: E402

from control.signals import Authority, CameraName, Decision, Mode, Phase, Setpoint  # noqa: E402
from gcs.mqtt import (  # noqa: E402
    MqttBridge,
    MqttCommander,
    MqttConfig,
    TelemetryRates,
    parse_mqtt_url,
)

RATES = TelemetryRates(pose_hz=50.0, state_hz=5.0, vision_hz=30.0, decision_hz=50.0)
DECISION = Decision(
    setpoint=Setpoint(0.4, 0.1, -0.05, 0.02),
    phase=Phase.APPROACH,
    mode=Mode.AUTONOMOUS,
    authority=Authority.AUTONOMY,
    camera=CameraName.FORWARD,
    cell=12,
    deviation=1,
    rewards=(0.5, -0.1, 1.0),
    reasons=("field", "envelope"),
)


@dataclass(frozen=True)
class _Ok:
    ok: bool = True
    message: str = "accepted"


class _Target:
    def command(self, name: str, args: Mapping[str, object], now_s: float) -> _Ok:
        return _Ok()


def _pct(values: list[float], q: float) -> float:
    return sorted(values)[min(len(values) - 1, int(q * len(values)))]


async def round_trip(config: MqttConfig, n: int) -> None:
    async with MqttBridge(config, _Target()) as bridge:
        await bridge.wait_connected(5.0)
        async with MqttCommander(config.broker, config.vehicle_id) as cmd:
            for _ in range(20):  # warm up
                await cmd.send("hold")
            times = []
            for _ in range(n):
                t0 = time.perf_counter()
                reply = await cmd.send("hold")
                times.append(time.perf_counter() - t0)
                assert reply["ok"], reply
    ms = [t * 1000 for t in times]
    print(f"command round trip ({n} x hold, QoS 1 both ways): "
          f"median {statistics.median(ms):.2f} ms, p95 {_pct(ms, 0.95):.2f} ms, "
          f"p99 {_pct(ms, 0.99):.2f} ms, max {max(ms):.2f} ms")  # fmt: skip


async def _loop(
    period_s: float, seconds: float, bridge: MqttBridge | None
) -> tuple[list[float], list[float]]:
    """A 50 Hz 'control loop': lateness per tick, and the cost of offering per tick."""
    lateness: list[float] = []
    offer_cost: list[float] = []
    n = int(seconds / period_s)
    next_t = time.monotonic()
    for i in range(n):
        next_t += period_s
        await asyncio.sleep(max(0.0, next_t - time.monotonic()))
        lateness.append(time.monotonic() - next_t)
        if bridge is not None:
            t0 = time.perf_counter()
            bridge.offer("pose", {"i": i, "north_m": 1.0, "east_m": 2.0}, float(i))
            bridge.offer("state", {"armed": True, "phase": "approach"}, float(i))
            bridge.offer("vision", {"u": 0.1, "v": -0.2, "area": 0.02}, float(i))
            bridge.offer_decision(DECISION, float(i))
            offer_cost.append(time.perf_counter() - t0)
    return lateness, offer_cost


async def telemetry_and_control_path(config: MqttConfig, seconds: float) -> None:
    base_late, _ = await _loop(0.02, min(seconds, 5.0), None)
    counts: dict[str, int] = {}
    b = config.broker
    async with aiomqtt.Client(b.host, b.port) as sub:
        await sub.subscribe(f"{config.prefix}/telemetry/#")

        async def count() -> None:
            async for m in sub.messages:
                kind = m.topic.value.rsplit("/", 1)[-1]
                counts[kind] = counts.get(kind, 0) + 1

        async with asyncio.TaskGroup() as tg, MqttBridge(config, _Target()) as bridge:
            counter = tg.create_task(count(), name="count")
            await bridge.wait_connected(5.0)
            await asyncio.sleep(0.2)
            counts.clear()
            start = time.monotonic()
            # the producer in this loop offers at 50 Hz; a second one doubles it to 100 Hz
            producer = tg.create_task(_loop(0.01, seconds, bridge), name="producer100")
            late, cost = await _loop(0.02, seconds, bridge)
            await producer
            elapsed = time.monotonic() - start
            counter.cancel()
    for kind, hz in RATES.as_dict().items():
        got = counts.get(kind, 0) / elapsed
        print(f"telemetry/{kind:8s} configured {hz:5.1f} Hz, received {got:5.1f} Hz, "
              f"fell behind {bridge.stats.late[kind]} times, "
              f"superseded (dropped stale) {bridge.stats.superseded[kind]}")  # fmt: skip
    us = [c * 1e6 for c in cost]
    print(f"offer x3 + offer_decision per tick: median {statistics.median(us):.1f} us, "
          f"p99 {_pct(us, 0.99):.1f} us, max {max(us):.1f} us")  # fmt: skip
    lm, bm = [x * 1000 for x in late], [x * 1000 for x in base_late]
    print(f"50 Hz loop lateness with the bridge publishing: "
          f"median {statistics.median(lm):.2f} ms, p99 {_pct(lm, 0.99):.2f} ms, "
          f"max {max(lm):.2f} ms; without: median {statistics.median(bm):.2f} ms, "
          f"p99 {_pct(bm, 0.99):.2f} ms, max {max(bm):.2f} ms")  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--commands", type=int, default=500)
    parser.add_argument("--seconds", type=float, default=10.0)
    args = parser.parse_args()
    print(f"command: .venv/bin/python bench/bench_mqtt.py --commands {args.commands} "
          f"--seconds {args.seconds:g}")  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        broker = MosquittoBroker(Path(tmp))
        broker.start()
        try:
            config = MqttConfig(
                broker=parse_mqtt_url(broker.url()), vehicle_id="bench", rates=RATES
            )
            asyncio.run(round_trip(config, args.commands))
            asyncio.run(telemetry_and_control_path(config, args.seconds))
        finally:
            broker.stop()


if __name__ == "__main__":
    main()
