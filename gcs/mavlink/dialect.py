"""The MAVLink dialect the autopilot speaks: pymavlink's generated ``ardupilotmega`` module.

``ardupilotmega`` is a superset of ``common``. The generated module is a pure encoder and
decoder (no sockets), which is all the autopilot needs. ``MAVLINK20`` is set before the
import, as pymavlink expects, although the ``v20`` module always frames MAVLink 2.

pymavlink ships no type information, so :data:`Message` is ``Any`` to mypy; the helpers
here give typed access to the few header fields the autopilot reads.
"""

from __future__ import annotations

import os

os.environ.setdefault("MAVLINK20", "1")

import struct
from collections.abc import Sequence
from typing import Any, ClassVar

from pymavlink.dialects.v20 import ardupilotmega as mav

__all__ = ["Message", "mav", "message_id", "source_component", "source_system"]

Message = Any
"""A pymavlink ``MAVLink_message`` (untyped: pymavlink has no stubs)."""


class MAVLink_event_message(mav.MAVLink_message):  # type: ignore[misc]
    """EVENT (410): an event of the libevents protocol, PX4's way of telling the pilot why
    it will not arm, of a failsafe, of a failing sensor. It is in MAVLink's common.xml but
    not in pymavlink's generated dialects; written here as mavgen writes a message (CRC
    extra 160, from the field list as mavgen computes it), so the codec decodes it."""

    id = 410
    msgname = "EVENT"
    fieldnames = ("destination_component", "destination_system", "id", "event_time_boot_ms",
                  "sequence", "log_levels", "arguments")  # fmt: skip
    ordered_fieldnames = ("id", "event_time_boot_ms", "sequence", "destination_component",
                          "destination_system", "log_levels", "arguments")  # fmt: skip
    fieldtypes = ("uint8_t", "uint8_t", "uint32_t", "uint32_t", "uint16_t", "uint8_t", "uint8_t")
    fielddisplays_by_name: ClassVar[dict[str, str]] = {}
    fieldenums_by_name: ClassVar[dict[str, str]] = {}
    fieldunits_by_name: ClassVar[dict[str, str]] = {"event_time_boot_ms": "ms"}
    native_format = bytearray(b"<IIHBBBB")
    orders = (3, 4, 0, 1, 2, 5, 6)
    lengths = (1, 1, 1, 1, 1, 1, 40)
    array_lengths = (0, 0, 0, 0, 0, 0, 40)
    crc_extra = 160
    unpacker = struct.Struct("<IIHBBB40B")
    instance_field = None
    instance_offset = -1

    def __init__(
        self,
        destination_component: int,
        destination_system: int,
        id: int,  # the field's name in the message definition
        event_time_boot_ms: int,
        sequence: int,
        log_levels: int,
        arguments: Sequence[int],
    ) -> None:
        mav.MAVLink_message.__init__(self, 410, "EVENT")
        self._fieldnames = MAVLink_event_message.fieldnames
        self._instance_field = None
        self._instance_offset = -1
        self.destination_component = destination_component
        self.destination_system = destination_system
        self.id = id
        self.event_time_boot_ms = event_time_boot_ms
        self.sequence = sequence
        self.log_levels = log_levels
        self.arguments = list(arguments)

    def pack(self, link: Any, force_mavlink1: bool = False) -> bytes:
        payload = self.unpacker.pack(
            self.id, self.event_time_boot_ms, self.sequence, self.destination_component,
            self.destination_system, self.log_levels, *self.arguments,
        )  # fmt: skip
        return bytes(self._pack(link, self.crc_extra, payload, force_mavlink1=force_mavlink1))


if 410 not in mav.mavlink_map:
    mav.MAVLINK_MSG_ID_EVENT = 410
    mav.MAVLink_event_message = MAVLink_event_message
    mav.mavlink_map[410] = MAVLink_event_message


def message_id(msg: Message) -> int:
    return int(msg.get_msgId())


def source_system(msg: Message) -> int:
    """System id of the sender (0 for a message built in-process and never framed)."""
    return int(msg.get_srcSystem())


def source_component(msg: Message) -> int:
    return int(msg.get_srcComponent())
