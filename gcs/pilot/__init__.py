"""Pilot input: sources of stick samples and the merger the arbiter reads.

Sources: :class:`gcs.pilot.joystick.JoystickSource` (pygame/SDL; import that module
explicitly, it loads pygame), :class:`ManualControlSource` (MAVLink MANUAL_CONTROL),
:class:`MqttPilotSource` (the MQTT ``pilot`` command). :class:`PilotMerger` picks one.
"""

from __future__ import annotations

from .manual_control import ManualControlSource, manual_control_to_pilot
from .shaping import clamp_unit, shape_axis
from .sources import (
    MqttPilotSource,
    PilotMerger,
    PilotSource,
    PushedPilotSource,
    check_pilot_source,
    deflection,
)

__all__ = [
    "ManualControlSource",
    "MqttPilotSource",
    "PilotMerger",
    "PilotSource",
    "PushedPilotSource",
    "check_pilot_source",
    "clamp_unit",
    "deflection",
    "manual_control_to_pilot",
    "shape_axis",
]
