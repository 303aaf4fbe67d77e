"""Tabular baselines: Q-learning, SARSA, and their multi-objective versions MOQ and MOSARSA.

Each update rule is a small pure function on numpy arrays, written in the subset of Python
that numba compiles, so ``sim`` can jit the very same functions for its fast loops while
``control`` itself imports numpy only.

Randomness is passed in as uniforms: ``u_eps`` decides exploration and ``u_act`` picks the
action (a random action when exploring, or one of the tied best actions). Ties are values
within ``tie_tol`` of the best, so a zero-initialised agent does not stall on the first
index, and MOQ (which sums per-objective tables) breaks ties exactly as Q-learning does.

With linear weights, MOQ is Q-learning on the scalarised reward: Σ_k w_k Q_k obeys the
Q-learning recursion because every Q_k bootstraps from the same a* = argmax_a SQ(s', a).
MOSARSA relates to SARSA the same way.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = [
    "ALGORITHMS",
    "TabularConfig",
    "argmax_ties",
    "best_scalarised_action",
    "dot",
    "epsilon_greedy",
    "greedy_policy",
    "moq_update",
    "mosarsa_update",
    "q_update",
    "sarsa_update",
    "scalarised",
    "scalarised_into",
]

ALGORITHMS = ("q", "sarsa", "moq", "mosarsa")

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class TabularConfig:
    """Hyperparameters shared by the four tabular learners."""

    alpha: float = 0.1
    gamma: float = 0.95
    epsilon: float = 0.1
    tie_tol: float = 1e-9

    def __post_init__(self) -> None:
        if not 0.0 < self.alpha <= 1.0:
            raise ValueError(f"alpha (learning rate) must be in (0, 1], got {self.alpha}")
        if not 0.0 <= self.gamma < 1.0:
            raise ValueError(f"gamma (discount) must be in [0, 1), got {self.gamma}")
        if not 0.0 <= self.epsilon <= 1.0:
            raise ValueError(f"epsilon must be in [0, 1], got {self.epsilon}")
        if not self.tie_tol >= 0.0:
            raise ValueError(f"tie_tol must be non-negative, got {self.tie_tol}")


def argmax_ties(values: FloatArray, u: float, tie_tol: float) -> int:
    """Index of a best value; ``u`` in [0, 1) picks uniformly among values within tie_tol."""
    n = int(values.shape[0])
    best = values[0]
    for j in range(1, n):
        if values[j] > best:
            best = values[j]
    count = 0
    for j in range(n):
        if values[j] >= best - tie_tol:
            count += 1
    pick = min(int(u * count), count - 1)
    for j in range(n):
        if values[j] >= best - tie_tol:
            if pick == 0:
                return j
            pick -= 1
    return n - 1  # unreachable for finite values


def epsilon_greedy(
    values: FloatArray, u_eps: float, u_act: float, epsilon: float, tie_tol: float
) -> int:
    """ε-greedy on ``values``: with probability ε a uniform action, else a best one."""
    n = int(values.shape[0])
    if u_eps < epsilon:
        return min(int(u_act * n), n - 1)
    return argmax_ties(values, u_act, tie_tol)


def dot(x: FloatArray, y: FloatArray) -> float:
    """Σ_k x_k y_k for two 1-D arrays (a loop numba compiles without BLAS)."""
    acc = 0.0
    for k in range(x.shape[0]):
        acc += x[k] * y[k]
    return acc


def scalarised_into(qk_s: FloatArray, weights: FloatArray, out: FloatArray) -> FloatArray:
    """SQ(s, ·) = Σ_k w_k Q_k(s, ·) for one state's (A, K) slice, written into ``out``."""
    n_a, n_k = qk_s.shape
    for a in range(n_a):
        acc = 0.0
        for k in range(n_k):
            acc += weights[k] * qk_s[a, k]
        out[a] = acc
    return out


def scalarised(qk_s: FloatArray, weights: FloatArray) -> FloatArray:
    """SQ(s, ·) as a new array."""
    return scalarised_into(qk_s, weights, np.zeros(qk_s.shape[0]))


def q_update(
    q: FloatArray, s: int, a: int, r: float, s2: int, terminal: bool, alpha: float, gamma: float
) -> None:
    """Q(s,a) += α (r + γ max_a' Q(s',a') - Q(s,a)); no bootstrap from a terminal s'."""
    target = r
    if not terminal:
        target += gamma * np.max(q[s2])
    q[s, a] += alpha * (target - q[s, a])


def sarsa_update(
    q: FloatArray,
    s: int,
    a: int,
    r: float,
    s2: int,
    a2: int,
    terminal: bool,
    alpha: float,
    gamma: float,
) -> None:
    """Q(s,a) += α (r + γ Q(s',a') - Q(s,a)) with a' the next action actually taken."""
    target = r
    if not terminal:
        target += gamma * q[s2, a2]
    q[s, a] += alpha * (target - q[s, a])


def _vector_update(
    qk: FloatArray,
    s: int,
    a: int,
    r: FloatArray,
    s2: int,
    a2: int,
    terminal: bool,
    alpha: float,
    gamma: float,
) -> None:
    for k in range(qk.shape[2]):
        target = r[k]
        if not terminal:
            target += gamma * qk[s2, a2, k]
        qk[s, a, k] += alpha * (target - qk[s, a, k])


def best_scalarised_action(qk_s: FloatArray, weights: FloatArray, tie_tol: float) -> int:
    """``argmax_ties(scalarised(qk_s, weights), 0.0, tie_tol)`` without building the row."""
    n_a = int(qk_s.shape[0])
    best = dot(qk_s[0], weights)
    for a in range(1, n_a):
        best = max(best, dot(qk_s[a], weights))
    for a in range(n_a):
        if dot(qk_s[a], weights) >= best - tie_tol:
            return a
    return n_a - 1


def moq_update(
    qk: FloatArray,
    weights: FloatArray,
    s: int,
    a: int,
    r: FloatArray,
    s2: int,
    terminal: bool,
    alpha: float,
    gamma: float,
    tie_tol: float,
) -> None:
    """Every Q_k moves towards r_k + γ Q_k(s', a*), a* = argmax SQ(s', ·) (first of the ties).

    Which tied a* is used does not change Σ_k w_k Q_k, so the scalarised table follows
    Q-learning exactly; the first index keeps the rule deterministic.
    """
    a_star = best_scalarised_action(qk[s2], weights, tie_tol)
    _vector_update(qk, s, a, r, s2, a_star, terminal, alpha, gamma)


def mosarsa_update(
    qk: FloatArray,
    s: int,
    a: int,
    r: FloatArray,
    s2: int,
    a2: int,
    terminal: bool,
    alpha: float,
    gamma: float,
) -> None:
    """Every Q_k moves towards r_k + γ Q_k(s', a') with a' the next action actually taken."""
    _vector_update(qk, s, a, r, s2, a2, terminal, alpha, gamma)


def greedy_policy(values: FloatArray, tie_tol: float = 1e-9) -> npt.NDArray[np.int64]:
    """Deterministic greedy policy (S,) from an (S, A) table: first action among the ties."""
    best = values.max(axis=1, keepdims=True)
    out: npt.NDArray[np.int64] = np.argmax(values >= best - tie_tol, axis=1).astype(np.int64)
    return out
