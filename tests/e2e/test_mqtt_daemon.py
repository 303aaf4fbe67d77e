"""The real daemon (``helipad fly`` in a subprocess, SITL included) on a real mosquitto:
retained status, the last will after ``kill -9``, every
command with its reply against the flying vehicle, malformed/expired/unknown/unauthorised
commands refused with no effect, and a broker restart mid-flight that the flight never
notices.

Two flights: a watch-only vehicle (``t2``, no ``--mqtt-commands``) killed with SIGKILL once
it flies, and a commandable one (``t1``) that is commanded through its phases, sees the
broker restarted under it and is finally landed by an MQTT ``land``.
"""

from __future__ import annotations

import asyncio
import contextlib
import itertools
import json
import os
import signal
import statistics
import sys
import time
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pytest

from gcs.mqtt import MqttCommander, parse_mqtt_url
from tests.e2e.daemon_flights import REPO, SPEED, flight_dir, policy_args, read_jsonl

sys.path.insert(0, str(REPO / "tests" / "fixtures"))
from mosquitto import MosquittoBroker

sys.path.insert(0, str(REPO / "tests" / "gcs" / "mqtt"))
from mqtt_helpers import Listener, listen

pytestmark = pytest.mark.slow

FLYING = {"search", "approach", "switch", "align", "descend", "lost"}
KEEPALIVE_S = 10.0  # MqttConfig.keepalive_s, the daemon's default


@dataclass
class Daemon:
    proc: asyncio.subprocess.Process
    log_root: Path
    stderr_path: Path
    children: list[int] = field(default_factory=list)

    def stderr(self) -> str:
        return self.stderr_path.read_text(errors="replace")[-3000:]


def _children(pid: int) -> list[int]:
    """The direct children of ``pid`` (the SITL process of ``helipad fly``)."""
    found: list[int] = []
    with contextlib.suppress(OSError):
        for task in os.listdir(f"/proc/{pid}/task"):
            text = Path(f"/proc/{pid}/task/{task}/children").read_text()
            found += [int(x) for x in text.split()]
    return found


@contextlib.asynccontextmanager
async def daemon(
    tmp: Path, url: str, vehicle_id: str, *extra: str, max_flight_s: float = 90.0
) -> AsyncIterator[Daemon]:
    log_root = tmp / f"flights-{vehicle_id}"
    stderr_path = tmp / f"daemon-{vehicle_id}.err"
    cmd = [
        sys.executable, "-m", "gcs.cli", "fly", "--speed", f"{SPEED:g}", "--json",
        "--log-dir", str(log_root), "--max-flight", f"{max_flight_s:g}",
        "--mqtt", url, "--vehicle-id", vehicle_id, *policy_args(tmp), *extra,
    ]  # fmt: skip
    with stderr_path.open("wb") as err:
        proc = await asyncio.create_subprocess_exec(
            *cmd, cwd=REPO, stdout=asyncio.subprocess.PIPE, stderr=err
        )
    d = Daemon(proc, log_root, stderr_path)
    try:
        yield d
    finally:
        pids = [proc.pid, *_children(proc.pid), *d.children]
        for pid in pids:  # by PID only: the daemon and the SITL it started
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        with contextlib.suppress(ProcessLookupError):
            await proc.wait()


def _phase(listener: Listener, prefix: str) -> str | None:
    states = listener.on(f"{prefix}/telemetry/state")
    last = states[-1] if states else None
    return str(last["phase"]) if isinstance(last, dict) else None


async def _until(
    listener: Listener, what: Callable[[], bool], timeout_s: float, proc: Daemon
) -> None:
    try:
        await listener.wait_for(what, timeout_s)
    except TimeoutError:
        raise AssertionError(f"timed out; daemon stderr:\n{proc.stderr()}") from None


def _phase_events(events: list[dict[str, Any]], reason: str) -> list[str]:
    return [
        e["message"]
        for e in events
        if e["kind"] == "autonomy" and e["message"].startswith("phase ") and reason in e["message"]
    ]


# --- the watch-only vehicle, killed -------------------------------------------------------


def test_watch_only_daemon_refuses_commands_and_its_will_fires_on_kill_9(tmp_path: Path) -> None:
    broker = MosquittoBroker(tmp_path / "broker")
    broker.start()
    try:
        asyncio.run(_watch_only_and_kill(tmp_path, broker))
    finally:
        broker.stop()


async def _watch_only_and_kill(tmp: Path, broker: MosquittoBroker) -> None:
    prefix = "helipad/t2"
    async with (
        listen(parse_mqtt_url(broker.url()), f"{prefix}/#") as seen,
        daemon(tmp, broker.url(), "t2") as d,
    ):
        await _until(seen, _status_is(seen, f"{prefix}/status", "online"), 40.0, d)
        async with listen(parse_mqtt_url(broker.url()), f"{prefix}/status") as late:
            await late.wait_for(lambda: bool(late.messages), 5.0)
            _topic, body, retained = late.messages[0]
            assert retained and isinstance(body, dict) and body["status"] == "online", body
            assert body["commands"] == [] and body["vehicle_id"] == "t2"
        await _until(seen, lambda: _phase(seen, prefix) in FLYING, 60.0, d)
        async with MqttCommander(parse_mqtt_url(broker.url()), "t2") as cmd:
            for name in ("hold", "land", "set_mode"):
                args = {"mode": "manual"} if name == "set_mode" else None
                reply = await cmd.send(name, args)
                assert reply["code"] == "unauthorised" and reply["ok"] is False, reply
        await asyncio.sleep(1.0)  # several state messages later: still flying its mission
        assert _phase(seen, prefix) in FLYING, _phase(seen, prefix)
        d.children = _children(d.proc.pid)
        before = len(seen.on(f"{prefix}/status"))
        killed = time.monotonic()
        os.kill(d.proc.pid, signal.SIGKILL)
        offline = _status_is(seen, f"{prefix}/status", "offline", after=before)
        await _until(seen, offline, KEEPALIVE_S, d)
        will_s = time.monotonic() - killed
        body = _dicts(seen, f"{prefix}/status")[-1]
        assert body["reason"] == "connection lost", body
        print(f"last will after kill -9: {will_s * 1000:.1f} ms")
    flights = list(d.log_root.iterdir())
    events = read_jsonl(flights[0] / "events.jsonl") if flights else []
    changed = _phase_events(events, "hold command") + _phase_events(events, "land command")
    changed += [e["message"] for e in events if e["message"].startswith("mode ")]
    assert not changed, f"a refused command had an effect: {changed}"


def _status_is(listener: Listener, topic: str, status: str, after: int = 0) -> Callable[[], bool]:
    def check() -> bool:
        return any(b.get("status") == status for b in _dicts(listener, topic)[after:])

    return check


def _dicts(listener: Listener, topic: str) -> list[dict[str, Any]]:
    return [b for b in listener.on(topic) if isinstance(b, dict)]


# --- the commandable vehicle -------------------------------------------------------------


@dataclass
class Script:
    broker: MosquittoBroker
    prefix: str = "helipad/t1"
    replies: dict[str, dict[str, Any]] = field(default_factory=dict)
    # wall time of the replies to the accepted hold and land: they map to the phase
    # changes those commands caused in the daemon's log (next tick), i.e. to its clock
    anchors: dict[str, float] = field(default_factory=dict)
    outage: tuple[float, float] = (0.0, 0.0)  # wall: broker stopped, broker back
    reconnect_s: float = 0.0


def test_commands_and_broker_restart_against_the_flying_daemon(tmp_path: Path) -> None:
    broker = MosquittoBroker(tmp_path / "broker")
    broker.start()
    try:
        script, d, out = asyncio.run(_commanded_flight(tmp_path, broker))
    finally:
        broker.stop()
    summary = json.loads(out)
    assert d.proc.returncode == (0 if summary["landed_on_pad"] else 1), d.stderr()
    assert summary["landed"], summary
    flight = flight_dir(d.log_root)
    events = read_jsonl(flight / "events.jsonl")
    decisions = read_jsonl(flight / "decisions.jsonl")
    # each accepted command changed the phase once; the refused ones never did
    assert _phase_events(events, "hold command") == [_hold_change(events)]
    assert len(_phase_events(events, "abort command")) == 1
    assert len(_phase_events(events, "resume command")) == 2
    assert len(_phase_events(events, "land command")) == 1
    assert _phase_events(events, "takeoff command") == ["phase idle->takeoff: takeoff command"]
    modes = [e["message"] for e in events if e["message"].startswith("mode ")]
    assert modes[:2] == [
        "mode autonomous->assistive: command",
        "mode assistive->autonomous: command",
    ]
    assert any("authority autonomy->pilot: stick" in e["message"] for e in events)
    _check_outage(script, decisions, events)
    print(f"bridge reconnect after the broker came back: {script.reconnect_s * 1000:.0f} ms")


def _phase_t(events: list[dict[str, Any]], reason: str) -> float:
    return float(next(e["t_s"] for e in events if e["message"].endswith(reason)))


def _hold_change(events: list[dict[str, Any]]) -> str:
    found = _phase_events(events, "hold command")
    assert found, "no hold"
    return found[0]


def _check_outage(
    script: Script, decisions: list[dict[str, Any]], events: list[dict[str, Any]]
) -> None:
    """The control loop kept its cadence through the broker's outage; no failsafe began
    because of it (failsafes the loaded machine causes anyway also begin outside it)."""
    # the daemon's clock follows the SITL, which a loaded machine may run slower than
    # SPEED: map wall time to the daemon's clock through the two commands around the
    # outage (each logged at the first tick after its reply), not through SPEED
    (w0, w1) = (script.anchors["hold"], script.anchors["land"])
    (t0, t1) = (_phase_t(events, "hold command"), _phase_t(events, "land command"))
    assert w0 < script.outage[0] < script.outage[1] < w1 and t0 < t1, (script, t0, t1)
    rate = (t1 - t0) / (w1 - w0)  # daemon seconds per wall second
    # a sanity bound on the mapping, not a speed goal: a loaded CI machine ran this SITL at
    # 0.4 of SPEED once
    assert 0.1 * SPEED < rate < 1.5 * SPEED, rate
    down, up = (t0 + (w - w0) * rate for w in script.outage)
    window = (down, up + script.reconnect_s * rate + 1.0)
    ticks = [r["t_s"] for r in decisions]
    gaps = [(b["t_s"] - a["t_s"], b) for a, b in itertools.pairwise(decisions)]
    inside = [g for g, r in gaps if window[0] <= r["t_s"] <= window[1]]
    phases = {r["phase"] for _, r in gaps if window[0] <= r["t_s"] <= window[1]}
    # against the same phases elsewhere in the flight (the tick rate depends on the camera
    # and on what the detector sees)
    outside = [
        g for g, r in gaps if r["phase"] in phases and not window[0] <= r["t_s"] <= window[1]
    ]
    assert len(inside) >= 5, (window, ticks[:3], ticks[-3:])
    # the loaded machine stretches ticks everywhere; a bridge that blocked the loop would
    # stand out against the rest of the same flight
    assert statistics.median(inside) <= 2.0 * statistics.median(outside), (inside, outside)
    assert max(inside) <= max(1.0, 2.0 * max(outside)), (max(inside), max(outside))
    streamed = [r["streaming"] for r in decisions if window[0] <= r["t_s"] <= window[1]]
    assert all(streamed), "setpoints stopped during the broker outage"
    starts = [e["t_s"] for e in events if e["kind"] == "failsafe" and "began" in e["message"]]
    began = [t for t in starts if window[0] <= t <= window[1]]
    rate_outside = len(starts) / max(1.0, ticks[-1] - ticks[0])
    allowed = int(rate_outside * (window[1] - window[0]) * 3) + 1
    assert len(began) <= allowed, (began, rate_outside)


async def _commanded_flight(tmp: Path, broker: MosquittoBroker) -> tuple[Script, Daemon, str]:
    s = Script(broker)
    async with daemon(tmp, broker.url(), "t1", "--mqtt-commands", max_flight_s=100.0) as d:
        async with listen(parse_mqtt_url(broker.url()), f"{s.prefix}/#") as seen:
            await _until(seen, lambda: _phase(seen, s.prefix) in FLYING, 60.0, d)
            async with MqttCommander(parse_mqtt_url(broker.url()), "t1") as cmd:
                await _refused(s, seen, cmd)
                await _accepted(s, seen, cmd, d)
        await _restart_broker(s, tmp, d)
        async with listen(parse_mqtt_url(broker.url()), f"{s.prefix}/#") as seen:
            await asyncio.sleep(3.0)  # flying on autonomously after the outage
            assert _phase(seen, s.prefix) in FLYING, _phase(seen, s.prefix)
            async with MqttCommander(parse_mqtt_url(broker.url()), "t1") as cmd:
                reply = await cmd.send("land")
                assert reply["code"] == "ok", reply
                s.anchors["land"] = float(str(reply["timestamp_s"]))
            out, _ = await asyncio.wait_for(d.proc.communicate(), 120.0)
            offline = _dicts(seen, f"{s.prefix}/status")
            assert offline and offline[-1]["status"] == "offline", offline
            assert offline[-1]["reason"] == "shutdown"
    return s, d, out.decode()


async def _refused(s: Script, seen: Listener, cmd: MqttCommander) -> None:
    """Each refused command is answered with its code; none changes the phase."""
    before = _phase(seen, s.prefix)
    reply = await cmd.send("takeoff")
    assert reply["code"] == "rejected" and "takeoff needs" in str(reply["message"]), reply
    reply = await cmd.send_raw("hold", b'{"id": "no-stamp", "ttl_s": 2}', "no-stamp")
    assert reply["code"] == "malformed", reply
    n = len(seen.on(f"{s.prefix}/cmd/hold/reply"))
    await cmd.publish_raw("hold", b"not json at all")
    await seen.wait_for(lambda: len(seen.on(f"{s.prefix}/cmd/hold/reply")) > n, 5.0)
    assert _dicts(seen, f"{s.prefix}/cmd/hold/reply")[-1]["code"] == "malformed"
    reply = await cmd.send("hold", timestamp_s=time.time() - 10.0, ttl_s=2.0)
    assert reply["code"] == "expired", reply
    reply = await cmd.send("hold", timestamp_s=time.time() + 60.0, ttl_s=2.0)
    assert reply["code"] == "malformed", reply  # from the future
    reply = await cmd.send("fly_away")
    assert reply["code"] == "unknown_command", reply
    reply = await cmd.send("set_mode", {"mode": "sideways"})
    assert reply["code"] == "malformed", reply
    reply = await cmd.send("hold", {"speed": 3})
    assert reply["code"] == "malformed", reply
    await asyncio.sleep(0.6)  # a few state messages later
    after = _phase(seen, s.prefix)
    assert after != "hold" and (after == before or after in FLYING), (before, after)


async def _accepted(s: Script, seen: Listener, cmd: MqttCommander, d: Daemon) -> None:
    async def phase_is(*phases: str) -> None:
        await _until(seen, lambda: _phase(seen, s.prefix) in phases, 15.0, d)

    reply = await cmd.send("hold", request_id="hold-once")
    assert reply["code"] == "ok" and "hold" in str(reply["message"]), reply
    s.anchors["hold"] = float(str(reply["timestamp_s"]))
    again = await cmd.send("hold", request_id="hold-once")  # a redelivery: same answer
    assert again["code"] == "ok" and again["message"] == reply["message"], again
    await phase_is("hold")
    reply = await cmd.send("hold")
    assert reply["code"] == "rejected" and "already" in str(reply["message"]), reply
    reply = await cmd.send("resume")
    assert reply["code"] == "ok", reply
    await phase_is(*FLYING)
    reply = await cmd.send("set_mode", {"mode": "assistive"})
    assert reply["code"] == "ok", reply
    await _until(seen, lambda: _state(seen, s.prefix).get("authority") == "pilot", 10.0, d)
    assert _state(seen, s.prefix)["mode"] == "assistive"
    reply = await cmd.send("set_mode", {"mode": "autonomous"})
    assert reply["code"] == "ok", reply
    await _until(seen, lambda: _state(seen, s.prefix).get("authority") == "autonomy", 10.0, d)
    for _ in range(10):  # a remote stick: takes authority, then resume hands it back
        reply = await cmd.send("pilot", {"right": 0.4})
        assert reply["code"] == "ok", reply
        await asyncio.sleep(0.05)
    await _until(seen, lambda: _state(seen, s.prefix).get("authority") == "pilot", 10.0, d)
    # sticks released (a held deflection, fresh for 0.5 s, would take over again at once)
    reply = await cmd.send("pilot", {})
    assert reply["code"] == "ok", reply
    reply = await cmd.send("resume")
    assert reply["code"] == "ok", reply
    await _until(seen, lambda: _state(seen, s.prefix).get("authority") == "autonomy", 10.0, d)
    reply = await cmd.send("abort")
    assert reply["code"] == "ok", reply
    await phase_is("abort")
    reply = await cmd.send("resume")
    assert reply["code"] == "ok", reply
    await phase_is(*FLYING)
    # the hold of the abort stopped the setpoint stream: wait until it runs again
    await _until(seen, lambda: _state(seen, s.prefix).get("velocity_control") is True, 15.0, d)


def _state(seen: Listener, prefix: str) -> dict[str, Any]:
    states = _dicts(seen, f"{prefix}/telemetry/state")
    return states[-1] if states else {}


async def _restart_broker(s: Script, tmp: Path, d: Daemon) -> None:
    """Stop the broker mid-flight, keep it down 2 s, start it again on the same port."""
    down = time.time()
    s.broker.stop()
    await asyncio.sleep(2.0)
    s.broker.start()
    up_wall = time.time()
    s.outage = (down, up_wall)
    async with listen(parse_mqtt_url(s.broker.url()), f"{s.prefix}/status") as st:
        await _until(st, _status_is(st, f"{s.prefix}/status", "online"), 15.0, d)
        body = _dicts(st, f"{s.prefix}/status")[-1]
    s.reconnect_s = max(0.0, float(body["timestamp_s"]) - up_wall)
    assert d.proc.returncode is None, "the daemon died with the broker"
