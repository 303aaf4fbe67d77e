"""The certainty-equivalence bound of the grid-world study's convergence criterion.

    .venv/bin/python bench/gridworld_bound.py [--samples 30,100,300,1000,3000] [--trials 200]

For each of the study's four Windy Hill settings and each sample count n: n draws of every
(state, action), the estimated model solved exactly, its greedy policy evaluated on the true
world; the fraction of trials within 2 % of V* at the start (``sim.gridworld.bound``).
Prints a markdown table for docs/gridworld-study.md.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from gcs.commands.gridworld import STUDY_SETTINGS
from sim.gridworld.bound import certainty_equivalence
from sim.gridworld.world import build_table, windy_hill


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", default="30,100,300,1000,3000")
    parser.add_argument("--trials", type=int, default=200)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    counts = [int(x) for x in args.samples.split(",")]
    t0 = time.perf_counter()
    print("| samples of every (s, a) | " + " | ".join(
        f"wind {wind:g}, w {','.join(f'{x:g}' for x in w)}" for wind, w in STUDY_SETTINGS
    ) + " |")  # fmt: skip
    print("|---" * (len(STUDY_SETTINGS) + 1) + "|")
    for n in counts:
        cells = []
        for wind, w in STUDY_SETTINGS:
            table = build_table(windy_hill(wind))
            frac = certainty_equivalence(table, np.asarray(w), n, args.trials, args.seed)
            cells.append(f"{100 * frac:.0f} %")
        print(f"| {n} | " + " | ".join(cells) + " |", flush=True)
    print(f"\n{args.trials} trials per cell, seed {args.seed}, {time.perf_counter() - t0:.0f} s")


if __name__ == "__main__":
    main()
