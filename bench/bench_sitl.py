"""The network SITL at 1×: telemetry and video on time, and its share of one core.

    .venv/bin/python bench/bench_sitl.py [--seconds 20]

Starts ``helipad sitl`` (PX4 personality, real time) pushing MAVLink to a UDP socket here
and reads its downward camera's MJPEG stream with a plain HTTP client. Reports the ATTITUDE
rate (50 Hz configured) and the jitter of its arrival intervals, the stream's frame rate
(30 fps configured) and its jitter, and the SITL process's CPU time per wall second, read
from /proc.
"""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import threading
import time
import urllib.request

import numpy as np

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import ardupilotmega as mav


def _cpu_s(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as stat:
        fields = stat.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _attitude_times(sock: socket.socket, stop: threading.Event, out: list[float]) -> None:
    parser = mav.MAVLink(None)
    parser.robust_parsing = True
    sock.settimeout(0.2)
    while not stop.is_set():
        try:
            data = sock.recv(65536)
        except TimeoutError:
            continue
        for msg in parser.parse_buffer(data) or []:
            if msg.get_type() == "ATTITUDE":
                out.append(time.monotonic())


def _frame_times(url: str, stop: threading.Event, out: list[float]) -> None:
    with urllib.request.urlopen(url, timeout=5) as stream:
        while not stop.is_set():
            line = stream.readline()
            if line.startswith(b"Content-Length:"):
                out.append(time.monotonic())


def _report(name: str, times: list[float], skip_s: float) -> str:
    t = np.array([x for x in times if x - times[0] > skip_s]) if times else np.array([])
    if len(t) < 3:
        return f"{name}: too few samples ({len(t)})"
    gaps_ms = np.diff(t) * 1000.0
    rate = len(t) / (t[-1] - t[0])
    return (
        f"{name}: {rate:.1f} Hz, interval median {np.median(gaps_ms):.1f} ms, "
        f"p99 {np.percentile(gaps_ms, 99):.1f} ms, max {gaps_ms.max():.1f} ms"
    )


def main() -> None:
    seconds = float(sys.argv[sys.argv.index("--seconds") + 1]) if "--seconds" in sys.argv else 20.0
    print(f"command: .venv/bin/python bench/bench_sitl.py --seconds {seconds:g}")
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", 0))
    port = sock.getsockname()[1]
    proc = subprocess.Popen(
        [sys.executable, "-m", "gcs.cli", "sitl", "--mavlink", f"udpout:127.0.0.1:{port}",
         "--video-port", "0", "--start-north", "-1.0"],
        stdout=subprocess.PIPE, text=True,
    )  # fmt: skip
    assert proc.stdout is not None
    url = ""
    while not url:
        line = proc.stdout.readline()
        if "downward camera:" in line:
            url = line.split(": ", 1)[1].strip()
    stop = threading.Event()
    att: list[float] = []
    frames: list[float] = []
    threads = [threading.Thread(target=_attitude_times, args=(sock, stop, att)),
               threading.Thread(target=_frame_times, args=(url, stop, frames))]  # fmt: skip
    for th in threads:
        th.start()
    time.sleep(2.0)  # let start-up pass
    cpu0, wall0 = _cpu_s(proc.pid), time.monotonic()
    time.sleep(seconds)
    cpu = (_cpu_s(proc.pid) - cpu0) / (time.monotonic() - wall0)
    stop.set()
    for th in threads:
        th.join(timeout=5)
    proc.terminate()
    proc.wait(timeout=10)
    print(_report("ATTITUDE (50 Hz)", att, 2.0))
    print(_report("downward MJPEG (30 fps)", frames, 2.0))
    print(f"SITL process CPU: {100 * cpu:.1f} % of one core (goal < 30 %)")


if __name__ == "__main__":
    main()
