"""Fixtures shared by the CLI tests under tests/gcs."""

from __future__ import annotations

import socket
import subprocess
import sys
import time
from collections.abc import Iterator

import pytest


def _free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@pytest.fixture()
def sitl() -> Iterator[tuple[int, dict[str, str]]]:
    """The real SITL at 1x sending MAVLink to a free UDP port, with its camera streams:
    yields (port, {"forward": url, "downward": url})."""
    port = _free_udp_port()
    proc = subprocess.Popen(
        [sys.executable, "-m", "gcs.cli", "sitl", "--mavlink", f"udpout:127.0.0.1:{port}",
         "--video-port", "0", "--speed", "1"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip
    urls: dict[str, str] = {}
    assert proc.stdout is not None
    deadline = time.monotonic() + 30.0
    while len(urls) < 2 and time.monotonic() < deadline:
        line = proc.stdout.readline().strip()
        for camera in ("forward", "downward"):
            if line.startswith(f"{camera} camera:"):
                urls[camera] = line.split(": ", 1)[1]
    try:
        assert len(urls) == 2, "the SITL did not announce its cameras"
        yield port, urls
    finally:
        proc.terminate()
        proc.communicate(timeout=20)
