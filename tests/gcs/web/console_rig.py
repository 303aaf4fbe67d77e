"""A console without a daemon, for the tests: the real server on a loopback port, a feed
the test fills, a stand-in for the flight's command target, and the desk between them."""

from __future__ import annotations

import asyncio
import contextlib
import socket
import time
from collections.abc import AsyncIterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from control.autonomy import CommandResult, PadEstimate
from control.signals import (
    Authority,
    CameraName,
    Decision,
    Mode,
    Observation,
    Phase,
    Setpoint,
    Telemetry,
)
from gcs.mqtt import CommandDesk, CommandReply
from gcs.urls import Listen
from gcs.web import ConsoleFeed, WebConsole, WebOptions

__all__ = ["TOKEN", "Frame", "Rig", "Target", "free_port", "image", "rig", "tick"]


TOKEN = "commander-token-0123456789"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass(frozen=True)
class Frame:
    """A camera frame as a video source hands it over."""

    seq: int
    image: Any
    arrival_s: float = field(default_factory=time.monotonic)


@dataclass
class Target:
    """Stands in for the daemon's flight (``Autonomy.command``'s signature)."""

    calls: list[str] = field(default_factory=list)

    def command(self, name: str, args: Mapping[str, object], now_s: float) -> CommandResult:
        self.calls.append(name)
        if name == "resume":
            return CommandResult(False, "nothing to resume")
        return CommandResult(True, f"{name}: phase {name}")


def _status() -> dict[str, object]:
    health = {"connected": True, "fps": 20.0, "staleness_s": 0.05, "frames": 1, "dropped": 0,
              "reconnects": 0, "last_error": None}  # fmt: skip
    return {"phase": "search", "ticks": 1, "video": {"forward": health, "down": health}}


@dataclass
class Rig:
    console: WebConsole
    feed: ConsoleFeed
    target: Target
    audit: list[CommandReply]
    base: str
    frames: dict[CameraName, Frame]
    task: asyncio.Task[None]  # the console's run()


def image(seed: int) -> Any:
    img = np.zeros((120, 160, 3), np.uint8)
    cv2.circle(img, (20 + (seed * 7) % 120, 60), 10, (255, 255, 255), -1)
    return img


@contextlib.asynccontextmanager
async def rig(port: int | None = None, flights_root: Path | None = None) -> AsyncIterator[Rig]:
    """A console on a loopback port (a free one by default), running, with a fake feed."""
    target, audit = Target(), []
    frames: dict[CameraName, Frame] = {CameraName.DOWN: Frame(1, image(1))}
    feed = ConsoleFeed(_status, frames.get, (CameraName.FORWARD, CameraName.DOWN))
    desk = CommandDesk(target, audit=lambda transport, reply: audit.append(reply))
    port = free_port() if port is None else port
    options = WebOptions(Listen("127.0.0.1", port), TOKEN, camera_fps=30, telemetry_hz=50,
                         first_frame_s=0.3, flights_root=flights_root, shutdown_s=0.2)  # fmt: skip
    async with WebConsole(options, feed, desk) as console:
        task = asyncio.create_task(console.run())
        try:
            yield Rig(console, feed, target, audit, f"http://127.0.0.1:{port}", frames, task)
        finally:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task


def tick(feed: ConsoleFeed, t_s: float) -> None:
    decision = Decision(Setpoint(0.5, 0.0, 0.1, 0.0), Phase.APPROACH, Mode.AUTONOMOUS,
                        Authority.AUTONOMY, CameraName.FORWARD, cell=13, deviation=0)  # fmt: skip
    tel = Telemetry(t_s, 2.0, 1.0, -1.0, 0.1, 0.4, 0.0, 0.05, True, True)
    obs = Observation(CameraName.FORWARD, 0.1, -0.2, 0.01, 0.9, t_s)
    pad = PadEstimate(3.0, -0.5, t_s - 0.25, CameraName.FORWARD)
    feed.offer_tick(t_s, decision, obs, tel, decision.setpoint, float("nan"), pad)
