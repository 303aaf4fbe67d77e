"""The MAVLink messages the daemon hears, in mavlink2rest's JSON shape.

mavlink2rest (the REST/WebSocket bridge BlueOS and Cockpit read) keeps the newest message of
each name per vehicle and component and serves it as::

    GET /mavlink/vehicles/{sysid}/components/{compid}/messages/{NAME}
    {"message": {"type": "HEARTBEAT", "mavtype": {"type": "MAV_TYPE_QUADROTOR"},
                 "autopilot": {"type": "MAV_AUTOPILOT_PX4"},
                 "base_mode": {"bits": 157}, "custom_mode": 393216, ...},
     "status": {"time": {"first_update": "2026-…+00:00", "last_update": "2026-…+00:00",
                         "counter": 120, "frequency": 1.0}}}

and streams each message as ``{"header": {"system_id", "component_id", "sequence"},
"message": {...}}`` on ``/ws/mavlink?filter=REGEX`` (the regex is matched against the
message name). A field called ``type`` is ``mavtype`` there (``type`` names the message).
Enum fields are ``{"type": "ENUM_ENTRY_NAME"}`` and bitmask fields
``{"bits": N}``, as its serde serialisation of the Rust ``mavlink`` crate writes them;
character arrays are strings, other arrays lists.

:meth:`MessageStore.update` runs for every incoming packet (the link's tap, on the event
loop): it stores a reference and counts, nothing else; the JSON is made when asked for.
"""

from __future__ import annotations

import datetime as dt
import math
import re
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

__all__ = ["MessageStore", "Subscription", "message_json", "websocket_json"]

_ENUMS: dict[str, dict[int, Any]] | None = None
# the Rust mavlink crate's names where a field's would clash ("type" is the message's name)
_RENAMED = {"type": "mavtype"}


def _enums() -> dict[str, dict[int, Any]]:
    global _ENUMS
    if _ENUMS is None:
        from pymavlink.dialects.v20 import ardupilotmega

        _ENUMS = ardupilotmega.enums
    return _ENUMS


def _iso(unix_s: float) -> str:
    return dt.datetime.fromtimestamp(unix_s, dt.UTC).isoformat()


def _value(value: object) -> object:
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, bytes | bytearray):
        return value.decode("utf-8", "replace").rstrip("\0")
    if isinstance(value, list | tuple):
        return [_value(v) for v in value]
    return value


def message_json(msg: Any) -> dict[str, object]:
    """One pymavlink message as mavlink2rest writes its ``message`` object."""
    name = msg.get_type()
    out: dict[str, object] = {"type": name}
    enums = getattr(msg, "fieldenums_by_name", {}) or {}
    displays = getattr(msg, "fielddisplays_by_name", {}) or {}
    for field_name in msg.get_fieldnames():
        value = _value(getattr(msg, field_name))
        key = _RENAMED.get(field_name, field_name)
        enum = enums.get(field_name)
        if displays.get(field_name) == "bitmask" and isinstance(value, int):
            out[key] = {"bits": value}
        elif enum is not None and isinstance(value, int):
            entry = _enums().get(enum, {}).get(value)
            out[key] = {"type": entry.name if entry is not None else str(value)}
        else:
            out[key] = value
    return out


def websocket_json(msg: Any) -> dict[str, object]:
    """One message as mavlink2rest's WebSocket sends it: header and message."""
    header = {
        "system_id": int(msg.get_srcSystem()),
        "component_id": int(msg.get_srcComponent()),
        "sequence": int(msg.get_seq()),
    }
    return {"header": header, "message": message_json(msg)}


@dataclass
class _Entry:
    msg: Any
    first_s: float
    last_s: float
    counter: int = 1

    def json(self) -> dict[str, object]:
        span = self.last_s - self.first_s
        frequency = (self.counter - 1) / span if span > 0 else 0.0
        time_ = {
            "first_update": _iso(self.first_s),
            "last_update": _iso(self.last_s),
            "counter": self.counter,
            "frequency": round(frequency, 3),
        }
        return {"message": message_json(self.msg), "status": {"time": time_}}


@dataclass(eq=False)
class Subscription:
    """One WebSocket client: the messages its filter matched, newest kept (``capacity``)."""

    pattern: re.Pattern[str]
    capacity: int = 256
    queue: deque[Any] = field(init=False)
    dropped: int = 0
    wake: Callable[[], None] = lambda: None
    _matches: dict[str, bool] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.queue = deque(maxlen=self.capacity)

    def offer(self, msg: Any, name: str) -> None:
        hit = self._matches.get(name)
        if hit is None:
            hit = self._matches[name] = self.pattern.search(name) is not None
        if not hit:
            return
        if len(self.queue) == self.capacity:
            self.dropped += 1
        self.queue.append(msg)
        self.wake()


class MessageStore:
    """The newest message of each (system, component, name), with its counters."""

    def __init__(self, wall_clock: Callable[[], float] = time.time) -> None:
        self._wall = wall_clock
        self._entries: dict[tuple[int, int, str], _Entry] = {}
        self.subscriptions: set[Subscription] = set()

    def update(self, msg: Any) -> None:
        name = msg.get_type()
        if name == "BAD_DATA":
            return
        key = (int(msg.get_srcSystem()), int(msg.get_srcComponent()), name)
        now = self._wall()
        entry = self._entries.get(key)
        if entry is None:
            self._entries[key] = _Entry(msg, now, now)
        else:
            entry.msg, entry.last_s = msg, now
            entry.counter += 1
        for sub in self.subscriptions:
            sub.offer(msg, name)

    def get(self, system_id: int, component_id: int, name: str) -> dict[str, object] | None:
        entry = self._entries.get((system_id, component_id, name))
        return None if entry is None else entry.json()

    def messages(self, system_id: int, component_id: int) -> dict[str, object]:
        return {
            name: entry.json()
            for (sysid, compid, name), entry in sorted(self._entries.items())
            if (sysid, compid) == (system_id, component_id)
        }

    def vehicles(self) -> dict[int, list[int]]:
        """System id → its component ids, as heard."""
        found: dict[int, set[int]] = {}
        for sysid, compid, _ in self._entries:
            found.setdefault(sysid, set()).add(compid)
        return {s: sorted(c) for s, c in sorted(found.items())}
