"""The control path's side of the bridge: latest-value slots and an event queue, no I/O.

``offer`` stores a reference to the newest value of one telemetry kind and returns; it
never serialises, locks or awaits, so it costs a dictionary store (see
``bench/bench_mqtt.py``). The publisher task takes each kind's newest value at that
kind's rate and serialises it there; values overwritten before they were published are
dropped (and counted). Events are kept in a bounded FIFO (oldest dropped when full).
"""

from __future__ import annotations

import dataclasses
import enum
import json
import math
from collections import deque
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Literal

__all__ = [
    "TELEMETRY_KINDS",
    "Slot",
    "TelemetryKind",
    "TelemetrySlots",
    "to_json_bytes",
    "to_jsonable",
]

TelemetryKind = Literal["pose", "state", "vision", "decision"]
TELEMETRY_KINDS: tuple[TelemetryKind, ...] = ("pose", "state", "vision", "decision")


def to_jsonable(value: object) -> object:
    """Dataclasses, enums, tuples, mappings → JSON values; NaN/inf → ``None``."""
    if value is None or isinstance(value, bool | int | str):
        return value
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, enum.Enum):
        return to_jsonable(value.value)
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: to_jsonable(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, Mapping):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, list | tuple | set | frozenset):
        return [to_jsonable(v) for v in value]
    if hasattr(value, "item"):  # numpy scalars
        return to_jsonable(value.item())
    return str(value)


def to_json_bytes(value: object) -> bytes:
    return json.dumps(to_jsonable(value), separators=(",", ":"), allow_nan=False).encode()


@dataclass
class Slot:
    """The newest offered value of one kind (``seq`` counts offers)."""

    value: object = None
    seq: int = 0
    stamp_s: float = math.nan  # the caller's now_s, if it gave one
    published_seq: int = 0


class TelemetrySlots:
    """Latest value per telemetry kind plus a bounded event FIFO (loop thread or any thread)."""

    def __init__(self, event_capacity: int = 256) -> None:
        self.slots: dict[str, Slot] = {kind: Slot() for kind in TELEMETRY_KINDS}
        self.events: deque[object] = deque(maxlen=event_capacity)
        self.events_dropped = 0

    def offer(self, kind: TelemetryKind, value: object, now_s: float = math.nan) -> None:
        slot = self.slots[kind]  # KeyError for a kind that does not exist: a programming error
        slot.value = value
        slot.stamp_s = now_s
        slot.seq += 1

    def take(self, kind: str) -> tuple[object, int] | None:
        """The value to publish now, or ``None`` if nothing new; counts dropped values."""
        slot = self.slots[kind]
        if slot.seq == slot.published_seq:
            return None
        dropped = slot.seq - slot.published_seq - 1
        slot.published_seq = slot.seq
        return slot.value, dropped

    def push_event(self, event: object) -> None:
        if len(self.events) == self.events.maxlen:
            self.events_dropped += 1
        self.events.append(event)
