"""The pymavlink backend's setpoint stream: 50 Hz interval jitter, measured at the receiver.

    .venv/bin/python bench/bench_vehicle_link.py [--seconds 20]

A receiver subprocess plays a minimal PX4 over loopback UDP, answering where our
heartbeat comes from (HEARTBEAT in OFFBOARD at
1 Hz, LOCAL_POSITION_NED at 30 Hz, every COMMAND_LONG acknowledged) and stamps each
SET_POSITION_TARGET_LOCAL_NED on arrival (``time.perf_counter``). The service side opens
``MavlinkVehicle`` (udpout), starts velocity control and calls ``set_velocity`` at 30 Hz, as
the daemon's tick would. Jitter = |interval - 20 ms|. Baseline in the same run: a bare
asyncio loop sending one datagram every 20 ms on absolute deadlines.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import socket
import subprocess
import sys
import time

import numpy as np

from control.signals import Setpoint
from gcs.vehicle import VehicleConfig, open_vehicle

RECEIVER = r"""
import json, socket, sys, time
from gcs.mavlink.codec import Codec
from gcs.mavlink.dialect import mav
from sim.autopilot.px4 import px4_custom_mode
seconds = float(sys.argv[1])
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM); s.bind(("127.0.0.1", 0)); s.settimeout(0.002)
print(s.getsockname()[1], flush=True)
out, parse = Codec(1, 1), Codec(1, 1)
stamps, raw, peer = [], [], None
t_end, next_hb, next_pos = time.monotonic() + seconds, 0.0, 0.0
while time.monotonic() < t_end:
    now = time.monotonic()
    if peer is not None and now >= next_hb:
        hb = mav.MAVLink_heartbeat_message(2, 12, 129, px4_custom_mode(6), 4, 3)
        s.sendto(out.encode(hb), peer); next_hb = now + 1.0
    if peer is not None and now >= next_pos:
        pos = mav.MAVLink_local_position_ned_message(0, 0, 0, -1.5, 0, 0, 0)
        s.sendto(out.encode(pos), peer); next_pos = now + 1 / 30
    try:
        data, addr = s.recvfrom(65536)
    except socket.timeout:
        continue
    t = time.perf_counter()
    if len(data) == 1:
        raw.append(t); continue
    peer = addr
    for m in parse.feed_datagram(data):
        if m.get_type() == "SET_POSITION_TARGET_LOCAL_NED":
            stamps.append(t)
        elif m.get_type() == "COMMAND_LONG":
            ack = mav.MAVLink_command_ack_message(m.command, 0, 0, 0, 245, 191)
            s.sendto(out.encode(ack), addr)
print(json.dumps({"stamps": stamps, "raw": raw}))
"""


def _jitter_ms(stamps: list[float], period_s: float) -> tuple[float, float, float, int]:
    intervals = np.diff(np.asarray(stamps))[5:]  # skip the start-up
    jitter = np.abs(intervals - period_s) * 1000.0
    return (
        float(np.median(jitter)),
        float(np.percentile(jitter, 99)),
        float(jitter.max()),
        len(intervals),
    )


async def _baseline(port: int, seconds: float) -> None:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        deadline, end = time.monotonic(), time.monotonic() + seconds
        while time.monotonic() < end:
            deadline += 0.02
            await asyncio.sleep(max(0.0, deadline - time.monotonic()))
            s.sendto(b"x", ("127.0.0.1", port))


async def _service(port: int, seconds: float) -> None:
    cfg = VehicleConfig(url=f"udpout:127.0.0.1:{port}", setpoint_rate_hz=50.0)
    async with open_vehicle(cfg) as vehicle:
        await vehicle.wait_connected(10.0)
        await vehicle.start_velocity_control()
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            vehicle.set_velocity(Setpoint(forward_m_s=1.0))
            await asyncio.sleep(1 / 30)
        vehicle.stop_streaming()


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--seconds", type=float, default=20.0)
    args = parser.parse_args()
    print(f"command: .venv/bin/python bench/bench_vehicle_link.py --seconds {args.seconds:g}")
    total = 2 * args.seconds + 3.0
    proc = subprocess.Popen([sys.executable, "-c", RECEIVER, str(total)],
                            stdout=subprocess.PIPE, text=True)  # fmt: skip
    assert proc.stdout is not None
    port = int(proc.stdout.readline())
    asyncio.run(_service(port, args.seconds))
    asyncio.run(_baseline(port, args.seconds))
    out, _ = proc.communicate(timeout=total + 10)
    result = json.loads(out)
    for name, stamps in (("vehicle stream", result["stamps"]), ("bare asyncio", result["raw"])):
        p50, p99, worst, n = _jitter_ms(stamps, 0.02)
        print(f"{name:15s} 50 Hz: jitter p50 {p50:.2f} ms, p99 {p99:.2f} ms, max {worst:.2f} ms "
              f"({n} intervals)")  # fmt: skip


if __name__ == "__main__":
    main()
