"""The MAVLink tap: every packet in and out of the link, as a ``.tlog`` record.

The vehicle link hands over raw chunks (a UDP datagram, a piece of a TCP stream, or
garbage). A ``.tlog`` must hold whole packets, one per record, so the tap re-frames each
direction with its own pymavlink parser and writes only the packets that parse; bytes that
are not MAVLink are counted, not logged.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Callable

os.environ.setdefault("MAVLINK20", "1")

from pymavlink.dialects.v20 import ardupilotmega as mavlink

__all__ = ["MavlinkTap"]

_log = logging.getLogger(__name__)


class MavlinkTap:
    """``tap(raw, outgoing, unix_s)`` → ``write(packet, unix_s)`` once per whole packet, and
    ``on_message(msg)`` once per whole incoming message (either may be None)."""

    def __init__(
        self,
        write: Callable[[bytes, float], None] | None,
        on_message: Callable[[mavlink.MAVLink_message], None] | None = None,
    ) -> None:
        self._write = write
        self._on_message = on_message
        self._parsers = {direction: self._parser() for direction in (False, True)}
        self.packets = 0
        self.unparsed_chunks = 0

    @staticmethod
    def _parser() -> mavlink.MAVLink:
        parser = mavlink.MAVLink(None)
        parser.robust_parsing = True
        return parser

    def __call__(self, raw: bytes, outgoing: bool, unix_s: float) -> None:
        try:
            messages = self._parsers[outgoing].parse_buffer(raw) or []
        except Exception:  # never let logging disturb the link
            self.unparsed_chunks += 1
            return
        for msg in messages:
            if msg.get_type() == "BAD_DATA":
                continue
            if self._write is not None:
                self._write(bytes(msg.get_msgbuf()), unix_s)
            if self._on_message is not None and not outgoing:
                self._on_message(msg)
            self.packets += 1
