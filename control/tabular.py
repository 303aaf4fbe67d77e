"""Tabular baselines: Q-learning, SARSA, their multi-objective versions MOQ and MOSARSA, and
Watkins's Q(λ) and SARSA(λ) (eligibility traces).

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

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = [
    "ALGORITHMS",
    "TabularConfig",
    "argmax_ties",
    "best_scalarised_action",
    "check_floor",
    "count_transition",
    "dot",
    "epsilon_greedy",
    "floor_probability",
    "greedy_policy",
    "model_q_into",
    "model_target",
    "moq_update",
    "mosarsa_update",
    "new_model",
    "plan_q_into",
    "q_lambda_update",
    "q_update",
    "sarsa_lambda_update",
    "sarsa_update",
    "scalarised",
    "scalarised_into",
]

ALGORITHMS = ("q", "sarsa", "moq", "mosarsa")
TRACES = ("replacing", "accumulating")

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class TabularConfig:
    """Hyperparameters shared by the four tabular learners."""

    alpha: float = 0.1
    gamma: float = 0.95
    epsilon: float = 0.1
    tie_tol: float = 1e-9
    # Beyond the plain learners (off by default), the help GPFMORL's planning variant gets,
    # for Q-learning and SARSA: Dyna-style planning on the learned model (after each step
    # the state just left is re-planned, Q(s, a) = Σ p̂(s' | s, a) (w · r̄ + γ V(s')) with
    # V(s') = max Q(s', ·) for Q-learning and its ε-greedy expectation for SARSA, an action
    # never tried worth ``untried``; after each episode ``planning_sweeps`` passes over every
    # state), and the exploration floor: a uniform action with probability floor · N / (N +
    # n(s)) in a state visited n(s) times (N = floor_visits).
    planning: bool = False
    planning_sweeps: int = 1
    untried: float = 0.0
    exploration_floor: float = 0.0
    floor_visits: float = 100.0
    # Eligibility traces (λ = trace_decay, off at 0): Q-learning becomes Watkins's Q(λ) and
    # SARSA becomes SARSA(λ); every visited (s, a) keeps a trace that decays by γλ a step, so
    # one TD error updates every recent pair. ``traces`` "replacing" sets a visited pair's
    # trace to 1, "accumulating" adds 1 to it.
    trace_decay: float = 0.0
    traces: str = "replacing"

    def __post_init__(self) -> None:
        if not 0.0 <= self.trace_decay <= 1.0:
            raise ValueError(f"trace_decay must be in [0, 1], got {self.trace_decay}")
        if self.traces not in TRACES:
            raise ValueError(f"traces must be one of {', '.join(TRACES)}, got {self.traces!r}")
        if not 0 <= self.planning_sweeps <= 100:
            raise ValueError(f"planning_sweeps must be in [0, 100], got {self.planning_sweeps}")
        if not np.isfinite(self.untried):
            raise ValueError(f"untried must be a finite number, got {self.untried}")
        check_floor(self.exploration_floor, self.floor_visits)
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


def _trace_step(
    q: FloatArray, e: FloatArray, s: int, a: int, delta: float, alpha: float, decay: float,
    accumulating: bool,
) -> None:  # fmt: skip
    """Mark (s, a) in the traces ``e`` (set to 1, or add 1 if ``accumulating``), move every
    pair by α δ e, then decay every trace by ``decay`` (γλ)."""
    if accumulating:
        e[s, a] += 1.0
    else:
        e[s, a] = 1.0
    n_s, n_a = q.shape
    for i in range(n_s):
        for j in range(n_a):
            if e[i, j] != 0.0:
                q[i, j] += alpha * delta * e[i, j]
                e[i, j] *= decay


def q_lambda_update(
    q: FloatArray, e: FloatArray, s: int, a: int, r: float, s2: int, terminal: bool,
    alpha: float, gamma: float, lam: float, accumulating: bool, tie_tol: float,
) -> None:  # fmt: skip
    """One step of Watkins's Q(λ): δ = r + γ max_a' Q(s', a') - Q(s, a) moves every pair by
    α δ e(s, a) after (s, a) is marked. The traces follow the greedy policy only: if a is
    not greedy in s (not within ``tie_tol`` of max Q(s, ·)), every older trace is cut to 0
    first, since the return from then on no longer follows the greedy policy. The caller
    zeroes ``e`` at the start of an episode. With λ = 0 this is :func:`q_update`."""
    best = q[s, 0]
    for j in range(1, q.shape[1]):
        best = max(best, q[s, j])
    if q[s, a] < best - tie_tol:
        e[:, :] = 0.0
    target = r
    if not terminal:
        target += gamma * np.max(q[s2])
    _trace_step(q, e, s, a, target - q[s, a], alpha, gamma * lam, accumulating)


def sarsa_lambda_update(
    q: FloatArray, e: FloatArray, s: int, a: int, r: float, s2: int, a2: int, terminal: bool,
    alpha: float, gamma: float, lam: float, accumulating: bool,
) -> None:  # fmt: skip
    """One step of SARSA(λ): δ = r + γ Q(s', a') - Q(s, a) moves every pair by α δ e(s, a)
    after (s, a) is marked. The caller zeroes ``e`` at the start of an episode. With λ = 0
    this is :func:`sarsa_update`."""
    target = r
    if not terminal:
        target += gamma * q[s2, a2]
    _trace_step(q, e, s, a, target - q[s, a], alpha, gamma * lam, accumulating)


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


# --- the learned model and planning on it (shared with GPFMORL's planning variant) ------


def check_floor(floor: float, floor_visits: float) -> None:
    """The exploration floor's settings, as every learner that has one takes them."""
    if not 0.0 <= floor <= 1.0:
        raise ValueError(f"exploration_floor must be in [0, 1], got {floor}")
    if not (floor_visits > 0.0 and math.isfinite(floor_visits)):
        raise ValueError(f"floor_visits must be a positive number, got {floor_visits}")


def floor_probability(floor: float, floor_visits: float, visits: float) -> float:
    """The exploration floor's chance of a uniform action after ``visits`` visits."""
    return floor * floor_visits / (floor_visits + visits)


MODEL_SUCCESSORS = 8  # distinct next states the learned model keeps per (s, a)


Model = tuple[npt.NDArray[np.int64], FloatArray, FloatArray, FloatArray]


def new_model(
    n_states: int, n_actions: int, n_obj: int, successors: int = MODEL_SUCCESSORS
) -> Model:
    """An empty learned model ``(succ, counts, reward_sums, ended)``: per (s, a) up to
    ``successors`` next states ``succ`` (-1: free), their ``counts`` and ``reward_sums``;
    ``ended[s'] = 1`` once s' has ended an episode."""
    return (
        np.full((n_states, n_actions, successors), -1, dtype=np.int64),
        np.zeros((n_states, n_actions, successors)),
        np.zeros((n_states, n_actions, successors, n_obj)),
        np.zeros(n_states),
    )


def count_transition(model: Model, s: int, a: int, r: FloatArray, s2: int, terminal: bool) -> None:
    """The learned model counts the transition (s, a) → s' with reward vector r."""
    succ, counts, reward_sums, ended = model
    m = 0
    while m < succ.shape[2] and succ[s, a, m] != s2 and succ[s, a, m] != -1:
        m += 1
    if m == succ.shape[2]:
        raise ValueError("more distinct next states of one (s, a) than the model keeps")
    succ[s, a, m] = s2
    counts[s, a, m] += 1.0
    for k in range(r.shape[0]):
        reward_sums[s, a, m, k] += r[k]
    if terminal:
        ended[s2] = 1.0


def _successor_value(v: FloatArray, q: FloatArray, j: int, mode: int, epsilon: float) -> float:
    """V(s'): the critic's ``v[j]`` (mode 0), max Q(s', ·) (1) or its ε-greedy mean (2)."""
    if mode == 0:
        return float(v[j])
    best = q[j, 0]
    total = 0.0
    for a in range(q.shape[1]):
        best = max(best, q[j, a])
        total += q[j, a]
    if mode == 1:
        return float(best)
    return float((1.0 - epsilon) * best + epsilon * total / q.shape[1])


def model_target(
    v: FloatArray,
    q: FloatArray,
    mode: int,
    epsilon: float,
    model: Model,
    weights: FloatArray,
    s: int,
    a: int,
    gamma: float,
) -> tuple[float, float]:
    """(n(s, a), Q̂(s, a)): Σ_{s'} p̂(s' | s, a) (w · r̄ + γ (1 - ended(s')) V(s')) under the
    learned model, V as :func:`_successor_value` says (Q̂ 0 when n is 0)."""
    succ, counts, reward_sums, ended = model
    total = 0.0
    target = 0.0
    for m in range(succ.shape[2]):
        j = succ[s, a, m]
        if j < 0:
            break
        c = counts[s, a, m]
        total += c
        target += dot(weights, reward_sums[s, a, m])
        if ended[j] == 0.0:
            target += c * gamma * _successor_value(v, q, j, mode, epsilon)
    if total == 0.0:
        return 0.0, 0.0
    return total, target / total


def model_q_into(
    v: FloatArray, q: FloatArray, mode: int, epsilon: float, model: Model, weights: FloatArray,
    s: int, gamma: float, untried: float, out: FloatArray,
) -> bool:  # fmt: skip
    """Q̂(s, ·) (:func:`model_target`), ``untried`` for an action never taken in s. False
    (``out`` untouched) for a state never left."""
    seen = False
    for a in range(model[0].shape[1]):
        n, value = model_target(v, q, mode, epsilon, model, weights, s, a, gamma)
        if n > 0.0:
            if not seen:
                for b in range(a):
                    out[b] = untried
            seen = True
            out[a] = value
        else:
            out[a] = untried
    return seen


def plan_q_into(
    q: FloatArray,
    model: Model,
    weights: FloatArray,
    s: int,
    gamma: float,
    untried: float,
    sarsa: bool,
    epsilon: float,
    out: FloatArray,
) -> None:
    """One Dyna planning step at s: Q(s, ·) = Q̂(s, ·) under the model, bootstrapping from
    max Q (Q-learning) or the ε-greedy expectation (``sarsa``)."""
    mode = 2 if sarsa else 1
    if model_q_into(q[:, 0], q, mode, epsilon, model, weights, s, gamma, untried, out):
        for a in range(q.shape[1]):
            q[s, a] = out[a]
