"""PX4's events (MAVLink ``EVENT``, the libevents protocol) in words.

PX4 reports most of what it wants a pilot to read — why it will not arm, a failsafe, a
sensor failover — as ``EVENT`` messages: a 32-bit id (component in the top 8 bits, the
event within it below) and up to 40 bytes of packed arguments, not text. The words live
in the firmware's event metadata (``all_events.json.xz``, built with PX4 and served by a
vehicle as component metadata). This module decodes an event against that metadata:
``EventCatalog.decode(id, arguments)`` gives its message with the arguments filled in
(numbers with their units, enums by their description, bitfields as lists).

A copy of PX4's metadata (PX4 main of May 2026, git 254f4515e669f910, the firmware the
tests fly; BSD-3-Clause, see ``data/PX4-LICENSE``) ships with the package
(:func:`default_catalog`); an event it does not know reads as its id.
"""

from __future__ import annotations

import functools
import json
import lzma
import re
import struct
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

__all__ = ["DecodedEvent", "EventCatalog", "default_catalog", "severity_of"]

# argument types and their little-endian packing
_PACK: dict[str, str] = {
    "uint8_t": "<B", "int8_t": "<b", "uint16_t": "<H", "int16_t": "<h",
    "uint32_t": "<I", "int32_t": "<i", "uint64_t": "<Q", "int64_t": "<q", "float": "<f",
}  # fmt: skip
# {N}, {N:.P}, {Nunit}, {N:.Punit}: argument N (1-based), P decimals, a unit
_FIELD = re.compile(r"\{(\d+)(?::\.(\d+))?([a-zA-Z_/%]*)\}")
_UNITS = {"m": " m", "m_v": " m", "m/s": " m/s", "m/s_v": " m/s", "": ""}
_PROFILE = re.compile(r"<profile[^>]*>.*?</profile>", re.S)
_TAG = re.compile(r"</?(?:param|a)\b[^>]*>")


@dataclass(frozen=True)
class DecodedEvent:
    """One event in words: ``message`` as a pilot reads it."""

    event_id: int
    name: str  # the metadata's name, e.g. "check_modes_global_pos"; "" when unknown
    group: str  # "arming_check", "health", "default", "calibration", … ("" unknown)
    message: str
    known: bool
    summary: bool = False  # the health and arming checks' summary: protocol, not words


def severity_of(log_levels: int) -> int:
    """The MAVLink severity (0 emergency .. 7 debug) of an event's external log level (the
    low 4 bits of ``log_levels``; libevents uses the same scale, 8 and up for protocol
    and disabled, shown here as debug)."""
    return min(log_levels & 0x0F, 7)


class EventCatalog:
    """The events of a firmware's metadata, by id."""

    def __init__(self, metadata: Mapping[str, Any]) -> None:
        self._events: dict[int, tuple[str, str, dict[str, Any]]] = {}
        self._enums: dict[str, dict[str, Any]] = {}
        for cid_text, component in metadata.get("components", {}).items():
            cid = int(cid_text)
            namespace = str(component.get("namespace", ""))
            for name, enum in component.get("enums", {}).items():
                self._enums[f"{namespace}::{name}"] = enum
                self._enums.setdefault(name, enum)
            for group, events in component.get("event_groups", {}).items():
                for sub_text, event in events.get("events", {}).items():
                    self._events[(cid << 24) | int(sub_text)] = (group, namespace, event)

    @classmethod
    def load(cls, path: Path) -> EventCatalog:
        """From a metadata file (``.json`` or ``.json.xz``)."""
        data = path.read_bytes()
        if path.suffix == ".xz":
            data = lzma.decompress(data)
        return cls(json.loads(data))

    def __len__(self) -> int:
        return len(self._events)

    def decode(self, event_id: int, arguments: bytes) -> DecodedEvent:
        entry = self._events.get(event_id)
        if entry is None:
            component, sub = event_id >> 24, event_id & 0xFFFFFF
            return DecodedEvent(
                event_id, "", "", f"event {component}:{sub} (not in the metadata)", False
            )
        group, namespace, event = entry
        values = self._arguments(event.get("arguments", []), arguments, namespace)
        message = _FIELD.sub(lambda m: _field(m, values), str(event.get("message", "")))
        name = str(event.get("name", ""))
        summary = event.get("type") == "summary"
        return DecodedEvent(event_id, name, group, _plain(message), True, summary)

    def _arguments(self, specs: list[dict[str, Any]], raw: bytes, namespace: str) -> list[str]:
        out: list[str] = []
        offset = 0
        for spec in specs:
            kind = str(spec.get("type", ""))
            enum = self._enums.get(kind) or self._enums.get(f"{namespace}::{kind}")
            base = str(enum["type"]) if enum is not None else kind
            fmt = _PACK.get(base)
            if fmt is None or offset + struct.calcsize(fmt) > len(raw):
                out.append("?")
                continue
            (value,) = struct.unpack_from(fmt, raw, offset)
            offset += struct.calcsize(fmt)
            out.append(_enum_text(enum, int(value)) if enum is not None else value)
        return out


def _enum_text(enum: Mapping[str, Any], value: int) -> str:
    entries: Mapping[str, Any] = enum.get("entries", {})

    def words(key: int) -> str:
        entry = entries.get(str(key), {})
        return str(entry.get("description") or entry.get("name") or key)

    if enum.get("is_bitfield"):
        bits = [words(1 << i) for i in range(64) if value >> i & 1]
        return ", ".join(bits) or "none"
    return words(value)


def _field(match: re.Match[str], values: list[Any]) -> str:
    index = int(match.group(1)) - 1
    if not 0 <= index < len(values):
        return match.group(0)
    value = values[index]
    if value == "?":  # the event's arguments were too short for it
        return "?"
    decimals, unit = match.group(2), match.group(3)
    if isinstance(value, float):
        text = f"{value:.{int(decimals)}f}" if decimals is not None else f"{value:g}"
    else:
        text = str(value)
    return text + _UNITS.get(unit, f" {unit}" if unit else "")


def _plain(text: str) -> str:
    """The message without markup: profile-only parts dropped, tags removed, escapes
    undone."""
    text = _TAG.sub("", _PROFILE.sub("", text))
    return re.sub(r"\\(.)", r"\1", text).strip()


@functools.cache
def default_catalog() -> EventCatalog:
    """The PX4 metadata that ships with the package."""
    data = resources.files("gcs.mavlink").joinpath("data/px4_events.json.xz").read_bytes()
    return EventCatalog(json.loads(lzma.decompress(data)))
