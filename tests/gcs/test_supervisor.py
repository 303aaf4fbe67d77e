"""The flight supervisor's transitions, as a table, and the rule it exists for (it never
takes the vehicle out of the autopilot's failsafe or someone else's mode) as a property."""

from __future__ import annotations

from collections.abc import Callable

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from gcs.supervisor import (
    Action,
    ActionDone,
    ActionFailed,
    Event,
    FailsafeText,
    LinkBack,
    LinkLost,
    ModeKind,
    ModeSeen,
    Rebooted,
    Request,
    Resume,
    State,
    Stop,
    Stream,
    Supervisor,
    Tick,
    mode_kind,
)

T = 10.0


def fly(**kw: object) -> Tick:
    base: dict[str, object] = {"now_s": T, "in_air": True, "armed": True, "wants_velocity": True}
    base.update(kw)
    return Tick(**base)  # type: ignore[arg-type]


def _grounded() -> Supervisor:
    return Supervisor()


def _taking_off() -> Supervisor:
    s = Supervisor()
    assert s.on(Tick(1.0, in_air=False, armed=False, request=Request.TAKEOFF)) == [Action.TAKE_OFF]
    return s


def _holding() -> Supervisor:
    s = _taking_off()
    s.on(ModeSeen(1.5, "AUTO.TAKEOFF"))
    s.on(ActionDone(2.0, Action.TAKE_OFF))
    s.on(ModeSeen(4.0, "AUTO.LOITER"))
    return s


def _entering() -> Supervisor:
    s = _holding()
    assert s.on(fly(now_s=5.0)) == [Action.ENTER_VELOCITY]
    return s


def _velocity() -> Supervisor:
    s = _entering()
    s.on(ModeSeen(5.5, "OFFBOARD"))
    s.on(ActionDone(5.6, Action.ENTER_VELOCITY))
    assert s.state is State.VELOCITY
    return s


def _link_lost() -> Supervisor:
    s = _velocity()
    s.on(LinkLost(8.0))
    return s


def _failsafe() -> Supervisor:
    s = _velocity()
    s.on(ModeSeen(8.0, "AUTO.LAND"))
    return s


def _foreign() -> Supervisor:
    s = _velocity()
    s.on(ModeSeen(8.0, "POSCTL"))
    return s


def _landing() -> Supervisor:
    s = _velocity()
    s.on(fly(now_s=8.0, request=Request.LAND))
    return s


def _done() -> Supervisor:
    s = _landing()
    s.on(fly(now_s=9.0, in_air=False))
    return s


START: dict[str, Callable[[], Supervisor]] = {
    "grounded": _grounded,
    "taking_off": _taking_off,
    "holding": _holding,
    "entering": _entering,
    "velocity": _velocity,
    "link_lost": _link_lost,
    "failsafe": _failsafe,
    "foreign": _foreign,
    "landing": _landing,
    "done": _done,
}

S, A = State, Action
# (start, event, state after, actions)
TABLE: list[tuple[str, Event, State, list[Action]]] = [
    ("grounded", Tick(T, False, False, request=Request.TAKEOFF), S.TAKING_OFF, [A.TAKE_OFF]),
    ("grounded", Tick(T, False, False), S.GROUNDED, []),
    ("grounded", ModeSeen(T, "AUTO.LAND"), S.GROUNDED, []),
    ("grounded", LinkLost(T), S.GROUNDED, []),
    ("grounded", Resume(T, "a person"), S.GROUNDED, []),
    ("grounded", Rebooted(T), S.GROUNDED, []),
    ("taking_off", ActionDone(T, A.TAKE_OFF), S.HOLDING, []),
    ("taking_off", ActionFailed(T, A.TAKE_OFF, "denied"), S.GROUNDED, []),
    ("taking_off", ModeSeen(T, "AUTO.LOITER"), S.TAKING_OFF, []),
    ("taking_off", fly(), S.TAKING_OFF, []),
    ("taking_off", ModeSeen(T, "AUTO.LAND"), S.FAILSAFE, [A.CANCEL, A.STOP_STREAM]),
    ("taking_off", LinkLost(T), S.LINK_LOST, []),
    ("holding", fly(), S.HOLDING, [A.ENTER_VELOCITY]),
    ("holding", fly(link_ok=False), S.HOLDING, []),
    ("holding", fly(wants_velocity=False), S.HOLDING, []),
    ("holding", fly(request=Request.LAND), S.LANDING, [A.LAND]),
    ("holding", fly(request=Request.HOLD), S.HOLDING, []),  # already holding
    ("holding", ModeSeen(T, "AUTO.LAND"), S.FAILSAFE, [A.STOP_STREAM]),
    ("holding", ModeSeen(T, "POSCTL"), S.FOREIGN, [A.STOP_STREAM]),
    ("holding", LinkLost(T), S.LINK_LOST, []),
    # entering velocity control: the autopilot's failsafe is recorded mid-action
    ("entering", ModeSeen(T, "OFFBOARD"), S.HOLDING, []),
    ("entering", ActionDone(T, A.ENTER_VELOCITY), S.VELOCITY, []),
    ("entering", ActionFailed(T, A.ENTER_VELOCITY, "denied"), S.HOLDING, []),
    ("entering", ModeSeen(T, "AUTO.LAND"), S.FAILSAFE, [A.CANCEL, A.STOP_STREAM]),
    ("entering", ModeSeen(T, "AUTO.RTL"), S.FAILSAFE, [A.CANCEL, A.STOP_STREAM]),
    ("entering", LinkLost(T), S.LINK_LOST, [A.CANCEL]),
    ("entering", fly(request=Request.LAND), S.LANDING, [A.CANCEL, A.LAND]),
    ("velocity", fly(), S.VELOCITY, []),
    ("velocity", ModeSeen(T, "OFFBOARD"), S.VELOCITY, []),
    ("velocity", ModeSeen(T, "AUTO.LOITER"), S.FOREIGN, [A.STOP_STREAM]),
    ("velocity", ModeSeen(T, "AUTO.LAND"), S.FAILSAFE, [A.STOP_STREAM]),
    ("velocity", ModeSeen(T, "AUTO.RTL"), S.FAILSAFE, [A.STOP_STREAM]),
    ("velocity", ModeSeen(T, "POSCTL"), S.FOREIGN, [A.STOP_STREAM]),
    ("velocity", LinkLost(T), S.LINK_LOST, []),
    ("velocity", fly(request=Request.LAND), S.LANDING, [A.LAND]),
    ("velocity", fly(request=Request.HOLD), S.HOLDING, [A.HOLD]),
    ("velocity", fly(in_air=False, landed=True), S.DONE, []),
    ("velocity", fly(in_air=False, armed=False), S.VELOCITY, []),  # settles first
    ("velocity", fly(in_air=False), S.VELOCITY, []),  # a touch of the ground mid-flight
    ("velocity", Rebooted(T), S.DONE, []),
    ("velocity", Stop(T, "land"), S.LANDING, []),
    ("velocity", Stop(T, "hold"), S.HOLDING, []),
    ("entering", Stop(T, "land"), S.LANDING, [A.CANCEL]),
    ("failsafe", Stop(T, "land"), S.FAILSAFE, []),
    ("grounded", Stop(T, "land"), S.DONE, []),
    ("velocity", Resume(T, "a person"), S.VELOCITY, []),
    ("link_lost", ModeSeen(T, "AUTO.LOITER"), S.LINK_LOST, []),
    ("link_lost", ModeSeen(T, "AUTO.LAND"), S.FAILSAFE, [A.STOP_STREAM]),
    ("link_lost", ModeSeen(T, "POSCTL"), S.FOREIGN, [A.STOP_STREAM]),
    ("link_lost", LinkBack(T), S.LINK_LOST, []),  # until the HEARTBEAT says the mode
    ("link_lost", FailsafeText(T, "Failsafe: landing"), S.FAILSAFE, [A.STOP_STREAM]),
    ("velocity", FailsafeText(T, "Failsafe: returning"), S.FAILSAFE, [A.STOP_STREAM]),
    ("entering", FailsafeText(T, "Failsafe: landing"), S.FAILSAFE, [A.CANCEL, A.STOP_STREAM]),
    ("landing", FailsafeText(T, "Failsafe: landing"), S.LANDING, []),
    ("link_lost", fly(request=Request.HOLD), S.LINK_LOST, []),
    ("link_lost", fly(request=Request.LAND), S.LANDING, [A.LAND]),
    ("link_lost", fly(), S.LINK_LOST, []),
    ("failsafe", fly(), S.FAILSAFE, []),
    ("failsafe", fly(request=Request.LAND), S.FAILSAFE, []),
    ("failsafe", fly(request=Request.HOLD), S.FAILSAFE, []),
    ("failsafe", ModeSeen(T, "AUTO.LOITER"), S.FAILSAFE, []),
    ("failsafe", ModeSeen(T, "OFFBOARD"), S.FAILSAFE, []),
    ("failsafe", LinkLost(T), S.FAILSAFE, []),
    ("failsafe", LinkBack(T), S.FAILSAFE, []),
    ("failsafe", Resume(T, "a person"), S.HOLDING, []),
    ("failsafe", fly(in_air=False), S.FAILSAFE, []),  # settles first (a restart looks alike)
    ("foreign", fly(), S.FOREIGN, []),
    ("foreign", fly(request=Request.LAND), S.FOREIGN, []),
    ("foreign", ModeSeen(T, "AUTO.LAND"), S.FOREIGN, []),
    ("foreign", Resume(T, "a person"), S.HOLDING, []),
    ("foreign", fly(in_air=False), S.FOREIGN, []),
    ("landing", ModeSeen(T, "AUTO.LAND"), S.LANDING, []),
    ("landing", ActionDone(T, A.LAND), S.LANDING, []),
    ("landing", fly(), S.LANDING, []),
    ("landing", ModeSeen(T, "POSCTL"), S.FOREIGN, [A.CANCEL, A.STOP_STREAM]),
    ("landing", Resume(T, "a person"), S.LANDING, []),
    ("landing", fly(in_air=False), S.DONE, [A.CANCEL]),  # the land action still waits
    ("done", fly(), S.DONE, []),
    ("done", fly(request=Request.TAKEOFF), S.DONE, []),
    ("done", ModeSeen(T, "OFFBOARD"), S.DONE, []),
    ("done", Resume(T, "a person"), S.DONE, []),
]


@pytest.mark.parametrize(
    ("start", "event", "after", "actions"),
    TABLE,
    ids=[f"{r[0]}-{type(r[1]).__name__}-{i}" for i, r in enumerate(TABLE)],
)
def test_transition(start: str, event: Event, after: State, actions: list[Action]) -> None:
    s = START[start]()
    assert s.on(event) == actions
    assert s.state is after


def test_every_state_has_rows() -> None:
    reached = {START[row[0]]().state for row in TABLE} | {row[2] for row in TABLE}
    assert reached == set(State)


def test_an_outage_the_autopilot_answered_with_a_hold_is_resumed() -> None:
    """The blackout between PX4's 1 s offboard timeout and the link-loss threshold: the
    daemon saw the outage, the autopilot held, the daemon takes it back."""
    s = _link_lost()
    assert s.stream is Stream.ZERO  # hover, in case the autopilot still hears us
    s.on(ModeSeen(8.7, "AUTO.LOITER"))
    assert s.on(LinkBack(9.5)) == []
    assert s.state is S.LINK_LOST  # until its HEARTBEAT says the mode
    assert s.on(ModeSeen(9.6, "AUTO.LOITER")) == []  # the first HEARTBEAT after, unchanged
    assert s.state is S.HOLDING and "held during the outage" in s.history[-1][2]
    assert s.stream is Stream.ZERO  # the stream stays up: PX4 takes OFFBOARD back at once
    assert s.on(fly(now_s=9.7)) == [A.ENTER_VELOCITY]


def test_an_outage_seen_only_when_it_is_over_is_resumed_from_its_hold() -> None:
    """The link reports lost and back at once (the autopilot's clock showed the silence
    only with its next message) and the next HEARTBEAT shows PX4's offboard-loss hold: the
    outage's, not someone else's."""
    s = _velocity()
    s.on(LinkLost(9.0))
    assert s.on(LinkBack(9.0)) == [] and s.history[-1][1] is S.LINK_LOST  # awaiting its mode
    assert s.on(ModeSeen(9.4, "AUTO.LOITER")) == []
    assert s.state is S.HOLDING and "held during the outage" in s.history[-1][2]
    assert s.on(fly(now_s=9.5)) == [A.ENTER_VELOCITY]


def test_a_hold_reported_just_after_the_link_returns_counts_as_the_outage() -> None:
    s = _link_lost()
    s.on(LinkBack(9.0))  # messages again, the HEARTBEAT with the hold comes later
    s.on(ModeSeen(9.1, "OFFBOARD"))  # its first HEARTBEAT: still ours
    assert s.state is S.VELOCITY
    s.on(ModeSeen(9.8, "AUTO.LOITER"))
    assert s.state is S.HOLDING
    assert s.on(fly(now_s=10.0)) == [A.ENTER_VELOCITY]


def test_a_hold_long_after_the_outage_is_someone_elses() -> None:
    s = _link_lost()
    s.on(LinkBack(9.0))
    s.on(ModeSeen(9.1, "OFFBOARD"))
    s.on(ModeSeen(9.0 + s.outage_grace_s + 0.5, "AUTO.LOITER"))
    assert s.state is S.FOREIGN


def test_the_mode_from_before_an_outage_is_not_trusted_when_the_link_returns() -> None:
    """A blackout longer than the autopilot's own timeout: it went to its failsafe landing
    in the blackout, and the first message back is telemetry, not its HEARTBEAT."""
    s = _link_lost()
    assert s.on(LinkBack(12.0)) == []
    assert s.state is S.LINK_LOST
    assert s.on(fly(now_s=12.05)) == []
    assert s.on(ModeSeen(12.1, "AUTO.LAND")) == [A.STOP_STREAM]
    assert s.state is S.FAILSAFE and "AUTO.LAND" in s.reason and "not resuming" in s.reason
    assert s.on(fly(now_s=12.2)) == [] and s.stream is Stream.NONE


def test_still_ours_after_the_outage_streams_again() -> None:
    s = _link_lost()
    s.on(LinkBack(9.0))
    assert s.on(ModeSeen(9.1, "OFFBOARD")) == []  # unchanged, said again after the outage
    assert s.state is S.VELOCITY and s.stream is Stream.SETPOINT


def test_lost_again_before_the_mode_came() -> None:
    s = _link_lost()
    s.on(LinkBack(9.0))
    assert s.on(LinkLost(9.5)) == [] and s.state is S.LINK_LOST
    s.on(LinkBack(10.0))
    s.on(ModeSeen(10.1, "OFFBOARD"))
    assert s.state is S.VELOCITY  # the outage began in velocity control


def _cold_outage() -> Supervisor:
    """PX4's 1 s offboard timeout, the outage seen 0.5 s after it began (at 8.0): the zero
    stream stops at 80 % of the timeout from the outage's start, 8.3."""
    s = _velocity()
    s.setpoint_loss_s, s.link_timeout_s = 1.0, 0.5
    s.on(LinkLost(8.0))
    assert s.on(fly(now_s=8.25)) == [] and s.stream is Stream.ZERO
    assert s.on(fly(now_s=8.3)) == [A.STOP_STREAM]
    assert s.stream is Stream.NONE and "the zero stream stops" in s.notes[0]
    assert s.on(fly(now_s=8.4)) == []  # once
    return s


def test_the_zero_stream_stops_before_the_autopilots_own_timeout() -> None:
    """Past its setpoint timeout the autopilot has acted on the outage if it heard nothing,
    and a setpoint arriving when the link returns would undo its failsafe (PX4 goes back to
    OFFBOARD from its offboard-loss landing): none is sent after it."""
    s = _cold_outage()
    s.on(LinkBack(12.0))
    assert s.stream is Stream.NONE
    assert s.on(ModeSeen(12.1, "AUTO.LAND")) == [A.STOP_STREAM]
    assert s.state is S.FAILSAFE


def test_still_ours_after_a_long_outage_is_entered_again() -> None:
    """It heard us after all (the outage was one way) or it keeps GUIDED (ArduCopter after
    GUID_TIMEOUT): our stream stopped, so velocity control is entered again."""
    s = _cold_outage()
    s.on(LinkBack(12.0))
    assert s.on(ModeSeen(12.1, "OFFBOARD")) == []
    assert s.state is S.HOLDING and "entering velocity control again" in s.history[-1][2]
    assert s.on(fly(now_s=12.2)) == [A.ENTER_VELOCITY]
    s.on(ActionDone(12.4, A.ENTER_VELOCITY))
    assert s.state is S.VELOCITY and s.stream is Stream.SETPOINT


def test_the_autopilots_own_hold_after_its_failsafe_message_is_a_failsafe() -> None:
    s = _velocity()
    s.on(FailsafeText(8.0, "Failsafe: offboard lost"))
    assert s.on(ModeSeen(8.1, "AUTO.LOITER")) == [A.STOP_STREAM]
    assert s.state is S.FAILSAFE and "offboard lost" in s.reason
    assert s.on(fly(now_s=9.0)) == []  # and stays there
    assert s.stream is Stream.NONE


def test_the_autopilots_landing_message_is_final_before_its_mode_shows() -> None:
    """PX4 lands after its failsafe hold; the message can arrive a second before the
    HEARTBEAT shows AUTO.LAND, while the daemon is re-entering velocity control."""
    s = _link_lost()
    s.on(ModeSeen(9.0, "AUTO.LOITER"))
    s.on(LinkBack(12.0))
    s.on(ModeSeen(12.05, "AUTO.LOITER"))
    assert s.on(fly(now_s=12.1)) == [A.ENTER_VELOCITY]
    assert s.on(FailsafeText(12.5, "Failsafe: landing")) == [A.CANCEL, A.STOP_STREAM]
    assert s.state is S.FAILSAFE and s.stream is Stream.NONE
    assert s.on(ActionDone(12.9, A.ENTER_VELOCITY)) == []


def test_a_hold_message_is_not_final_by_itself() -> None:
    s = _velocity()
    assert s.on(FailsafeText(9.0, "Guided velocity timeout: stopping")) == []
    assert s.state is S.VELOCITY


def test_an_outage_that_ends_in_the_autopilots_landing_is_final() -> None:
    s = _link_lost()
    s.on(ModeSeen(9.0, "AUTO.LOITER"))
    s.on(ModeSeen(14.0, "AUTO.LAND"))
    assert s.state is S.FAILSAFE
    assert s.on(LinkBack(16.0)) == []
    assert s.on(fly(now_s=16.1)) == []


def test_a_failed_entry_waits_before_trying_again() -> None:
    s = _entering()
    s.on(ActionFailed(5.2, A.ENTER_VELOCITY, "no ack"))
    assert s.on(fly(now_s=5.3)) == []
    assert s.on(fly(now_s=5.2 + s.retry_s)) == [A.ENTER_VELOCITY]


def test_a_take_off_whose_answer_was_lost_is_a_take_off() -> None:
    s = _taking_off()
    s.on(ActionFailed(5.0, A.TAKE_OFF, "no COMMAND_ACK"))
    assert s.state is S.GROUNDED and not s.took_off
    assert s.on(Tick(5.1, in_air=True, armed=True)) == []
    assert s.state is S.HOLDING and s.took_off
    assert s.on(fly(now_s=5.2)) == [A.ENTER_VELOCITY]


def test_a_failed_landing_command_is_sent_again() -> None:
    s = _landing()
    s.on(ActionFailed(8.5, A.LAND, "no COMMAND_ACK"))
    assert s.on(fly(now_s=8.6)) == []
    assert s.on(fly(now_s=8.5 + s.retry_s)) == [A.LAND]
    s.on(ModeSeen(10.0, "AUTO.LAND"))
    s.on(ActionFailed(10.1, A.LAND, "late"))
    assert s.on(fly(now_s=12.0)) == []  # it lands: nothing more to ask


def test_a_cancelled_actions_late_outcome_is_ignored() -> None:
    s = _entering()
    s.on(ModeSeen(5.2, "AUTO.LAND"))
    assert s.on(ActionDone(5.4, A.ENTER_VELOCITY)) == []
    assert s.state is S.FAILSAFE


def test_after_a_stop_signal_nothing_more_is_commanded() -> None:
    s = _velocity()
    s.on(Stop(9.0, "hold"))
    assert s.on(fly(now_s=9.1)) == [] and s.on(fly(now_s=9.2, request=Request.LAND)) == []
    assert s.on(ModeSeen(9.3, "AUTO.LOITER")) == []
    assert s.on(fly(now_s=12.0, in_air=False, armed=False)) == [] and s.state is S.DONE


def test_disarmed_on_the_ground_mid_flight_ends_the_flight_after_it_settles() -> None:
    s = _velocity()
    s.on(fly(now_s=9.0, in_air=False, armed=False))
    assert s.state is S.VELOCITY
    s.on(fly(now_s=9.0 + s.ground_settle_s, in_air=False, armed=False))
    assert s.state is S.DONE and not s.rebooted


def test_the_autopilots_landing_ends_the_flight_once_settled() -> None:
    for start in ("failsafe", "foreign"):
        s = START[start]()
        s.on(fly(now_s=20.0, in_air=False, armed=False))
        s.on(fly(now_s=20.0 + s.ground_settle_s, in_air=False, armed=False))
        assert s.state is S.DONE and s.reason == "on the ground", start
        assert s.taken_over is not None and "not resuming" in s.taken_over, start


def test_taken_over_says_who_had_the_vehicle() -> None:
    assert _done().taken_over is None  # our own landing
    s = _failsafe()
    assert s.taken_over == "the autopilot is in AUTO.LAND: not resuming (its landing stands)"
    s.on(Resume(9.0, "a person"))
    assert s.state is S.HOLDING and s.taken_over is not None  # it happened, all the same


def test_a_restart_that_first_looks_like_a_landing_is_a_restart() -> None:
    s = _velocity()
    s.on(LinkLost(8.0))
    s.on(ModeSeen(14.0, "AUTO.LOITER"))  # the new boot's HEARTBEAT, before its telemetry
    s.on(fly(now_s=14.1, in_air=False, armed=False))
    s.on(Rebooted(14.3))
    assert s.state is S.DONE and s.rebooted


def test_a_restart_mid_flight_is_not_a_landing() -> None:
    s = _velocity()
    s.on(Rebooted(9.0))
    assert s.state is S.DONE and s.rebooted and "restarted" in s.reason


def test_stream_follows_the_state() -> None:
    assert _velocity().stream is Stream.SETPOINT
    assert _entering().stream is Stream.NONE
    assert _link_lost().stream is Stream.ZERO
    assert _landing().stream is Stream.ZERO  # still in OFFBOARD: stand still first
    for start in ("holding", "failsafe", "foreign", "done", "grounded"):
        assert START[start]().stream is Stream.NONE, start


def test_our_landing_centres_until_the_autopilot_lands() -> None:
    """At 40 % loss NAV_LAND took seconds to get through; a zero stream meanwhile drifted
    with the wind, and PX4 then landed off the pad. Zero velocity streams for the first
    ``centre_after_s`` (a landing that shows at once begins where the vehicle stopped),
    then centring, while the autopilot is still in our mode, through a failed try and its
    retry; nothing once LAND shows."""
    s = _landing()  # began at 8.0
    assert s.stream is Stream.ZERO
    s.on(fly(now_s=8.9))
    assert s.stream is Stream.ZERO
    s.on(fly(now_s=9.0))
    assert s.stream is Stream.CENTRING
    s.on(ActionFailed(9.2, Action.LAND, "no ACK"))
    s.on(fly(now_s=9.3))
    assert s.state is State.LANDING and s.stream is Stream.CENTRING
    s.on(ModeSeen(9.5, "AUTO.LAND"))
    assert s.state is State.LANDING and s.stream is Stream.NONE


def test_a_stop_signal_landing_streams_nothing_of_the_autonomy() -> None:
    s = _velocity()
    s.on(Stop(8.0, "land"))
    assert s.state is State.LANDING and s.stream is Stream.NONE  # the daemon's zero, not ours


def test_a_stop_says_why_it_came() -> None:
    """A signal's stop says so; the daemon's own end of a flight says its reason instead."""
    signalled, ended = _velocity(), _velocity()
    signalled.on(Stop(8.0, "land"))
    ended.on(Stop(8.0, "hold", "no landing reported after the flight time limit"))
    assert signalled.history[-1][2] == "stop signal: land"
    assert ended.history[-1][2] == "no landing reported after the flight time limit: hold"


def test_mode_kinds() -> None:
    assert mode_kind("OFFBOARD") is ModeKind.OURS and mode_kind("guided") is ModeKind.OURS
    assert mode_kind("AUTO.LOITER") is ModeKind.HOLD and mode_kind("BRAKE") is ModeKind.HOLD
    assert mode_kind("AUTO.LAND") is ModeKind.LAND and mode_kind("LAND") is ModeKind.LAND
    assert mode_kind("SMART_RTL") is ModeKind.RTL and mode_kind("AUTO.RTL") is ModeKind.RTL
    assert mode_kind("LOITER") is ModeKind.OTHER and mode_kind("POSCTL") is ModeKind.OTHER


_MODES = ["OFFBOARD", "GUIDED", "AUTO.LOITER", "BRAKE", "AUTO.LAND", "LAND", "AUTO.RTL",
          "POSCTL", "LOITER", "AUTO.TAKEOFF"]  # fmt: skip
_COMMANDING = {A.ENTER_VELOCITY, A.HOLD, A.LAND, A.TAKE_OFF}


def _events() -> st.SearchStrategy[Event]:
    t = st.floats(0.0, 1.0)
    ticks = st.builds(
        lambda dt, air, armed, link, wants, req, landed: ("tick", dt, air, armed, link, wants,
                                                          req, landed),
        t, st.booleans(), st.booleans(), st.booleans(), st.booleans(),
        st.sampled_from([None, *Request]), st.booleans(),
    )  # fmt: skip
    others = st.one_of(
        st.tuples(st.just("mode"), t, st.sampled_from(_MODES)),
        st.tuples(st.just("text"), t),
        st.tuples(st.just("lost"), t),
        st.tuples(st.just("back"), t),
        st.tuples(st.just("done"), t, st.sampled_from(list(Action))),
        st.tuples(st.just("failed"), t, st.sampled_from(list(Action))),
        st.tuples(st.just("resume"), t),
        st.tuples(st.just("reboot"), t),
    )
    return st.one_of(ticks, others)  # type: ignore[return-value]


def _build(raw: tuple[object, ...], now: float) -> Event:
    kind = raw[0]
    if kind == "tick":
        _, _, air, armed, link, wants, req, landed = raw
        return Tick(now, bool(air), bool(armed), bool(link), bool(wants), req, bool(landed))  # type: ignore[arg-type]
    if kind == "mode":
        return ModeSeen(now, str(raw[2]))
    if kind == "text":
        return FailsafeText(now, "Failsafe: offboard lost")
    if kind == "lost":
        return LinkLost(now)
    if kind == "back":
        return LinkBack(now)
    if kind == "done":
        return ActionDone(now, raw[2])  # type: ignore[arg-type]
    if kind == "failed":
        return ActionFailed(now, raw[2], "refused")  # type: ignore[arg-type]
    if kind == "resume":
        return Resume(now, "a person")
    return Rebooted(now)


@settings(max_examples=300, deadline=None)
@given(st.lists(_events(), min_size=1, max_size=60))
def test_never_out_of_a_failsafe_or_a_foreign_mode_without_a_person(raws: list[tuple]) -> None:
    """Whatever happens, once the autopilot's failsafe or someone else has the vehicle, the
    supervisor commands nothing and streams nothing until a person resumes; and it never
    takes off twice."""
    s = _velocity()
    now = 10.0
    takeoffs = 0
    for raw in raws:
        now += float(raw[1])  # type: ignore[arg-type]
        event = _build(raw, now)
        final_before = s.final
        actions = s.on(event)
        takeoffs += actions.count(A.TAKE_OFF)
        if final_before and not isinstance(event, Resume):
            assert not (set(actions) & _COMMANDING), (event, actions)
        if s.final:
            assert s.stream is Stream.NONE
            assert not (set(actions) & _COMMANDING), (event, actions)
    assert takeoffs == 0  # it was flying: the supervisor never takes off again


def test_an_accepted_take_off_still_on_the_ground_is_not_the_end_of_the_flight() -> None:
    """At 40 % loss PX4 sat on the ground 2 s after accepting the take-off, its armed
    flag the last (disarmed) HEARTBEAT heard: the flight ended just as it rose. A vehicle
    never airborne gets ``never_airborne_settle_s``; one that flew, ``ground_settle_s``."""
    s = _holding()  # take-off accepted at 2.0, never seen in the air
    s.on(Tick(2.1, in_air=False, armed=False))
    s.on(Tick(2.1 + s.ground_settle_s + 0.1, in_air=False, armed=False))
    assert s.state is not S.DONE
    s.on(Tick(6.0, in_air=True, armed=True))  # it rises: the flight goes on
    assert s.state is not S.DONE and s.airborne
    never = _holding()
    never.on(Tick(2.1, in_air=False, armed=False))
    never.on(Tick(2.1 + never.never_airborne_settle_s, in_air=False, armed=False))
    assert never.state is S.DONE and never.reason == "on the ground, never airborne"
