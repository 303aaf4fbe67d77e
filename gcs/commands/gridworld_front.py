"""``helipad gridworld front``: the exact front, and the front a learner recovers by a loop
over weights.

    helipad gridworld front --wind 0.1 --exact                  (the exact CCS only)
    helipad gridworld front --wind 0.1 --algorithm gpfmorl --divisions 4 --runs 10 \\
        --episodes 300 --warm critic --out DIR

The exact front is the convex coverage set of the start state (``sim.gridworld.front``):
every value vector optimal for some linear weights, with its policy. The learned front
trains the learner over the simplex lattice of weights (``--divisions``), warm-started
from weight to weight (``--warm critic|full|cold``), and evaluates each final greedy
policy exactly; ``DIR`` receives ``front.json``, ``front.png`` and ``front_paths.png``.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

from gcs.commands.args import positive_int, seed
from gcs.commands.gridworld import ALGORITHMS, make_world, output_dir, parse_settings, set_arg
from gcs.errors import UsageError
from gcs.output import staged_output

__all__ = ["register"]


def register(gsub: Any) -> None:
    p = gsub.add_parser(
        "front",
        help="exact Pareto front (convex coverage set) and the front a weight loop learns",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--world", choices=("random-walk", "windy-hill"), default="windy-hill",
                   help="which grid world")  # fmt: skip
    p.add_argument("--wind", type=float, default=None, help="cross-wind probability (0.2)")
    p.add_argument("--gamma", type=float, default=0.95, help="discount of the front (0.95)")
    p.add_argument("--exact", action="store_true", help="print the exact front only")
    p.add_argument("--algorithm", choices=ALGORITHMS, default="gpfmorl", help="the learner")
    p.add_argument("--divisions", type=positive_int, default=4, help="weight lattice step 1/N")
    p.add_argument("--runs", type=positive_int, default=10, help="runs (each walks all weights)")
    p.add_argument("--episodes", type=positive_int, default=300, help="episodes per weight")
    p.add_argument("--seed", type=seed, default=0, help="root seed (run r uses child seed r)")
    p.add_argument("--warm", choices=("critic", "full", "cold"), default="critic",
                   help="start of each weight: carry the critics (default), everything, or "
                   "nothing over from the previous weight")  # fmt: skip
    set_arg(p)
    p.add_argument("--out", default=None, help="output folder (front.json and the figures)")
    p.add_argument("--json", action="store_true", help="print the record as JSON")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG figures")
    p.set_defaults(handler=_handler)


def _exact(args: argparse.Namespace) -> int:
    from sim.gridworld.front import pareto_front
    from sim.gridworld.front_learn import family

    world = make_world(args.world, args.wind)
    front = pareto_front(world, args.gamma)
    rows = [
        {
            "value": p.value.tolist(),
            "weights": p.weights.tolist(),
            "path": p.path,
            "family": family(p.path, world.hills, world.goal),
        }
        for p in front.points
    ]
    if args.json:
        print(json.dumps({"objectives": list(front.objectives), "gamma": front.gamma,
                          "solves": front.solves, "points": rows}))  # fmt: skip
        return 0
    print(
        f"{world.name}, wind {world.wind_prob:g}, γ {front.gamma:g}: {len(rows)} points on the "
        f"convex coverage set ({front.solves} exact solves); V = ({', '.join(front.objectives)})"
    )
    for r in rows:
        vec = ", ".join(f"{x:+.4f}" for x in r["value"])
        print(f"  ({vec})  {len(r['path']) - 1:>3} moves  {r['family']}")
    return 0


def _handler(args: argparse.Namespace) -> int:
    if not 0.0 <= args.gamma < 1.0:
        raise UsageError(f"--gamma must be in [0, 1), got {args.gamma}")
    if args.exact:
        return _exact(args)
    import dataclasses

    from sim.gridworld.front_learn import FrontStudy, learn_front
    from sim.gridworld.learn import LearnerSpec
    from sim.gridworld.world import build_table

    world = dataclasses.replace(make_world(args.world, args.wind), discount=args.gamma)
    spec = parse_settings(args.set).get(args.algorithm, LearnerSpec(args.algorithm))
    study = FrontStudy(spec, args.divisions, args.runs, args.episodes, args.seed, args.warm)
    tag = f"front-{world.name}-wind{world.wind_prob:g}-{args.algorithm}-{args.warm}"
    out = output_dir(args, tag)
    with staged_output(out) as stage:
        record = learn_front(build_table(world), study)
        (stage / "front.json").write_text(json.dumps(record, indent=1) + "\n")
        if not args.no_plots:
            from gcs.plots.gridworld_front import write_front_figures

            write_front_figures(record, stage)
    if args.json:
        print(json.dumps(record["summary"]))
        return 0
    s = record["summary"]
    print(
        f"{args.algorithm} over {s['weights']} weights × {args.runs} runs × {args.episodes} "
        f"episodes (warm start: {args.warm}): mean regret {s['regret_mean']:.4f}, "
        f"{100 * s['solved_fraction']:.0f} % of (run, weight) within "
        f"{100 * study.tolerance:g} % of the optimum; exact CCS points hit exactly "
        f"{s['exact_points_recovered']} / {s['exact_points']}"
    )
    print(f"exact families {s['exact_families']}; learned {s['learned_families']}")
    print(f"front.json and figures in {out}")
    return 0
