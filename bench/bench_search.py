"""The search from far starts: closed-loop landings of the default scenario's seeds but
started 8-11 m from the box (the default scenario: 3-8 m), where the first yaw scan often
sees nothing, flown with the search's later back-off legs round the take-off point
(``MissionConfig.search_ring_m``, default 2.5 m) and with every leg backwards (0), the
same seeds each; the one perception path, the default latencies, the touchdown under the
camera, 200 s per flight (``sim.closedloop.flights.landing_flight``, as evaluate flies).

    python bench/bench_search.py --seeds 30 --rings 2.5,0

Prints one line per flight (seed, ring, outcome, touchdown error) and a count per ring.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections import Counter
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

FAR_M = (8.0, 11.0)
MAX_FLIGHT_S = 200.0


def main() -> None:
    from control.policies import default_policy_path
    from sim.closedloop.flights import fly_many, landing_flight
    from sim.closedloop.scenario import DEFAULT_SCENARIO

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--seeds", type=int, default=30)
    p.add_argument("--rings", default="2.5,0", help="search_ring_m values, comma-separated")
    p.add_argument("--workers", type=int, default=2)
    args = p.parse_args()
    rings = [float(x) for x in args.rings.split(",")]
    far = replace(DEFAULT_SCENARIO, start_distance_m=FAR_M, max_flight_s=MAX_FLIGHT_S)
    policy = str(default_policy_path())
    jobs = [
        (seed, policy, None, 5, True, far, {"search_ring_m": ring})
        for ring in rings
        for seed in range(args.seeds)
    ]
    records = fly_many(landing_flight, jobs, args.workers)
    counts: dict[float, Counter[str]] = {ring: Counter() for ring in rings}
    for job, r in zip(jobs, records, strict=True):
        ring = job[6]["search_ring_m"]  # type: ignore[index]
        counts[ring][r.outcome] += 1
        err = f"{r.touchdown_error_m:.3f} m" if math.isfinite(r.touchdown_error_m) else "-"
        print(f"seed {r.seed} ring {ring:g} m: {r.outcome} {err}", flush=True)
    for ring in rings:
        print(f"ring {ring:g} m: " + ", ".join(f"{k} {v}" for k, v in sorted(counts[ring].items())))


if __name__ == "__main__":
    main()
