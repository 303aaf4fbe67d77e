"""The one reconnect backoff of the shells: exponential, capped, optionally jittered.

Video sources reconnect with it (``gcs.video``), the MQTT bridge reconnects to its broker
with it (``gcs.mqtt``). Pure: the randomness of the jitter is an argument.
"""

from __future__ import annotations

import random
from dataclasses import dataclass

__all__ = ["Backoff"]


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
