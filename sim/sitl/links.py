"""MAVLink byte links for the SITL, named by pymavlink's URL forms.

- ``udpout:HOST:PORT`` pushes to a fixed peer (as PX4 SITL pushes to 14540 and 14550) and
  takes replies on the same socket;
- ``udpin:HOST:PORT`` listens; every address it hears from becomes a peer it sends to;
- ``tcpin:HOST:PORT`` listens for TCP clients (e.g. 5760); each connected client is a peer.

A link is an async context manager: ``send(data)`` goes to every peer, ``receive()`` yields
``(peer, chunk)`` pairs, ``peer`` naming the sender so each gets its own MAVLink parser.
MAVLink framing is the codec's job, not the link's: UDP
datagrams and TCP stream chunks are both just bytes. A port already in use raises
``LinkError`` with a message that says so.
"""

from __future__ import annotations

import asyncio
import contextlib
import errno
from collections.abc import AsyncIterator
from dataclasses import dataclass
from typing import Literal

from sim.sitl.resource import AsyncResource, finish_handlers

__all__ = ["Link", "LinkError", "LinkUrl", "open_link", "parse_link_url"]

Kind = Literal["udpout", "udpin", "tcpin"]
_QUEUE_CHUNKS = 1024


class LinkError(Exception):
    """A link could not be opened (bad URL, port in use, address not available)."""


@dataclass(frozen=True)
class LinkUrl:
    kind: Kind
    host: str
    port: int

    def __str__(self) -> str:
        return f"{self.kind}:{self.host}:{self.port}"


def parse_link_url(url: str) -> LinkUrl:
    """``"udpout:127.0.0.1:14540"`` → LinkUrl; a clear error for anything else."""
    parts = url.split(":")
    if len(parts) != 3 or parts[0] not in ("udpout", "udpin", "tcpin"):
        raise LinkError(
            f"MAVLink URL {url!r} is not udpout:HOST:PORT, udpin:HOST:PORT or tcpin:HOST:PORT"
        )
    kind, host, port_text = parts
    try:
        port = int(port_text)
    except ValueError:
        raise LinkError(f"MAVLink URL {url!r}: port {port_text!r} is not a number") from None
    if not 0 <= port <= 65535:
        raise LinkError(f"MAVLink URL {url!r}: port must be 0..65535")
    return LinkUrl(kind, host or "127.0.0.1", port)  # type: ignore[arg-type]


class _Datagrams(asyncio.DatagramProtocol):
    def __init__(self, link: Link) -> None:
        self.link = link

    def datagram_received(self, data: bytes, addr: tuple[str, int]) -> None:
        if self.link.url.kind == "udpin":
            self.link.udp_peers.add((str(addr[0]), int(addr[1])))
        self.link.deliver(f"udp:{addr[0]}:{addr[1]}", data)


class Link(AsyncResource):
    """One open link; use through ``open_link``."""

    def __init__(self, url: LinkUrl) -> None:
        self.url = url
        self.udp_peers: set[tuple[str, int]] = set()
        self._queue: asyncio.Queue[tuple[str, bytes]] = asyncio.Queue(_QUEUE_CHUNKS)
        self._udp: asyncio.DatagramTransport | None = None
        self._server: asyncio.Server | None = None
        self._writers: set[asyncio.StreamWriter] = set()
        self._handlers: set[asyncio.Task[None]] = set()
        self.dropped_chunks = 0
        self.bound_port = url.port

    def deliver(self, peer: str, data: bytes) -> None:
        try:
            self._queue.put_nowait((peer, data))
        except asyncio.QueueFull:
            self.dropped_chunks += 1  # a reader that stalls loses the oldest traffic, not us

    async def start(self) -> None:
        loop = asyncio.get_running_loop()
        host, port = self.url.host, self.url.port
        try:
            if self.url.kind == "udpout":
                self.udp_peers.add((host, port))
                transport, _ = await loop.create_datagram_endpoint(
                    lambda: _Datagrams(self), remote_addr=(host, port)
                )
                self._udp = transport
            elif self.url.kind == "udpin":
                transport, _ = await loop.create_datagram_endpoint(
                    lambda: _Datagrams(self), local_addr=(host, port)
                )
                self._udp = transport
                self.bound_port = transport.get_extra_info("sockname")[1]
            else:
                self._server = await asyncio.start_server(self._client, host, port)
                self.bound_port = self._server.sockets[0].getsockname()[1]
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                raise LinkError(f"{self.url}: port {port} is already in use") from exc
            raise LinkError(f"{self.url}: {exc.strerror or exc}") from exc

    async def _client(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        self._writers.add(writer)
        task = asyncio.current_task()
        if task is not None:
            self._handlers.add(task)
        try:
            peer = f"tcp:{id(writer)}"
            while data := await reader.read(65536):
                self.deliver(peer, data)
        except ConnectionError:
            pass
        finally:
            self._writers.discard(writer)
            writer.close()
            if task is not None:
                self._handlers.discard(task)

    def send(self, data: bytes) -> None:
        """Send to every peer; a peer that went away is dropped silently."""
        if self._udp is not None:
            if self.url.kind == "udpout":
                self._udp.sendto(data)
            else:
                for peer in tuple(self.udp_peers):
                    self._udp.sendto(data, peer)
        for writer in tuple(self._writers):
            if writer.is_closing():
                self._writers.discard(writer)
            else:
                writer.write(data)

    @property
    def has_peer(self) -> bool:
        return bool(self.udp_peers or self._writers)

    async def receive(self) -> AsyncIterator[tuple[str, bytes]]:
        while True:
            yield await self._queue.get()

    @property
    def is_stream(self) -> bool:
        """TCP: chunks are pieces of a byte stream, not whole datagrams."""
        return self.url.kind == "tcpin"

    async def close(self) -> None:
        if self._udp is not None:
            self._udp.close()
        for writer in tuple(self._writers):
            writer.close()
        if self._server is not None:
            self._server.close()
            await finish_handlers(self._handlers)  # closed writers end their readers
            with contextlib.suppress(Exception):
                await self._server.wait_closed()


def open_link(url: str) -> Link:
    """``async with open_link("udpin:127.0.0.1:14550") as link: …``"""
    return Link(parse_link_url(url))
