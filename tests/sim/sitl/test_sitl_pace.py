"""The SITL's pacing: on time it sleeps until the tick is due; behind by more than a tick it
moves its schedule on instead of racing (a burst of simulated seconds in a fraction of a
wall second fired PX4's offboard-loss failsafe in the fault campaign whenever the cameras
stopped rendering on a loaded machine)."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from sim.sitl.process import pace

TICK = 1.0 / 180.0  # 90 Hz at speed 2


@pytest.mark.parametrize(
    ("now", "sleep", "wall0"),
    [
        (100.0 + 10 * TICK - 0.002, 0.002, 100.0),  # early: sleep until due
        (100.0 + 10 * TICK, 0.0, 100.0),  # exactly due
        (100.0 + 10.5 * TICK, 0.0, 100.0),  # half a tick late: caught up by the next
        (100.0 + 13 * TICK, 0.0, 100.0 + 3 * TICK),  # three late: the schedule moves on
        (105.0, 0.0, 105.0 - 10 * TICK),  # five seconds late (a stalled machine)
    ],
    ids=["early", "due", "half-late", "three-late", "stalled"],
)
def test_the_pacing_table(now: float, sleep: float, wall0: float) -> None:
    got_sleep, got_wall0 = pace(100.0, 10, TICK, now)
    assert got_sleep == pytest.approx(sleep, abs=1e-9)
    assert got_wall0 == pytest.approx(wall0, abs=1e-9)


@given(st.lists(st.floats(0.0, 0.2), min_size=1, max_size=300))
def test_simulated_time_never_outruns_the_wall_by_more_than_a_tick(works: list[float]) -> None:
    """Whatever each tick costs, the ticks run after a stall are at most one tick's worth
    ahead of the wall clock's pace: no burst."""
    wall0, now = 0.0, 0.0
    for tick, work in enumerate(works, start=1):
        now += work
        sleep, wall0 = pace(wall0, tick, TICK, now)
        assert now - (wall0 + tick * TICK) <= TICK + 1e-9  # never more than a tick behind
        now += sleep
