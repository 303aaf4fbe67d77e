"""Real autopilot firmware in the loop: ArduCopter and PX4 SIH SITL binaries as child
processes (:mod:`gcs.firmware.launch`) and their simulators' ground truth
(:mod:`gcs.firmware.truth`), so the vehicle backends can be checked against the real thing
and not only against the bundled personalities (``sim``).

Test and bench tooling, not the daemon: nothing under ``gcs.daemon`` imports it, and it
imports no ``sim``.
"""

from __future__ import annotations

from gcs.firmware.launch import (
    Firmware,
    FirmwareError,
    FirmwareKind,
    FirmwareNotFound,
    FirmwareSitl,
    default_location,
    find_firmware,
)
from gcs.firmware.truth import ArduPilotSimState, Px4SihState, truth_source

__all__ = [
    "ArduPilotSimState",
    "Firmware",
    "FirmwareError",
    "FirmwareKind",
    "FirmwareNotFound",
    "FirmwareSitl",
    "Px4SihState",
    "default_location",
    "find_firmware",
    "truth_source",
]
