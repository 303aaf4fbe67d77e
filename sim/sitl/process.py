"""The SITL process: one autopilot, its cameras and its ground truth, on real sockets.

Simulated time advances in fixed ticks (90 Hz, three per 30 Hz frame); each tick feeds what
arrived on every link to the autopilot (one MAVLink parser per peer), sends what it answers
to every link, logs ground truth, and renders a camera at 30 Hz of simulated time only
while somebody watches its stream; each camera's frames then go out when their delivery
time comes (:mod:`sim.sitl.feeds`: dropped frames never, late ones late with their capture
timestamp). ``speed`` simulated seconds pass per wall second; the
loop sleeps to keep pace and never catches up by more than a tick (:func:`pace`): a SITL
that falls behind on a loaded machine runs slower, never in bursts.
"""

from __future__ import annotations

import asyncio
import json
from collections.abc import Callable
from contextlib import AsyncExitStack
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import numpy as np

from gcs.mavlink.codec import Codec
from sim.autopilot import Autopilot, AutopilotConfig
from sim.render import DOWNWARD_MOUNT, FORWARD_MOUNT, Camera, CameraConfig, build_world
from sim.sitl.config import SitlConfig
from sim.sitl.feeds import CameraFeed
from sim.sitl.links import Link, open_link
from sim.sitl.mjpeg import MjpegServer

__all__ = ["SitlConfig", "SitlInfo", "pace", "run_sitl"]

CAMERAS = ("forward", "downward")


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


def _autopilot(cfg: SitlConfig, rng: np.random.Generator) -> Autopilot:
    model = cfg.vehicle_model()
    start = model.initial_state(
        north_m=cfg.start_north_m, east_m=cfg.start_east_m, yaw_rad=cfg.start_yaw_rad, rng=rng
    )
    config = AutopilotConfig(system_id=cfg.sysid, param_overrides=cfg.params)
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
        realism = cfg.realism_config()
        mounts = {"forward": FORWARD_MOUNT, "downward": DOWNWARD_MOUNT}
        self.feeds: dict[str, CameraFeed] = {}
        for i, (name, mount) in enumerate(mounts.items()):
            rng = np.random.default_rng(cfg.seed + 2 + i)  # the camera's own: bank, then frames
            self.feeds[name] = CameraFeed(name, Camera(CameraConfig(mount, realism), rng), rng)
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

    def capture(self, t: float) -> None:
        """Render every camera somebody watches (a frame of simulated time ``t``)."""
        if self.video is None:
            return
        for name, feed in self.feeds.items():
            if self.video.watchers(name) > 0:
                feed.capture(self.ap.state, self.world, t)

    async def deliver(self, t: float) -> None:
        """Serve the frames due by ``t``, each stamped with its capture time."""
        if self.video is None:
            return
        for name, feed in self.feeds.items():
            for frame in feed.due(t):
                await self.video.publish(name, frame.image, frame.time_s)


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
        if t >= next_cam - 1e-9:
            loop_state.capture(t)
            next_cam += 1.0 / cfg.camera_hz
        await loop_state.deliver(t)
        tick += 1
        delay, wall0 = pace(wall0, tick, dt / cfg.speed, clock())
        await asyncio.sleep(delay)


def pace(wall0: float, tick: int, tick_wall_s: float, now: float) -> tuple[float, float]:
    """How long to sleep before tick ``tick`` (due at ``wall0 + tick * tick_wall_s``), and
    the schedule's start. Behind by more than one tick (a loaded machine), the schedule
    moves on: the simulation runs slower for a while instead of racing to catch up. A burst
    of simulated seconds in a fraction of a wall second would be no autopilot's behaviour:
    its clients could not answer in time, and its setpoint-loss failsafes would fire."""
    delay = wall0 + tick * tick_wall_s - now
    if delay < -tick_wall_s:
        return 0.0, now - tick * tick_wall_s
    return max(0.0, delay), wall0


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
                           "seed": cfg.seed, "pad_corners_ned_m": _pad_corners(state),
                           "settings": cfg.summary()})  # fmt: skip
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
