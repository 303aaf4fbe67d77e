"""``helipad compare-modes``: teleoperation, assistive and GPFMORL on the same flights.

The thesis's Figure 4.41 setting: hovering at 1.2 m over the pad on the downward camera in
the default gusty wind (1 m/s plus 0.4 m/s gusts), keeping it centred, for ``--transitions``
image-grid transitions (the rendered camera and the one perception path the daemon flies
with, with the default scenario's latencies). Three modes fly the same seeds:
teleoperation (a simulated pilot: ``--reaction-s`` reaction delay, 0.5 s by default,
noisy perception, proportional corrections), assistive (that pilot plus the potential
field) and GPFMORL (the policy, greedy, with the safety layer). Per mode, median over the
seeds: transitions to first reach the pad (a flight that never reaches it counts as
``--transitions``), times reached, times lost, flat ridges. ``--out`` gets
``summary.json``, the deviation graph of seed 0 (``deviation.png``, one row per mode; a
line that ends early says why, e.g. the flight time ran out) and one per seed
(``deviation/``).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gcs.commands import help_of
from gcs.commands.args import positive_int
from gcs.commands.autonomy_evaluate import (
    add_common,
    perception_summary,
    resolve_policy,
    wind_of,
)
from gcs.output import check_output_dir, staged_output

if TYPE_CHECKING:
    from sim.closedloop.flights import FlightRecord

__all__ = ["REACTION_DELAY_S", "mode_summary", "register", "why_ended"]

# sim.closedloop.pilot.PilotConfig().reaction_delay_s, here so that the parser need not load
# the simulator; tests/gcs/test_cli_lazy.py checks that the two agree.
REACTION_DELAY_S = 0.5


def register(sub: Any) -> None:
    p = sub.add_parser(
        "compare-modes",
        help=help_of("compare-modes"),
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    add_common(p, seeds_default=20)
    p.add_argument("--transitions", type=positive_int, default=50, help="per flight")
    p.add_argument(
        "--reaction-s",
        type=_reaction,
        default=REACTION_DELAY_S,
        help="the simulated pilot's reaction delay, s (default %(default)s)",
    )
    p.set_defaults(handler=_compare)


def _reaction(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds, got {text!r}") from None
    if not 0.0 <= value <= 5.0:
        raise argparse.ArgumentTypeError(f"reaction delay must be in [0, 5] s, got {value}")
    return value


def _median(values: list[float]) -> float:
    import numpy as np

    return float(np.median(values)) if values else float("nan")


def mode_summary(records: list[FlightRecord], transitions: int) -> dict[str, Any]:
    import numpy as np

    first = [r.transitions.first_reach for r in records]
    zones = np.zeros(4)
    for r in records:
        zones += r.transitions.truncated(transitions + 1).zone_counts()
    t = [r.transitions.truncated(transitions + 1) for r in records]
    return {
        "flights": len(records),
        "first_reach_median": _median([transitions if f is None else f for f in first]),
        "never_reached": sum(f is None for f in first),
        "reached_median": _median([x.reached for x in t]),
        "lost_median": _median([x.lost for x in t]),
        "flat_ridges_median": _median([x.flat_ridges for x in t]),
        "transitions_median": _median([x.count for x in t]),
        "zone_share": {
            n: float(zones[i] / zones.sum()) if zones.sum() else 0.0
            for i, n in enumerate(("goal", "safe", "danger", "lost"))
        },
        "per_seed": [
            {
                "seed": r.seed,
                "reached": x.reached,
                "lost": x.lost,
                "first_reach": r.transitions.first_reach,
                "transitions": x.count,
                "outcome": r.outcome,
            }
            for r, x in zip(records, t, strict=True)
        ],
    }


def _compare(args: argparse.Namespace) -> int:
    from gcs.commands.progress import progress_bar
    from sim.closedloop.flights import fly_many, hover_flight
    from sim.closedloop.modes import MODES

    policy = resolve_policy(args.policy)
    out = check_output_dir(Path(args.out)) if args.out else None
    jobs = [
        (m, seed, policy, args.transitions, wind_of(args), args.reaction_s)
        for m in MODES
        for seed in range(args.seeds)
    ]
    start = time.perf_counter()
    with progress_bar(len(jobs), "flights", quiet=args.json) as bar:
        records = fly_many(
            hover_flight, jobs, args.workers, lambda r: bar(status=f"{r.label} seed {r.seed}")
        )
    wall = time.perf_counter() - start
    by_mode = {m: [r for r in records if r.label == m] for m in MODES}
    summary: dict[str, Any] = {
        "seeds": args.seeds,
        "transitions": args.transitions,
        "pilot_reaction_s": args.reaction_s,
        "policy": policy,
        "wall_s": round(wall, 1),
        "modes": {m: mode_summary(rs, args.transitions) for m, rs in by_mode.items()},
        **perception_summary(records),
    }
    if out is not None:
        with staged_output(out) as stage:
            _plots(by_mode, args.transitions, stage)
            (stage / "summary.json").write_text(json.dumps(summary, indent=1) + "\n")
        summary["out"] = str(out)
    if args.json:
        print(json.dumps(summary, indent=1))
    else:
        _table(summary)
    return 0


def _plots(by_mode: dict[str, list[FlightRecord]], transitions: int, folder: Path) -> None:
    from gcs.plots.autonomy import plot_deviation_graph
    from sim.closedloop.modes import MODES

    (folder / "deviation").mkdir()
    seeds = [r.seed for r in by_mode[MODES[0]]]
    for k, seed in enumerate(seeds):
        lines = {m: rs[k].transitions.zones for m, rs in by_mode.items()}
        ends = {m: why_ended(rs[k], transitions) for m, rs in by_mode.items()}
        title = f"helipad deviation, seed {seed}"
        names = ["deviation.png", f"deviation/seed_{seed:04d}.png"] if k == 0 else []
        for name in names or [f"deviation/seed_{seed:04d}.png"]:
            plot_deviation_graph(lines, folder / name, title, transitions, ends)


def why_ended(record: FlightRecord, transitions: int) -> str:
    """Why a hover flight stopped (said where its deviation line ends early)."""
    if record.outcome == "timeout":
        return f"flight time up ({record.duration_s:.0f} s) before {transitions} transitions"
    if record.outcome == "geofence":
        return f"left the geofence after {record.duration_s:.0f} s"
    if record.outcome == "transitions":
        return f"reached the {transitions} transitions"
    return f"flight ended: {record.outcome} after {record.duration_s:.0f} s"


def _table(summary: dict[str, Any]) -> None:
    seeds, n = summary["seeds"], summary["transitions"]
    print(
        f"{seeds} seed{'s' if seeds != 1 else ''} x {n} transitions of the image grid "
        f"(medians over seeds); pilot reaction {summary['pilot_reaction_s']:g} s; false "
        f"detections {summary['false_detections']}"
    )
    print(
        f"first reach: the transition that first entered the goal cell ({n}: never); "
        "reached, lost: entries into the goal zone and into lost; flat ridges: runs of 2 or "
        "more entries in one zone (the marker held steady)"
    )
    print(f"{'mode':<14}{'first reach':>12}{'reached':>9}{'lost':>6}{'flat ridges':>13}")
    for m, s in summary["modes"].items():
        print(
            f"{m:<14}{s['first_reach_median']:>12.1f}{s['reached_median']:>9.1f}"
            f"{s['lost_median']:>6.1f}{s['flat_ridges_median']:>13.1f}"
        )
    if "out" in summary:
        print(f"deviation graphs and summary.json in {summary['out']}")
