"""Grid-world learner benchmarks for docs/benchmarks.md.

    .venv/bin/python bench/bench_gridworld.py [--quick]

1. Steps per second of each learner (``helipad gridworld bench --json`` figures).
2. The baseline in the same run: the very same training loop as plain Python
   (``NUMBA_DISABLE_JIT=1``, in a subprocess), for MOQ and GPFMORL; the ratio is the speed-up.
3. The whole comparison of one setting (all five learners × 100 runs × 300 episodes, exact
   greedy-value evaluation after every episode) on each engine, wall time.
Prints a markdown block to paste into docs/benchmarks.md.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time

_PLAIN = """
import json, sys, time, numpy as np
from sim.gridworld.learn import LearnerSpec, run_single
from sim.gridworld.world import build_table, windy_hill
t = build_table(windy_hill(0.2)); w = np.ones(3); out = {}
for algo in sys.argv[1:]:
    t0 = time.perf_counter(); steps = 0
    for seed in range(2):
        r = run_single(t, w, LearnerSpec(algo), 30, np.random.default_rng(seed))
        steps += int(r.steps.sum())
    out[algo] = steps / (time.perf_counter() - t0)
print(json.dumps(out))
"""


def plain_python_rates(algorithms: list[str]) -> dict[str, float]:
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    proc = subprocess.run(
        [sys.executable, "-c", _PLAIN, *algorithms],
        env=env,
        capture_output=True,
        text=True,
        check=True,
    )
    rates: dict[str, float] = json.loads(proc.stdout)
    return rates


def study_wall(engine: str, runs: int, episodes: int) -> float:
    from sim.gridworld.study import StudyConfig, run_study
    from sim.gridworld.world import windy_hill

    cfg = StudyConfig(windy_hill(0.2), (1.0, 1.0, 1.0), runs=runs, episodes=episodes, engine=engine)  # type: ignore[arg-type]
    t0 = time.perf_counter()
    run_study(cfg, time.perf_counter)
    return time.perf_counter() - t0


def main() -> None:
    from gcs.commands.gridworld_bench import measure

    quick = "--quick" in sys.argv
    runs, batch, episodes = (5, 256, 50) if quick else (40, 1024, 300)
    rates = measure(runs=runs, batch=batch, episodes=episodes)
    plain = plain_python_rates(["moq", "gpfmorl"])
    print(f"## Grid-world learners ({time.strftime('%Y-%m-%d')}, {os.cpu_count()} cores)\n")
    print(
        f"Command: `.venv/bin/python bench/bench_gridworld.py` (bench: {runs} runs one at a "
        f"time, {batch} runs together, {episodes} episodes, Windy Hill wind 0.2).\n"
    )
    print("| learner | one run (steps/s) | many runs: threads |")
    print("|---|---|---|")
    for name, rec in rates.items():
        print(f"| {name} | {rec['steps_per_s']:,} | {rec['threaded_steps_per_s']:,} |")
    print("\nBaseline in the same run — the same loop as plain Python (NUMBA_DISABLE_JIT=1):\n")
    for name, rate in plain.items():
        print(
            f"- {name}: {rate:,.0f} steps/s plain → {rates[name]['steps_per_s']:,} compiled "
            f"({rates[name]['steps_per_s'] / rate:.0f}×)"
        )
    s_runs, s_eps = (10, 50) if quick else (100, 300)
    print(f"\nWhole comparison, one setting (5 learners × {s_runs} runs × {s_eps} episodes):\n")
    for engine in ("threads", "loop"):
        print(f"- engine {engine}: {study_wall(engine, s_runs, s_eps):.1f} s")


if __name__ == "__main__":
    main()
