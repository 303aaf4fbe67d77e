"""Bytes in, bytes out: an :class:`~sim.autopilot.autopilot.Autopilot` behind a codec.

:class:`AutopilotLink` is the convenience layer a network shell (the SITL process) or a
test drives: feed it what arrived — a chunk of a byte stream (TCP, serial) or one UDP
datagram — then :meth:`AutopilotLink.step` to a simulated time and send the frames it
returns. Garbage, bad CRCs and truncated frames are dropped and counted by the codec
(:attr:`AutopilotLink.codec` ``.stats``); they never reach the autopilot.
"""

from __future__ import annotations

from gcs.mavlink.codec import Codec
from gcs.mavlink.dialect import Message
from sim.autopilot.autopilot import Autopilot

__all__ = ["AutopilotLink"]


class AutopilotLink:
    """One autopilot and one MAVLink codec (the autopilot's system and component id)."""

    def __init__(self, autopilot: Autopilot) -> None:
        self.autopilot = autopilot
        self.codec = Codec(autopilot.config.system_id, autopilot.config.component_id)
        self._inbox: list[Message] = []

    def feed(self, data: bytes) -> None:
        """Bytes from a stream; a frame may continue in the next call."""
        self._inbox.extend(self.codec.feed(data))

    def feed_datagram(self, data: bytes) -> None:
        """One whole datagram; an incomplete frame at its end is dropped."""
        self._inbox.extend(self.codec.feed_datagram(data))

    def step(self, now_s: float) -> list[bytes]:
        """Advance the autopilot to ``now_s`` with what was fed; the frames to send."""
        inbox, self._inbox = self._inbox, []
        return self.codec.encode_all(self.autopilot.step(now_s, inbox))
