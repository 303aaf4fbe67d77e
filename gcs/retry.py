"""The timing of the shells' repeated work: the one reconnect backoff (exponential, capped,
optionally jittered), the one pace of a periodic loop and the one rate cap.

Video sources reconnect with :class:`Backoff` (``gcs.video``), the MQTT bridge reconnects
to its broker with it (``gcs.mqtt``). The setpoint stream (``gcs.vehicle``) keeps its rate
with :class:`Pace`; the console caps the ticks it sends and the frames it encodes with
:class:`RateCap`. Pure: the randomness of the jitter and the clock's reading are arguments.
"""

from __future__ import annotations

import random
from dataclasses import dataclass

__all__ = ["Backoff", "Pace", "RateCap"]


@dataclass(frozen=True)
class Backoff:
    """Reconnect delays: ``initial_s``, doubled after each failure up to ``max_s``."""

    initial_s: float = 0.1
    max_s: float = 5.0

    def __post_init__(self) -> None:
        if not 0.0 < self.initial_s <= self.max_s:
            raise ValueError(
                f"reconnect backoff needs 0 < initial_s <= max_s, got {self.initial_s}, "
                f"{self.max_s}"
            )

    def next(self, delay_s: float) -> float:
        """The delay after one that lasted ``delay_s``."""
        return min(delay_s * 2.0, self.max_s)

    def delay_s(self, failures: int, jitter: random.Random | None = None) -> float:
        """The delay after ``failures`` failures in a row (>= 1); with ``jitter``, drawn
        uniformly from its upper half so that many clients do not retry in step."""
        ceiling = min(self.max_s, self.initial_s * 2.0 ** min(max(failures - 1, 0), 60))
        return ceiling if jitter is None else ceiling * jitter.uniform(0.5, 1.0)


class Pace:
    """A loop's rate held to ``period_s``: each wait ends at the next multiple of the period
    from the start, so the time the loop's own work takes does not lower the rate (as a
    sleep of one period after the work would). A loop that fell more than a period behind
    (a stalled process) counts again from now: no burst to catch up."""

    def __init__(self, period_s: float, now_s: float) -> None:
        if not period_s > 0.0:
            raise ValueError(f"a pace needs a period > 0, got {period_s}")
        self.period_s = period_s
        self._due_s = now_s

    def wait_s(self, now_s: float) -> float:
        """How long to wait from ``now_s`` until the next period is due."""
        self._due_s += self.period_s
        if self._due_s < now_s - self.period_s:
            self._due_s = now_s
        return max(0.0, self._due_s - now_s)


class RateCap:
    """At most ``rate_hz`` events a second in the long run, ``burst`` of them at once (a
    token bucket): events that come at the rate but unevenly (frames from a camera on a
    busy machine) all pass, where sampling them at the rate would drop those that came
    two in one period."""

    def __init__(self, rate_hz: float, now_s: float, burst: float = 2.0) -> None:
        if not (rate_hz > 0.0 and burst >= 1.0):
            raise ValueError(
                f"a rate cap needs a rate > 0 and a burst >= 1, got {rate_hz}, {burst}"
            )
        self.rate_hz, self.burst = rate_hz, burst
        self._tokens, self._at_s = burst, now_s

    def allow(self, now_s: float) -> bool:
        """Whether one more event may pass now (and if so, it is counted)."""
        self._tokens = self._level(now_s)
        self._at_s = now_s
        if self._tokens < 1.0:
            return False
        self._tokens -= 1.0
        return True

    def wait_s(self, now_s: float) -> float:
        """How long from ``now_s`` until one more event may pass."""
        return max(0.0, (1.0 - self._level(now_s)) / self.rate_hz)

    def _level(self, now_s: float) -> float:
        return min(self.burst, self._tokens + (now_s - self._at_s) * self.rate_hz)
