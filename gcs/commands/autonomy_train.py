"""``helipad train``: GPFMORL on the helipad task in fast closed-loop episodes.

Trains :class:`control.drone_policy.DronePolicy` with :func:`sim.closedloop.training.train`
(the downward camera's image-grid MDP, in the default gusty wind), shows a progress bar,
writes the policy file (its metadata records how it was trained) and a learning-curve plot
beside it (``<policy>.curve.png``).
"""

from __future__ import annotations

import argparse
import json
import shlex
import sys
import time
from pathlib import Path
from typing import Any

from gcs.commands import help_of
from gcs.commands.args import non_negative_int, positive_int, seed
from gcs.errors import UsageError

__all__ = ["register"]


def register(sub: Any) -> None:
    p = sub.add_parser(
        "train",
        help=help_of("train"),
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--episodes", type=positive_int, default=300, help="training episodes (default 300)"
    )
    p.add_argument(
        "--grid", type=int, choices=(5, 10), default=5, help="image grid N x N (default 5)"
    )
    p.add_argument(
        "--actions",
        type=int,
        choices=(4, 8),
        default=4,
        help="moves per cell: 4 (forward, right, back, left) or 8 (and the diagonals; default 4)",
    )
    p.add_argument("--seed", type=seed, default=0, help="random seed (default 0)")
    p.add_argument("--transitions", type=positive_int, default=50, help="per episode, at most")
    p.add_argument(
        "--perception",
        choices=("truth", "rendered"),
        default="truth",
        help="truth (default, fast): the pad's true image position plus noise, training "
        "only; rendered: the renderer and the one perception path that flies",
    )
    p.add_argument(
        "--baseline-seeds",
        type=non_negative_int,
        default=30,
        help="episodes each for the random and hand-written baselines on the curve (0: none)",
    )
    p.add_argument("--out", default="helipad.policy", help="policy file to write (atomically)")
    p.add_argument("--json", action="store_true", help="print the training record as JSON")
    p.set_defaults(handler=_train)


def _train(args: argparse.Namespace) -> int:
    from control.drone_policy import DronePolicy
    from control.policy_file import PolicyFileError
    from gcs.commands.progress import progress_bar
    from gcs.plots.autonomy import plot_learning_curve
    from sim.closedloop.training import (
        EpisodeStats,
        TrainingConfig,
        baseline_stats,
        hand_policy,
        train,
    )

    out = Path(args.out).expanduser()
    if not out.parent.is_dir():
        raise UsageError(f"folder {out.parent} for --out does not exist; create it first")
    if out.is_dir():
        raise UsageError(f"--out {out} is a folder; give a policy file name")
    config = TrainingConfig(
        episodes=args.episodes,
        grid=args.grid,
        actions=args.actions,
        seed=args.seed,
        transitions=args.transitions,
        perception=args.perception,
    )
    start = time.perf_counter()
    with progress_bar(config.episodes, "episodes", quiet=args.json) as bar:

        def advance(stats: EpisodeStats) -> None:
            bar(status=f"return {stats.scalar_return:+.2f}")

        result = train(config, advance)
    wall_s = time.perf_counter() - start
    record = result.record(config) | {
        "wall_s": round(wall_s, 1),
        "command": "helipad " + " ".join(shlex.quote(a) for a in sys.argv[1:]),
    }
    baselines: dict[str, dict[str, float]] = {}
    if args.baseline_seeds > 0:
        seeds = range(900_000, 900_000 + args.baseline_seeds)
        fresh = DronePolicy(config.policy_config())
        baselines = {
            "random": baseline_stats(config, fresh, seeds, explore=True),
            "hand-written": baseline_stats(config, hand_policy(config), seeds),
            "trained (greedy)": baseline_stats(config, result.policy, seeds),
        }
        record["evaluation"] = {"seeds": f"{seeds.start}..{seeds.stop - 1}", **baselines}
    try:
        result.policy.save(out, record)
    except PolicyFileError as exc:
        raise UsageError(str(exc)) from exc
    curve = result.curve
    plot = out.with_name(out.name + ".curve.png")
    plot_learning_curve(
        [e.scalar_return for e in curve],
        [e.reached for e in curve],
        [e.lost for e in curve],
        plot,
        f"GPFMORL {config.grid}x{config.grid}, {config.actions} actions, seed {config.seed}",
        baselines,
    )
    record |= {"policy": str(out), "plot": str(plot)}
    if args.json:
        print(json.dumps(record, indent=1))
    else:
        print(
            f"policy {out} ({config.episodes} episodes, {result.simulated_s:.0f} s simulated "
            f"in {wall_s:.1f} s, perception {config.perception}); learning curve {plot}"
        )
    return 0
