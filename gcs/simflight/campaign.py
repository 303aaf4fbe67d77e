"""The fault campaign: the bundled SITL and the daemon, with faults on the wire between them.

Each :class:`Case` is a fault played once per flight (its length in the SITL's own
seconds, on the clock of its ground truth), at a seeded moment 3–15 simulated
seconds after the daemon first has the vehicle under velocity control (or, for the link
faults that last the whole flight, from the start): a MAVLink blackout, packet loss, delay
and jitter, duplication, reordering (``sim.faults.MavlinkRelay``), a camera stall or cut
(``sim.faults.MjpegRelay``), a SITL slower than the daemon expects, or an autopilot
restart. The link's delays, jitter and hold-backs are the SITL's seconds too (the relay
scales them by its measured pace). :func:`fly_case` flies one case, one personality, one
seed, and judges it from the SITL's ground truth and the daemon's own logs (:class:`CaseResult`):

- ``outcome``: ``pad`` (touched down on the box), ``failsafe`` (the autopilot's own failsafe
  landed it elsewhere), ``elsewhere``, ``none`` (never landed), ``restart`` (an autopilot
  restart reported as such, not as a landing);
- ``fights``: mode commands the daemon sent while the autopilot was in a LAND or RTL it had
  not been asked for, or in a hold it took after its own failsafe message (read from the
  ``.tlog``: what went on the wire), and ``resumed``: the supervisor left a failsafe or a
  foreign mode (only a person may make it);
- ``readable``: every line of the decision and event logs parses.

``bench/fault_campaign.py`` runs the table and writes ``docs/reliability.md``.
"""

from __future__ import annotations

import asyncio
import bisect
import contextlib
import json
import math
import os
import socket
import time
import traceback
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pymavlink import mavutil

from control.signals import Decision, Observation, Telemetry
from gcs.config import ServiceConfig, load_config
from gcs.daemon.service import ServiceOptions, ServiceResult, run_service
from gcs.simflight.fly import FlyOptions, SitlProcess, read_truth, service_config_for, sitl_command
from gcs.simflight.fly import touchdown_error as _touchdown
from gcs.supervisor import ModeKind, mode_kind
from gcs.vehicle.state import mode_name
from sim.closedloop.scenario import ScenarioConfig, draw_flight
from sim.faults import LinkFaults, MavlinkRelay, MjpegRelay, VideoMode

__all__ = ["CASES", "Case", "CaseResult", "fly_case", "sitl_clock_s"]

os.environ.setdefault("MAVLINK20", "1")


@dataclass(frozen=True)
class Case:
    name: str
    what: str
    link: LinkFaults = field(default_factory=LinkFaults)  # for the whole flight
    blackout_s: float = 0.0  # one MAVLink blackout, both ways, at the fault moment
    video: VideoMode | None = None  # both cameras, at the fault moment, for video_s
    video_s: float = 0.0
    sitl_rate: float = 1.0  # the SITL's speed as a fraction of what the daemon expects
    restart: bool = False  # the autopilot restarts at the fault moment
    patient: bool = False  # the autopilot's failsafe waits _PATIENT_S before it lands

    def sitl_args(self, personality: str) -> tuple[str, ...]:
        if not self.patient:
            return ()
        name = "COM_FAIL_ACT_T" if personality == "px4" else "FS_GCS_TIMEOUT"
        return ("--param", f"{name}={_PATIENT_S:g}")


_PATIENT_S = 15.0  # longer than the longest blackout: the outage, not the autopilot, decides


CASES: tuple[Case, ...] = (
    Case("baseline", "no fault"),
    Case("sitl-half-speed", "the SITL runs at half the speed the daemon expects", sitl_rate=0.5),
    Case("loss-5", "5 % of datagrams lost, each way", LinkFaults(loss=0.05)),
    Case("loss-20", "20 % lost, each way", LinkFaults(loss=0.20)),
    Case("loss-40", "40 % lost, each way", LinkFaults(loss=0.40)),
    Case("delay-200", "200 ms ± 20 ms delay, each way", LinkFaults(delay_s=0.2, jitter_s=0.02)),
    Case("duplicate-10", "10 % of datagrams duplicated", LinkFaults(duplicate=0.10)),
    Case("reorder-10", "10 % held back 30-120 ms (reordered)", LinkFaults(reorder=0.10)),
    *(
        Case(f"blackout-{s:g}", f"MAVLink blackout of {s:g} s, both ways", blackout_s=s)
        for s in (0.5, 1.0, 1.5, 2.0, 3.0, 5.0, 8.0, 10.0)
    ),
    *(
        Case(
            f"blackout-{s:g}-patient",
            f"blackout of {s:g} s, the autopilot's failsafe waiting {_PATIENT_S:g} s "
            "(PX4 COM_FAIL_ACT_T, ArduPilot FS_GCS_TIMEOUT)",
            blackout_s=s,
            patient=True,
        )
        for s in (5.0, 10.0)
    ),
    Case("video-stall-5", "both cameras stall 5 s", video="stall", video_s=5.0),
    Case("video-cut-5", "both cameras cut 5 s (refused)", video="dead", video_s=5.0),
    Case("autopilot-restart", "the autopilot process restarts mid-flight", restart=True),
)
_BY_NAME = {c.name: c for c in CASES}


@dataclass
class CaseResult:
    case: str
    personality: str
    seed: int
    outcome: str
    touchdown_error_m: float | None
    fights: int
    resumed: int
    readable: bool
    crashed: str | None  # a traceback's last line, if the daemon raised
    link_lost: int  # the daemon's link_lost events
    autopilot_failsafes: list[str] = field(default_factory=list)  # its ground-truth events
    mode_changes: list[str] = field(default_factory=list)  # the autopilot's, in order
    supervisor: str = ""
    supervisor_reason: str = ""
    fault_at_s: float | None = None  # when the fault was played (the daemon's clock)
    wall_s: float = 0.0

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


class _Watch:
    """Watches the daemon's events and ticks: when is it flying under velocity control."""

    def __init__(self) -> None:
        self.changed = asyncio.Event()
        self.velocity_since: float | None = None  # monotonic
        self.in_air = False
        self.stamps: list[tuple[float, float]] = []  # (monotonic, the autopilot's clock)
        self.first_stamp: float | None = None  # the autopilot's clock at the first tick
        self.seen: list[float] = []  # the monotonic time of each daemon event, in order

    def on_event(self, kind: str, message: str) -> None:
        self.seen.append(time.monotonic())
        if message.startswith("velocity control") and self.velocity_since is None:
            self.velocity_since = time.monotonic()
        self.changed.set()

    def daemon_s(self, result: ServiceResult, mono_s: float, speed: float) -> float:
        """A monotonic instant on the daemon's clock, through the nearest event before it."""
        i = max(0, bisect.bisect_right(self.seen, mono_s) - 1)
        if i >= len(result.events):
            return math.nan
        return float(result.events[i]["t_s"]) + (mono_s - self.seen[i]) * speed

    async def stop_after(self, limit_s: float, speed: float, stop: asyncio.Event) -> None:
        """Stop a flight that never ends (someone else's hold) once the autopilot's clock
        has run ``limit_s`` since the first tick: a wall-clock bound would cut a landing
        short on a loaded machine, where the SITL runs slower than ``speed``."""
        wall_limit = time.monotonic() + 4.0 * limit_s / speed  # a SITL that stopped
        while time.monotonic() < wall_limit:
            first = self.first_stamp
            if first is not None and self.stamps and self.stamps[-1][1] - first > limit_s:
                break
            await asyncio.sleep(0.5)
        stop.set()

    def on_tick(self, decision: Decision, obs: Observation | None, tel: Telemetry) -> None:
        self.in_air = tel.in_air
        if math.isfinite(tel.stamp_s) and (not self.stamps or tel.stamp_s > self.stamps[-1][1]):
            self.stamps = [*self.stamps[-200:], (time.monotonic(), tel.stamp_s)]
            if self.first_stamp is None:
                self.first_stamp = tel.stamp_s
        self.changed.set()

    def sitl_rate(self, nominal: float) -> float:
        """The SITL's simulated seconds per wall second over the last few seconds: a fault
        of S simulated seconds lasts S / rate wall seconds, however loaded the machine."""
        recent = [p for p in self.stamps if p[0] >= time.monotonic() - 3.0]
        if len(recent) < 2 or recent[-1][0] - recent[0][0] < 1.0:
            return nominal
        (m0, s0), (m1, s1) = recent[0], recent[-1]
        return max(0.05, (s1 - s0) / (m1 - m0))

    async def flying(self, timeout_s: float) -> bool:
        with contextlib.suppress(TimeoutError):
            async with asyncio.timeout(timeout_s):
                while self.velocity_since is None or not self.in_air:
                    self.changed.clear()
                    await self.changed.wait()
                return True
        return False


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


async def fly_case(
    case: Case | str,
    personality: str,
    seed: int,
    work: Path,
    *,
    speed: float = 2.0,
    max_flight_s: float = FlyOptions.max_flight_s,  # as helipad fly: 180 simulated s
    base: ServiceConfig | None = None,
) -> CaseResult:
    """Fly one case (see the module docstring); ``speed``: what the daemon expects."""
    c = _BY_NAME[case] if isinstance(case, str) else case
    work.mkdir(parents=True, exist_ok=True)
    started = time.monotonic()
    rng = np.random.default_rng([seed, 7919])
    fault_delay_s = float(rng.uniform(3.0, 15.0))  # simulated seconds into velocity control
    opts = FlyOptions(
        personality=personality, seed=seed, speed=speed * c.sitl_rate,
        sitl_args=c.sitl_args(personality),
    )  # fmt: skip
    setup = draw_flight(ScenarioConfig(), seed)
    pad_n, pad_e = ScenarioConfig().pad_center_ne_m
    daemon_port = _free_udp_port()
    truth_path = work / "truth.jsonl"
    cfg = base or load_config(None, {}, {"logging.root": str(work / "flights")})
    relay = await MavlinkRelay.start(daemon_port, c.link, rng)
    watch = _Watch()
    # the link's delays are the vehicle's seconds: at the SITL's pace, as measured
    relay.rate = lambda: watch.sitl_rate(opts.speed)
    result: ServiceResult | None = None
    crashed: str | None = None
    fault_at: list[float] = []
    command = sitl_command(opts, relay.port, truth_path, cfg.link.sysid)
    try:
        async with SitlProcess(command) as sitl:
            cams = [await MjpegRelay(sitl.urls[n]).start() for n in ("forward", "downward")]
            flying = service_config_for(
                cfg, daemon_port, {"forward": cams[0].url, "downward": cams[1].url}
            )
            stop = asyncio.Event()  # a flight that never ends (someone else's hold) is stopped
            service = ServiceOptions(
                speed=speed, seed=seed, max_flight_s=max_flight_s, on_event=watch.on_event,
                on_tick=watch.on_tick, stop=stop,
                pad_ne_m=(pad_n - setup.start_north_m, pad_e - setup.start_east_m),
            )  # fmt: skip
            play = _Player(c, relay, cams, sitl, watch, speed, fault_delay_s, fault_at,
                           truth_path)  # fmt: skip
            try:
                async with asyncio.TaskGroup() as tg:
                    daemon = tg.create_task(run_service(flying, service), name="daemon")
                    player = tg.create_task(play.run(), name="faults")
                    bound = tg.create_task(watch.stop_after(max_flight_s + 60.0, speed, stop))
                    result = await daemon
                    bound.cancel()
                    player.cancel()
            except* Exception as group:
                crashed = "".join(traceback.format_exception(group.exceptions[0])).strip()
                crashed = crashed.splitlines()[-1]
            finally:
                relay.close()
                for cam in cams:
                    await cam.aclose()
                await play.close()
            await asyncio.sleep(0.5 / opts.speed)  # the touchdown record reaches the file
    except Exception as err:  # the SITL would not start, and the like
        crashed = f"{type(err).__name__}: {err}"
    fault_s = watch.daemon_s(result, fault_at[0], speed) if fault_at and result else None
    return _judge(c, personality, seed, truth_path, result, crashed, fault_s,
                  time.monotonic() - started)  # fmt: skip


class _Player:
    """Plays the case's fault once the daemon flies under velocity control."""

    def __init__(
        self,
        case: Case,
        relay: MavlinkRelay,
        cams: list[MjpegRelay],
        sitl: SitlProcess,
        watch: _Watch,
        speed: float,
        delay_s: float,
        fault_at: list[float],
        truth_path: Path,
    ) -> None:
        self.case, self.relay, self.cams, self.sitl = case, relay, cams, sitl
        self.watch, self.speed, self.delay_s, self.fault_at = watch, speed, delay_s, fault_at
        self.truth_path = truth_path
        self.restarted: SitlProcess | None = None

    async def run(self) -> None:
        c = self.case
        if not (c.blackout_s or c.video or c.restart):
            return
        if not await self.watch.flying(120.0 / self.speed):
            return
        await asyncio.sleep(self.delay_s / self.speed)
        self.fault_at.append(time.monotonic())
        rate = self.watch.sitl_rate(self.speed * c.sitl_rate)
        if c.blackout_s:
            self.relay.cut = True
            try:
                await self._sitl_sleep(c.blackout_s, rate)
            finally:
                self.relay.cut = False
        if c.video:
            for cam in self.cams:
                cam.set_mode(c.video)
            try:
                await self._sitl_sleep(c.video_s, rate)
            finally:
                for cam in self.cams:
                    cam.set_mode("pass")
        if c.restart:
            await self.sitl.stop()
            again = SitlProcess(self.sitl.command)
            self.restarted = await again.__aenter__()

    async def _sitl_sleep(self, seconds: float, rate: float) -> None:
        """Until the SITL's own clock (its ground truth's) has run ``seconds``: a fault
        timed on the wall at the rate measured before it lasts longer in the SITL's time
        when the SITL slows down during it (a loaded machine; a 3 s blackout was 4.7 s of
        PX4's time, and its failsafe landing came before the link). Bounded by four
        times the wall time the rate before it gives, for a SITL that stopped."""
        start = sitl_clock_s(self.truth_path)
        bound = time.monotonic() + 4.0 * seconds / rate
        if start is None:  # no ground truth yet: the wall at the rate measured
            await asyncio.sleep(seconds / rate)
            return
        while time.monotonic() < bound:
            now = sitl_clock_s(self.truth_path)
            if now is not None and now - start >= seconds:
                return
            await asyncio.sleep(0.02)

    async def close(self) -> None:
        if self.restarted is not None:
            await self.restarted.__aexit__(None, None, None)


def _judge(
    c: Case,
    personality: str,
    seed: int,
    truth_path: Path,
    result: ServiceResult | None,
    crashed: str | None,
    fault_s: float | None,
    wall_s: float,
) -> CaseResult:
    truth = read_truth(truth_path)
    error, _surface, on_pad = _touchdown(truth)
    failsafes = [str(f) for f in truth.get("failsafe_events", [])]
    if result is None:
        why = crashed or "no result"
        return CaseResult(c.name, personality, seed, "none", error, 0, 0, False, why, 0,
                          failsafes, wall_s=round(wall_s, 1))  # fmt: skip
    flight = result.flight_dir
    events, ok_events = _jsonl(flight / "events.jsonl")
    _decisions, ok_decisions = _jsonl(flight / "decisions.jsonl")
    modes, fights = _wire(flight / "mavlink.tlog")
    summary = json.loads((flight / "summary.json").read_text())
    transitions = summary.get("supervisor", {}).get("transitions", [])
    resumed = sum(1 for t in transitions if str(t.get("why", "")).startswith("resumed by"))
    if c.restart and result.error and "restarted" in result.error and not result.landed:
        outcome = "restart"
    elif error is None:
        outcome = "none"
    elif on_pad:
        outcome = "pad"
    elif any(_failsafe_landing(f) for f in failsafes):  # the autopilot's own landing
        outcome = "failsafe"
    else:
        outcome = "elsewhere"
    return CaseResult(
        case=c.name, personality=personality, seed=seed, outcome=outcome,
        touchdown_error_m=None if error is None else round(error, 3), fights=fights,
        resumed=resumed, readable=ok_events and ok_decisions, crashed=crashed,
        link_lost=sum(1 for e in events if e.get("what") == "link_lost"),
        autopilot_failsafes=failsafes, mode_changes=modes, supervisor=result.supervisor,
        supervisor_reason=result.supervisor_reason,
        fault_at_s=None if fault_s is None else round(fault_s, 2), wall_s=round(wall_s, 1),
    )  # fmt: skip


def sitl_clock_s(truth_path: Path, tail_bytes: int = 4096) -> float | None:
    """The SITL's clock: the time of the last complete pose in its ground-truth log
    (written at 10 Hz of its time, one flushed line each); None before the first."""
    try:
        with truth_path.open("rb") as f:
            size = f.seek(0, os.SEEK_END)
            f.seek(max(0, size - tail_bytes))
            tail = f.read()
    except FileNotFoundError:
        return None
    for line in reversed(tail.split(b"\n")):
        try:
            record = json.loads(line)
        except (json.JSONDecodeError, UnicodeDecodeError):
            continue  # the line being written, or a cut first one
        if isinstance(record, dict) and record.get("kind") == "pose":
            return float(record["t"])
    return None


def _failsafe_landing(event: str) -> bool:
    """A ground-truth event of the autopilot's failsafe that lands or returns (PX4's
    offboard-loss action, ArduPilot's GCS failsafe), not a hold the daemon may resume."""
    text = event.lower()
    return text.startswith("failsafe:") and ("action" in text or "gcs failsafe" in text)


def _jsonl(path: Path) -> tuple[list[dict[str, Any]], bool]:
    records, ok = [], True
    if not path.exists():
        return [], False
    for line in path.read_text().splitlines():
        if not line.strip():
            continue
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:
            ok = False
    return records, ok


def _wire(path: Path) -> tuple[list[str], int]:
    """The autopilot's mode changes, and the mode commands we sent while it was in a LAND or
    RTL we had not asked for or in the hold after its own failsafe message (fights)."""

    from gcs.vehicle.port import AutopilotKind

    if not path.exists():
        return [], 0
    conn = mavutil.mavlink_connection(str(path), dialect="ardupilotmega")
    modes: list[str] = []
    fights = 0
    asked_land = False
    failsafe_hold = False
    try:
        while (msg := conn.recv_match(blocking=False)) is not None:
            kind = msg.get_type()
            src = msg.get_srcSystem()
            if kind == "HEARTBEAT" and msg.type != 6 and msg.autopilot in (3, 12):
                ap = AutopilotKind.PX4 if msg.autopilot == 12 else AutopilotKind.ARDUPILOT
                name = mode_name(ap, int(msg.custom_mode))
                if not modes or modes[-1] != name:
                    modes.append(name)
                    if mode_kind(name) is not ModeKind.HOLD:
                        failsafe_hold = False
            elif kind == "STATUSTEXT" and "lost" in str(msg.text).lower() and src == 1:
                failsafe_hold = True
            elif kind in ("COMMAND_LONG", "COMMAND_INT") and src != 1:
                if msg.command == 21:  # MAV_CMD_NAV_LAND: our own landing
                    asked_land = True
                current = mode_kind(modes[-1]) if modes else ModeKind.OTHER
                theirs = current in (ModeKind.LAND, ModeKind.RTL) and not asked_land
                held = current is ModeKind.HOLD and failsafe_hold
                if msg.command in (176, 22, 400, 21) and (theirs or held) and msg.command != 21:
                    fights += 1
            elif kind == "SET_MODE" and src != 1:
                current = mode_kind(modes[-1]) if modes else ModeKind.OTHER
                if current in (ModeKind.LAND, ModeKind.RTL) and not asked_land:
                    fights += 1
    finally:
        conn.close()
    return modes, fights
