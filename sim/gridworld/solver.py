"""Exact planning on a grid world's transition table: value iteration and policy evaluation.

Values are expected discounted sums of the scalarised reward, ``V = Σ_t γ^t w·r_{t+1}``,
with terminal states worth 0. Policy evaluation solves the linear system
``(I - γ P_π) V = r_π`` exactly (no step cap: the discounted infinite-horizon value).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from threadpoolctl import ThreadpoolController

from sim.gridworld.world import TransitionTable

__all__ = [
    "Solution",
    "evaluate_policies",
    "evaluate_policy",
    "evaluate_vectors",
    "expected_reward_vectors",
    "expected_rewards",
    "greedy_path",
    "solve",
]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
_BLAS: list[ThreadpoolController] = []  # found once: each search of the loaded libraries costs ms


def _blas() -> ThreadpoolController:
    if not _BLAS:
        _BLAS.append(ThreadpoolController())
    return _BLAS[0]


@dataclass(frozen=True)
class Solution:
    """Optimal values and a greedy policy (0-based arrays)."""

    weights: FloatArray
    v: FloatArray  # (S,)
    q: FloatArray  # (S, A)
    policy: IntArray  # (S,), first-index argmax among actions within tolerance of the best
    path: list[int]  # 1-based state ids from start to goal along the most likely outcomes

    @property
    def value_at_start(self) -> float:
        return float(self.v[self.path[0] - 1])

    @property
    def moves(self) -> int:
        return len(self.path) - 1


def expected_rewards(table: TransitionTable, weights: FloatArray) -> FloatArray:
    """E[w·r | s, a] as an (S, A) array: the reward is paid for the state entered."""
    r_w = table.reward @ weights  # (S,)
    out: FloatArray = np.einsum("sak,sak->sa", table.prob, r_w[table.next_state])
    out[table.terminal] = 0.0
    return out


def expected_reward_vectors(table: TransitionTable) -> FloatArray:
    """E[r | s, a] per objective as an (S, A, K) array (zero out of terminal states)."""
    out: FloatArray = np.einsum("sak,sakj->saj", table.prob, table.reward[table.next_state])
    out[table.terminal] = 0.0
    return out


def _bellman_q(
    table: TransitionTable, r_sa: FloatArray, v: FloatArray, barred: FloatArray | None = None
) -> FloatArray:
    gamma = table.config.discount
    v_next = np.where(table.terminal, 0.0, v)[table.next_state]  # (S, A, K)
    q: FloatArray = r_sa + gamma * np.einsum("sak,sak->sa", table.prob, v_next)
    if barred is not None:
        q = q + barred  # -inf on the actions not allowed
    q[table.terminal] = 0.0
    return q


def solve(
    table: TransitionTable,
    weights: FloatArray,
    tol: float = 1e-12,
    max_iter: int = 100_000,
    allowed: npt.NDArray[np.bool_] | None = None,
) -> Solution:
    """Value iteration to ``tol`` (sup norm), then the exact value of its greedy policy.

    ``allowed`` (S, A), if given, restricts every state to its True actions (each state
    needs one): the optimum over the policies that use only those actions.
    """
    w = np.asarray(weights, dtype=np.float64)
    r_sa = expected_rewards(table, w)
    barred = None if allowed is None else np.where(allowed, 0.0, -np.inf)
    v = np.zeros(table.n_states)
    for _ in range(max_iter):
        q = _bellman_q(table, r_sa, v, barred)
        v_new = q.max(axis=1)
        if np.max(np.abs(v_new - v)) < tol:
            v = v_new
            break
        v = v_new
    q = _bellman_q(table, r_sa, v, barred)
    best = q.max(axis=1, keepdims=True)
    policy = np.argmax(q >= best - 1e-9, axis=1).astype(np.int64)
    v_exact = evaluate_policy(table, w, policy)
    return Solution(w, v_exact, q, policy, greedy_path(table, policy))


def greedy_path(table: TransitionTable, policy: IntArray) -> list[int]:
    """Follow ``policy`` through each step's most likely outcome; 1-based ids.

    Stops at a terminal state or when a state repeats (a policy that never arrives).
    """
    s = table.start
    path = [s + 1]
    seen = {s}
    while not table.terminal[s]:
        a = int(policy[s])
        k = int(np.argmax(table.prob[s, a]))
        s = int(table.next_state[s, a, k])
        path.append(s + 1)
        if s in seen:
            break
        seen.add(s)
    return path


def evaluate_policy(table: TransitionTable, weights: FloatArray, policy: IntArray) -> FloatArray:
    """Exact V^π for one deterministic policy (S,) of action indices."""
    out: FloatArray = evaluate_policies(table, weights, np.asarray(policy)[None, :])[0]
    return out


def evaluate_policies(
    table: TransitionTable, weights: FloatArray, policies: npt.NDArray[np.integer]
) -> FloatArray:
    """Exact V^π for a batch of deterministic policies (B, S); returns (B, S).

    Duplicate policies are solved once.
    """
    r_sa = expected_rewards(table, np.asarray(weights, dtype=np.float64))
    return _evaluate(table, r_sa, policies)


def evaluate_vectors(table: TransitionTable, policies: npt.NDArray[np.integer]) -> FloatArray:
    """Exact per-objective values V^π_k for a batch of deterministic policies: (B, S, K).

    One linear solve per policy with one right-hand side per objective; the scalarised
    value for weights w is ``evaluate_vectors(…) @ w`` (linearity).
    """
    return _evaluate(table, expected_reward_vectors(table), policies)


def _evaluate(
    table: TransitionTable, r_sa: FloatArray, policies: npt.NDArray[np.integer]
) -> FloatArray:
    """Solve (I - γ P_π) V = r_π for every distinct policy; ``r_sa`` is (S, A) or (S, A, K)."""
    pol = np.asarray(policies, dtype=np.int64)
    uniq, inverse = np.unique(pol, axis=0, return_inverse=True)
    live = ~table.terminal
    out = np.empty((uniq.shape[0], table.n_states, *r_sa.shape[2:]))
    chunk = 512
    # Many small systems: BLAS threads only contend (100× slower on a loaded machine).
    with _blas().limit(limits=1, user_api="blas"):
        for lo in range(0, uniq.shape[0], chunk):
            _solve_block(table, uniq[lo : lo + chunk], r_sa, live, out[lo : lo + chunk])
    result: FloatArray = out[inverse.reshape(-1)]
    return result


def _solve_block(
    table: TransitionTable,
    block: npt.NDArray[np.int64],
    r_sa: FloatArray,
    live: npt.NDArray[np.bool_],
    out: FloatArray,
) -> None:
    """Solve (I - γ P_π) V = r_π for each policy row of ``block`` into ``out``."""
    n, gamma = table.n_states, table.config.discount
    states = np.arange(n)
    b = block.shape[0]
    nxt = table.next_state[states[None, :], block]  # (b, S, K)
    prb = table.prob[states[None, :], block] * live[nxt]  # terminal successors worth 0
    p_mat = np.zeros((b, n, n))
    rows_b = np.arange(b)[:, None]
    # Outcomes of one (state, action) are distinct states; padding slots repeat the last
    # one with probability 0, so writing slots last-to-first leaves the real values.
    for k in range(nxt.shape[2] - 1, -1, -1):
        p_mat[rows_b, states[None, :], nxt[:, :, k]] = prb[:, :, k]
    p_mat[:, ~live, :] = 0.0
    a_mat = np.eye(n)[None] - gamma * p_mat
    rhs = r_sa[states[None, :], block]  # (b, S) or (b, S, K)
    if rhs.ndim == 2:
        out[:] = np.linalg.solve(a_mat, rhs[..., None])[..., 0]
    else:
        out[:] = np.linalg.solve(a_mat, rhs)
