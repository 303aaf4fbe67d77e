"""Configuration of the vehicle link (one frozen dataclass, validated on construction).

Connection URLs (``url``) are those of ``gcs.urls.mavlink_endpoint``; serial needs the
pymavlink backend and ``pyserial``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

from gcs.urls import Endpoint, UrlError, mavlink_endpoint
from gcs.vehicle.port import VehicleConfigError

__all__ = ["Endpoint", "VehicleConfig", "parse_url"]

Backend = Literal["pymavlink", "mavsdk"]
SafeAction = Literal["hold", "land"]
HeartbeatType = Literal["onboard", "gcs"]


def parse_url(url: str) -> Endpoint:
    """Parse a connection URL (see ``gcs.urls``); VehicleConfigError if malformed."""
    try:
        return mavlink_endpoint(url)
    except UrlError as err:
        raise VehicleConfigError(str(err)) from None


def _positive(name: str, value: float, hint: str) -> None:
    if not (math.isfinite(value) and value > 0):
        raise VehicleConfigError(f"vehicle {name} = {value!r}: must be > 0 ({hint})")


@dataclass(frozen=True)
class VehicleConfig:
    url: str = "udpin:0.0.0.0:14540"
    backend: Backend = "pymavlink"
    system_id: int = 245  # ours; the autopilot's is learnt from its HEARTBEAT
    component_id: int = 191  # MAV_COMP_ID_ONBOARD_COMPUTER
    heartbeat_type: HeartbeatType = "onboard"  # MAV_TYPE_ONBOARD_CONTROLLER or MAV_TYPE_GCS
    heartbeat_hz: float = 1.0
    setpoint_rate_hz: float = 50.0
    setpoint_timeout_s: float = 0.5  # no set_velocity for this long (autopilot s): stream zero
    stale_hold_after_s: float | None = 3.0  # ... and this long: command hold (None: never)
    link_timeout_s: float = 3.0  # no message for this long (the autopilot's time): link lost
    clock_speed: float = 1.0  # the autopilot's seconds per wall second, until measured
    command_retry_s: float = 0.5
    command_timeout_s: float = 5.0  # deadline for one command (all retries)
    mode_confirm_s: float = 3.0  # how long the HEARTBEAT may take to show a new mode
    offboard_prestream_s: float = 1.0  # PX4: stream this long (its clock) before OFFBOARD
    ready_timeout_s: float = 90.0  # arm waits this long (its clock) for the autopilot's ready
    request_streams: bool = True  # ArduPilot: SET_MESSAGE_INTERVAL for the telemetry we use
    safe_action: SafeAction = "hold"  # what an exceptional exit commands
    safe_exit_timeout_s: float = 3.0
    # land() asks for the autopilot's precision landing on LANDING_TARGET: PX4's
    # AUTO.PRECLAND; ArduPilot's LAND uses it by itself when PLND_ENABLED is set
    precision_landing: bool = False

    def __post_init__(self) -> None:
        parse_url(self.url)
        if self.backend not in ("pymavlink", "mavsdk"):
            raise VehicleConfigError(f"vehicle backend {self.backend!r}: use pymavlink or mavsdk")
        for name, value in (("system_id", self.system_id), ("component_id", self.component_id)):
            if not 1 <= value <= 255:
                raise VehicleConfigError(f"vehicle {name} = {value}: must be 1..255")
        if self.heartbeat_type not in ("onboard", "gcs"):
            raise VehicleConfigError(
                f"vehicle heartbeat_type {self.heartbeat_type!r}: use onboard or gcs"
            )
        if self.safe_action not in ("hold", "land"):
            raise VehicleConfigError(f"vehicle safe_action {self.safe_action!r}: use hold or land")
        if not 1.0 <= self.setpoint_rate_hz <= 200.0:
            raise VehicleConfigError(
                f"vehicle setpoint_rate_hz = {self.setpoint_rate_hz}: use 10..50 "
                "(PX4 needs >= 2 Hz; 1..200 is accepted)"
            )
        _positive("heartbeat_hz", self.heartbeat_hz, "1 is usual")
        _positive("setpoint_timeout_s", self.setpoint_timeout_s, "0.5 is usual")
        _positive("link_timeout_s", self.link_timeout_s, "3 is usual")
        _positive("clock_speed", self.clock_speed, "1 against a real vehicle")
        _positive("command_retry_s", self.command_retry_s, "0.5 is usual")
        _positive("command_timeout_s", self.command_timeout_s, "5 is usual")
        _positive("mode_confirm_s", self.mode_confirm_s, "3 is usual")
        _positive("offboard_prestream_s", self.offboard_prestream_s, "PX4 wants ~1 s")
        _positive("safe_exit_timeout_s", self.safe_exit_timeout_s, "3 is usual")
        _positive("ready_timeout_s", self.ready_timeout_s, "ArduPilot's EKF takes ~45 s")
        if self.stale_hold_after_s is not None and not (
            self.stale_hold_after_s > self.setpoint_timeout_s
        ):
            raise VehicleConfigError(
                f"vehicle stale_hold_after_s = {self.stale_hold_after_s}: must exceed "
                f"setpoint_timeout_s = {self.setpoint_timeout_s} (or be None for never)"
            )
        if self.command_timeout_s < self.command_retry_s:
            raise VehicleConfigError(
                "vehicle command_timeout_s must be >= command_retry_s (a deadline of several tries)"
            )
