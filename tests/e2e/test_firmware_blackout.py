"""A MAVLink link blackout against real autopilot firmware: the autopilot's own failsafe
lands the vehicle, and the daemon lets it.

Each flight is ``helipad fly --autopilot arducopter|px4-sih`` in-process
(:func:`gcs.simflight.firmware.fly_firmware`: the firmware SITL, its scene process, the
daemon), with a relay on the wire between the daemon and the firmware (``sim.faults``:
TCP for ArduCopter's SERIAL0, UDP for PX4's API link). Once the daemon flies the mission
in velocity control, the relay drops everything both ways for longer than the firmware's
own timeout, on the firmware's clock (ArduCopter's GCS failsafe ``FS_GCS_ENABLE 5``, land,
after ``FS_GCS_TIMEOUT``; PX4's offboard loss ``COM_OBL_RC_ACT 4``, land, after
``COM_OF_LOSS_T``), then passes it again while the vehicle is still coming down.

Judged from the firmware's side, by an observer on a link of its own that the blackout
does not touch (ArduCopter's SERIAL2, PX4's onboard-payload link): its HEARTBEAT's mode
and armed flag. From the wire (the relay's own record of what reached the firmware): no
mode command, no arming, no take-off and no setpoint after the link came back. From the
daemon's flight folder: the events say what happened, in the right words, and the summary
says where it landed.

Skipped without the firmware, failed without it under ``CI=true``.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import socket
import threading
import time
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as apm

from gcs.commands.autopilot import AUTOPILOT_SPEED, find_autopilot_firmware
from gcs.commands.config import effective_config
from gcs.daemon.service import ServiceOptions
from gcs.firmware import FirmwareSitl
from gcs.firmware.boost import BOOT_SPEED
from gcs.simflight.firmware import fly_firmware
from gcs.simflight.fly import FlyOptions, FlySummary, read_truth, touchdown_error
from gcs.supervisor import ModeKind, mode_kind
from gcs.vehicle import AutopilotKind
from gcs.vehicle.state import mode_name
from sim.faults import Direction, MavlinkRelay, MavlinkTcpRelay
from tests.e2e.daemon_flights import firmware_or_skip, policy_args, read_jsonl, read_tlog

pytestmark = pytest.mark.slow

SPEED = AUTOPILOT_SPEED
# the firmware's failsafe, as configured at boot, and its timeout (its own seconds)
FAILSAFE_PARAMS: dict[str, dict[str, float]] = {
    "arducopter": {"FS_GCS_ENABLE": 5.0, "FS_GCS_TIMEOUT": 3.0},
    "px4-sih": {"COM_OBL_RC_ACT": 4.0},  # COM_OF_LOSS_T: rcS sets it to 1 s x the speed
}
TIMEOUT_S = {"arducopter": 3.0, "px4-sih": 1.0 * SPEED["px4-sih"]}
# what the firmware last heard before the cut may be this much older than the cut (its
# seconds): ArduCopter's GCS failsafe counts the daemon's 1 Hz (wall) HEARTBEAT, PX4's
# offboard loss its 50 Hz setpoints
LAST_HEARD_S = {"arducopter": 1.0 * SPEED["arducopter"] + 0.3, "px4-sih": 0.3}
# the blackout, in the firmware's seconds: its timeout and then long enough for its
# failsafe to show, short enough that the vehicle (searching at 1.5 m) is still coming down
BLACKOUT_S = {"arducopter": 4.5, "px4-sih": 3.0}
MAX_FLIGHT_S = 90.0  # the daemon's own limit (the firmware's seconds)
WALL_LIMIT_S = 240.0  # a flight that never ends fails the test, it does not hang it
KIND = {"arducopter": AutopilotKind.ARDUPILOT, "px4-sih": AutopilotKind.PX4}
_OBSERVER_SYSID = 201  # not the daemon's: ArduPilot's GCS failsafe watches only that one
# what the daemon must not send once the firmware's failsafe has the vehicle
_MODE_COMMANDS = {apm.MAV_CMD_DO_SET_MODE, apm.MAV_CMD_NAV_TAKEOFF, apm.MAV_CMD_NAV_GUIDED_ENABLE}
_FLYING_PHASES = {"search", "approach", "switch", "align", "descend", "lost"}


@dataclass
class Beat:
    mono_s: float
    boot_s: float  # the firmware's clock then (its newest time_boot_ms)
    mode: str
    armed: bool


class Observer(threading.Thread):
    """Reads the firmware's HEARTBEATs (and its clock) on a link of its own."""

    def __init__(self, url: str, kind: AutopilotKind, system_id: int) -> None:
        super().__init__(daemon=True, name="firmware observer")
        self.url, self.kind, self.system_id = url, kind, system_id
        self.beats: list[Beat] = []
        self.texts: list[tuple[float, str]] = []
        self.boot_s = -1.0
        self.error: str | None = None
        self._halt = threading.Event()

    def run(self) -> None:
        conn = None
        deadline = time.monotonic() + 30.0
        while conn is None and not self._halt.is_set():
            try:
                conn = mavutil.mavlink_connection(
                    self.url, source_system=_OBSERVER_SYSID, dialect="ardupilotmega"
                )
            except OSError as exc:
                if time.monotonic() > deadline:
                    self.error = f"observer: no {self.url}: {exc}"
                    return
                time.sleep(0.2)
        assert conn is not None
        asked_s = -1e9
        try:
            while not self._halt.is_set():
                ask = self.kind is AutopilotKind.ARDUPILOT and self.boot_s < 0
                if ask and time.monotonic() - asked_s > 2.0:  # SERIAL2 streams only HEARTBEAT
                    asked_s = time.monotonic()
                    conn.mav.command_long_send(
                            self.system_id, 1, apm.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                            apm.MAVLINK_MSG_ID_SYSTEM_TIME, 100_000, 0, 0, 0, 0, 0,
                        )  # fmt: skip
                msg = conn.recv_match(blocking=True, timeout=0.2)
                if msg is None or msg.get_srcSystem() != self.system_id:
                    continue
                kind = msg.get_type()
                boot_ms = getattr(msg, "time_boot_ms", None)
                if boot_ms is not None and kind in ("SYSTEM_TIME", "ATTITUDE"):
                    self.boot_s = max(self.boot_s, boot_ms / 1000.0)
                if (
                    kind == "HEARTBEAT"
                    and msg.type != apm.MAV_TYPE_GCS
                    and msg.autopilot in (3, 12)
                ):
                    armed = bool(msg.base_mode & apm.MAV_MODE_FLAG_SAFETY_ARMED)
                    mode = mode_name(self.kind, int(msg.custom_mode))
                    self.beats.append(Beat(time.monotonic(), self.boot_s, mode, armed))
                elif kind == "STATUSTEXT":
                    self.texts.append((time.monotonic(), str(msg.text).rstrip("\x00")))
        finally:
            conn.close()

    def stop(self) -> None:
        self._halt.set()
        self.join(5.0)


class Wire:
    """What reached the firmware from the daemon, as the relay forwarded it."""

    def __init__(self) -> None:
        self.parser = apm.MAVLink(None)
        self.parser.robust_parsing = True
        self.up: list[tuple[float, Any]] = []  # (monotonic, message)

    def on_forward(self, direction: Direction, data: bytes) -> None:
        if direction != "up":
            return
        now = time.monotonic()
        try:
            messages = self.parser.parse_buffer(data) or []
        except apm.MAVError:
            return
        self.up += [(now, m) for m in messages if m.get_type() != "BAD_DATA"]


class Script:
    """Watches the daemon and plays the blackout on the firmware's clock."""

    def __init__(self, autopilot: str, observer_box: list[Observer]) -> None:
        self.autopilot = autopilot
        self.observer_box = observer_box
        self.relay: MavlinkRelay | MavlinkTcpRelay | None = None
        self.changed = asyncio.Event()
        self.velocity = False
        self.flying = False
        self.cut_at: tuple[float, float] | None = None  # (monotonic, firmware s)
        self.restored_at: tuple[float, float] | None = None

    def on_event(self, kind: str, message: str) -> None:
        if message.startswith("velocity control"):
            self.velocity = True
        self.changed.set()

    def on_tick(self, decision: Any, obs: Any, tel: Any) -> None:
        self.flying = bool(tel.in_air) and decision.phase.value in _FLYING_PHASES
        self.changed.set()

    async def _until(self, ok: Callable[[], bool], timeout_s: float) -> bool:
        with contextlib.suppress(TimeoutError):
            async with asyncio.timeout(timeout_s):
                while not ok():
                    self.changed.clear()
                    await self.changed.wait()
                return True
        return False

    async def _firmware_time(self, seconds: float) -> float:
        """Wait ``seconds`` of the firmware's clock (bounded: a firmware that stopped)."""
        observer = self.observer_box[0]
        start, wall_end = observer.boot_s, time.monotonic() + 4.0 * seconds / SPEED[self.autopilot]
        while observer.boot_s - start < seconds and time.monotonic() < wall_end:
            await asyncio.sleep(0.02)
        return observer.boot_s - start

    async def play(self) -> None:
        if not await self._until(lambda: self.velocity and self.flying, 150.0):
            return
        await self._firmware_time(2.0)  # flying the mission for a moment
        relay, observer = self.relay, self.observer_box[0]
        assert relay is not None
        relay.cut = True
        self.cut_at = (time.monotonic(), observer.boot_s)
        await self._firmware_time(BLACKOUT_S[self.autopilot])
        relay.cut = False
        self.restored_at = (time.monotonic(), observer.boot_s)


@dataclass
class Flight:
    autopilot: str
    summary: FlySummary
    beats: list[Beat]
    texts: list[tuple[float, str]]
    up: list[tuple[float, Any]]
    cut_at: tuple[float, float]
    restored_at: tuple[float, float]
    events: list[dict[str, Any]]
    saved: dict[str, Any]
    truth: dict[str, Any]
    wall_s: float
    dropped: int
    tlog: list[Any]
    unix_minus_mono: float  # time.time() - time.monotonic(): the .tlog's stamps are Unix
    observer_error: str | None = None


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


async def _fly(autopilot: str, tmp: Path, backend: str = "pymavlink") -> Flight:
    firmware = find_autopilot_firmware(autopilot, None)
    kind = KIND[autopilot]
    wire = Wire()
    observers: list[Observer] = []
    script = Script(autopilot, observers)

    @contextlib.asynccontextmanager
    async def via(sitl: FirmwareSitl) -> AsyncIterator[str]:
        n = sitl.instance
        relay: MavlinkRelay | MavlinkTcpRelay
        if kind is AutopilotKind.ARDUPILOT:
            relay = await MavlinkTcpRelay(5760 + 10 * n).start()
            url, watch = f"tcp:127.0.0.1:{relay.port}", f"tcp:127.0.0.1:{5763 + 10 * n}"
        else:  # PX4 sends its API link to 14540+N: the relay takes that port
            daemon_port = _free_udp_port()
            relay = await MavlinkRelay.start(daemon_port, port=14540 + n)
            url, watch = f"udpin:127.0.0.1:{daemon_port}", f"udpin:127.0.0.1:{14030 + n}"
        relay.on_forward = wire.on_forward
        script.relay = relay
        observer = Observer(watch, kind, sitl.system_id)
        observers.append(observer)
        observer.start()
        try:
            yield url
        finally:
            observer.stop()
            if isinstance(relay, MavlinkTcpRelay):
                await relay.aclose()
            else:
                relay.close()

    overrides: dict[str, object] = {"logging.root": str(tmp / "flights"), "link.backend": backend}
    policy = policy_args(tmp)
    if policy:
        overrides["autonomy.policy"] = policy[1]
    cfg = effective_config(None, overrides)
    opts = FlyOptions(personality=firmware.kind, seed=0, speed=SPEED[autopilot],
                      max_flight_s=MAX_FLIGHT_S)  # fmt: skip
    service = ServiceOptions(on_event=script.on_event, on_tick=script.on_tick)
    (tmp / "work").mkdir()
    started = time.monotonic()
    async with asyncio.timeout(WALL_LIMIT_S), asyncio.TaskGroup() as tg:
        play = tg.create_task(script.play(), name="blackout")
        summary, _result = await fly_firmware(
            cfg, opts, service, tmp / "work", firmware, autopilot,
            params=FAILSAFE_PARAMS[autopilot], link_via=via,
        )  # fmt: skip
        play.cancel()
    wall_s = time.monotonic() - started
    observer = observers[0]
    assert script.cut_at is not None and script.restored_at is not None, (
        "the daemon never flew the mission in velocity control",
        summary,
    )
    flight_dir = Path(summary.flight_dir)
    relay = script.relay
    assert relay is not None
    return Flight(
        autopilot=autopilot, summary=summary, beats=observer.beats, texts=observer.texts,
        up=wire.up, cut_at=script.cut_at, restored_at=script.restored_at,
        events=read_jsonl(flight_dir / "events.jsonl"),
        saved=json.loads((flight_dir / "summary.json").read_text()),
        truth=read_truth(flight_dir / "scene-truth.jsonl"), wall_s=wall_s,
        dropped=relay.dropped, tlog=read_tlog(flight_dir / "mavlink.tlog"),
        unix_minus_mono=time.time() - time.monotonic(), observer_error=observer.error,
    )  # fmt: skip


# MAVSDK against PX4 too: its own resend of the last setpoint would end PX4's offboard-loss
# landing as the link comes back, unless the backend silences it without a hold
@pytest.fixture(
    scope="module",
    params=[("arducopter", "pymavlink"), ("px4-sih", "pymavlink"), ("px4-sih", "mavsdk")],
    ids=["arducopter", "px4-sih", "px4-sih-mavsdk"],
)
def flight(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Flight:
    autopilot, backend = request.param
    firmware_or_skip(autopilot)
    f = asyncio.run(_fly(autopilot, tmp_path_factory.mktemp(autopilot), backend))
    cut_mono, cut_fw = f.cut_at
    back_mono, back_fw = f.restored_at
    modes = [
        (round(b.boot_s - cut_fw, 2), b.mode, b.armed) for b in f.beats if b.mono_s >= cut_mono
    ]
    compact = [m for i, m in enumerate(modes) if i == 0 or m[1:] != modes[i - 1][1:]]
    print(f"\n{autopilot}: {f.wall_s:.1f} s wall; blackout {back_fw - cut_fw:.2f} s of the "
          f"firmware's clock ({back_mono - cut_mono:.2f} s wall, {f.dropped} dropped); "
          f"firmware modes from the cut (its s, mode, armed): {compact}")  # fmt: skip
    print("firmware said:", [t for m, t in f.texts if m >= cut_mono - 1.0])
    told = ("link", "supervisor", "flight", "vehicle")
    print("daemon:", [(e["t_s"], e["kind"], e["message"]) for e in f.events if e["kind"] in told])
    shown = ("landed", "landed_on_pad", "touchdown_error_m", "failsafes", "error")
    print("summary:", {k: f.summary.as_dict()[k] for k in shown})
    return f


def _failsafe_beat(f: Flight) -> Beat:
    cut_mono, _ = f.cut_at
    for b in f.beats:
        if b.mono_s >= cut_mono and mode_kind(b.mode) is ModeKind.LAND:
            return b
    raise AssertionError(f"the firmware never showed LAND after the cut: {f.beats[-10:]}")


def test_the_firmware_enters_its_failsafe_landing_in_the_blackout(flight: Flight) -> None:
    f = flight
    assert f.observer_error is None, f.observer_error
    cut_mono, cut_fw = f.cut_at
    back_mono, back_fw = f.restored_at
    assert back_fw - cut_fw >= BLACKOUT_S[f.autopilot] - 0.05  # on the firmware's clock
    assert f.dropped > 0
    before = [b for b in f.beats if b.mono_s < cut_mono]
    assert before and mode_kind(before[-1].mode) is ModeKind.OURS and before[-1].armed, before[-3:]
    land = _failsafe_beat(f)
    expected = "LAND" if f.autopilot == "arducopter" else "AUTO.LAND"
    assert land.mode == expected and land.armed, land
    # its own timeout decided: not before it (what it has heard last is from before the cut)
    assert land.boot_s - cut_fw >= TIMEOUT_S[f.autopilot] - LAST_HEARD_S[f.autopilot], land
    assert land.mono_s < back_mono, "the failsafe showed only after the link came back"


def test_the_daemon_never_takes_the_vehicle_back(flight: Flight) -> None:
    f = flight
    land = _failsafe_beat(f)
    after = [b for b in f.beats if b.mono_s >= land.mono_s]
    # in the air it stays in its landing; disarmed, PX4 shows its user's mode again (OFFBOARD:
    # the offboard-loss landing is a fallback that ends with the disarm; docs/sitl.md)
    theirs = [b.mode for b in after if b.armed and mode_kind(b.mode) is not ModeKind.LAND]
    assert not theirs, f"the firmware left its failsafe landing in the air: {theirs}"
    disarmed = next((i for i, b in enumerate(after) if not b.armed), None)
    assert disarmed is not None, "the firmware never disarmed"
    assert all(not b.armed for b in after[disarmed:]), "armed again after the landing"
    back_mono, _ = f.restored_at
    sent = [(round(t - back_mono, 2), m.get_type(), getattr(m, "command", None), m)
            for t, m in f.up if t >= back_mono]  # fmt: skip
    commands = [s for s in sent if s[1] in ("COMMAND_LONG", "COMMAND_INT")]
    assert not [s for s in commands if s[2] in _MODE_COMMANDS], commands
    assert not [s for s in sent if s[1] == "SET_MODE"], sent
    arming = [s for s in commands if s[2] == apm.MAV_CMD_COMPONENT_ARM_DISARM and s[3].param1 == 1]
    assert not arming, arming
    setpoints = [s[:2] for s in sent if s[1] == "SET_POSITION_TARGET_LOCAL_NED"]
    assert not setpoints, f"setpoints after the link came back: {setpoints[:5]} ({len(setpoints)})"
    assert any(s[1] == "HEARTBEAT" for s in sent)  # the daemon's link is alive, it only stays out


def test_the_daemons_own_log_shows_no_command_from_the_cut_on(flight: Flight) -> None:
    """Its ``.tlog`` (what it sent, the blackout's dropped traffic included): no mode
    command, no arming, no take-off from the cut on; its zero stream ends in the blackout."""
    f = flight
    cut_unix = f.cut_at[0] + f.unix_minus_mono
    back_unix = f.restored_at[0] + f.unix_minus_mono
    ours = [m for m in f.tlog if m.get_srcComponent() != 1]  # the autopilots' component is 1
    assert ours, "the .tlog holds nothing the daemon sent"
    later = [m for m in ours if m._timestamp >= cut_unix]
    commands = [m for m in later if m.get_type() in ("COMMAND_LONG", "COMMAND_INT")]
    assert not [m for m in commands if m.command in _MODE_COMMANDS], commands
    assert not [m for m in commands if m.command == apm.MAV_CMD_COMPONENT_ARM_DISARM], commands
    assert not [m for m in later if m.get_type() == "SET_MODE"]
    setpoints = [m._timestamp for m in later if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED"]
    assert setpoints and max(setpoints) < back_unix, (len(setpoints), max(setpoints) - back_unix)


def test_the_daemon_says_what_happened(flight: Flight) -> None:
    f = flight
    words = [(e["kind"], e.get("what"), e["message"]) for e in f.events]
    lost = [i for i, (k, w, _) in enumerate(words) if w == "link_lost"]
    back = [i for i, (k, w, _) in enumerate(words) if w == "link_back"]
    assert lost and back and lost[0] < back[0], words
    expected = "LAND" if f.autopilot == "arducopter" else "AUTO.LAND"
    failsafe = [
        i for i, (k, _, m) in enumerate(words)
        if k == "supervisor" and "-> failsafe" in m and expected in m and "not resuming" in m
    ]  # fmt: skip
    assert failsafe, [w for w in words if w[0] == "supervisor"]
    later = words[failsafe[0] + 1 :]
    resumed = [w for w in later if w[0] in ("supervisor", "vehicle") and "velocity" in w[2]]
    assert not resumed, later
    assert not [w for w in later if w[0] == "vehicle" and w[2].startswith(("arming", "landing"))]
    assert words[-1][0] == "flight" and words[-1][2] == "on the ground: flight over", words[-3:]
    transitions = [t["to"] for t in f.saved["supervisor"]["transitions"]]
    assert "failsafe" in transitions and transitions[-1] == "done", transitions
    assert f.saved["supervisor"]["resumes"] == 0


def test_the_summary_is_honest(flight: Flight) -> None:
    s, truth = flight.summary, flight.truth
    assert s.landed is True and s.error is None, s
    error, surface, on_pad = touchdown_error(truth)
    assert error is not None, truth  # the firmware's simulator saw it come down
    assert s.landed_on_pad is on_pad, (s, error, surface)
    assert s.touchdown_error_m is not None and abs(s.touchdown_error_m - error) < 1e-3
    assert "link_lost" in s.failsafes, s.failsafes
    mode = "LAND" if flight.autopilot == "arducopter" else "AUTO.LAND"
    assert s.taken_over == f"the autopilot is in {mode}: not resuming (its landing stands)", s
    if flight.autopilot == "arducopter":  # its EKF's wait at the boot speed, the flight not
        assert s.boot.startswith(f"SIM_SPEEDUP {BOOT_SPEED:g} from its start until 'EKF3 "), s
        assert s.boot.endswith(f"then {SPEED['arducopter']:g}"), s.boot
    else:
        assert s.boot == "", s.boot
