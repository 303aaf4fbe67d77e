"""The shells' timing helpers: the reconnect backoff and a periodic loop's pace."""

from __future__ import annotations

import random

import pytest
from hypothesis import given
from hypothesis import strategies as st

from gcs.retry import Backoff, Pace


@given(st.floats(0.001, 1.0), st.lists(st.floats(0.0, 1.0), min_size=1, max_size=200))
def test_a_loop_whose_work_fits_in_its_period_keeps_the_rate(
    period: float, work_fractions: list[float]
) -> None:
    """Work of up to one period per round: the waits end on the period's multiples."""
    now = 100.0
    pace = Pace(period, now)
    for k, fraction in enumerate(work_fractions, start=1):
        now += fraction * period * 0.999  # the loop's own work
        now += pace.wait_s(now)
        assert now == pytest.approx(100.0 + k * period, abs=1e-9)


def test_a_stalled_loop_counts_again_from_now_with_no_burst() -> None:
    pace = Pace(0.05, 0.0)
    assert pace.wait_s(0.01) == pytest.approx(0.04)
    assert pace.wait_s(1.0) == 0.0  # a second's stall: go at once, and once only
    assert pace.wait_s(1.0) == pytest.approx(0.05)  # then the rate again, from the stall


def test_a_little_late_is_caught_up_within_a_period() -> None:
    pace = Pace(0.1, 0.0)
    assert pace.wait_s(0.15) == 0.0  # due at 0.1: late by half a period, go now
    assert pace.wait_s(0.15) == pytest.approx(0.05)  # and the next is due at 0.2


def test_restart_counts_from_the_given_time() -> None:
    pace = Pace(0.1, 0.0)
    pace.restart(5.0)
    assert pace.wait_s(5.02) == pytest.approx(0.08)


@pytest.mark.parametrize("period", [0.0, -1.0, float("nan")])
def test_a_pace_needs_a_positive_period(period: float) -> None:
    with pytest.raises(ValueError, match="period"):
        Pace(period, 0.0)


@given(st.integers(1, 100), st.integers(0, 2**32))
def test_backoff_doubles_to_its_cap_and_jitters_in_its_upper_half(failures: int, seed: int) -> None:
    b = Backoff(0.1, 5.0)
    ceiling = min(5.0, 0.1 * 2.0 ** (failures - 1))
    assert b.delay_s(failures) == pytest.approx(ceiling)
    jittered = b.delay_s(failures, random.Random(seed))
    assert 0.5 * ceiling <= jittered <= ceiling
