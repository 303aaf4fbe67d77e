"""``helipad run``: the ground-control daemon beside a real drone (or any MAVLink vehicle).

    helipad run --connect udpin:0.0.0.0:14540 --video http://drone.local:8080/forward.mjpg \\
                --video-down http://drone.local:8080/bottom.mjpg [--backend pymavlink|mavsdk]
                [--config FILE] [--start] [--check]

Without ``--start`` the daemon connects, watches and logs, and waits for a command (MQTT
``cmd/takeoff``) before it flies; ``--start`` takes off and flies the mission at once.
``--check`` verifies the config, the policy, the link (an autopilot HEARTBEAT) and each
video source (one frame, its size against the camera's calibration), prints what it found
and exits (0: all good, 1: something is not). A missing or corrupt calibration file
(``--calibration``, config ``video.forward_calibration``) stops ``run`` and ``run --check``
at once with one line and exit status 2. The marker's size (``--pad-size``) is what
``helipad marker --size-m`` printed. SIGINT/SIGTERM in flight perform
``failsafe.on_signal`` (land by default) within ``failsafe.signal_deadline_s`` and close
the logs. Settings: the TOML config
(``helipad config init``), ``HELIPAD_<SECTION>_<KEY>`` environment variables, then flags.
"""

from __future__ import annotations

import argparse
import json
import signal
import sys
from typing import TYPE_CHECKING, Any

from control.signals import Mode
from gcs.commands import help_of
from gcs.commands.config import (
    add_config_argument,
    config_path,
    effective_config,
    flag_overrides,
)
from gcs.errors import UsageError

if TYPE_CHECKING:
    from gcs.config import ServiceConfig
    from gcs.daemon.service import ServiceOptions, StopRequest
    from vision.camera import CameraModel

__all__ = [
    "SERVICE_FLAGS",
    "add_service_flags",
    "install_stop_handlers",
    "preflight",
    "progress",
    "register",
    "vehicle_events_once",
]


def add_service_flags(p: argparse.ArgumentParser, *, mode: bool = True) -> None:
    """Flags ``run`` and ``fly`` share (each overrides its config key); ``mode=False``
    leaves out ``--mode`` (a command that sets it itself)."""
    add_config_argument(p)
    p.add_argument(
        "--backend",
        choices=("pymavlink", "mavsdk"),
        default=None,
        help="vehicle link backend (config link.backend; default pymavlink)",
    )
    if mode:
        p.add_argument(
            "--mode",
            choices=[m.value for m in Mode],
            default=None,
            help="who flies: autonomous (default), assistive or manual",
        )
    p.add_argument(
        "--policy",
        metavar="FILE",
        default=None,
        help="GPFMORL policy file (default: the one shipped with helipad)",
    )
    p.add_argument(
        "--log-dir",
        metavar="DIR",
        default=None,
        help="flight logs go into DIR/<flight>/ (config logging.root; default "
        "~/.local/share/helipad/flights)",
    )
    p.add_argument(
        "--mqtt",
        metavar="URL",
        default=None,
        help="MQTT broker: mqtt://user:password@host:port or mqtts://… (default off)",
    )
    p.add_argument(
        "--vehicle-id",
        metavar="NAME",
        default=None,
        help="MQTT topics live under helipad/NAME/ (config mqtt.vehicle_id)",
    )
    p.add_argument(
        "--mqtt-commands",
        action="store_true",
        default=None,
        help="accept commands over MQTT (config mqtt.accept_commands; default: telemetry only)",
    )
    p.add_argument(
        "--precision-landing",
        action="store_true",
        default=None,
        help="also send LANDING_TARGET from the downward camera, for the "
        "autopilot's own precision landing (config link.precision_landing)",
    )
    add_touchdown_flag(p)
    p.add_argument(
        "--web",
        metavar="[HOST:]PORT",
        default=None,
        help="serve the operator console and its API on HOST:PORT (host 127.0.0.1 unless "
        "given; config web.listen; default off): docs/console.md",
    )
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--quiet", action="store_true", help="no progress lines on stderr")  # fmt: skip


def add_touchdown_flag(p: argparse.ArgumentParser, prefix: str = "") -> None:
    from gcs.config.sections import TOUCHDOWNS

    p.add_argument(
        "--touchdown",
        choices=TOUCHDOWNS,
        default=None,
        help=f"{prefix}the last of the descent: autopilot (its LAND), camera (flown to the "
        "ground under the downward camera) or auto (the camera) (config "
        "autonomy.touchdown; default auto)",
    )


# config key -> the flag (add_service_flags) that overrides it
SERVICE_FLAGS = {
    "link.backend": "--backend",
    "autonomy.mode": "--mode",
    "autonomy.policy": "--policy",
    "logging.root": "--log-dir",
    "mqtt.url": "--mqtt",
    "mqtt.vehicle_id": "--vehicle-id",
    "mqtt.accept_commands": "--mqtt-commands",
    "link.precision_landing": "--precision-landing",
    "autonomy.touchdown": "--touchdown",
    "web.listen": "--web",
}
# and the ones only run has
_RUN_FLAGS = {
    **SERVICE_FLAGS,
    "link.connect": "--connect",
    "video.forward": "--video",
    "video.down": "--video-down",
    "video.forward_calibration": "--calibration",
    "video.down_calibration": "--calibration-down",
    "marker.pad_size_m": "--pad-size",
    "marker.wall_height_m": "--wall-height",
}


def register(sub: Any) -> None:
    p = sub.add_parser(
        "run",
        help=help_of("run"),
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--connect",
        metavar="URL",
        default=None,
        help="autopilot link: udpin:HOST:PORT, udpout:HOST:PORT, tcp:HOST:PORT, "
        "serial:/dev/ttyX:BAUD (config link.connect)",
    )
    p.add_argument(
        "--video",
        metavar="URL",
        default=None,
        help="forward camera: URL, file or device index (config video.forward)",
    )
    p.add_argument(
        "--video-down", metavar="URL", default=None, help="downward camera (config video.down)"
    )
    p.add_argument(
        "--calibration",
        metavar="FILE",
        default=None,
        help="forward camera calibration from helipad calibrate (config video.forward_calibration)",
    )
    p.add_argument(
        "--calibration-down",
        metavar="FILE",
        default=None,
        help="downward camera calibration (config video.down_calibration)",
    )
    p.add_argument(
        "--pad-size",
        metavar="M",
        default=None,
        help="side of the printed pad, m: helipad marker --size-m (config marker.pad_size_m)",
    )
    p.add_argument(
        "--wall-height",
        metavar="M",
        default=None,
        help="height of the landing box walls, m (config marker.wall_height_m)",
    )
    p.add_argument("--start", action="store_true", help="take off and fly the mission at once")
    p.add_argument(
        "--once", action="store_true", help="exit after one flight (default: wait for the next one)"
    )
    p.add_argument("--check", action="store_true",
                   help="verify config, policy, link and video, then exit")  # fmt: skip
    add_service_flags(p)
    p.set_defaults(handler=_run)


def _config(args: argparse.Namespace) -> ServiceConfig:
    from gcs.config import ConfigError
    from gcs.daemon.perception_config import camera_models

    cfg = effective_config(config_path(args.config), flag_overrides(args, _RUN_FLAGS), _RUN_FLAGS)
    try:  # the calibration files are read now: a bad one stops us before anything opens
        camera_models(cfg.video)
    except ConfigError as err:
        raise UsageError(str(err)) from None
    return cfg


def _run(args: argparse.Namespace) -> int:
    import asyncio

    from gcs.daemon.service import ServiceOptions, StoppedBeforeFlight
    from gcs.vehicle import VehicleError

    cfg = _config(args)
    if args.check:
        return asyncio.run(_check(cfg, args.json))
    preflight(cfg)
    vehicle_events_once()
    opts = ServiceOptions(autostart=args.start, on_event=None if args.quiet else progress)
    try:
        return asyncio.run(_flights(cfg, opts, once=args.once, as_json=args.json))
    except VehicleError as err:  # e.g. no autopilot: exit 1 so a supervisor restarts us
        print(f"helipad: vehicle link: {err}", file=sys.stderr)
        return 1
    except StoppedBeforeFlight as err:  # asked to stop: done as asked
        print(f"helipad: {err}", file=sys.stderr)
        return 0


def preflight(cfg: ServiceConfig) -> None:
    """What a flight needs and can be checked before anything starts or is written: the
    policy file and a writable flight log folder (a UsageError names what is wrong)."""
    from gcs.daemon.wiring import load_policy
    from gcs.output import check_output_dir

    check_output_dir(cfg.logging.root, "--log-dir", "flight log folder")
    load_policy(cfg.autonomy.policy)


async def _flights(cfg: ServiceConfig, opts: ServiceOptions, *, once: bool, as_json: bool) -> int:
    """Flight after flight (a new log folder each) until SIGINT/SIGTERM or ``--once``."""
    from gcs.daemon.service import run_service

    stop = install_stop_handlers()
    while True:
        opts.stop = stop
        result = await run_service(cfg, opts)
        summary = {
            "landed": result.landed,
            "final_phase": str(result.final_phase),
            "flight_s": result.flight_s,
            "reached": result.reached,
            "lost": result.lost,
            "failsafes": result.failsafes,
            "autonomy_errors": result.autonomy_errors,
            "detector_errors": result.detector_errors,
            "error": result.error,
            "flight_dir": str(result.flight_dir),
        }
        print(json.dumps(summary) if as_json else _text(summary), flush=True)
        if result.error is not None:  # it never flew (e.g. a camera that gives no frame)
            print(f"helipad: {result.error}", file=sys.stderr, flush=True)
            return 1
        if once or stop.is_set():
            return 0
        opts.autostart = False  # the next flight starts on a command, never by itself


def install_stop_handlers() -> StopRequest:
    """A stop request that SIGINT or SIGTERM makes, naming the signal (call inside the
    running loop)."""
    import asyncio

    from gcs.daemon.service import StopRequest

    stop = StopRequest()
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.request, sig.name)
    return stop


def vehicle_events_once() -> None:
    """The daemon reports every vehicle event itself (``progress`` and its events log), so
    the vehicle link's own warnings about them would say each twice."""
    import logging

    logging.getLogger("gcs.vehicle").setLevel(logging.ERROR)


def progress(kind: str, message: str) -> None:
    print(f"helipad: {kind}: {message}", file=sys.stderr, flush=True)


def _text(summary: dict[str, Any]) -> str:
    return "\n".join(f"{k}: {v}" for k, v in summary.items())


async def _check(cfg: ServiceConfig, as_json: bool) -> int:
    import asyncio

    from control.signals import CameraName
    from gcs.daemon.perception_config import camera_models, describe_perception
    from gcs.daemon.wiring import build_autonomy, vehicle_config
    from gcs.output import check_output_dir
    from gcs.vehicle import VehicleError, open_vehicle
    from gcs.video import open_frame_source

    results: dict[str, str] = {"config": "ok", **describe_perception(cfg)}
    models = camera_models(cfg.video)
    try:
        build_autonomy(cfg)
        results["policy"] = "ok"
    except UsageError as err:
        results["policy"] = f"FAIL: {err}"
    try:
        check_output_dir(cfg.logging.root, "--log-dir", "flight log folder")
        results["logs"] = f"ok: {cfg.logging.root}"
    except UsageError as err:
        results["logs"] = f"FAIL: {err}"
    try:
        async with open_vehicle(vehicle_config(cfg)) as vehicle:
            info = await vehicle.wait_connected(10.0)
            results["link"] = f"ok: {info.autopilot} system {info.system_id}"
    except (VehicleError, OSError) as err:
        results["link"] = f"FAIL: {err}"
    for camera, spec in (
        (CameraName.FORWARD, cfg.video.forward),
        (CameraName.DOWN, cfg.video.down),
    ):
        if not spec:
            continue
        try:
            async with open_frame_source(spec, camera, reconnect=False) as source:
                async with asyncio.timeout(cfg.video.open_timeout_s + 2.0):
                    frame = await source.next_frame()
            h, w = frame.image.shape[:2]
            results[f"video.{camera}"] = _frame_size_verdict(models[camera], w, h)
        except Exception as err:
            results[f"video.{camera}"] = f"FAIL: {err or type(err).__name__}"
    good = all(not v.startswith("FAIL") for v in results.values())
    print(json.dumps({"ok": good, **results}) if as_json else _text(results))
    return 0 if good else 1


def _frame_size_verdict(model: CameraModel, width_px: int, height_px: int) -> str:
    """A stream whose frames the camera model cannot be rescaled to gives no pose."""
    try:
        model.scaled_to(width_px, height_px)
    except ValueError as err:
        return f"FAIL: {width_px}x{height_px}: {err}"
    return f"ok: {width_px}x{height_px}"
