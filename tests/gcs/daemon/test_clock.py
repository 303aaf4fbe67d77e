"""The daemon's clock: the vehicle's time when known, and frame times mapped into it."""

from __future__ import annotations

import time

import pytest

from gcs.daemon.clock import ScaledClock


def test_a_vehicle_stamp_maps_to_the_clock_reading_it_had_then() -> None:
    received = time.monotonic()
    clock = ScaledClock(2.0, source=lambda: (100.0, received))  # vehicle time 100 s, now
    now = clock.now_s()
    mapped = clock.from_vehicle(99.5)  # a frame the SITL stamped half a second earlier
    assert mapped is not None
    assert now - mapped == pytest.approx(0.5, abs=0.02)


def test_before_any_telemetry_no_vehicle_stamp_can_be_mapped() -> None:
    assert ScaledClock(1.0, source=lambda: None).from_vehicle(5.0) is None


def test_a_monotonic_instant_maps_back_by_the_clock_speed() -> None:
    clock = ScaledClock(3.0)
    mono = time.monotonic() - 0.1  # 0.1 wall seconds ago
    assert clock.now_s() - clock.at_monotonic(mono) == pytest.approx(0.3, abs=0.03)
