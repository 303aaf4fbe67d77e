"""``MjpegHttpSource``: an MJPEG-over-HTTP client (``multipart/x-mixed-replace``) that
keeps each part's timestamp.

The SITL's camera streams (and most IP cameras) serve MJPEG over HTTP. OpenCV opens them
too, but drops the part headers; this reader keeps the SITL's ``X-Timestamp`` (the frame's
simulated time, seconds) as :attr:`Frame.source_stamp_s`, and reads a part by its
``Content-Length`` (or, without one, up to the next boundary). It is a blocking socket
reader in the thread of :class:`~gcs.video.threaded.ThreadedSource`: newest frame only,
reconnect with backoff, and a stream silent for ``read_timeout_s`` counts as dropped.
"""

from __future__ import annotations

import io
import socket
from dataclasses import dataclass

import cv2
import numpy as np

from control.signals import CameraName
from gcs.urls import UrlError, http_like
from gcs.video.source import VideoError
from gcs.video.threaded import Backoff, Read, ThreadedSource

__all__ = ["MjpegHttpSource"]

_MAX_HEADER_LINES = 100
_MAX_PART_BYTES = 32 * 1024 * 1024
# the kernel's receive buffer for a stream: a few frames, not the megabytes Linux grows it
# to, so that a reader slowed by a busy machine gets the server's newest frames (it skips
# the rest) instead of a second of queued video
RECEIVE_BUFFER_BYTES = 256 * 1024


def _connect(host: str, port: int, timeout_s: float) -> socket.socket:
    """``socket.create_connection`` with the receive buffer set before connecting."""
    error: OSError | None = None
    for family, kind, proto, _, address in socket.getaddrinfo(host, port, 0, socket.SOCK_STREAM):
        sock = socket.socket(family, kind, proto)
        try:
            sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, RECEIVE_BUFFER_BYTES)
            sock.settimeout(timeout_s)
            sock.connect(address)
            return sock
        except OSError as exc:
            sock.close()
            error = exc
    raise error if error is not None else OSError(f"no address for {host}:{port}")


@dataclass
class _Stream:
    sock: socket.socket
    file: io.BufferedReader
    boundary: bytes


class MjpegHttpSource(ThreadedSource[_Stream]):
    """Frames from an ``http://host:port/path`` MJPEG stream; see the module docstring."""

    def __init__(
        self,
        url: str,
        camera: CameraName = CameraName.FORWARD,
        *,
        reconnect: bool = True,
        backoff: Backoff | None = None,
        open_timeout_s: float = 5.0,
        read_timeout_s: float = 2.0,
    ) -> None:
        super().__init__(camera, reconnect=reconnect, backoff=backoff)
        try:
            address = http_like(url, ("http",), "http://HOST:8554/forward.mjpg")
        except UrlError as err:
            raise VideoError(f"not an http:// MJPEG URL: {err}") from None
        parts = address.parts
        self.url = url
        self._host = address.host
        self._port = address.port or 80
        self._path = (parts.path or "/") + (f"?{parts.query}" if parts.query else "")
        self._open_s = open_timeout_s
        self._read_s = read_timeout_s

    def _describe(self) -> str:
        return f"{self.camera} camera ({self.url})"

    def _open(self) -> _Stream:
        sock = _connect(self._host, self._port, self._open_s)
        try:
            sock.sendall(
                f"GET {self._path} HTTP/1.0\r\nHost: {self._host}\r\n"
                "Accept: multipart/x-mixed-replace\r\n\r\n".encode("latin-1")
            )
            file = sock.makefile("rb")
            status = file.readline().decode("latin-1").split()
            if len(status) < 2 or status[1] != "200":
                said = " ".join(status[1:]) if status[:1] and status[0].startswith("HTTP/") else ""
                raise VideoError(
                    f"the server answered HTTP {said} for {self._path}"
                    if said
                    else f"not an HTTP answer: {' '.join(status) or '(nothing)'}"
                )
            headers = _headers(file)
            boundary = _boundary(headers.get("content-type", ""))
            sock.settimeout(self._read_s)
            return _Stream(sock, file, boundary)
        except BaseException:
            sock.close()
            raise

    def _read(self, handle: _Stream) -> Read | None:
        jpeg, headers = _next_part(handle)
        if jpeg is None:
            return None
        image = cv2.imdecode(np.frombuffer(jpeg, np.uint8), cv2.IMREAD_COLOR)
        if image is None:
            raise VideoError("a part did not decode as JPEG")
        stamp = headers.get("x-timestamp")
        try:
            source_stamp = float(stamp) if stamp is not None else None
        except ValueError:
            source_stamp = None
        return np.ascontiguousarray(image, dtype=np.uint8), source_stamp, jpeg

    def _release(self, handle: _Stream) -> None:
        handle.file.close()
        handle.sock.close()


def _headers(file: io.BufferedReader) -> dict[str, str]:
    headers: dict[str, str] = {}
    for _ in range(_MAX_HEADER_LINES):
        line = file.readline()
        if not line:
            raise ConnectionError("stream closed inside the headers")
        if line in (b"\r\n", b"\n"):
            return headers
        name, _, value = line.decode("latin-1").partition(":")
        headers[name.strip().lower()] = value.strip()
    raise VideoError("too many header lines")


def _boundary(content_type: str) -> bytes:
    kind, _, params = content_type.partition(";")
    if kind.strip().lower() != "multipart/x-mixed-replace":
        raise VideoError(f"not an MJPEG stream (Content-Type {content_type or 'missing'})")
    for param in params.split(";"):
        key, _, value = param.strip().partition("=")
        if key.lower() == "boundary" and value:
            value = value.strip('"')
            return (value if value.startswith("--") else "--" + value).encode("latin-1")
    raise VideoError("MJPEG stream without a boundary")


def _next_part(stream: _Stream) -> tuple[bytes | None, dict[str, str]]:
    """The next part's body and headers, or ``(None, {})`` when the stream ended."""
    while True:  # skip to the boundary line (blank lines and the previous part's CRLF)
        line = stream.file.readline()
        if not line:
            return None, {}
        if line.strip() == stream.boundary:
            break
        if line.strip() == stream.boundary + b"--":
            return None, {}
    headers = _headers(stream.file)
    length = headers.get("content-length")
    if length is not None and length.isdigit() and int(length) <= _MAX_PART_BYTES:
        body = stream.file.read(int(length))
        if len(body) < int(length):
            return None, {}
        return body, headers
    return _until_boundary(stream), headers


def _until_boundary(stream: _Stream) -> bytes | None:
    """A part without Content-Length: everything up to the next boundary line."""
    chunks: list[bytes] = []
    size = 0
    marker = b"\r\n" + stream.boundary
    while size <= _MAX_PART_BYTES:
        data = stream.file.peek(65536)[:65536]
        if not data:
            return None
        at = data.find(marker)
        if at >= 0:
            chunks.append(stream.file.read(at))
            return b"".join(chunks)
        keep = max(len(data) - len(marker), 1)
        chunks.append(stream.file.read(keep))
        size += keep
    raise VideoError("an MJPEG part without Content-Length grew past 32 MiB")
