"""The search from far starts: closed-loop landings of the default scenario's seeds but
started 8-11 m from the box (the default scenario: 3-8 m), where the first yaw scan often
sees nothing, flown with the search's later back-off legs round the take-off point
(``MissionConfig.search_ring_m``, default 2.5 m) and with every leg backwards (0), the
same seeds each; the one perception path, the default latencies, 200 s per flight.

    python bench/bench_search.py --seeds 30 --rings 2.5,0

Prints one line per flight (seed, ring, outcome, touchdown error) and a count per ring.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

FAR_M = (8.0, 11.0)
MAX_FLIGHT_S = 200.0


def one(job: tuple[int, float]) -> tuple[int, float, str, float]:
    from control.autonomy import Autonomy, AutonomyConfig
    from control.drone_policy import DronePolicy
    from control.policies import default_policy_path
    from sim.closedloop.episode import EpisodeOptions, run_episode
    from sim.closedloop.flights import StartedAutonomy, single_threaded_opencv
    from sim.closedloop.scenario import DEFAULT_SCENARIO

    seed, ring = job
    single_threaded_opencv()
    policy = DronePolicy.load(default_policy_path())[0]
    scenario = replace(DEFAULT_SCENARIO, start_distance_m=FAR_M, max_flight_s=MAX_FLIGHT_S)
    config = AutonomyConfig(grid=policy.config.grid)
    mission = replace(config.mission, camera_touchdown=True, search_ring_m=ring)
    config = replace(config, mission=mission)

    def factory(rng: object) -> StartedAutonomy:
        return StartedAutonomy(Autonomy(config, policy=policy, strict=True))

    result = run_episode(seed, factory, EpisodeOptions(scenario), timer=time.perf_counter)
    return seed, ring, result.outcome, result.touchdown_error_m


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, default=30)
    p.add_argument("--rings", default="2.5,0", help="search_ring_m values, comma-separated")
    p.add_argument("--workers", type=int, default=2)
    args = p.parse_args()
    rings = [float(x) for x in args.rings.split(",")]
    jobs = [(seed, ring) for ring in rings for seed in range(args.seeds)]
    counts: dict[float, Counter[str]] = {ring: Counter() for ring in rings}
    with ProcessPoolExecutor(args.workers) as pool:
        for seed, ring, outcome, error in pool.map(one, jobs):
            counts[ring][outcome] += 1
            err = f"{error:.3f} m" if math.isfinite(error) else "-"
            print(f"seed {seed} ring {ring:g} m: {outcome} {err}", flush=True)
    for ring in rings:
        print(f"ring {ring:g} m: " + ", ".join(f"{k} {v}" for k, v in sorted(counts[ring].items())))


if __name__ == "__main__":
    main()
