"""MQTT URLs and config validation, command decoding without a broker, and the cost of
``offer`` on the control path."""

from __future__ import annotations

import json
import math
import statistics
import time

import pytest

from control.signals import Authority, CameraName, Decision, Mode, Phase, Setpoint
from gcs.mqtt import MqttBridge, MqttConfig, MqttConfigError, ReplyCode, parse_mqtt_url
from gcs.mqtt.commands import CommandError, decode_command, encode_command
from gcs.mqtt.telemetry import to_json_bytes


def test_urls_parse_with_defaults_escapes_and_tls() -> None:
    a = parse_mqtt_url("mqtt://broker.local")
    assert (a.host, a.port, a.tls, a.username, a.password) == (
        "broker.local",
        1883,
        False,
        None,
        None,
    )
    b = parse_mqtt_url("mqtts://op:p%40ss%3Aword@10.0.0.2")
    assert (b.host, b.port, b.tls, b.username, b.password) == (
        "10.0.0.2",
        8883,
        True,
        "op",
        "p@ss:word",
    )
    assert b.redacted() == "mqtts://op@10.0.0.2:8883"
    assert "p@ss" not in b.redacted()
    assert parse_mqtt_url("mqtt://u@h:1884").port == 1884


@pytest.mark.parametrize(
    ("url", "hint"),
    [
        ("http://broker", "mqtt:// or mqtts://"),
        ("mqtt://", "host is empty"),
        ("mqtt://h:99999", "bad MQTT URL"),
        ("mqtt://h:1883/topic", "host:port only"),
        ("mqtt://:pw@h", "needs a user name"),
    ],
)
def test_bad_urls_say_how_to_fix_them(url: str, hint: str) -> None:
    with pytest.raises(MqttConfigError, match=hint):
        parse_mqtt_url(url)


def test_config_rejects_bad_values_with_a_hint() -> None:
    broker = parse_mqtt_url("mqtt://h")
    with pytest.raises(MqttConfigError, match="vehicle id"):
        MqttConfig(broker=broker, vehicle_id="a/b")
    with pytest.raises(MqttConfigError, match="vehicle id"):
        MqttConfig(broker=broker, vehicle_id="#")
    with pytest.raises(MqttConfigError, match="unknown commands"):
        MqttConfig(broker=broker, allowed_commands=frozenset({"fly"}))
    with pytest.raises(MqttConfigError, match="mqtts"):
        from pathlib import Path

        MqttConfig(broker=broker, ca_file=Path("ca.pem"))
    with pytest.raises(MqttConfigError, match="8 characters"):
        MqttConfig(broker=broker, command_secret="short")
    config = MqttConfig.from_url("mqtt://h", "drone-3")
    assert config.prefix == "helipad/drone-3"
    assert config.effective_client_id == "helipad-gcs-drone-3"


def test_decode_checks_every_field_without_a_broker() -> None:
    config = MqttConfig(broker=parse_mqtt_url("mqtt://h"), max_ttl_s=5.0)
    now = 1_000_000.0
    ok = encode_command("set_mode", {"mode": "manual"}, request_id="x", timestamp_s=now, ttl_s=60)
    request = decode_command("set_mode", ok, config=config, now_wall_s=now + 4.0)
    assert request.args == {"mode": "manual"}
    assert request.ttl_s == 5.0  # clamped to max_ttl_s
    with pytest.raises(CommandError) as err:
        decode_command("set_mode", ok, config=config, now_wall_s=now + 5.5)
    assert (err.value.code, err.value.request_id) == (ReplyCode.EXPIRED, "x")
    pilot = encode_command("pilot", {"up": -1, "right": 1.0}, request_id="p", timestamp_s=now)
    args = decode_command("pilot", pilot, config=config, now_wall_s=now).args
    assert args == {"forward": 0.0, "right": 1.0, "up": -1.0, "yaw": 0.0}
    for bad in ({"forward": True}, {"yaw": "0.1"}, {"resume_autonomy": 1}):
        payload = encode_command("pilot", bad, request_id="p", timestamp_s=now)
        with pytest.raises(CommandError) as err:
            decode_command("pilot", payload, config=config, now_wall_s=now)
        assert err.value.code is ReplyCode.MALFORMED, bad


class _Target:
    def command(self, name: str, args: object, now_s: float) -> object:  # pragma: no cover
        raise AssertionError("not used")


def test_offer_costs_microseconds_and_serialises_decisions_later() -> None:
    bridge = MqttBridge(MqttConfig(broker=parse_mqtt_url("mqtt://h")), _Target())  # type: ignore[arg-type]
    decision = Decision(
        setpoint=Setpoint(forward_m_s=0.5, yaw_rate_rad_s=math.nan),
        phase=Phase.APPROACH,
        mode=Mode.ASSISTIVE,
        authority=Authority.PILOT,
        camera=CameraName.FORWARD,
        rewards=(1.0, -0.5),
        events=("authority:pilot",),
    )
    costs = []
    for i in range(20_000):
        t0 = time.perf_counter()
        bridge.offer_decision(decision if i % 100 == 0 else _no_events(decision), float(i))
        bridge.offer("pose", decision, float(i))
        costs.append(time.perf_counter() - t0)
    median_us = statistics.median(costs) * 1e6
    p99_us = sorted(costs)[int(0.99 * len(costs))] * 1e6
    print(f"offer_decision + offer: median {median_us:.2f} us, p99 {p99_us:.2f} us")
    assert p99_us < 500.0
    assert len(bridge.slots.events) == 200  # the events of the decisions carrying one
    body = json.loads(to_json_bytes(decision))
    assert body["setpoint"]["yaw_rate_rad_s"] is None  # NaN never goes out as NaN
    assert (body["phase"], body["mode"], body["rewards"]) == ("approach", "assistive", [1.0, -0.5])


def _no_events(d: Decision) -> Decision:
    return Decision(
        setpoint=d.setpoint, phase=d.phase, mode=d.mode, authority=d.authority, camera=d.camera
    )
