"""Flight modes: what each firmware calls them, and which behaviour the SITL runs in each.

A :class:`ModeSpec` is one of a firmware's modes as it appears on the wire (its name, its
HEARTBEAT ``custom_mode``) and what the SITL does in it, a :class:`Behaviour`:

- ``MANUAL`` — sticks (MANUAL_CONTROL) fly the vehicle as velocity commands; centred sticks
  hold position. All of PX4's MANUAL / STABILIZED / ALTCTL / POSCTL and ArduPilot's
  STABILIZE / ALT_HOLD / LOITER / POSHOLD run this position-hold style (a simplification:
  the attitude and altitude modes of the real firmware drift instead of holding).
- ``EXTERNAL`` — an offboard computer's setpoints (PX4 OFFBOARD, ArduPilot GUIDED).
- ``HOLD`` — hover at the stopping point (PX4 AUTO.LOITER, ArduPilot BRAKE).
- ``TAKEOFF`` — climb to the take-off altitude, then hold (PX4 AUTO.TAKEOFF).
- ``LAND`` — descend at the land speed where the mode began, touch down, disarm.
- ``RTL`` — climb to the return altitude, fly home, land.
- ``MISSION`` — fly the uploaded mission (ArduPilot AUTO, PX4 AUTO.MISSION).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

from gcs.mavlink.dialect import mav

__all__ = ["Behaviour", "ModeSpec", "base_mode"]


class Behaviour(enum.Enum):
    MANUAL = "manual"
    EXTERNAL = "external"
    HOLD = "hold"
    TAKEOFF = "takeoff"
    LAND = "land"
    RTL = "rtl"
    MISSION = "mission"


@dataclass(frozen=True)
class ModeSpec:
    """One flight mode of one firmware."""

    name: str  # as the firmware's ground station shows it, e.g. "AUTO.LOITER", "GUIDED"
    custom_mode: int  # HEARTBEAT custom_mode
    behaviour: Behaviour
    armable: bool  # arming is allowed in this mode
    user_takeoff: bool = False  # ArduPilot: MAV_CMD_NAV_TAKEOFF is allowed in this mode


_AUTO_BEHAVIOURS = frozenset(
    {Behaviour.HOLD, Behaviour.TAKEOFF, Behaviour.LAND, Behaviour.RTL, Behaviour.MISSION}
)


def base_mode(mode: ModeSpec, armed: bool) -> int:
    """HEARTBEAT ``base_mode``: custom mode enabled, plus the classic flags of the mode."""
    flags = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mav.MAV_MODE_FLAG_STABILIZE_ENABLED
    if mode.behaviour is Behaviour.MANUAL:
        flags |= mav.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
    else:
        flags |= mav.MAV_MODE_FLAG_GUIDED_ENABLED
    if mode.behaviour in _AUTO_BEHAVIOURS:
        flags |= mav.MAV_MODE_FLAG_AUTO_ENABLED
    if armed:
        flags |= mav.MAV_MODE_FLAG_SAFETY_ARMED
    return int(flags)
