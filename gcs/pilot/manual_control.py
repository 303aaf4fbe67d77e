"""MAVLink MANUAL_CONTROL (#69) from another ground station → :class:`PilotInput`.

Fields (MAVLink MANUAL_CONTROL): ``x`` pitch/forward, ``y`` roll/right, ``r`` yaw, each -1000..1000;
``z`` throttle 0..1000 with 500 = hold altitude; ``buttons`` a bitmask. ``INT16_MAX``
(32767) marks an axis as unused (read as centred). QGroundControl sends about 25 Hz;
silence over 0.5 s means the sticks are centred: the source then returns ``None``.
"""

from __future__ import annotations

from typing import Protocol

from control.signals import PilotInput

from .shaping import clamp_unit
from .sources import PushedPilotSource

__all__ = ["ManualControlFields", "ManualControlSource", "manual_control_to_pilot"]

_UNUSED = 32767


class ManualControlFields(Protocol):
    """What is read from a MANUAL_CONTROL message (a pymavlink message has these)."""

    @property
    def x(self) -> int: ...
    @property
    def y(self) -> int: ...
    @property
    def z(self) -> int: ...
    @property
    def r(self) -> int: ...
    @property
    def buttons(self) -> int: ...


def _axis(value: int, centre: float, half_range: float) -> float:
    if value == _UNUSED:
        return 0.0
    return clamp_unit((float(value) - centre) / half_range)


def manual_control_to_pilot(
    x: int, y: int, z: int, r: int, buttons: int, stamp_s: float, resume_button: int | None = 0
) -> PilotInput:
    """Pure conversion; ``resume_button`` is the bit index of the back-to-autonomy button."""
    resume = resume_button is not None and bool((buttons >> resume_button) & 1)
    return PilotInput(
        forward=_axis(x, 0.0, 1000.0),
        right=_axis(y, 0.0, 1000.0),
        up=_axis(z, 500.0, 500.0),
        yaw=_axis(r, 0.0, 1000.0),
        stamp_s=stamp_s,
        source="manual_control",
        resume_autonomy=resume,
    )


class ManualControlSource(PushedPilotSource):
    """Feed it every MANUAL_CONTROL addressed to us: ``source.push_message(msg, now_s)``."""

    def __init__(self, stale_after_s: float = 0.5, resume_button: int | None = 0) -> None:
        super().__init__("manual_control", stale_after_s)
        self.resume_button = resume_button

    def push_message(self, msg: ManualControlFields, now_s: float) -> None:
        sample = manual_control_to_pilot(
            msg.x, msg.y, msg.z, msg.r, msg.buttons, now_s, self.resume_button
        )
        self.push(sample, now_s)
