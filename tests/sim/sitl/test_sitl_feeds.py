"""Frame timing on the way to the stream: dropped frames never served, late ones served late
with their true timestamp. In process (``CameraFeed``) and over the real MJPEG stream of a
running SITL (``run_sitl``)."""

from __future__ import annotations

import asyncio
import itertools
import socket

import numpy as np
import pytest

from sim.render import (
    DOWNWARD_MOUNT,
    Camera,
    CameraConfig,
    RealismConfig,
    TimingConfig,
    VehiclePose,
    WorldConfig,
    build_world,
)
from sim.sitl.config import SitlConfig
from sim.sitl.feeds import CameraFeed
from sim.sitl.process import SitlInfo, run_sitl

SEED = 4242  # every generator here is np.random.default_rng(SEED + k)
FRAME_S = 1.0 / 30.0
TICK_S = 1.0 / 90.0


def _feed(timing: TimingConfig) -> CameraFeed:
    rng = np.random.default_rng(SEED)
    camera = Camera(CameraConfig(DOWNWARD_MOUNT, RealismConfig(timing=timing)), rng)
    return CameraFeed("downward", camera, rng)


def test_the_feed_serves_late_frames_late_and_never_serves_dropped_ones() -> None:
    timing = TimingConfig(latency_s=0.0, drop_probability=0.2, late_probability=0.3,
                          late_delay_s=(0.04, 0.1))  # fmt: skip
    feed = _feed(timing)
    world = build_world(WorldConfig(), np.random.default_rng(SEED + 1))
    pose = VehiclePose(0.0, 0.0, -2.0)
    captured, served = {}, []
    for tick in range(900):  # 10 s of 90 Hz ticks, a frame every third
        t = tick * TICK_S
        if tick % 3 == 0:
            frame = feed.capture(pose, world, t)
            captured[round(t, 6)] = frame
        served += [(t, f) for f in feed.due(t)]
    served += [(10.0, f) for f in feed.due(10.0)]
    n = len(captured)
    dropped = {k for k, f in captured.items() if f.dropped}
    late = {k for k, f in captured.items() if f.late and not f.dropped}
    assert len(dropped) / n == pytest.approx(0.2, abs=0.05)
    assert len(late) / (n - len(dropped)) == pytest.approx(0.3, abs=0.06)
    stamps = [round(f.time_s, 6) for _, f in served]
    assert sorted(stamps) == sorted(set(captured) - dropped)  # each once, dropped never
    for when, frame in served:
        delay = when - frame.time_s
        if round(frame.time_s, 6) in late:
            assert 0.04 - 1e-9 <= delay <= 0.1 + TICK_S  # late, within a tick of its due time
        else:
            assert delay == pytest.approx(0.0, abs=1e-9)  # on time
    backwards = sum(b < a for a, b in itertools.pairwise(stamps))
    assert backwards > 0.5 * len(late)  # a late frame comes after younger ones
    assert feed.stats.captured == n and feed.stats.delivered == len(served)
    assert feed.stats.dropped == len(dropped) and feed.stats.late == len(late)


def test_a_fixed_latency_delays_every_frame() -> None:
    feed = _feed(TimingConfig(latency_s=0.05))
    world = build_world(WorldConfig(), np.random.default_rng(SEED + 1))
    feed.capture(VehiclePose(0.0, 0.0, -2.0), world, 1.0)
    assert feed.due(1.04) == []
    (frame,) = feed.due(1.05)
    assert frame.time_s == 1.0 and frame.delivery_time_s == pytest.approx(1.05)


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


async def _read_stamps(host: str, port: int, path: str, n: int) -> list[float]:
    """The X-Timestamp of the next ``n`` parts of an MJPEG stream, read raw."""
    reader, writer = await asyncio.open_connection(host, port)
    writer.write(f"GET {path} HTTP/1.0\r\n\r\n".encode())
    await writer.drain()
    assert b"200 OK" in await reader.readline()
    await reader.readuntil(b"\r\n\r\n")
    stamps: list[float] = []
    try:
        while len(stamps) < n:
            assert (await reader.readline()).startswith(b"--helipadframe")
            block = (await reader.readuntil(b"\r\n\r\n")).decode()
            headers = dict(line.split(": ", 1) for line in block.split("\r\n") if ": " in line)
            await reader.readexactly(int(headers["Content-Length"]) + 2)
            stamps.append(float(headers["X-Timestamp"]))
    finally:
        writer.close()
    return stamps


def test_the_network_stream_skips_dropped_frames_and_serves_late_ones_with_their_time() -> None:
    cfg = SitlConfig(mavlink=(f"udpout:127.0.0.1:{_free_udp_port()}",), video_port=0,
                     speed=2.0, seed=SEED, drop_probability=0.25, late_probability=0.25,
                     late_delay_s=(0.04, 0.08), start_north_m=0.0)  # fmt: skip

    async def main() -> list[float]:
        stop = asyncio.Event()
        ready: asyncio.Future[SitlInfo] = asyncio.get_running_loop().create_future()
        sitl = asyncio.create_task(run_sitl(cfg, stop, ready.set_result), name="sitl")
        info = await asyncio.wait_for(ready, 10.0)
        url = info.video_urls["downward"].removeprefix("http://")
        hostport, path = url.split("/", 1)
        host, port = hostport.split(":")
        try:
            return await asyncio.wait_for(_read_stamps(host, int(port), "/" + path, 120), 30.0)
        finally:
            stop.set()
            await sitl

    stamps = asyncio.run(main())
    frames = [round(s / FRAME_S) for s in stamps]
    assert all(abs(s - k * FRAME_S) < 1e-4 for s, k in zip(stamps, frames, strict=True))
    assert len(set(frames)) == len(frames)  # no frame twice
    span = max(frames) - min(frames) + 1
    missing = 1.0 - len(frames) / span  # dropped (a few late ones may be cut off at the end)
    assert 0.1 < missing < 0.42, (missing, frames)
    backwards = sum(b < a for a, b in itertools.pairwise(frames))
    assert backwards >= 10, frames  # late frames arrive after younger ones, with their stamp
