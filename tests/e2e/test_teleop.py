"""Teleoperation end to end: a virtual joystick, seen by the
daemon through the real pygame/SDL joystick path (``SDL_JoystickAttachVirtual`` in pygame's
own SDL; ``SDL_VIDEODRIVER=dummy``), flies the real SITL.

Two flights of the same seed with the same stick script, started the moment the autonomy
has the pad in view near the middle of the image (phase ``approach``): the first deflection
takes authority in the next tick; then a steady sideways stick for 14 s that slides the pad
towards the image border it is nearer to. In **assistive** mode the safety field damps the
pilot towards the border and pulls the pad back, so it stays in view;
in **manual** mode (set over MQTT in the tick after the takeover) the same sticks carry the
pad out of view.
Then the joystick is unplugged: 0.5 s later the deadman hovers (zero setpoint, an event),
and an MQTT ``land`` ends the flight. Last, ``helipad fly --mode assistive --pilot
simulated`` flies a whole flight with the closed loop's simulated pilot.
"""

from __future__ import annotations

import asyncio
import itertools
import json
import os
import subprocess
import sys
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

os.environ.setdefault("SDL_VIDEODRIVER", "dummy")

from control.mission import MissionConfig
from control.signals import Decision, Observation, Telemetry
from gcs.commands.config import effective_config
from gcs.daemon.service import ServiceOptions
from gcs.mqtt import MqttCommander, parse_mqtt_url
from gcs.pilot.joystick import JoystickConfig
from gcs.pilot.virtual_joystick import VirtualJoystick
from gcs.simflight.fly import FlyOptions, fly
from tests.e2e.daemon_flights import REPO, SPEED, policy_args, read_jsonl

sys.path.insert(0, str(REPO / "tests" / "fixtures"))
from mosquitto import MosquittoBroker

pytestmark = pytest.mark.slow

SEED = 0
# (start s, end s, right stick, yaw stick) after the takeover, simulated seconds, for a pad
# on the left of the image (mirrored for one on the right); then the joystick is unplugged.
# Right stick 0.5 (0.39 after dead zone and expo: 0.47 m/s): a sideways flight that slides
# the pad left in the forward camera and out of it within the 14 s. (A yaw stick is not in
# the script: the field cuts yaw only at ``d_hard``, too late for a pad whose detection
# breaks up at the border.)
SCRIPT = ((0.0, 14.0, 0.5, 0.0), (14.0, 15.0, 0.0, 0.0))
UNPLUG_S = 15.0
# the pad counts as lost as the mission counts it: not tracked for longer than this (a
# detection that breaks up for a moment at the image border is not a loss)
LOST_GAP_S = MissionConfig().lost_after_s
START_U = 0.35  # the script starts with the pad this near the image's vertical midline
DEADMAN_REASON = "deadman: no pilot input, hover"
HELD_S = 1.0  # simulated seconds of deadman hover before the test lands (however slow the SITL)


@dataclass
class Stick:
    """Plays SCRIPT on the virtual joystick from the daemon's ticks (on its loop thread)."""

    vj: VirtualJoystick
    config: JoystickConfig
    ticks: int = 0
    start_tick: int | None = None  # the tick after which the first deflection was set
    start_s: float | None = None  # monotonic
    start_stamp_s: float = 0.0  # the autopilot's clock at the start
    unplug_tick: int | None = None
    unplugged_s: float | None = None
    side: float = 1.0  # +1: the script's first push is to the right (pad on the left)
    took_over: asyncio.Event = field(default_factory=asyncio.Event)  # the tick after it
    released: asyncio.Event = field(default_factory=asyncio.Event)
    held_stamp_s: float | None = None  # the autopilot's clock at the first deadman hover
    held: asyncio.Event = field(default_factory=asyncio.Event)  # HELD_S after that hover

    def on_tick(self, decision: Decision, obs: Observation | None, tel: Telemetry) -> None:
        self.ticks += 1
        loop = asyncio.get_running_loop()
        if self.start_s is None:
            if decision.phase.value == "approach" and obs is not None and abs(obs.u) < START_U:
                self.start_tick, self.start_s = self.ticks, loop.time()
                self.start_stamp_s = tel.stamp_s  # the script runs on the autopilot's clock
                # push the pad towards the image border it is nearer to (moving right
                # slides it left): the same script relative to where the pad is
                self.side = 1.0 if obs.u < 0.0 else -1.0
                _, _, right, yaw = SCRIPT[0]
                self.vj.set_sticks(right=self.side * right, yaw=self.side * yaw, config=self.config)
            return
        if self.start_tick is not None and self.ticks == self.start_tick + 1:
            self.took_over.set()
        if self.unplug_tick is not None:
            if self.held_stamp_s is None and DEADMAN_REASON in decision.reasons:
                self.held_stamp_s = tel.stamp_s
            if self.held_stamp_s is not None and tel.stamp_s - self.held_stamp_s >= HELD_S:
                self.held.set()
            return
        t = tel.stamp_s - self.start_stamp_s  # simulated seconds, however fast the SITL runs
        if t >= UNPLUG_S:
            self.vj.close()  # pygame sees it unplugged at the next pump: no pilot input
            self.unplug_tick, self.unplugged_s = self.ticks, loop.time()
            self.released.set()
            return
        right, yaw = next(((x, y) for a, b, x, y in SCRIPT if a <= t < b), (0.0, 0.0))
        self.vj.set_sticks(right=self.side * right, yaw=self.side * yaw, config=self.config)


@dataclass
class Flown:
    mode: str
    decisions: list[dict[str, Any]]
    events: list[dict[str, Any]]
    stick: Stick
    summary: Any

    def window(self) -> list[dict[str, Any]]:
        """The ticks of the stick script (takeover to unplug)."""
        assert self.stick.start_tick is not None and self.stick.unplug_tick is not None
        return self.decisions[self.stick.start_tick : self.stick.unplug_tick]

    def losses(self) -> tuple[int, float]:
        """(times the pad was lost for >= LOST_GAP_S, simulated seconds without it), by the
        autonomy's own marker track (``cell``: current detection or within its grace
        period; ticks without a new frame carry no observation but keep the track)."""
        lost, unseen_s, last_seen = 0, 0.0, None
        counted = False
        rows = self.window()
        for prev, row in itertools.pairwise(rows):
            if row["cell"] is not None:
                last_seen, counted = row["t_s"], False
                continue
            unseen_s += row["t_s"] - prev["t_s"]
            if last_seen is not None and not counted and row["t_s"] - last_seen >= LOST_GAP_S:
                lost, counted = lost + 1, True
        return lost, round(unseen_s, 2)


async def _flight(tmp: Path, broker: MosquittoBroker, mode: str) -> Flown:
    policy = policy_args(tmp)
    with VirtualJoystick() as vj:
        joystick = JoystickConfig(device_index=vj.device_index)
        cfg = effective_config(
            None,
            {
                "logging.root": str(tmp / f"flights-{mode}"),
                "autonomy.policy": policy[1] if policy else None,
                "pilot.joystick": True,
                "pilot.joystick_index": vj.device_index,
                "mqtt.url": broker.url(),
                "mqtt.vehicle_id": f"teleop-{mode}",
                "mqtt.accept_commands": True,
            },
        )
        stick = Stick(vj, joystick)
        service = ServiceOptions(on_tick=stick.on_tick, seed=SEED)
        opts = FlyOptions(seed=SEED, speed=SPEED, max_flight_s=90.0)
        flying = asyncio.create_task(fly(cfg, opts, service, tmp / f"work-{mode}"))
        (tmp / f"work-{mode}").mkdir()
        url = parse_mqtt_url(broker.url())
        async with MqttCommander(url, f"teleop-{mode}") as cmd:
            await _first(flying, stick.took_over.wait(), 120.0)
            reply = await cmd.send("set_mode", {"mode": mode})
            assert reply["ok"], reply
            await _first(flying, stick.released.wait(), 60.0)
            await _first(flying, stick.held.wait(), 30.0)  # the deadman fires and holds
            reply = await cmd.send("land")
            assert reply["ok"], reply
            summary, result = await asyncio.wait_for(flying, 60.0)
    flight = result.flight_dir
    return Flown(
        mode,
        read_jsonl(flight / "decisions.jsonl"),
        read_jsonl(flight / "events.jsonl"),
        stick,
        summary,
    )


async def _first(flying: asyncio.Task[Any], waiting: Any, timeout_s: float) -> None:
    wait = asyncio.ensure_future(waiting)
    done, _ = await asyncio.wait({flying, wait}, timeout=timeout_s, return_when="FIRST_COMPLETED")
    if wait not in done:
        wait.cancel()
        if flying in done:
            raise AssertionError(f"the flight ended first: {flying.result()[0]}")
        raise AssertionError(f"timed out after {timeout_s} s")


@pytest.fixture(scope="module")
def broker(tmp_path_factory: pytest.TempPathFactory) -> Iterator[MosquittoBroker]:
    running = MosquittoBroker(tmp_path_factory.mktemp("teleop-broker"))
    running.start()
    try:
        yield running
    finally:
        running.stop()


# one flight per fixture, so that each sets up inside the timeout of the first test that
# needs it (two flights in one fixture can outlast one test's timeout on a loaded machine)
@pytest.fixture(scope="module")
def assistive(tmp_path_factory: pytest.TempPathFactory, broker: MosquittoBroker) -> Flown:
    return asyncio.run(_flight(tmp_path_factory.mktemp("teleop"), broker, "assistive"))


@pytest.fixture(scope="module")
def manual(tmp_path_factory: pytest.TempPathFactory, broker: MosquittoBroker) -> Flown:
    return asyncio.run(_flight(tmp_path_factory.mktemp("teleop"), broker, "manual"))


MODES = ("assistive", "manual")


@pytest.mark.parametrize("mode", MODES)
def test_a_deflection_takes_authority_in_the_next_tick(
    mode: str, request: pytest.FixtureRequest
) -> None:
    flown: Flown = request.getfixturevalue(mode)
    k = flown.stick.start_tick
    assert k is not None
    before, after = flown.decisions[k - 1], flown.decisions[k]
    assert before["authority"] == "autonomy" and before["mode"] == "autonomous", before
    assert after["authority"] == "pilot" and after["mode"] == "assistive", after
    assert any(e.startswith("authority autonomy->pilot: stick") for e in after["events"])
    logged = [e for e in flown.events if e["message"].startswith("authority autonomy->pilot")]
    assert logged and 0.0 <= logged[0]["t_s"] - after["t_s"] < 0.05  # logged in that tick


def test_assistive_keeps_the_pad_in_view_where_manual_loses_it(
    assistive: Flown, manual: Flown
) -> None:
    modes = [r["mode"] for r in manual.window()]
    assert modes[0] == "assistive" and set(modes[modes.index("manual") :]) == {"manual"}
    assert {r["mode"] for r in assistive.window()} == {"assistive"}
    lost_a, unseen_a = assistive.losses()
    lost_m, unseen_m = manual.losses()
    print(
        f"pad lost: assistive {lost_a} times ({unseen_a} s unseen), "
        f"manual {lost_m} times ({unseen_m} s unseen), script {UNPLUG_S} s"
    )
    assert lost_m >= 1, "the stick script should turn the pad out of view in manual mode"
    assert lost_a < lost_m
    assert unseen_a < 0.5 * unseen_m


@pytest.mark.parametrize("mode", MODES)
def test_released_sticks_hover_after_the_deadman(mode: str, request: pytest.FixtureRequest) -> None:
    flown: Flown = request.getfixturevalue(mode)
    k = flown.stick.unplug_tick
    assert k is not None
    unplugged_t = flown.decisions[k - 1]["t_s"]
    deadman = [e for e in flown.events if e["message"].startswith("deadman: no pilot input")]
    assert deadman, f"{flown.mode}: no deadman event"
    fired_t = deadman[0]["t_s"]
    assert unplugged_t + 0.5 <= fired_t <= unplugged_t + 0.5 + 0.6, (unplugged_t, fired_t)
    held = [r for r in flown.decisions[k:] if fired_t <= r["t_s"] and r["phase"] != "land"]
    assert held, "no tick between the deadman and the landing"
    for r in held:
        sp = r["setpoint"]
        assert all(abs(sp[key]) < 1e-9 for key in sp), sp
        assert "deadman: no pilot input, hover" in r["reasons"]
    # the land command, with the pilot's authority and no pilot input, is the autopilot's
    # LAND: it comes down at once (not a hover until the flight time limit lands it)
    messages = [e["message"] for e in flown.events]
    assert not [m for m in messages if m.startswith("flight time limit")], messages[-8:]
    assert flown.summary.landed, flown.summary


def test_fly_assistive_with_the_simulated_pilot(tmp_path: Path) -> None:
    log_root = tmp_path / "flights"
    cmd = [
        sys.executable, "-m", "gcs.cli", "fly", "--mode", "assistive", "--pilot", "simulated",
        "--speed", f"{SPEED:g}", "--max-flight", "25", "--json", "--quiet",
        "--log-dir", str(log_root), *policy_args(tmp_path),
    ]  # fmt: skip
    done = subprocess.run(cmd, cwd=REPO, capture_output=True, text=True, timeout=240)
    assert done.returncode in (0, 1), done.stderr
    summary = json.loads(done.stdout)
    assert done.returncode == (0 if summary["landed_on_pad"] else 1)
    assert summary["landed"], summary
    assert summary["flight_s"] > 0 and summary["touchdown_error_m"] is not None
    decisions = read_jsonl(Path(summary["flight_dir"]) / "decisions.jsonl")
    # the autonomy took off and searched (phases advance under its authority only); the
    # simulated pilot takes over when the pad it sees is off its goal by more than the
    # override threshold, and then flies assistive, never manual
    phases = {r["phase"] for r in decisions}
    assert {"takeoff", "search"} <= phases, phases
    piloted = [r for r in decisions if r["authority"] == "pilot"]
    assert all(r["mode"] == "assistive" for r in piloted)
    print(f"simulated pilot: {len(piloted)} of {len(decisions)} ticks piloted; {summary}")
