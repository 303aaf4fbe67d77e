"""``helipad gridworld bench``: environment steps per second of every learner.

Figures per learner on Windy Hill World (wind 0.2, weights 1,1,1), counting every
environment step of every run:

- ``steps_per_s``: one run at a time (the compiled loop, after a warm-up that compiles it);
- ``threaded_steps_per_s``: many runs together, the compiled loop on every core at once;
  the same results as one run at a time (a test checks it).
"""

from __future__ import annotations

import argparse
import json
import time
from typing import Any

from gcs.commands.args import positive_int

__all__ = ["add_args", "bench", "measure"]


def add_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--runs", type=positive_int, default=20, help="runs timed one at a time")
    p.add_argument("--batch", type=positive_int, default=1024, help="runs stepped together")
    p.add_argument("--episodes", type=positive_int, default=100, help="episodes per run")
    p.add_argument("--json", action="store_true", help="print {learner: {steps_per_s, …}}")


def measure(runs: int, batch: int, episodes: int, seed: int = 0) -> dict[str, dict[str, Any]]:
    import numpy as np

    from sim.gridworld.learn import ALGORITHMS, LearnerSpec, run_single, run_threads
    from sim.gridworld.world import build_table, windy_hill

    table = build_table(windy_hill(0.2))
    w = np.ones(3)
    out: dict[str, dict[str, Any]] = {}
    for algorithm in ALGORITHMS:
        spec = LearnerSpec(algorithm)
        run_single(table, w, spec, 2, np.random.default_rng(seed))  # compile / load cache
        seeds = np.random.SeedSequence(seed).spawn(max(runs, batch))
        t0 = time.perf_counter()
        single = sum(
            int(run_single(table, w, spec, episodes, np.random.default_rng(s)).steps.sum())
            for s in seeds[:runs]
        )
        t1 = time.perf_counter()
        rngs = [np.random.default_rng(s) for s in seeds[:batch]]
        threaded = sum(int(r.steps.sum()) for r in run_threads(table, w, spec, episodes, rngs))
        t2 = time.perf_counter()
        out[algorithm] = {
            "steps_per_s": round(single / (t1 - t0)),
            "threaded_steps_per_s": round(threaded / (t2 - t1)),
            "batched_runs": batch,
            "episodes": episodes,
        }
    return out


def bench(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.table import Table

    result = measure(args.runs, args.batch, args.episodes)
    if args.json:
        print(json.dumps(result, indent=1))
        return 0
    table = Table(title=f"Windy Hill (wind 0.2), {args.episodes} episodes per run")
    cols = ("learner", "one run (steps/s)", f"{args.batch} runs: threads")
    for col in cols:
        table.add_column(col, justify="right")
    for name, rec in result.items():
        table.add_row(
            name,
            f"{rec['steps_per_s']:,}",
            f"{rec['threaded_steps_per_s']:,}",
        )
    Console().print(table)
    return 0
