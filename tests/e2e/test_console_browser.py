"""The operator console in a real browser: Debian's Chromium, headless, driven by Playwright,
against ``helipad fly --web`` (the bundled SITL and the real daemon in a subprocess).

One flight for the module: the page loads with no console errors, both cameras' frames
arrive and change, telemetry updates, the top-down view draws the vehicle and the geofence
and its trail grows, the status answers as the OpenAPI document says, the
past-flights page lists this flight; an observer's hold is refused and changes nothing;
the commander's hold and then resume each show their reply, change the phase and are
recorded as ``command`` events, and while the vehicle holds, the pad's centre drawn on the
frame is where the telemetry says it is. Without a flight: the page reconnects by itself
when the server comes back (a console in a thread), and the fleet page lists two vehicles
publishing at once (their real MQTT bridges on a real mosquitto).
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import threading
import time
import urllib.request
from collections.abc import AsyncIterator, Awaitable, Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from control.signals import CameraName
from tests.e2e.daemon_flights import REPO, policy_args, read_jsonl

sys.path.insert(0, str(REPO / "tests" / "fixtures"))
sys.path.insert(0, str(REPO / "tests" / "gcs" / "web"))
from chromium import INSTALL_HINT, find_chromium
from console_rig import Frame, image, rig, tick
from mosquitto import free_tcp_port
from openapi_check import check

pytestmark = pytest.mark.slow

TOKEN = "browser-test-commander-token"
FLYING = {"search", "approach", "switch", "align", "descend", "lost"}


def _chromium() -> str:
    found = find_chromium()
    if found is None:
        if os.environ.get("CI") == "true":
            pytest.fail(f"CI=true and {INSTALL_HINT}", pytrace=False)
        pytest.skip(INSTALL_HINT)
    return found


def _children(pid: int) -> list[int]:
    found: list[int] = []
    with contextlib.suppress(OSError):
        for task in os.listdir(f"/proc/{pid}/task"):
            found += [int(x) for x in Path(f"/proc/{pid}/task/{task}/children").read_text().split()]
    return found


@dataclass
class Flight:
    base: str
    log_root: Path
    stderr_path: Path

    def status(self) -> dict[str, Any]:
        with urllib.request.urlopen(f"{self.base}/api/v1/status", timeout=5) as resp:
            data = resp.read()
            check(
                self.base, "get", "/api/v1/status", resp.status, resp.headers["Content-Type"], data
            )
        body: dict[str, Any] = json.loads(data)
        return body

    def until(self, what: Callable[[dict[str, Any]], bool], timeout_s: float) -> dict[str, Any]:
        deadline = time.monotonic() + timeout_s
        last: dict[str, Any] = {}
        while time.monotonic() < deadline:
            with contextlib.suppress(OSError):
                last = self.status()
                if what(last):
                    return last
            time.sleep(0.2)
        tail = self.stderr_path.read_text(errors="replace")[-3000:]
        raise AssertionError(f"timed out; last status {last.get('phase')}; daemon:\n{tail}")

    def events(self) -> list[dict[str, Any]]:
        folders = [p for p in self.log_root.iterdir() if p.is_dir()]
        return read_jsonl(folders[0] / "events.jsonl")


@pytest.fixture(scope="module")
def flight(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Flight]:
    tmp = tmp_path_factory.mktemp("console")
    port = free_tcp_port()
    log_root, stderr_path = tmp / "flights", tmp / "daemon.err"
    cmd = [
        sys.executable, "-m", "gcs.cli", "fly", "--speed", "1", "--web", f"127.0.0.1:{port}",
        "--log-dir", str(log_root), "--max-flight", "120", *policy_args(tmp),
    ]  # fmt: skip
    env = {**os.environ, "HELIPAD_WEB_TOKEN": TOKEN}
    with stderr_path.open("wb") as err:
        proc = subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=err)
    f = Flight(f"http://127.0.0.1:{port}", log_root, stderr_path)
    try:
        f.until(lambda s: s["phase"] in FLYING, 90.0)
        yield f
    finally:
        for pid in [proc.pid, *_children(proc.pid)]:  # by PID only: the daemon and its SITL
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
        proc.wait()


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    executable = _chromium()
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=executable, args=["--no-sandbox"])
        try:
            yield b
        finally:
            b.close()


# a camera's picture as the page drew it (the frame and its overlay, from the worker that
# draws it): its size, how many frames it has drawn and a hash of its pixels; null before
# its first frame
_FRAME_PRINT = """async (name) => {
  const p = await cameraPixels(name);
  if (!p) return null;
  const d = p.data;
  let h = 0; for (let i = 0; i < d.length; i += 61) h = (h * 31 + d[i]) | 0;
  return [p.width, p.height, p.frames, h];
}"""


# the red cross the overlay draws at the pad's centre, in the image-normalised coordinates
# of the telemetry's pad (u, v in [-1, 1]); null when no red is drawn (a frame where the
# detector found nothing: its "no pad" label, also red, is in the rows skipped)
_CROSS = """async (name) => {
  const p = await cameraPixels(name);
  if (!p) return null;
  const w = p.width, h = p.height, d = p.data;
  let n = 0, sx = 0, sy = 0;
  for (let y = 24; y < h; y++) for (let x = 0; x < w; x++) {  // below the detector's label
    const i = 4 * (y * w + x);
    if (d[i] > 180 && d[i + 1] < 90 && d[i + 2] < 90) { n++; sx += x; sy += y; }
  }
  return n < 5 ? null : [2 * (sx / n + 0.5) / w - 1, 2 * (sy / n + 0.5) / h - 1];
}"""


def _pad_seen(page: Any) -> tuple[str, float, float] | None:
    """The pad as the telemetry panel shows it ("forward u 0.07 v 0.67 …"): camera, u, v."""
    words = page.inner_text("#t-pad").split()
    if len(words) < 5 or words[1] != "u":
        return None
    return words[0], float(words[2]), float(words[4])


def _overlay_follows_the_pad(page: Any, tolerance: float) -> None:
    """Three times, the centre drawn on a camera's frame is where the telemetry says the pad
    is (the vehicle holding still, so the frame and the tick agree)."""
    matched = 0
    deadline = time.monotonic() + 30
    while matched < 3 and time.monotonic() < deadline:
        seen = _pad_seen(page)
        cross = None if seen is None else page.evaluate(_CROSS, seen[0])
        if seen is not None and cross is not None:  # a frame with the pad, a tick with it
            _, u, v = seen
            assert abs(cross[0] - u) < tolerance and abs(cross[1] - v) < tolerance, (cross, seen)
            matched += 1
            time.sleep(0.5)
        time.sleep(0.1)
    assert matched == 3, f"the pad and its drawn centre seen together {matched} times"


def _until(check_: Callable[[], Any], timeout_s: float, what: str) -> Any:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = check_()
        if value:
            return value
        time.sleep(0.1)
    raise AssertionError(f"timed out waiting for {what}")


def test_page_loads_clean_and_shows_live_frames_and_telemetry(flight: Flight, browser: Any) -> None:
    page = browser.new_page(viewport={"width": 1400, "height": 900})
    problems: list[str] = []
    page.on("console", lambda m: problems.append(m.text) if m.type == "error" else None)
    page.on("pageerror", lambda e: problems.append(str(e)))
    page.goto(flight.base + "/")
    page.wait_for_selector("#conn[data-state=up]", timeout=10_000)
    for camera in ("forward", "down"):
        first = _until(lambda c=camera: page.evaluate(_FRAME_PRINT, c), 10, camera)
        assert first[0] >= 160 and first[1] >= 120, first
        _until(lambda c=camera, f=first: (page.evaluate(_FRAME_PRINT, c) or f)[3] != f[3],
               10, f"a new {camera} frame")  # fmt: skip
    ticks = int(page.inner_text("#t-seq"))
    _until(lambda: int(page.inner_text("#t-seq")) > ticks + 10, 5, "telemetry")
    assert page.inner_text("#phase") in FLYING | {"land", "landed"}
    # the top-down view: the vehicle and the geofence drawn, the trail growing as it flies
    top = "() => [trail.e.length, trail.t, topPlot.data[3][0].length, topPlot.data[2][0].length]"
    first = page.evaluate(top)
    _until(lambda: (now := page.evaluate(top))[0] > 1 and now[1] > first[1] and min(now[2:]) > 0,
           5, f"the top-down view to draw and its trail to grow (first {first})")  # fmt: skip
    assert page.inner_text("#role") == "observer"
    assert "fps" in page.inner_text("#t-video")
    # the past flights: this one, in progress, with its logs to download
    page.goto(flight.base + "/flights")
    folder = next(p for p in flight.log_root.iterdir() if p.is_dir())
    page.wait_for_selector(f"#flight-{folder.name}", timeout=10_000)
    text = page.inner_text(f"#flight-{folder.name}")
    assert "in progress" in text and "mavlink.tlog" in text and "events.jsonl" in text, text
    assert problems == [], problems
    page.close()


def _command(page: Any, name: str) -> str:
    page.click(f"button[data-cmd={name}]")
    page.wait_for_selector("#confirm[open]")
    page.click("#confirm-ok")
    reply = page.locator("#reply")
    _until(lambda: reply.inner_text().startswith(f"{name}: "), 10, f"the {name} reply")
    text: str = reply.inner_text()
    return text


def test_an_observer_is_refused_and_nothing_changes(flight: Flight, browser: Any) -> None:
    page = browser.new_page()
    page.goto(flight.base + "/")
    page.wait_for_selector("#conn[data-state=up]", timeout=10_000)
    reply = _command(page, "hold")
    assert reply.startswith("hold: unauthorised") and "observers may not command" in reply, reply
    assert page.get_attribute("#reply", "data-ok") == "false"
    assert flight.status()["phase"] != "hold"
    page.close()


def test_the_commander_holds_and_resumes_through_the_command_layer(
    flight: Flight, browser: Any
) -> None:
    page = browser.new_page()
    page.goto(f"{flight.base}/#token={TOKEN}")
    page.wait_for_selector("#conn[data-state=up]", timeout=10_000)
    _until(lambda: page.inner_text("#role") == "commander", 5, "the commander role")
    flight.until(lambda s: s["phase"] in FLYING, 30.0)
    # a cancelled confirmation sends nothing
    page.click("button[data-cmd=hold]")
    page.click("#confirm-cancel")
    assert flight.status()["phase"] != "hold"
    # hold while a camera sees the pad (not in the moment of a camera switch), so that the
    # hover keeps it in view for the overlay's check
    _until(lambda: _pad_seen(page), 30, "the pad seen by a camera")
    reply = _command(page, "hold")
    assert reply.startswith("hold: ok"), reply
    _until(lambda: page.inner_text("#phase") == "hold", 5, "the page to show hold")
    time.sleep(1.0)  # the hold settles: the pad stands still in the image
    _overlay_follows_the_pad(page, 0.1)
    reply = _command(page, "resume")
    assert reply.startswith("resume: ok"), reply
    flight.until(lambda s: s["phase"] != "hold", 10.0)
    page.close()
    time.sleep(1.0)  # the flight log flushes every 0.5 s
    audited = [(e["command"], e["transport"], e["code"]) for e in flight.events()
               if e["kind"] == "command"]  # fmt: skip
    assert audited == [("hold", "web", "unauthorised"), ("hold", "web", "ok"),
                       ("resume", "web", "ok")], audited  # fmt: skip


def _udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as udp:
        udp.bind(("127.0.0.1", 0))
        return int(udp.getsockname()[1])


def test_the_page_says_what_the_daemon_waits_for_before_the_autopilot_answers(
    browser: Any, tmp_path: Path
) -> None:
    """``helipad run --web`` with no autopilot on its link, its cameras the bundled SITL's
    camera server (its autopilot on another port, the vehicle 2 m south of the pad): the page
    says on what the daemon waits and for how long, shows both cameras live with the pad's
    centre drawn where the vision found it on the forward one, refuses the commander's
    take-off, and, once a SIGTERM ends the run in its wait, that the console is gone."""
    port, link = free_tcp_port(), f"udpin:127.0.0.1:{_udp_port()}"
    video = free_tcp_port()
    sitl = subprocess.Popen(
        [sys.executable, "-m", "gcs.cli", "sitl", "--mavlink", f"udpin:127.0.0.1:{_udp_port()}",
         "--video-port", str(video), "--start-north", "-2.0", "--seed", "0"],
        cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    env = {**os.environ, "HELIPAD_WEB_TOKEN": TOKEN, "HELIPAD_LINK_CONNECT_TIMEOUT_S": "60"}
    cameras = f"http://127.0.0.1:{video}"
    cmd = [sys.executable, "-m", "gcs.cli", "run", "--once", "--start", "--web",
           f"127.0.0.1:{port}", "--connect", link, "--video", f"{cameras}/forward.mjpg",
           "--video-down", f"{cameras}/downward.mjpg",
           "--log-dir", str(tmp_path / "flights")]  # fmt: skip
    proc = subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)  # fmt: skip
    try:
        page = browser.new_page()
        problems: list[str] = []
        page.on("console", lambda m: problems.append(m.text) if m.type == "error" else None)
        page.on("pageerror", lambda e: problems.append(str(e)))
        _until(lambda: _answers(f"http://127.0.0.1:{port}/"), 20, "the console")
        page.goto(f"http://127.0.0.1:{port}/#token={TOKEN}")
        page.wait_for_selector("#conn[data-state=up]", timeout=10_000)
        page.wait_for_selector("#waiting", state="visible", timeout=5_000)
        said = page.inner_text("#waiting")
        assert said.startswith(f"Waiting for the autopilot on {link}: ") and "of 60 s" in said
        assert page.inner_text("#phase") == "connecting"
        for camera in ("forward", "down"):  # live before the autopilot answers
            first = _until(lambda c=camera: page.evaluate(_FRAME_PRINT, c), 15, camera)
            _until(lambda c=camera, f=first: (page.evaluate(_FRAME_PRINT, c) or f)[2] > f[2],
                   5, f"more {camera} frames")  # fmt: skip
        cross = _until(lambda: page.evaluate(_CROSS, "forward"), 10, "the pad's centre drawn")
        assert abs(cross[0]) < 0.9 and abs(cross[1]) < 0.9, cross  # in the frame, not at its edge
        page.screenshot(path=str(tmp_path / "connecting.png"))
        assert flight_status(port)["state"] == "connecting"
        assert page.inner_text("#t-link") == f"waiting for the autopilot on {link}"
        _until(lambda: page.inner_text("#waiting") != said, 5, "the seconds waited to count up")
        _until(lambda: page.inner_text("#role") == "commander", 5, "the commander role")
        assert problems == [], problems
        reply = _command(page, "takeoff")
        assert reply.startswith("takeoff: rejected") and "no vehicle yet" in reply, reply
        proc.send_signal(signal.SIGTERM)  # stopped in the wait: the console goes with the run
        assert proc.wait(timeout=30) == 0
        page.wait_for_selector("#conn[data-state=down]", timeout=10_000)
        assert not (tmp_path / "flights").exists()
        page.close()
    finally:
        for child in (proc, sitl):
            with contextlib.suppress(ProcessLookupError):
                os.kill(child.pid, signal.SIGKILL)
            child.wait()


def flight_status(port: int) -> dict[str, Any]:
    with urllib.request.urlopen(f"http://127.0.0.1:{port}/api/v1/status", timeout=5) as resp:
        body: dict[str, Any] = json.loads(resp.read())
    return body


def _answers(url: str) -> bool:
    with contextlib.suppress(OSError), urllib.request.urlopen(url, timeout=2):
        return True
    return False


class InThread:
    """``scene(ready, stop)`` on its own event loop in a thread: it sets ``ready`` once
    serving and returns when ``stop`` is set (at the ``with`` block's end)."""

    def __init__(self, scene: Callable[[threading.Event, asyncio.Event], Awaitable[None]]) -> None:
        self.ready = threading.Event()
        self._scene = scene
        self._stop: asyncio.Event | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread = threading.Thread(target=lambda: asyncio.run(self._main()), daemon=True)

    def __enter__(self) -> InThread:
        self._thread.start()
        assert self.ready.wait(15), "the scene did not start"
        return self

    def __exit__(self, *exc: object) -> None:
        assert self._loop is not None and self._stop is not None
        self._loop.call_soon_threadsafe(self._stop.set)
        self._thread.join(10)

    async def _main(self) -> None:
        self._loop, self._stop = asyncio.get_running_loop(), asyncio.Event()
        await self._scene(self.ready, self._stop)


async def _every(stop: asyncio.Event, period_s: float) -> AsyncIterator[int]:
    n = 0
    while not stop.is_set():
        n += 1
        yield n
        with contextlib.suppress(TimeoutError):
            await asyncio.wait_for(stop.wait(), period_s)


def console_scene(port: int) -> InThread:
    """The console without a daemon (``console_rig``), a tick every 50 ms."""

    async def scene(ready: threading.Event, stop: asyncio.Event) -> None:
        async with rig(port) as r:
            ready.set()
            async for n in _every(stop, 0.05):
                tick(r.feed, 0.05 * n)
                r.frames[CameraName.DOWN] = Frame(n, image(n))  # a camera whose frames change

    return InThread(scene)


def test_the_page_reconnects_when_the_server_comes_back(browser: Any) -> None:
    port = free_tcp_port()
    page = browser.new_page()
    with console_scene(port):
        page.goto(f"http://127.0.0.1:{port}/")
        page.wait_for_selector("#conn[data-state=up]", timeout=10_000)
        _until(lambda: int(page.inner_text("#t-seq")) > 5, 5, "telemetry")
    page.wait_for_selector("#conn[data-state=down]", timeout=10_000)
    stalled = page.inner_text("#t-seq")
    time.sleep(0.5)
    assert page.inner_text("#t-seq") == stalled  # nothing comes while the server is away
    with console_scene(port):  # a restarted daemon: its ticks count from 1 again
        page.wait_for_selector("#conn[data-state=up]", timeout=15_000)
        _until(lambda: page.inner_text("#t-seq") != stalled, 5, "telemetry after reconnecting")
        assert page.inner_text("#phase") == "approach"
        first = _until(lambda: page.evaluate(_FRAME_PRINT, "down"), 5, "a frame")
        _until(lambda: (page.evaluate(_FRAME_PRINT, "down") or first)[3] != first[3], 5,
               "the camera stream back after reconnecting")  # fmt: skip
    page.close()


def test_the_fleet_page_lists_two_vehicles_flying_at_once(browser: Any, tmp_path: Path) -> None:
    from mosquitto import MosquittoBroker

    from gcs.mqtt import FleetWatcher, MqttBridge, MqttConfig, parse_mqtt_url
    from gcs.urls import Listen
    from gcs.web.fleet import FleetConsole

    broker = MosquittoBroker(tmp_path / "broker")
    broker.start()
    port = free_tcp_port()

    async def scene(ready: threading.Event, stop: asyncio.Event) -> None:
        address = parse_mqtt_url(broker.url())
        watcher = FleetWatcher(address)
        async with contextlib.AsyncExitStack() as stack:
            bridges = [
                await stack.enter_async_context(
                    MqttBridge(MqttConfig(broker=address, vehicle_id=v), _NoCommands())
                )
                for v in ("alpha", "bravo")
            ]
            await stack.enter_async_context(FleetConsole(watcher, Listen("127.0.0.1", port)))
            watching = asyncio.create_task(watcher.run())
            ready.set()
            async for _ in _every(stop, 0.1):  # two vehicles flying: a state every tick
                for bridge, phase in zip(bridges, ("search", "descend"), strict=True):
                    bridge.offer("state", {"phase": phase, "authority": "autonomy",
                                           "mode": "autonomous", "failsafes": []})  # fmt: skip
            watching.cancel()

    try:
        with InThread(scene):
            page = browser.new_page()
            problems: list[str] = []
            page.on("console", lambda m: problems.append(m.text) if m.type == "error" else None)
            page.goto(f"http://127.0.0.1:{port}/")
            for vehicle, phase in (("alpha", "search"), ("bravo", "descend")):
                row = page.locator(f"#vehicle-{vehicle}")
                _until(lambda r=row, p=phase: r.count() == 1 and p in r.inner_text(), 15,
                       f"{vehicle} in the fleet")  # fmt: skip
                assert "online" in row.inner_text()
            assert page.inner_text("#count") == "2" and problems == [], problems
            page.close()
    finally:
        broker.stop()


class _NoCommands:
    def command(self, name: str, args: Any, now_s: float) -> Any:
        raise AssertionError("the fleet view sends no command")
