"""The mission sequencer's transitions, one table row each (pure: no autopilot, no time)."""

from __future__ import annotations

import math

import pytest

from sim.autopilot import mav
from sim.autopilot.sequencer import MissionRun, Observed, Step, advance, leg, start

TAKEOFF, WP, LOITER, LAND, RTL, SPEED = (
    mav.MAV_CMD_NAV_TAKEOFF, mav.MAV_CMD_NAV_WAYPOINT, mav.MAV_CMD_NAV_LOITER_TIME,
    mav.MAV_CMD_NAV_LAND, mav.MAV_CMD_NAV_RETURN_TO_LAUNCH, mav.MAV_CMD_DO_CHANGE_SPEED,
)  # fmt: skip
NAN = math.nan
STEPS = (
    Step(0, TAKEOFF, NAN, NAN, -3.0),
    Step(1, WP, 4.0, 0.0, -3.0, hold_s=1.0, radius_m=0.5),
    Step(2, SPEED, speed_m_s=2.0),
    Step(3, LOITER, 4.0, 4.0, -3.0, hold_s=1.0),
    Step(4, 31000),  # unknown: skipped
    Step(5, LAND),
)


def at(t: float, n: float = 0.0, e: float = 0.0, d: float = 0.0, landed: bool = False) -> Observed:
    return Observed(t, n, e, d, 0.0, landed)


def run_at(index: int, phase: str = "go", **kw: object) -> MissionRun:
    run = start(STEPS, STEPS[index].seq, 2.0)
    return MissionRun(run.steps, index, 2.0, phase, **kw)  # type: ignore[arg-type]


ROWS = [
    # (name, run, observation, phase after, index after, reached, current, finished)
    ("start begins take-off", start(STEPS, 0, 2.0), at(0, landed=True), "go", 0, None, 0, False),
    ("take-off climbing", run_at(0, target=(0, 0, -3, 0)), at(1, d=-2.0), "go", 0, None, None,
     False),
    ("take-off reached", run_at(0, target=(0, 0, -3, 0)), at(2, d=-2.95), "go", 1, 0, 1, False),
    ("waypoint outside radius", run_at(1, target=(4, 0, -3, 0)), at(3, 3.0, 0, -3), "go", 1,
     None, None, False),
    ("waypoint inside: hold", run_at(1, target=(4, 0, -3, 0)), at(4, 3.6, 0, -3), "hold", 1,
     None, None, False),
    ("hold not over", run_at(1, "hold", target=(4, 0, -3, 0), hold_until_s=5.0),
     at(4.5, 4, 0, -3), "hold", 1, None, None, False),
    ("hold over: DO item reported", run_at(1, "hold", target=(4, 0, -3, 0), hold_until_s=5.0),
     at(5.0, 4, 0, -3), "go", 3, 2, 3, False),
    ("loiter within WP radius is not there", run_at(3, target=(4, 4, -3, 0)),
     at(6, 4, 3.0, -3), "go", 3, None, None, False),
    ("loiter over the point: hold", run_at(3, target=(4, 4, -3, 0)), at(7, 4, 3.9, -3), "hold",
     3, None, None, False),
    ("loiter over: unknown skipped, land begins", run_at(3, "hold", target=(4, 4, -3, 0),
     hold_until_s=8.0), at(8, 4, 4, -3), "land", 5, 4, 5, False),
    ("landing", run_at(5, "land", target=(4, 4, -3, 0)), at(9, 4, 4, -1), "land", 5, None, None,
     False),
    ("landed: finished", run_at(5, "land", target=(4, 4, -3, 0)), at(10, 4, 4, 0, True), "done",
     6, 5, None, True),
]  # fmt: skip


@pytest.mark.quick
@pytest.mark.parametrize("row", ROWS, ids=[r[0] for r in ROWS])
def test_transition(row: tuple) -> None:  # type: ignore[type-arg]
    _, run, observed, phase, index, reached, current, finished = row
    if run.target is not None:
        from sim.autopilot.guidance import Pose

        run = MissionRun(run.steps, run.index, run.radius_m, run.phase, Pose(*run.target),
                         run.hold_until_s)  # fmt: skip
    nxt, progress = advance(run, observed, 0.1)
    assert (nxt.phase, nxt.index) == (phase, index)
    assert (progress.reached, progress.current, progress.finished) == (reached, current, finished)


@pytest.mark.quick
def test_speed_change_and_legs() -> None:
    run, _ = advance(start(STEPS, 0, 2.0), at(0, landed=True), 0.1)
    assert leg(run).kind == "climb" and leg(run).target is not None
    assert leg(run).target.down_m == -3.0  # type: ignore[union-attr]
    run = MissionRun(run.steps, 1, 2.0, "hold", run.target, 1.0)
    run, progress = advance(run, at(1.0, 4, 0, -3), 0.1)
    assert progress.reached == 2 and progress.completed == 1
    assert leg(run) == ("fly", run.target, 2.0)  # DO_CHANGE_SPEED's 2 m/s from then on


@pytest.mark.quick
def test_start_at_a_later_item_and_the_end_holds() -> None:
    run = start(STEPS, 3, 2.0)
    run, progress = advance(run, at(0, 1, 1, -3), 0.1)
    assert progress.current == 3 and run.target == (4.0, 4.0, -3.0, 0.0)
    last = start((Step(0, WP, 1.0, 1.0, -2.0),), 0, 2.0)
    last, _ = advance(last, at(0, 0, 0, -2), 0.1)
    end, progress = advance(last, at(1, 1, 1, -2), 0.1)
    assert progress.finished and progress.reached == 0 and end.finished
    assert leg(end) == ("hold", (1.0, 1.0, -2.0, 0.0), None)
    assert advance(end, at(2, 1, 1, -2), 0.1) == (end, type(progress)())


@pytest.mark.quick
def test_rtl_item_waits_for_the_return() -> None:
    run = start((Step(0, RTL),), 0, 2.0)
    run, _ = advance(run, at(0, 3, 3, -5), 0.1)
    assert run.phase == "rtl" and leg(run).kind == "rtl"
    assert advance(run, at(1, 0, 0, 0, True), 0.1)[0].phase == "rtl"
    assert advance(run, at(1, 0, 0, 0, True), 0.1, rtl_done=True)[0].finished
