"""Benchmark (not a test): the MJPEG reader at 30 fps 640x480 on loopback.

    .venv/bin/python tests/gcs/video/bench_sources.py [seconds]

The server (the SITL's MjpegServer, in this process) stamps each frame with
``time.monotonic()`` at publish, so ``delivered - stamp`` is the latency from publish to
the frame in the consumer's hands (JPEG encode, HTTP, decode, hand-over). The reader
thread's own CPU time comes from /proc/self/task/TID/stat.
"""

from __future__ import annotations

import asyncio
import os
import sys
import threading
import time

import numpy as np

from control.signals import CameraName
from gcs.video import MjpegHttpSource
from sim.sitl.mjpeg import MjpegServer


def _thread_cpu_s(native_id: int) -> float:
    with open(f"/proc/self/task/{native_id}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


async def main(seconds: float) -> None:
    rng = np.random.default_rng(0)
    base = rng.integers(0, 255, (480, 640, 3), dtype=np.uint8)
    base = np.asarray(np.clip(base // 4 + 96, 0, 255), np.uint8)  # compressible-ish noise
    async with MjpegServer(["forward"]) as server:

        async def publish() -> None:
            i = 0
            while True:
                await server.publish("forward", np.roll(base, i, axis=1), time.monotonic())
                i += 1
                await asyncio.sleep(1 / 30)

        task = asyncio.create_task(publish())
        async with MjpegHttpSource(server.url("forward"), CameraName.FORWARD) as source:
            frame = await source.next_frame()
            reader = next(t for t in threading.enumerate() if t.name == "video-forward")
            assert reader.native_id is not None
            cpu0, t0 = _thread_cpu_s(reader.native_id), time.monotonic()
            latencies, handover = [], []
            while time.monotonic() - t0 < seconds:
                frame = await source.next_frame(frame.seq)
                assert frame.source_stamp_s is not None
                now = time.monotonic()
                latencies.append(now - frame.source_stamp_s)
                handover.append(now - frame.arrival_s)
            cpu = (_thread_cpu_s(reader.native_id) - cpu0) / (time.monotonic() - t0)
            stats = source.stats()
        task.cancel()
    ms = np.asarray(latencies) * 1e3
    print(f"frames {len(ms)} in {seconds:.0f} s ({stats.fps:.1f} fps), dropped {stats.dropped}")
    print(f"publish -> consumer latency: p50 {np.percentile(ms, 50):.2f} ms, "
          f"p99 {np.percentile(ms, 99):.2f} ms")  # fmt: skip
    hand = np.asarray(handover) * 1e3
    print(f"decoded -> consumer hand-over: p50 {np.percentile(hand, 50):.3f} ms, "
          f"p99 {np.percentile(hand, 99):.3f} ms")  # fmt: skip
    print(f"reader thread CPU: {100 * cpu:.1f} % of one core")


if __name__ == "__main__":
    asyncio.run(main(float(sys.argv[1]) if len(sys.argv) > 1 else 10.0))
