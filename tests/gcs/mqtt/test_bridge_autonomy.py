"""The real ``control.autonomy.Autonomy`` as the bridge's command target, over mosquitto:
its own verdicts come back as replies, and refused commands leave its state alone."""

from __future__ import annotations

import asyncio

from mosquitto import MosquittoBroker

from control.autonomy import Autonomy
from control.signals import Mode, Phase
from gcs.mqtt import MqttBridge, MqttCommander, MqttConfig, parse_mqtt_url
from gcs.pilot import MqttPilotSource, PilotMerger


def test_commands_reach_the_real_autonomy_and_its_verdicts_come_back(
    broker: MosquittoBroker,
) -> None:
    address = parse_mqtt_url(broker.url())
    autonomy = Autonomy()
    pilot = MqttPilotSource()
    merger = PilotMerger([pilot])
    clock = [10.0]
    config = MqttConfig(broker=address)

    async def main() -> None:
        bridge = MqttBridge(config, autonomy, pilot_sink=pilot.push, clock=lambda: clock[0])
        async with bridge, MqttCommander(address, config.vehicle_id) as cmd:
            await bridge.wait_connected(5.0)
            assert autonomy.phase is Phase.IDLE
            reply = await cmd.send("takeoff")
            assert reply["ok"], reply
            assert autonomy.phase is Phase.TAKEOFF
            again = await cmd.send("takeoff")  # not idle any more: the autonomy says no
            assert (again["ok"], again["code"]) == (False, "rejected")
            assert "takeoff needs idle or landed" in str(again["message"])
            assert autonomy.phase is Phase.TAKEOFF
            bad = await cmd.send("set_mode", {"mode": "kamikaze"})
            assert bad["code"] == "malformed" and autonomy.mode is Mode.AUTONOMOUS
            ok = await cmd.send("set_mode", {"mode": "manual"})
            assert ok["ok"], ok
            assert autonomy.mode is Mode.MANUAL
            sample = await cmd.send("pilot", {"forward": 0.6})
            assert sample["ok"]
            got = merger.sample(clock[0])
            assert got is not None and (got.source, got.forward) == ("mqtt", 0.6)
            assert merger.sample(clock[0] + 0.6) is None  # the stream stopped: no input

    asyncio.run(asyncio.wait_for(main(), 30))
