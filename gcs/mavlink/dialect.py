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

from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mav

__all__ = ["Message", "mav", "message_id", "source_component", "source_system"]

Message = Any
"""A pymavlink ``MAVLink_message`` (untyped: pymavlink has no stubs)."""


def message_id(msg: Message) -> int:
    return int(msg.get_msgId())


def source_system(msg: Message) -> int:
    """System id of the sender (0 for a message built in-process and never framed)."""
    return int(msg.get_srcSystem())


def source_component(msg: Message) -> int:
    return int(msg.get_srcComponent())
