"""``OffsetRate``: how wrong the autopilot's velocity estimate is over the pad, from how
the downward camera's pad offset changes between frames."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from control.guidance import body_from_local
from control.history import OffsetRate

pytestmark = pytest.mark.quick


def _fly(
    rate: OffsetRate,
    vn: float,
    ve: float,
    yaw0: float,
    yaw_rate: float,
    seconds: float,
    told_error_ne: tuple[float, float] = (0.0, 0.0),
) -> float:
    """Frames at 30 Hz of a vehicle flying (vn, ve) over a pad at the origin, turning,
    whose autopilot reports its velocity off by ``told_error_ne`` (north, east)."""
    t = 0.0
    for i in range(round(seconds * 30)):
        t = i / 30.0
        north, east, yaw = 1.0 + vn * t, -0.5 + ve * t, yaw0 + yaw_rate * t
        f, r = body_from_local(-north, -east, yaw)  # the pad from the vehicle, body axes
        told = body_from_local(vn + told_error_ne[0], ve + told_error_ne[1], yaw)
        rate.update(f, r, yaw, t, told)
    return yaw0 + yaw_rate * t


@given(
    vn=st.floats(-1.0, 1.0),
    ve=st.floats(-1.0, 1.0),
    yaw0=st.floats(-math.pi, math.pi),
    yaw_rate=st.floats(-0.5, 0.5),
    en=st.floats(-0.4, 0.4),
    ee=st.floats(-0.4, 0.4),
)
def test_the_camera_finds_the_estimates_error_in_a_steady_flight(
    vn: float, ve: float, yaw0: float, yaw_rate: float, en: float, ee: float
) -> None:
    rate = OffsetRate()
    yaw = _fly(rate, vn, ve, yaw0, yaw_rate, 4.0, (en, ee))
    fix = rate.correction(4.0)
    assert fix is not None
    assert fix == pytest.approx(body_from_local(-en, -ee, yaw), abs=0.03)  # undoes it


def test_a_good_estimate_needs_no_correction_even_while_the_camera_lags() -> None:
    rate = OffsetRate()
    for i in range(60):  # accelerating at 0.5 m/s2: the smoothed camera lags behind
        t = i / 30.0
        f = 2.0 - 0.25 * t * t
        rate.update(f, 0.0, 0.0, t, (0.5 * t, 0.0))
    fix = rate.correction(2.0)
    assert fix is not None
    # the smoothed camera velocity is late (0.1 m/s behind at 1.0 m/s), but so is the
    # estimate smoothed alike: no correction comes of the lag
    assert math.hypot(*fix) < 0.02


def test_noise_is_smoothed_and_a_still_vehicle_needs_little_correction() -> None:
    rate = OffsetRate()
    jitter = [0.005, -0.004, 0.003, -0.005, 0.004, -0.003]  # 5 mm of detector noise
    for i in range(90):
        rate.update(0.2 + jitter[i % 6], -0.1 - jitter[(i + 2) % 6], 0.3, i / 30.0)
    fix = rate.correction(3.0)
    assert fix is not None and math.hypot(*fix) < 0.05  # frame to frame: up to 0.27 m/s


def test_nothing_before_two_frames_after_a_gap_or_once_stale() -> None:
    rate = OffsetRate(tau_s=0.25, max_gap_s=0.3, shrink=0.0)
    assert rate.correction(0.0) is None
    rate.update(0.5, 0.0, 0.0, 0.0)
    assert rate.correction(0.0) is None  # one frame: no rate yet
    rate.update(0.49, 0.0, 0.0, 0.1)
    assert rate.correction(0.1) == pytest.approx((0.1, 0.0))
    assert rate.correction(0.1) == pytest.approx((0.1, 0.0))  # told 0, seen 0.1
    assert rate.correction(0.1 + 0.61) is None  # the newest frame too old
    rate.update(0.0, 0.0, 0.0, 1.0)  # 0.9 s later: no rate across the gap
    assert rate.correction(1.0) is None
    rate.update(0.01, 0.0, 0.0, 1.1)
    assert rate.correction(1.1) == pytest.approx((-0.1, 0.0))
    rate.update(math.nan, 0.0, 0.0, 1.2)  # a broken offset is ignored
    assert rate.correction(1.2) == pytest.approx((-0.1, 0.0))


def test_a_jump_of_the_offset_is_no_velocity() -> None:
    rate = OffsetRate(shrink=0.0)
    rate.update(0.10, 0.0, 0.0, 0.0)
    rate.update(0.099, 0.0, 0.0, 1 / 30)
    rate.update(0.45, 0.0, 0.0, 2 / 30)  # 0.35 m in a frame: another fiducial, not flight
    fix = rate.correction(2 / 30)  # told nothing: the correction is the camera's velocity
    assert fix is not None and fix == pytest.approx((0.03, 0.0), abs=1e-6)


def test_a_correction_is_held_only_as_long_as_asked() -> None:
    rate = OffsetRate(max_gap_s=0.3, shrink=0.0)
    assert rate.held(0.0, 1.5) is None
    rate.update(0.5, 0.0, 0.0, 0.0)
    rate.update(0.49, 0.0, 0.0, 0.1)
    assert rate.correction(0.8) is None  # past correction's own freshness (0.6 s)
    assert rate.held(0.8, 1.5) == pytest.approx((0.1, 0.0))
    assert rate.held(1.7, 1.5) is None and rate.held(0.8, math.nan) is None


def test_bad_settings_are_refused() -> None:
    with pytest.raises(ValueError):
        OffsetRate(tau_s=0.0)
    with pytest.raises(ValueError):
        OffsetRate(shrink=-1.0)
    with pytest.raises(ValueError):
        OffsetRate(noise_tau_s=0.0)
    with pytest.raises(ValueError):
        OffsetRate(prior_spread_m_s=-0.1)


@pytest.mark.parametrize(("seen_m_s", "kept"), [(0.1, 0.0), (0.5, 1.0 - 0.15**2 / 0.5**2)])
def test_a_first_correction_from_one_pair_of_frames_is_judged_by_the_prior_spread(
    seen_m_s: float, kept: float
) -> None:
    """Right after a start the correction rests on one pair of frames, whose spread is
    not known yet: the prior's (0.15 m/s) stands in, so 0.1 m/s from one pair is taken for
    noise, and 0.5 m/s mostly kept."""
    rate = OffsetRate()
    rate.update(0.5, 0.0, 0.0, 0.0)
    rate.update(0.5 - seen_m_s * 0.1, 0.0, 0.0, 0.1)  # told 0: all of it is the error
    fix = rate.correction(0.1)
    assert fix is not None and fix == pytest.approx((seen_m_s * kept, 0.0), abs=1e-9)


def _hover_with_noise(rate: OffsetRate, error_f: float, seed: int) -> list[float]:
    """A still vehicle 1 cm-noisy offsets at 30 Hz for 6 s, its estimate off by
    ``error_f`` forward; the correction's forward error against the truth (-error_f) at
    every frame after the first second."""
    rng = np.random.default_rng(seed)
    misses = []
    for i in range(180):
        t = i / 30.0
        f, r = 0.2 + rng.normal(0.0, 0.01), -0.1 + rng.normal(0.0, 0.01)
        rate.update(f, r, 0.0, t, (error_f, 0.0))
        fix = rate.correction(t)
        if t >= 1.0 and fix is not None:
            misses.append(math.hypot(fix[0] + error_f, fix[1]))
    return misses


def test_a_correction_within_its_own_noise_is_shrunk_towards_none() -> None:
    """Frame-to-frame offsets 1 cm noisy differentiate into 0.6 m/s, smoothed into a
    correction that wanders by several cm/s about the true zero; shrunk by the spread
    measured, most of it goes (what an exact estimate, as the bundled SITL's, got)."""
    plain = [x for s in range(5) for x in _hover_with_noise(OffsetRate(shrink=0.0), 0.0, s)]
    shrunk = [x for s in range(5) for x in _hover_with_noise(OffsetRate(), 0.0, s)]
    assert np.median(shrunk) < 0.5 * np.median(plain)
    assert np.mean(shrunk) < 0.8 * np.mean(plain)


def test_a_correction_well_above_its_noise_is_kept() -> None:
    """An estimate 0.3 m/s off (PX4 SIH's wander) with the same noise: the shrunk
    correction finds nearly all of it (here 0.27 of the 0.3 m/s: the price of shrinking)."""
    plain = [x for s in range(5) for x in _hover_with_noise(OffsetRate(shrink=0.0), 0.3, s)]
    shrunk = [x for s in range(5) for x in _hover_with_noise(OffsetRate(), 0.3, s)]
    assert np.median(shrunk) < 0.06
    assert np.median(shrunk) < np.median(plain) + 0.03


def test_without_shrinking_the_correction_is_the_smoothed_error_itself() -> None:
    rate = OffsetRate(shrink=0.0)
    rate.update(0.5, 0.0, 0.0, 0.0)
    rate.update(0.49, 0.0, 0.0, 0.1)
    rate.update(0.47, 0.0, 0.0, 0.2)  # seen 0.1 then 0.2 m/s: smoothed, then the bias
    a, b = 0.1 / 0.25, 0.1 / 0.3
    seen = 0.1 + a * (0.2 - 0.1)
    assert rate.correction(0.2) == pytest.approx((0.1 + b * (seen - 0.1), 0.0))
    assert OffsetRate().correction(0.0) is None
