"""The SITL process: one autopilot, its cameras and its ground truth, on real sockets.

Simulated time advances in fixed ticks (90 Hz, three per 30 Hz frame); each tick feeds what
arrived on every link to the autopilot (one MAVLink parser per peer), sends what it answers
to every link, logs ground truth, and renders a camera at 30 Hz of simulated time only
while somebody watches its stream. ``speed`` simulated seconds pass per wall second; the
loop sleeps to keep pace and never tries to catch up by more than a tick's worth of work.
"""

from __future__ import annotations

import asyncio
import json
import math
from collections.abc import Callable
from contextlib import AsyncExitStack
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from sim.autopilot import Autopilot, AutopilotConfig
from sim.autopilot.codec import Codec
from sim.autopilot.firmware import Personality
from sim.render import (
    DOWNWARD_MOUNT,
    FORWARD_MOUNT,
    Camera,
    CameraConfig,
    RealismConfig,
    WorldConfig,
    build_world,
    render,
)
from sim.sitl.links import Link, open_link
from sim.sitl.mjpeg import MjpegServer
from sim.vehicle import VehicleConfig, VehicleModel, WindConfig

__all__ = ["SitlConfig", "SitlInfo", "run_sitl"]

CAMERAS = ("forward", "downward")


@dataclass(frozen=True)
class SitlConfig:
    """Everything ``helipad sitl`` can set."""

    personality: Personality = "px4"
    mavlink: tuple[str, ...] = ("udpout:127.0.0.1:14540", "udpout:127.0.0.1:14550")
    sysid: int = 1
    speed: float = 1.0
    seed: int = 0
    wind_north_m_s: float = 0.0
    wind_east_m_s: float = 0.0
    gust_sigma_m_s: float = 0.0
    gust_correlation_s: float = 2.0
    start_north_m: float = -5.0
    start_east_m: float = 0.0
    start_yaw_rad: float = 0.0
    video: bool = True
    video_host: str = "127.0.0.1"
    video_port: int = 8554
    camera_hz: float = 30.0
    realism: bool = False
    truth_path: Path | None = None
    duration_s: float | None = None
    tick_hz: float = 90.0  # 3 ticks per 30 Hz frame; the autopilot keeps its own 50 Hz loop
    world: WorldConfig = field(default_factory=WorldConfig)

    def __post_init__(self) -> None:
        if not self.mavlink:
            raise ValueError("give at least one --mavlink URL")
        if not (math.isfinite(self.speed) and 0.01 <= self.speed <= 1000.0):
            raise ValueError(f"--speed must be between 0.01 and 1000, got {self.speed}")
        if not 1 <= self.sysid <= 255:
            raise ValueError(f"--sysid must be 1..255, got {self.sysid}")
        if self.duration_s is not None and not self.duration_s > 0:
            raise ValueError(f"--duration must be positive, got {self.duration_s}")


@dataclass(frozen=True)
class SitlInfo:
    """Where everything is, once the process is up."""

    links: tuple[str, ...]
    video_urls: dict[str, str]
    truth_path: Path | None


class _Truth:
    """JSON-lines ground truth, one flushed line per record (a crash loses one line)."""

    def __init__(self, out: TextIO | None) -> None:
        self.out = out

    def write(self, record: dict[str, Any]) -> None:
        if self.out is not None:
            self.out.write(json.dumps(record) + "\n")
            self.out.flush()


def _vehicle(cfg: SitlConfig) -> VehicleModel:
    wind = WindConfig(
        steady_north_m_s=cfg.wind_north_m_s,
        steady_east_m_s=cfg.wind_east_m_s,
        gust_model="gauss_markov" if cfg.gust_sigma_m_s > 0 else "none",
        gust_sigma_m_s=cfg.gust_sigma_m_s,
        gust_correlation_s=cfg.gust_correlation_s,
    )
    return VehicleModel(VehicleConfig(wind=wind, ground=cfg.world.ground_config()))


def _autopilot(cfg: SitlConfig, rng: np.random.Generator) -> Autopilot:
    model = _vehicle(cfg)
    start = model.initial_state(
        north_m=cfg.start_north_m, east_m=cfg.start_east_m, yaw_rad=cfg.start_yaw_rad, rng=rng
    )
    config = AutopilotConfig(system_id=cfg.sysid)
    return Autopilot(cfg.personality, config, model=model, rng=rng, initial_state=start)


async def _receive(link: Link, index: int, inbox: asyncio.Queue[tuple[int, str, bytes]]) -> None:
    async for peer, data in link.receive():
        await inbox.put((index, peer, data))


class _Loop:
    """The tick loop's state: parsers per peer, the output codec, cameras and logs."""

    def __init__(self, cfg: SitlConfig, links: list[Link], video: MjpegServer | None,
                 truth: _Truth) -> None:  # fmt: skip
        self.cfg, self.links, self.video, self.truth = cfg, links, video, truth
        self.rng = np.random.default_rng(cfg.seed)
        self.ap = _autopilot(cfg, self.rng)
        self.out = Codec(cfg.sysid, 1)
        self.parsers: dict[tuple[int, str], Codec] = {}
        self.world = build_world(cfg.world, np.random.default_rng(cfg.seed + 1))
        realism = RealismConfig.everything() if cfg.realism else RealismConfig()
        mounts = {"forward": FORWARD_MOUNT, "downward": DOWNWARD_MOUNT}
        self.cameras = {
            name: Camera(CameraConfig(mount, realism), np.random.default_rng(cfg.seed + 2 + i))
            for i, (name, mount) in enumerate(mounts.items())
        }
        self.touchdowns = 0

    def decode(self, index: int, peer: str, data: bytes) -> list[Any]:
        parser = self.parsers.setdefault((index, peer), Codec(self.cfg.sysid, 1))
        if self.links[index].is_stream:
            return parser.feed(data)
        return parser.feed_datagram(data)

    def log(self, t: float) -> None:
        for event in self.ap.pop_events():
            self.truth.write({"t": event.time_s, "kind": "event", "event": event.kind,
                              "text": event.text})  # fmt: skip
        truth = self.ap.truth()
        v = truth.vehicle
        self.truth.write({
            "t": round(t, 4), "kind": "pose", "mode": truth.mode, "armed": truth.armed,
            "landed_state": truth.landed_state, "failsafe": truth.failsafe,
            "pos_ned_m": [v.north_m, v.east_m, v.down_m],
            "vel_ned_m_s": [v.v_north_m_s, v.v_east_m_s, v.v_down_m_s],
            "att_rad": [v.roll_rad, v.pitch_rad, v.yaw_rad],
        })  # fmt: skip
        if v.touchdowns != self.touchdowns and v.last_touchdown is not None:
            self.touchdowns = v.touchdowns
            td = v.last_touchdown
            self.truth.write({"t": round(td.time_s, 4), "kind": "touchdown", "surface": td.surface,
                              "point_ned_m": [td.north_m, td.east_m, td.down_m],
                              "speed_m_s": td.speed_m_s})  # fmt: skip

    async def cameras_tick(self, t: float) -> None:
        if self.video is None:
            return
        for name, camera in self.cameras.items():
            if self.video.watchers(name) > 0:
                frame = render(camera, self.ap.state, self.world, t, self.rng)
                if not frame.dropped:
                    await self.video.publish(name, frame.image, t)


async def _simulate(loop_state: _Loop, inbox: asyncio.Queue[tuple[int, str, bytes]],
                    stop: asyncio.Event) -> None:  # fmt: skip
    cfg = loop_state.cfg
    dt = 1.0 / cfg.tick_hz
    clock = asyncio.get_running_loop().time
    wall0, tick = clock(), 0
    next_cam, next_log = 0.0, 0.0
    while not stop.is_set():
        t = tick * dt
        if cfg.duration_s is not None and t >= cfg.duration_s:
            return
        messages = []
        while not inbox.empty():
            messages.extend(loop_state.decode(*inbox.get_nowait()))
        frames = loop_state.out.encode_all(loop_state.ap.step(t, messages))
        for link in loop_state.links:
            for frame in frames:
                link.send(frame)
        if t >= next_log:
            loop_state.log(t)
            next_log += 0.1
        if t >= next_cam:
            await loop_state.cameras_tick(t)
            next_cam += 1.0 / cfg.camera_hz
        tick += 1
        delay = wall0 + tick * dt / cfg.speed - clock()
        await asyncio.sleep(max(0.0, delay))


async def run_sitl(
    cfg: SitlConfig,
    stop: asyncio.Event | None = None,
    on_ready: Callable[[SitlInfo], None] | None = None,
) -> None:
    """Run until ``stop`` is set (or ``duration_s`` of simulated time has passed)."""
    stop = stop if stop is not None else asyncio.Event()
    async with AsyncExitStack() as stack:
        links = [await stack.enter_async_context(open_link(url)) for url in cfg.mavlink]
        video = None
        if cfg.video:
            video = await stack.enter_async_context(
                MjpegServer(CAMERAS, cfg.video_host, cfg.video_port)
            )
        out = stack.enter_context(open(cfg.truth_path, "w")) if cfg.truth_path else None  # noqa: SIM115
        state = _Loop(cfg, links, video, _Truth(out))
        state.truth.write({"t": 0.0, "kind": "world", "personality": cfg.personality,
                           "seed": cfg.seed, "pad_corners_ned_m": _pad_corners(state)})  # fmt: skip
        if on_ready is not None:
            urls = {c: video.url(c) for c in CAMERAS} if video else {}
            on_ready(SitlInfo(tuple(str(link.url) for link in links), urls, cfg.truth_path))
        inbox: asyncio.Queue[tuple[int, str, bytes]] = asyncio.Queue()
        async with asyncio.TaskGroup() as tg:
            receivers = [tg.create_task(_receive(link, i, inbox), name=f"receive {link.url}")
                         for i, link in enumerate(links)]  # fmt: skip
            try:
                await tg.create_task(_simulate(state, inbox, stop), name="simulate")
            finally:
                for task in receivers:
                    task.cancel()


def _pad_corners(state: _Loop) -> list[list[float]]:
    corners: list[list[float]] = np.asarray(state.world.pad_corners_ned).round(4).tolist()
    return corners
