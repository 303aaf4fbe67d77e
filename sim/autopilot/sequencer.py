"""Flying an uploaded mission: the sequencer, pure transitions on plain values.

:func:`plan` turns the stored mission items (MISSION_ITEM_INT, global frames) into
:class:`Step` s in the vehicle's local NED frame; a :class:`MissionRun` is where the flight
is in them; :func:`advance` is the one transition, from a run and an :class:`Observed`
vehicle to the next run and the :class:`Progress` to report (items reached, the current
item, the end); :func:`leg` says what to fly meanwhile. Nothing here reads a clock or
sends anything: the flight state machine (``flight``, ``behaviours``) does.

Items flown: NAV_TAKEOFF (climb where the vehicle is), NAV_WAYPOINT (fly there, within the
acceptance radius param2 or the firmware's default, then hold param1 s), NAV_LOITER_TIME
(fly there, hold param1 s), NAV_LAND (fly over the point, or land where it is when lat and
lon are 0, and touch down), NAV_RETURN_TO_LAUNCH (the firmware's return, landing at home)
and DO_CHANGE_SPEED (param2 m/s from then on; -1 keeps the speed). Latitude and longitude 0
mean "where the vehicle is", altitude 0 of a waypoint "at its altitude" (ArduPilot's rule).
Other commands are skipped when their turn comes (ArduPilot flies on past what it cannot
do; PX4 refuses them already at upload, see ``missions``).

What each firmware reports, as measured on ArduCopter 4.7 and PX4 SIH: an item that ends
together with the DO items after it is reported reached by the last of those (the
MISSION_ITEM_REACHED of a waypoint followed by DO_CHANGE_SPEED carries the speed change's
seq); the mission ends holding at the last point (:attr:`MissionRun.finished`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Literal, NamedTuple

from gcs.mavlink.dialect import Message, mav
from sim.autopilot.geo import GeoOrigin, geodetic_to_ned
from sim.autopilot.guidance import Pose

__all__ = [
    "NAV_COMMANDS",
    "Leg",
    "MissionRun",
    "Observed",
    "Progress",
    "Step",
    "advance",
    "leg",
    "plan",
    "start",
]

TAKEOFF, WAYPOINT, LOITER_TIME = (
    mav.MAV_CMD_NAV_TAKEOFF, mav.MAV_CMD_NAV_WAYPOINT, mav.MAV_CMD_NAV_LOITER_TIME,
)  # fmt: skip
LAND, RTL, CHANGE_SPEED = (
    mav.MAV_CMD_NAV_LAND, mav.MAV_CMD_NAV_RETURN_TO_LAUNCH, mav.MAV_CMD_DO_CHANGE_SPEED,
)  # fmt: skip
NAV_COMMANDS = frozenset({TAKEOFF, WAYPOINT, LOITER_TIME, LAND, RTL})
_GLOBAL_FRAMES = frozenset(
    {
        mav.MAV_FRAME_GLOBAL, mav.MAV_FRAME_GLOBAL_INT, mav.MAV_FRAME_GLOBAL_RELATIVE_ALT,
        mav.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mav.MAV_FRAME_GLOBAL_TERRAIN_ALT,
        mav.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT,
    }
)  # fmt: skip
_AMSL_FRAMES = frozenset({mav.MAV_FRAME_GLOBAL, mav.MAV_FRAME_GLOBAL_INT})
NAN = math.nan
_LOITER_ARRIVAL_M = 0.3


@dataclass(frozen=True)
class Step:
    """One mission item in the local frame (NaN: where the vehicle is when it starts)."""

    seq: int
    command: int
    north_m: float = NAN
    east_m: float = NAN
    down_m: float = NAN
    hold_s: float = 0.0
    radius_m: float = 0.0  # 0: the firmware's default acceptance radius
    speed_m_s: float = -1.0  # DO_CHANGE_SPEED; -1: unchanged


class Observed(NamedTuple):
    """What the sequencer needs to know of the vehicle at one instant."""

    time_s: float
    north_m: float
    east_m: float
    down_m: float
    yaw_rad: float
    landed: bool


class Leg(NamedTuple):
    """What to fly now: climb / fly / hold at ``target``, land over it, return, or idle."""

    kind: Literal["climb", "fly", "hold", "land", "rtl", "idle"]
    target: Pose | None = None
    speed_m_s: float | None = None  # None: the firmware's cruise speed


class Progress(NamedTuple):
    """What happened in one transition."""

    reached: int | None = None  # MISSION_ITEM_REACHED seq
    completed: int | None = None  # the NAV item that ended (ArduPilot's "Reached command")
    current: int | None = None  # the new current item
    finished: bool = False  # the last item is done
    ran: tuple[int, ...] = ()  # the DO (and skipped) items run on the way, in order


@dataclass(frozen=True)
class MissionRun:
    """Where a flight is in its mission."""

    steps: tuple[Step, ...]
    index: int  # into steps: the current item
    radius_m: float  # the firmware's default acceptance radius
    phase: Literal["start", "go", "hold", "land", "rtl", "done"] = "start"
    target: Pose | None = None  # the current item's point, resolved when it began
    hold_until_s: float = math.inf
    speed_m_s: float | None = None  # from DO_CHANGE_SPEED

    @property
    def current_seq(self) -> int:
        if not self.steps:
            return 0
        return self.steps[min(self.index, len(self.steps) - 1)].seq

    @property
    def finished(self) -> bool:
        return self.phase == "done"


def _local(item: Message, origin: GeoOrigin, home_amsl_m: float) -> tuple[float, float, float]:
    """(north, east, down) of an item; NaN where it says "here"."""
    frame, x, y, z = int(item.frame), int(item.x), int(item.y), float(item.z)
    if x == 0 and y == 0:
        north = east = NAN
    else:
        north, east, _ = geodetic_to_ned(origin, x / 1e7, y / 1e7, origin.alt_m)
    amsl = z if frame in _AMSL_FRAMES else home_amsl_m + z
    return north, east, origin.alt_m - amsl


def plan(items: Sequence[Message], origin: GeoOrigin, home_amsl_m: float) -> tuple[Step, ...]:
    """The stored items (MISSION_ITEM_INT) as steps; frames the SITL cannot place are skipped."""
    steps = []
    for item in items:
        command, frame = int(item.command), int(item.frame)
        if command == CHANGE_SPEED:
            steps.append(Step(int(item.seq), command, speed_m_s=float(item.param2)))
            continue
        if command not in NAV_COMMANDS or frame not in _GLOBAL_FRAMES:
            steps.append(Step(int(item.seq), command))  # skipped when its turn comes
            continue
        north, east, down = _local(item, origin, home_amsl_m)
        if command == WAYPOINT and float(item.z) == 0.0 and frame not in _AMSL_FRAMES:
            down = NAN
        if command in (LAND, RTL):
            down = NAN
        hold = float(item.param1) if command in (WAYPOINT, LOITER_TIME) else 0.0
        radius = float(item.param2) if command == WAYPOINT else 0.0
        steps.append(
            Step(int(item.seq), command, north, east, down, max(0.0, hold), max(0.0, radius))
        )
    return tuple(steps)


def start(steps: tuple[Step, ...], seq: int, radius_m: float) -> MissionRun:
    """A run about to begin the item ``seq`` (the first item after it when it is not there)."""
    index = next((i for i, s in enumerate(steps) if s.seq >= seq), len(steps))
    return MissionRun(steps, index, radius_m)


def _resolve(step: Step, at: Observed) -> Pose:
    def pick(value: float, here: float) -> float:
        return here if math.isnan(value) else value

    return Pose(
        pick(step.north_m, at.north_m), pick(step.east_m, at.east_m),
        pick(step.down_m, at.down_m), at.yaw_rad,
    )  # fmt: skip


def _begin(run: MissionRun, at: Observed) -> tuple[MissionRun, Progress]:
    """Begin the item at ``run.index``, first running the DO items due before it; the
    seq of the last DO item run (None: none ran)."""
    ran: list[int] = []
    index, speed = run.index, run.speed_m_s
    while index < len(run.steps) and run.steps[index].command not in NAV_COMMANDS:
        step = run.steps[index]
        if step.command == CHANGE_SPEED and step.speed_m_s > 0.0:
            speed = step.speed_m_s
        ran.append(step.seq)
        index += 1
    last_do = ran[-1] if ran else None
    if index >= len(run.steps):
        end = replace(run, index=len(run.steps), phase="done", speed_m_s=speed,
                      hold_until_s=math.inf)  # fmt: skip
        return end, Progress(reached=last_do, finished=True, ran=tuple(ran))
    step = run.steps[index]
    target = _resolve(step, at)
    if step.command == TAKEOFF:
        target = target._replace(north_m=at.north_m, east_m=at.east_m)
    phase: Literal["go", "land", "rtl"] = "go"
    if step.command == LAND:
        phase = "land"
    elif step.command == RTL:
        phase = "rtl"
    nxt = replace(run, index=index, phase=phase, target=target, speed_m_s=speed,
                  hold_until_s=math.inf)  # fmt: skip
    return nxt, Progress(reached=last_do, current=step.seq, ran=tuple(ran))


def _arrived(run: MissionRun, step: Step, at: Observed, vertical_m: float) -> bool:
    target = run.target
    assert target is not None
    up_down = abs(at.down_m - target.down_m) <= vertical_m
    if step.command == TAKEOFF:
        return at.down_m <= target.down_m + vertical_m and not at.landed
    radius = step.radius_m if step.radius_m > 0.0 else run.radius_m
    if step.command == LOITER_TIME:
        radius = _LOITER_ARRIVAL_M  # the loiter's time starts over the point
    return up_down and math.hypot(at.north_m - target.north_m, at.east_m - target.east_m) <= radius


def _complete(run: MissionRun, at: Observed) -> tuple[MissionRun, Progress]:
    """The current item is done: report it (or the DO items after it) and begin the next."""
    done_seq = run.steps[run.index].seq
    nxt, progress = _begin(replace(run, index=run.index + 1), at)
    reached = progress.reached if progress.reached is not None else done_seq
    if nxt.finished:  # the end: hold where the last item left the vehicle
        nxt = replace(nxt, target=run.target if run.phase not in ("land", "rtl") else None)
    return nxt, progress._replace(reached=reached, completed=done_seq)


def advance(
    run: MissionRun, at: Observed, vertical_m: float, rtl_done: bool = False
) -> tuple[MissionRun, Progress]:
    """One transition: begin, arrive, hold, land, return (``rtl_done``: the firmware's
    return, run by the caller, has landed)."""
    if run.phase == "start":
        return _begin(run, at)
    if run.phase == "done":
        return run, Progress()
    step = run.steps[run.index]
    if run.phase == "go" and _arrived(run, step, at, vertical_m):
        if step.hold_s > 0.0:
            return replace(run, phase="hold", hold_until_s=at.time_s + step.hold_s), Progress()
        return _complete(run, at)
    if run.phase == "hold" and at.time_s >= run.hold_until_s - 1e-9:
        return _complete(run, at)
    if (run.phase == "land" and at.landed) or (run.phase == "rtl" and rtl_done):
        return _complete(run, at)
    return run, Progress()


def leg(run: MissionRun) -> Leg:
    """What to fly in this run's state."""
    target = run.target
    if run.phase == "rtl":
        return Leg("rtl")
    if target is None or run.phase == "start":
        return Leg("idle")
    if run.phase in ("hold", "done"):
        return Leg("hold", target)
    if run.phase == "land":
        return Leg("land", target)
    kind: Literal["climb", "fly"] = "climb" if run.steps[run.index].command == TAKEOFF else "fly"
    return Leg(kind, target, run.speed_m_s)
