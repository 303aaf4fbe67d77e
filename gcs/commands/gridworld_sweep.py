"""``helipad gridworld sweep``: tune one learner on the study's four settings.

    helipad gridworld sweep --algorithm gpfmorl --grid actor_rate=0.05,0.2 \\
        --grid loss_aversion=1,2.25 --runs 20 --seed 2000

Every grid point (the Cartesian product of the ``--grid`` lists) is trained on the four
Windy Hill settings of ``helipad gridworld study`` and scored by its convergence fraction
there (mean over the settings, ties broken by the worst setting). Use tuning seeds that are
not the reporting seeds (the study reports on seed 0; sweep on another, e.g. 2000), and a
grid of the same size for every learner.
"""

from __future__ import annotations

import argparse
import itertools
import json
from pathlib import Path
from typing import Any

from gcs.commands.args import positive_int, seed
from gcs.commands.gridworld import ALGORITHMS, STUDY_SETTINGS, parse_settings
from gcs.errors import UsageError
from gcs.output import check_output_dir, staged_output

__all__ = ["grid_points", "register"]


def register(gsub: Any) -> None:
    p = gsub.add_parser(
        "sweep",
        help="tune one learner's hyperparameters on the study settings",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--algorithm", choices=ALGORITHMS, required=True, help="the learner to tune")
    p.add_argument(
        "--grid",
        action="append",
        required=True,
        metavar="FIELD=V1,V2,…",
        help="values to try for one hyperparameter (repeatable)",
    )
    p.add_argument("--runs", type=positive_int, default=20, help="runs per setting (default 20)")
    p.add_argument(
        "--episodes", type=positive_int, default=300, help="episodes per run (default 300)"
    )
    p.add_argument("--seed", type=seed, default=2000, help="tuning seed (not the reporting one)")
    p.add_argument("--out", default=None, help="write sweep.json here")
    p.add_argument("--json", action="store_true", help="print the sweep as JSON")
    p.set_defaults(handler=_sweep)


def grid_points(algorithm: str, grids: list[str]) -> list[list[str]]:
    """The ``--set`` items of every grid point, e.g. [["q.alpha=0.1", "q.epsilon=0.2"], …]."""
    axes = []
    for item in grids:
        field, sep, values = item.partition("=")
        if not sep or not values:
            raise UsageError(f"--grid takes FIELD=V1,V2,… got {item!r}")
        axes.append([f"{algorithm}.{field}={v}" for v in values.split(",")])
    points = [list(p) for p in itertools.product(*axes)]
    for point in points:
        parse_settings(point)  # validate every value before training anything
    return points


def _score(results: list[dict[str, Any]], algorithm: str) -> dict[str, Any]:
    fracs = [r["algorithms"][algorithm]["converged_fraction"] for r in results]
    medians = [r["algorithms"][algorithm]["median_episodes_to_converge"] for r in results]
    return {
        "converged": fracs,
        "mean": sum(fracs) / len(fracs),
        "min": min(fracs),
        "median_episodes": medians,
        "hyperparameters": results[0]["algorithms"][algorithm]["hyperparameters"],
    }


def _sweep(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.table import Table

    from gcs.commands.gridworld_study import run_configs
    from sim.gridworld.study import StudyConfig
    from sim.gridworld.world import windy_hill

    points = grid_points(args.algorithm, args.grid)
    out = check_output_dir(Path(args.out)) if args.out else None
    cfgs = [
        StudyConfig(
            windy_hill(wind),
            weights,
            runs=args.runs,
            episodes=args.episodes,
            seed=args.seed,
            algorithms=(args.algorithm,),
            specs=parse_settings(p),
        )
        for p in points
        for wind, weights in STUDY_SETTINGS
    ]
    results = run_configs(cfgs, quiet=args.json)
    n = len(STUDY_SETTINGS)
    rows = [
        {"set": p, **_score(results[i * n : (i + 1) * n], args.algorithm)}
        for i, p in enumerate(points)
    ]
    rows.sort(key=lambda r: (r["mean"], r["min"]), reverse=True)
    record = {
        "algorithm": args.algorithm,
        "runs": args.runs,
        "episodes": args.episodes,
        "seed": args.seed,
        "settings": [[w, list(ws)] for w, ws in STUDY_SETTINGS],
        "points": rows,
    }
    if out is not None:
        with staged_output(out) as stage:
            (stage / "sweep.json").write_text(json.dumps(record, indent=1) + "\n")
    if args.json:
        print(json.dumps(record, indent=1))
        return 0
    table = Table(
        title=f"{args.algorithm}: {len(points)} points × 4 settings × {args.runs} runs "
        f"× {args.episodes} episodes, seed {args.seed}"
    )
    for col in (
        "--set",
        *(f"w{w:g} {','.join(f'{x:g}' for x in ws)}" for w, ws in STUDY_SETTINGS),
        "mean",
    ):
        table.add_column(col)
    for r in rows:
        table.add_row(
            " ".join(s.split(".", 1)[1] for s in r["set"]),
            *(f"{100 * f:.0f} %" for f in r["converged"]),
            f"{100 * r['mean']:.0f} %",
        )
    Console().print(table)
    return 0
