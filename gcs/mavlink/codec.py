"""A sans-IO MAVLink 2 codec: bytes in, messages out, and messages in, frames out.

:class:`Codec` wraps two pymavlink ``MAVLink`` objects (``file=None``: no I/O), one parsing
and one framing. Parsing is robust, as an autopilot's receiver must be: garbage, frames
with a bad CRC, truncated frames and frames of unknown message ids are dropped and counted
in :class:`CodecStats`, and no exception pymavlink raises escapes ``feed``. Parsing is
byte-stream oriented (TCP, serial): a frame may span calls. A UDP datagram never continues
in the next one, so :meth:`Codec.feed_datagram` also drops (and counts) an incomplete tail.

Framing assigns sequence numbers itself: pymavlink's ``pack()`` does not advance them.
MAVLink 1 frames are accepted on input; output is always MAVLink 2.
"""

from __future__ import annotations

from dataclasses import dataclass

from gcs.mavlink.dialect import Message, mav

__all__ = ["Codec", "CodecStats"]


@dataclass
class CodecStats:
    """Counters of what the parser saw (all cumulative)."""

    bytes_in: int = 0
    messages_in: int = 0
    bad_frames: int = 0  # bad prefix, CRC, length or payload
    bad_bytes: int = 0  # bytes in bad frames, garbage and dropped incomplete tails
    unknown_messages: int = 0  # framed, but of a message id the dialect does not know
    frames_out: int = 0


class Codec:
    """MAVLink 2 framing for one endpoint (``system_id``, ``component_id``)."""

    def __init__(self, system_id: int, component_id: int) -> None:
        self.system_id = system_id
        self.component_id = component_id
        self.stats = CodecStats()
        self._encoder = mav.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
        self._parser = self._new_parser()

    def _new_parser(self) -> mav.MAVLink:
        parser = mav.MAVLink(None, srcSystem=self.system_id, srcComponent=self.component_id)
        parser.robust_parsing = True
        return parser

    @property
    def pending_bytes(self) -> int:
        """Bytes held back as the start of a frame not yet complete."""
        return int(self._parser.buf_len())

    def feed(self, data: bytes) -> list[Message]:
        """Parse a chunk of a byte stream; return the valid messages it completes."""
        self.stats.bytes_in += len(data)
        try:
            parsed = self._parser.parse_buffer(data) or []
        except Exception:
            self.stats.bad_frames += 1
            self.stats.bad_bytes += self.pending_bytes
            self._parser = self._new_parser()
            return []
        return self._keep_valid(parsed)

    def feed_datagram(self, data: bytes) -> list[Message]:
        """Parse one whole datagram; an incomplete frame at its end is dropped."""
        messages = self.feed(data)
        tail = self.pending_bytes
        if tail:
            self.stats.bad_frames += 1
            self.stats.bad_bytes += tail
            self._parser = self._new_parser()
        return messages

    def _keep_valid(self, parsed: list[Message]) -> list[Message]:
        valid = []
        for msg in parsed:
            if isinstance(msg, mav.MAVLink_bad_data):
                self.stats.bad_frames += 1
                self.stats.bad_bytes += len(msg.data)
            elif isinstance(msg, mav.MAVLink_unknown):
                self.stats.unknown_messages += 1
            else:
                valid.append(msg)
        self.stats.messages_in += len(valid)
        return valid

    def encode(self, msg: Message) -> bytes:
        """One MAVLink 2 frame from this endpoint, with the next sequence number."""
        frame = bytes(msg.pack(self._encoder))
        self._encoder.seq = (self._encoder.seq + 1) % 256
        self.stats.frames_out += 1
        return frame

    def encode_all(self, messages: list[Message]) -> list[bytes]:
        return [self.encode(m) for m in messages]
