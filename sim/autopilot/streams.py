"""When each telemetry message is due: per-message intervals and SET_MESSAGE_INTERVAL.

Intervals start at the configured defaults and change with MAV_CMD_SET_MESSAGE_INTERVAL
(511): a positive interval in microseconds, 0 for the default, -1 to stop. Messages go out
on autopilot ticks, so an interval shorter than a tick is one message per tick. A stream
whose time has come more than once since the last tick sends once (no bursts).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

__all__ = ["StreamScheduler"]


class StreamScheduler:
    """Per-message intervals (by name) and the next time each is due."""

    def __init__(
        self, default_rates_hz: Mapping[str, float], tick_s: float, first_s: float = 0.0
    ) -> None:
        """Every stream is first due at ``first_s`` (the first tick)."""
        self.tick_s = tick_s
        self._default = {name: self._interval(rate) for name, rate in default_rates_hz.items()}
        self._interval_s = dict(self._default)
        self._next_s = dict.fromkeys(default_rates_hz, first_s)

    @staticmethod
    def _interval(rate_hz: float) -> float:
        return 1.0 / rate_hz if rate_hz > 0.0 else math.inf

    def interval_s(self, name: str) -> float:
        """Current interval (inf: not streamed)."""
        return self._interval_s[name]

    def set_interval_us(self, name: str, interval_us: float, now_s: float) -> None:
        """Apply a SET_MESSAGE_INTERVAL (``interval_us``: > 0, 0 default, -1 off)."""
        if interval_us == 0:
            interval = self._default[name]
        elif interval_us < 0:
            interval = math.inf
        else:
            interval = max(interval_us * 1e-6, self.tick_s)
        self._interval_s[name] = interval
        self._next_s[name] = now_s

    def due(self, now_s: float) -> list[str]:
        """Names due at ``now_s``, in registration order; schedules their next time."""
        names = []
        eps = 1e-9
        for name, next_s in self._next_s.items():
            interval = self._interval_s[name]
            if math.isinf(interval) or next_s > now_s + eps:
                continue
            names.append(name)
            following = next_s + interval
            self._next_s[name] = following if following > now_s + eps else now_s + interval
        return names
