"""docs/mosquitto/acl on a real mosquitto with passwords: the vehicle logs in as its id,
the operator commands, the observer reads telemetry but cannot command or forge; TLS."""

from __future__ import annotations

import asyncio
import sys
from pathlib import Path

import aiomqtt
import pytest

sys.path.insert(0, str(Path(__file__).parent))

from mosquitto import MosquittoBroker
from mqtt_helpers import RecordingTarget, listen

from gcs.mqtt import (
    MqttBridge,
    MqttCommander,
    MqttConfig,
    ReplyTimeout,
    parse_mqtt_url,
)


def test_observer_reads_telemetry_but_cannot_command_operator_can(
    secured_broker: MosquittoBroker,
) -> None:
    b = secured_broker
    vehicle = parse_mqtt_url(b.url("helipad1"))
    operator, observer = parse_mqtt_url(b.url("operator")), parse_mqtt_url(b.url("observer"))
    target = RecordingTarget()
    config = MqttConfig(broker=vehicle, vehicle_id="helipad1")

    async def main() -> None:
        async with (
            MqttBridge(config, target) as bridge,
            listen(
                observer, "helipad/+/status", "helipad/+/telemetry/#", "helipad/+/events"
            ) as obs,
        ):
            await bridge.wait_connected(5.0)
            bridge.offer("pose", {"north_m": 1.0})
            bridge.publish_event("phase", 0.0, phase="search")
            pose, events = "helipad/helipad1/telemetry/pose", "helipad/helipad1/events"
            await obs.wait_for(lambda: obs.on(pose) and obs.on(events))
            assert obs.on("helipad/helipad1/status")[-1]["status"] == "online"  # type: ignore[index]

            async with MqttCommander(observer, "helipad1") as sneaky:
                with pytest.raises(ReplyTimeout):  # the broker drops it: no reply, no effect
                    await sneaky.send("land", timeout_s=1.0)
            async with MqttCommander(operator, "helipad1") as cmd:
                reply = await cmd.send("land")
                assert reply["ok"]
                # the operator cannot forge telemetry, and nobody sees a forged reply
                await cmd._client.publish("helipad/helipad1/telemetry/pose", b'{"forged":1}')  # type: ignore[union-attr]
            async with aiomqtt.Client(observer.host, observer.port, username="observer",
                                      password=observer.password) as fake:  # fmt: skip
                await fake.publish("helipad/helipad1/telemetry/pose", b'{"forged":2}', qos=1)
                await fake.publish("helipad/helipad1/status", b'{"status":"offline"}', qos=1)
            await asyncio.sleep(0.5)
            assert all("forged" not in p for p in obs.on("helipad/helipad1/telemetry/pose"))  # type: ignore[operator]
            assert obs.on("helipad/helipad1/status")[-1]["status"] == "online"  # type: ignore[index]

    asyncio.run(asyncio.wait_for(main(), 60))
    assert [name for name, _, _ in target.calls] == ["land"]


def test_a_vehicle_cannot_act_for_another_and_bad_passwords_stay_out(
    secured_broker: MosquittoBroker,
) -> None:
    b = secured_broker
    vehicle = parse_mqtt_url(b.url("helipad1"))
    operator = parse_mqtt_url(b.url("operator"))
    wrong = parse_mqtt_url(f"mqtt://helipad1:not-the-password@{b.host}:{b.port}")

    async def main() -> None:
        # logged in as helipad1 but claiming to be helipad2: cannot read helipad2's commands
        impostor_target = RecordingTarget()
        impostor = MqttConfig(broker=vehicle, vehicle_id="helipad2")
        async with MqttBridge(impostor, impostor_target) as bridge:
            await bridge.wait_connected(5.0)
            async with MqttCommander(operator, "helipad2") as cmd:
                with pytest.raises(ReplyTimeout):
                    await cmd.send("takeoff", timeout_s=1.0)
        assert impostor_target.calls == []

        locked_out = MqttConfig(broker=wrong, reconnect_min_s=0.1, reconnect_max_s=0.2)
        async with MqttBridge(locked_out, RecordingTarget()) as bridge:
            await asyncio.sleep(1.0)
            assert not bridge.connected
            assert "authori" in bridge.stats.last_error.lower(), bridge.stats.last_error

    asyncio.run(asyncio.wait_for(main(), 60))


def test_tls_with_a_ca_file_and_password(tmp_path: Path) -> None:
    b = MosquittoBroker(tmp_path / "tls", users={"helipad1": "vehicle-pw"}, tls=True)
    b.start()
    try:
        address = parse_mqtt_url(b.url("helipad1"))
        assert address.tls
        target = RecordingTarget()
        good = MqttConfig(broker=address, ca_file=b.ca_file)
        untrusted = MqttConfig(broker=address, client_id="no-ca", reconnect_min_s=0.1)

        async def main() -> None:
            async with MqttBridge(good, target) as bridge:
                await bridge.wait_connected(5.0)
                assert bridge.stats.connections == 1
            async with MqttBridge(untrusted, target) as bridge:  # system CAs do not know ours
                await asyncio.sleep(1.0)
                assert not bridge.connected
                assert "CERTIFICATE_VERIFY_FAILED" in bridge.stats.last_error, (
                    bridge.stats.last_error
                )

        asyncio.run(asyncio.wait_for(main(), 30))
    finally:
        b.stop()
