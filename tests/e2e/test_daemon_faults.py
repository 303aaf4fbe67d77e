"""The daemon against the real SITL process with faults on the wire: the MAVLink link is
cut for 4 simulated seconds, the camera streams die and come
back, the pad is hidden (grey frames), and garbage is pushed at the daemon's MAVLink port
the whole flight.

One PX4 flight carries every fault, one after the other, each once the previous one is over
(a flight costs ~40 s of wall time); the tests below each check one fault in its logs.
The daemon runs in-process (``run_service``), the SITL as its own process
(``SitlProcess``), and the faults happen in relays between them (``tests/e2e/relays.py``):
the daemon is not changed for the test.
"""

from __future__ import annotations

import asyncio
import bisect
import contextlib
import math
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from control.signals import Decision, Observation, Telemetry
from gcs.commands.config import effective_config
from gcs.daemon.service import ServiceOptions, ServiceResult, run_service
from gcs.simflight.fly import FlyOptions, SitlProcess, read_truth, service_config_for, sitl_command
from sim.closedloop.scenario import ScenarioConfig, draw_flight
from sim.faults import MavlinkRelay, MjpegRelay, VideoMode
from tests.e2e.daemon_flights import policy_args, read_jsonl, read_tlog
from tests.e2e.relays import FuzzStats, fuzz

pytestmark = pytest.mark.slow

SPEED = 2.0  # its SITL renders two cameras beside the relays and the fuzzer (at half speed too)
SEED = 2026  # the fuzzer's seed (printed by the fixture)
LINK_CUT_S = 4.0  # simulated seconds
VIDEO_DEAD_S = 3.0
PAD_HIDDEN_S = 6.0
MAX_FLIGHT_S = 60.0


@dataclass
class Window:
    start_s: float  # on the daemon's clock (its events' and decisions' t_s)
    end_s: float


@dataclass
class Faulted:
    result: ServiceResult
    flight: Path
    truth: dict[str, Any]
    events: list[dict[str, Any]]
    decisions: list[dict[str, Any]]
    windows: dict[str, Window] = field(default_factory=dict)
    clock_origin_unix_s: float = 0.0  # the daemon clock's 0 as Unix time (the .tlog's)
    fuzz: FuzzStats = field(default_factory=FuzzStats)
    relay_dropped: int = 0
    blanked: int = 0
    seen_before_hiding: bool = False
    refused: int = 0
    tlog: list[Any] = field(default_factory=list)


class _Script:
    """Watches the daemon (its events and ticks) and plays the faults."""

    def __init__(self) -> None:
        self.seen: list[tuple[float, str, str]] = []  # (monotonic, kind, message)
        self.changed = asyncio.Event()
        self.flying = False  # airborne under velocity control, setpoints streaming
        self.pad_seen = False
        self.streaming = False  # the daemon entered velocity control
        self.tracking = False  # the mission follows the pad (not searching for it)
        self.seen_before_hiding = False  # the pad was in view when the frames went grey
        self.ticks: list[float] = []  # the monotonic time of each tick (decision record)
        self.sim_s = 0.0  # the SITL's clock: its newest telemetry stamp

    def on_event(self, kind: str, message: str) -> None:
        self.seen.append((time.monotonic(), kind, message))
        if message.startswith("velocity control"):
            self.streaming = True
        self.changed.set()

    def on_tick(self, decision: Decision, obs: Observation | None, tel: Telemetry) -> None:
        self.ticks.append(time.monotonic())
        if math.isfinite(tel.stamp_s):
            self.sim_s = max(self.sim_s, tel.stamp_s)
        self.flying = tel.in_air and decision.phase.value in _FLYING_PHASES
        self.pad_seen = obs is not None
        self.tracking = decision.phase.value in {"approach", "switch", "align", "descend"}
        self.changed.set()

    async def until(self, ok: Callable[[], bool], timeout_s: float) -> bool:
        """Wait (simulated seconds) for ``ok()``; False on timeout (the fault is played anyway)."""
        with contextlib.suppress(TimeoutError):
            async with asyncio.timeout(timeout_s / SPEED):
                while not ok():
                    self.changed.clear()
                    await self.changed.wait()
                return True
        return False

    def clock_s(self, result: ServiceResult) -> float:
        """The daemon's clock origin in monotonic time, from the first event's pair."""
        mono, _, _ = self.seen[0]
        return mono - float(result.events[0]["t_s"]) / SPEED

    def daemon_s(
        self, result: ServiceResult, mono_s: float, decisions: list[dict[str, Any]]
    ) -> float:
        """A monotonic instant on the daemon's clock, through the nearest tick before it
        (the daemon's clock follows the SITL's, which a loaded machine slows down: only a
        near reference keeps the window where it was; events can be seconds apart)."""
        if len(decisions) == len(self.ticks) and decisions:
            i = max(0, bisect.bisect_right(self.ticks, mono_s) - 1)
            return float(decisions[i]["t_s"]) + (mono_s - self.ticks[i]) * SPEED
        i = max(0, bisect.bisect_right([m for m, _, _ in self.seen], mono_s) - 1)
        mono, _, _ = self.seen[i]
        return float(result.events[i]["t_s"]) + (mono_s - mono) * SPEED


_FLYING_PHASES = {"search", "approach", "switch", "align", "descend", "lost"}


async def _sleep_sim(seconds: float) -> None:
    await asyncio.sleep(seconds / SPEED)


async def _cameras_for(
    cams: list[MjpegRelay], mode: VideoMode, sim_s: float, script: _Script
) -> tuple[float, float]:
    """Every camera relay in ``mode`` for ``sim_s`` simulated seconds (on the SITL's own
    clock, which a loaded machine slows down), then passing frames again; returns when
    (monotonic) the fault began and ended."""
    t0 = time.monotonic()
    for cam in cams:
        cam.set_mode(mode)
    start = script.sim_s
    while time.monotonic() - t0 < 4.0 * sim_s / SPEED:  # bounded: a SITL that stopped
        if script.sim_s - start >= sim_s:
            break
        await asyncio.sleep(0.02)
    for cam in cams:
        cam.set_mode("pass")
    return t0, time.monotonic()


async def _play(
    script: _Script,
    relay: MavlinkRelay,
    cams: list[MjpegRelay],
    marks: dict[str, tuple[float, float]],
) -> None:
    """Video death, then the hidden pad, then the link cut (last: PX4 may land on it)."""
    await script.until(lambda: script.flying and script.streaming, 60.0)
    await _sleep_sim(2.0)
    marks["video_dead"] = await _cameras_for(cams, "dead", VIDEO_DEAD_S, script)
    await _sleep_sim(2.0)
    tracked = await script.until(  # the mission follows the pad: now it can lose it
        lambda: script.flying and script.tracking and script.pad_seen, 30.0
    )
    script.seen_before_hiding = tracked
    marks["pad_hidden"] = await _cameras_for(cams, "blank", PAD_HIDDEN_S, script)
    await _sleep_sim(2.0)
    await script.until(lambda: script.flying, 15.0)
    t0 = time.monotonic()
    relay.cut = True
    await _sleep_sim(LINK_CUT_S)
    relay.cut = False
    marks["link_cut"] = (t0, time.monotonic())


async def _faulted_flight(work: Path) -> Faulted:
    opts = FlyOptions(personality="px4", seed=0, speed=SPEED)
    setup = draw_flight(ScenarioConfig(), opts.seed)
    pad_n, pad_e = ScenarioConfig().pad_center_ne_m
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        daemon_port = int(s.getsockname()[1])
    relay = await MavlinkRelay.start(daemon_port)
    truth_path = work / "truth.jsonl"
    policy = policy_args(work)
    overrides: dict[str, object] = {"logging.root": str(work / "flights")}
    if policy:
        overrides["autonomy.policy"] = policy[1]
    base = effective_config(None, overrides)
    script = _Script()
    marks: dict[str, tuple[float, float]] = {}
    stats = FuzzStats()
    async with SitlProcess(sitl_command(opts, relay.port, truth_path)) as sitl:
        cams = [
            await MjpegRelay(url).start() for url in (sitl.urls["forward"], sitl.urls["downward"])
        ]
        cfg = service_config_for(
            base, daemon_port, {"forward": cams[0].url, "downward": cams[1].url}
        )
        service = ServiceOptions(
            speed=SPEED,
            max_flight_s=MAX_FLIGHT_S,
            on_event=script.on_event,
            on_tick=script.on_tick,
            pad_ne_m=(pad_n - setup.start_north_m, pad_e - setup.start_east_m),
        )
        try:
            async with asyncio.TaskGroup() as tg:
                flying = tg.create_task(run_service(cfg, service), name="daemon")
                play = tg.create_task(_play(script, relay, cams, marks), name="faults")
                garbage = tg.create_task(
                    fuzz(("127.0.0.1", daemon_port), relay, np.random.default_rng(SEED), stats),
                    name="fuzz",
                )
                result = await flying
                play.cancel()
                garbage.cancel()
        finally:
            relay.close()
            for cam in cams:
                await cam.aclose()
        await asyncio.sleep(0.5 / SPEED)
    origin = script.clock_s(result)
    unix_minus_mono = time.time() - time.monotonic()
    flight = result.flight_dir
    decisions = read_jsonl(flight / "decisions.jsonl")
    return Faulted(
        result=result,
        flight=flight,
        truth=read_truth(truth_path),
        events=read_jsonl(flight / "events.jsonl"),
        decisions=decisions,
        windows={
            name: Window(
                script.daemon_s(result, a, decisions), script.daemon_s(result, b, decisions)
            )
            for name, (a, b) in marks.items()
        },
        clock_origin_unix_s=origin + unix_minus_mono,
        fuzz=stats,
        relay_dropped=relay.dropped,
        blanked=sum(c.frames_blanked for c in cams),
        seen_before_hiding=script.seen_before_hiding,
        refused=sum(c.refused for c in cams),
        tlog=read_tlog(flight / "mavlink.tlog"),
    )


@pytest.fixture(scope="module")
def faulted(tmp_path_factory: pytest.TempPathFactory) -> Faulted:
    print(f"fuzz seed {SEED}")
    return asyncio.run(_faulted_flight(tmp_path_factory.mktemp("faults")))


def _decisions(f: Faulted, start_s: float, end_s: float) -> list[dict[str, Any]]:
    return [d for d in f.decisions if start_s <= d["t_s"] < end_s]


def _setpoints(f: Faulted, start_s: float, end_s: float) -> list[tuple[float, ...]]:
    """(forward, right, down, yaw_rate) the daemon streamed in the window (clock seconds):
    the decision log's ``sent_setpoint`` (the watchdog's override, if any, not the autonomy's
    proposal); a changed value goes on the wire at once, the stream repeats it."""
    out: list[tuple[float, ...]] = []
    for d in _decisions(f, start_s, end_s):
        sp = d.get("sent_setpoint")
        if sp:
            out.append((sp["forward_m_s"], sp["right_m_s"], sp["down_m_s"], sp["yaw_rate_rad_s"]))
    return out


def _events(
    f: Faulted, kind: str, start_s: float = -1e9, end_s: float = 1e9
) -> list[dict[str, Any]]:
    return [e for e in f.events if e["kind"] == kind and start_s <= e["t_s"] < end_s]


def test_every_fault_was_played_and_the_flight_ended_on_the_ground(faulted: Faulted) -> None:
    assert set(faulted.windows) == {"link_cut", "video_dead", "pad_hidden"}, faulted.windows
    assert faulted.result.landed, faulted.result
    assert faulted.relay_dropped > 50
    assert faulted.blanked > 20
    summary_flight = faulted.events[-1]
    assert summary_flight["kind"] == "flight", summary_flight


def test_link_cut_engages_the_sitl_failsafe_and_the_daemon_resumes_safely(
    faulted: Faulted,
) -> None:
    cut = faulted.windows["link_cut"]
    assert any(
        "offboard" in e.lower() or "failsafe" in e.lower() for e in faulted.truth["failsafe_events"]
    ), faulted.truth["failsafe_events"]
    link = _events(faulted, "link", cut.start_s, cut.end_s + 5.0)
    whats = [e.get("what") for e in link]
    assert "link_lost" in whats and "link_back" in whats, link
    lost_at = next(e["t_s"] for e in link if e.get("what") == "link_lost")
    # detected in half of PX4's COM_OF_LOSS_T (1 s), on the autopilot's clock: before PX4
    # acts on it, so that its hold is known to answer the outage
    assert cut.start_s + 0.3 <= lost_at <= cut.start_s + 1.5, (lost_at, cut)
    during = [d for d in _decisions(faulted, lost_at + 0.2, cut.end_s - 0.3)]
    assert during and all(d["supervisor"] == "link_lost" for d in during), during[:3]
    zero = {"forward_m_s": 0.0, "right_m_s": 0.0, "down_m_s": 0.0, "yaw_rate_rad_s": 0.0}
    assert all(d["sent_setpoint"] in (None, zero) for d in during), (
        "flew on while the link was lost"
    )
    assert all("link_lost" in d["failsafes"] for d in during)
    # never re-armed or took off by itself: the arm and take-off commands (with their
    # retries) are one burst at the start, long before the cut
    starts = [
        m._timestamp
        for m in faulted.tlog
        if m.get_type() == "COMMAND_LONG"
        and (m.command == 22 or (m.command == 400 and m.param1 == 1))
    ]
    assert starts and max(starts) - min(starts) < 8.0 / SPEED, starts
    assert sum("arming and taking off" in e["message"] for e in faulted.events) == 1
    # airborne after the cut: velocity control again, setpoints streaming
    after = _decisions(faulted, cut.end_s + 1.0, cut.end_s + 12.0)
    airborne = [d for d in after if d["telemetry"]["in_air"]]
    # PX4 held 1 s into the cut and lands 5 s later: the daemon takes it back if the hold
    # still stands when the link returns, and never once PX4's landing has begun
    landing = [
        e for e in _events(faulted, "supervisor", cut.start_s) if "-> failsafe" in e["message"]
    ]
    again = [
        e for e in _events(faulted, "vehicle", cut.end_s) if "velocity control" in e["message"]
    ]
    if landing:
        assert not [e for e in again if e["t_s"] > landing[0]["t_s"]], (landing, again)
    elif airborne:
        assert any(d["streaming"] for d in airborne), "never resumed the setpoint stream"
        assert again, "did not re-enter velocity control after the link came back"


def test_video_death_zeroes_velocity_then_climbs_and_the_flight_continues(
    faulted: Faulted,
) -> None:
    dead = faulted.windows["video_dead"]
    began = {
        e["name"]: e["t_s"]
        for e in _events(faulted, "failsafe", dead.start_s, dead.end_s + 1)
        if e["message"].endswith("began")
    }
    assert "no_frame_climb" in began, began
    # 2 s after the last frame's capture, which precedes the cut by up to a frame period
    # plus the stream's latency
    assert dead.start_s + 1.7 <= began["no_frame_climb"] <= dead.start_s + 3.0, (began, dead)
    # zero velocity from 0.5 s on (a frame gap just before the cut may have started it)
    stop_at = began.get("no_frame_stop", dead.start_s + 0.5)
    assert stop_at <= dead.start_s + 1.5, (began, dead)
    no_frame = {"no_frame_stop", "no_frame_climb"}
    stop_from, climb_at = max(stop_at, dead.start_s + 0.5) + 0.05, began["no_frame_climb"]
    stop = _decisions(faulted, stop_from, climb_at)
    assert stop and all(no_frame & set(d["failsafes"]) for d in stop), stop[:2]
    climb = _decisions(faulted, climb_at + 0.05, dead.end_s)
    assert climb and all("no_frame_climb" in d["failsafes"] for d in climb)
    # what went on the wire: zero velocity, then a climb (or zero once at the safe height)
    zero = _setpoints(faulted, stop_from + 0.1, climb_at - 0.05)  # the climb tick: before
    assert zero and all(max(map(abs, v)) < 1e-6 for v in zero), zero[:3]
    up = _setpoints(faulted, climb_at + 0.2, dead.end_s)
    assert up and all(v[2] < 0 or max(map(abs, v)) < 1e-6 for v in up), up[:3]
    assert any(v[2] < -0.1 for v in up), "never climbed"
    ended = [e for e in _events(faulted, "failsafe", dead.end_s) if e["message"].endswith("ended")]
    assert {"no_frame_climb"} <= {e["name"] for e in ended}
    seen_after = [
        d for d in _decisions(faulted, dead.end_s + 1.0, dead.end_s + 5.0) if not d["failsafes"]
    ]
    assert seen_after, "the flight did not continue without failsafes after the stream returned"


def test_hidden_pad_hands_over_to_the_search_without_a_crash(faulted: Faulted) -> None:
    hidden = faulted.windows["pad_hidden"]
    assert faulted.seen_before_hiding, "the pad was not in view when it was hidden"
    during = _decisions(faulted, hidden.start_s + 0.5, hidden.end_s)
    assert during, "no ticks while the pad was hidden (grey frames still arrive)"
    assert all(d["observation"] is None for d in during[3:]), "saw a pad in grey frames"
    assert not any(d["failsafes"] for d in during[3:]), "grey frames are frames: no failsafe"
    changes = [e["message"] for e in _events(faulted, "autonomy", hidden.start_s, hidden.end_s + 1)]
    assert any("->lost" in m for m in changes), changes
    assert any("lost->search" in m for m in changes), changes  # search_after_s = 4 s
    assert "search" in {d["phase"] for d in during}


def test_garbage_on_the_mavlink_port_is_counted_logged_and_harmless(faulted: Faulted) -> None:
    assert faulted.fuzz.datagrams > 500, faulted.fuzz
    assert faulted.result.link_garbage_bytes > 10_000, faulted.result.link_garbage_bytes
    garbage = [e for e in faulted.events if e["kind"] == "link" and e.get("what") == "garbage"]
    assert len(garbage) >= 5, garbage[:3]
    assert "malformed" in garbage[0]["message"]
    # the flight went on: velocity setpoints on the wire throughout, a landing at the end
    ours = [m for m in faulted.tlog if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED"]
    assert len(ours) > 200
    assert faulted.result.landed
