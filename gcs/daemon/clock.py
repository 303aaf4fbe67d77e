"""The daemon's clock: wall monotonic time, optionally scaled to a SITL's simulated time.

Against a real drone ``speed`` is 1. Against the bundled SITL running ``--speed K`` the
autonomy and the failsafes must count simulated seconds, so the clock runs K times faster
than the wall (the SITL keeps pace with the same factor).
"""

from __future__ import annotations

import asyncio
import time

__all__ = ["ScaledClock"]


class ScaledClock:
    """``now_s()``: seconds since construction, times ``speed``."""

    def __init__(self, speed: float = 1.0) -> None:
        if not speed > 0:
            raise ValueError(f"clock speed must be > 0, got {speed}")
        self.speed = speed
        self._origin = time.monotonic()

    def now_s(self) -> float:
        return (time.monotonic() - self._origin) * self.speed

    def from_monotonic(self, t_monotonic_s: float) -> float:
        """A ``time.monotonic()`` reading (e.g. a frame's arrival) on this clock."""
        return (t_monotonic_s - self._origin) * self.speed

    def wall_s(self, clock_s: float) -> float:
        """A span of clock seconds in wall seconds."""
        return clock_s / self.speed

    async def sleep(self, clock_s: float) -> None:
        await asyncio.sleep(max(0.0, clock_s / self.speed))
