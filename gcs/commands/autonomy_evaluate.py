"""``helipad evaluate``: seeded landing flights of the default scenario, measured.

Each flight (seed 0..N-1 of the default scenario: start on the floor 3-8 m from the box,
1 m/s wind plus 0.4 m/s gusts, camera noise, blur and light changes) flies the real
renderer, the one perception path the daemon flies with (``gcs.perception``: the detector
on every frame) and ``control.autonomy.Autonomy`` with the policy (the shipped default
unless ``--policy``), from take-off to landing, in simulated time, each frame reaching the
autonomy 60-120 ms after its exposure and each setpoint the autopilot 20 ms later.
Flights run in ``--workers`` processes. Reports the landed-on-pad fraction, the touchdown
error (median, p95), the time to land, times lost, the share of image-grid transitions per
zone, flat ridges, geofence breaches and false detections (a find while no fiducial is in
view, or more than a pad width from the true centre); ``--out`` gets ``summary.json``, a
deviation graph per flight (``deviation/seed_NNNN.png``) and the trajectories over the pad
(``trajectories.png``: one colour per seed, its start, touchdown and outcome in the legend).

``--autopilot arducopter`` or ``--autopilot px4-sih`` flies real firmware instead (from
``--firmware``, as ``helipad fly`` finds it): each seed is one ``helipad fly --autopilot``
flight, one after another, the firmware SITL at ``--speed`` (default 1.5), the scene
process rendering both cameras from its simulated state as MJPEG and the daemon flying
it over real MAVLink (``--backend``) with the detector on every frame. The summary has the
same keys where they apply (the deviation entries from each flight's decision log, the
touchdown from the scene's truth) plus ``autopilot``, ``firmware``, ``backend``,
``speed``, ``wind`` (ArduCopter: its ``SIM_WIND_*`` from the scenario; PX4 SIH: calm) and
``per_seed``; false detections and the simulated latencies need the simulator's truth and
are null. A flight that fails (the firmware does not boot, no link) counts as failed, its
error in its record, and the next seed flies. The flight logs go into a temporary folder,
or under ``--out``'s ``flights/``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gcs.commands import help_of
from gcs.commands.args import add_wind_flags, positive_int
from gcs.commands.autopilot import (
    AUTOPILOTS,
    add_firmware_flag,
    add_max_flight_flag,
    positive_number,
)
from gcs.errors import UsageError
from gcs.output import check_output_dir, staged_output

if TYPE_CHECKING:
    from collections.abc import Sequence

    from gcs.commands.evaluate_firmware import FirmwareFlight
    from sim.closedloop.flights import FlightRecord

__all__ = ["print_summary", "register", "resolve_policy", "summarise", "wind_of", "write_plots"]


def register(sub: Any) -> None:
    p = sub.add_parser(
        "evaluate",
        help=help_of("evaluate"),
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_common(p, seeds_default=20)
    p.add_argument("--only", type=_seed_list, help="fly just these seeds (comma-separated)")
    p.add_argument(
        "--no-policy",
        action="store_true",
        help="fly without the GPFMORL policy (the centring law everywhere)",
    )
    p.add_argument(
        "--autopilot",
        choices=tuple(AUTOPILOTS),
        default=None,
        help="fly real firmware instead of the closed-loop simulator: the arducopter or "
        "px4-sih SITL from --firmware, each seed one helipad fly flight, one after another",
    )
    add_firmware_flag(p)
    p.add_argument(
        "--backend",
        choices=("pymavlink", "mavsdk"),
        default=None,
        help="with --autopilot: the daemon's vehicle link backend (config link.backend; "
        "default pymavlink)",
    )
    p.add_argument(
        "--speed",
        type=positive_number,
        default=None,
        metavar="K",
        help="with --autopilot: simulated seconds per wall second (default 1.5)",
    )
    add_max_flight_flag(p, "with --autopilot: ")
    p.add_argument(
        "--precision-landing",
        action="store_true",
        default=None,
        help="with --autopilot: the firmware's own precision landing on the daemon's "
        "LANDING_TARGET flies the last of the descent (config link.precision_landing)",
    )
    from gcs.commands.run import add_touchdown_flag

    add_touchdown_flag(p)
    # None: not given (2 processes for the closed loop; firmware flights refuse it)
    p.set_defaults(handler=_evaluate, workers=None, max_flight=None)


def add_common(p: argparse.ArgumentParser, seeds_default: int) -> None:
    p.add_argument("--policy", help="policy file (default: the shipped default policy)")
    p.add_argument("--seeds", type=positive_int, default=seeds_default, help="flights 0..N-1")
    add_wind_flags(p, "the default scenario's")
    p.add_argument("--workers", type=positive_int, default=2, help="processes (default 2)")
    p.add_argument("--json", action="store_true", help="print the summary as JSON")
    p.add_argument("--out", help="folder for summary.json and the plots")


def _seed_list(text: str) -> list[int]:
    try:
        seeds = [int(x) for x in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be seeds like 4,5,8, got {text!r}") from None
    if any(x < 0 for x in seeds):
        raise argparse.ArgumentTypeError(f"seeds must be >= 0, got {text!r}")
    return seeds


def wind_of(args: argparse.Namespace) -> tuple[float, float] | None:
    """``--wind`` and ``--gusts`` as (steady m/s, gust sigma m/s); None: the scenario's."""
    from sim.closedloop.scenario import DEFAULT_SCENARIO

    if args.wind is None and args.gusts is None:
        return None
    speed = DEFAULT_SCENARIO.wind_speed_m_s if args.wind is None else args.wind
    gusts = DEFAULT_SCENARIO.gust_sigma_m_s if args.gusts is None else args.gusts
    return speed, gusts


def resolve_policy(text: str | None) -> str:
    """The policy file to fly (checked now, so a bad file fails before any flight)."""
    from control.drone_policy import DronePolicy
    from control.policies import default_policy_path
    from control.policy_file import PolicyFileError

    path = Path(text).expanduser() if text else default_policy_path()
    try:
        policy, _ = DronePolicy.load(path)
    except PolicyFileError as exc:
        raise UsageError(f"policy {exc}") from exc
    if policy.config.grid.n not in (5, 10):
        raise UsageError(f"policy {path} has a {policy.config.grid.n}x grid; need 5 or 10")
    return str(path)


def perception_summary(records: list[FlightRecord]) -> dict[str, Any]:
    """How the flights saw, as they were flown: the perception, its latencies (one value
    when every flight had the same) and its false finds."""
    frames = sum(r.detector_runs for r in records)
    false = sum(r.false_detections for r in records)

    def one(values: set[Any]) -> Any:
        return next(iter(values)) if len(values) == 1 else sorted(values)

    return {
        "perception": one({r.perception for r in records}),
        "frame_latency_s": list(one({r.frame_latency_s for r in records})),
        "link_latency_s": one({r.link_latency_s for r in records}),
        "frames_searched": frames,
        "false_detections": false,
        "false_detection_rate": round(false / frames, 6) if frames else 0.0,
        "autonomy_errors": 0,  # the closed loop runs strict: an error ends the command
    }


def summarise(records: list[FlightRecord], wall_s: float, workers: int) -> dict[str, Any]:
    import numpy as np

    from sim.closedloop.metrics import evaluate_summary, outcome_counts

    summary = evaluate_summary(records)
    simulated = sum(r.duration_s for r in records)
    flight_wall = sum(r.wall_s for r in records)
    summary |= outcome_counts(records) | {
        "not_on_pad": [
            {
                "seed": r.seed,
                "outcome": r.outcome,
                "final_phase": r.final_phase,
                "phase_s": dict(r.phase_s),
            }
            for r in records
            if not r.on_pad
        ],
        "simulated_s": round(simulated, 1),
        "wall_s": round(wall_s, 1),
        "workers": workers,
        "real_time_factor_per_process": round(simulated / flight_wall, 1) if flight_wall else None,
        "autonomy_step_ms_median": float(np.median([r.step_ms_median for r in records])),
        **perception_summary(records),
    }
    return summary


def _evaluate(args: argparse.Namespace) -> int:
    if args.autopilot is not None:
        from gcs.commands.evaluate_firmware import evaluate_firmware

        return evaluate_firmware(args)
    given = {"--firmware": args.firmware, "--backend": args.backend, "--speed": args.speed,
             "--max-flight": args.max_flight,
             "--precision-landing": args.precision_landing}  # fmt: skip
    for flag, value in given.items():
        if value is not None:
            raise UsageError(f"{flag} needs --autopilot arducopter or px4-sih")
    return _evaluate_closed_loop(args, 2 if args.workers is None else args.workers)


def _evaluate_closed_loop(args: argparse.Namespace, workers: int) -> int:
    from gcs.commands.progress import progress_bar
    from sim.closedloop.flights import fly_many, landing_flight

    if args.no_policy and args.policy:
        raise UsageError("give --policy FILE or --no-policy, not both")
    policy = None if args.no_policy else resolve_policy(args.policy)
    out = check_output_dir(Path(args.out)) if args.out else None
    seeds = args.only if args.only else list(range(args.seeds))
    touchdown = closed_loop_touchdown(args.touchdown)
    jobs = [(seed, policy, wind_of(args), 5, touchdown) for seed in seeds]
    start = time.perf_counter()
    with progress_bar(len(jobs), "flights", quiet=args.json) as bar:
        records = fly_many(
            landing_flight,
            jobs,
            workers,
            lambda r: bar(status=f"seed {r.seed}: {r.outcome.replace('_', ' ')}"),
        )
    wall = time.perf_counter() - start
    summary = summarise(records, wall, workers) | {
        "policy": policy,
        "touchdown": "camera" if touchdown else "autopilot",
    }
    if out is not None:
        with staged_output(out) as stage:
            write_plots(records, stage)
            (stage / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
        summary["out"] = str(out)
    if args.json:
        print(json.dumps(summary, indent=1))
    else:
        print_summary(summary)
    return 0


def closed_loop_touchdown(flag: str | None) -> bool:
    """``autonomy.touchdown`` of the effective config (``--touchdown`` over it) for the
    closed loop (``auto``: the camera's, as the daemon flies it)."""
    from gcs.commands.config import config_path, effective_config
    from gcs.daemon.wiring import camera_touchdown

    flags = {"autonomy.touchdown": "--touchdown"}
    cfg = effective_config(config_path(None), {"autonomy.touchdown": flag}, flags)
    return camera_touchdown(cfg)


def write_plots(records: Sequence[FlightRecord | FirmwareFlight], folder: Path) -> None:
    from gcs.plots import distance_text
    from gcs.plots.autonomy import Track, plot_deviation_graph, plot_trajectories
    from sim.closedloop.scenario import DEFAULT_SCENARIO

    (folder / "deviation").mkdir()
    for r in records:
        t = r.transitions
        plot_deviation_graph(
            {f"seed {r.seed}": t.zones},
            folder / "deviation" / f"seed_{r.seed:04d}.png",
            f"seed {r.seed}: {r.outcome.replace('_', ' ')}, reached {t.reached}, lost {t.lost}",
        )
    tracks = [
        Track(
            label=f"seed {r.seed}: {r.outcome.replace('_', ' ')}"
            + (f", {distance_text(r.touchdown_error_m)}" if r.landed else ""),
            north_m=r.track_north_m,
            east_m=r.track_east_m,
            touchdown=(r.touchdown_north_m, r.touchdown_east_m) if r.landed else None,
            tag=str(r.seed),
        )
        for r in records
        if len(r.track_north_m)  # a firmware flight that never flew has no track
    ]
    plot_trajectories(
        tracks,
        DEFAULT_SCENARIO.pad_half_size_m,
        folder / "trajectories.png",
        f"{len(records)} flights (seeds {records[0].seed}-{records[-1].seed})"
        if records
        else "no flights",
    )


def _fmt(x: object, unit: str = "", digits: int = 3) -> str:
    return "-" if x is None else f"{x:.{digits}f}{unit}" if isinstance(x, float) else f"{x}{unit}"


def print_summary(s: dict[str, Any]) -> None:
    """The summary in words (the closed loop's, or with ``autopilot`` real firmware's)."""
    firmware = "autopilot" in s
    share = ", ".join(f"{k} {v:.0%}" for k, v in s["zone_share"].items())
    n = s["flights"]
    fence = "geofence failsafes" if firmware else "geofence breaches"
    print(
        f"{n} flight{'s' if n != 1 else ''}: landed on the pad {s['landed_fraction']:.1%} "
        f"(anywhere {s['landed_anywhere_fraction']:.1%}), {fence} {s['geofence_breaches']}"
    )
    print(
        f"touchdown error median {_fmt(s['touchdown_error_median_m'], ' m')}, p95 "
        f"{_fmt(s['touchdown_error_p95_m'], ' m')}; time to land median "
        f"{_fmt(s['time_to_land_median_s'], ' s', 1)}"
    )
    print(
        f"lost {s['lost_mean']:.2f} times per flight; flat ridges {s['flat_ridges_mean']:.1f}; "
        f"transitions per zone: {share}"
    )
    outcomes = ", ".join(f"{k.replace('_', ' ')} {n}" for k, n in s["outcomes"].items())
    missed = ", ".join(str(seed) for seed in s["not_on_pad_seeds"]) or "none"
    print(f"outcomes: {outcomes or 'none'}; seeds not on the pad: {missed}")
    if firmware:
        for f in s["not_on_pad"]:
            print(
                f"  seed {f['seed']}: {f['outcome'].replace('_', ' ')}, touchdown error "
                f"{_fmt(f['touchdown_error_m'], ' m')} ({f['touchdown_surface'] or 'none'}), "
                f"final phase {f['final_phase'] or '-'}"
                + (", after the time limit" if f["time_limit"] else "")
                + (f"; {f['error']}" if f["error"] else "")
            )
        print(
            f"perception {s['perception']} (the scene's MJPEG streams, the detector on every "
            f"frame): false detections not measured (no truth of which fiducials are in "
            f"view); detector errors {s['detector_errors']}, autonomy errors "
            f"{s['autonomy_errors']}"
        )
        print(
            f"{s['autopilot']} firmware {s['firmware']}, {s['backend']} link, "
            f"{s['speed']:g}x; wind {s['wind']}"
        )
        print(
            f"{s['simulated_s']:.0f} s flown (simulated) in {s['wall_s']:.0f} s, one flight "
            "after another" + (f"; stopped by {s['stopped_by']}" if s["stopped_by"] else "")
        )
    else:
        lo, hi = s["frame_latency_s"]
        print(
            f"perception {s['perception']}: {s['frames_searched']} frames searched, false "
            f"detections {s['false_detections']} ({s['false_detection_rate']:.2%}); latency "
            f"frame {lo * 1e3:.0f}-{hi * 1e3:.0f} ms, link {s['link_latency_s'] * 1e3:.0f} ms"
        )
        workers = f"{s['workers']} worker{'s' if s['workers'] != 1 else ''}"
        print(f"{s['simulated_s']:.0f} s simulated in {s['wall_s']:.0f} s on {workers}")
    if "out" in s:
        print(f"plots and summary.json in {s['out']}")
