"""How much data a learner needs: the certainty-equivalence bound of the study's criterion.

Any tabular learner (model-free or model-based) decides from samples of the transitions.
Give it the best case: ``samples`` draws of *every* (state, action), the model those
counts estimate solved exactly, and its greedy policy evaluated on the true world. The
fraction of ``trials`` whose policy is within ``tolerance`` of V* at the start is what the
study's convergence criterion can reach from that much data. A learner that has run E
episodes has seen each state at most about E times, and most (state, action) pairs far
fewer, so this fraction at ``samples`` ≈ E bounds what it can be expected to reach.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import numpy.typing as npt

from sim.gridworld.solver import evaluate_policy, solve
from sim.gridworld.world import TransitionTable

__all__ = ["certainty_equivalence", "sampled_table"]

FloatArray = npt.NDArray[np.float64]


def sampled_table(
    table: TransitionTable, samples: int, rng: np.random.Generator
) -> TransitionTable:
    """The world as ``samples`` draws of every (s, a) estimate it: the same outcomes, with
    their observed frequencies as probabilities."""
    prob = np.zeros_like(table.prob)
    for s in range(table.n_states):
        for a in range(table.n_actions):
            p = table.prob[s, a]
            prob[s, a] = rng.multinomial(samples, p / p.sum()) / samples
    return dataclasses.replace(table, prob=prob, cum_prob=np.cumsum(prob, axis=2))


def certainty_equivalence(
    table: TransitionTable,
    weights: FloatArray,
    samples: int,
    trials: int,
    seed: int,
    tolerance: float = 0.02,
) -> float:
    """The fraction of ``trials`` whose certainty-equivalent policy from ``samples`` draws
    of every (s, a) is within ``tolerance`` of V* at the start (the study's criterion)."""
    if samples < 1 or trials < 1:
        raise ValueError("samples and trials must be positive whole numbers")
    w = np.asarray(weights, dtype=np.float64)
    v_star = solve(table, w).value_at_start
    rng = np.random.default_rng(seed)
    hits = 0
    for _ in range(trials):
        policy = solve(sampled_table(table, samples, rng), w).policy
        value = float(evaluate_policy(table, w, policy)[table.start])
        hits += value >= v_star - tolerance * abs(v_star)
    return hits / trials
