"""``helipad sitl``: the bundled SITL quadcopter as a separate process.

By default it pushes MAVLink to UDP 14540 (APIs such as MAVSDK) and 14550 (ground stations
such as QGroundControl), as PX4's SITL does, and serves its cameras as MJPEG over HTTP.
Stop it with Ctrl-C or SIGTERM.

Every flag can also be set in a TOML file given with --config (flags on the command line
win); see the keys below and docs/sitl.md.
"""

from __future__ import annotations

import argparse
import signal
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gcs.commands import help_of
from gcs.errors import UsageError
from sim.sitl.keys import KEYS, Key, describe_keys  # the standard library only

if TYPE_CHECKING:
    from sim.sitl.config import SitlConfig
    from sim.sitl.process import SitlInfo

__all__ = ["register"]

_EPILOG = f"""config-file keys (TOML; the flag is --KEY with dashes):
{describe_keys()}

example FILE.toml:
  personality = "ardupilot"
  mavlink = ["tcpin:127.0.0.1:5760"]
  gusts = 0.5
  gust_model = "dryden"
  drop_frames = 0.02
  [[lane]]
  north_min = -1.0
  north_max = 1.0
  push_east = 1.5
  on = 0.3
"""


def _argument_type(name: str, flag: str) -> Callable[[str], Any]:
    """The argument type ``sim.sitl.settings.<name>``, loaded when a value is parsed."""

    def convert(text: str) -> Any:
        from sim.sitl import settings
        from sim.sitl.config import SitlConfigError

        parse: Callable[[str], Any] = getattr(settings, name)
        try:
            return parse(text)
        except SitlConfigError as exc:  # argparse names the flag itself
            message = str(exc).removeprefix(flag).removeprefix(":").strip()
            raise argparse.ArgumentTypeError(message) from None

    convert.__name__ = name
    return convert


def _add(p: argparse.ArgumentParser, key: Key) -> None:
    common: dict[str, Any] = {"dest": key.name, "default": argparse.SUPPRESS, "help": key.help}
    if key.kind == "bool":
        p.add_argument(key.flag, action=argparse.BooleanOptionalAction, **common)
    elif key.kind == "urls":
        p.add_argument(key.flag, action="append", metavar="URL", **common)
    elif key.kind == "lanes":
        p.add_argument(key.flag, action="append", metavar="KEY=VALUE,…",
                       type=_argument_type("parse_lane", key.flag), **common)  # fmt: skip
    elif key.kind == "params":
        p.add_argument(key.flag, action="append", metavar="NAME=VALUE",
                       type=_argument_type("parse_param", key.flag), **common)  # fmt: skip
    elif key.kind == "range":
        p.add_argument(
            key.flag, metavar="LOW,HIGH", type=_argument_type("parse_range", key.flag), **common
        )
    elif key.choices:
        p.add_argument(key.flag, choices=key.choices, **common)
    else:
        kinds: dict[str, Callable[[str], Any]] = {"int": int, "float": float, "str": str}
        p.add_argument(key.flag, type=kinds.get(key.kind, str), **common)


def register(sub: Any) -> None:
    p = sub.add_parser(
        "sitl",
        help=help_of("sitl"),
        description=__doc__,
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--config", metavar="FILE.toml", default=None,
                   help="read settings from this TOML file first")  # fmt: skip
    for key in KEYS:
        _add(p, key)
    p.set_defaults(handler=_sitl)


def _config(args: argparse.Namespace) -> SitlConfig:
    from sim.sitl.config import SitlConfigError
    from sim.sitl.settings import load_settings
    from sim.sitl.settings import sitl_config as build_config

    given = {key.name: getattr(args, key.name) for key in KEYS if hasattr(args, key.name)}
    try:
        settings = load_settings(Path(args.config)) if args.config else {}
        settings.update(given)
        return build_config(settings)
    except SitlConfigError as exc:
        raise UsageError(str(exc)) from None


def _announce(info: SitlInfo) -> None:
    print(f"SITL up: MAVLink {', '.join(info.links)}", flush=True)
    for name, url in info.video_urls.items():
        print(f"  {name} camera: {url}", flush=True)
    if info.truth_path is not None:
        print(f"  ground truth: {info.truth_path}", flush=True)


async def _main(cfg: SitlConfig) -> None:
    import asyncio

    from sim.sitl.process import run_sitl

    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    await run_sitl(cfg, stop, _announce)


def _sitl(args: argparse.Namespace) -> int:
    import asyncio

    from sim.autopilot import Autopilot, AutopilotConfig, AutopilotConfigError
    from sim.sitl.links import LinkError
    from sim.sitl.mjpeg import StreamError

    cfg = _config(args)
    try:  # a parameter the personality does not have: before anything opens
        Autopilot(cfg.personality, AutopilotConfig(param_overrides=cfg.params))
    except AutopilotConfigError as exc:
        raise UsageError(f"--param: {exc}".replace("param_overrides: ", "")) from None
    if cfg.truth_path is not None and not cfg.truth_path.parent.is_dir():
        raise UsageError(f"folder {cfg.truth_path.parent} for --truth does not exist")
    try:
        asyncio.run(_main(cfg))
    except (LinkError, StreamError) as exc:
        raise UsageError(str(exc)) from None
    print("SITL stopped", file=sys.stderr)
    return 0
