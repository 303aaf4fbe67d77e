"""Time of one ``control.autonomy.Autonomy.step`` tick, for docs/benchmarks.md.

    .venv/bin/python bench/bench_autonomy.py [--ticks N]

For each setting (5×5 grid / 4 actions and 10×10 / 8, GPFMORL policy loaded, greedy and
with online learning) the autonomy is put in the align phase on the downward camera and fed
N frames of a marker circling the image centre (so it crosses cells and the policy steps,
learns and the safety layer works), then N frames of the forward-camera approach. Prints
the median and p99 of the per-tick time and a markdown block to paste.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from control.autonomy import Autonomy, AutonomyConfig
from control.drone_policy import DronePolicy, DronePolicyConfig
from control.grid import GridConfig
from control.signals import CameraName, Observation, Phase, Telemetry


def _times(
    a: Autonomy, camera: CameraName, ticks: int, radius: float, phases: dict[Phase, int]
) -> list[float]:
    """Per-tick times (ms); ``phases`` counts the phase of every decision."""
    out = []
    for k in range(ticks):
        now = 1.0 + k / 30.0
        ang = 0.05 * k
        cu, cv = (0.0, 0.0) if camera == CameraName.DOWN else (0.0, 0.6)
        obs = None if k % 50 == 49 else Observation(
            camera, cu + radius * math.cos(ang), cv + 0.5 * radius * math.sin(ang),
            0.02 if camera == CameraName.DOWN else 0.002, 0.9, now,
        )  # fmt: skip
        tel = Telemetry(
            now, 1.2, 0.3, -0.2, 0.1, 0.05, -0.02, 0.0, True, True, 0.9, True, 0.01, 0.0
        )
        t0 = time.perf_counter_ns()
        d = a.step(obs, tel, None, now)
        out.append((time.perf_counter_ns() - t0) / 1e6)
        phases[d.phase] = phases.get(d.phase, 0) + 1
    return out


def measure(grid: int, actions: int, ticks: int, learn: bool) -> dict[str, float]:
    rng = np.random.default_rng(0)
    policy = DronePolicy(DronePolicyConfig(GridConfig(grid), n_actions=actions))
    policy.w[:] = rng.normal(size=policy.w.shape)
    config = AutonomyConfig(grid=GridConfig(grid), learn_online=learn, explore=learn)
    a = Autonomy(config, policy, rng)
    a.start(0.0)
    a.machine.go(Phase.ALIGN, "bench", 0.0)
    a.step(None, Telemetry(0.0, 1.2, 0, 0, 0, 0, 0, 0, True, True), None, 0.0)
    phases: dict[Phase, int] = {}
    align = _times(a, CameraName.DOWN, ticks, 0.7, phases)
    a.machine.go(Phase.APPROACH, "bench", 1.0 + ticks / 30.0)
    approach = _times(a, CameraName.FORWARD, ticks, 0.3, phases)
    seen = {str(p): n for p, n in phases.items()}
    assert phases.get(Phase.ALIGN, 0) > 0.9 * ticks, seen
    assert phases.get(Phase.APPROACH, 0) > 0.9 * ticks, seen
    both = np.array(align + approach)
    return {
        "median_ms": float(np.median(both)),
        "p99_ms": float(np.percentile(both, 99)),
        "align_median_ms": float(np.median(align)),
        "approach_median_ms": float(np.median(approach)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--ticks", type=int, default=5000)
    args = parser.parse_args()
    rows = []
    for grid, actions in ((5, 4), (10, 8)):
        for learn in (False, True):
            r = measure(grid, actions, args.ticks, learn)
            mode = "learning online" if learn else "greedy"
            rows.append(
                f"| {grid}×{grid} / {actions} | {mode} | {r['median_ms']:.3f} | {r['p99_ms']:.3f} "
                f"| {r['align_median_ms']:.3f} | {r['approach_median_ms']:.3f} |"
            )
    print("### Autonomy tick (`control.autonomy.Autonomy.step`)\n")
    print(f"`.venv/bin/python bench/bench_autonomy.py --ticks {args.ticks}` "
          f"({2 * args.ticks} ticks per row; goal: median ≤ 0.2 ms)\n")  # fmt: skip
    print("| grid / actions | policy | median ms | p99 ms | align median | approach median |")
    print("|---|---|---|---|---|---|")
    print("\n".join(rows))


if __name__ == "__main__":
    main()
