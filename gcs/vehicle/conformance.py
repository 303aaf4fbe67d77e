"""The conformance checker every :class:`~gcs.vehicle.port.Vehicle` backend must pass.

``await check_vehicle(vehicle, sitl)`` flies a SITL (the bundled one, or real firmware)
through the port and checks what the port promises, against the SITL's ground truth:

1. connects and identifies the autopilot kind; telemetry flows;
2. takes off to 1.5 m; a refused command (disarm in flight) raises CommandRejected with
   its MAV_RESULT and changes nothing;
3. velocity control (OFFBOARD / GUIDED) confirmed; 1 m/s forward for 3 s moves ~3 m along
   the heading (by telemetry and by the SITL's ground truth);
4. the setpoint watchdog: a producer that goes silent gets SETPOINT_STALE and the vehicle
   stops (by the ground truth);
5. LANDING_TARGET is sent in the autopilot's frame (``sitl.landing_target_ok`` checks
   what arrived, when the harness can see it);
6. hold is confirmed; the link is cut (``sitl.pause``) → LINK_LOST and ``link_ok`` False;
   restored (``sitl.resume``) → LINK_BACK and ``link_ok`` True;
7. lands, on the ground and disarmed;
8. the autopilot said something in words meanwhile (STATUSTEXT, or PX4's EVENTs decoded
   against its metadata), and no event was missing from the metadata.

Times in the checks are the autopilot's seconds: durations are waited on its own clock
(``time_boot_ms``), deadlines converted at the slower of ``sitl.speed`` and the measured
rate. Ground truth is whatever ``sitl.truth`` returns: the bundled SITL's truth file
(:func:`truth_file`), or a real firmware's simulator state (``gcs.firmware.truth``).
"""

from __future__ import annotations

import asyncio
import json
import math
import statistics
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

__all__ = [
    "ConformanceError", "SitlHarness", "TruthPose", "check_vehicle", "read_truth_record",
    "truth_file",
]  # fmt: skip

_REFUSALS = (1, 2, 3, 4)  # TEMPORARILY_REJECTED, DENIED, UNSUPPORTED, FAILED


class ConformanceError(AssertionError):
    pass


@dataclass(frozen=True)
class TruthPose:
    """Where the simulator has the vehicle: metres from a fixed point of its choice (NED)."""

    pos_ned_m: tuple[float, float, float]
    vel_ned_m_s: tuple[float, float, float]


TruthSource = Callable[[], TruthPose]
"""The newest ground truth; raises ConformanceError when there is none (yet)."""


def read_truth_record(path: Path) -> dict[str, object]:
    """The newest ``pose`` record of the bundled SITL's JSON-lines truth file."""
    for line in reversed(path.read_text().splitlines()):
        if line.endswith("}"):
            record = json.loads(line)
            if record.get("kind") == "pose":
                return dict(record)
    raise ConformanceError("the SITL wrote no pose to its truth file")


def truth_file(path: Path) -> TruthSource:
    """Ground truth from the bundled SITL's truth file (``helipad sitl --truth``)."""

    def pose() -> TruthPose:
        record = read_truth_record(path)
        pos, vel = record["pos_ned_m"], record["vel_ned_m_s"]
        assert isinstance(pos, list) and isinstance(vel, list)
        n, e, d = (float(v) for v in pos)
        vn, ve, vd = (float(v) for v in vel)
        return TruthPose((n, e, d), (vn, ve, vd))

    return pose


@dataclass
class SitlHarness:
    """What the checker may do to and learn from the SITL behind the vehicle."""

    personality: AutopilotKind
    truth: TruthSource
    speed: float
    pause: Callable[[], None]  # cut the link (e.g. SIGSTOP the SITL)
    resume: Callable[[], None]
    landing_target_ok: Callable[[], bool] | None = None
    link_timeout_s: float = 1.0  # the vehicle's configured link_timeout_s
    system_id: int = 1  # the autopilot's (PX4 SITL instance N is N + 1)
    # how far from 3 m the 3 s at 1 m/s may end (PX4 SIH's velocity loop reaches only about
    # 0.85 m/s: 1.5-4.3 m measured)
    move_tolerance_m: float = 0.6
    altitude_tolerance_m: float = 0.2  # of the 1.5 m take-off, 2 s after reaching 1.4 m
    truth_tolerance_m: float = 0.3  # how far telemetry's move may differ from the truth's
    # how fast the vehicle may still move once the watchdog stopped it, by its telemetry's
    # speed and by the truth's mean speed over STOP_WINDOW_S (None: the same). PX4 SIH
    # holds its estimate, not the truth, and its estimate wanders and jumps
    stop_tolerance_m_s: float = 0.15
    stop_truth_tolerance_m_s: float | None = None
    log: list[str] = field(default_factory=list)

    def wall(self, sim_s: float) -> float:
        return sim_s / self.speed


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


def _wall(vehicle: Vehicle, sitl: SitlHarness, sim_s: float) -> float:
    """Wall seconds for ``sim_s`` of the autopilot's time, for deadlines: at the measured
    clock rate when it is slower than the nominal speed (a loaded machine; PX4's lockstep)."""
    rate = vehicle.snapshot().clock_rate
    return sim_s / (min(rate, sitl.speed) if math.isfinite(rate) and rate > 0 else sitl.speed)


async def _sim_sleep(
    vehicle: Vehicle, sitl: SitlHarness, sim_s: float, sp: Setpoint | None = None
) -> None:
    """Wait ``sim_s`` on the autopilot's own clock (its ``time_boot_ms``), streaming ``sp``
    meanwhile if given: a firmware that runs slower than its nominal speed gets the time
    the check promises, not less."""
    start = vehicle.latest.stamp_s
    bound = time.monotonic() + 4.0 * sitl.wall(sim_s) + 2.0
    while True:
        if sp is not None:
            vehicle.set_velocity(sp)
        now = vehicle.latest.stamp_s
        if not math.isfinite(start):
            start = now
        elif now - start >= sim_s:
            return
        if time.monotonic() > bound:
            raise ConformanceError(f"the autopilot's clock did not advance {sim_s:g} s")
        await asyncio.sleep(0.03 if sp is not None else 0.01)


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
            _said_in_words(events, sitl)
        finally:
            collector.cancel()


def _said_in_words(events: _Events, sitl: SitlHarness) -> None:
    """The autopilot told the pilot something in words during the flight (arming, take-off,
    landing), as STATUSTEXT or as PX4 events decoded against its metadata, and every event
    was in the metadata."""
    said = [e.text for e in events.seen if e.kind is EventKind.STATUSTEXT]
    _check(bool(said), "the autopilot said nothing in words (no STATUSTEXT, no decoded EVENT)")
    sitl.log.append(f"said: {' | '.join(dict.fromkeys(said))}")
    unknown = [text for text in said if text.endswith("(not in the metadata)")]
    _check(not unknown, f"events not in the metadata: {unknown[:3]}")


async def _connect(vehicle: Vehicle, sitl: SitlHarness) -> None:
    info = await vehicle.wait_connected(15.0)
    _check(
        info.autopilot is sitl.personality, f"autopilot {info.autopilot}, not {sitl.personality}"
    )
    ids = (info.system_id, info.component_id)
    _check(ids == (sitl.system_id, 1), f"autopilot ids {info}, not ({sitl.system_id}, 1)")
    async with asyncio.timeout(2.0):
        first = await anext(aiter(vehicle.telemetry()))
    t = first.telemetry
    _check(math.isfinite(t.altitude_m) and t.link_ok and not t.armed, f"first telemetry {t}")
    # EXTENDED_SYS_STATE may come after the first position (PX4 SIH just after boot)
    known = lambda: vehicle.snapshot().landed_state is not LandedState.UNDEFINED  # noqa: E731
    await _wait(known, _wall(vehicle, sitl, 2.0) + 1.0, "a landed state")
    landed = vehicle.snapshot().landed_state
    _check(landed is LandedState.ON_GROUND, f"landed state {landed}")


async def _take_off(vehicle: Vehicle, sitl: SitlHarness) -> None:
    ground = sitl.truth().pos_ned_m[2]
    await vehicle.take_off(1.5)
    await _wait(lambda: vehicle.latest.altitude_m > 1.4, _wall(vehicle, sitl, 20.0), "1.4 m")
    await _sim_sleep(vehicle, sitl, 2.0)
    t, up = vehicle.latest, ground - sitl.truth().pos_ned_m[2]
    sitl.log.append(f"took off: {t.altitude_m:.2f} m (truth {up:.2f} m)")
    tol = sitl.altitude_tolerance_m
    _check(abs(t.altitude_m - 1.5) < tol and t.armed and t.in_air, f"after take-off {t}")
    try:
        await vehicle.disarm()
    except CommandRejected as exc:
        sitl.log.append(f"disarm in flight refused: {exc}")
        _check(exc.result in _REFUSALS, f"rejection carries MAV_RESULT {exc.result}")
    else:
        raise ConformanceError("disarming in flight was not refused")
    _check(vehicle.latest.armed, "still armed after the refused disarm")


async def _velocity(vehicle: Vehicle, sitl: SitlHarness) -> None:
    await vehicle.start_velocity_control()
    external = "OFFBOARD" if sitl.personality is AutopilotKind.PX4 else "GUIDED"
    _check(vehicle.snapshot().mode == external, f"mode {vehicle.snapshot().mode}")
    _check(vehicle.streaming, "streaming after start_velocity_control")
    start, truth0 = vehicle.latest, sitl.truth()
    await _sim_sleep(vehicle, sitl, 3.0, Setpoint(forward_m_s=1.0))
    await _sim_sleep(vehicle, sitl, 3.0, Setpoint())
    end, truth1 = vehicle.latest, sitl.truth()
    # along the heading held (the bundled SITL faces north; real firmware where it booted)
    c, s = math.cos(start.yaw_rad), math.sin(start.yaw_rad)
    moved = (end.north_m - start.north_m) * c + (end.east_m - start.east_m) * s
    tn, te = (truth1.pos_ned_m[i] - truth0.pos_ned_m[i] for i in (0, 1))
    truth_moved = tn * c + te * s
    sitl.log.append(
        f"moved {moved:.2f} m (truth {truth_moved:.2f} m) heading "
        f"{math.degrees(start.yaw_rad):.0f} deg"
    )
    _check(
        abs(moved - 3.0) < sitl.move_tolerance_m, f"1 m/s for 3 s moved {moved:.2f} m by telemetry"
    )
    _check(
        abs(truth_moved - moved) < sitl.truth_tolerance_m,
        f"truth moved {truth_moved:.2f} m, telemetry {moved:.2f}",
    )


STOP_WINDOW_S = 3.0  # the truth's drift after the watchdog's stop is averaged over this
STOP_SAMPLES = 15  # telemetry's speed read this many times over the window


async def _watchdog(vehicle: Vehicle, sitl: SitlHarness, events: _Events) -> None:
    start = time.monotonic()
    vehicle.set_velocity(Setpoint(forward_m_s=1.0))
    await events.wait(EventKind.SETPOINT_STALE, start, 2.0)  # the producer went silent
    await _sim_sleep(vehicle, sitl, 2.0)
    # by telemetry's speed (what the autopilot holds to: the median of STOP_SAMPLES readings
    # over the next STOP_WINDOW_S, as one reading of a wandering estimate is noisy) and by
    # the truth's mean speed over the same window (what the vehicle did: an autopilot
    # holding a wandering estimate drifts back and forth with it, one flying on keeps going)
    before, t0 = sitl.truth(), vehicle.latest
    speeds = []
    for _ in range(STOP_SAMPLES):
        await _sim_sleep(vehicle, sitl, STOP_WINDOW_S / STOP_SAMPLES)
        speeds.append(math.hypot(vehicle.latest.v_forward_m_s, vehicle.latest.v_right_m_s))
    t, after = vehicle.latest, sitl.truth()
    drift = math.dist(after.pos_ned_m[:2], before.pos_ned_m[:2]) / STOP_WINDOW_S
    held = math.hypot(t.north_m - t0.north_m, t.east_m - t0.east_m) / STOP_WINDOW_S
    estimate = statistics.median(speeds)
    sitl.log.append(
        f"stopped: telemetry median {estimate:.2f} m/s (max {max(speeds):.2f}), over "
        f"{STOP_WINDOW_S:g} s the estimate {held:.2f} m/s and the truth {drift:.2f} m/s"
    )
    tol, truth_tol = (
        sitl.stop_tolerance_m_s,
        sitl.stop_truth_tolerance_m_s or sitl.stop_tolerance_m_s,
    )
    _check(estimate < tol and drift < truth_tol,
           f"watchdog did not stop: {estimate:.2f} m/s by telemetry's median (tolerance {tol:g}), "
           f"over {STOP_WINDOW_S:g} s {drift:.2f} m/s by the truth (tolerance {truth_tol:g}) "
           f"and {held:.2f} m/s by the estimated position; {t}")  # fmt: skip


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
    await _wait(on_ground, _wall(vehicle, sitl, 30.0), "on the ground")
    await vehicle.disarm()
    await _wait(lambda: not vehicle.latest.armed, _wall(vehicle, sitl, 10.0), "disarmed")
    _check(not vehicle.latest.in_air, "not in air after landing")
