"""MAVLink byte links and the MJPEG camera server, over real loopback sockets."""

from __future__ import annotations

import asyncio
import socket
import urllib.request

import cv2
import numpy as np
import pytest

from sim.sitl.links import LinkError, open_link, parse_link_url
from sim.sitl.mjpeg import MjpegServer, StreamError


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


async def _next(link) -> bytes:  # type: ignore[no-untyped-def]
    _peer, data = await asyncio.wait_for(anext(link.receive()), timeout=5.0)
    return data  # type: ignore[no-any-return]


def test_udpin_learns_its_peer_and_answers_it() -> None:
    async def main() -> None:
        async with open_link("udpin:127.0.0.1:0") as link:
            client = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            client.bind(("127.0.0.1", 0))
            client.settimeout(5.0)
            client.sendto(b"hello", ("127.0.0.1", link.bound_port))
            assert await _next(link) == b"hello"
            assert link.has_peer
            link.send(b"reply")
            data = await asyncio.to_thread(client.recv, 100)
            assert data == b"reply"
            client.close()

    asyncio.run(main())


def test_udpout_pushes_without_hearing_first_and_takes_replies() -> None:
    port = _free_udp_port()
    peer = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    peer.bind(("127.0.0.1", port))
    peer.settimeout(5.0)

    async def main() -> None:
        async with open_link(f"udpout:127.0.0.1:{port}") as link:
            link.send(b"heartbeat")
            data, addr = await asyncio.to_thread(peer.recvfrom, 100)
            assert data == b"heartbeat"
            peer.sendto(b"ack", addr)
            assert await _next(link) == b"ack"

    asyncio.run(main())
    peer.close()


def test_tcpin_streams_both_ways_and_survives_a_client_leaving() -> None:
    async def main() -> None:
        async with open_link("tcpin:127.0.0.1:0") as link:
            reader, writer = await asyncio.open_connection("127.0.0.1", link.bound_port)
            writer.write(b"abc")
            await writer.drain()
            assert await _next(link) == b"abc"
            link.send(b"xyz")
            assert await asyncio.wait_for(reader.readexactly(3), 5.0) == b"xyz"
            writer.close()
            await asyncio.sleep(0.05)
            link.send(b"nobody")  # must not raise
            r2, w2 = await asyncio.open_connection("127.0.0.1", link.bound_port)
            await asyncio.sleep(0.05)
            link.send(b"again")
            assert await asyncio.wait_for(r2.readexactly(5), 5.0) == b"again"
            w2.close()

    asyncio.run(main())


def test_port_in_use_and_bad_urls_are_clear_errors() -> None:
    taken = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    taken.bind(("127.0.0.1", 0))
    port = taken.getsockname()[1]

    async def main() -> None:
        with pytest.raises(LinkError, match="already in use"):
            async with open_link(f"udpin:127.0.0.1:{port}"):
                pass

    asyncio.run(main())
    taken.close()
    for bad in ("udp:1.2.3.4:5", "udpin:localhost", "tcpin:127.0.0.1:port", "udpin:h:70000"):
        with pytest.raises(LinkError):
            parse_link_url(bad)


def _capture(url: str, n: int) -> list[np.ndarray]:
    cap = cv2.VideoCapture(url)
    frames: list[np.ndarray] = []
    try:
        assert cap.isOpened(), f"VideoCapture could not open {url}"
        while len(frames) < n:
            ok, frame = cap.read()
            assert ok
            frames.append(frame)
    finally:
        cap.release()
    return frames


def test_videocapture_opens_the_stream_and_nobody_watching_means_no_watchers() -> None:
    async def main() -> None:
        async with MjpegServer(["downward", "forward"]) as server:
            assert server.watchers("downward") == 0

            async def feed() -> None:
                level = 0
                while True:
                    frame = np.full((240, 320, 3), (40, 120, level % 250), dtype=np.uint8)
                    await server.publish("downward", frame, level / 30.0)
                    level += 5
                    await asyncio.sleep(1 / 30)

            feeder = asyncio.create_task(feed(), name="feed")
            frames = await asyncio.to_thread(_capture, server.url("downward"), 5)
            assert all(f.shape == (240, 320, 3) for f in frames)
            assert abs(int(frames[0][120, 160, 1]) - 120) < 6  # JPEG is lossy, colours survive
            index = await asyncio.to_thread(
                lambda: urllib.request.urlopen(f"http://127.0.0.1:{server.port}/").read()
            )
            assert b"downward.mjpg" in index and b"forward.mjpg" in index
            with pytest.raises(urllib.error.HTTPError):
                await asyncio.to_thread(
                    urllib.request.urlopen, f"http://127.0.0.1:{server.port}/nope.mjpg"
                )
            await asyncio.sleep(0.2)
            assert server.watchers("downward") == 0 and server.watchers("forward") == 0
            feeder.cancel()

    asyncio.run(main())


def test_stream_port_in_use() -> None:
    async def main() -> None:
        async with MjpegServer(["a"]) as first:
            with pytest.raises(StreamError, match="already in use"):
                async with MjpegServer(["a"], port=first.port):
                    pass

    asyncio.run(main())
