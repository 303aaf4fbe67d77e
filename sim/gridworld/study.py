"""The grid-world study: every learner, the same budgets and seeds, exact convergence.

Run ``r`` of every learner draws from the same child seed ``SeedSequence(seed).spawn(runs)[r]``.
After each episode the learner's greedy policy is evaluated exactly on the transition
table; a run *converges* if, from some episode to the end, that value stays within
``tolerance`` (2 %) of V*. Returns are undiscounted sums per episode; "final" figures
average the last tenth of the episodes.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np
import numpy.typing as npt

from sim.gridworld.learn import ALGORITHMS, LearnerSpec, RunResult, run_single, run_threads
from sim.gridworld.solver import evaluate_policies, greedy_path, solve
from sim.gridworld.world import GridWorldConfig, TransitionTable, build_table

__all__ = ["SCHEMA", "StudyConfig", "convergence", "run_study", "summarise"]

SCHEMA = "helipad.gridworld.compare/1"
FloatArray = npt.NDArray[np.float64]
Progress = Callable[[str, int], None]  # (algorithm, runs just finished)


@dataclass(frozen=True)
class StudyConfig:
    """One setting of the study."""

    world: GridWorldConfig
    weights: tuple[float, ...]
    runs: int = 100
    episodes: int = 300
    seed: int = 0
    algorithms: tuple[str, ...] = ALGORITHMS
    specs: dict[str, LearnerSpec] = field(default_factory=dict)
    engine: Literal["threads", "loop"] = "threads"
    tolerance: float = 0.02

    def __post_init__(self) -> None:
        if self.runs < 1:
            raise ValueError(f"runs must be a positive whole number, got {self.runs}")
        if self.episodes < 1:
            raise ValueError(f"episodes must be a positive whole number, got {self.episodes}")
        if len(self.weights) != self.world.n_objectives:
            raise ValueError(
                f"{self.world.name} has {self.world.n_objectives} objectives "
                f"({', '.join(self.world.objective_names)}); got {len(self.weights)} weights"
            )
        if any(not np.isfinite(w) or w < 0 for w in self.weights):
            raise ValueError(f"weights must be finite and non-negative, got {self.weights}")
        unknown = [a for a in self.algorithms if a not in ALGORITHMS]
        if unknown:
            raise ValueError(f"unknown algorithm(s) {unknown}; choose from {ALGORITHMS}")

    def spec(self, algorithm: str) -> LearnerSpec:
        return self.specs.get(algorithm, LearnerSpec(algorithm))


def convergence(values: FloatArray, v_star: float, tolerance: float) -> npt.NDArray[np.int64]:
    """Per run, the first episode (0-based) from which every value is within tolerance of V*.

    ``values`` is (runs, episodes); runs that never settle get -1.
    """
    ok = values >= v_star - tolerance * abs(v_star)
    settled = np.flip(np.logical_and.accumulate(np.flip(ok, axis=1), axis=1), axis=1)
    first = np.argmax(settled, axis=1)
    out: npt.NDArray[np.int64] = np.where(settled.any(axis=1), first, -1).astype(np.int64)
    return out


def _band(x: FloatArray) -> dict[str, list[float]]:
    """Per-episode mean and 10th–90th percentile band over runs (6 decimals)."""
    return {
        "mean": np.round(np.mean(x, axis=0), 6).tolist(),
        "lo": np.round(np.percentile(x, 10, axis=0), 6).tolist(),
        "hi": np.round(np.percentile(x, 90, axis=0), 6).tolist(),
    }


def summarise(
    cfg: StudyConfig,
    table: TransitionTable,
    results: Sequence[RunResult],
    v_star: float,
    wall_s: float,
) -> dict[str, Any]:
    """The per-algorithm record of the study's JSON."""
    w = np.asarray(cfg.weights)
    steps = np.stack([r.steps for r in results]).astype(np.float64)  # (R, E)
    returns = np.stack([r.returns for r in results])  # (R, E, K)
    greedy = np.stack([r.greedy for r in results])  # (R, E, S)
    n_runs, n_eps = steps.shape
    values = evaluate_policies(table, w, greedy.reshape(n_runs * n_eps, -1))[:, table.start]
    values = values.reshape(n_runs, n_eps)
    first = convergence(values, v_star, cfg.tolerance)
    tail = max(1, n_eps // 10)
    hits = -returns[:, :, 1].sum(axis=1) / abs(cfg.world.boundary_reward)
    paths = Counter(tuple(greedy_path(table, g.astype(np.int64))) for g in greedy[:, -1])
    converged = first >= 0
    return {
        "converged_fraction": float(converged.mean()),
        "median_episodes_to_converge": (
            float(np.median(first[converged] + 1)) if converged.any() else None
        ),
        "final_steps_mean": float(steps[:, -tail:].mean()),
        "final_return_vector": returns[:, -tail:].mean(axis=(0, 1)).tolist(),
        "final_greedy_value_mean": float(values[:, -1].mean()),
        "boundary_hits_mean": float(hits.mean()),
        "wall_s": round(wall_s, 3),
        "curves": {
            "steps": _band(steps),
            "scalarised_return": _band(returns @ w),
            "greedy_value": _band(values),
            "objective_returns": {
                name: _band(returns[:, :, k]) for k, name in enumerate(cfg.world.objective_names)
            },
        },
        "greedy_paths": [{"path": list(p), "runs": n} for p, n in paths.most_common()],
    }


def _train(
    cfg: StudyConfig, table: TransitionTable, algorithm: str, progress: Progress | None
) -> list[RunResult]:
    w = np.asarray(cfg.weights, dtype=np.float64)
    seeds = np.random.SeedSequence(cfg.seed).spawn(cfg.runs)
    rngs = [np.random.default_rng(s) for s in seeds]
    spec = cfg.spec(algorithm)
    if cfg.engine == "threads":
        results = run_threads(table, w, spec, cfg.episodes, rngs)
        if progress is not None:
            progress(algorithm, cfg.runs)
        return results
    results = []
    for rng in rngs:
        results.append(run_single(table, w, spec, cfg.episodes, rng))
        if progress is not None:
            progress(algorithm, 1)
    return results


def run_study(
    cfg: StudyConfig, clock: Callable[[], float], progress: Progress | None = None
) -> dict[str, Any]:
    """Train every learner of ``cfg`` and return the study's JSON-able record.

    ``clock`` (e.g. ``time.perf_counter``) times each learner's training for ``wall_s``.
    """
    table = build_table(cfg.world)
    w = np.asarray(cfg.weights, dtype=np.float64)
    optimal = solve(table, w)
    v_star = optimal.value_at_start
    algorithms: dict[str, Any] = {}
    for algorithm in cfg.algorithms:
        t0 = clock()
        results = _train(cfg, table, algorithm, progress)
        record = summarise(cfg, table, results, v_star, clock() - t0)
        record["hyperparameters"] = cfg.spec(algorithm).hyperparameters()
        algorithms[algorithm] = record
    return {
        "schema": SCHEMA,
        "world": cfg.world.to_dict(),
        "weights": list(cfg.weights),
        "objectives": list(cfg.world.objective_names),
        "runs": cfg.runs,
        "episodes": cfg.episodes,
        "seed": cfg.seed,
        "engine": cfg.engine,
        "tolerance": cfg.tolerance,
        "optimal": {"value": v_star, "path": optimal.path, "moves": optimal.moves},
        "algorithms": algorithms,
    }
