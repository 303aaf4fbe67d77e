"""The MQTT bridge's configuration: broker URL, vehicle id, rates, command policy.

A broker is named by one URL: ``mqtt://[user[:password]@]host[:port]`` (plain TCP, port
1883 by default) or ``mqtts://…`` (TLS, port 8883 by default, verified against the system
CA store or ``ca_file``). Percent-escapes in the user and password are decoded, so a
password containing ``@`` or ``:`` is written ``%40`` / ``%3A``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import unquote

from gcs.urls import UrlError, http_like

__all__ = [
    "ALL_COMMANDS",
    "BrokerAddress",
    "MqttConfig",
    "MqttConfigError",
    "TelemetryRates",
    "parse_mqtt_url",
]

ALL_COMMANDS: frozenset[str] = frozenset(
    {"takeoff", "land", "hold", "resume", "set_mode", "pilot", "abort"}
)
_VEHICLE_ID = re.compile(r"^[A-Za-z0-9_.-]{1,64}$")


class MqttConfigError(ValueError):
    """A bad MQTT setting (URL, vehicle id, rate, ...); the message says how to fix it."""


@dataclass(frozen=True)
class BrokerAddress:
    """Where the broker is and how to log in (parsed from an ``mqtt://``/``mqtts://`` URL)."""

    host: str
    port: int
    tls: bool = False
    username: str | None = None
    password: str | None = None

    def __post_init__(self) -> None:
        if not self.host:
            raise MqttConfigError("MQTT broker host is empty: use mqtt://host:port")
        if not 1 <= self.port <= 65535:
            raise MqttConfigError(f"MQTT broker port {self.port} is not in 1..65535")
        if self.password is not None and self.username is None:
            raise MqttConfigError("an MQTT password needs a user name: mqtt://user:password@host")

    def redacted(self) -> str:
        """The URL without the password, for logs and status messages."""
        scheme = "mqtts" if self.tls else "mqtt"
        user = f"{self.username}@" if self.username else ""
        return f"{scheme}://{user}{self.host}:{self.port}"


def parse_mqtt_url(url: str) -> BrokerAddress:
    """``mqtt://user:password@host:port`` or ``mqtts://…`` → :class:`BrokerAddress`."""
    try:
        address = http_like(url, ("mqtt", "mqtts"), "mqtt://HOST:1883, or mqtts:// for TLS")
    except UrlError as exc:
        raise MqttConfigError(f"bad MQTT URL: {exc}") from None
    parts, port = address.parts, address.port
    if parts.path not in ("", "/") or parts.query or parts.fragment:
        raise MqttConfigError(f"bad MQTT URL {url!r}: use mqtt://user:password@host:port only")
    tls = parts.scheme == "mqtts"
    return BrokerAddress(
        host=parts.hostname or "",
        port=port if port is not None else (8883 if tls else 1883),
        tls=tls,
        username=unquote(parts.username) if parts.username else None,
        password=unquote(parts.password) if parts.password is not None else None,
    )


@dataclass(frozen=True)
class TelemetryRates:
    """Publish rate of each ``telemetry/{kind}`` topic (0 switches a topic off)."""

    pose_hz: float = 10.0
    state_hz: float = 2.0
    vision_hz: float = 10.0
    decision_hz: float = 10.0

    def __post_init__(self) -> None:
        for name, value in self.as_dict().items():
            if not (math.isfinite(value) and 0.0 <= value <= 200.0):
                raise MqttConfigError(
                    f"telemetry rate {name}_hz={value} must be in 0..200 Hz (0 = off)"
                )

    def as_dict(self) -> dict[str, float]:
        return {
            "pose": self.pose_hz,
            "state": self.state_hz,
            "vision": self.vision_hz,
            "decision": self.decision_hz,
        }


@dataclass(frozen=True)
class MqttConfig:
    """Everything the bridge needs; build it once at the CLI from ``--mqtt URL``.

    Commands are *unauthorised* (error reply, no effect) when their name is not in
    ``allowed_commands``, or when ``command_secret`` is set and the message's ``auth``
    field is not the HMAC-SHA256 of the command under that secret (see
    :mod:`gcs.mqtt.commands`). Who may publish on ``cmd/#`` at all is the broker's ACL.
    """

    broker: BrokerAddress
    vehicle_id: str = "helipad1"
    topic_root: str = "helipad"
    client_id: str | None = None  # default "helipad-gcs-{vehicle_id}"
    ca_file: Path | None = None  # mqtts only: CA bundle instead of the system store
    keepalive_s: int = 10  # the broker sends the last will after 1.5 x this of silence
    connect_timeout_s: float = 5.0
    reconnect_min_s: float = 0.2
    reconnect_max_s: float = 5.0
    rates: TelemetryRates = field(default_factory=TelemetryRates)
    allowed_commands: frozenset[str] = ALL_COMMANDS
    command_secret: str | None = None
    max_ttl_s: float = 30.0  # a longer ttl is clamped to this
    max_clock_skew_s: float = 2.0  # a timestamp further in the future is rejected
    event_queue_size: int = 256

    def __post_init__(self) -> None:
        if not _VEHICLE_ID.match(self.vehicle_id):
            raise MqttConfigError(
                f"vehicle id {self.vehicle_id!r} must be 1-64 letters, digits, '_', '.', '-'"
            )
        if not _VEHICLE_ID.match(self.topic_root):
            raise MqttConfigError(f"topic root {self.topic_root!r}: letters, digits, _ . - only")
        if not 1 <= self.keepalive_s <= 3600:
            raise MqttConfigError(f"keepalive_s={self.keepalive_s} must be in 1..3600 s")
        if not 0.0 < self.reconnect_min_s <= self.reconnect_max_s:
            raise MqttConfigError(
                "reconnect backoff needs 0 < reconnect_min_s <= reconnect_max_s, got "
                f"{self.reconnect_min_s}, {self.reconnect_max_s}"
            )
        if not self.connect_timeout_s > 0.0:
            raise MqttConfigError(f"connect_timeout_s={self.connect_timeout_s} must be > 0")
        unknown = self.allowed_commands - ALL_COMMANDS
        if unknown:
            raise MqttConfigError(
                f"unknown commands in allowed_commands: {sorted(unknown)}; "
                f"known: {sorted(ALL_COMMANDS)}"
            )
        if self.command_secret is not None and len(self.command_secret) < 8:
            raise MqttConfigError("command_secret must be at least 8 characters (or None)")
        if not (self.max_ttl_s > 0.0 and self.max_clock_skew_s >= 0.0):
            raise MqttConfigError("max_ttl_s must be > 0 and max_clock_skew_s >= 0")
        if self.ca_file is not None and not self.broker.tls:
            raise MqttConfigError("ca_file is for TLS brokers: use an mqtts:// URL")
        if self.ca_file is not None and not self.ca_file.is_file():
            raise MqttConfigError(f"CA file {self.ca_file} does not exist (a PEM bundle)")
        if self.event_queue_size < 1:
            raise MqttConfigError("event_queue_size must be >= 1")

    @classmethod
    def from_url(cls, url: str, vehicle_id: str = "helipad1", **kwargs: object) -> MqttConfig:
        """The CLI's entry: ``MqttConfig.from_url(args.mqtt, args.vehicle_id)``."""
        return cls(broker=parse_mqtt_url(url), vehicle_id=vehicle_id, **kwargs)  # type: ignore[arg-type]

    @property
    def prefix(self) -> str:
        return f"{self.topic_root}/{self.vehicle_id}"

    @property
    def effective_client_id(self) -> str:
        return self.client_id or f"helipad-gcs-{self.vehicle_id}"
