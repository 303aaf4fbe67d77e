"""The pilot-input port: every source yields :class:`control.signals.PilotInput` samples,
and :class:`PilotMerger` makes one value of them for the arbiter.

A source answers ``latest(now_s)``: its newest sample, or ``None`` when it has nothing
current (never connected, or silent for longer than its ``stale_after_s`` -- the deadman
of push sources such as MANUAL_CONTROL and the MQTT pilot stream). ``None`` from the
merger means "no pilot input"; the arbiter's deadman turns that into a hover.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Protocol, runtime_checkable

from control.signals import PilotInput

__all__ = [
    "MqttPilotSource",
    "PilotMerger",
    "PilotSource",
    "PushedPilotSource",
    "check_pilot_source",
    "deflection",
]


@runtime_checkable
class PilotSource(Protocol):
    """A source of stick samples (joystick, MANUAL_CONTROL, MQTT, simulated pilot)."""

    @property
    def name(self) -> str: ...

    def latest(self, now_s: float) -> PilotInput | None: ...


def deflection(sample: PilotInput) -> float:
    """The largest absolute stick deflection of a sample (0 = centred)."""
    return max(abs(sample.forward), abs(sample.right), abs(sample.up), abs(sample.yaw))


class PushedPilotSource:
    """A source fed by ``push`` (from a message handler), stale after ``stale_after_s``."""

    def __init__(self, name: str, stale_after_s: float = 0.5) -> None:
        if not stale_after_s > 0.0:
            raise ValueError(f"stale_after_s={stale_after_s} must be > 0 (seconds of silence)")
        self._name = name
        self.stale_after_s = stale_after_s
        self._sample: PilotInput | None = None
        self._received_s = -math.inf

    @property
    def name(self) -> str:
        return self._name

    def push(self, sample: PilotInput, now_s: float | None = None) -> None:
        """Store the newest sample; ``now_s`` (default ``sample.stamp_s``) starts its lifetime."""
        if sample.source != self._name:
            sample = replace(sample, source=self._name)
        self._sample = sample
        self._received_s = sample.stamp_s if now_s is None else now_s

    def latest(self, now_s: float) -> PilotInput | None:
        if self._sample is None or now_s - self._received_s > self.stale_after_s:
            return None
        return self._sample


class MqttPilotSource(PushedPilotSource):
    """The MQTT ``pilot`` command stream; pass ``source.push`` as the bridge's ``pilot_sink``."""

    def __init__(self, stale_after_s: float = 0.5) -> None:
        super().__init__("mqtt", stale_after_s)


@dataclass
class _Seen:
    sample: PilotInput | None = None
    active_s: float = -math.inf  # when this source last deflected a stick or pressed resume


class PilotMerger:
    """One pilot input from many sources: the newest sample of the most recently *active*
    source (the one that last moved a stick past ``activity_threshold`` or pressed resume).

    A centred joystick lying on the desk therefore never masks an operator flying over
    MQTT, and whoever moves a stick takes over at once. With no active source the freshest
    current sample wins; with no current sample the result is ``None``.
    """

    def __init__(self, sources: Sequence[PilotSource], activity_threshold: float = 0.05) -> None:
        names = [s.name for s in sources]
        if len(set(names)) != len(names):
            raise ValueError(f"pilot sources need distinct names, got {names}")
        if not 0.0 <= activity_threshold < 1.0:
            raise ValueError(f"activity_threshold={activity_threshold} must be in [0, 1)")
        self.sources = tuple(sources)
        self.activity_threshold = activity_threshold
        self._seen = {s.name: _Seen() for s in self.sources}
        self.owner: str | None = None  # the source the last sample came from

    def sample(self, now_s: float) -> PilotInput | None:
        best: PilotInput | None = None
        best_key = (-math.inf, -math.inf)
        for source in self.sources:
            seen = self._seen[source.name]
            current = source.latest(now_s)
            if current is not None and current is not seen.sample:
                seen.sample = current
                if deflection(current) > self.activity_threshold or current.resume_autonomy:
                    seen.active_s = current.stamp_s
            if current is None:
                continue
            key = (seen.active_s, current.stamp_s)
            if key > best_key:
                best, best_key = current, key
        self.owner = None if best is None else best.source
        return best


def check_pilot_source(
    source: PilotSource,
    drive: Callable[[float, float, float, float, bool, float], None],
    now_s: Callable[[], float],
) -> None:
    """Conformance check of the port, through the source's real input path.

    ``drive(forward, right, up, yaw, resume, t)`` puts a stick position on the device or
    message stream at time ``t``; ``now_s()`` is the source's clock. Raises
    ``AssertionError`` with what is wrong.
    """
    for stick in (
        (0.8, 0.0, 0.0, 0.0),
        (0.0, -0.8, 0.0, 0.0),
        (0.0, 0.0, 0.8, 0.0),
        (0.0, 0.0, 0.0, -0.8),
    ):
        t = now_s()
        drive(*stick, False, t)
        got = source.latest(now_s())
        assert got is not None, f"{source.name}: no sample right after a deflection"
        assert got.source == source.name, f"{source.name}: sample says source {got.source!r}"
        values = (got.forward, got.right, got.up, got.yaw)
        assert all(math.isfinite(v) and -1.0 <= v <= 1.0 for v in values), values
        for want, have in zip(stick, values, strict=True):
            assert (want == 0.0 and abs(have) < 0.05) or (want * have > 0.0), (stick, values)
        assert got.stamp_s <= now_s() + 1e-9, "a sample from the future"
        assert not got.resume_autonomy
    drive(0.0, 0.0, 0.0, 0.0, True, now_s())
    got = source.latest(now_s())
    assert got is not None and got.resume_autonomy, f"{source.name}: resume button lost"
    assert deflection(got) < 0.05, f"{source.name}: centred sticks read {got}"
