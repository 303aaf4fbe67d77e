"""The daemon's own failsafes, as a pure state machine (gcs.daemon.watchdog)."""

from __future__ import annotations

import math
from dataclasses import replace

from control.signals import Setpoint, Telemetry, VehicleRequest
from gcs.config import EnvelopeSection, FailsafeSection
from gcs.daemon.watchdog import Failsafe, Watchdog

_NAN = float("nan")


def _tel(**kw: object) -> Telemetry:
    base = Telemetry(
        stamp_s=0.0, altitude_m=1.5, north_m=0.0, east_m=0.0, yaw_rad=0.0,
        v_forward_m_s=0.0, v_right_m_s=0.0, v_down_m_s=0.0, armed=True, in_air=True,
        battery_fraction=0.9,
    )  # fmt: skip
    return replace(base, **kw)  # type: ignore[arg-type]


def _dog() -> Watchdog:
    return Watchdog(FailsafeSection(), EnvelopeSection())


def test_fresh_frames_leave_the_decision_alone() -> None:
    v = _dog().assess(10.0, 9.95, _tel(), airborne=True, camera_needed=True)
    assert not v.overrides and not v.active


def test_no_frame_zero_velocity_then_climb_and_hold_once() -> None:
    dog = _dog()
    v = dog.assess(10.0, 9.4, _tel(), airborne=True, camera_needed=True)
    assert v.started == (Failsafe.NO_FRAME_STOP,)
    assert v.setpoint == Setpoint() and v.request is None
    v = dog.assess(11.6, 9.4, _tel(altitude_m=1.5), airborne=True, camera_needed=True)
    assert Failsafe.NO_FRAME_CLIMB in v.started and Failsafe.NO_FRAME_STOP in v.ended
    assert v.setpoint is not None and v.setpoint.down_m_s < 0  # climbing
    v = dog.assess(14.0, 9.4, _tel(altitude_m=3.0), airborne=True, camera_needed=True)
    assert v.request == VehicleRequest.HOLD and v.setpoint == Setpoint()
    v = dog.assess(14.1, 9.4, _tel(altitude_m=3.0), airborne=True, camera_needed=True)
    assert v.request is None  # the hold is asked for once
    v = dog.assess(14.2, 14.15, _tel(altitude_m=3.0), airborne=True, camera_needed=True)
    assert Failsafe.NO_FRAME_CLIMB in v.ended and not v.overrides


def test_no_frame_failsafe_not_in_manual_or_on_the_ground() -> None:
    dog = _dog()
    assert not dog.assess(10.0, 5.0, _tel(), airborne=True, camera_needed=False).active
    assert not dog.assess(10.0, 5.0, _tel(), airborne=False, camera_needed=True).active


def test_link_loss_zeroes_the_velocity_and_never_asks_for_anything() -> None:
    dog = _dog()
    v = dog.assess(10.0, 9.9, _tel(link_ok=False), airborne=True, camera_needed=True)
    assert v.setpoint == Setpoint() and v.request is None and Failsafe.LINK_LOST in v.started
    v = dog.assess(11.0, 10.9, _tel(link_ok=True), airborne=True, camera_needed=True)
    assert not v.overrides and Failsafe.LINK_LOST in v.ended


def test_geofence_and_ceiling_hold_and_low_battery_lands_and_latches() -> None:
    dog = _dog()
    v = dog.assess(1.0, 1.0, _tel(north_m=100.0), airborne=True, camera_needed=True)
    assert v.request == VehicleRequest.HOLD and Failsafe.GEOFENCE in v.active
    v = _dog().assess(1.0, 1.0, _tel(altitude_m=50.0), airborne=True, camera_needed=True)
    assert v.request == VehicleRequest.HOLD and Failsafe.ALTITUDE in v.active
    dog = _dog()
    v = dog.assess(1.0, 1.0, _tel(battery_fraction=0.1), airborne=True, camera_needed=True)
    assert v.request == VehicleRequest.LAND
    v = dog.assess(2.0, 2.0, _tel(battery_fraction=0.5), airborne=True, camera_needed=True)
    assert Failsafe.LOW_BATTERY in v.active and v.request is None  # latched, asked once


def test_unknown_telemetry_triggers_nothing_but_link_state() -> None:
    t = _tel(altitude_m=_NAN, north_m=_NAN, east_m=_NAN, battery_fraction=_NAN)
    v = _dog().assess(1.0, 1.0, t, airborne=True, camera_needed=True)
    assert not v.active and math.isnan(t.altitude_m)


def test_airborne_with_no_frame_ever_is_the_oldest_frame_there_is() -> None:
    """A dead camera must not let a vehicle search forever: no frame at all while airborne
    is no frame for longer than any bound (the daemon also refuses to take off blind)."""
    dog = _dog()
    v = dog.assess(3.0, None, _tel(altitude_m=1.5), airborne=True, camera_needed=True)
    assert Failsafe.NO_FRAME_CLIMB in v.started and v.setpoint is not None
    on_ground = _dog().assess(3.0, None, _tel(in_air=False), airborne=False, camera_needed=True)
    assert not on_ground.active
    manual = _dog().assess(3.0, None, _tel(), airborne=True, camera_needed=False)
    assert not manual.active
