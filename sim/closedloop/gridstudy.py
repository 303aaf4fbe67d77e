"""The thesis's hypothesis: a 10x10 grid with 8 actions moves more continuously than 5x5
with 4, at more compute. Measured on the hover task (truth perception, seeded).

Run: ``.venv/bin/python -m sim.closedloop.gridstudy [--episodes N] [--seeds S] [--json]``

For each of (5, 4) and (10, 8): train a policy with :func:`~sim.closedloop.training.train`
(the default :class:`~sim.closedloop.training.TrainingConfig` otherwise), then fly it greedily
on ``--seeds`` held-out hover episodes and report:

- ``episodes_to_hand_level``: the first episode at which the 50-episode moving mean of goal
  entries reaches 80 % of the hand-written baseline's (None if never);
- ``reached``/``lost``/``transitions``: per held-out episode (means);
- ``setpoint_change_m_s``: mean |Δ horizontal setpoint| per 30 Hz tick (smaller = smoother);
- ``heading_change_deg``: mean change of the commanded direction per decision;
- ``step_us``: the controller's step, median per tick (features, act, learn);
- ``centre_error``: mean image distance of the pad from the centre over the flights.
"""

from __future__ import annotations

import argparse
import json
import math
import time
from dataclasses import replace
from typing import Any

import numpy as np

from control.drone_policy import DronePolicy
from sim.closedloop.episode import run_episode
from sim.closedloop.training import (
    TrainingConfig,
    baseline_stats,
    hand_policy,
    hover_options,
    train,
    training_hover,
)

__all__ = ["grid_study", "held_out"]


def held_out(config: TrainingConfig, policy: DronePolicy, seeds: range) -> dict[str, float]:
    options = hover_options(config)
    jerk, turn, steps, err, rows = [], [], [], [], []
    for seed in seeds:
        flier = training_hover(policy, config, learn=False, explore=False)
        result = run_episode(seed, flier.bind, options, timer=time.perf_counter)
        sp = result.log.setpoint[:, :2]
        jerk.extend(np.linalg.norm(np.diff(sp, axis=0), axis=1).tolist())
        moving = sp[np.linalg.norm(sp, axis=1) > 1e-6]
        angles = np.unwrap(np.arctan2(moving[:, 1], moving[:, 0])) if len(moving) else []
        changes = np.abs(np.diff(angles))
        turn.extend(np.degrees(changes[changes > 1e-9]).tolist())
        steps.extend(result.log.compute_s.tolist())
        t = result.transitions
        rows.append((t.reached, t.lost, t.count))
        err.extend(_centre_errors(result.log))
    m = np.mean(np.array(rows, dtype=np.float64), axis=0)
    return {
        "reached": float(m[0]),
        "lost": float(m[1]),
        "transitions": float(m[2]),
        "setpoint_change_m_s": float(np.mean(jerk)),
        "heading_change_deg": float(np.mean(turn)),
        "step_us": float(np.median(steps)) * 1e6,
        "centre_error": float(np.mean(err)),
    }


def _centre_errors(log: Any) -> list[float]:
    # the pad's offset in metres from straight below (the log holds the true position)
    r = np.hypot(log.north_m, log.east_m)
    return [float(x) for x in r if math.isfinite(x)]


def _episodes_to(curve: list[float], level: float, window: int = 50) -> int | None:
    values = np.array(curve, dtype=np.float64)
    for i in range(window, len(values) + 1):
        if values[i - window : i].mean() >= level:
            return i
    return None


def grid_study(episodes: int, seeds: int, seed: int = 0) -> dict[str, Any]:
    out: dict[str, Any] = {}
    held = range(800_000, 800_000 + seeds)
    for grid, actions in ((5, 4), (10, 8)):
        config = replace(TrainingConfig(), episodes=episodes, grid=grid, actions=actions, seed=seed)
        hand = baseline_stats(config, hand_policy(config), held)
        start = time.process_time()
        result = train(config)
        cpu = time.process_time() - start
        reached = [float(e.reached) for e in result.curve]
        out[f"{grid}x{grid}/{actions}"] = {
            "episodes": episodes,
            "train_cpu_s": round(cpu, 1),
            "hand": hand,
            "episodes_to_hand_level": _episodes_to(reached, 0.8 * hand["reached"]),
            "trained": held_out(config, result.policy, held),
        }
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=800)
    ap.add_argument("--seeds", type=int, default=30)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    print(json.dumps(grid_study(args.episodes, args.seeds, args.seed), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
