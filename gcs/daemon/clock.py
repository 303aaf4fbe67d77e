"""The daemon's clock: the vehicle's own time when it is known, else the wall's.

Against a real drone ``speed`` is 1. Against the bundled SITL running ``--speed K`` the
autonomy and the failsafes must count simulated seconds, and a loaded machine may run the
SITL slower than K: so the clock follows the autopilot's ``time_boot_ms`` (the newest
telemetry stamp, plus the wall time since it arrived × the autopilot's measured clock rate,
or ``speed`` until that is known). Before the first stamp, and while no new ones arrive (a
lost link), it advances with the wall at that rate, so timeouts still expire and the camera
frames, stamped on the autopilot's clock, stay in step with it. It never runs backwards; a
stamp that jumps back by more than a second (an autopilot reboot) re-anchors it.
"""

from __future__ import annotations

import asyncio
import math
import time
from collections.abc import Callable

__all__ = ["ScaledClock", "StampSource", "captured_at"]

# (vehicle time of the newest telemetry, time.monotonic() when it arrived, the vehicle's
# measured seconds per wall second or NaN), or None
StampSource = Callable[[], tuple[float, float, float] | None]


def captured_at(arrival_s: float, mapped_s: float | None, link_delay_s: float) -> float:
    """When a frame was taken, on the daemon's clock: its source's own stamp mapped onto
    the clock (``mapped_s``, :meth:`ScaledClock.from_vehicle`) where that is the vehicle's
    time, else its arrival (decoded).

    The clock follows the telemetry as it arrives, so a vehicle stamp maps to the moment
    that stamp's telemetry arrives: the link's one-way delay after the moment itself. The
    frame's moment is that much earlier (over a 200 ms link, left in, the stamp came out
    later than the arrival and the arrival was taken: stamps jittering by the camera's
    latency, which the velocity fix differentiated into errors of 0.5-0.7 m/s). A stamp on
    another clock (a camera's own) maps far off and the arrival is taken; the tolerance
    is for a delay measured a little short."""
    if mapped_s is None or not math.isfinite(mapped_s):
        return arrival_s
    delay = link_delay_s if math.isfinite(link_delay_s) and link_delay_s > 0.0 else 0.0
    moment = mapped_s - delay
    if arrival_s - 2.0 <= moment <= arrival_s + 0.05:
        return min(moment, arrival_s)
    return arrival_s


class ScaledClock:
    """``now_s()``: seconds since construction, on the vehicle's time scale."""

    def __init__(self, speed: float = 1.0, source: StampSource | None = None) -> None:
        if not speed > 0:
            raise ValueError(f"clock speed must be > 0, got {speed}")
        self.speed = speed
        self.source = source
        self._origin = time.monotonic()
        self._offset: float | None = None  # our clock minus the vehicle's
        self._last_stamp = -math.inf
        self._last = 0.0

    def _wall_based(self, mono: float) -> float:
        return (mono - self._origin) * self.speed

    def now_s(self) -> float:
        mono = time.monotonic()
        value = self._wall_based(mono)
        ref = self.source() if self.source is not None else None
        if ref is not None and math.isfinite(ref[0]):
            stamp, received, measured = ref
            # since the newest stamp, the vehicle's own measured pace (a SITL slower than
            # its --speed stays slower while it is silent), else the nominal one
            rate = measured if math.isfinite(measured) and measured > 0 else self.speed
            if self._offset is None or stamp < self._last_stamp - 1.0:
                self._offset = self._last - stamp - (mono - received) * rate
            self._last_stamp = stamp
            value = self._offset + stamp + (mono - received) * rate
        self._last = max(self._last, value)
        return self._last

    def at_monotonic(self, mono_s: float) -> float:
        """The clock's reading at ``time.monotonic()`` instant ``mono_s`` (a past one)."""
        return self.now_s() - (time.monotonic() - mono_s) * self.speed

    def from_vehicle(self, stamp_s: float) -> float | None:
        """A time stamped by the vehicle (its boot clock) in this clock: the reading when
        telemetry of that stamp arrives, a link's one-way delay after the moment itself
        (:func:`captured_at` takes it off for a frame); None before the first stamp."""
        self.now_s()  # anchors the offset to the newest stamp
        return None if self._offset is None else self._offset + stamp_s

    def wall_s(self, clock_s: float) -> float:
        """A span of clock seconds in wall seconds (nominal)."""
        return clock_s / self.speed

    async def sleep(self, clock_s: float) -> None:
        await asyncio.sleep(max(0.0, clock_s / self.speed))
