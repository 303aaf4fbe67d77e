"""The daemon's clock: the vehicle's time when known, and frame times mapped into it."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest

from gcs.daemon.clock import ScaledClock, captured_at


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


@pytest.mark.parametrize(
    ("arrival", "mapped", "delay", "expected"),
    [
        (10.05, 10.0, 0.0, 10.0),  # the SITL's stamp, 50 ms before the frame arrived
        (10.05, 10.2, 0.2, 10.0),  # over a 200 ms link: the stamp's telemetry came 0.2 s on
        (10.05, 10.25, 0.2, 10.05),  # the frame's moment after its arrival: the arrival
        (10.05, 10.09, 0.0, 10.05),  # within the tolerance (a delay measured short)
        (10.05, 10.2, 0.0, 10.05),  # the delay unknown: a stamp after the arrival is not used
        (10.05, 500.0, 0.2, 10.05),  # another clock's stamp: the arrival
        (10.05, 7.0, 0.2, 10.05),  # more than 2 s before its arrival: not this frame's
        (10.05, None, 0.2, 10.05),  # no telemetry yet
        (10.05, 10.2, math.nan, 10.05),  # no delay measured: as none
    ],
)
def test_a_frame_is_stamped_with_its_moment_less_the_links_delay(
    arrival: float, mapped: float | None, delay: float, expected: float
) -> None:
    assert captured_at(arrival, mapped, delay) == pytest.approx(expected)


def test_frames_over_a_delayed_link_keep_their_cameras_spacing() -> None:
    """30 fps frames arriving with a jittering latency (20-120 ms) over a 200 ms link: the
    stamps are the capture times, 1/30 s apart, not the arrivals."""
    rng = np.random.default_rng(3)
    capture = np.arange(60) / 30.0
    arrival = capture + rng.uniform(0.02, 0.12, capture.size)
    stamps = [captured_at(a, c + 0.2, 0.2) for a, c in zip(arrival, capture, strict=True)]
    assert np.allclose(np.diff(stamps), 1 / 30.0)
