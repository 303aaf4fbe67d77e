"""Byte transports for the pymavlink backend: UDP (listen or send), TCP client, serial.

Each is an async context manager with ``run()`` (the owner runs it in its task group: the
TCP reader and its reconnects; returns at once for UDP and serial), ``send(data)`` (never
blocks; a peer that is not there yet or went away loses the data, as a radio would) and a
``receive`` callback called from the event loop with every datagram or stream chunk.
``is_stream``: chunks are pieces of a byte stream (TCP, serial), not whole datagrams (UDP).

- ``udpin``: bind HOST:PORT; answers go to ``peer``, which the owner sets to the address
  valid MAVLink from the autopilot came from (never to a sender of garbage).
- ``udpout``: send to HOST:PORT (from an ephemeral port); the far end answers there.
- ``tcp``: connect to HOST:PORT, reconnecting with backoff (0.2 s doubling to 2 s) if the
  connection cannot be made or drops.
- ``serial``: a tty in raw mode at the given baud rate (termios; no pyserial needed).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
import termios
import tty
from collections.abc import Callable
from types import TracebackType
from typing import Self

from gcs.vehicle.config import Endpoint
from gcs.vehicle.port import VehicleError

__all__ = ["Transport", "open_transport"]

log = logging.getLogger(__name__)

Receive = Callable[[bytes, tuple[str, int] | None], None]
"""Called with each chunk and, for UDP, the sender's address."""


class Transport:
    """Base: ``async with`` opens, exit closes. Subclasses implement ``_open``/``send``."""

    is_stream = False

    def __init__(self, endpoint: Endpoint, receive: Receive) -> None:
        self.endpoint = endpoint
        self.receive = receive

    async def _open(self) -> None:
        raise NotImplementedError

    async def run(self) -> None:
        """Datagram and serial input arrive by callback; nothing to run."""

    def send(self, data: bytes) -> None:
        raise NotImplementedError

    async def aclose(self) -> None:
        raise NotImplementedError

    async def __aenter__(self) -> Self:
        try:
            await self._open()
        except OSError as exc:
            e = self.endpoint
            raise VehicleError(f"cannot open {e.kind}:{e.host}:{e.port}: {exc}") from exc
        return self

    async def __aexit__(
        self, et: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None
    ) -> None:
        await self.aclose()


class _Datagrams(asyncio.DatagramProtocol):
    def __init__(self, owner: UdpTransport) -> None:
        self.owner = owner

    def datagram_received(self, data: bytes, addr: tuple[str | bytes, int]) -> None:
        self.owner.receive(data, (str(addr[0]), int(addr[1])))

    def error_received(self, exc: Exception) -> None:
        log.debug("UDP error (peer not listening yet?): %s", exc)


class UdpTransport(Transport):
    def __init__(self, endpoint: Endpoint, receive: Receive) -> None:
        super().__init__(endpoint, receive)
        self.peer: tuple[str, int] | None = None
        self._udp: asyncio.DatagramTransport | None = None

    async def _open(self) -> None:
        loop = asyncio.get_running_loop()
        e = self.endpoint
        if e.kind == "udpin":
            self._udp, _ = await loop.create_datagram_endpoint(
                lambda: _Datagrams(self), local_addr=(e.host, e.port)
            )
        else:
            self.peer = (e.host, e.port)
            self._udp, _ = await loop.create_datagram_endpoint(
                lambda: _Datagrams(self), local_addr=("0.0.0.0", 0)
            )

    @property
    def local_port(self) -> int:
        assert self._udp is not None
        return int(self._udp.get_extra_info("sockname")[1])

    def send(self, data: bytes) -> None:
        if self._udp is not None and self.peer is not None and not self._udp.is_closing():
            self._udp.sendto(data, self.peer)

    async def aclose(self) -> None:
        if self._udp is not None:
            self._udp.close()


class TcpTransport(Transport):
    is_stream = True

    def __init__(self, endpoint: Endpoint, receive: Receive) -> None:
        super().__init__(endpoint, receive)
        self._writer: asyncio.StreamWriter | None = None
        self._reader: asyncio.StreamReader | None = None

    async def _open(self) -> None:
        # The first connection is made here so a wrong address fails fast; ``run`` reads
        # and reconnects after drops.
        e = self.endpoint
        self._reader, self._writer = await asyncio.open_connection(e.host, e.port)

    async def run(self) -> None:
        reader, backoff_s = self._reader, 0.2
        assert reader is not None, "use the transport inside async with"
        while True:
            try:
                while data := await reader.read(65536):
                    self.receive(data, None)
                    backoff_s = 0.2
            except ConnectionError as exc:
                log.warning("TCP link dropped: %s", exc)
            self._close_writer()
            while True:
                await asyncio.sleep(backoff_s)
                backoff_s = min(backoff_s * 2.0, 2.0)
                try:
                    reader, self._writer = await asyncio.open_connection(
                        self.endpoint.host, self.endpoint.port
                    )
                    log.info("TCP link reconnected")
                    break
                except OSError:
                    continue

    def _close_writer(self) -> None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None

    def send(self, data: bytes) -> None:
        w = self._writer
        if w is not None and not w.is_closing():
            if w.transport.get_write_buffer_size() > 1 << 20:
                return  # the peer stopped reading: drop rather than grow without bound
            w.write(data)

    async def aclose(self) -> None:
        self._close_writer()


_BAUD = {
    9600: termios.B9600, 19200: termios.B19200, 38400: termios.B38400, 57600: termios.B57600,
    115200: termios.B115200, 230400: termios.B230400, 460800: termios.B460800,
    921600: termios.B921600,
}  # fmt: skip


class SerialTransport(Transport):
    is_stream = True

    def __init__(self, endpoint: Endpoint, receive: Receive) -> None:
        super().__init__(endpoint, receive)
        self._fd: int | None = None

    async def _open(self) -> None:
        baud = _BAUD.get(self.endpoint.port)
        if baud is None:
            raise VehicleError(f"serial baud {self.endpoint.port}: use one of {sorted(_BAUD)}")
        fd = os.open(self.endpoint.host, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        try:
            tty.setraw(fd)
            attrs = termios.tcgetattr(fd)
            attrs[4] = attrs[5] = baud
            termios.tcsetattr(fd, termios.TCSANOW, attrs)
        except (OSError, termios.error):
            os.close(fd)
            raise
        self._fd = fd
        asyncio.get_running_loop().add_reader(fd, self._readable)

    def _readable(self) -> None:
        assert self._fd is not None
        try:
            data = os.read(self._fd, 4096)
        except BlockingIOError:
            return
        except OSError as exc:
            log.warning("serial read failed: %s", exc)
            return
        if data:
            self.receive(data, None)

    def send(self, data: bytes) -> None:
        if self._fd is not None:
            with contextlib.suppress(BlockingIOError):
                os.write(self._fd, data)  # a full tty buffer drops the frame

    async def aclose(self) -> None:
        if self._fd is not None:
            asyncio.get_running_loop().remove_reader(self._fd)
            os.close(self._fd)
            self._fd = None


def open_transport(endpoint: Endpoint, receive: Receive) -> Transport:
    if endpoint.kind in ("udpin", "udpout"):
        return UdpTransport(endpoint, receive)
    if endpoint.kind == "tcp":
        return TcpTransport(endpoint, receive)
    return SerialTransport(endpoint, receive)
