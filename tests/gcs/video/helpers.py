"""A real MJPEG server (the SITL's own class) publishing numbered frames on loopback."""

from __future__ import annotations

import asyncio
import socket
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

import numpy as np

from sim.sitl.mjpeg import MjpegServer

FPS = 30.0


def free_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def numbered_image(i: int) -> np.ndarray:
    """A frame whose mean brightness encodes ``i`` (survives JPEG): 20 + 4 * (i % 50)."""
    return np.full((120, 160, 3), 20 + 4 * (i % 50), np.uint8)


class Publisher:
    """Publishes frame ``i`` with stamp ``i / FPS`` at ``FPS``; ``published`` counts."""

    def __init__(self, server: MjpegServer) -> None:
        self.server = server
        self.published = 0

    async def run(self) -> None:
        while True:
            await self.server.publish(
                "forward", numbered_image(self.published), self.published / FPS
            )
            self.published += 1
            await asyncio.sleep(1.0 / FPS)


@asynccontextmanager
async def mjpeg_stream(port: int = 0) -> AsyncIterator[Publisher]:
    """An MJPEG server with one camera ``forward`` publishing at 30 fps."""
    async with MjpegServer(["forward"], port=port) as server:
        publisher = Publisher(server)
        task = asyncio.create_task(publisher.run(), name="publisher")
        try:
            yield publisher
        finally:
            task.cancel()
            with __import__("contextlib").suppress(asyncio.CancelledError):
                await task
