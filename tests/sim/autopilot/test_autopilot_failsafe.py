"""Setpoint loss: each personality does what its firmware does, on time, and says so."""

from __future__ import annotations

import pytest
from autopilot_harness import Gcs, position_ned, velocity_ned

from sim.autopilot import AutopilotConfig, Message, mav


def first_time(gcs: Gcs, predicate: object, since: float) -> float:
    for t, m in gcs.received:
        if t >= since and predicate(m):  # type: ignore[operator]
            return t
    raise AssertionError("never happened")


def statustext(words: str) -> object:
    return lambda m: m.get_type() == "STATUSTEXT" and words.lower() in str(m.text).lower()


def test_px4_offboard_loss_holds_after_1_s_then_lands() -> None:
    gcs = Gcs("px4")
    gcs.take_off(1.5)
    gcs.start_external()
    gcs.stream = velocity_ned(1.0)
    gcs.run(2.0)
    last_setpoint = gcs.t - gcs.t % 0.05  # the 20 Hz stream's last send
    gcs.stream = None
    gcs.run(2.0)

    hold_at = first_time(gcs, statustext("offboard lost"), last_setpoint)
    assert hold_at - last_setpoint == pytest.approx(1.0, abs=0.06)  # COM_OF_LOSS_T
    assert gcs.ap.mode == "AUTO.LOITER"
    hb = gcs.heartbeat()
    assert hb.custom_mode == (4 << 16) | (3 << 24)
    assert hb.system_status == mav.MAV_STATE_CRITICAL
    gcs.run(2.0)
    assert gcs.ap.state.horizontal_speed_m_s < 0.15  # stopped and holding
    assert gcs.height_m == pytest.approx(1.5, abs=0.15)

    gcs.run(30.0, until=lambda g: not g.ap.armed)
    land_at = first_time(gcs, statustext("failsafe: landing"), hold_at)
    assert land_at - hold_at == pytest.approx(5.0, abs=0.03)  # COM_FAIL_ACT_T
    landing_heartbeat = first_time(
        gcs, lambda m: m.get_type() == "HEARTBEAT" and m.custom_mode == (4 << 16) | (6 << 24),
        hold_at,
    )  # fmt: skip
    assert landing_heartbeat - land_at <= 1.0
    assert gcs.ap.state.on_ground and not gcs.ap.armed
    kinds = [(e.kind, e.text) for e in gcs.ap.events if e.kind == "failsafe"]
    assert kinds == [
        ("failsafe", "Offboard lost: failsafe hold"),
        ("failsafe", "offboard loss action: AUTO.LAND"),
    ]
    times = [e.time_s for e in gcs.ap.events if e.kind == "failsafe"]
    assert times == pytest.approx([hold_at, land_at], abs=0.021)


def test_px4_taking_over_during_the_hold_cancels_the_landing() -> None:
    gcs = Gcs("px4")
    gcs.take_off(1.5)
    gcs.start_external()
    gcs.stream = None
    gcs.run(2.5)
    assert gcs.ap.mode == "AUTO.LOITER"
    gcs.stream = velocity_ned(0.0)
    gcs.run(1.2)
    assert gcs.ap.mode == "AUTO.LOITER"  # the failsafe stays latched ...
    assert gcs.set_mode("OFFBOARD").result == mav.MAV_RESULT_ACCEPTED  # ... until re-engaged
    gcs.run(10.0)
    assert gcs.ap.mode == "OFFBOARD" and gcs.ap.armed
    assert gcs.heartbeat().system_status == mav.MAV_STATE_ACTIVE


def test_px4_loss_action_follows_com_obl_rc_act() -> None:
    gcs = Gcs("px4")
    gcs.set_param("COM_OBL_RC_ACT", 5, mav.MAV_PARAM_TYPE_INT32)  # hold
    gcs.set_param("COM_FAIL_ACT_T", 1.0)
    gcs.take_off(1.5)
    gcs.start_external()
    gcs.stream = None
    gcs.run(10.0)
    assert gcs.ap.mode == "AUTO.LOITER" and gcs.ap.armed
    assert gcs.height_m == pytest.approx(1.5, abs=0.15)


def test_px4_loss_timeout_follows_com_of_loss_t() -> None:
    gcs = Gcs("px4")
    gcs.set_param("COM_OF_LOSS_T", 2.5)
    gcs.take_off(1.5)
    gcs.start_external()
    gcs.stream = None
    stop = gcs.t
    gcs.run(5.0, until=lambda g: g.ap.mode != "OFFBOARD")
    assert gcs.t - stop == pytest.approx(2.5, abs=0.1)


def test_ardupilot_guided_velocity_stops_after_3_s_and_stays_guided() -> None:
    gcs = Gcs("ardupilot")
    gcs.take_off(1.5)
    gcs.start_external()
    gcs.stream = velocity_ned(1.0)
    gcs.run(2.0)
    last_setpoint = gcs.t - gcs.t % 0.05
    gcs.stream = None
    gcs.run(2.5)
    assert gcs.ap.state.v_north_m_s == pytest.approx(1.0, abs=0.05)  # still flying it
    gcs.run(3.0)
    stop_at = first_time(gcs, statustext("guided velocity timeout"), last_setpoint)
    assert stop_at - last_setpoint == pytest.approx(3.0, abs=0.06)  # GUID_TIMEOUT
    gcs.run(4.0)
    assert gcs.ap.mode == "GUIDED" and gcs.ap.armed
    assert gcs.heartbeat().custom_mode == mav.COPTER_MODE_GUIDED
    assert gcs.ap.state.horizontal_speed_m_s < 0.05
    assert gcs.height_m == pytest.approx(1.5, abs=0.2)
    assert [e.text for e in gcs.ap.events if e.kind == "failsafe"] == [
        "Guided velocity timeout: stopping"
    ]
    gcs.stream = velocity_ned(0.0, 0.5)  # a new target resumes at once
    gcs.run(3.0)
    assert gcs.ap.state.v_east_m_s == pytest.approx(0.5, abs=0.05)


def test_ardupilot_position_targets_never_time_out() -> None:
    gcs = Gcs("ardupilot")
    gcs.take_off(1.5)
    gcs.start_external()
    gcs.stream = None
    gcs.send(position_ned(3.0, 0.0, -1.5))
    gcs.run(12.0)
    assert gcs.ap.state.north_m == pytest.approx(3.0, abs=0.05)
    assert not [e for e in gcs.ap.events if e.kind == "failsafe"]


def test_ardupilot_guid_timeout_parameter() -> None:
    gcs = Gcs("ardupilot")
    gcs.set_param("GUID_TIMEOUT", 1.0)
    gcs.take_off(1.5)
    gcs.start_external()
    gcs.stream = velocity_ned(0.5)
    gcs.run(1.0)
    gcs.stream = None
    stop = gcs.t
    gcs.run(3.0, until=lambda g: g.ap.flight.setpoint is None)
    assert gcs.t - stop == pytest.approx(1.0, abs=0.1)


def test_px4_a_refused_offboard_request_does_not_cancel_the_failsafe() -> None:
    gcs = Gcs("px4")
    gcs.take_off(1.5)
    gcs.start_external()
    gcs.stream = None
    gcs.run(2.0)
    assert gcs.ap.truth().failsafe == "offboard_loss"
    assert gcs.set_mode("OFFBOARD").result == mav.MAV_RESULT_TEMPORARILY_REJECTED
    gcs.run(5.0)
    assert gcs.ap.mode == "AUTO.LAND"


def _gcs_heartbeat() -> Message:
    return mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 4, 3)


def _with_gcs_failsafe(enable: int, mygcs: int = 255) -> Gcs:
    overrides = (("FS_GCS_ENABLE", float(enable)), ("SYSID_MYGCS", float(mygcs)))
    gcs = Gcs("ardupilot", AutopilotConfig(param_overrides=overrides))
    gcs.take_off(1.5)
    gcs.start_external()
    gcs.stream = _gcs_heartbeat()  # the ground station's heartbeat, while it lives
    gcs.stream_hz = 1.0
    gcs.run(3.0)
    return gcs


def test_ardupilot_gcs_failsafe_lands_after_fs_gcs_timeout_without_the_heartbeat() -> None:
    gcs = _with_gcs_failsafe(5)
    assert gcs.ap.mode == "GUIDED"
    last = gcs.ap.flight.gcs_heartbeat_s
    assert last is not None
    gcs.stream = None  # the daemon dies
    gcs.run(7.0)
    at = first_time(gcs, statustext("GCS Failsafe"), last)
    assert at - last == pytest.approx(5.0, abs=0.1)  # FS_GCS_TIMEOUT
    assert gcs.ap.mode == "LAND"
    gcs.run(30.0, until=lambda g: not g.ap.armed)
    assert gcs.ap.state.on_ground and not gcs.ap.armed


def test_ardupilot_gcs_failsafe_is_off_by_default_and_watches_only_sysid_mygcs() -> None:
    off = _with_gcs_failsafe(0)
    off.stream = None
    off.run(8.0)
    assert off.ap.mode == "GUIDED" and off.ap.armed  # as the firmware: off unless enabled
    other = _with_gcs_failsafe(1, mygcs=42)  # our heartbeat (system 255) is not the one watched
    other.stream = None
    other.run(8.0)
    assert other.ap.mode == "GUIDED"
    rtl = _with_gcs_failsafe(1)
    rtl.stream = None
    rtl.run(7.0)
    assert rtl.ap.mode == "RTL"
