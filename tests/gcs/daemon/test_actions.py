"""The daemon's action waiter: a supervisor's cancel and the flight's end in the same step."""

from __future__ import annotations

import asyncio

import pytest

from gcs.daemon.service import await_action


async def _slow() -> None:
    await asyncio.sleep(10.0)


async def _loop(actions: asyncio.Queue[asyncio.Task[None]], outcomes: list[bool]) -> None:
    while True:  # like the daemon's actions loop: one action at a time, forever
        outcomes.append(await await_action(await actions.get()))


async def _test_a_finished_action_reports_done() -> None:
    async def quick() -> None:
        await asyncio.sleep(0)

    assert await await_action(asyncio.create_task(quick())) is True


async def _test_an_action_the_supervisor_cancels_reports_cancelled_and_the_loop_goes_on() -> None:
    actions: asyncio.Queue[asyncio.Task[None]] = asyncio.Queue()
    outcomes: list[bool] = []
    loop = asyncio.create_task(_loop(actions, outcomes))
    action = asyncio.create_task(_slow())
    await actions.put(action)
    await asyncio.sleep(0.01)
    action.cancel()
    await asyncio.sleep(0.01)
    assert outcomes == [False] and not loop.done()
    loop.cancel()
    with pytest.raises(asyncio.CancelledError):
        await loop


async def _test_the_flight_ending_in_the_step_the_supervisor_cancels_ends_the_loop() -> None:
    for steps in range(6):  # the supervisor's cancel, then the loop's, a few steps apart
        actions: asyncio.Queue[asyncio.Task[None]] = asyncio.Queue()
        loop = asyncio.create_task(_loop(actions, []))
        action = asyncio.create_task(_slow())
        await actions.put(action)
        await asyncio.sleep(0.01)
        action.cancel()  # the supervisor cancels the action ...
        for _ in range(steps):
            await asyncio.sleep(0)
        loop.cancel()  # ... and the TaskGroup cancels the loop (the flight is over)
        await asyncio.wait([loop], timeout=2.0)  # it used to wait for the next action forever
        assert loop.cancelled(), f"the actions loop swallowed its cancellation ({steps} steps)"
        assert action.cancelled()


async def _test_the_loop_cancelled_mid_action_cancels_the_action() -> None:
    actions: asyncio.Queue[asyncio.Task[None]] = asyncio.Queue()
    loop = asyncio.create_task(_loop(actions, []))
    action = asyncio.create_task(_slow())
    await actions.put(action)
    await asyncio.sleep(0.01)
    loop.cancel()
    with pytest.raises(asyncio.CancelledError):
        await loop
    await asyncio.sleep(0)
    assert action.cancelled()


def test_a_finished_action_reports_done() -> None:
    asyncio.run(_test_a_finished_action_reports_done())


def test_an_action_the_supervisor_cancels_reports_cancelled_and_the_loop_goes_on() -> None:
    asyncio.run(_test_an_action_the_supervisor_cancels_reports_cancelled_and_the_loop_goes_on())


def test_the_flight_ending_in_the_step_the_supervisor_cancels_ends_the_loop() -> None:
    asyncio.run(_test_the_flight_ending_in_the_step_the_supervisor_cancels_ends_the_loop())


def test_the_loop_cancelled_mid_action_cancels_the_action() -> None:
    asyncio.run(_test_the_loop_cancelled_mid_action_cancels_the_action())
