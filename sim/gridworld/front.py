"""The exact front of a grid world, from its transition table.

**Which front.** :func:`convex_coverage_set` returns the *convex coverage set* (CCS) of the
start state's value vectors ``V^π(start) = E[Σ_t γ^t r_{t+1}]`` (one entry per objective):
the extreme points of the convex hull of every achievable value vector that are optimal for
some weight vector ``w`` on the simplex (``w ≥ 0``, ``Σ w = 1``), each with a deterministic
stationary policy that attains it. It is exactly the set of outcomes that a learner with a
*linear* scalarisation (GPFMORL, MOQ, MOSARSA: ``r_w = w · r``) can reach for some ``w``:
for every such ``w``, ``max_{v ∈ CCS} w · v = V*_w(start)``. It is **not** the full Pareto
front of the deterministic policies: points in the concave parts of that front (optimal for
no linear weight) are left out; a test enumerates every policy of small worlds and checks
both statements.

**How.** Optimistic linear support (Roijers, Whiteson & Oliehoek 2015): start from the
simplex's corners; at each *corner weight* of the current set (a vertex of the piecewise
linear function ``w ↦ max_v w · v``) solve the scalarised MDP exactly
(:func:`sim.gridworld.solver.solve`); a value that beats the current set there joins it,
and the corner weights are recomputed. When no corner weight improves, the set is the CCS
(the largest possible improvement of a partial CCS lies at one of its corner weights).
Ties among the policies optimal for ``w`` are broken lexicographically (the most total
value among the optimal actions), so every point is Pareto-optimal, not merely weakly so.
Corner weights are the vertices of a half-space intersection (Qhull, through scipy).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.spatial import HalfspaceIntersection

from sim.gridworld.solver import evaluate_vectors, greedy_path, solve
from sim.gridworld.world import GridWorldConfig, TransitionTable, build_table

__all__ = [
    "Front",
    "FrontPoint",
    "convex_coverage_set",
    "corner_weights",
    "non_dominated",
    "pareto_front",
]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
_TIE = 1e-9  # actions within this of the best are optimal (value iteration runs to 1e-12)


@dataclass(frozen=True)
class FrontPoint:
    """One point of the CCS: its value vector at the start, a policy, a weight it wins at."""

    value: FloatArray  # (K,)
    policy: IntArray  # (S,) 0-based action per state
    weights: FloatArray  # (K,) the corner weight at which it was found
    path: list[int]  # 1-based state ids along the most likely outcomes


@dataclass(frozen=True)
class Front:
    """The convex coverage set of one world at one discount."""

    objectives: tuple[str, ...]
    gamma: float
    points: tuple[FrontPoint, ...]
    solves: int  # scalarised MDPs solved to find it

    @property
    def values(self) -> FloatArray:
        """(P, K): one row per point."""
        return np.array([p.value for p in self.points]).reshape(len(self.points), -1)

    def best(self, weights: FloatArray) -> tuple[float, FrontPoint]:
        """``max_v w · v`` over the set and the point that attains it."""
        scores = self.values @ np.asarray(weights, dtype=np.float64)
        i = int(np.argmax(scores))
        return float(scores[i]), self.points[i]


def non_dominated(values: FloatArray, tol: float = 1e-9) -> npt.NDArray[np.bool_]:
    """Mask of the rows of ``values`` (N, K) that no other row Pareto-dominates.

    Row j dominates row i if it is at least as good in every objective and better by more
    than ``tol`` in one (maximisation). Of identical rows every copy is kept.
    """
    v = np.asarray(values, dtype=np.float64)
    keep = np.zeros(v.shape[0], dtype=np.bool_)
    kept: list[int] = []
    # A dominator has the larger sum, so in order of decreasing sum each row need only be
    # compared with the rows already kept (dominance is transitive).
    for i in np.argsort(-v.sum(axis=1), kind="stable"):
        if kept:
            k = v[kept]
            if np.any(np.all(k >= v[i] - tol, axis=1) & np.any(k > v[i] + tol, axis=1)):
                continue
        kept.append(int(i))
        keep[i] = True
    return keep


def corner_weights(values: FloatArray, tol: float = 1e-9) -> FloatArray:
    """The corner weights of ``f(w) = max_i w · values[i]`` on the simplex: (C, K).

    They are the vertices of the polytope ``{(w, y): w in the simplex, y ≥ w · v_i ∀ i}``
    (its lower hull is f), found as a half-space intersection by Qhull (scipy) in the
    coordinates ``(w_1, …, w_{K-1}, y)``, with ``w_K = 1 - Σ w_k``. A lid ``y ≤ M`` above
    every value bounds the polytope; its vertices are dropped. The simplex's own corners
    are always among the results.
    """
    v = np.asarray(values, dtype=np.float64)
    m, d = v.shape
    if d == 1:
        return np.ones((1, 1))
    top = float(np.max(np.abs(v))) + 1.0
    # w · v_i - y ≤ 0  →  Σ_{k<K} w_k (v_ik - v_iK) - y + v_iK ≤ 0
    ties = np.hstack([v[:, :-1] - v[:, -1:], -np.ones((m, 1)), v[:, -1:]])
    faces = np.hstack([-np.eye(d - 1), np.zeros((d - 1, 2))])  # -w_k ≤ 0
    last = np.hstack([np.ones((1, d - 1)), np.zeros((1, 1)), -np.ones((1, 1))])  # w_K ≥ 0
    lid = np.hstack([np.zeros((1, d - 1)), np.ones((1, 1)), -np.full((1, 1), top)])
    halfspaces = np.vstack([ties, faces, last, lid])
    centre = np.full(d, 1.0 / d)
    inner = np.append(centre[:-1], 0.5 * (float(np.max(v @ centre)) + top))
    vertices = HalfspaceIntersection(halfspaces, inner).intersections
    low = vertices[vertices[:, -1] < top - 1e-6, :-1]
    w = np.clip(np.hstack([low, 1.0 - low.sum(axis=1, keepdims=True)]), 0.0, None)
    w /= w.sum(axis=1, keepdims=True)
    out: FloatArray = np.unique(np.round(w, 12), axis=0)
    return out


def _optimal_point(table: TransitionTable, w: FloatArray) -> tuple[FloatArray, IntArray]:
    """The start value vector and policy optimal for ``w``, ties broken towards Σ_k V_k."""
    first = solve(table, w)
    allowed = first.q >= first.q.max(axis=1, keepdims=True) - _TIE
    policy = first.policy
    if np.any(allowed.sum(axis=1) > 1):
        policy = solve(table, np.ones(w.shape[0]), allowed=allowed).policy
    value: FloatArray = evaluate_vectors(table, policy[None, :])[0, table.start]
    return value, policy


def convex_coverage_set(table: TransitionTable, tol: float = 1e-9, max_solves: int = 5000) -> Front:
    """The exact CCS of ``table``'s start state at its own discount (see the module doc)."""
    d = table.reward.shape[1]
    points: list[FrontPoint] = []
    checked = np.zeros((0, d))
    pending = list(np.eye(d))
    solves = 0

    def fresh(w: FloatArray) -> bool:
        return not np.any(np.max(np.abs(checked - w), axis=1) < 1e-10)

    while pending:
        w = pending.pop()
        if not fresh(w):
            continue
        if solves >= max_solves:
            raise RuntimeError(f"the CCS needed more than {max_solves} solves; raise max_solves")
        checked = np.vstack([checked, w])
        value, policy = _optimal_point(table, w)
        solves += 1
        incumbent = max((float(p.value @ w) for p in points), default=-np.inf)
        if float(value @ w) > incumbent + tol:
            points.append(FrontPoint(value, policy, w, greedy_path(table, policy)))
            pending = [c for c in corner_weights(np.array([p.value for p in points])) if fresh(c)]
    points = _prune(points, tol)
    order = sorted(range(len(points)), key=lambda i: tuple(-points[i].value))
    return Front(
        table.config.objective_names,
        table.config.discount,
        tuple(points[i] for i in order),
        solves,
    )


def _prune(points: list[FrontPoint], tol: float) -> list[FrontPoint]:
    """Drop points a later addition made redundant (on or below the hull of the others).

    A point is redundant if adding it to the others raises ``max_v w · v`` nowhere; the
    largest raise is at one of the others' corner weights, so those are the ones checked.
    """
    kept = list(points)
    for i in range(len(kept) - 1, -1, -1):
        if len(kept) == 1:
            break
        rest = np.array([p.value for j, p in enumerate(kept) if j != i])
        corners = corner_weights(rest)
        gain = corners @ kept[i].value - (rest @ corners.T).max(axis=0)
        if np.max(gain) <= tol:
            del kept[i]
    return kept


def pareto_front(config: GridWorldConfig, gamma: float) -> Front:
    """The CCS of ``config``'s world at discount ``gamma`` (in [0, 1))."""
    if not 0.0 <= gamma < 1.0:
        raise ValueError(
            f"gamma must be in [0, 1) (episodes need not end, so γ = 1 has no finite value), "
            f"got {gamma}"
        )
    return convex_coverage_set(build_table(dataclasses.replace(config, discount=gamma)))
