"""The flags of the commands that fly real autopilot firmware (``helipad fly`` and
``helipad evaluate``): ``--autopilot arducopter|px4-sih``, ``--firmware PATH`` and
``--max-flight S``, and finding the firmware they name. Light enough for any parser: the
firmware module is loaded only when a command runs."""

from __future__ import annotations

import argparse
import math
from typing import TYPE_CHECKING

from gcs.errors import UsageError

if TYPE_CHECKING:
    from gcs.firmware import Firmware

__all__ = [
    "AUTOPILOTS",
    "AUTOPILOT_SPEED",
    "add_firmware_flag",
    "add_max_flight_flag",
    "find_autopilot_firmware",
    "positive_number",
    "refuse_px4_gusts",
]

# gcs.simflight.firmware.AUTOPILOTS (the --autopilot names and their firmware folders), here
# so that the parser need not load the daemon; tests/gcs/test_cli_lazy.py checks the two agree.
AUTOPILOTS: dict[str, str] = {"arducopter": "ardupilot", "px4-sih": "px4"}
# simulated seconds per wall second that fly a whole landing on a shared 2-core machine
# (tests/e2e/test_fly_firmware.py): the firmware, the scene's rendering and the daemon's
# detection share the cores, and faster the scene draws too few of its frames
AUTOPILOT_SPEED: dict[str, float] = {"arducopter": 1.5, "px4-sih": 1.5}


def positive_number(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"must be a positive number, got {text}")
    return value


def add_firmware_flag(p: argparse.ArgumentParser) -> None:
    p.add_argument(
        "--firmware",
        default=None,
        metavar="PATH",
        help="with a firmware --autopilot: the firmware folder or binary (default "
        "$HELIPAD_FIRMWARE, else ../shared/firmware beside the checkout)",
    )


def add_max_flight_flag(p: argparse.ArgumentParser, prefix: str = "") -> None:
    p.add_argument(
        "--max-flight",
        type=positive_number,
        default=180.0,
        metavar="S",
        help=f"{prefix}land anyway after this many simulated seconds (default 180); with "
        "no landing reported 60 s after that, the flight ends there, not landed, the vehicle "
        "left to its autopilot",
    )


def find_autopilot_firmware(autopilot: str, location: str | None) -> Firmware:
    """The firmware of ``--autopilot`` (one of ``AUTOPILOTS``) at ``--firmware`` (None: the
    default place); a missing one is a one-line UsageError."""
    from gcs.firmware import FirmwareNotFound, find_firmware

    try:
        return find_firmware(AUTOPILOTS[autopilot], location)  # type: ignore[arg-type]
    except FirmwareNotFound as exc:
        raise UsageError(str(exc)) from None


def refuse_px4_gusts(autopilot: str, gusts_m_s: float | None) -> None:
    """PX4 SIH's wind is steady (``SIH_WIND_N``/``SIH_WIND_E``): gusts are a UsageError."""
    if autopilot == "px4-sih" and gusts_m_s:
        raise UsageError(
            "PX4 SIH has steady wind only (SIH_WIND_N/E): --gusts needs --autopilot arducopter"
        )
