"""What the vehicle reported a moment ago: frames reach a tick late (a camera pipeline takes
60-120 ms), so a frame must be placed with the attitude, height and position the vehicle
had when it was captured, not with the newest telemetry. Pure: times are arguments."""

from __future__ import annotations

from collections import deque

from control.signals import Telemetry

__all__ = ["TelemetryHistory"]


class TelemetryHistory:
    """The telemetry of the last ``ticks`` ticks, by tick time (2 s at 30 Hz by default)."""

    def __init__(self, ticks: int = 64) -> None:
        if ticks < 1:
            raise ValueError(f"ticks must be >= 1, got {ticks}")
        self._ticks: deque[tuple[float, Telemetry]] = deque(maxlen=ticks)

    def push(self, now_s: float, telemetry: Telemetry) -> None:
        self._ticks.append((now_s, telemetry))

    def at(self, stamp_s: float, latest: Telemetry) -> Telemetry:
        """The telemetry of the last tick at or before ``stamp_s`` (a frame's capture
        time); the oldest kept when all are later; ``latest`` when none is kept."""
        best = latest
        for at, telemetry in reversed(self._ticks):
            best = telemetry
            if at <= stamp_s + 1e-9:
                break
        return best
