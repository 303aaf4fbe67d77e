"""MANUAL_CONTROL in the position-hold manual modes; LANDING_TARGET is recorded."""

from __future__ import annotations

import math

import pytest
from autopilot_harness import Gcs, manual_control

from sim.autopilot import mav
from sim.autopilot.firmware import Personality

POSITION_HOLD = {"px4": "POSCTL", "ardupilot": "LOITER"}


def hovering_in_position_hold(personality: Personality) -> Gcs:
    gcs = Gcs(personality)
    gcs.take_off(1.5)
    assert gcs.set_mode(POSITION_HOLD[personality]).result == mav.MAV_RESULT_ACCEPTED
    gcs.run(2.0)
    return gcs


def test_sticks_fly_and_centred_sticks_hold(personality: Personality) -> None:
    gcs = hovering_in_position_hold(personality)
    north0 = gcs.ap.state.north_m
    gcs.stream, gcs.stream_hz = manual_control(x=150), 25.0  # 15 % forward
    gcs.run(3.0)
    full = 10.0 if personality == "px4" else 12.5  # MPC_VEL_MANUAL, LOIT_SPEED
    assert gcs.ap.state.v_north_m_s == pytest.approx(0.15 * full, abs=0.15)
    assert gcs.height_m == pytest.approx(1.5, abs=0.05)  # centred throttle holds altitude
    gcs.stream = manual_control()  # centred
    gcs.run(6.0)
    stopped_at = gcs.ap.state.north_m
    assert gcs.ap.state.horizontal_speed_m_s < 0.03
    gcs.run(3.0)
    assert gcs.ap.state.north_m == pytest.approx(stopped_at, abs=0.03)  # holds position
    assert stopped_at - north0 > 3.0
    assert gcs.height_m == pytest.approx(1.5, abs=0.05)


def test_throttle_climbs_and_yaw_stick_turns(personality: Personality) -> None:
    gcs = hovering_in_position_hold(personality)
    yaw0 = gcs.ap.state.yaw_rad
    gcs.stream, gcs.stream_hz = manual_control(z=1000, r=200), 25.0
    gcs.run(2.0)
    assert gcs.ap.state.v_down_m_s == pytest.approx(-0.7, abs=0.05)  # the airframe's limit
    assert gcs.ap.state.yaw_rate_rad_s > 0.4
    gcs.stream = None
    gcs.run(6.0)  # silence longer than 0.5 s: sticks centred, holds
    assert abs(gcs.ap.state.v_down_m_s) < 0.03 and abs(gcs.ap.state.yaw_rate_rad_s) < 0.01
    assert math.remainder(gcs.ap.state.yaw_rad - yaw0, math.tau) > 0.5


def test_silence_counts_as_centred_after_half_a_second() -> None:
    gcs = hovering_in_position_hold("px4")
    gcs.send(manual_control(y=500))
    gcs.run(0.4)
    assert gcs.ap.command.v_right_m_s == pytest.approx(5.0)  # type: ignore[union-attr]
    gcs.run(0.2)
    assert type(gcs.ap.command).__name__ == "PositionNed"  # holding


def test_manual_control_is_ignored_outside_manual_modes(personality: Personality) -> None:
    gcs = Gcs(personality)
    gcs.take_off(1.5)  # PX4 now in AUTO.LOITER, ArduPilot in GUIDED
    north0 = gcs.ap.state.north_m
    gcs.stream, gcs.stream_hz = manual_control(x=1000), 25.0
    gcs.run(3.0)
    assert gcs.ap.state.north_m == pytest.approx(north0, abs=0.05)


def test_manual_control_for_another_system_is_ignored() -> None:
    gcs = hovering_in_position_hold("ardupilot")
    gcs.stream = mav.MAVLink_manual_control_message(
        9, 1000, 0, 500, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0
    )
    gcs.run(2.0)
    assert gcs.ap.state.horizontal_speed_m_s < 0.05


def test_throttle_takes_off_from_the_ground_in_position_hold() -> None:
    gcs = Gcs("ardupilot")
    gcs.set_mode("LOITER")
    gcs.arm()
    gcs.stream, gcs.stream_hz = manual_control(z=900), 25.0
    gcs.run(3.0)
    assert gcs.height_m > 1.0
    assert gcs.last("EXTENDED_SYS_STATE").landed_state == mav.MAV_LANDED_STATE_IN_AIR


def test_landing_target_is_recorded_for_precision_landing() -> None:
    gcs = Gcs("px4")
    gcs.run(1.0)
    msg = mav.MAVLink_landing_target_message(
        0, 0, mav.MAV_FRAME_LOCAL_NED, 0.01, -0.02, 1.5, 0.1, 0.1, 0.3, -0.2, -1.4,
        [1.0, 0.0, 0.0, 0.0], mav.LANDING_TARGET_TYPE_VISION_FIDUCIAL, 1,
    )  # fmt: skip
    gcs.exchange(msg)
    target = gcs.ap.truth().landing_target
    assert target is not None
    assert target.position == pytest.approx((0.3, -0.2, -1.4))
    assert target.time_s == pytest.approx(gcs.t)
    assert target.is_fresh(gcs.t + 1.9) and not target.is_fresh(gcs.t + 2.1)
    bad = mav.MAVLink_landing_target_message(
        0, 0, 1, math.nan, 0, 1, 0, 0, 0, 0, 0, [1.0, 0, 0, 0], 0, 0
    )
    gcs.exchange(bad)
    assert gcs.ap.truth().landing_target == target  # a NaN target is not recorded
