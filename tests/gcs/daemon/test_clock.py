"""The daemon's clock: the vehicle's time when known, and frame times mapped into it."""

from __future__ import annotations

import math
import time

import pytest

from gcs.daemon.clock import ScaledClock


def test_a_vehicle_stamp_maps_to_the_clock_reading_it_had_then() -> None:
    received = time.monotonic()
    clock = ScaledClock(2.0, source=lambda: (100.0, received, math.nan))  # vehicle time 100 s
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


def test_while_the_vehicle_is_silent_the_clock_keeps_its_measured_pace() -> None:
    """A SITL asked for speed 2 that runs at 1.5 on a loaded machine: during an outage the
    clock goes on at 1.5, so the frames it stamps on its own clock stay in step with it."""
    heard = time.monotonic() - 1.0  # the last telemetry, a wall second ago
    measured = ScaledClock(2.0, source=lambda: (50.0, heard, 1.5))
    nominal = ScaledClock(2.0, source=lambda: (50.0, heard, math.nan))
    m0, n0 = measured.now_s(), nominal.now_s()
    time.sleep(0.2)
    assert measured.now_s() - m0 == pytest.approx(0.3, abs=0.05)  # 0.2 wall s x 1.5
    assert nominal.now_s() - n0 == pytest.approx(0.4, abs=0.05)  # x 2 until measured
    frame = measured.from_vehicle(50.0 + 1.5 * (time.monotonic() - heard))  # stamped now
    assert frame is not None and frame == pytest.approx(measured.now_s(), abs=0.05)
