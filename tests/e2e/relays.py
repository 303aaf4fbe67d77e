"""Network-level fault injection for the daemon's end-to-end tests.

The daemon is not changed for these tests: faults happen on the wire, between the SITL and
the daemon, the way a radio or a camera link fails.

- :class:`UdpRelay` sits between the SITL (which pushes MAVLink to the relay) and the
  daemon (``udpin`` on its own port); ``cut = True`` drops every datagram both ways.
- :class:`MjpegRelay` is an HTTP proxy for one MJPEG camera stream: ``"pass"`` forwards
  the frames, ``"blank"`` replaces each JPEG with a grey one of the same size (the pad is
  hidden, the stream is alive), ``"dead"`` closes every connection and refuses new ones
  until the mode changes back.
- :func:`fuzz` pushes random and mutated datagrams at the daemon's MAVLink input port.
"""

from __future__ import annotations

import asyncio
import contextlib
import time
from dataclasses import dataclass, field
from typing import cast

import cv2
import numpy as np

__all__ = ["FuzzStats", "MjpegRelay", "UdpRelay", "fuzz"]

Address = tuple[str, int]


class UdpRelay(asyncio.DatagramProtocol):
    """``await UdpRelay.start(daemon_port)``; the SITL's ``--mavlink udpout:`` goes to ``port``."""

    def __init__(self, daemon: Address) -> None:
        self.daemon = daemon
        self.sitl: Address | None = None
        self.cut = False
        self.forwarded = 0
        self.dropped = 0
        self.recent: list[bytes] = []  # the last SITL datagrams (material for mutation)
        self.transport: asyncio.DatagramTransport | None = None

    @classmethod
    async def start(cls, daemon_port: int) -> UdpRelay:
        loop = asyncio.get_running_loop()
        _, relay = await loop.create_datagram_endpoint(
            lambda: cls(("127.0.0.1", daemon_port)), local_addr=("127.0.0.1", 0)
        )
        return relay

    @property
    def port(self) -> int:
        assert self.transport is not None
        return int(self.transport.get_extra_info("sockname")[1])

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = cast(asyncio.DatagramTransport, transport)

    def datagram_received(self, data: bytes, addr: Address) -> None:
        assert self.transport is not None
        from_daemon = addr[1] == self.daemon[1]
        if not from_daemon:
            self.sitl = addr
            self.recent = [*self.recent[-63:], data]
        if self.cut:
            self.dropped += 1
            return
        target = self.sitl if from_daemon else self.daemon
        if target is not None:
            self.transport.sendto(data, target)
            self.forwarded += 1

    def close(self) -> None:
        if self.transport is not None:
            self.transport.close()


@dataclass
class FuzzStats:
    datagrams: int = 0
    bytes_sent: int = 0
    kinds: dict[str, int] = field(default_factory=dict)


def _mutate(rng: np.random.Generator, packet: bytes) -> tuple[str, bytes]:
    """One of: random bytes, a flipped byte, a truncated packet, a bad length, a burst of
    MAVLink start markers, two packets glued with noise."""
    kind = str(rng.choice(["random", "flip", "truncate", "length", "markers", "splice"]))
    data = bytearray(packet or b"\xfd")
    if kind == "random":
        data = bytearray(rng.integers(0, 256, int(rng.integers(1, 300)), dtype=np.uint8))
    elif kind == "flip":
        for _ in range(int(rng.integers(1, 4))):
            i = int(rng.integers(0, len(data)))
            data[i] ^= 1 << int(rng.integers(0, 8))
    elif kind == "truncate":
        data = data[: int(rng.integers(1, max(2, len(data))))]
    elif kind == "length" and len(data) > 1:
        data[1] = int(rng.integers(0, 256))
    elif kind == "markers":
        data = bytearray(b"\xfd\xfe" * int(rng.integers(1, 64)))
    elif kind == "splice":
        noise = rng.integers(0, 256, int(rng.integers(1, 20)), dtype=np.uint8).tobytes()
        data = data[: len(data) // 2] + noise + data[len(data) // 3 :]
    return kind, bytes(data)


async def fuzz(
    target: Address,
    material: UdpRelay,
    rng: np.random.Generator,
    stats: FuzzStats,
    rate_hz: float = 100.0,
) -> None:
    """Until cancelled: ``rate_hz`` garbage datagrams a second at ``target``, from a socket
    of their own (the daemon must never answer a sender of garbage)."""
    loop = asyncio.get_running_loop()
    transport, _ = await loop.create_datagram_endpoint(
        asyncio.DatagramProtocol, local_addr=("127.0.0.1", 0)
    )
    try:
        while True:
            recent = material.recent
            packet = recent[int(rng.integers(0, len(recent)))] if recent else b""
            kind, data = _mutate(rng, packet)
            transport.sendto(data, target)
            stats.datagrams += 1
            stats.bytes_sent += len(data)
            stats.kinds[kind] = stats.kinds.get(kind, 0) + 1
            await asyncio.sleep(1.0 / rate_hz)
    finally:
        transport.close()


class MjpegRelay:
    """An HTTP proxy in front of one MJPEG URL ``http://host:port/path``; see the module doc."""

    def __init__(self, upstream_url: str) -> None:
        rest = upstream_url.removeprefix("http://")
        hostport, _, path = rest.partition("/")
        host, _, port = hostport.partition(":")
        self.upstream = (host, int(port or 80))
        self.path = "/" + path
        self.mode = "pass"
        self.mode_since_s = time.monotonic()
        self.frames_passed = 0
        self.frames_blanked = 0
        self.connections = 0
        self.refused = 0
        self._server: asyncio.Server | None = None
        self._writers: set[asyncio.StreamWriter] = set()
        self._blank: bytes | None = None

    async def start(self) -> MjpegRelay:
        self._server = await asyncio.start_server(self._client, "127.0.0.1", 0)
        return self

    @property
    def url(self) -> str:
        assert self._server is not None
        port = self._server.sockets[0].getsockname()[1]
        return f"http://127.0.0.1:{port}{self.path}"

    def set_mode(self, mode: str) -> None:
        assert mode in ("pass", "blank", "dead"), mode
        self.mode, self.mode_since_s = mode, time.monotonic()
        if mode == "dead":
            for writer in list(self._writers):
                writer.close()

    async def aclose(self) -> None:
        if self._server is not None:
            self._server.close()
        for writer in list(self._writers):
            writer.close()

    async def _client(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        if self.mode == "dead":
            self.refused += 1
            writer.close()
            return
        self.connections += 1
        self._writers.add(writer)
        up_writer: asyncio.StreamWriter | None = None
        try:
            up_reader, up_writer = await asyncio.open_connection(*self.upstream)
            request = await reader.readuntil(b"\r\n\r\n")
            up_writer.write(request)
            head = await up_reader.readuntil(b"\r\n\r\n")
            writer.write(head)
            while self.mode != "dead":
                part_head = await up_reader.readuntil(b"\r\n\r\n")
                length = _content_length(part_head)
                jpeg = await up_reader.readexactly(length)
                tail = await up_reader.readexactly(2)  # the CRLF after the body
                if self.mode == "blank":
                    jpeg = self._blank_like(jpeg)
                    part_head = _with_length(part_head, len(jpeg))
                    self.frames_blanked += 1
                else:
                    self.frames_passed += 1
                writer.write(part_head + jpeg + tail)
                await writer.drain()
        except (OSError, asyncio.IncompleteReadError, asyncio.LimitOverrunError):
            pass
        finally:
            self._writers.discard(writer)
            writer.close()
            if up_writer is not None:
                up_writer.close()
            with contextlib.suppress(OSError):
                await writer.wait_closed()

    def _blank_like(self, jpeg: bytes) -> bytes:
        if self._blank is None:  # one camera, one size: decode the first frame only
            image = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
            h, w = (240, 320) if image is None else image.shape[:2]
            ok, encoded = cv2.imencode(".jpg", np.full((h, w, 3), 110, np.uint8))
            assert ok
            self._blank = encoded.tobytes()
        return self._blank


def _content_length(head: bytes) -> int:
    for line in head.split(b"\r\n"):
        name, _, value = line.partition(b":")
        if name.strip().lower() == b"content-length":
            return int(value.strip())
    raise OSError("MJPEG part without Content-Length")


def _with_length(head: bytes, length: int) -> bytes:
    lines = [
        b"Content-Length: %d" % length if line.lower().startswith(b"content-length:") else line
        for line in head.split(b"\r\n")
    ]
    return b"\r\n".join(lines)
