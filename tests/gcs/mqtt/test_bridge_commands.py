"""The bridge against a real mosquitto: retained status, every command and its reply,
rejected commands that change nothing, signed commands and replays."""

from __future__ import annotations

import asyncio
import dataclasses
import json
import sys
import time
from collections.abc import Awaitable, Callable
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from mosquitto import MosquittoBroker
from mqtt_helpers import PilotRecorder, RecordingTarget, listen

from gcs.mqtt import MqttBridge, MqttCommander, MqttConfig, parse_mqtt_url
from gcs.mqtt.commands import encode_command

SECRET = "correct horse battery"


def _run(main: Callable[[], Awaitable[None]]) -> None:
    asyncio.run(asyncio.wait_for(main(), timeout=60))


def test_status_is_retained_online_and_offline_after_a_clean_exit(
    broker: MosquittoBroker,
) -> None:
    address = parse_mqtt_url(broker.url())
    config = MqttConfig(broker=address, vehicle_id="v7")

    async def main() -> None:
        async with MqttBridge(config, RecordingTarget()) as bridge:
            await bridge.wait_connected(5.0)
            # a subscriber arriving later still gets the retained status
            async with listen(address, "helipad/v7/status") as late:
                await late.wait_for(lambda: late.messages)
                _topic, body, retained = late.messages[0]
                assert retained
                assert isinstance(body, dict)
                assert body["status"] == "online"
                assert body["vehicle_id"] == "v7"
                assert "takeoff" in body["commands"]
        async with listen(address, "helipad/v7/status") as after:
            await after.wait_for(lambda: after.messages)
            body = after.messages[0][1]
            assert isinstance(body, dict)
            assert (body["status"], body["reason"]) == ("offline", "shutdown")

    _run(main)


def test_every_command_gets_its_reply_and_reaches_the_target(broker: MosquittoBroker) -> None:
    address = parse_mqtt_url(broker.url())
    target, pilot = RecordingTarget(refuse=frozenset({"resume"})), PilotRecorder()
    clock_values = iter(range(1000, 2000))
    config = MqttConfig(broker=address)

    async def main() -> None:
        bridge = MqttBridge(config, target, pilot_sink=pilot, clock=lambda: next(clock_values))
        async with bridge, MqttCommander(address, config.vehicle_id) as cmd:
            await bridge.wait_connected(5.0)
            sent = [
                ("takeoff", {"altitude_m": 2.5}),
                ("hold", {}),
                ("set_mode", {"mode": "assistive"}),
                ("pilot", {"forward": 0.5, "yaw": -0.25, "resume_autonomy": True}),
                ("resume", {}),
                ("land", {}),
                ("abort", {}),
            ]
            for name, args in sent:
                reply = await cmd.send(name, args, request_id=f"id-{name}")
                assert reply["id"] == f"id-{name}"
                assert reply["command"] == name
                expect_ok = name != "resume"
                assert reply["ok"] is expect_ok, reply
                assert reply["code"] == ("ok" if expect_ok else "rejected")
            assert bridge.stats.replies["ok"] == 6
            assert bridge.stats.replies["rejected"] == 1

    _run(main)
    assert [(n, a) for n, a, _ in target.calls] == [
        ("takeoff", {"altitude_m": 2.5}),
        ("hold", {}),
        ("set_mode", {"mode": "assistive"}),
        ("resume", {}),
        ("land", {}),
        ("abort", {}),
    ]
    assert all(isinstance(t, int) and t >= 1000 for _, _, t in target.calls)  # the bridge's clock
    (sample,) = pilot.samples
    assert (sample.forward, sample.right, sample.up, sample.yaw) == (0.5, 0.0, 0.0, -0.25)
    assert sample.source == "mqtt"
    assert sample.resume_autonomy


BAD: list[tuple[str, str, bytes | None, str]] = [
    # (case, topic name, payload or None = build a valid one, expected code)
    ("not json", "takeoff", b"{nope", "malformed"),
    ("not an object", "land", b"[1, 2]", "malformed"),
    ("no id", "land", b'{"timestamp_s": 1, "ttl_s": 1}', "malformed"),
    ("no ttl", "hold", None, "malformed"),
    ("bad mode", "set_mode", None, "malformed"),
    ("extra arg", "land", None, "malformed"),
    ("stick out of range", "pilot", None, "malformed"),
    ("NaN altitude", "takeoff", None, "malformed"),
    ("from the future", "takeoff", None, "malformed"),
    ("expired", "takeoff", None, "expired"),
    ("unknown", "selfdestruct", None, "unknown_command"),
    ("not allowed here", "abort", None, "unauthorised"),
]


def _bad_payload(case: str, rid: str) -> bytes:
    now = time.time()
    body: dict[str, object] = {"id": rid, "timestamp_s": now, "ttl_s": 2.0, "args": {}}
    if case == "no ttl":
        del body["ttl_s"]
    elif case == "bad mode":
        body["args"] = {"mode": "kamikaze"}
    elif case == "extra arg":
        body["args"] = {"speed": 3}
    elif case == "stick out of range":
        body["args"] = {"forward": 1.5}
    elif case == "NaN altitude":
        return (
            f'{{"id":"{rid}","timestamp_s":{now},"ttl_s":2,"args":{{"altitude_m":NaN}}}}'.encode()
        )
    elif case == "from the future":
        body["timestamp_s"] = now + 60.0
    elif case == "expired":
        body["timestamp_s"], body["ttl_s"] = now - 5.0, 1.0
    return json.dumps(body).encode()


def test_malformed_expired_unknown_and_unauthorised_commands_change_nothing(
    broker: MosquittoBroker,
) -> None:
    address = parse_mqtt_url(broker.url())
    target, pilot = RecordingTarget(), PilotRecorder()
    allowed = frozenset({"takeoff", "land", "hold", "resume", "set_mode", "pilot"})  # no abort
    config = MqttConfig(broker=address, allowed_commands=allowed)

    async def main() -> None:
        bridge = MqttBridge(config, target, pilot_sink=pilot)
        async with bridge, MqttCommander(address, config.vehicle_id) as cmd:
            await bridge.wait_connected(5.0)
            for i, (case, name, payload, code) in enumerate(BAD):
                rid = f"bad-{i}"
                data = payload if payload is not None else _bad_payload(case, rid)
                if case in ("not json", "not an object", "no id"):
                    async with listen(address, f"helipad/helipad1/cmd/{name}/reply") as rl:
                        await cmd.publish_raw(name, data)
                        await rl.wait_for(lambda rl=rl: rl.messages)
                        reply = rl.messages[0][1]
                else:
                    reply = await cmd.send_raw(name, data, rid)
                assert isinstance(reply, dict)
                assert reply["ok"] is False, case
                assert reply["code"] == code, (case, reply)
                assert reply["message"], case
            # a retained command (stale on the broker) is refused too
            async with listen(address, "helipad/helipad1/cmd/land/reply") as rl:
                await cmd.publish_raw("land", _bad_payload("valid", "ret-1"), retain=True)
                await rl.wait_for(lambda: rl.messages)
                assert rl.messages[0][1]["code"] == "ok"  # type: ignore[index]
            target.calls.clear()
            other = dataclasses.replace(config, client_id="second-bridge")
            async with MqttBridge(other, target) as second:  # gets the retained one on subscribe
                await second.wait_connected(5.0)
                await asyncio.sleep(0.3)
                assert second.stats.replies["malformed"] == 1
            # and the target still works afterwards
            reply = await cmd.send("hold")
            assert reply["ok"]

    _run(main)
    assert [name for name, _, _ in target.calls] == ["hold"]
    assert pilot.samples == []


def test_signed_commands_bad_signatures_and_replays(broker: MosquittoBroker) -> None:
    address = parse_mqtt_url(broker.url())
    target = RecordingTarget()
    config = MqttConfig(broker=address, command_secret=SECRET)

    async def main() -> None:
        bridge = MqttBridge(config, target)
        async with (
            bridge,
            MqttCommander(address, "helipad1") as plain,
            MqttCommander(address, "helipad1", secret=SECRET) as signed,
            MqttCommander(address, "helipad1", secret="wrong secret!") as forger,
        ):
            await bridge.wait_connected(5.0)
            assert (await plain.send("takeoff"))["code"] == "unauthorised"
            assert (await forger.send("takeoff"))["code"] == "unauthorised"
            ok = await signed.send("takeoff", request_id="t-1")
            assert ok["ok"] and ok["id"] == "t-1"
            # the same signed bytes again (a QoS 1 redelivery or a replay): same reply, no effect
            land = encode_command("land", request_id="l-1", timestamp_s=time.time(), secret=SECRET)
            first = await signed.send_raw("land", land, "l-1")
            again = await signed.send_raw("land", land, "l-1")
            assert first["ok"] and again["ok"]
            assert (first["code"], first["message"]) == (again["code"], again["message"])
            # a signed "land" moved onto the abort topic does not verify
            assert (await signed.send_raw("abort", land, "l-1"))["code"] == "unauthorised"

    _run(main)
    assert [name for name, _, _ in target.calls] == ["takeoff", "land"]


def test_a_target_that_raises_gets_a_failed_reply_and_the_bridge_carries_on(
    broker: MosquittoBroker,
) -> None:
    address = parse_mqtt_url(broker.url())
    target = RecordingTarget(fail=frozenset({"takeoff"}))
    config = MqttConfig(broker=address)

    async def main() -> None:
        bridge = MqttBridge(config, target)
        async with bridge, MqttCommander(address, "helipad1") as cmd:
            await bridge.wait_connected(5.0)
            reply = await cmd.send("takeoff")
            assert reply["code"] == "failed"
            assert "blew up" in str(reply["message"])
            assert (await cmd.send("hold"))["ok"]
            assert bridge.stats.connections == 1

    _run(main)
    assert [name for name, _, _ in target.calls] == ["hold"]


def test_pilot_without_a_sink_is_rejected(broker: MosquittoBroker) -> None:
    address = parse_mqtt_url(broker.url())
    target = RecordingTarget()

    async def main() -> None:
        bridge = MqttBridge(MqttConfig(broker=address), target)
        async with bridge, MqttCommander(address, "helipad1") as cmd:
            await bridge.wait_connected(5.0)
            reply = await cmd.send("pilot", {"forward": 0.2})
            assert reply["code"] == "rejected"

    _run(main)
    assert target.calls == []
