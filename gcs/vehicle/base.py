"""What both backends share: event and telemetry fan-out, the setpoint watchdog, and the
context-manager exit that commands the safe action.

:class:`SetpointWatchdog` is pure (the caller's clock): the service's own guard against a
stalled producer, needed because a stream owner (our task, or MAVSDK's thread) would
otherwise repeat the last setpoint forever.
"""

from __future__ import annotations

import asyncio
import logging
import math
import time
from collections.abc import AsyncIterator, Callable, Coroutine
from contextlib import AsyncExitStack
from types import TracebackType
from typing import Any, Generic, Self, TypeVar

from control.signals import Setpoint, Telemetry
from gcs.vehicle.config import VehicleConfig
from gcs.vehicle.port import (
    AutopilotKind,
    CommandRejected,
    ConnectTimeout,
    EventKind,
    ModeChangeTimeout,
    NotReadyToArm,
    VehicleError,
    VehicleEvent,
    VehicleInfo,
    VehicleTelemetry,
)
from gcs.vehicle.state import TelemetryState

__all__ = ["ZERO", "Broadcast", "SetpointWatchdog", "VehicleBase", "clean_setpoint"]

log = logging.getLogger("gcs.vehicle")
T = TypeVar("T")
ZERO = Setpoint()


def clean_setpoint(sp: Setpoint) -> Setpoint:
    """Non-finite fields become 0 (a broken producer must not command NaN)."""
    values = (sp.forward_m_s, sp.right_m_s, sp.down_m_s, sp.yaw_rate_rad_s)
    if all(math.isfinite(v) for v in values):
        return sp
    return Setpoint(*(v if math.isfinite(v) else 0.0 for v in values))


_PRESTREAM_MARGIN_S = 0.25  # wall seconds


class Broadcast(Generic[T]):
    """One producer, any number of async-iterating subscribers, each with its own queue.

    ``maxsize`` 1 means newest-wins (telemetry); larger queues drop their oldest item.
    """

    def __init__(self, maxsize: int) -> None:
        self.maxsize = maxsize
        self._queues: set[asyncio.Queue[T]] = set()

    def publish(self, item: T) -> None:
        for q in self._queues:
            if q.full():
                q.get_nowait()
            q.put_nowait(item)

    async def subscribe(self) -> AsyncIterator[T]:
        q: asyncio.Queue[T] = asyncio.Queue(self.maxsize)
        self._queues.add(q)
        try:
            while True:
                yield await q.get()
        finally:
            self._queues.discard(q)


class SetpointWatchdog:
    """Zero velocity once ``set`` has not been called for ``timeout_s``; hold after more.

    The caller passes wall instants (``time.monotonic()``); the timeouts are the
    autopilot's seconds: each wall interval counts ``rate()`` autopilot seconds (the
    autopilot's measured clock rate, as for the heartbeat-loss check), so a SITL at 4x
    flies 0.5 s of its own time on a stale setpoint, not 2 s. Without ``rate`` it is 1."""

    def __init__(
        self, timeout_s: float, hold_after_s: float | None, rate: Callable[[], float] | None = None
    ) -> None:
        self.timeout_s = timeout_s
        self.hold_after_s = hold_after_s
        self.rate = rate
        self.setpoint = ZERO
        self.set_s = -math.inf  # on the watchdog's clock (autopilot seconds)
        self._stale = False
        self._held = False
        self._wall_s: float | None = None  # the newest wall instant seen
        self._clock_s = 0.0  # autopilot seconds counted up to it

    def clock(self, now_s: float) -> float:
        """The wall instant ``now_s`` on the watchdog's clock (never runs backwards)."""
        if self._wall_s is None:
            self._wall_s = now_s
        elif now_s > self._wall_s:
            rate = self.rate() if self.rate is not None else 1.0
            if not (math.isfinite(rate) and rate > 0):
                rate = 1.0
            self._clock_s += (now_s - self._wall_s) * rate
            self._wall_s = now_s
        return self._clock_s

    def age(self, now_s: float) -> float:
        """Autopilot seconds since the last ``set`` (or ``restart``)."""
        return self.clock(now_s) - self.set_s

    def set(self, sp: Setpoint, now_s: float) -> None:
        self.setpoint, self.set_s = clean_setpoint(sp), self.clock(now_s)
        self._stale = self._held = False

    def restart(self, now_s: float) -> None:
        """The stream starts (again): the current setpoint counts as fresh."""
        self.set_s, self._stale, self._held = self.clock(now_s), False, False

    def current(self, now_s: float) -> tuple[Setpoint, EventKind | None]:
        """What to send now, and the watchdog event this call causes (at most one)."""
        age = self.age(now_s)
        if age <= self.timeout_s:
            return self.setpoint, None
        if not self._stale:
            self._stale = True
            return ZERO, EventKind.SETPOINT_STALE
        if self.hold_after_s is not None and age > self.hold_after_s and not self._held:
            self._held = True
            return ZERO, EventKind.SETPOINT_HOLD
        return ZERO, None


class VehicleBase:
    """Shared machinery; subclasses implement the port's commands and ``_open``/``_close``."""

    def __init__(self, config: VehicleConfig) -> None:
        self.config = config
        self._events: Broadcast[VehicleEvent] = Broadcast(256)
        self.state = TelemetryState(config.link_timeout_s, config.clock_speed)
        self.watchdog = SetpointWatchdog(
            config.setpoint_timeout_s, config.stale_hold_after_s, lambda: self.state.rate
        )
        self._telemetry: Broadcast[VehicleTelemetry] = Broadcast(1)
        self._streaming = False
        # our landing is on its way with the caller's setpoints (land(centring=True)): a
        # stale stream then goes on at zero velocity and commands no hold of its own
        self._landing = False
        self._stream_started_s = math.inf  # when the autopilot began to hear our stream
        self._stack = AsyncExitStack()
        self._tg: asyncio.TaskGroup | None = None
        self._tasks: set[asyncio.Task[None]] = set()

    async def _start_tasks(self) -> None:
        """Enter this link's task group (on ``_stack``; closing the stack cancels its tasks)."""
        self._tg = await self._stack.enter_async_context(asyncio.TaskGroup())
        self._stack.push_async_callback(self._cancel_tasks)

    def _spawn(self, coro: Coroutine[Any, Any, None], name: str) -> None:
        assert self._tg is not None, "open the vehicle with async with first"
        task = self._tg.create_task(coro, name=f"vehicle {name}")
        self._tasks.add(task)
        task.add_done_callback(self._tasks.discard)

    async def _cancel_tasks(self) -> None:
        for task in tuple(self._tasks):
            task.cancel()

    def events(self) -> AsyncIterator[VehicleEvent]:
        return self._events.subscribe()

    def telemetry(self) -> AsyncIterator[VehicleTelemetry]:
        return self._telemetry.subscribe()

    @property
    def info(self) -> VehicleInfo | None:
        return self.state.info

    @property
    def latest(self) -> Telemetry:
        return self.state.snapshot(time.monotonic()).telemetry

    def snapshot(self) -> VehicleTelemetry:
        return self.state.snapshot(time.monotonic())

    @property
    def streaming(self) -> bool:
        return self._streaming

    @property
    def prestream_s(self) -> float:
        """Wall seconds to stream before asking PX4 for OFFBOARD: ``offboard_prestream_s`` of
        the autopilot's time, plus a margin for its count, which begins a link latency and
        a stream period after ours."""
        return self.config.offboard_prestream_s / self.state.rate + _PRESTREAM_MARGIN_S

    @property
    def link_timeout_s(self) -> float:
        """Silence (the autopilot's seconds) after which the link counts as lost."""
        return self.state.link_timeout_s

    def set_link_timeout(self, seconds: float) -> None:
        """Align link-loss detection (e.g. with the autopilot's own setpoint-loss timeout)."""
        if not (math.isfinite(seconds) and seconds > 0):
            raise ValueError(f"link timeout {seconds!r}: must be > 0 s")
        self.state.link_timeout_s = seconds

    def in_external_mode(self) -> bool:
        """The autopilot is in the mode that obeys our setpoints (OFFBOARD / GUIDED)."""
        return self.state.mode in ("OFFBOARD", "GUIDED")

    def _armed(self) -> bool:
        return self.state.armed

    def _kind(self) -> AutopilotKind:
        if self.state.info is None:
            raise ConnectTimeout("no autopilot HEARTBEAT yet: call wait_connected first")
        return self.state.info.autopilot

    def _on_state_message(self, msg: Any, now: float) -> None:
        """Feed one decoded message to the state; emit its events, publish telemetry."""
        for event in self.state.on_message(msg, now):
            self._emit(event)
        info = self.state.info
        position = msg.get_type() == "LOCAL_POSITION_NED"
        if position and info is not None and msg.get_srcSystem() == info.system_id:
            self._telemetry.publish(self.state.snapshot(now))

    def _check_link(self, now: float) -> None:
        events = self.state.check_link(now)
        for event in events:
            self._emit(event)
        if events:
            self._telemetry.publish(self.state.snapshot(now))

    async def _wait_until(self, predicate: Callable[[], bool], timeout_s: float) -> None:
        async with asyncio.timeout(timeout_s):
            while not predicate():
                await asyncio.sleep(0.01)

    async def _confirm(self, predicate: Callable[[], bool], what: str) -> None:
        """Wait for the HEARTBEAT to show what was accepted; ModeChangeTimeout if it never does."""
        try:
            await self._wait_until(predicate, self.config.mode_confirm_s)
        except TimeoutError:
            raise ModeChangeTimeout(
                f"{what} accepted but not shown by the HEARTBEAT in "
                f"{self.config.mode_confirm_s:g} s "
                f"(mode {self.state.mode or '?'}, armed {self.state.armed})"
            ) from None

    async def _wait_ready(self, *, position: bool, prearm: bool) -> None:
        """Never arm before the autopilot says it may (see ``TelemetryState.readiness``):
        real firmware refuses GUIDED until its EKF uses GPS (ArduPilot, ~45 s after boot)
        and arming until its pre-arm checks pass; asking earlier only collects refusals.
        Waits up to ``ready_timeout_s`` of the autopilot's time, then NotReadyToArm."""
        timeout_s = self.config.ready_timeout_s / self.state.rate
        deadline = time.monotonic() + timeout_s
        while (why := self.state.readiness(position=position, prearm=prearm)) is not None:
            now = time.monotonic()
            if now > deadline:
                said = self.state.prearm_failures(now)
                text = f"not ready to arm after {timeout_s:.1f} s: {why}"
                raise NotReadyToArm(text + (f"; {'; '.join(said)}" if said else ""))
            await asyncio.sleep(0.05)

    def _arm_refused(self, exc: CommandRejected) -> CommandRejected:
        """The refusal, with the autopilot's own reasons (its pre-arm STATUSTEXTs) in the
        same line."""
        said = self.state.prearm_failures(time.monotonic())
        if not said:
            return exc
        return CommandRejected(exc.command, exc.result, f"{exc} ({'; '.join(said)})")

    async def _wait_connected(self, timeout_s: float) -> VehicleInfo:
        try:
            ready = lambda: self.state.info is not None and self.state.position_updates > 0  # noqa: E731
            await self._wait_until(ready, timeout_s)
        except TimeoutError:
            info, url = self.state.info, self.config.url
            if info is None:
                what = f"no autopilot heartbeat and telemetry on {url} in {timeout_s:g} s"
            else:  # ArduPilot sends no local position until its EKF uses GPS
                what = (
                    f"{info.autopilot.value} system {info.system_id} heard on {url} but no "
                    f"LOCAL_POSITION_NED in {timeout_s:.1f} s (ArduPilot sends none until its "
                    "EKF has a position, about 45 s after boot)"
                )
            raise ConnectTimeout(what) from None
        assert self.state.info is not None
        return self.state.info

    def _emit(self, event: VehicleEvent) -> None:
        level = logging.WARNING if event.kind in _WARN else logging.INFO
        log.log(level, "vehicle %s: %s", event.kind.value, event.text)
        if event.kind is EventKind.LINK_BACK:
            # the autopilot heard none of our stream during the outage: PX4 wants it again
            # for offboard_prestream_s before it accepts OFFBOARD
            self._stream_started_s = event.t_s
        self._events.publish(event)

    async def _open(self) -> None:
        raise NotImplementedError

    async def _close(self) -> None:
        raise NotImplementedError

    async def hold(self) -> None:
        raise NotImplementedError

    async def land(self, centring: bool = False) -> None:
        raise NotImplementedError

    async def __aenter__(self) -> Self:
        try:
            await self._open()
        except BaseException:
            await self._stack.aclose()
            raise
        return self

    async def __aexit__(
        self, et: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None
    ) -> None:
        try:
            if et is not None and self._armed():
                await self._safe_action()
        finally:
            await self._close()

    async def _safe_action(self) -> None:
        action = self.config.safe_action
        log.warning("vehicle: exceptional exit, commanding %s", action)
        try:
            async with asyncio.timeout(self.config.safe_exit_timeout_s):
                await (self.land() if action == "land" else self.hold())
        except (TimeoutError, VehicleError) as exc:
            log.error("vehicle: safe action %s failed on exit: %r", action, exc)


_WARN = frozenset(
    {EventKind.FAILSAFE, EventKind.LINK_LOST, EventKind.SETPOINT_STALE, EventKind.SETPOINT_HOLD,
     EventKind.GARBAGE}
)  # fmt: skip
