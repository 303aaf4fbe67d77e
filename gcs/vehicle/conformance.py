"""The conformance checker every :class:`~gcs.vehicle.port.Vehicle` backend must pass.

``await check_vehicle(vehicle, sitl)`` flies the bundled SITL through the port and checks
what the port promises, against the SITL's ground truth:

1. connects and identifies the autopilot kind; telemetry flows;
2. takes off to 1.5 m; a refused command (disarm in flight) raises CommandRejected with
   its MAV_RESULT and changes nothing;
3. velocity control (OFFBOARD / GUIDED) confirmed; 1 m/s forward for 3 s moves ~3 m (by
   telemetry and by the SITL's ground truth);
4. the setpoint watchdog: a producer that goes silent gets SETPOINT_STALE and the vehicle
   stops;
5. LANDING_TARGET is sent in the autopilot's frame (``sitl.landing_target_ok`` checks
   what arrived, when the harness can see it);
6. hold is confirmed; the link is cut (``sitl.pause``) → LINK_LOST and ``link_ok`` False;
   restored (``sitl.resume``) → LINK_BACK and ``link_ok`` True;
7. lands, on the ground and disarmed.

Times in the checks are simulated seconds, converted with ``sitl.speed``.
"""

from __future__ import annotations

import asyncio
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from control.signals import Setpoint
from gcs.vehicle.port import (
    AutopilotKind,
    CommandRejected,
    EventKind,
    LandedState,
    LandingTargetBody,
    Vehicle,
    VehicleEvent,
)

__all__ = ["ConformanceError", "SitlHarness", "check_vehicle"]

_REFUSALS = (1, 2, 3, 4)  # TEMPORARILY_REJECTED, DENIED, UNSUPPORTED, FAILED


class ConformanceError(AssertionError):
    pass


@dataclass
class SitlHarness:
    """What the checker may do to and learn from the SITL behind the vehicle."""

    personality: AutopilotKind
    truth_path: Path
    speed: float
    pause: Callable[[], None]  # cut the link (e.g. SIGSTOP the SITL)
    resume: Callable[[], None]
    landing_target_ok: Callable[[], bool] | None = None
    link_timeout_s: float = 1.0  # the vehicle's configured link_timeout_s
    log: list[str] = field(default_factory=list)

    def wall(self, sim_s: float) -> float:
        return sim_s / self.speed

    def truth_pose(self) -> dict[str, object]:
        for line in reversed(self.truth_path.read_text().splitlines()):
            if line.endswith("}"):
                record = json.loads(line)
                if record.get("kind") == "pose":
                    return dict(record)
        raise ConformanceError("the SITL wrote no pose to its truth file")


def _check(ok: bool, what: str) -> None:
    if not ok:
        raise ConformanceError(what)


class _Events:
    """Collects the vehicle's events in the background."""

    def __init__(self, vehicle: Vehicle) -> None:
        self.seen: list[VehicleEvent] = []
        self._vehicle = vehicle

    async def run(self) -> None:
        async for event in self._vehicle.events():
            self.seen.append(event)

    async def wait(self, kind: EventKind, after_s: float, timeout_s: float) -> VehicleEvent:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            for event in self.seen:
                if event.kind is kind and event.t_s >= after_s:
                    return event
            await asyncio.sleep(0.02)
        kinds = [e.kind.value for e in self.seen[-10:]]
        raise ConformanceError(f"no {kind.value} event in {timeout_s:.1f} s (last: {kinds})")


async def _wait(pred: Callable[[], bool], timeout_s: float, what: str) -> None:
    deadline = time.monotonic() + timeout_s
    while not pred():
        if time.monotonic() > deadline:
            raise ConformanceError(f"timed out after {timeout_s:.1f} s waiting for {what}")
        await asyncio.sleep(0.02)


async def _stream(vehicle: Vehicle, sp: Setpoint, wall_s: float) -> None:
    end = time.monotonic() + wall_s
    while time.monotonic() < end:
        vehicle.set_velocity(sp)
        await asyncio.sleep(0.03)


async def check_vehicle(vehicle: Vehicle, sitl: SitlHarness) -> None:
    """Run every check (see the module docstring); ConformanceError says which failed."""
    events = _Events(vehicle)
    async with asyncio.TaskGroup() as tg:
        collector = tg.create_task(events.run(), name="conformance events")
        try:
            await _connect(vehicle, sitl)
            await _take_off(vehicle, sitl)
            await _velocity(vehicle, sitl)
            await _watchdog(vehicle, sitl, events)
            await _landing_target(vehicle, sitl)
            await _link_loss(vehicle, sitl, events)
            await _land(vehicle, sitl)
        finally:
            collector.cancel()


async def _connect(vehicle: Vehicle, sitl: SitlHarness) -> None:
    info = await vehicle.wait_connected(15.0)
    _check(
        info.autopilot is sitl.personality, f"autopilot {info.autopilot}, not {sitl.personality}"
    )
    _check(info.system_id == 1 and info.component_id == 1, f"autopilot ids {info}")
    first = await asyncio.wait_for(anext(aiter(vehicle.telemetry())), 2.0)
    t = first.telemetry
    _check(math.isfinite(t.altitude_m) and t.link_ok and not t.armed, f"first telemetry {t}")
    _check(first.landed_state is LandedState.ON_GROUND, f"landed state {first.landed_state}")


async def _take_off(vehicle: Vehicle, sitl: SitlHarness) -> None:
    await vehicle.take_off(1.5)
    await _wait(lambda: vehicle.latest.altitude_m > 1.4, sitl.wall(20.0), "1.4 m")
    await asyncio.sleep(sitl.wall(2.0))
    t = vehicle.latest
    _check(abs(t.altitude_m - 1.5) < 0.2 and t.armed and t.in_air, f"after take-off {t}")
    try:
        await vehicle.disarm()
    except CommandRejected as exc:
        _check(exc.result in _REFUSALS, f"rejection carries MAV_RESULT {exc.result}")
    else:
        raise ConformanceError("disarming in flight was not refused")
    _check(vehicle.latest.armed, "still armed after the refused disarm")


async def _velocity(vehicle: Vehicle, sitl: SitlHarness) -> None:
    await vehicle.start_velocity_control()
    external = "OFFBOARD" if sitl.personality is AutopilotKind.PX4 else "GUIDED"
    _check(vehicle.snapshot().mode == external, f"mode {vehicle.snapshot().mode}")
    _check(vehicle.streaming, "streaming after start_velocity_control")
    north0, truth0 = vehicle.latest.north_m, sitl.truth_pose()["pos_ned_m"]
    await _stream(vehicle, Setpoint(forward_m_s=1.0), sitl.wall(3.0))
    await _stream(vehicle, Setpoint(), sitl.wall(3.0))
    moved = vehicle.latest.north_m - north0
    truth1 = sitl.truth_pose()["pos_ned_m"]
    assert isinstance(truth0, list) and isinstance(truth1, list)
    truth_moved = float(truth1[0]) - float(truth0[0])
    sitl.log.append(f"moved {moved:.2f} m (truth {truth_moved:.2f} m)")
    _check(abs(moved - 3.0) < 0.6, f"1 m/s for 3 s moved {moved:.2f} m by telemetry")
    _check(
        abs(truth_moved - moved) < 0.3, f"truth moved {truth_moved:.2f} m, telemetry {moved:.2f}"
    )


async def _watchdog(vehicle: Vehicle, sitl: SitlHarness, events: _Events) -> None:
    start = time.monotonic()
    vehicle.set_velocity(Setpoint(forward_m_s=0.5))
    await events.wait(EventKind.SETPOINT_STALE, start, 2.0)  # the producer went silent
    await asyncio.sleep(sitl.wall(3.0))
    t = vehicle.latest
    _check(math.hypot(t.v_forward_m_s, t.v_right_m_s) < 0.15, f"watchdog did not stop: {t}")


async def _landing_target(vehicle: Vehicle, sitl: SitlHarness) -> None:
    for _ in range(5):
        await vehicle.send_landing_target(LandingTargetBody(0.4, -0.2, 1.5))
        await asyncio.sleep(0.05)
    if sitl.landing_target_ok is not None:
        await _wait(sitl.landing_target_ok, 2.0, "the SITL to accept LANDING_TARGET")


async def _link_loss(vehicle: Vehicle, sitl: SitlHarness, events: _Events) -> None:
    await vehicle.hold()
    _check(not vehicle.streaming, "hold stops the stream")
    hold = "AUTO.LOITER" if sitl.personality is AutopilotKind.PX4 else "BRAKE"
    _check(vehicle.snapshot().mode in (hold, "LOITER"), f"hold mode {vehicle.snapshot().mode}")
    cut = time.monotonic()
    sitl.pause()
    try:
        await events.wait(EventKind.LINK_LOST, cut, sitl.link_timeout_s + 2.0)
        _check(not vehicle.latest.link_ok, "link_ok False while the link is cut")
    finally:
        sitl.resume()
    back = time.monotonic()
    await events.wait(EventKind.LINK_BACK, back, 3.0)
    await _wait(lambda: vehicle.latest.link_ok, 1.0, "link_ok again")


async def _land(vehicle: Vehicle, sitl: SitlHarness) -> None:
    await vehicle.land()
    on_ground = lambda: vehicle.snapshot().landed_state is LandedState.ON_GROUND  # noqa: E731
    await _wait(on_ground, sitl.wall(30.0), "on the ground")
    await vehicle.disarm()
    await _wait(lambda: not vehicle.latest.armed, sitl.wall(10.0), "disarmed")
    _check(not vehicle.latest.in_air, "not in air after landing")
