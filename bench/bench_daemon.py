"""The whole daemon, timed: frame arrival → setpoint on the wire,
the 50 Hz setpoint stream's jitter, and the daemon's CPU at 30 fps 640×480.

    .venv/bin/python bench/bench_daemon.py [--seconds 30] [--json]

Set-up, all real parts over loopback:

- the real SITL process (``helipad sitl --no-video``, PX4, speed 1) is the autopilot;
- a child process ("the world") serves a 640×480 MJPEG stream at 30 fps of rendered frames
  with the pad in view, and relays the MAVLink UDP between the SITL and the daemon,
  stamping (``time.monotonic()``, system-wide on Linux) every SET_POSITION_TARGET_LOCAL_NED
  the daemon sends;
- the daemon (``run_service``) runs in this process, ``link.setpoint_rate_hz = 50``; it
  takes off, enters velocity control and flies on the frames; after ``--seconds`` of
  velocity control it is stopped (land).

Latency: each tick gives the observation's age (``on_sight``: the tick's time less the
observation's stamp, the frame's arrival, both on the daemon's clock, which follows the
autopilot's), so the frame's arrival in monotonic time is the tick's monotonic time less
that age; and ``on_tick`` gives the setpoint the tick set. (One mapping between the two
clocks for the whole run would not do: the SITL's clock drifts against the wall by
milliseconds over a run, more when the machine is busy.) Its latency
is the first packet on the wire carrying that setpoint (ticks whose setpoint equals the
previous one are skipped: no packet can tell them apart). Two numbers: to the
``set_velocity`` call (the daemon's own work: decode → detect → autonomy → watchdog) and to
the wire (plus the wait for the stream's next 50 Hz slot, 0–20 ms by design).

Baselines in the same run: the detector alone on the same frames (the floor of the
latency) and the vehicle link alone (no daemon: the same SITL, relay and 50 Hz stream,
``set_velocity`` at 30 Hz) for the stream's jitter and the CPU.

``--console``: the daemon once more with the operator console on (``web.camera_fps`` 30,
or ``--console-fps``)
and a client in a process of its own watching it as the page does (the live WebSocket and
the forward camera's MJPEG; at nice 19, as it stands in for a browser on another device):
the daemon's latency and CPU with the console watched, beside
the run without it; and, at the client, each frame's age on arrival (its
``X-Frame-Arrival`` decode time to the client's read, the same system-wide monotonic
clock), the frames and telemetry messages received per second. With ``--browser`` the
watcher is the console's live page in Debian's Chromium instead (headless, Playwright, nice
19), which reads the camera and the WebSocket as an operator's page does; the page's worker
counts the frames it drew and the page the telemetry messages; ``--browser-idle`` runs it in
the kernel's idle scheduling class (``chrt --idle 0``) as well.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import multiprocessing as mp
import os
import resource
import socket
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

os.environ.setdefault("MAVLINK20", "1")

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from control.signals import CameraName, Decision, Observation, Telemetry  # noqa: E402
from gcs.commands.config import effective_config  # noqa: E402
from gcs.daemon.service import ServiceOptions, run_service  # noqa: E402

FPS = 30.0
SIZE = (640, 480)
RATE_HZ = 50.0


def camera_640x480() -> Any:
    """The bench camera: 640x480, 92 degrees diagonal (what a calibration file would give;
    the daemon's default intrinsics are the SITL's 640x360 and refuse another aspect)."""
    from vision.camera import CameraModel

    return CameraModel.from_diagonal_fov(SIZE[0], SIZE[1], 92.0, "bench_640x480")


# --- the world (child process): MJPEG server + MAVLink relay --------------------------


def _frames(n: int) -> list[bytes]:
    import cv2

    from sim.render import (
        FORWARD_MOUNT,
        Camera,
        CameraConfig,
        RealismConfig,
        VehiclePose,
        WorldConfig,
        build_world,
        render,
    )  # fmt: skip
    from sim.render.camera import CameraMount

    model = camera_640x480()
    mount = CameraMount(model, FORWARD_MOUNT.position_body_m, 20.0, "forward")
    rng = np.random.default_rng(0)
    camera = Camera(CameraConfig(mount, RealismConfig()), rng)
    world = build_world(WorldConfig(), np.random.default_rng(1))
    jpegs = []
    for i in range(n):  # a slow drift towards the pad: the setpoint changes frame to frame
        pose = VehiclePose(-4.0 + 0.02 * i, 0.1 * np.sin(i / 5), -1.5, 0.0, 0.0, 0.0)
        image = render(camera, pose, world, i / FPS, rng).image
        ok, data = cv2.imencode(".jpg", image, [cv2.IMWRITE_JPEG_QUALITY, 85])
        assert ok
        jpegs.append(data.tobytes())
    return jpegs


def _serve_mjpeg(server: socket.socket, jpegs: list[bytes], stop: threading.Event) -> None:
    while not stop.is_set():
        try:
            conn, _ = server.accept()
        except OSError:
            return
        threading.Thread(target=_stream, args=(conn, jpegs, stop), daemon=True).start()


def _ping_pong(k: int, n: int) -> int:
    """0, 1, …, n-1, n-2, …, 1, 0, 1, …: the recorded drift played back and forth, so the
    pad never jumps across the image as it would if the sequence restarted (a real camera
    does not teleport; a restart made the tracker lose the pad once every n frames)."""
    period = 2 * n - 2
    i = k % period
    return i if i < n else period - i


def _stream(conn: socket.socket, jpegs: list[bytes], stop: threading.Event) -> None:
    try:
        conn.recv(4096)
        conn.sendall(b"HTTP/1.0 200 OK\r\nContent-Type: multipart/x-mixed-replace; "
                     b"boundary=frame\r\n\r\n")  # fmt: skip
        t0, k = time.monotonic(), 0
        while not stop.is_set():
            jpeg = jpegs[_ping_pong(k, len(jpegs))]
            head = f"--frame\r\nContent-Type: image/jpeg\r\nContent-Length: {len(jpeg)}\r\n\r\n"
            conn.sendall(head.encode() + jpeg + b"\r\n")
            k += 1
            time.sleep(max(0.0, t0 + k / FPS - time.monotonic()))
    except OSError:
        pass
    finally:
        conn.close()


Wire = list[tuple[float, float, float, float, float]]  # (monotonic, vx, vy, vz, yaw_rate)


def _relay(sock: socket.socket, daemon_port: int, out: Wire, stop: threading.Event) -> None:
    from pymavlink.dialects.v20 import ardupilotmega as mavlink

    parser = mavlink.MAVLink(None)
    parser.robust_parsing = True
    sitl: tuple[str, int] | None = None
    sock.settimeout(0.2)
    while not stop.is_set():
        try:
            data, addr = sock.recvfrom(65536)
        except TimeoutError:
            continue
        now = time.monotonic()
        if addr[1] == daemon_port:
            if sitl is not None:
                sock.sendto(data, sitl)
            for msg in parser.parse_buffer(data) or []:
                if msg.get_type() == "SET_POSITION_TARGET_LOCAL_NED":
                    out.append((now, msg.vx, msg.vy, msg.vz, msg.yaw_rate))
        else:
            sitl = addr
            sock.sendto(data, ("127.0.0.1", daemon_port))


def world_main(daemon_port: int, ports: Any, stop: Any, result_path: str) -> None:
    jpegs = _frames(90)
    server = socket.create_server(("127.0.0.1", 0))
    udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    udp.bind(("127.0.0.1", 0))
    done = threading.Event()
    wire: Wire = []
    threading.Thread(target=_serve_mjpeg, args=(server, jpegs, done), daemon=True).start()
    relay = threading.Thread(target=_relay, args=(udp, daemon_port, wire, done), daemon=True)
    relay.start()
    ports.put((server.getsockname()[1], udp.getsockname()[1]))
    stop.wait()
    done.set()
    server.close()
    relay.join(1.0)
    np.save(result_path, np.array(wire, dtype=np.float64).reshape(-1, 5))


# --- the console's client (a process of its own, as a browser would be) ----------------


def console_client_main(port: int, stop: Any, result_path: str) -> None:
    """Watches the console as the page does. At the lowest CPU priority: a real browser is on
    another device, so its own work must not be counted as the daemon's cost here."""
    import aiohttp

    os.nice(19)
    ages: list[float] = []
    telemetry: list[float] = []
    frames: list[float] = []

    async def camera(s: aiohttp.ClientSession) -> None:
        async with s.get(f"http://127.0.0.1:{port}/api/v1/cameras/forward.mjpg") as resp:
            reader = aiohttp.MultipartReader.from_response(resp)
            while True:
                part = await reader.next()
                if not isinstance(part, aiohttp.BodyPartReader):
                    return
                await part.read()
                now = time.monotonic()
                ages.append(now - float(part.headers["X-Frame-Arrival"]))
                frames.append(now)

    async def live(s: aiohttp.ClientSession) -> None:
        async with s.ws_connect(f"http://127.0.0.1:{port}/api/v1/ws") as ws:
            async for msg in ws:
                if msg.type is aiohttp.WSMsgType.TEXT and '"type": "telemetry"' in msg.data:
                    telemetry.append(time.monotonic())

    async def main() -> None:
        while not stop.is_set():  # the daemon binds once the autopilot answers
            try:
                async with aiohttp.ClientSession() as s, asyncio.TaskGroup() as tg:
                    tg.create_task(camera(s))
                    tg.create_task(live(s))
                    while not stop.is_set():
                        await asyncio.sleep(0.1)
                    raise asyncio.CancelledError
            except (aiohttp.ClientError, OSError, ExceptionGroup):
                await asyncio.sleep(0.2)
            except asyncio.CancelledError:
                return

    with __import__("contextlib").suppress(asyncio.CancelledError):
        asyncio.run(main())
    Path(result_path).write_text(json.dumps({"ages": ages, "telemetry": telemetry,
                                             "frames": frames}))  # fmt: skip


def browser_client_main(port: int, stop: Any, result_path: str, idle: bool = False) -> None:
    """The console's live page open in Debian's Chromium (headless, Playwright), at the
    lowest CPU priority (nice 19; ``idle``: the kernel's idle class, as ``chrt --idle 0``
    starts a program, which runs only on a core nothing else wants), until ``stop``; what
    it saw is the page's own count of the frames its worker drew (the forward camera) and
    of the WebSocket's telemetry messages."""
    from playwright.sync_api import Error, sync_playwright

    sys.path.insert(0, str(REPO / "tests" / "fixtures"))
    from chromium import INSTALL_HINT, find_chromium  # type: ignore[import-not-found]

    os.nice(19)
    if idle:  # inherited by the browser's every process
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
    chromium = find_chromium()
    if chromium is None:
        raise SystemExit(INSTALL_HINT)
    counted = "() => ({frames: window.__benchFrames || 0, telemetry: window.__benchBeats || 0})"
    watch = """() => {
      window.__benchFrames = 0; window.__benchBeats = 0;
      const page = cameraWorker.onmessage;
      cameraWorker.onmessage = (ev) => {
        if (ev.data.type === "frame" && ev.data.name === "forward") window.__benchFrames++;
        page(ev);
      };
      const ws = new WebSocket(`ws://${location.host}/api/v1/ws`);
      ws.onmessage = (m) => { if (JSON.parse(m.data).type === "telemetry") window.__benchBeats++; };
    }"""
    seen: dict[str, Any] = {"opened": False}
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=chromium, args=["--no-sandbox"])
        page = browser.new_page()
        while not stop.is_set():  # the daemon binds once the autopilot answers
            try:
                page.goto(f"http://127.0.0.1:{port}/", timeout=5000)
                page.wait_for_function("typeof cameraWorker !== 'undefined'", timeout=5000)
                break
            except Error:
                time.sleep(0.2)
        if not stop.is_set():
            page.evaluate(watch)
            t0 = time.monotonic()
            while not stop.is_set():
                time.sleep(0.1)
            got = page.evaluate(counted)
            wall = time.monotonic() - t0
            seen = {"opened": True, "frames_per_s": round(got["frames"] / wall, 2),
                    "telemetry_per_s": round(got["telemetry"] / wall, 2)}  # fmt: skip
        browser.close()
    Path(result_path).write_text(json.dumps(seen))


def _rate(stamps: list[float], skip_s: float = 2.0) -> float:
    """Per second, over the stamps after the first ``skip_s`` (the start-up)."""
    kept = [t for t in stamps if stamps and t >= stamps[0] + skip_s]
    return round((len(kept) - 1) / (kept[-1] - kept[0]), 2) if len(kept) > 1 else 0.0


# --- the daemon (this process) --------------------------------------------------------


@dataclass
class Recorder:
    ticks: list[tuple[float, float, tuple[float, ...]]] = field(default_factory=list)
    events: list[tuple[float, str, str]] = field(default_factory=list)
    velocity_at: float | None = None
    flying: asyncio.Event = field(default_factory=asyncio.Event)

    arrival: float | None = None  # this tick's frame's arrival (monotonic), from on_sight

    def on_sight(
        self, camera: CameraName, obs: Observation | None, tel: Telemetry, now_s: float
    ) -> None:
        age_s = now_s - obs.stamp_s if obs is not None else None  # speed 1: clock = wall
        self.arrival = time.monotonic() - age_s if age_s is not None else None

    def on_tick(self, d: Decision, obs: Observation | None, tel: Telemetry) -> None:
        if obs is not None and self.arrival is not None and self.velocity_at is not None:
            sp = d.setpoint
            values = (sp.forward_m_s, sp.right_m_s, sp.down_m_s, sp.yaw_rate_rad_s)
            self.ticks.append((time.monotonic(), self.arrival, values))

    def on_event(self, kind: str, message: str) -> None:
        self.events.append((time.monotonic(), kind, message))
        if "velocity control" in message and self.velocity_at is None:
            self.velocity_at = time.monotonic()
            self.flying.set()


def _calibration_file(work: Path) -> Path:
    """The bench camera's intrinsics as a calibration file (as `helipad calibrate` writes)."""
    from vision.camera import write_calibration

    work.mkdir(parents=True, exist_ok=True)
    return write_calibration(work / "bench_640x480.yaml", camera_640x480())


def _cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


async def _fly(video: str | None, daemon_port: int, relay_port: int, seconds: float,
               work: Path, web_port: int | None = None, console_fps: float = FPS,
               ) -> tuple[Recorder, dict[str, float]]:  # fmt: skip
    sitl = await asyncio.create_subprocess_exec(
        sys.executable, "-m", "gcs.cli", "sitl", "--no-video", "--no-realism",
        "--mavlink", f"udpout:127.0.0.1:{relay_port}", "--start-north", "-5",
        stdout=asyncio.subprocess.DEVNULL, stderr=asyncio.subprocess.DEVNULL, cwd=REPO,
    )  # fmt: skip
    # The canned video keeps the pad ahead, so the vehicle flies on at ~1 m/s: a geofence
    # wider than the default 20 m keeps it in velocity control for the whole measurement
    # (a geofence hold stops the stream on purpose, for ~0.5 s, before it resumes).
    cfg = effective_config(None, {
        "link.connect": f"udpin:127.0.0.1:{daemon_port}", "link.setpoint_rate_hz": RATE_HZ,
        "video.forward": video or "", "video.down": "", "logging.root": str(work),
        "envelope.geofence_radius_m": 200.0,
        "video.forward_calibration": str(_calibration_file(work)),
        **({"web.listen": f"127.0.0.1:{web_port}", "web.camera_fps": console_fps}
           if web_port is not None else {}),
    })  # fmt: skip
    rec, stop, cpu = Recorder(), asyncio.Event(), {}

    async def measure() -> None:
        await rec.flying.wait()
        c0, w0 = _cpu_s(), time.monotonic()
        await asyncio.sleep(seconds)
        cpu["cpu_s"], cpu["wall_s"] = _cpu_s() - c0, time.monotonic() - w0
        stop.set()

    opts = ServiceOptions(stop=stop, on_tick=rec.on_tick, on_sight=rec.on_sight,
                          on_event=rec.on_event, connect_timeout_s=30.0)  # fmt: skip
    try:
        async with asyncio.TaskGroup() as tg:
            measuring = tg.create_task(measure())
            result = await run_service(cfg, opts)
            if result.error is not None:  # it never flew: nothing to measure
                measuring.cancel()
                raise RuntimeError(f"the daemon did not fly: {result.error}")
    finally:
        sitl.terminate()
        await sitl.wait()
    return rec, cpu


def latencies(rec: Recorder, wire: np.ndarray) -> dict[str, Any]:
    to_call, to_wire = [], []
    prev: tuple[float, ...] | None = None
    values = wire[:, 1:5].astype(np.float32)
    for call_mono, arrival, sp in rec.ticks:
        if sp == prev:
            continue
        prev = sp
        target = np.array(sp, dtype=np.float32)
        match = np.flatnonzero(
            (np.abs(values - target) <= 1e-6).all(axis=1) & (wire[:, 0] >= call_mono - 1e-3)
        )
        to_call.append(call_mono - arrival)
        if match.size:
            to_wire.append(wire[match[0], 0] - arrival)
    return {"ticks": len(rec.ticks), "matched": len(to_wire),
            "to_set_velocity_ms": _pct(to_call), "to_wire_ms": _pct(to_wire)}  # fmt: skip


def _pct(xs: list[float]) -> dict[str, float]:
    if not xs:
        return {}
    a = np.array(xs) * 1000.0
    p50, p99 = (round(float(np.percentile(a, q)), 2) for q in (50, 99))
    return {"p50": p50, "p99": p99, "max": round(float(a.max()), 2), "n": len(xs)}


def keepalive(wire: np.ndarray) -> np.ndarray:
    """The periodic stream's packets: a changed setpoint goes out at once (send-on-change),
    so the first packet carrying a new value is an immediate send; the rest repeat it on the
    50 Hz schedule."""
    if len(wire) < 2:
        return wire
    same = (np.abs(np.diff(wire[:, 1:5], axis=0)) <= 1e-6).all(axis=1)
    return np.concatenate([wire[:1], wire[1:][same]])


def jitter(wire: np.ndarray, start: float, end: float) -> dict[str, float]:
    """|interval - 20 ms| of the keep-alive stream (see ``keepalive``); ``rate_hz`` counts
    every packet, immediate sends included."""
    window = wire[(wire[:, 0] >= start) & (wire[:, 0] <= end)]
    t_all, t = window[:, 0], keepalive(window)[:, 0]
    gaps = np.diff(t)
    dev = np.abs(gaps - 1.0 / RATE_HZ) * 1000.0
    return {"rate_hz": round(float((len(t_all) - 1) / (t_all[-1] - t_all[0])), 2),
            "keepalive_intervals": len(gaps),
            "jitter_p50_ms": round(float(np.percentile(dev, 50)), 3),
            "jitter_p99_ms": round(float(np.percentile(dev, 99)), 3),
            "jitter_max_ms": round(float(dev.max()), 3), "n": len(gaps),
            "max_at_s": round(float(t[int(np.argmax(dev))] - start), 3),
            "longest_silence_ms": round(float(np.diff(t_all).max()) * 1000.0, 3)}  # fmt: skip


def detector_floor(n: int = 90) -> dict[str, float]:
    import cv2

    from vision.detect import PadDetector

    images = [
        np.ascontiguousarray(cv2.imdecode(np.frombuffer(j, np.uint8), cv2.IMREAD_COLOR), np.uint8)
        for j in _frames(n)
    ]
    det = PadDetector(camera=camera_640x480())
    times = []
    for img in images:
        t0 = time.perf_counter()
        det.update(img)
        times.append(time.perf_counter() - t0)
    return _pct(times)


async def _link_only(
    daemon_port: int, relay_port: int, seconds: float
) -> tuple[float, dict[str, float]]:
    """The baseline: the vehicle link alone (no daemon), streaming at 50 Hz."""
    from control.signals import Setpoint
    from gcs.vehicle import VehicleConfig, open_vehicle

    sitl = await asyncio.create_subprocess_exec(
        sys.executable, "-m", "gcs.cli", "sitl", "--no-video", "--no-realism",
        "--mavlink", f"udpout:127.0.0.1:{relay_port}",
        stdout=asyncio.subprocess.DEVNULL, stderr=asyncio.subprocess.DEVNULL, cwd=REPO,
    )  # fmt: skip
    try:
        config = VehicleConfig(url=f"udpin:127.0.0.1:{daemon_port}", setpoint_rate_hz=RATE_HZ)
        async with open_vehicle(config) as vehicle:
            await vehicle.wait_connected(30.0)
            await vehicle.take_off(1.5)
            await vehicle.start_velocity_control()
            start = time.monotonic()
            c0 = _cpu_s()
            while time.monotonic() - start < seconds:
                vehicle.set_velocity(Setpoint(yaw_rate_rad_s=0.1))
                await asyncio.sleep(1.0 / FPS)
            cpu = {"cpu_s": _cpu_s() - c0, "wall_s": time.monotonic() - start}
            await vehicle.land()
    finally:
        sitl.terminate()
        await sitl.wait()
    return start, cpu


def run_one(
    video: bool,
    seconds: float,
    work: Path,
    console: bool = False,
    console_fps: float = FPS,
    browser: bool = False,
    browser_idle: bool = False,
) -> dict[str, Any]:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        daemon_port = s.getsockname()[1]
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        web_port = s.getsockname()[1]
    ctx = mp.get_context("spawn")
    ports, stop = ctx.Queue(), ctx.Event()
    result_path = str(work / f"wire-{int(video)}{int(console)}.npy")
    client_path = str(work / "console-client.json")
    world = ctx.Process(target=world_main, args=(daemon_port, ports, stop, result_path))
    world.start()
    if browser:
        client = ctx.Process(
            target=browser_client_main, args=(web_port, stop, client_path, browser_idle)
        )
    else:
        client = ctx.Process(target=console_client_main, args=(web_port, stop, client_path))
    if console:
        client.start()
    try:
        http_port, relay_port = ports.get(timeout=60)
        if video:
            url = f"http://127.0.0.1:{http_port}/forward.mjpg"
            watched = web_port if console else None
            rec, cpu = asyncio.run(
                _fly(url, daemon_port, relay_port, seconds, work / "v", watched, console_fps)
            )
            assert rec.velocity_at is not None
            start = rec.velocity_at
        else:
            start, cpu = asyncio.run(_link_only(daemon_port, relay_port, seconds))
    finally:
        stop.set()
        world.join(10)
        if console:
            client.join(10)
    wire = np.load(result_path)
    out: dict[str, Any] = {
        "cpu_percent_of_one_core": round(100.0 * cpu["cpu_s"] / cpu["wall_s"], 1),
        "stream": jitter(wire, start + 1.0, start + seconds),
    }
    if video:
        out["latency"] = latencies(rec, wire)
        at = start + out["stream"]["max_at_s"]  # what the daemon said around the longest gap
        out["events_near_max_gap"] = [f"{mono - at:+.2f} s {kind}: {msg}" for mono, kind, msg
                                      in rec.events if abs(mono - at) < 2.0]  # fmt: skip
        out["failsafes"] = [msg for _, kind, msg in rec.events if kind == "failsafe"]
    if console and browser:
        out["browser"] = json.loads(Path(client_path).read_text())
    elif console:
        seen = json.loads(Path(client_path).read_text())
        out["console_client"] = {
            "frame_age_on_arrival_ms": {
                f"p{q}": round(1000.0 * float(np.percentile(seen["ages"], q)), 2)
                for q in (50, 95, 99)
            }
            if seen["ages"]
            else {},
            "frames_per_s": _rate(seen["frames"]),
            "telemetry_per_s": _rate(seen["telemetry"]),
        }
    return out


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    p.add_argument("--seconds", type=float, default=30.0, help="velocity-control seconds measured")
    p.add_argument("--json", action="store_true")
    p.add_argument("--console", action="store_true",
                   help="also the daemon with the operator console on and watched")  # fmt: skip
    p.add_argument("--console-fps", type=float, default=FPS,
                   help="with --console: web.camera_fps (default 30)")  # fmt: skip
    p.add_argument("--browser", action="store_true",
                   help="with --console: watched by the live page in Chromium, not the "
                   "stand-in client")  # fmt: skip
    p.add_argument("--browser-idle", action="store_true",
                   help="with --browser: Chromium in the kernel's idle scheduling class "
                   "(chrt --idle 0), not only at nice 19")  # fmt: skip
    args = p.parse_args()
    import tempfile

    with tempfile.TemporaryDirectory(prefix="bench-daemon-") as tmp:
        work = Path(tmp)
        results = {
            "detector_alone_ms": detector_floor(),
            "link_alone": run_one(False, args.seconds, work),
            "daemon_30fps_640x480": run_one(True, args.seconds, work),
            **(
                {
                    "daemon_30fps_640x480_console_watched": run_one(
                        True,
                        args.seconds,
                        work,
                        True,
                        args.console_fps,
                        args.browser,
                        args.browser_idle,
                    ),
                    "console_camera_fps": args.console_fps,
                }
                if args.console
                else {}
            ),
            "load_average": os.getloadavg(),
        }
    print(json.dumps(results, indent=None if args.json else 2))


if __name__ == "__main__":
    main()
