"""The mission mode (ArduPilot AUTO, PX4 AUTO.MISSION) on the flight state machine.

The sequencer (:mod:`sim.autopilot.sequencer`) decides; this module applies it to a
:class:`~sim.autopilot.flight.FlightState`: it starts or resumes a run when the mode is
entered, advances it each tick, turns its leg into the vehicle command, ends it the
firmware's way, and queues MISSION_ITEM_REACHED / MISSION_CURRENT and the STATUSTEXTs.

- ArduPilot: seq 0 is home and never flown; the mission stays in AUTO at its end, holding
  at the last point (MISSION_CURRENT COMPLETE); after a landing it disarms and the mission
  goes back to its first item (as ArduCopter 4.7 reports: seq 1, ACTIVE). Texts
  "Mission: <seq> <name>" and "Reached command #<seq>".
- PX4: the mission starts at seq 0; at its end the vehicle switches to AUTO.LOITER over the
  last point (MISSION_CURRENT COMPLETE, mission mode "suspended").
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, NamedTuple

from gcs.mavlink.dialect import Message, mav
from sim.autopilot import sequencer
from sim.autopilot.geo import GeoOrigin
from sim.autopilot.guidance import Pose, descend_at, fly_to, hold_pose, stopping_pose
from sim.autopilot.modes import Behaviour
from sim.autopilot.sequencer import Observed
from sim.vehicle import VehicleCommand

if TYPE_CHECKING:
    from sim.autopilot.flight import FlightState

__all__ = [
    "MissionStatus",
    "has_mission",
    "mission_command",
    "mission_current",
    "mission_progress",
    "mission_status",
    "on_disarmed",
    "resume_mission",
    "set_current",
    "steps_of",
]

# MAV_MISSION_STATE and MISSION_MODE of MISSION_CURRENT (common.xml; the dialect in use
# lacks the enum names)
NO_MISSION, NOT_STARTED, ACTIVE, PAUSED, COMPLETE = 1, 2, 3, 4, 5
MODE_UNKNOWN, IN_MISSION_MODE, SUSPENDED = 0, 1, 2

_NAMES = {
    mav.MAV_CMD_NAV_TAKEOFF: "Takeoff", mav.MAV_CMD_NAV_WAYPOINT: "WP",
    mav.MAV_CMD_NAV_LOITER_TIME: "LoitTime", mav.MAV_CMD_NAV_LAND: "Land",
    mav.MAV_CMD_NAV_RETURN_TO_LAUNCH: "RTL", mav.MAV_CMD_DO_CHANGE_SPEED: "ChangeSpeed",
}  # fmt: skip


_SAID_REACHED = frozenset({mav.MAV_CMD_NAV_WAYPOINT, mav.MAV_CMD_NAV_LOITER_TIME})


class MissionStatus(NamedTuple):
    """MISSION_CURRENT's fields."""

    seq: int
    total: int
    state: int
    mode: int


def steps_of(flight: FlightState) -> tuple[sequencer.Step, ...]:
    """The stored mission as sequencer steps (ArduPilot's home item left out)."""
    items = flight.missions.lists[mav.MAV_MISSION_TYPE_MISSION]
    if flight.fw.mission_home_item:
        items = items[1:]
    c = flight.config
    origin = GeoOrigin(c.origin_lat_deg, c.origin_lon_deg, c.origin_alt_m)
    return sequencer.plan(items, origin, flight.amsl_m(flight.home.down_m))


def first_seq(flight: FlightState) -> int:
    return 1 if flight.fw.mission_home_item else 0


def has_mission(flight: FlightState) -> bool:
    return any(s.command in sequencer.NAV_COMMANDS for s in steps_of(flight))


def _observed(flight: FlightState, now_s: float) -> Observed:
    s = flight.state
    return Observed(now_s, s.north_m, s.east_m, s.down_m, s.yaw_rad, flight.landed)


def resume_mission(flight: FlightState, now_s: float) -> None:
    """Entering the mission mode: resume a paused run at its item, else start at current."""
    run, radius = flight.mission, flight.fw.mission_radius_m(flight.params)
    if run is None or run.finished:
        seq = flight.missions.current
        if run is not None and run.finished and flight.fw.mission_home_item:
            seq = first_seq(flight)  # ArduPilot starts a finished mission over
        run = sequencer.start(steps_of(flight), seq, radius)
    else:
        run = sequencer.start(run.steps, run.current_seq, radius)
    flight.mission = run


def set_current(flight: FlightState, now_s: float, seq: int) -> str | None:
    """MISSION_SET_CURRENT / DO_SET_MISSION_CURRENT: the reason it is refused, or None."""
    count = len(flight.missions.lists[mav.MAV_MISSION_TYPE_MISSION])
    if not first_seq(flight) <= seq < count:
        return f"Mission: no item {seq}"
    flight.missions.current = seq
    run = flight.mission
    if run is not None and flight.behaviour is Behaviour.MISSION and flight.armed:
        flight.mission = sequencer.start(run.steps, seq, run.radius_m)
    else:
        flight.mission = None  # the next start begins at seq
    flight.mission_out.append(mission_current(mission_status(flight)))
    return None


def _report(flight: FlightState, now_s: float, progress: sequencer.Progress) -> None:
    fw, run = flight.fw, flight.mission
    commands = {step.seq: step.command for step in run.steps} if run is not None else {}
    if progress.reached is not None:
        flight.mission_out.append(mav.MAVLink_mission_item_reached_message(progress.reached))
        # ArduCopter says so for waypoints and loiters only (not take-off, measured)
        said = commands.get(progress.completed or -1) in _SAID_REACHED
        if fw.personality == "ardupilot" and said:
            flight.notice(mav.MAV_SEVERITY_INFO, f"Reached command #{progress.completed}")
        flight.event(now_s, "mission", f"reached item {progress.reached}")
    if fw.personality == "ardupilot":
        for seq in progress.ran:  # ArduCopter names each DO item as it runs it
            name = _NAMES.get(commands[seq], str(commands[seq]))
            flight.notice(mav.MAV_SEVERITY_INFO, f"Mission: {seq} {name}")
    if progress.current is not None:
        flight.missions.current = progress.current
        run = flight.mission
        assert run is not None
        if fw.personality == "ardupilot":
            step = run.steps[run.index]
            name = _NAMES.get(step.command, str(step.command))
            flight.notice(mav.MAV_SEVERITY_INFO, f"Mission: {progress.current} {name}")
        flight.event(now_s, "mission", f"item {progress.current}")
        flight.mission_out.append(mission_current(mission_status(flight)))
    if progress.finished:
        flight.event(now_s, "mission", "finished")
        end_mode = fw.mission_end_mode
        if end_mode is not None and not flight.landed:
            run = flight.mission
            hold = run.target if run is not None and run.target is not None else None
            hold = hold or stopping_pose(flight.state, flight.gains)
            flight.enter(now_s, fw.mode(end_mode), hold=hold)
        flight.mission_out.append(mission_current(mission_status(flight)))


def mission_progress(
    flight: FlightState, now_s: float, rtl_progress: Callable[[FlightState, float], None]
) -> None:
    """One tick of the mission mode (armed, in the mode, with a run); ``rtl_progress``
    moves a return on (an RTL item flies the firmware's own return)."""
    run = flight.mission
    if run is None or flight.behaviour is not Behaviour.MISSION or not flight.armed:
        return
    if run.phase == "rtl" and flight.rtl is None:
        flight.rtl = flight.rtl_plan()
    rtl_done = False
    if run.phase == "rtl" and flight.rtl is not None:
        rtl_progress(flight, now_s)
        rtl_done = flight.rtl.phase == "land" and flight.landed
    for _ in range(len(run.steps) + 1):  # items that end at once run in the same tick
        nxt, progress = sequencer.advance(run, _observed(flight, now_s),
                                          flight.config.takeoff_acceptance_m, rtl_done)  # fmt: skip
        flight.mission = nxt
        if nxt.phase != "rtl":
            flight.rtl = None
        _report(flight, now_s, progress)
        if nxt == run or flight.behaviour is not Behaviour.MISSION:
            return
        run, rtl_done = nxt, False


def on_disarmed(flight: FlightState) -> None:
    """ArduPilot: a landed mission goes back to its first item, still in AUTO."""
    if flight.behaviour is Behaviour.MISSION and flight.fw.mission_home_item:
        radius = flight.fw.mission_radius_m(flight.params)
        flight.mission = sequencer.start(steps_of(flight), first_seq(flight), radius)
        flight.missions.current = first_seq(flight)
        flight.mission_restarted = True
        flight.mission_out.append(mission_current(mission_status(flight)))


def mission_command(
    flight: FlightState, rtl: Callable[[FlightState], VehicleCommand]
) -> VehicleCommand | None:
    """The vehicle command of the mission's leg (None: hold where it is); ``rtl`` flies
    the firmware's return."""
    run = flight.mission
    if run is None:
        return None
    leg = sequencer.leg(run)
    fw, params = flight.fw, flight.params
    limits = fw.setpoint_limits(params)
    if leg.kind == "rtl":
        return None if flight.rtl is None else rtl(flight)
    if leg.target is None or leg.kind == "idle":
        return None
    target: Pose = leg.target
    if leg.kind == "hold":
        return hold_pose(target)
    if leg.kind == "land":
        return descend_at(flight.state, target, fw.land_speed_m_s(params), flight.gains)
    speed = leg.speed_m_s if leg.speed_m_s is not None else fw.cruise_speed_m_s(params)
    up = fw.takeoff_speed_m_s(params) if leg.kind == "climb" else limits.up_m_s
    return fly_to(flight.state, target, min(speed, limits.horizontal_m_s), up, limits.down_m_s,
                  flight.gains)  # fmt: skip


def mission_status(flight: FlightState) -> MissionStatus:
    fw = flight.fw
    items = flight.missions.lists[mav.MAV_MISSION_TYPE_MISSION]
    in_mode = flight.behaviour is Behaviour.MISSION
    if fw.personality == "px4":
        mode = IN_MISSION_MODE if in_mode else SUSPENDED
    else:
        mode = IN_MISSION_MODE if in_mode else MODE_UNKNOWN
    if not items:
        return MissionStatus(0, 0 if fw.mission_home_item else 65535, NO_MISSION, mode)
    total = len(items) - (1 if fw.mission_home_item else 0)
    run = flight.mission
    seq = flight.missions.current
    if run is None:
        state = ACTIVE if flight.mission_restarted else NOT_STARTED
    elif run.finished:
        state, seq = COMPLETE, max(seq, run.steps[-1].seq if run.steps else seq)
    elif in_mode and flight.armed:
        state = ACTIVE
    elif in_mode:
        state = ACTIVE if flight.mission_restarted else NOT_STARTED
    else:
        state = PAUSED
    return MissionStatus(seq, total, state, mode)


def mission_current(status: MissionStatus) -> Message:
    return mav.MAVLink_mission_current_message(*status)
