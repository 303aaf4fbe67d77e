"""The SITL's own camera streams through ``open_frame_source``: frames carry the SITL's
simulated time, and the source reconnects after the SITL process is killed and started
again on the same port."""

from __future__ import annotations

import asyncio
import socket
import subprocess
import sys
import time

from control.signals import CameraName
from gcs.video import Backoff, MjpegHttpSource, check_frame_source, open_frame_source
from tests.gcs.video.helpers import free_tcp_port


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _start_sitl(video_port: int) -> subprocess.Popen[str]:
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "gcs.cli",
            "sitl",
            "--mavlink",
            f"udpin:127.0.0.1:{_free_udp_port()}",
            "--video-port",
            str(video_port),
            "--seed",
            "0",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 30.0
    assert proc.stdout is not None
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if "downward camera:" in line:
            return proc
        if not line and proc.poll() is not None:
            break
    proc.kill()
    raise AssertionError(f"the SITL did not start: {proc.communicate()[1][-2000:]}")


def _stop(proc: subprocess.Popen[str], kill: bool = False) -> None:
    if kill:
        proc.kill()
    else:
        proc.terminate()
    proc.communicate(timeout=20)


def test_sitl_streams_carry_simulated_time_and_survive_a_restart() -> None:
    port = free_tcp_port()
    url = f"http://127.0.0.1:{port}/downward.mjpg"
    sitl = _start_sitl(port)
    try:

        async def main() -> None:
            nonlocal sitl
            await check_frame_source(lambda: open_frame_source(url, CameraName.DOWN))
            source = MjpegHttpSource(url, CameraName.DOWN, backoff=Backoff(0.05, 0.5))
            async with source:
                first = await asyncio.wait_for(source.next_frame(), 15)
                later = await asyncio.wait_for(source.next_frame(first.seq), 5)
                assert first.source_stamp_s is not None and later.source_stamp_s is not None
                assert later.source_stamp_s > first.source_stamp_s  # simulated seconds
                assert first.image.shape == (240, 320, 3)  # DOWNWARD_MOUNT
                _stop(sitl, kill=True)  # the stream dies without a goodbye
                await asyncio.sleep(1.0)
                assert not source.stats().connected or source.stats().staleness_s > 0.9
                sitl = _start_sitl(port)
                again = await asyncio.wait_for(source.next_frame(later.seq), 20)
                stats = source.stats()
            assert again.seq > later.seq
            assert stats.reconnects >= 1
            # a new SITL process starts its clock again: the stamp is the new process's
            assert again.source_stamp_s is not None

        asyncio.run(main())
    finally:
        _stop(sitl)
