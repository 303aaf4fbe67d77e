"""Cameras as MJPEG-over-HTTP streams that ``cv2.VideoCapture(url)`` opens like an IP camera.

    GET /<camera>.mjpg   multipart/x-mixed-replace stream, one JPEG part per published frame
    GET /<camera>.jpg    the latest frame once
    GET /                a plain-text list of the cameras and their URLs

Every part carries ``X-Timestamp`` (the frame's simulated time, seconds). The SITL asks
``watchers(camera)`` before rendering, so a camera nobody reads is not rendered; frames are
JPEG-encoded once per publish, whatever the number of clients. A client that cannot keep
up skips frames (it gets the newest few), it never makes the others wait. Frames
published in quick succession (a late frame and an on-time one due in the same tick) all
reach a client that keeps up: each camera keeps its last :data:`BACKLOG` frames.
"""

from __future__ import annotations

import asyncio
import contextlib
import errno
import socket
from collections import deque
from collections.abc import Iterable
from typing import NamedTuple

import cv2
import numpy as np
import numpy.typing as npt

from sim.sitl.resource import AsyncResource, finish_handlers

__all__ = ["MjpegServer", "StreamError"]

_BOUNDARY = b"helipadframe"
BACKLOG = 4  # frames a client may be behind before it skips to the newest
# per client: the kernel's send buffer and our write buffer stay small, so that a slow
# client's drain() waits (and it then skips to the newest parts) instead of seconds of
# video queueing in the sockets
_SEND_BUFFER_BYTES = 64 * 1024


class StreamError(Exception):
    """The stream server could not start (port in use, bad address)."""


class _Part(NamedTuple):
    seq: int
    jpeg: bytes
    stamp_s: float


class _Camera:
    def __init__(self) -> None:
        self.parts: deque[_Part] = deque(maxlen=BACKLOG)
        self.seq = 0
        self.changed = asyncio.Condition()
        self.watchers = 0

    @property
    def jpeg(self) -> bytes | None:
        return self.parts[-1].jpeg if self.parts else None

    def after(self, seen: int) -> list[_Part]:
        return [part for part in self.parts if part.seq > seen]


class MjpegServer(AsyncResource):
    """An HTTP server for named cameras; ``publish`` frames, clients stream them."""

    def __init__(
        self, cameras: Iterable[str], host: str = "127.0.0.1", port: int = 0, quality: int = 85
    ) -> None:
        self._cams = {name: _Camera() for name in cameras}
        self.host, self.port, self.quality = host, port, quality
        self._server: asyncio.Server | None = None
        self._tasks: set[asyncio.Task[None]] = set()
        self._closing = False

    def url(self, camera: str) -> str:
        return f"http://{self.host}:{self.port}/{camera}.mjpg"

    def watchers(self, camera: str) -> int:
        return self._cams[camera].watchers

    async def publish(self, camera: str, frame: npt.NDArray[np.uint8], stamp_s: float) -> None:
        """Encode ``frame`` once and wake every client of ``camera``."""
        ok, buf = cv2.imencode(".jpg", frame, [cv2.IMWRITE_JPEG_QUALITY, self.quality])
        if not ok:
            raise ValueError(f"camera {camera}: frame could not be JPEG-encoded")
        cam = self._cams[camera]
        async with cam.changed:
            cam.seq += 1
            cam.parts.append(_Part(cam.seq, buf.tobytes(), stamp_s))
            cam.changed.notify_all()

    async def start(self) -> None:
        try:
            self._server = await asyncio.start_server(self._client, self.host, self.port)
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                raise StreamError(f"video port {self.port} is already in use") from exc
            raise StreamError(f"video server on {self.host}:{self.port}: {exc}") from exc
        self.port = self._server.sockets[0].getsockname()[1]

    async def _client(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        task = asyncio.current_task()
        if task is not None:
            self._tasks.add(task)
        try:
            path = await _read_request(reader)
            await self._route(path, writer)
        except (ConnectionError, asyncio.IncompleteReadError, ValueError):
            pass
        finally:
            writer.close()
            if task is not None:
                self._tasks.discard(task)

    async def _route(self, path: str, writer: asyncio.StreamWriter) -> None:
        name, _, ext = path.lstrip("/").partition(".")
        if path == "/":
            body = "".join(f"{n}: {self.url(n)}\n" for n in self._cams).encode()
            await _respond(writer, b"200 OK", b"text/plain", body)
        elif name in self._cams and ext == "mjpg":
            await self._stream(self._cams[name], writer)
        elif name in self._cams and ext == "jpg" and self._cams[name].jpeg is not None:
            await _respond(writer, b"200 OK", b"image/jpeg", self._cams[name].jpeg or b"")
        else:
            await _respond(writer, b"404 Not Found", b"text/plain", b"no such camera\n")

    async def _stream(self, cam: _Camera, writer: asyncio.StreamWriter) -> None:
        sock = writer.get_extra_info("socket")
        if sock is not None:
            with contextlib.suppress(OSError):
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_SNDBUF, _SEND_BUFFER_BYTES)
        writer.transport.set_write_buffer_limits(high=_SEND_BUFFER_BYTES)
        writer.write(
            b"HTTP/1.0 200 OK\r\nCache-Control: no-cache\r\nConnection: close\r\n"
            b"Content-Type: multipart/x-mixed-replace; boundary=" + _BOUNDARY + b"\r\n\r\n"
        )
        cam.watchers += 1
        try:
            seen = [cam.seq]  # from the next frame on
            while True:
                async with cam.changed:
                    await cam.changed.wait_for(lambda: self._closing or cam.seq != seen[0])
                    if self._closing:
                        return
                    parts, seen[0] = cam.after(seen[0]), cam.seq
                for part in parts:
                    writer.write(
                        b"--"
                        + _BOUNDARY
                        + b"\r\nContent-Type: image/jpeg\r\n"
                        + f"Content-Length: {len(part.jpeg)}\r\n".encode()
                        + f"X-Timestamp: {part.stamp_s:.6f}\r\n\r\n".encode()
                        + part.jpeg
                        + b"\r\n"
                    )
                await writer.drain()
        finally:
            cam.watchers -= 1

    async def close(self) -> None:
        """Stop accepting, let every client's stream end by itself, then close."""
        self._closing = True
        if self._server is not None:
            self._server.close()
        for cam in self._cams.values():
            async with cam.changed:
                cam.changed.notify_all()
        await finish_handlers(self._tasks)
        if self._server is not None:
            with contextlib.suppress(Exception):
                await self._server.wait_closed()


async def _read_request(reader: asyncio.StreamReader) -> str:
    """The path of a GET request; headers are read and ignored (bounded)."""
    async with asyncio.timeout(5.0):  # not wait_for: on 3.11 it can drop a cancellation
        line = await reader.readline()
    parts = line.decode("latin-1").split()
    if len(parts) < 2 or parts[0] != "GET":
        raise ValueError("not a GET request")
    for _ in range(100):
        async with asyncio.timeout(5.0):
            header = await reader.readline()
        if header in (b"\r\n", b"\n", b""):
            break
    return parts[1].split("?")[0]


async def _respond(writer: asyncio.StreamWriter, status: bytes, ctype: bytes, body: bytes) -> None:
    writer.write(
        b"HTTP/1.0 "
        + status
        + b"\r\nContent-Type: "
        + ctype
        + f"\r\nContent-Length: {len(body)}\r\nConnection: close\r\n\r\n".encode()
        + body
    )
    await writer.drain()
