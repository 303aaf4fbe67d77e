"""Camera to browser: the operator console's frames and telemetry as a real browser gets them.

Run: ``.venv/bin/python bench/bench_console_browser.py [--seconds 20] [--camera-fps 30]``

``helipad fly --speed 1 --web …`` (the bundled SITL and the daemon, as a user runs them,
with ``web.camera_fps`` set) flies; once it flies, Debian's Chromium (headless, driven by
Playwright) opens the console's live page, which streams both cameras into its canvases
(a worker reads each camera's MJPEG, decodes each part's JPEG and draws it with its
overlay) and telemetry over its WebSocket, as an operator's would. A frame's age is its
``X-Frame-Arrival`` (the daemon's decode of the camera frame, system-wide monotonic clock,
mapped to the wall clock by the bench) to the moment the page hears from its worker that the
forward camera's frame is drawn. Its own WebSocket counts the telemetry messages.

Goals (the console's): frame age p95 <= 150 ms at 30 fps with the overlay; >= 20 telemetry
messages a second per client. No page can get more frames than the camera delivers, so the
daemon's own count of the frames its sources delivered a second (``/api/v1/status``, at the
end) is printed beside the page's. The baseline in the same run: the same page's fetch of the
daemon's plain ``/api/v1/status`` endpoint polled by the same page 30 times a second, whose
round trip is the page's floor (the loopback, the daemon's event loop, the browser's fetch).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import signal
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]

_MEASURE = """async ([seconds, offsetMs]) => {
  const now = () => performance.timeOrigin + performance.now();
  const ages = [], got = [], rtts = [], beats = [];
  const ws = new WebSocket(`ws://${location.host}/api/v1/ws`);
  ws.onmessage = (m) => { if (JSON.parse(m.data).type === "telemetry") beats.push(now()); };
  const page = cameraWorker.onmessage; // the page's own: each frame its worker has drawn
  cameraWorker.onmessage = (ev) => {
    const m = ev.data;
    if (m.type === "frame" && m.name === "forward" && Number.isFinite(m.arrival)) {
      const t = now();
      got.push(t);
      ages.push(t - (m.arrival * 1000 + offsetMs));
    }
    page(ev);
  };
  const end = now() + seconds * 1000;
  while (now() < end) {
    const t0 = now();
    await (await fetch("/api/v1/status")).json();
    rtts.push(now() - t0);
    await new Promise((r) => setTimeout(r, 33));
  }
  cameraWorker.onmessage = page;
  ws.close();
  const video = (await (await fetch("/api/v1/status")).json()).video;
  const rate = (ts) => ts.length > 1 ? (ts.length - 1) / ((ts[ts.length - 1] - ts[0]) / 1000) : 0;
  return { ages, rtts, framesPerS: rate(got), telemetryPerS: rate(beats), video };
}"""


def _pct(xs: list[float]) -> dict[str, float]:
    s = sorted(xs)
    if not s:
        return {"n": 0}

    def at(q: float) -> float:
        return round(s[min(len(s) - 1, int(q * len(s)))], 2)

    return {"p50": at(0.5), "p95": at(0.95), "p99": at(0.99), "max": round(s[-1], 2), "n": len(s)}


def _status(base: str) -> dict[str, Any]:
    with urllib.request.urlopen(f"{base}/api/v1/status", timeout=5) as resp:
        body: dict[str, Any] = json.loads(resp.read())
        return body


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--camera-fps", type=float, default=30.0)
    args = ap.parse_args()
    sys.path.insert(0, str(REPO / "tests" / "fixtures"))
    from chromium import INSTALL_HINT, find_chromium  # type: ignore[import-not-found]

    chromium = find_chromium()
    if chromium is None:
        print(INSTALL_HINT, file=sys.stderr)
        return 2
    from mosquitto import free_tcp_port
    from playwright.sync_api import sync_playwright

    from gcs.process import die_with_parent

    with tempfile.TemporaryDirectory(prefix="bench-console-") as tmp:
        work = Path(tmp)
        config = work / "helipad.toml"
        config.write_text(f"[web]\ncamera_fps = {args.camera_fps}\n")
        port = free_tcp_port()
        base = f"http://127.0.0.1:{port}"
        cmd = [sys.executable, "-m", "gcs.cli", "fly", "--speed", "1", "--config", str(config),
               "--web", f"127.0.0.1:{port}", "--log-dir", str(work / "flights"),
               "--max-flight", str(args.seconds + 60), "--quiet"]  # fmt: skip
        proc = subprocess.Popen(
            cmd,
            cwd=REPO,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
            preexec_fn=die_with_parent,
        )
        try:
            deadline = time.monotonic() + 90.0
            while time.monotonic() < deadline:
                with contextlib.suppress(OSError, ValueError):
                    if _status(base).get("phase") in {"search", "approach", "switch", "align"}:
                        break
                time.sleep(0.2)
            else:
                print("the flight did not start flying within 90 s", file=sys.stderr)
                return 1
            offset_ms = (time.time() - time.monotonic()) * 1000.0
            with sync_playwright() as p:
                browser = p.chromium.launch(executable_path=chromium, args=["--no-sandbox"])
                page = browser.new_page()
                page.goto(base + "/")
                got = page.evaluate(_MEASURE, [args.seconds, offset_ms])
                browser.close()
        finally:
            proc.send_signal(signal.SIGINT)  # the daemon lands and closes its logs
            try:
                proc.wait(timeout=60)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
    out = {
        "command": " ".join([Path(sys.executable).name, *sys.argv]),
        "camera_fps": args.camera_fps,
        "frame_age_drawn_ms": _pct(got["ages"]),
        "status_round_trip_ms": _pct(got["rtts"]),
        "frames_per_s": round(got["framesPerS"], 2),
        "camera_delivered_fps": {c: v["fps"] for c, v in got["video"].items()},
        "telemetry_per_s": round(got["telemetryPerS"], 2),
        "load_average": os.getloadavg(),
        "goals": {"frame_age_p95_ms": 150.0, "telemetry_per_s": 20.0},
    }
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
