"""The whole front by an outer loop over weights, checked against the exact front.

For each run, a learner is trained on a sequence of weight vectors that walks the simplex
lattice (ordered by the first weight, alternating direction, so that neighbours mostly
follow each other). Three starts per weight (``warm``):

- ``"full"``: from the tables the previous weight ended with; GPFMORL's scalarised critic is
  rebuilt from its per-objective critics for the new weights (``v = Σ_k w_k V_k``), MOQ and
  MOSARSA keep their per-objective tables (the weights enter only when acting);
- ``"critic"``: as ``"full"`` for the critics, but GPFMORL's actor starts afresh (a sharp
  actor carried over locks in the previous weight's route); the same as ``"full"`` for
  the tabular learners, which have no actor;
- ``"cold"``: every weight from the learner's initial tables.

Weights are scaled so that their largest entry is 1, the study's scale (with three
divisions the lattice's centre is the study's (1, 1, 1)); scaling changes no optimal policy.

Each final greedy policy is evaluated exactly on the transition table (its start value
vector) and compared with the exact convex coverage set (:mod:`sim.gridworld.front`):
its *regret* is ``max_{v ∈ CCS} w · v - w · V^π``; a weight is *solved* when that is within
``tolerance`` (2 %) of the optimum, as the study's convergence criterion. Policies are
grouped into *families* by the hills their most likely path crosses (the thesis's blue:
only the small hill 43; red: the tall hill 34–36; green: none).
"""

from __future__ import annotations

import itertools
from collections import Counter
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from sim.gridworld.front import Front, convex_coverage_set, non_dominated
from sim.gridworld.learn import LearnerSpec, init_arrays, run_single
from sim.gridworld.solver import evaluate_vectors, greedy_path
from sim.gridworld.world import TransitionTable

__all__ = ["SCHEMA", "WARM_STARTS", "FrontStudy", "family", "learn_front", "weight_lattice"]

SCHEMA = "helipad.gridworld.front/1"
WARM_STARTS = ("critic", "full", "cold")
FloatArray = npt.NDArray[np.float64]


def weight_lattice(n_objectives: int, divisions: int) -> FloatArray:
    """Every weight ``w = c / divisions`` with whole ``c ≥ 0``, ``Σ c = divisions``, ordered
    by ``c_1`` (descending) and then alternately ascending and descending, scaled so that
    the largest entry is 1. (K = 3, divisions 4: 15 weights.)"""
    if n_objectives < 1 or divisions < 1:
        raise ValueError("need at least one objective and one division")
    points = [
        c for c in itertools.product(range(divisions + 1), repeat=n_objectives)
        if sum(c) == divisions
    ]  # fmt: skip
    ordered: list[tuple[int, ...]] = []
    for first in range(divisions, -1, -1):  # snake: alternate the direction of each row
        row = sorted((p for p in points if p[0] == first), reverse=(divisions - first) % 2 == 1)
        ordered += row
    w = np.array(ordered, dtype=np.float64)
    out: FloatArray = w / w.max(axis=1, keepdims=True)
    return out


def family(path: Sequence[int], hills: Sequence[tuple[int, float]], goal: int) -> str:
    """A route's family by the hills its path crosses: 'around', 'over 43', …"""
    if not path or path[-1] != goal:
        return "never arrives"
    if not hills:
        return "reaches the helipad"
    crossed = sorted({s for s in path} & {h for h, _ in hills})
    return "around the hills" if not crossed else "over " + ", ".join(map(str, crossed))


@dataclass(frozen=True)
class FrontStudy:
    """One front-learning run's settings."""

    spec: LearnerSpec
    divisions: int = 4
    runs: int = 10
    episodes: int = 300
    seed: int = 0
    warm: str = "critic"
    tolerance: float = 0.02

    def __post_init__(self) -> None:
        if self.warm not in WARM_STARTS:
            raise ValueError(f"warm must be one of {', '.join(WARM_STARTS)}, got {self.warm!r}")
        for name in ("divisions", "runs", "episodes"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be a positive whole number")


def _warm(study: FrontStudy, arrays: dict[str, FloatArray], w: FloatArray) -> None:
    spec = study.spec
    if spec.family == "gpfmorl" and spec.gpfmorl.structure == "canonical":
        arrays["v"][:] = arrays["vk"] @ w
    if spec.family == "gpfmorl" and study.warm == "critic":
        arrays["w"][:] = 0.0


def _exact_record(table: TransitionTable, front: Front) -> dict[str, Any]:
    cfg = table.config
    return {
        "solves": front.solves,
        "points": [
            {
                "value": p.value.tolist(),
                "weights": p.weights.tolist(),
                "path": p.path,
                "family": family(p.path, cfg.hills, cfg.goal),
            }
            for p in front.points
        ],
    }


def learn_front(table: TransitionTable, study: FrontStudy) -> dict[str, Any]:
    """Train over the weight lattice and compare with the exact front; a JSON-able record."""
    cfg = table.config
    k = cfg.n_objectives
    front = convex_coverage_set(table)
    lattice = weight_lattice(k, study.divisions)
    seeds = np.random.SeedSequence(study.seed).spawn(study.runs)
    policies = np.zeros((study.runs, lattice.shape[0], table.n_states), dtype=np.int64)
    for r, child in enumerate(seeds):
        rng = np.random.default_rng(child)
        arrays: dict[str, FloatArray] | None = None
        for i, w in enumerate(lattice):
            if arrays is None or study.warm == "cold":
                arrays = init_arrays(table.n_states, table.n_actions, k, study.spec)
            else:
                _warm(study, arrays, w)
            result = run_single(table, w, study.spec, study.episodes, rng, arrays)
            policies[r, i] = result.greedy[-1]
    values = evaluate_vectors(table, policies.reshape(-1, table.n_states))[:, table.start]
    values = values.reshape(study.runs, lattice.shape[0], k)
    per_weight = []
    learned_paths: Counter[tuple[int, ...]] = Counter()
    for i, w in enumerate(lattice):
        best, point = front.best(w)
        got = values[:, i] @ w
        regret = best - got
        solved = got >= best - study.tolerance * abs(best)
        paths = Counter(tuple(greedy_path(table, policies[r, i])) for r in range(study.runs))
        learned_paths.update(paths)
        per_weight.append(
            {
                "weights": w.tolist(),
                "optimum": best,
                "optimal_path": point.path,
                "regret_mean": float(regret.mean()),
                "solved_fraction": float(solved.mean()),
                "value_mean": values[:, i].mean(axis=0).tolist(),
                "paths": [
                    {"path": list(p), "runs": n, "family": family(p, cfg.hills, cfg.goal)}
                    for p, n in paths.most_common()
                ],
            }
        )
    flat = values.reshape(-1, k)
    keep = non_dominated(flat)
    exact = front.values
    matched = sorted(
        {int(np.argmin(np.abs(exact - v).max(axis=1))) for v in flat
         if np.min(np.abs(exact - v).max(axis=1)) < 1e-9}
    )  # fmt: skip
    exact_families = Counter(family(p.path, cfg.hills, cfg.goal) for p in front.points)
    learned_families = Counter(
        family(list(p), cfg.hills, cfg.goal) for p in learned_paths.elements()
    )
    return {
        "schema": SCHEMA,
        "world": cfg.to_dict(),
        "objectives": list(cfg.objective_names),
        "gamma": cfg.discount,
        "algorithm": study.spec.algorithm,
        "hyperparameters": study.spec.hyperparameters(),
        "divisions": study.divisions,
        "runs": study.runs,
        "episodes_per_weight": study.episodes,
        "seed": study.seed,
        "warm": study.warm,
        "tolerance": study.tolerance,
        "exact": _exact_record(table, front),
        "per_weight": per_weight,
        "summary": {
            "weights": int(lattice.shape[0]),
            "regret_mean": float(np.mean([p["regret_mean"] for p in per_weight])),
            "solved_fraction": float(np.mean([p["solved_fraction"] for p in per_weight])),
            "exact_points": int(exact.shape[0]),
            "exact_points_recovered": len(matched),
            "exact_families": dict(exact_families),
            "learned_families": dict(learned_families),
            "learned_non_dominated": flat[keep].tolist(),
        },
    }
