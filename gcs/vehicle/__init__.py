"""The vehicle link: the :class:`Vehicle` port, its config, and ``open_vehicle``.

``async with open_vehicle(config) as vehicle:`` opens the configured backend
(``pymavlink``, the default: :mod:`gcs.vehicle.mavlink_backend`; or ``mavsdk``:
:mod:`gcs.vehicle.mavsdk_backend`). The summary of the API is in ``port``'s docstring;
:func:`gcs.vehicle.conformance.check_vehicle` is the checker every backend passes.
"""

from __future__ import annotations

from gcs.vehicle.config import VehicleConfig, parse_url
from gcs.vehicle.mavlink_backend import MavlinkVehicle, OnManualControl, OnTraffic
from gcs.vehicle.port import (
    AutopilotKind,
    CommandRejected,
    CommandTimeout,
    ConnectTimeout,
    EventKind,
    LandedState,
    LandingTargetBody,
    LinkCounters,
    ManualControl,
    ModeChangeTimeout,
    NotReadyToArm,
    Vehicle,
    VehicleConfigError,
    VehicleError,
    VehicleEvent,
    VehicleInfo,
    VehicleLink,
    VehicleTelemetry,
)

__all__ = [
    "AutopilotKind",
    "CommandRejected",
    "CommandTimeout",
    "ConnectTimeout",
    "EventKind",
    "LandedState",
    "LandingTargetBody",
    "LinkCounters",
    "ManualControl",
    "MavlinkVehicle",
    "ModeChangeTimeout",
    "NotReadyToArm",
    "Vehicle",
    "VehicleConfig",
    "VehicleConfigError",
    "VehicleError",
    "VehicleEvent",
    "VehicleInfo",
    "VehicleLink",
    "VehicleTelemetry",
    "open_vehicle",
    "parse_url",
]


def open_vehicle(
    config: VehicleConfig,
    *,
    on_traffic: OnTraffic | None = None,
    on_manual_control: OnManualControl | None = None,
) -> VehicleLink:
    """The configured backend, not yet open: use it as ``async with open_vehicle(cfg) as v``.

    ``on_traffic(raw, outgoing, unix_time_s)`` sees every chunk in and out (for a .tlog) and
    ``on_manual_control(ManualControl)`` every MANUAL_CONTROL. The MAVSDK backend taps
    traffic over UDP only (its bytes pass through our socket; over TCP or serial MAVSDK
    opens the link itself) and refuses ``on_manual_control`` (MAVSDK handles MANUAL_CONTROL).
    """
    if config.backend == "mavsdk":
        from gcs.vehicle.mavsdk_backend import MavsdkVehicle

        if on_manual_control is not None:
            raise VehicleConfigError(
                "the mavsdk backend cannot pass MANUAL_CONTROL on: "
                "use backend pymavlink for MAVLink pilot input"
            )
        return MavsdkVehicle(config, on_traffic)
    return MavlinkVehicle(config, on_traffic, on_manual_control)
