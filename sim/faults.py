"""Faults on the wire between the SITL and the daemon, the way a radio or a camera link fails.

Neither side is changed: the relays sit between them on loopback.

- :class:`MavlinkRelay` forwards MAVLink datagrams between the SITL (which pushes to the
  relay's port) and the daemon (``udpin`` on its own port), with the faults of a
  :class:`LinkFaults` in each direction: loss, delay with jitter, duplication, reordering,
  and blackout windows (:meth:`MavlinkRelay.blackout`) that drop everything both ways.
- :class:`MavlinkTcpRelay` does the blackouts for a MAVLink TCP link (ArduPilot SITL's
  SERIAL0): the daemon connects to the relay, the relay to the autopilot, and in a blackout
  every byte read either way is dropped while both connections stay up, as a radio's would.
- :class:`MjpegRelay` is an HTTP proxy for one MJPEG camera stream: ``pass`` forwards the
  frames, ``blank`` replaces each JPEG with a grey one of the same size (the pad is hidden,
  the stream is alive), ``stall`` keeps the connection open and sends nothing, ``dead``
  closes every connection and refuses new ones, until the mode changes back.

A :class:`MavlinkRelay` given the simulation's pace (``rate``: simulated seconds per wall
second, read again every half second) counts its delays, jitter, hold-backs and blackouts
in simulated seconds, as the vehicle lives them: against a SITL at twice real time a
200 ms delay on the wall would be 400 ms of the vehicle's time. Without it, and for the
other relays, times are wall seconds. Every random draw comes from the generator the
caller passes, so a seed repeats a run's faults.
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, Self, cast

import cv2
import numpy as np

__all__ = ["Direction", "LinkFaults", "MavlinkRelay", "MavlinkTcpRelay", "MjpegRelay", "VideoMode"]

Address = tuple[str, int]
Direction = Literal["up", "down"]  # up: daemon -> autopilot; down: autopilot -> daemon
# what got through, as it went: (direction, the bytes); a test's witness of the wire
OnForward = Callable[[Direction, bytes], None]
VideoMode = Literal["pass", "blank", "stall", "dead"]


@dataclass(frozen=True)
class LinkFaults:
    """Per-datagram faults, applied independently in each direction named in ``directions``."""

    loss: float = 0.0  # probability a datagram is dropped
    delay_s: float = 0.0  # added to every datagram
    jitter_s: float = 0.0  # uniform in [-jitter, +jitter] on top of the delay
    duplicate: float = 0.0  # probability a datagram is sent twice (the copy 1-20 ms later)
    reorder: float = 0.0  # probability a datagram is held back 30-120 ms (others overtake it)
    directions: tuple[Direction, ...] = ("up", "down")

    def __post_init__(self) -> None:
        for name in ("loss", "duplicate", "reorder"):
            value = getattr(self, name)
            if not 0.0 <= value <= 1.0:
                raise ValueError(f"{name} = {value}: a probability, 0..1")
        if self.delay_s < 0 or self.jitter_s < 0 or self.jitter_s > self.delay_s + 1e-9:
            raise ValueError("delay_s >= jitter_s >= 0 (a datagram never arrives before it left)")

    @property
    def clean(self) -> bool:
        return (self.loss, self.delay_s, self.duplicate, self.reorder) == (0.0, 0.0, 0.0, 0.0)


class MavlinkRelay(asyncio.DatagramProtocol):
    """``await MavlinkRelay.start(daemon_port, faults, rng)``; the SITL's ``--mavlink
    udpout:`` goes to ``relay.port`` (``port``: a fixed one, e.g. the port PX4 sends its API
    link to). The SITL's address is learnt from its first datagram. ``on_forward`` sees
    every datagram that got through."""

    def __init__(self, daemon: Address, faults: LinkFaults, rng: np.random.Generator) -> None:
        self.daemon = daemon
        self.faults = faults
        self.rng = rng
        self.sitl: Address | None = None
        self.cut = False  # drop everything, both ways, until cleared
        self._blackout_until = -1.0
        self.blackouts: list[tuple[float, float]] = []  # (monotonic start, end)
        self.forwarded = 0
        self.dropped = 0
        self.duplicated = 0
        self.recent: list[bytes] = []  # the last SITL datagrams (material for mutation)
        self.on_forward: OnForward | None = None
        self.transport: asyncio.DatagramTransport | None = None
        self.rate: Callable[[], float] | None = None  # simulated s per wall s (None: 1)
        self._scale = (1.0, -math.inf)  # (the rate, when it was read)

    @classmethod
    async def start(
        cls,
        daemon_port: int,
        faults: LinkFaults | None = None,
        rng: np.random.Generator | None = None,
        *,
        port: int = 0,
    ) -> MavlinkRelay:
        loop = asyncio.get_running_loop()
        _, relay = await loop.create_datagram_endpoint(
            lambda: cls(
                ("127.0.0.1", daemon_port), faults or LinkFaults(), rng or np.random.default_rng(0)
            ),
            local_addr=("127.0.0.1", port),
        )
        return relay

    @property
    def port(self) -> int:
        assert self.transport is not None
        return int(self.transport.get_extra_info("sockname")[1])

    def _wall_s(self, seconds: float) -> float:
        """``seconds`` of the simulation's time in wall seconds, at its pace (``rate``)."""
        if self.rate is None:
            return seconds
        rate, at = self._scale
        now = time.monotonic()
        if now - at >= 0.5:
            got = self.rate()
            rate = got if math.isfinite(got) and got > 0.0 else 1.0
            self._scale = (rate, now)
        return seconds / rate

    def blackout(self, seconds: float) -> None:
        """Drop everything, both ways, for ``seconds`` (of the simulation's time, with a
        ``rate``; wall seconds without) from now."""
        now = time.monotonic()
        seconds = self._wall_s(seconds)
        self._blackout_until = now + seconds
        self.blackouts.append((now, now + seconds))

    def connection_made(self, transport: asyncio.BaseTransport) -> None:
        self.transport = cast(asyncio.DatagramTransport, transport)

    def datagram_received(self, data: bytes, addr: Address) -> None:
        assert self.transport is not None
        from_daemon = addr[1] == self.daemon[1]
        if not from_daemon:
            self.sitl = addr
        if self.cut or time.monotonic() < self._blackout_until:
            self.dropped += 1
            return
        if not from_daemon:  # material for a fuzzer: only what got through (no leak of a cut)
            self.recent = [*self.recent[-63:], data]
        target = self.sitl if from_daemon else self.daemon
        if target is None:
            return
        direction: Direction = "up" if from_daemon else "down"
        f = self.faults
        if f.clean or direction not in f.directions:
            self._send(data, target)
            return
        rng = self.rng
        if rng.random() < f.loss:
            self.dropped += 1
            return
        copies = [0.0]
        if rng.random() < f.duplicate:
            copies.append(float(rng.uniform(0.001, 0.02)))
            self.duplicated += 1
        loop = asyncio.get_running_loop()
        for extra in copies:
            delay = f.delay_s + extra
            if f.jitter_s:
                delay += float(rng.uniform(-f.jitter_s, f.jitter_s))
            if rng.random() < f.reorder:
                delay += float(rng.uniform(0.03, 0.12))
            if delay <= 0.0:
                self._send(data, target)
            else:
                loop.call_later(self._wall_s(delay), self._send, data, target)

    def _send(self, data: bytes, target: Address) -> None:
        if self.transport is not None and not self.transport.is_closing():
            self.transport.sendto(data, target)
            self.forwarded += 1
            if self.on_forward is not None:
                self.on_forward("up" if target != self.daemon else "down", data)

    def close(self) -> None:
        if self.transport is not None:
            self.transport.close()


class _LoopbackProxy:
    """A TCP server on a free loopback port whose clients each get ``_client``; closing
    it closes every client's connection too."""

    def __init__(self) -> None:
        self._server: asyncio.Server | None = None
        self._writers: set[asyncio.StreamWriter] = set()

    async def start(self) -> Self:
        self._server = await asyncio.start_server(self._client, "127.0.0.1", 0)
        return self

    @property
    def port(self) -> int:
        assert self._server is not None
        return int(self._server.sockets[0].getsockname()[1])

    async def aclose(self) -> None:
        if self._server is not None:
            self._server.close()
        for writer in list(self._writers):
            writer.close()

    async def _client(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        raise NotImplementedError


class MavlinkTcpRelay(_LoopbackProxy):
    """``await MavlinkTcpRelay(autopilot_port).start()``; the daemon connects to
    ``tcp:127.0.0.1:<relay.port>``. Each connection to the relay gets its own to the
    autopilot (ArduPilot SITL accepts the next one after a close). ``cut`` and
    :meth:`blackout` drop every byte read either way (counted in ``dropped``, bytes) while
    both connections stay open: TCP neither notices nor retransmits what a blackout ate,
    and the MAVLink parsers on both sides resynchronise on the next frame."""

    def __init__(self, autopilot_port: int, host: str = "127.0.0.1") -> None:
        super().__init__()
        self.upstream = (host, autopilot_port)
        self.cut = False
        self._blackout_until = -1.0
        self.blackouts: list[tuple[float, float]] = []  # (monotonic start, end)
        self.forwarded = 0  # bytes
        self.dropped = 0  # bytes
        self.connections = 0
        self.on_forward: OnForward | None = None

    @property
    def blacked_out(self) -> bool:
        return self.cut or time.monotonic() < self._blackout_until

    def blackout(self, seconds: float) -> None:
        """Drop everything, both ways, for ``seconds`` (wall) from now."""
        now = time.monotonic()
        self._blackout_until = now + seconds
        self.blackouts.append((now, now + seconds))

    async def _client(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        self.connections += 1
        self._writers.add(writer)
        up_writer: asyncio.StreamWriter | None = None
        try:
            up_reader, up_writer = await asyncio.open_connection(*self.upstream)
            self._writers.add(up_writer)
            async with asyncio.TaskGroup() as tg:
                tg.create_task(self._pump(reader, up_writer, "up"))
                tg.create_task(self._pump(up_reader, writer, "down"))
        except* (OSError, asyncio.IncompleteReadError):
            pass
        finally:
            for w in (writer, up_writer):
                if w is not None:
                    self._writers.discard(w)
                    w.close()

    async def _pump(
        self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter, direction: Direction
    ) -> None:
        """Until either side closes: bytes from ``reader`` to ``writer``, none in a blackout."""
        while data := await reader.read(65536):
            if self.blacked_out:
                self.dropped += len(data)
                continue
            writer.write(data)
            await writer.drain()
            self.forwarded += len(data)
            if self.on_forward is not None:
                self.on_forward(direction, data)
        writer.close()  # one side closed: so does the other, and the TaskGroup ends


class MjpegRelay(_LoopbackProxy):
    """An HTTP proxy in front of one MJPEG URL ``http://host:port/path``; see the module doc."""

    def __init__(self, upstream_url: str) -> None:
        super().__init__()
        rest = upstream_url.removeprefix("http://")
        hostport, _, path = rest.partition("/")
        host, _, port = hostport.partition(":")
        self.upstream = (host, int(port or 80))
        self.path = "/" + path
        self.mode: VideoMode = "pass"
        self.mode_since_s = time.monotonic()
        self.frames_passed = 0
        self.frames_blanked = 0
        self.frames_held = 0
        self.connections = 0
        self.refused = 0
        self._blank: bytes | None = None

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}{self.path}"

    def set_mode(self, mode: VideoMode) -> None:
        assert mode in ("pass", "blank", "stall", "dead"), mode
        self.mode, self.mode_since_s = mode, time.monotonic()
        if mode == "dead":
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
            while self._alive():
                part_head = await up_reader.readuntil(b"\r\n\r\n")
                length = _content_length(part_head)
                jpeg = await up_reader.readexactly(length)
                tail = await up_reader.readexactly(2)  # the CRLF after the body
                if self.mode == "stall":  # the connection stays open, nothing arrives
                    self.frames_held += 1
                    continue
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

    def _alive(self) -> bool:
        return self.mode != "dead"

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
