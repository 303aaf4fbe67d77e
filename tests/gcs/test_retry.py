"""The shells' timing helpers: the reconnect backoff and a periodic loop's pace."""

from __future__ import annotations

import random

import pytest
from hypothesis import given
from hypothesis import strategies as st

from gcs.retry import Backoff, Pace, RateCap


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


@given(
    st.floats(1.0, 60.0),
    st.lists(st.floats(0.0, 0.5), min_size=1, max_size=300),
)
def test_a_rate_cap_never_lets_more_through_than_its_rate_and_burst(
    rate: float, gaps: list[float]
) -> None:
    cap = RateCap(rate, 0.0, burst=2.0)
    now, passed = 0.0, 0
    for gap in gaps:
        now += gap
        passed += cap.allow(now)
        assert passed <= 2.0 + rate * now + 1e-9


@given(st.integers(0, 2**32), st.floats(5.0, 60.0))
def test_events_at_the_rate_but_uneven_all_pass(seed: int, rate: float) -> None:
    """A camera at (just under) the cap's rate whose frames come early or late by up to
    half a period: every frame passes (sampling at the rate would drop some)."""
    rng = random.Random(seed)
    period = 1.0 / (0.99 * rate)
    cap = RateCap(rate, 0.0)
    times = sorted(k * period + rng.uniform(-0.5, 0.5) * period for k in range(1, 200))
    assert all(cap.allow(t) for t in times)


def test_a_rate_cap_halves_a_source_twice_its_rate() -> None:
    cap = RateCap(10.0, 0.0)
    passed = sum(cap.allow(k / 20.0) for k in range(1, 401))  # 20 s of a 20 Hz source
    assert 200 <= passed <= 202


@pytest.mark.parametrize(("rate", "burst"), [(0.0, 2.0), (10.0, 0.5)])
def test_a_rate_cap_needs_a_positive_rate_and_a_burst_of_one(rate: float, burst: float) -> None:
    with pytest.raises(ValueError, match="rate cap"):
        RateCap(rate, 0.0, burst)


def test_a_rate_caps_wait_is_until_its_next_token() -> None:
    cap = RateCap(10.0, 0.0, burst=1.0)
    assert cap.wait_s(0.0) == 0.0 and cap.allow(0.0)
    assert cap.wait_s(0.04) == pytest.approx(0.06)
    assert not cap.allow(0.04) and cap.allow(0.1)
