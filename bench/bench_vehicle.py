"""Physics-alone speed of the vehicle model: simulated seconds per wall second.

Run: ``.venv/bin/python bench/bench_vehicle.py [--seconds S] [--repeats R]``

Flies a fixed manoeuvre (body-frame velocity with a yaw rate, then position hold) at the
default 200 Hz in three winds (calm; Gauss–Markov gusts plus steady wind and one cross-wind
lane; Dryden gusts) and three call patterns: long ``advance`` blocks, ``advance`` per 30 Hz
control tick (7 steps), and one ``step`` call per 200 Hz step. Reports the best of
``--repeats`` runs (the least disturbed by other load on the machine). Goal: >= 500x.
"""

from __future__ import annotations

import argparse
import platform
import shlex
import sys
import time

import numpy as np

from sim.vehicle import (
    CrossWindLane,
    Hold,
    VehicleModel,
    VehicleModelConfig,
    VelocityBody,
    WindConfig,
)

WINDS = {
    "calm": WindConfig(),
    "gusts+lane": WindConfig(
        steady_north_m_s=1.0,
        gust_model="gauss_markov",
        gust_sigma_m_s=0.5,
        gust_sigma_down_m_s=0.2,
        lanes=(CrossWindLane(north_min_m=-5.0, north_max_m=5.0),),
    ),
    "dryden": WindConfig(gust_model="dryden", gust_sigma_m_s=0.5, gust_sigma_down_m_s=0.2),
}
CHUNKS = {"advance(block)": 0, "advance(7)/30Hz tick": 7, "step()": 1}
GOAL = 500.0


def run_once(model: VehicleModel, sim_seconds: float, chunk: int, seed: int) -> tuple[float, float]:
    """(wall, CPU) seconds to fly ``sim_seconds`` with the given call pattern."""
    rng = np.random.default_rng(seed)
    state = model.initial_state(height_above_surface_m=1.5, rng=rng)
    half = model.steps_for(sim_seconds / 2)
    block = chunk or half
    commands = (VelocityBody(1.5, 0.5, 0.0, 0.3), Hold())
    t0, c0 = time.perf_counter(), time.process_time()
    for command in commands:
        done = 0
        while done < half:
            n = min(block, half - done)
            state = model.advance(state, command, n, rng)
            done += n
    return time.perf_counter() - t0, time.process_time() - c0


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=20.0, help="simulated seconds per run")
    parser.add_argument("--repeats", type=int, default=5, help="runs per case; best is kept")
    args = parser.parse_args()
    command = " ".join(shlex.quote(a) for a in [sys.executable, *sys.argv])
    print(f"command: {command}")
    print(f"python {platform.python_version()} on {platform.machine()}, rate 200 Hz, "
          f"{args.seconds:g} s simulated per run, best of {args.repeats}")  # fmt: skip
    print("(x real time = simulated s per wall s; 'cpu' uses process time, which other load")
    print(" on the machine does not inflate)")
    print(f"{'wind':<12} {'calls':<22} {'us/step':>8} {'x real time':>12} {'x (cpu)':>8}")
    worst_block = float("inf")
    for wind_name, wind in WINDS.items():
        model = VehicleModel(VehicleModelConfig(wind=wind))
        steps = 2 * model.steps_for(args.seconds / 2)
        sim_s = steps * model.dt_s
        for chunk_name, chunk in CHUNKS.items():
            runs = [run_once(model, args.seconds, chunk, 1) for _ in range(args.repeats)]
            wall, cpu = min(r[0] for r in runs), min(r[1] for r in runs)
            if chunk != 1:
                worst_block = min(worst_block, sim_s / wall)
            print(f"{wind_name:<12} {chunk_name:<22} {wall / steps * 1e6:8.2f} "
                  f"{sim_s / wall:12.0f} {sim_s / cpu:8.0f}")  # fmt: skip
    verdict = "meets" if worst_block >= GOAL else "MISSES"
    print(f"slowest advance() case: {worst_block:.0f}x real time ({verdict} the {GOAL:.0f}x goal)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
