"""``helipad fly``: a full SITL flight, the README's main job.

With no arguments it starts the bundled SITL (PX4 personality) as a separate process with
the default scenario of seed 0 (start 3–8 m from the landing box, ~1 m/s wind with gusts,
camera realism on), runs the daemon against it over real MAVLink/UDP and the real MJPEG
video streams, takes off, finds the pad, lands on it, writes the flight log and its report,
and prints a summary. Exit status 0 only for a landing on the pad (1 otherwise, 2 for bad
input). ``--json`` prints the summary as JSON (``landed_on_pad``, ``touchdown_error_m``,
``flight_s``, ``lost``, ``reached``, ``flight_dir``, ``report_dir``, ``backend``,
``autopilot``, ``wind``, …). The flight log goes where ``helipad run`` writes its flights: a
folder per flight under the config's ``[logging] root`` (default
``~/.local/share/helipad/flights``; ``--log-dir DIR``); ``helipad report`` with no folder
reports the newest. A flight that cannot start writes nothing.

``--autopilot arducopter`` or ``--autopilot px4-sih`` flies real firmware instead (from
``--firmware``, default ``$HELIPAD_FIRMWARE``, else ``../shared/firmware`` beside the
checkout): the firmware SITL as its own process, the scene process rendering both cameras
from its simulated state, and the same daemon.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gcs.commands import help_of
from gcs.commands.args import add_wind_flags, seed
from gcs.commands.autopilot import (
    AUTOPILOTS,
    add_firmware_flag,
    add_max_flight_flag,
    find_autopilot_firmware,
    positive_number,
    refuse_px4_gusts,
)
from gcs.commands.config import config_path, effective_config, flag_overrides
from gcs.commands.run import (
    SERVICE_FLAGS,
    add_service_flags,
    install_stop_handlers,
    preflight,
    progress,
    vehicle_events_once,
)
from gcs.errors import UsageError

if TYPE_CHECKING:
    from gcs.config import ServiceConfig
    from gcs.daemon.service import StopRequest
    from gcs.firmware import Firmware
    from gcs.simflight.fly import FlyOptions, FlySummary

__all__ = ["fly_one", "register", "register_teleop"]


def _non_negative(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(value) and value >= 0):
        raise argparse.ArgumentTypeError(f"must be a number >= 0, got {text}")
    return value


def register(sub: Any) -> None:
    p = sub.add_parser(
        "fly",
        help=help_of("fly"),
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    _flags(p)
    p.set_defaults(handler=_run)


def register_teleop(sub: Any) -> None:
    p = sub.add_parser(
        "teleop",
        help=help_of("teleop"),
        description="``helipad teleop``: ``helipad fly --mode assistive --pilot joystick``. "
        "The autonomy takes off and searches; a stick deflection above the override "
        "threshold hands you the vehicle at once, and the potential field keeps the pad in "
        "view while you fly. Let go for 0.5 s and it hovers; the resume button hands back.",
    )
    _flags(p, teleop=True)  # no --pilot and --mode: teleop is joystick and assistive
    p.set_defaults(handler=_run, pilot="joystick", mode="assistive")


def _flags(p: argparse.ArgumentParser, *, teleop: bool = False) -> None:
    p.add_argument(
        "--autopilot",
        choices=("bundled", *AUTOPILOTS),
        default="bundled",
        help="bundled: the bundled SITL (its --personality); arducopter, px4-sih: the real "
        "firmware SITL from --firmware, its cameras rendered from its simulated state",
    )
    add_firmware_flag(p)
    p.add_argument(
        "--personality",
        choices=("px4", "ardupilot"),
        default="px4",
        help="the SITL's autopilot (default px4)",
    )
    p.add_argument("--seed", type=seed, default=0, help="scenario seed: start, wind, noise")
    p.add_argument(
        "--speed",
        type=positive_number,
        default=1.0,
        help="simulated seconds per wall second (default 1)",
    )
    add_wind_flags(p)
    p.add_argument("--calm", action="store_true", help="no wind and no gusts")
    p.add_argument(
        "--no-realism",
        action="store_true",
        help="clean camera images (default: noise, blur, light changes)",
    )
    add_max_flight_flag(p)
    p.add_argument(
        "--sitl-arg",
        action="append",
        default=[],
        metavar="ARG",
        help="extra flag for `helipad sitl` (repeatable), e.g. --sitl-arg=--lane=…",
    )
    if not teleop:
        p.add_argument(
            "--pilot",
            choices=("none", "simulated", "joystick"),
            default="none",
            help="pilot input besides MANUAL_CONTROL/MQTT: the simulated pilot of the "
            "closed-loop harness, or a local joystick (default none)",
        )
    p.add_argument(
        "--joystick",
        type=int,
        default=0,
        metavar="INDEX",
        help="which joystick (config pilot.joystick_index; default 0)"
        + ("" if teleop else ", with --pilot joystick"),
    )
    add_service_flags(p, mode=not teleop)


def _options(args: argparse.Namespace) -> FlyOptions:
    from gcs.simflight.fly import FlyOptions

    return FlyOptions(
        personality=args.personality,
        seed=args.seed,
        speed=args.speed,
        wind_m_s=0.0 if args.calm else args.wind,
        gusts_m_s=0.0 if args.calm else args.gusts,
        realism=not args.no_realism,
        max_flight_s=args.max_flight,
        sitl_args=tuple(args.sitl_arg),
    )


def _config(args: argparse.Namespace) -> ServiceConfig:
    flags = {**SERVICE_FLAGS, "pilot.joystick_index": "--joystick"}
    overrides = flag_overrides(args, flags)
    if args.pilot == "joystick":
        overrides["pilot.joystick"] = True
    else:
        overrides["pilot.joystick_index"] = None  # used with --pilot joystick only
    if args.pilot != "none" and args.mode == "assistive":
        # Assistive from the ground would freeze the mission in its take-off phase (the
        # phases advance only under the autonomy's authority) and nobody would search:
        # the autonomy takes off and searches, the pilot's first deflection takes over,
        # and the arbiter makes that assistive.
        overrides["autonomy.mode"] = "autonomous"
    return effective_config(config_path(args.config), overrides, flags)


def _firmware(args: argparse.Namespace) -> Firmware | None:
    """The firmware ``--autopilot`` names (None: bundled); a missing one is a UsageError."""
    if args.autopilot == "bundled":
        if args.firmware is not None:
            raise UsageError("--firmware needs --autopilot arducopter or px4-sih")
        return None
    if args.sitl_arg:
        raise UsageError("--sitl-arg is for the bundled SITL (--autopilot bundled)")
    refuse_px4_gusts(args.autopilot, 0.0 if args.calm else args.gusts)
    return find_autopilot_firmware(args.autopilot, args.firmware)


def _run(args: argparse.Namespace) -> int:
    import asyncio

    from gcs.commands.report import write_report
    from gcs.daemon.service import StoppedBeforeFlight

    firmware = _firmware(args)
    cfg = _config(args)
    opts = _options(args)
    preflight(cfg)
    try:
        summary = asyncio.run(
            fly_one(cfg, opts, quiet=args.quiet, simulated_pilot=args.pilot == "simulated",
                    firmware=firmware, autopilot=args.autopilot)
        )  # fmt: skip
    except StoppedBeforeFlight as err:  # nothing flew: no flight to report
        print(f"helipad: {err}", file=sys.stderr)
        return 1
    report = write_report(Path(summary.flight_dir))
    summary.report_dir = str(report.out_dir)
    if args.json:  # the link backend too: the summary says what flew
        print(json.dumps({**summary.as_dict(), "backend": cfg.link.backend}))
    else:
        print(_text(summary, cfg.link.backend))
    return 0 if summary.landed_on_pad else 1


async def fly_one(
    cfg: ServiceConfig,
    opts: FlyOptions,
    *,
    quiet: bool,
    simulated_pilot: bool,
    firmware: Firmware | None = None,
    autopilot: str = "bundled",
    stop: StopRequest | None = None,
) -> FlySummary:
    """One flight as ``helipad fly`` flies it (the bundled SITL, or ``firmware``); ``stop``
    (None: SIGINT and SIGTERM, handlers installed now) ends it safely when set."""
    from gcs.daemon.service import ServiceOptions
    from gcs.simflight.firmware import fly_firmware
    from gcs.simflight.fly import fly
    from gcs.simflight.pilot import SimulatedPilotSource

    vehicle_events_once()
    service = ServiceOptions(
        stop=install_stop_handlers() if stop is None else stop,
        on_event=None if quiet else _progress(opts.personality if firmware is None else None),
        seed=opts.seed,
    )
    if simulated_pilot:
        pilot = SimulatedPilotSource(seed=opts.seed)
        service.pilot_sources = (pilot,)
        service.on_sight = pilot.observe
    with tempfile.TemporaryDirectory(prefix="helipad-fly-") as work:
        if firmware is None:
            summary, _result = await fly(cfg, opts, replace(service), Path(work))
        else:
            summary, _result = await fly_firmware(
                cfg, opts, replace(service), Path(work), firmware, autopilot
            )
    return summary


_SAYS = "autopilot says: "


def _progress(personality: str | None) -> Callable[[str, str], None]:
    """Progress lines; with the bundled SITL (``personality``) its words are said to be its
    own: it imitates the firmware's messages (e.g. "Switching to Offboard not available"
    while setpoints have not streamed long enough), it is not the firmware."""
    if personality is None:
        return progress
    speaker = (
        f"the bundled SITL (imitating {'PX4' if personality == 'px4' else 'ArduPilot'}) says: "
    )

    def show(kind: str, message: str) -> None:
        progress(
            kind, speaker + message.removeprefix(_SAYS) if message.startswith(_SAYS) else message
        )

    return show


def _flown(s: FlySummary) -> str:
    if s.autopilot == "bundled":
        return f"bundled SITL, {s.personality}"
    return f"{s.autopilot} firmware {s.firmware}"


def _text(s: FlySummary, backend: str) -> str:
    verdict = (
        "landed on the pad"
        if s.landed_on_pad
        else ("landed OFF the pad" if s.landed else "did not land")
    )
    if s.stopped_by is not None:
        verdict = f"stopped by {s.stopped_by}, " + (
            verdict if s.landed else "still in the air at the end"
        )
    error = "n/a" if s.touchdown_error_m is None else f"{s.touchdown_error_m:.3f} m"
    return "\n".join([
        f"helipad fly: {verdict} ({_flown(s)}, {backend} link, seed {s.seed})",
        f"  wind:            {s.wind}",
        f"  touchdown error: {error} from the pad centre ({s.touchdown_surface or 'no touchdown'})",
        f"  flight time:     {s.flight_s:.1f} s (simulated)",
        f"  deviation:       reached the goal cell {s.reached} times, lost {s.lost} times, "
        f"{s.flat_ridges} flat ridges",
        f"  failsafes:       {', '.join(s.failsafes) or 'none'}",
        f"  taken over:      {s.taken_over or 'no'}",
        f"  errors:          autonomy {s.autonomy_errors}, detector {s.detector_errors}"
        + (f"; {s.error}" if s.error else ""),
        f"  flight log:      {s.flight_dir}",
        f"  report:          {s.report_dir}",
    ])  # fmt: skip
