"""``helipad evaluate --autopilot arducopter|px4-sih``: the seeded landings flown against
real firmware, one after another, each as ``helipad fly --autopilot …`` flies it.

Each seed is one flight of :func:`gcs.commands.fly.fly_one`: the firmware SITL as its own
process, the scene process rendering both cameras from the firmware's simulated state and
serving them as MJPEG, and the daemon flying the firmware over its real MAVLink link with
the detector on every frame. The measures are ``helipad evaluate``'s where the flight log
and the scene's truth give them (the deviation entries from the decision log, the
touchdown from the scene); a flight that fails (the firmware does not boot, the link does
not come up) is a failed flight with its error, and the next seed flies.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import json
import math
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gcs.commands.autopilot import AUTOPILOT_SPEED, find_autopilot_firmware, refuse_px4_gusts
from gcs.errors import UsageError
from sim.sitl.firmware_wind import WIND_UPDATE_S

if TYPE_CHECKING:
    from gcs.config import ServiceConfig
    from gcs.daemon.service import StopRequest
    from gcs.firmware import Firmware
    from gcs.simflight.fly import FlyOptions, FlySummary
    from sim.closedloop.metrics import Transitions

__all__ = ["FirmwareFlight", "evaluate_firmware", "firmware_summary"]

_MAX_FLIGHT_S = 180.0  # helipad fly's default
_TIME_LIMIT = "flight time limit"  # the daemon's event when --max-flight runs out


@dataclass(frozen=True)
class FirmwareFlight:
    """One seed flown against firmware: what ``evaluate_summary`` and ``write_plots`` read
    (positions in metres from the pad centre), and the flight's own summary."""

    seed: int
    outcome: str
    landed: bool
    on_pad: bool
    touchdown_error_m: float  # nan: no touchdown seen
    time_to_land_s: float  # nan: not landed
    geofence_breach: bool  # the daemon's geofence failsafe fired
    transitions: Transitions
    wall_s: float
    final_phase: str = ""
    phase_s: tuple[tuple[str, float], ...] = ()
    track_north_m: tuple[float, ...] = ()
    track_east_m: tuple[float, ...] = ()
    touchdown_north_m: float = math.nan
    touchdown_east_m: float = math.nan
    time_limit: bool = False  # --max-flight ran out and the daemon landed where it was
    error: str | None = None
    flown: dict[str, Any] = field(default_factory=dict)  # FlySummary.as_dict(); {}: no flight


def evaluate_firmware(args: argparse.Namespace) -> int:
    """The ``--autopilot`` branch of ``helipad evaluate``."""
    from gcs.commands.autonomy_evaluate import print_summary, resolve_policy, write_plots
    from gcs.commands.config import config_path, effective_config
    from gcs.commands.progress import progress_bar
    from gcs.commands.report import write_report
    from gcs.commands.run import preflight
    from gcs.daemon.wiring import camera_touchdown
    from gcs.output import check_output_dir, staged_output

    firmware = find_autopilot_firmware(args.autopilot, args.firmware)
    if args.no_policy:
        raise UsageError("--no-policy is for the closed-loop simulator: the daemon flies a policy")
    if args.workers is not None:
        raise UsageError(
            "--workers is for the closed-loop simulator: firmware flights fly one after another"
        )
    refuse_px4_gusts(args.autopilot, args.gusts)
    policy = resolve_policy(args.policy)
    out = check_output_dir(Path(args.out)) if args.out else None
    seeds = args.only if args.only else list(range(args.seeds))
    speed = args.speed if args.speed is not None else AUTOPILOT_SPEED[args.autopilot]
    max_flight = args.max_flight if args.max_flight is not None else _MAX_FLIGHT_S
    with contextlib.ExitStack() as stack:
        if out is not None:
            work = stack.enter_context(staged_output(out))
        else:
            work = Path(stack.enter_context(tempfile.TemporaryDirectory(prefix="helipad-eval-")))
        logs = work / "flights"
        flags = {"link.backend": "--backend", "autonomy.policy": "--policy",
                 "link.precision_landing": "--precision-landing",
                 "autonomy.touchdown": "--touchdown"}  # fmt: skip
        overrides = {"link.backend": args.backend, "autonomy.policy": policy,
                     "link.precision_landing": args.precision_landing,
                     "autonomy.touchdown": args.touchdown}  # fmt: skip
        cfg = effective_config(config_path(None), overrides | {"logging.root": str(logs)}, flags)
        preflight(cfg)
        start = time.perf_counter()
        with progress_bar(len(seeds), "flights", quiet=args.json) as bar:

            def done(f: FirmwareFlight) -> None:
                bar(status=f"seed {f.seed}: {f.outcome.replace('_', ' ')}")

            options = [_options(args, firmware, seed, speed, max_flight) for seed in seeds]
            flights, stopped_by = asyncio.run(
                _fly_all(cfg, firmware, args.autopilot, options, done)
            )
        wall = time.perf_counter() - start
        summary: dict[str, Any] = firmware_summary(flights, wall, options[0]) | {
            "autopilot": args.autopilot,
            "firmware": str(firmware.binary),
            "backend": cfg.link.backend,
            "precision_landing": cfg.link.precision_landing,
            "touchdown": "camera" if camera_touchdown(cfg) else "autopilot",
            "speed": speed,
            "max_flight_s": max_flight,
            "policy": policy,
            "stopped_by": stopped_by,
        }
        if out is not None:
            for record in summary["per_seed"]:  # where the flights will be, not the stage
                if record.get("flight_dir"):
                    write_report(Path(record["flight_dir"]))  # as helipad fly writes it
                    record["flight_dir"] = str(out / Path(record["flight_dir"]).relative_to(work))
            write_plots(flights, work)
            (work / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
            summary["out"] = str(out)
        else:
            for record in summary["per_seed"]:  # removed with the temporary folder
                record.pop("flight_dir", None)
    if args.json:
        print(json.dumps(summary, indent=1))
    else:
        print_summary(summary)
    return 0 if stopped_by is None else 1


def _options(
    args: argparse.Namespace, firmware: Firmware, seed: int, speed: float, max_flight: float
) -> FlyOptions:
    from gcs.simflight.fly import FlyOptions

    return FlyOptions(
        personality=firmware.kind,
        seed=seed,
        speed=speed,
        wind_m_s=args.wind,
        gusts_m_s=args.gusts,
        max_flight_s=max_flight,
    )


async def _fly_all(
    cfg: ServiceConfig,
    firmware: Firmware,
    autopilot: str,
    options: list[FlyOptions],
    done: Callable[[FirmwareFlight], None],
) -> tuple[list[FirmwareFlight], str | None]:
    """Every seed's flight, one after another, until all have flown or a stop request
    (SIGINT, SIGTERM: the flight in the air ends safely and no other starts)."""
    from gcs.commands.fly import fly_one
    from gcs.commands.run import install_stop_handlers, vehicle_events_once

    vehicle_events_once()
    stop = install_stop_handlers()
    flights: list[FirmwareFlight] = []
    for opts in options:
        if stop.is_set():
            break
        started = time.perf_counter()
        try:
            flown = await fly_one(cfg, opts, quiet=True, simulated_pilot=False,
                                  firmware=firmware, autopilot=autopilot, stop=stop)  # fmt: skip
        except Exception as exc:  # the firmware did not boot, no link…: a failed flight
            said = str(exc) if isinstance(exc, UsageError) else f"{type(exc).__name__}: {exc}"
            flight = _failed(opts.seed, said, time.perf_counter() - started)
        else:
            flight = flight_of(flown, time.perf_counter() - started)
        flights.append(flight)
        done(flight)
    return flights, _stopped(stop)


def _stopped(stop: StopRequest) -> str | None:
    return stop.by if stop.is_set() else None


def _failed(seed: int, error: str, wall_s: float) -> FirmwareFlight:
    from sim.closedloop.metrics import Transitions

    nan = math.nan
    return FirmwareFlight(
        seed=seed, outcome="error", landed=False, on_pad=False, touchdown_error_m=nan,
        time_to_land_s=nan, geofence_breach=False, transitions=Transitions((), ()),
        wall_s=wall_s, error=error,
    )  # fmt: skip


def flight_of(s: FlySummary, wall_s: float) -> FirmwareFlight:
    """A flown flight measured: its summary, its flight log (deviation entries, phases,
    the time-limit event) and the scene's truth beside it (track and touchdown)."""
    from gcs.flightlog.analysis import deviation_entries, phase_spans
    from gcs.flightlog.reader import read_flight
    from sim.closedloop.metrics import Transitions
    from sim.closedloop.scenario import ScenarioConfig

    folder = read_flight(Path(s.flight_dir))
    log, ticks = deviation_entries(folder.decisions)
    phases: dict[str, float] = {}
    for span in phase_spans(folder.decisions):
        phases[span.phase] = phases.get(span.phase, 0.0) + span.end_s - span.start_s
    pad_n, pad_e = ScenarioConfig().pad_center_ne_m
    track_n: list[float] = []
    track_e: list[float] = []
    touchdown = (math.nan, math.nan)
    with contextlib.suppress(OSError):
        for line in (Path(s.flight_dir) / "scene-truth.jsonl").read_text().splitlines():
            record = json.loads(line)
            if record.get("kind") == "pose":
                track_n.append(record["pos_ned_m"][0] - pad_n)
                track_e.append(record["pos_ned_m"][1] - pad_e)
            elif record.get("kind") == "touchdown":
                touchdown = (record["point_ned_m"][0] - pad_n, record["point_ned_m"][1] - pad_e)
    time_limit = any(
        e.get("kind") == "flight" and str(e.get("message", "")).startswith(_TIME_LIMIT)
        for e in folder.events
    )
    geofence = "geofence" in s.failsafes
    if s.stopped_by is not None:
        outcome = "stopped"
    elif s.landed:
        outcome = "landed_on_pad" if s.landed_on_pad else "landed_off_pad"
    elif s.error:
        outcome = "error"
    elif geofence:
        outcome = "geofence"
    else:
        outcome = "timeout" if time_limit else "not_landed"
    error = math.nan if s.touchdown_error_m is None else s.touchdown_error_m
    return FirmwareFlight(
        seed=s.seed,
        outcome=outcome,
        landed=s.landed,
        on_pad=s.landed_on_pad,
        touchdown_error_m=error if s.landed else math.nan,
        time_to_land_s=s.flight_s if s.landed else math.nan,
        geofence_breach=geofence,
        transitions=Transitions(tuple(int(z) for z in log.zones), tuple(ticks)),
        wall_s=wall_s,
        final_phase=s.final_phase,
        phase_s=tuple((k, round(v, 1)) for k, v in phases.items()),
        track_north_m=tuple(track_n),
        track_east_m=tuple(track_e),
        touchdown_north_m=touchdown[0],
        touchdown_east_m=touchdown[1],
        time_limit=time_limit,
        error=s.error,
        flown=s.as_dict(),
    )


def _per_seed(f: FirmwareFlight) -> dict[str, Any]:
    s = f.flown
    keys = ("touchdown_error_m", "touchdown_surface", "flight_s", "lost",
            "reached", "flat_ridges", "failsafes", "autonomy_errors", "detector_errors",
            "wind", "scene", "flight_dir")  # fmt: skip
    return {
        "seed": f.seed,
        "outcome": f.outcome,
        "landed": f.landed,
        **{k: s.get(k) for k in keys},
        "landed_on_pad": f.on_pad,
        "final_phase": f.final_phase or None,
        "time_limit": f.time_limit,
        "error": f.error,
        "wall_s": round(f.wall_s, 1),
    }


def firmware_summary(
    flights: list[FirmwareFlight], wall_s: float, opts: FlyOptions
) -> dict[str, Any]:
    """``helipad evaluate``'s summary keys where a firmware flight gives them; those that
    need the simulator's own truth (false detections, the latencies it adds) are None."""
    from gcs.simflight.fly import flight_scenario
    from sim.closedloop.metrics import evaluate_summary, outcome_counts

    summary = evaluate_summary(flights)
    simulated = sum(float(f.flown.get("flight_s", 0.0)) for f in flights)
    scenario = flight_scenario(opts)
    px4 = opts.personality == "px4"
    summary |= outcome_counts(flights) | {
        "not_on_pad": [
            {
                "seed": f.seed,
                "outcome": f.outcome,
                "touchdown_error_m": f.flown.get("touchdown_error_m"),
                "touchdown_surface": f.flown.get("touchdown_surface"),
                "final_phase": f.final_phase or None,
                "phase_s": dict(f.phase_s),
                "time_limit": f.time_limit,
                "error": f.error,
            }
            for f in flights
            if not f.on_pad
        ],
        "errors": sum(f.outcome == "error" for f in flights),
        "simulated_s": round(simulated, 1),
        "wall_s": round(wall_s, 1),
        "workers": 1,
        "real_time_factor_per_process": round(simulated / wall_s, 2) if wall_s else None,
        "autonomy_step_ms_median": None,
        "wind": f"PX4 SIH_WIND_N/E: {scenario.wind_speed_m_s:g} m/s steady from each seed's "
        "direction, no gusts (SIH has none)"
        if px4
        else f"ArduCopter SIM_WIND_SPD/DIR: {scenario.wind_speed_m_s:g} m/s steady from each "
        f"seed's direction, gusts {scenario.gust_sigma_m_s:g} m/s (the scenario's, set every "
        f"{WIND_UPDATE_S:g} s of the firmware's clock)",
        "wind_m_s": {
            "steady": scenario.wind_speed_m_s,
            "gusts": 0.0 if px4 else scenario.gust_sigma_m_s,
        },
        "perception": "rendered",
        "frame_latency_s": None,  # the real streams' own, not a simulated one
        "link_latency_s": None,
        "frames_searched": None,
        "false_detections": None,  # needs the truth of which fiducials are in view
        "false_detection_rate": None,
        "autonomy_errors": sum(int(f.flown.get("autonomy_errors", 0)) for f in flights),
        "detector_errors": sum(int(f.flown.get("detector_errors", 0)) for f in flights),
        "per_seed": [_per_seed(f) for f in flights],
    }
    return summary
