"""Every URL the service takes, parsed once (pure; no I/O): checked when the config is
loaded, before anything opens, and used by the parts that open them.

MAVLink (``mavlink_endpoint``):

- ``udpin:HOST:PORT`` listen for the autopilot's datagrams (answers go to the last sender);
  ``udp://:PORT`` / ``udp://HOST:PORT`` (MAVSDK style) mean the same.
- ``udpout:HOST:PORT`` send to the autopilot first (``udpout://HOST:PORT`` also accepted).
- ``tcp:HOST:PORT`` connect to an autopilot listening on TCP (``tcp://HOST:PORT``).
- ``serial:/dev/ttyUSB0:57600`` or ``/dev/ttyACM0:115200`` (``serial://`` also accepted).

Video (``check_video``): ``http://HOST[:PORT]/PATH`` (MJPEG), ``cv:…`` (OpenCV's own), a
file path or a device index. MQTT (``http_like``): ``mqtt://`` / ``mqtts://`` with a host
and a port in 1..65535. A server's listening address (``listen_address``): ``[HOST:]PORT``,
``[::1]:PORT`` for IPv6, host ``127.0.0.1`` when left out.
"""

from __future__ import annotations

import urllib.parse
from dataclasses import dataclass
from typing import Literal

__all__ = [
    "Endpoint",
    "HostPort",
    "Listen",
    "UrlError",
    "check_video",
    "http_like",
    "listen_address",
    "mavlink_endpoint",
]


class UrlError(ValueError):
    """A malformed URL; the message says what is wrong and what a good one looks like."""


@dataclass(frozen=True)
class Endpoint:
    kind: Literal["udpin", "udpout", "tcp", "serial"]
    host: str  # the device path for serial
    port: int  # the baud rate for serial


_MAVLINK_FORMS = (
    "use udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, udp://:PORT or serial:/dev/ttyX:BAUD"
)


def mavlink_endpoint(url: str) -> Endpoint:
    """A MAVLink connection URL (see the module docstring); UrlError if malformed."""
    text = url.strip()
    for prefix, kind in (("udp://", "udpin"), ("udpin://", "udpin"), ("udpout://", "udpout"),
                         ("tcp://", "tcp"), ("serial://", "serial")):  # fmt: skip
        if text.startswith(prefix):
            text = f"{kind}:{text[len(prefix) :]}"
            break
    if text.startswith("/"):
        text = f"serial:{text}"
    kind, _, rest = text.partition(":")
    host, _, port_text = rest.rpartition(":")
    if kind not in ("udpin", "udpout", "tcp", "serial") or not port_text.isdigit():
        raise UrlError(f"connection URL {url!r}: {_MAVLINK_FORMS}")
    port = int(port_text)
    if kind != "serial" and not 0 < port < 65536:
        raise UrlError(f"connection URL {url!r}: port must be 1..65535")
    if kind == "serial" and not host:
        raise UrlError(f"connection URL {url!r}: name the device, serial:/dev/ttyX:BAUD")
    if kind != "serial" and (host.startswith("[") != host.endswith("]")):
        raise UrlError(f"connection URL {url!r}: unbalanced [ ] around the host")
    default_host = "0.0.0.0" if kind == "udpin" else "127.0.0.1"
    return Endpoint(kind, host.strip("[]") or default_host, port)  # type: ignore[arg-type]


@dataclass(frozen=True)
class HostPort:
    scheme: str
    host: str
    port: int | None
    parts: urllib.parse.SplitResult


def http_like(url: str, schemes: tuple[str, ...], example: str) -> HostPort:
    """``scheme://[user@]host[:port]/…`` with a host and a valid port; UrlError if not."""
    try:
        parts = urllib.parse.urlsplit(url.strip())
        port = parts.port
    except ValueError as err:  # "[::1" or a port that is not a number in 0..65535
        raise UrlError(f"{url!r} is not a valid URL ({err}): e.g. {example}") from None
    if parts.scheme not in schemes:
        names = " or ".join(f"{s}://" for s in schemes)
        raise UrlError(f"{url!r}: the scheme must be {names} (e.g. {example})")
    if not parts.hostname:
        raise UrlError(f"{url!r}: the host is empty: e.g. {example}")
    if port is not None and not 1 <= port <= 65535:
        raise UrlError(f"{url!r}: port {port} is not in 1..65535")
    return HostPort(parts.scheme, parts.hostname, port, parts)


def check_video(spec: str) -> None:
    """A camera spec: UrlError for a malformed ``http://`` URL (files, devices and ``cv:``
    specs are OpenCV's to judge when opened)."""
    text = spec.strip()
    low = text.lower()
    if low.startswith("https:"):
        raise UrlError(f"video {spec!r}: https is not supported; use http:// (MJPEG) or cv:URL")
    if low.startswith("http:"):
        http_like(text, ("http",), "http://HOST:8554/forward.mjpg")


@dataclass(frozen=True)
class Listen:
    host: str
    port: int

    def url(self) -> str:
        host = f"[{self.host}]" if ":" in self.host else self.host
        return f"http://{host}:{self.port}/"


def listen_address(text: str) -> Listen:
    """``[HOST:]PORT`` (``[::1]:PORT`` for IPv6; host 127.0.0.1 by default); UrlError if not."""
    raw = text.strip()
    host, sep, port_text = raw.rpartition(":")
    if not sep:
        host = "127.0.0.1"
    elif host.startswith("[") and host.endswith("]"):
        host = host[1:-1]
    elif ":" in host or "[" in host or "]" in host:
        raise UrlError(f"{text!r}: write an IPv6 host in brackets, [::1]:8080")
    if not port_text.isdigit() or not 1 <= int(port_text) <= 65535:
        raise UrlError(f"{text!r}: use [HOST:]PORT with a port in 1..65535, e.g. 8080")
    if not host or any(c.isspace() or c in "/@?#" for c in host):
        raise UrlError(f"{text!r}: the host is not valid: e.g. 127.0.0.1:8080")
    return Listen(host, int(port_text))
