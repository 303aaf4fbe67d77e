"""The records of a flight log and their versioned schemas.

``decisions.jsonl`` — one ``helipad.decision/1`` record per autonomy tick::

    {"schema": "helipad.decision/1", "t_s": 12.34, "phase": "align", "mode": "autonomous",
     "authority": "autonomy", "camera": "down", "request": null,
     "setpoint": {"forward_m_s": …, "right_m_s": …, "down_m_s": …, "yaw_rate_rad_s": …},
     "cell": 13, "deviation": 0, "rewards": [1.0, 0.0, 0.0], "reasons": […], "events": […],
     "observation": {"camera": "down", "u": …, "v": …, "area": …, "confidence": …,
                     "stamp_s": …, "distance_m": …} | null,
     "telemetry": {"stamp_s": …, "altitude_m": …, "north_m": …, "east_m": …, …} | null}

``t_s`` is the shell's flight clock (seconds; simulated time against the SITL). Values
that are NaN or infinite are written as ``null``. ``telemetry.altitude_m`` is the height
above the surface under the vehicle (the downward rangefinder when it has a fresh reading:
over the landing box, above the box's top), else above the take-off point; the daemon adds
``altitude_home_m``, always above the take-off point (home), so the two tell a step in the
surface below from a climb or a drop.

``events.jsonl`` — ``helipad.event/1``: ``{"schema", "t_s", "kind", "message", …fields}``
with ``kind`` one of :data:`EVENT_KINDS` (others are allowed; readers must ignore kinds
they do not know). A ``pad`` event (``north_m``, ``east_m``) records the pad position
when it is known (e.g. the SITL's truth); the report draws it.

``summary.json`` — ``helipad.flight/1``: written when the log opens (``complete: false``)
and again at close, with the counts, the times and whatever the daemon adds
(``landed``, ``landed_on_pad``, ``touchdown_error_m``, ``pad``: {north_m, east_m}, …).
A simulated flight adds what its truth knows, in the log's north/east frame:
``pad_corners_m`` ([north, east] of the pad's four corners), ``pad_height_m`` (the box
top above the floor), ``touchdown`` ({north_m, east_m}), and its scenario: ``seed`` and
``wind_m_s`` ({north, east, gusts}: the steady wind as the air's velocity, where it blows
to, and the gusts' sigma).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from enum import Enum
from typing import Any

from control.signals import Decision, Observation, Telemetry

__all__ = [
    "DECISION_SCHEMA",
    "EVENT_KINDS",
    "EVENT_SCHEMA",
    "SUMMARY_SCHEMA",
    "decision_record",
    "event_record",
    "jsonable",
]

DECISION_SCHEMA = "helipad.decision/1"
EVENT_SCHEMA = "helipad.event/1"
SUMMARY_SCHEMA = "helipad.flight/1"
EVENT_KINDS = frozenset(
    {
        "phase",  # phase change: {"from", "to"}
        "mode",  # mode or authority change
        # {"name": no_frame_zero, no_frame_climb, link_loss, low_battery, geofence, signal}
        "failsafe",
        "link",  # link lost / back, autopilot found, mode confirmed
        "video",  # stream lost / back / reconnect
        "vehicle",  # armed, took off, landed, command rejected
        "pad",  # pad position known: {"north_m", "east_m"}
        "signal",  # SIGINT/SIGTERM received
        "error",
        "info",
    }
)


def jsonable(value: object) -> Any:
    """``value`` as plain JSON data: dataclasses and mappings to objects, enums to their
    value, tuples to lists, non-finite floats to ``None``."""
    if value is None or isinstance(value, bool | int | str):
        return value
    if isinstance(value, Enum):
        return jsonable(value.value)
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, Mapping):
        return {str(k): jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple | set | frozenset):
        return [jsonable(v) for v in value]
    if hasattr(value, "item"):  # numpy scalars
        return jsonable(value.item())
    return str(value)


def decision_record(
    decision: Decision,
    observation: Observation | None,
    telemetry: Telemetry | None,
    t_s: float,
    **extra: object,
) -> dict[str, Any]:
    """The ``helipad.decision/1`` record of one tick (``extra`` keys are added as is)."""
    record: dict[str, Any] = {
        "schema": DECISION_SCHEMA,
        "t_s": jsonable(float(t_s)),
        "phase": decision.phase.value,
        "mode": decision.mode.value,
        "authority": decision.authority.value,
        "camera": decision.camera.value,
        "request": None if decision.request is None else decision.request.value,
        "setpoint": jsonable(decision.setpoint),
        "cell": decision.cell,
        "deviation": decision.deviation,
        "rewards": jsonable(decision.rewards),
        "reasons": list(decision.reasons),
        "events": list(decision.events),
        "observation": jsonable(observation),
        "telemetry": jsonable(telemetry),
    }
    for key, value in extra.items():
        record[key] = jsonable(value)
    return record


def event_record(kind: str, t_s: float, message: str = "", **fields: object) -> dict[str, Any]:
    """The ``helipad.event/1`` record of one event."""
    record: dict[str, Any] = {
        "schema": EVENT_SCHEMA,
        "t_s": jsonable(float(t_s)),
        "kind": kind,
        "message": message,
    }
    for key, value in fields.items():
        record[key] = jsonable(value)
    return record
