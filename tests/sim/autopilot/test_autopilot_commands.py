"""COMMAND_ACK semantics: ACCEPTED, DENIED with a STATUSTEXT reason, UNSUPPORTED."""

from __future__ import annotations

import math

import pytest
from autopilot_harness import NAN, Gcs, command_long, velocity_ned

from sim.autopilot import ArduPilot, Px4, mav
from sim.autopilot.firmware import Personality

ACCEPTED, DENIED = mav.MAV_RESULT_ACCEPTED, mav.MAV_RESULT_DENIED


def denied_with_reason(gcs: Gcs, ack: object, words: str) -> None:
    assert getattr(ack, "result", None) == DENIED
    texts = gcs.texts(m for t, m in gcs.received if t == gcs.t)
    assert any(words.lower() in text.lower() for text in texts), texts


def test_unknown_command_is_unsupported_and_changes_nothing(personality: Personality) -> None:
    gcs = Gcs(personality)
    mode = gcs.ap.mode
    ack = gcs.command(mav.MAV_CMD_DO_REPOSITION, -1, 0, 0, NAN, 47.4, 8.5, 500)
    assert ack.result == mav.MAV_RESULT_UNSUPPORTED
    assert (ack.target_system, ack.target_component) == (255, 190)
    ack = gcs.command(31337, 1, 2, 3)
    assert ack.result == mav.MAV_RESULT_UNSUPPORTED
    assert gcs.ap.mode == mode and not gcs.ap.armed


def test_command_int_is_answered_too(personality: Personality) -> None:
    gcs = Gcs(personality)
    msg = mav.MAVLink_command_int_message(
        1, 1, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT, mav.MAV_CMD_REQUEST_MESSAGE, 0, 0,
        mav.MAVLINK_MSG_ID_HOME_POSITION, 0, 0, 0, 0, 0, 0,
    )  # fmt: skip
    replies = gcs.exchange(msg)
    (ack,) = gcs.of_type("COMMAND_ACK", replies)
    assert ack.command == mav.MAV_CMD_REQUEST_MESSAGE and ack.result == ACCEPTED
    (home,) = gcs.of_type("HOME_POSITION", replies)
    assert home.latitude == round(47.397742e7)


def test_arm_twice_and_disarm_twice_are_both_accepted(personality: Personality) -> None:
    gcs = Gcs(personality)
    if personality == "ardupilot":
        gcs.set_mode("LOITER")
    assert gcs.arm().result == ACCEPTED
    assert gcs.arm().result == ACCEPTED
    assert gcs.disarm().result == ACCEPTED
    assert gcs.disarm().result == ACCEPTED
    assert not gcs.ap.armed


def test_disarm_in_flight_is_denied_unless_forced(personality: Personality) -> None:
    gcs = Gcs(personality)
    gcs.take_off(1.5)
    ack = gcs.disarm()
    denied_with_reason(gcs, ack, "flying" if personality == "ardupilot" else "not landed")
    assert gcs.ap.armed
    assert gcs.disarm(force=True).result == ACCEPTED  # the kill switch: it falls
    assert not gcs.ap.armed
    gcs.run(3.0)
    assert gcs.ap.state.on_ground
    assert gcs.ap.state.last_touchdown is not None
    assert gcs.ap.state.last_touchdown.speed_m_s > 1.0


def test_ardupilot_refuses_to_arm_in_land_and_rtl() -> None:
    gcs = Gcs("ardupilot")
    for mode in ("LAND", "RTL", "BRAKE"):
        gcs.set_mode(mode)
        denied_with_reason(gcs, gcs.arm(), "mode not armable")
        assert not gcs.ap.armed


def test_px4_refuses_to_arm_in_return_mode() -> None:
    gcs = Gcs("px4")
    gcs.set_mode("AUTO.RTL")
    denied_with_reason(gcs, gcs.arm(), "not possible in AUTO.RTL")
    assert gcs.arm(force=True).result == ACCEPTED  # forcing skips the checks


def test_ardupilot_takeoff_needs_guided_and_armed() -> None:
    gcs = Gcs("ardupilot")
    takeoff = (mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, NAN, NAN, NAN, 1.5)
    denied_with_reason(gcs, gcs.command(*takeoff), "not armed")
    gcs.arm()  # in STABILIZE
    denied_with_reason(gcs, gcs.command(*takeoff), "not possible in STABILIZE")
    gcs.set_mode("GUIDED")
    denied_with_reason(gcs, gcs.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, NAN), "alt")
    denied_with_reason(gcs, gcs.command(mav.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, -2), "alt")
    assert gcs.ap.state.on_ground
    assert gcs.command(*takeoff).result == ACCEPTED
    gcs.run(8.0)
    assert gcs.height_m == pytest.approx(1.5, abs=0.1)
    assert gcs.ap.mode == "GUIDED"
    denied_with_reason(gcs, gcs.command(*takeoff), "already flying")


def test_px4_takeoff_uses_mis_takeoff_alt_when_param7_is_nan_or_low() -> None:
    gcs = Gcs("px4")
    gcs.arm()
    ack = gcs.command(mav.MAV_CMD_NAV_TAKEOFF, NAN, NAN, NAN, NAN, NAN, NAN, NAN)
    assert ack.result == ACCEPTED
    assert any("minimum takeoff altitude: 2.50" in t for t in gcs.texts())
    assert gcs.ap.mode == "AUTO.TAKEOFF"
    gcs.run(10.0, until=lambda g: g.ap.mode == "AUTO.LOITER")
    assert gcs.height_m == pytest.approx(2.5, abs=0.1)
    gcs.run(2.0)
    assert gcs.height_m == pytest.approx(2.5, abs=0.05)  # holds there


def test_px4_takeoff_param7_is_amsl() -> None:
    gcs = Gcs("px4")
    gcs.arm()
    ack = gcs.command(mav.MAV_CMD_NAV_TAKEOFF, NAN, NAN, NAN, NAN, NAN, NAN, 488.0 + 4.0)
    assert ack.result == ACCEPTED
    gcs.run(15.0, until=lambda g: g.ap.mode == "AUTO.LOITER")
    assert gcs.height_m == pytest.approx(4.0, abs=0.1)


def test_command_int_takeoff_relative_frame(personality: Personality) -> None:
    gcs = Gcs(personality)
    if personality == "ardupilot":
        gcs.set_mode("GUIDED")
    gcs.arm()
    msg = mav.MAVLink_command_int_message(
        1, 1, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mav.MAV_CMD_NAV_TAKEOFF, 0, 0,
        0, 0, 0, NAN, 0, 0, 3.0,
    )  # fmt: skip
    (ack,) = gcs.of_type("COMMAND_ACK", gcs.exchange(msg))
    assert ack.result == ACCEPTED
    gcs.run(12.0, until=lambda g: g.ap.flight.takeoff is None and g.height_m > 1.0)
    assert gcs.height_m == pytest.approx(3.0, abs=0.1)


def test_px4_refuses_offboard_before_the_setpoint_stream() -> None:
    gcs = Gcs("px4")
    ack = gcs.set_mode("OFFBOARD")
    assert ack.result == mav.MAV_RESULT_TEMPORARILY_REJECTED
    assert any("offboard" in t.lower() for t in gcs.texts())
    gcs.stream = velocity_ned(0.0)
    gcs.run(0.4)
    assert gcs.set_mode("OFFBOARD").result == mav.MAV_RESULT_TEMPORARILY_REJECTED
    gcs.stream_hz = 1.0  # 1 Hz is no stream: there are 1 s gaps
    gcs.run(2.5)
    assert gcs.set_mode("OFFBOARD").result == mav.MAV_RESULT_TEMPORARILY_REJECTED
    gcs.stream_hz = 20.0
    gcs.run(2.0)  # (the next 1 Hz setpoint, then 1 s at 20 Hz)
    assert gcs.set_mode("OFFBOARD").result == ACCEPTED
    assert gcs.ap.mode == "OFFBOARD"
    assert gcs.set_mode("OFFBOARD").result == ACCEPTED  # a retry changes nothing


def test_px4_refuses_to_arm_in_offboard_without_the_stream() -> None:
    gcs = Gcs("px4")
    gcs.stream = velocity_ned(0.0)
    gcs.run(1.2)
    gcs.set_mode("OFFBOARD")
    gcs.stream = None
    gcs.run(1.0)
    denied_with_reason(gcs, gcs.arm(), "offboard")
    gcs.stream = velocity_ned(0.0)
    gcs.run(1.2)
    assert gcs.arm().result == ACCEPTED


def test_ardupilot_accepts_guided_without_a_stream() -> None:
    gcs = Gcs("ardupilot")
    assert gcs.set_mode("GUIDED").result == ACCEPTED


@pytest.mark.parametrize(
    ("personality", "params", "words"),
    [
        ("px4", (1, 5, 0), "not supported"),  # ACRO: a real mode the SITL lacks
        ("px4", (1, 4, 4), "not available"),  # AUTO.MISSION without a mission
        ("px4", (1, NAN, 0), "not supported"),
        ("px4", (0, 6, 0), "custom"),  # no custom-mode flag
        ("ardupilot", (1, 3, 0), "failed"),  # AUTO without a mission
        ("ardupilot", (1, 99, 0), "failed"),
        ("ardupilot", (1, -1, 0), "failed"),
        ("ardupilot", (NAN, 4, 0), "failed"),
    ],
)
def test_bad_mode_requests_are_denied(
    personality: Personality, params: tuple[float, ...], words: str
) -> None:
    gcs = Gcs(personality)
    mode = gcs.ap.mode
    denied_with_reason(gcs, gcs.command(mav.MAV_CMD_DO_SET_MODE, *params), words)
    assert gcs.ap.mode == mode


def test_mode_flags_beyond_custom_mode_are_accepted() -> None:
    """MAVSDK sends CUSTOM_MODE_ENABLED | SAFETY_ARMED while armed."""
    gcs = Gcs("ardupilot")
    gcs.set_mode("GUIDED")
    gcs.arm()
    flags = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mav.MAV_MODE_FLAG_SAFETY_ARMED
    assert gcs.command(mav.MAV_CMD_DO_SET_MODE, flags, 5).result == ACCEPTED
    assert gcs.ap.mode == "LOITER"


def test_set_mode_message_is_honoured() -> None:
    gcs = Gcs("ardupilot")
    msg = mav.MAVLink_set_mode_message(1, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4)
    (ack,) = gcs.of_type("COMMAND_ACK", gcs.exchange(msg))
    assert ack.command == mav.MAVLINK_MSG_ID_SET_MODE and ack.result == ACCEPTED
    assert gcs.ap.mode == "GUIDED"


def test_bad_arm_parameter_is_denied(personality: Personality) -> None:
    gcs = Gcs(personality)
    for value in (NAN, 2.0, math.inf):
        ack = gcs.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, value)
        denied_with_reason(gcs, ack, "param1")
    assert not gcs.ap.armed


def test_commands_for_another_system_are_ignored_and_broadcast_ones_obeyed(
    personality: Personality,
) -> None:
    """As real ArduPilot and PX4: another system's or component's command is not ours;
    one sent to system 0 (DroneKit's take-off and velocity commands) is everyone's."""
    gcs = Gcs(personality)
    replies = gcs.exchange(command_long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1, target=2))
    assert not gcs.of_type("COMMAND_ACK", replies)
    other_component = mav.MAVLink_command_long_message(1, 42, 400, 0, 1, 0, 0, 0, 0, 0, 0)
    assert not gcs.of_type("COMMAND_ACK", gcs.exchange(other_component))
    assert not gcs.ap.armed
    broadcast = command_long(
        mav.MAV_CMD_REQUEST_MESSAGE, mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION, target=0
    )
    assert gcs.of_type("AUTOPILOT_VERSION", gcs.exchange(broadcast))
    if personality == "ardupilot":  # arms in GUIDED (PX4 arms in its boot mode)
        gcs.exchange(command_long(mav.MAV_CMD_DO_SET_MODE, 1, 4, target=0))
    replies = gcs.exchange(command_long(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1, target=0))
    (ack,) = gcs.of_type("COMMAND_ACK", replies)
    assert ack.result == mav.MAV_RESULT_ACCEPTED and gcs.ap.armed


def test_land_and_return_are_accepted_on_the_ground(personality: Personality) -> None:
    gcs = Gcs(personality)
    assert gcs.command(mav.MAV_CMD_NAV_LAND).result == ACCEPTED
    assert gcs.ap.flight.behaviour.value == "land"
    assert gcs.command(mav.MAV_CMD_NAV_RETURN_TO_LAUNCH).result == ACCEPTED
    assert gcs.ap.flight.behaviour.value == "rtl"
    assert gcs.ap.state.on_ground and not gcs.ap.armed


def test_preflight_auto_disarm_when_never_taking_off(personality: Personality) -> None:
    gcs = Gcs(personality)
    if personality == "ardupilot":
        gcs.set_mode("GUIDED")
    gcs.arm()
    armed_at = gcs.t
    gcs.run(15.0, until=lambda g: not g.ap.armed)
    assert not gcs.ap.armed
    assert gcs.t - armed_at == pytest.approx(10.0, abs=0.05)  # COM_DISARM_PRFLT / DISARM_DELAY
    assert any("disarm" in t.lower() for t in gcs.texts())


def test_a_retried_mode_request_does_not_restart_the_mode(personality: Personality) -> None:
    gcs = Gcs(personality)
    gcs.take_off(1.5)
    assert gcs.command(mav.MAV_CMD_NAV_LAND).result == ACCEPTED
    gcs.run(1.0)
    over = gcs.ap.flight.land_over
    height = gcs.height_m
    assert gcs.command(mav.MAV_CMD_NAV_LAND).result == ACCEPTED  # a client's retry
    assert gcs.ap.flight.land_over == over
    gcs.run(0.5)
    assert gcs.height_m < height  # still descending


def test_every_personality_words_every_reason() -> None:
    shared = {
        "armed", "disarmed", "disarmed_landing", "disarmed_preflight", "arm_in_air", "arm_mode",
        "arm_battery", "arm_no_offboard", "disarm_in_air", "mode_unknown", "mode_custom_only",
        "offboard_unavailable", "takeoff_not_armed", "takeoff_in_air", "takeoff_mode",
        "takeoff_detected", "landing_detected", "forced_disarm", "no_mission",
    }  # fmt: skip
    assert shared | {"takeoff_min", "offboard_lost", "failsafe_land", "failsafe_rtl"} == set(
        Px4.texts
    )
    ardupilot_only = {"takeoff_alt", "guided_timeout", "gcs_failsafe", "gcs_failsafe_cleared"}
    assert shared | ardupilot_only == set(ArduPilot.texts)
    for texts in (Px4.texts, ArduPilot.texts):
        for text in texts.values():
            assert len(text.format(mode="AUTO.TAKEOFF", height=12.5)) <= 50  # one STATUSTEXT
