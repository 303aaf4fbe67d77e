"""MQTT bridge of one vehicle: status, telemetry, events out; commands in.

See ``docs/mqtt.md`` for topics, payloads, authentication and the broker's ACL.
"""

from __future__ import annotations

from .bridge import BridgeStats, MqttBridge, PilotSink
from .commander import MqttCommander, ReplyTimeout
from .commands import (
    CommandOutcome,
    CommandReply,
    CommandTarget,
    ReplyCode,
    decode_command,
    encode_command,
)
from .config import (
    ALL_COMMANDS,
    BrokerAddress,
    MqttConfig,
    MqttConfigError,
    TelemetryRates,
    parse_mqtt_url,
)
from .desk import Audit, CommandDesk, CommandPolicy
from .fleet import FleetWatcher, VehicleView
from .telemetry import TELEMETRY_KINDS, TelemetryKind, to_json_bytes, to_jsonable

__all__ = [
    "ALL_COMMANDS",
    "TELEMETRY_KINDS",
    "Audit",
    "BridgeStats",
    "BrokerAddress",
    "CommandDesk",
    "CommandOutcome",
    "CommandPolicy",
    "CommandReply",
    "CommandTarget",
    "FleetWatcher",
    "MqttBridge",
    "MqttCommander",
    "MqttConfig",
    "MqttConfigError",
    "PilotSink",
    "ReplyCode",
    "ReplyTimeout",
    "TelemetryKind",
    "TelemetryRates",
    "VehicleView",
    "decode_command",
    "encode_command",
    "parse_mqtt_url",
    "to_json_bytes",
    "to_jsonable",
]
