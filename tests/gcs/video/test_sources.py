"""Video sources against real streams: the SITL's MJPEG server class on loopback, OpenCV
on the same stream, a real video file, and the callable source; the conformance checker
on each; reconnects when the server goes away and comes back; a slow consumer only ever
gets the newest frame."""

from __future__ import annotations

import asyncio
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from control.signals import CameraName
from gcs.video import (
    Backoff,
    CallableSource,
    EndOfStream,
    FrameSource,
    FrameSourceConformanceError,
    MjpegHttpSource,
    OpenCvSource,
    VideoError,
    check_frame_source,
    open_frame_source,
)
from tests.gcs.video.helpers import FPS, free_tcp_port, mjpeg_stream

FAST = Backoff(initial_s=0.05, max_s=0.4)


def test_mjpeg_source_conforms_and_keeps_the_stream_timestamp() -> None:
    async def main() -> None:
        async with mjpeg_stream() as pub:
            url = pub.server.url("forward")
            await check_frame_source(lambda: MjpegHttpSource(url, CameraName.FORWARD))
            async with MjpegHttpSource(url, CameraName.FORWARD) as source:
                frames = [await source.next_frame()]
                for _ in range(5):
                    frames.append(await source.next_frame(frames[-1].seq))
            for f in frames:
                assert f.source_stamp_s is not None
                index = round(f.source_stamp_s * FPS)  # the publisher's frame number
                assert abs(f.source_stamp_s - index / FPS) < 1e-5
                assert abs(float(f.image.mean()) - (20 + 4 * (index % 50))) < 3.0
                assert f.stamp_s == f.source_stamp_s
            stamps = [f.stamp_s for f in frames]
            assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)

    asyncio.run(main())


def test_opencv_source_conforms_on_the_mjpeg_stream() -> None:
    async def main() -> None:
        async with mjpeg_stream() as pub:
            url = pub.server.url("forward")
            await check_frame_source(lambda: OpenCvSource(url, CameraName.DOWN))
            async with OpenCvSource(url, CameraName.DOWN) as source:
                frame = await asyncio.wait_for(source.next_frame(), 10)
            assert frame.camera == CameraName.DOWN and frame.source_stamp_s is None
            assert frame.image.shape == (120, 160, 3)

    asyncio.run(main())


def test_callable_sources_conform() -> None:
    count = [0]

    def produce() -> tuple[np.ndarray, float]:
        count[0] += 1
        return np.zeros((8, 8, 3), np.uint8), count[0] * 0.01

    async def main() -> None:
        await check_frame_source(lambda: CallableSource(produce))
        await check_frame_source(lambda: CallableSource(produce, rate_hz=100.0))

    asyncio.run(main())


def test_the_checker_rejects_a_source_that_replays_old_frames() -> None:
    class Replaying(CallableSource):
        async def next_frame(self, after_seq: int = 0):  # type: ignore[no-untyped-def]
            frame = await super().next_frame(after_seq)
            return (
                frame
                if frame.seq < 3
                else type(frame)(frame.image, 2, frame.arrival_s, frame.camera)
            )

    image = np.zeros((8, 8, 3), np.uint8)
    with pytest.raises(FrameSourceConformanceError, match="seq"):
        asyncio.run(check_frame_source(lambda: Replaying(lambda: image)))


def test_pull_mode_ends_when_the_callable_has_no_more_frames() -> None:
    images = [np.full((4, 4, 3), i, np.uint8) for i in range(3)]

    async def main() -> list[int]:
        async with CallableSource(lambda: images.pop(0) if images else None) as source:
            seqs = [f.seq async for f in source]
            with pytest.raises(EndOfStream):
                await source.next_frame()
        return seqs

    assert asyncio.run(main()) == [1, 2, 3]


@pytest.mark.parametrize("kind", ["mjpeg", "opencv"])
def test_reconnects_when_the_stream_dies_and_comes_back(kind: str) -> None:
    port = free_tcp_port()
    url = f"http://127.0.0.1:{port}/forward.mjpg"

    def make() -> FrameSource:
        if kind == "mjpeg":
            return MjpegHttpSource(url, CameraName.FORWARD, backoff=FAST, read_timeout_s=1.0)
        return OpenCvSource(url, CameraName.FORWARD, backoff=FAST, read_timeout_s=1.0)

    async def main() -> None:
        async with make() as source:
            async with mjpeg_stream(port):
                first = await asyncio.wait_for(source.next_frame(), 10)
            # the server is gone: no new frames, the source notices and retries
            await asyncio.sleep(1.5)
            gone = source.stats()
            assert not gone.connected, gone
            assert gone.staleness_s > 1.0
            assert gone.last_error is not None
            async with mjpeg_stream(port):
                again = await asyncio.wait_for(source.next_frame(source.latest().seq), 15)  # type: ignore[union-attr]
            back = source.stats()
        assert again.seq > first.seq
        assert back.reconnects >= 1, back
        print(f"{kind}: reconnects {back.reconnects}, last error {gone.last_error!r}")

    asyncio.run(main())


def test_a_slow_consumer_gets_only_the_newest_frame() -> None:
    async def main() -> None:
        async with mjpeg_stream() as pub:
            url = pub.server.url("forward")
            async with MjpegHttpSource(url, CameraName.FORWARD) as source:
                frame = await asyncio.wait_for(source.next_frame(), 10)
                gaps = []
                for _ in range(5):
                    await asyncio.sleep(0.3)  # a consumer ten times slower than the camera
                    newer = await asyncio.wait_for(source.next_frame(frame.seq), 5)
                    newest_published = (pub.published - 1) / FPS
                    assert newer.source_stamp_s is not None
                    # the frame handed over is the newest: at most ~2 frames behind the server
                    assert newest_published - newer.source_stamp_s <= 2.5 / FPS
                    assert newer.age_s(time.monotonic()) < 2.5 / FPS
                    gaps.append(newer.seq - frame.seq)
                    frame = newer
                stats = source.stats()
        assert min(gaps) >= 5, gaps  # ~9 frames arrive per 0.3 s; all but the newest dropped
        assert stats.dropped >= sum(gaps) - len(gaps) - 2
        assert 20 <= stats.fps <= 40, stats

    asyncio.run(main())


def _write_video(path: Path, frames: int, fps: float) -> None:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"MJPG"), fps, (64, 48))
    assert writer.isOpened()
    for i in range(frames):
        writer.write(np.full((48, 64, 3), 10 * i, np.uint8))
    writer.release()


def test_a_file_is_read_at_its_frame_rate_and_ends(tmp_path: Path) -> None:
    path = tmp_path / "clip.avi"
    _write_video(path, 20, 40.0)

    async def main() -> None:
        await check_frame_source(lambda: OpenCvSource(path, CameraName.FORWARD, reconnect=False))
        async with OpenCvSource(path, CameraName.FORWARD, reconnect=False) as source:
            start = time.monotonic()
            frames = [f async for f in source]
            elapsed = time.monotonic() - start
        assert 15 <= len(frames) <= 20  # a consumer that keeps up gets (nearly) every frame
        assert 0.35 <= elapsed <= 2.0  # 20 frames at 40 fps: paced, not read at disk speed
        stamps = [f.source_stamp_s for f in frames]
        assert all(s is not None for s in stamps)
        assert stamps == sorted(stamps)  # type: ignore[type-var]
        brightness = [float(f.image.mean()) for f in frames]
        assert brightness == sorted(brightness)

    asyncio.run(main())


def test_a_file_with_reconnect_starts_again_at_its_end(tmp_path: Path) -> None:
    path = tmp_path / "loop.avi"
    _write_video(path, 5, 50.0)

    async def main() -> None:
        async with OpenCvSource(path, CameraName.FORWARD, backoff=FAST) as source:
            seqs = []
            async with asyncio.timeout(10):
                async for frame in source:
                    seqs.append(frame.seq)
                    if len(seqs) >= 12:
                        break
            assert source.stats().reconnects >= 1
        assert seqs == sorted(seqs)

    asyncio.run(main())


def test_open_frame_source_picks_the_reader() -> None:
    mjpeg = open_frame_source("http://127.0.0.1:8554/forward.mjpg", CameraName.FORWARD)
    assert isinstance(mjpeg, MjpegHttpSource)
    forced = open_frame_source("cv:http://127.0.0.1:8554/forward.mjpg", CameraName.FORWARD)
    assert isinstance(forced, OpenCvSource)
    device = open_frame_source("0", CameraName.DOWN)
    assert isinstance(device, OpenCvSource) and device.target == 0
    with pytest.raises(VideoError, match="does not exist"):
        open_frame_source("/no/such/clip.mp4", CameraName.FORWARD)


def test_a_dead_address_is_retried_not_raised() -> None:
    url = f"http://127.0.0.1:{free_tcp_port()}/forward.mjpg"

    async def main() -> None:
        async with MjpegHttpSource(url, CameraName.FORWARD, backoff=FAST) as source:
            with pytest.raises(TimeoutError):
                async with asyncio.timeout(1.0):
                    await source.next_frame()
            stats = source.stats()
        assert not stats.connected and stats.frames == 0
        assert stats.reconnects >= 2 and "cannot open" in (stats.last_error or "")
        assert stats.staleness_s == float("inf")

    asyncio.run(main())


@pytest.mark.parametrize("answer", ["refused", "404"])
def test_a_stream_that_will_not_open_says_why_it_ended(answer: str) -> None:
    """What run --check prints: the camera's end names its cause (a closed port, an HTTP
    error), not only that it has ended."""

    async def not_found(_r: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        writer.write(b"HTTP/1.0 404 Not Found\r\nContent-Length: 0\r\n\r\n")
        await writer.drain()
        writer.close()

    async def main() -> str:
        server = None
        port = free_tcp_port()
        if answer == "404":
            server = await asyncio.start_server(not_found, "127.0.0.1", 0)
            port = server.sockets[0].getsockname()[1]
        url = f"http://127.0.0.1:{port}/forward.mjpg"
        try:
            async with MjpegHttpSource(url, CameraName.FORWARD, reconnect=False) as source:
                with pytest.raises(EndOfStream) as ended:
                    async with asyncio.timeout(10.0):
                        await source.next_frame()
            return str(ended.value)
        finally:
            if server is not None:
                server.close()

    message = asyncio.run(main())
    assert "has ended: cannot open: " in message
    said = "the server answered HTTP 404 Not Found for /forward.mjpg"
    assert ("Connection refused" if answer == "refused" else said) in message
