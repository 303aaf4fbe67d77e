"""Tests for control.arbiter: the envelope, takeover, resume and the deadman."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from control.arbiter import Arbiter, ArbiterConfig, EnvelopeConfig, clamp_setpoint
from control.signals import Authority, Mode, PilotInput, Setpoint, Telemetry

ENV = EnvelopeConfig()
any_float = st.floats(allow_nan=True, allow_infinity=True)


def tel(alt: float = 1.0, n: float = 0.0, e: float = 0.0, yaw: float = 0.0) -> Telemetry:
    return Telemetry(0.0, alt, n, e, yaw, 0.0, 0.0, 0.0, True, True)


def pilot(fwd: float = 0.0, stamp: float = 0.0, resume: bool = False) -> PilotInput:
    return PilotInput(fwd, 0.0, 0.0, 0.0, stamp, "test", resume)


def inside(env: EnvelopeConfig, sp: Setpoint, t: Telemetry) -> None:
    vals = (sp.forward_m_s, sp.right_m_s, sp.down_m_s, sp.yaw_rate_rad_s)
    assert all(math.isfinite(x) for x in vals)
    assert math.hypot(sp.forward_m_s, sp.right_m_s) <= env.max_horizontal_m_s + 1e-9
    assert -env.max_climb_m_s - 1e-12 <= sp.down_m_s <= env.max_descent_m_s + 1e-12
    assert abs(sp.yaw_rate_rad_s) <= env.max_yaw_rate_rad_s + 1e-12
    if not math.isfinite(t.altitude_m):
        assert sp.down_m_s == 0.0
    elif t.altitude_m <= env.altitude_floor_m:
        assert sp.down_m_s <= 0.0
    elif t.altitude_m >= env.altitude_ceiling_m:
        assert sp.down_m_s >= 0.0
    known = all(math.isfinite(x) for x in (t.north_m, t.east_m, t.yaw_rad))
    if known and math.isfinite(math.hypot(t.north_m, t.east_m)):
        dist = math.hypot(t.north_m, t.east_m)
        if dist >= env.geofence_radius_m:
            c, s = math.cos(t.yaw_rad), math.sin(t.yaw_rad)
            vn = c * sp.forward_m_s - s * sp.right_m_s
            ve = s * sp.forward_m_s + c * sp.right_m_s
            assert (vn * t.north_m + ve * t.east_m) / dist < 0.0  # heading back in
    else:
        assert math.hypot(sp.forward_m_s, sp.right_m_s) <= env.unknown_position_max_m_s + 1e-9


@given(any_float, any_float, any_float, any_float, any_float, any_float, any_float, any_float)
def test_every_clamped_setpoint_is_inside_the_envelope(
    f: float, r: float, d: float, y: float, alt: float, n: float, e: float, yaw: float
) -> None:
    t = tel(alt, n, e, yaw)
    sp, _ = clamp_setpoint(ENV, Setpoint(f, r, d, y), t)
    inside(ENV, sp, t)


def test_envelope_reasons() -> None:
    sp, why = clamp_setpoint(ENV, Setpoint(3.0, 0.0, 0.0, 0.0), tel())
    assert sp.forward_m_s == pytest.approx(1.5) and any("horizontal" in w for w in why)
    sp, why = clamp_setpoint(ENV, Setpoint(0.0, 0.0, 0.4, 0.0), tel(alt=0.1))
    assert sp.down_m_s == 0.0 and any("vertical" in w for w in why)
    sp, why = clamp_setpoint(ENV, Setpoint(1.0, 0.0, 0.0, 0.0), tel(n=20.0))
    assert sp.forward_m_s < 0.0 and any("geofence" in w for w in why)
    sp, why = clamp_setpoint(ENV, Setpoint(math.nan, 0.0, 0.0, 0.0), tel())
    assert sp.forward_m_s == 0.0 and any("non-finite" in w for w in why)


def test_envelope_validation() -> None:
    with pytest.raises(ValueError, match="altitude_floor_m < altitude_ceiling_m"):
        EnvelopeConfig(altitude_floor_m=6.0)
    with pytest.raises(ValueError, match="max_climb_m_s"):
        EnvelopeConfig(max_climb_m_s=0.0)


def test_takeover_is_immediate_and_sticky() -> None:
    arb = Arbiter(ArbiterConfig())
    assert arb.update(pilot(0.1, 0.0), 0.0) == ()  # below the threshold
    assert arb.authority == Authority.AUTONOMY
    events = arb.update(pilot(0.5, 0.1), 0.1)
    assert arb.authority == Authority.PILOT and arb.mode == Mode.ASSISTIVE  # type: ignore[comparison-overlap]
    assert any("autonomy->pilot" in e for e in events)
    arb.update(pilot(0.0, 0.2), 0.2)  # sticks released: still the pilot's
    assert arb.authority == Authority.PILOT
    events = arb.update(pilot(0.0, 0.3, resume=True), 0.3)
    assert arb.authority == Authority.AUTONOMY and arb.mode == Mode.AUTONOMOUS
    assert any("resume button" in e for e in events)


def test_deflection_wins_over_the_resume_button() -> None:
    arb = Arbiter(ArbiterConfig())
    arb.update(pilot(0.5, 0.0), 0.0)
    arb.update(pilot(0.5, 0.1, resume=True), 0.1)
    assert arb.authority == Authority.PILOT


def test_stale_samples_neither_take_over_nor_feed_the_deadman() -> None:
    arb = Arbiter(ArbiterConfig())
    assert arb.update(pilot(1.0, 0.0), 5.0) == ()
    assert arb.authority == Authority.AUTONOMY


def test_deadman_hovers_after_half_a_second() -> None:
    arb = Arbiter(ArbiterConfig())
    arb.set_mode(Mode.MANUAL, 0.0)
    arb.update(pilot(0.5, 0.0), 0.0)
    assert arb.pilot_command(0.4) is not None
    assert arb.pilot_command(0.51) is None and arb.deadman_fired(0.51)
    arb.update(pilot(0.5, 0.6), 0.6)
    assert arb.pilot_command(0.6) is not None


@given(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1))
def test_any_deflection_above_threshold_takes_authority(
    f: float, r: float, u: float, y: float
) -> None:
    arb = Arbiter(ArbiterConfig())
    arb.update(PilotInput(f, r, u, y, 1.0), 1.0)
    big = max(abs(f), abs(r), abs(u), abs(y)) > 0.15
    assert (arb.authority == Authority.PILOT) == big
