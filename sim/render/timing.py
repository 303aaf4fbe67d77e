"""When a frame reaches its reader: latency, dropped frames and late ones.

:func:`plan_delivery` draws the fate of one frame from ``rng`` (always three uniforms, so
the stream of draws does not depend on the outcome). A late frame keeps its capture
timestamp and arrives ``late_delay_s`` later. :class:`FrameQueue` holds frames until their
delivery time; it is pure: the caller passes ``now_s``.
"""

from __future__ import annotations

import heapq
from dataclasses import dataclass
from typing import Generic, Protocol, TypeVar

import numpy as np

from sim.render.realism import TimingConfig

__all__ = ["Deliverable", "Delivery", "FrameQueue", "plan_delivery"]


@dataclass(frozen=True)
class Delivery:
    """The fate of one frame."""

    delivery_time_s: float
    dropped: bool
    late: bool


def plan_delivery(config: TimingConfig | None, time_s: float, rng: np.random.Generator) -> Delivery:
    """Decide whether a frame captured at ``time_s`` is dropped, late, or on time."""
    if config is None:
        return Delivery(time_s, False, False)
    u_drop, u_late, u_delay = (float(u) for u in rng.random(3))
    late = u_late < config.late_probability
    lo, hi = config.late_delay_s
    extra = lo + (hi - lo) * u_delay if late else 0.0
    return Delivery(time_s + config.latency_s + extra, u_drop < config.drop_probability, late)


class Deliverable(Protocol):
    @property
    def delivery_time_s(self) -> float: ...

    @property
    def dropped(self) -> bool: ...


F = TypeVar("F", bound=Deliverable)


class FrameQueue(Generic[F]):
    """Frames waiting for their delivery time; dropped frames never enter."""

    def __init__(self) -> None:
        self._heap: list[tuple[float, int, F]] = []
        self._count = 0

    def __len__(self) -> int:
        return len(self._heap)

    def push(self, frame: F) -> None:
        if frame.dropped:
            return
        heapq.heappush(self._heap, (frame.delivery_time_s, self._count, frame))
        self._count += 1

    def pop_due(self, now_s: float) -> list[F]:
        """Every frame due by ``now_s``, in delivery order (ties: in the order pushed)."""
        out = []
        while self._heap and self._heap[0][0] <= now_s:
            out.append(heapq.heappop(self._heap)[2])
        return out
