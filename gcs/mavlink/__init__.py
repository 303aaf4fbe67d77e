"""The sans-IO MAVLink leaf: pymavlink's dialect and a robust codec (bytes <-> messages).

Shared by the vehicle link (``gcs.vehicle``) and the bundled SITL's autopilot
(``sim.autopilot``); it imports nothing of either, so the deployed daemon loads no
simulator to speak MAVLink.
"""

from gcs.mavlink.codec import Codec, CodecStats
from gcs.mavlink.dialect import Message, mav, message_id, source_component, source_system

__all__ = [
    "Codec",
    "CodecStats",
    "Message",
    "mav",
    "message_id",
    "source_component",
    "source_system",
]
