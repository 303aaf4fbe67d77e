"""``helipad sitl``: the bundled SITL quadcopter as a separate process.

By default it pushes MAVLink to UDP 14540 (APIs such as MAVSDK) and 14550 (ground stations
such as QGroundControl), as PX4's SITL does, and serves its cameras as MJPEG over HTTP.
Stop it with Ctrl-C or SIGTERM.
"""

from __future__ import annotations

import argparse
import asyncio
import math
import signal
import sys
from pathlib import Path
from typing import Any

from gcs.errors import UsageError
from sim.sitl.links import LinkError
from sim.sitl.mjpeg import StreamError
from sim.sitl.process import SitlConfig, SitlInfo, run_sitl

__all__ = ["register"]


def register(sub: Any) -> None:
    p = sub.add_parser(
        "sitl",
        help="run the bundled SITL quadcopter (MAVLink + camera streams)",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--personality", choices=("px4", "ardupilot"), default="px4")
    p.add_argument("--mavlink", action="append", metavar="URL",
                   help="udpout:HOST:PORT pushes, udpin:HOST:PORT / tcpin:HOST:PORT listen "
                   "(repeatable; default udpout:127.0.0.1:14540 and :14550)")  # fmt: skip
    p.add_argument("--sysid", type=int, default=1)
    p.add_argument("--speed", type=float, default=1.0, help="simulated seconds per wall second")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--wind-north", type=float, default=0.0, help="steady wind towards north, m/s")
    p.add_argument("--wind-east", type=float, default=0.0, help="steady wind towards east, m/s")
    p.add_argument("--gusts", type=float, default=0.0, help="gust σ, m/s (Gauss–Markov)")
    p.add_argument(
        "--start-north", type=float, default=-5.0, help="start position, m north of the box"
    )
    p.add_argument(
        "--start-east", type=float, default=0.0, help="start position, m east of the box"
    )
    p.add_argument("--start-yaw", type=float, default=0.0, help="start heading, degrees from north")
    p.add_argument("--video-port", type=int, default=8554, help="MJPEG server port (0: any)")
    p.add_argument("--no-video", action="store_true", help="serve no camera streams")
    p.add_argument("--realism", action="store_true", help="blur, noise, light changes, …")
    p.add_argument("--truth", default=None, help="ground-truth JSON-lines file")
    p.add_argument("--duration", type=float, default=None, help="stop after this many sim s")
    p.set_defaults(handler=_sitl)


def _config(args: argparse.Namespace) -> SitlConfig:
    urls = tuple(args.mavlink or ("udpout:127.0.0.1:14540", "udpout:127.0.0.1:14550"))
    try:
        return SitlConfig(
            personality=args.personality, mavlink=urls, sysid=args.sysid, speed=args.speed,
            seed=args.seed, wind_north_m_s=args.wind_north, wind_east_m_s=args.wind_east,
            gust_sigma_m_s=args.gusts, video=not args.no_video, video_port=args.video_port,
            realism=args.realism, truth_path=Path(args.truth) if args.truth else None,
            duration_s=args.duration, start_north_m=args.start_north,
            start_east_m=args.start_east, start_yaw_rad=math.radians(args.start_yaw),
        )  # fmt: skip
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def _announce(info: SitlInfo) -> None:
    print(f"SITL up: MAVLink {', '.join(info.links)}", flush=True)
    for name, url in info.video_urls.items():
        print(f"  {name} camera: {url}", flush=True)
    if info.truth_path is not None:
        print(f"  ground truth: {info.truth_path}", flush=True)


async def _main(cfg: SitlConfig) -> None:
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    await run_sitl(cfg, stop, _announce)


def _sitl(args: argparse.Namespace) -> int:
    cfg = _config(args)
    if cfg.truth_path is not None and not cfg.truth_path.parent.is_dir():
        raise UsageError(f"folder {cfg.truth_path.parent} for --truth does not exist")
    try:
        asyncio.run(_main(cfg))
    except (LinkError, StreamError) as exc:
        raise UsageError(str(exc)) from None
    print("SITL stopped", file=sys.stderr)
    return 0
