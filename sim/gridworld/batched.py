"""Many training runs stepped together: the learners of ``learn.py`` vectorised over runs.

Every run keeps its own generator and draws the same ``ROW_WIDTH`` uniforms per step as in
``run_single`` (pre-drawn here in chunks, which yields the identical stream), and every
update is the same arithmetic in the same order, so run ``r`` here equals ``run_single``
with ``rngs[r]``: same actions, same episode lengths, same tables (a test checks it).
Runs finish at different global steps; finished runs stop drawing and updating.

Layout: each learner's tables are stacked over runs and flattened to rows
``run * n_states + state`` so one gather fetches every active run's row at once.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from sim.gridworld.learn import ROW_WIDTH, LearnerSpec, RunResult, agent_arrays
from sim.gridworld.world import TransitionTable

__all__ = ["run_batched"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]


def _argmax_ties(vals: FloatArray, u: FloatArray | None, tol: float) -> IntArray:
    """Row-wise ``control.tabular.argmax_ties``: the ⌊u·count⌋-th of the tied best.

    ``u is None`` picks the first of the ties (what ``argmax_ties(…, 0.0, …)`` does).
    """
    tied = vals >= (vals.max(axis=1) - tol)[:, None]
    if u is None:
        first: IntArray = np.argmax(tied, axis=1)
        return first
    count = tied.sum(axis=1)
    pick = np.minimum((u * count).astype(np.int64), count - 1)
    hit = tied & (np.cumsum(tied, axis=1) == (pick + 1)[:, None])
    out: IntArray = np.argmax(hit, axis=1)
    return out


def _scalarise(qk: FloatArray, w: FloatArray) -> FloatArray:
    """Σ_k w_k Q_k summed in the same order as ``control.tabular.scalarised``."""
    acc = w[0] * qk[..., 0]
    for k in range(1, qk.shape[-1]):
        acc = acc + w[k] * qk[..., k]
    out: FloatArray = acc + 0.0
    return out


def _softmax(w: FloatArray) -> FloatArray:
    e = np.exp(w - w.max(axis=-1, keepdims=True))
    total = e[..., 0].copy()
    for j in range(1, w.shape[-1]):
        total += e[..., j]
    out: FloatArray = e / total[..., None]
    return out


def _dot_rows(x: FloatArray, y: FloatArray) -> FloatArray:
    """Row-wise Σ_j x_j y_j in the order of ``control.tabular.dot``."""
    acc = x[:, 0] * y[:, 0]
    for j in range(1, x.shape[1]):
        acc = acc + x[:, j] * y[:, j]
    out: FloatArray = acc + 0.0
    return out


@dataclass
class _Runs:
    """Mutable per-run cursor of the batched loop."""

    s: IntArray
    steps: IntArray
    ep: IntArray
    pending: BoolArray
    ps: IntArray
    pa: IntArray


class _Batch:
    """One learner's tables for all runs, and its vectorised act / learn steps."""

    def __init__(self, table: TransitionTable, w: FloatArray, spec: LearnerSpec, n: int) -> None:
        self.t, self.w, self.algo, self.p = table, w, spec.code, spec.params()
        self.n_s, self.n_a, n_k = table.n_states, table.n_actions, table.reward.shape[1]
        rows = n * self.n_s
        self.q = np.zeros((rows, self.n_a))
        self.qk = np.zeros((rows, self.n_a, n_k))
        self.wa = np.zeros((rows, self.n_a))
        self.v = np.full(rows, spec.gpfmorl.critic_init)
        self.vk = np.zeros((rows, n_k))
        self.r_w = _scalarise(table.reward, w)
        # Greedy action per (run, state), refreshed for each row whose values change.
        self.greedy_table = np.zeros(rows, dtype=np.int8)

    def values(self, rs: IntArray) -> FloatArray:
        """What the greedy choice ranks at rows ``rs``: Q, SQ or the actor weights."""
        if self.algo <= 1:
            return self.q[rs]
        if self.algo <= 3:
            return _scalarise(self.qk[rs], self.w)
        return self.wa[rs]

    def refresh(self, rs: IntArray) -> None:
        self.greedy_table[rs] = _argmax_ties(self.values(rs), None, self.p[3])

    def act(self, rs: IntArray, row: FloatArray) -> IntArray:
        if self.algo == 4:
            return self._act_gpfmorl(rs, row)
        greedy = _argmax_ties(self.values(rs), row[:, 2], self.p[3])
        rand = np.minimum((row[:, 2] * self.n_a).astype(np.int64), self.n_a - 1)
        out: IntArray = np.where(row[:, 1] < self.p[2], rand, greedy)
        return out

    def _act_gpfmorl(self, rs: IntArray, row: FloatArray) -> IntArray:
        p, n_a = self.p, self.n_a
        probs = _softmax(self.wa[rs])
        if int(p[8]) == 1:  # sample from π
            below = row[:, 2][:, None] < np.cumsum(probs, axis=1)
            return np.where(below.any(axis=1), np.argmax(below, axis=1), n_a - 1)
        x = 2.0 * self.v[rs]
        sigma = np.where(x > 700.0, 0.0, 1.0 / (1.0 + np.exp(np.minimum(x, 700.0))))
        scores = probs
        for j in range(0, n_a, 2):
            radius = np.sqrt(-2.0 * np.log(1.0 - row[:, 3 + j]))
            angle = 2.0 * math.pi * row[:, 4 + j]
            scores[:, j] += sigma * (radius * np.cos(angle))
            if j + 1 < n_a:
                scores[:, j + 1] += sigma * (radius * np.sin(angle))
        uniform = np.minimum((row[:, 2] * n_a).astype(np.int64), n_a - 1)
        best = _argmax_ties(scores, row[:, 2], p[11])
        out: IntArray = np.where(scores.max(axis=1) < p[9], uniform, best)
        return out

    def sarsa_flush(self, idx: IntArray, rs: IntArray, a: IntArray, runs: _Runs) -> None:
        """Pending SARSA transitions (ps, pa) → s, now that a' = a is known."""
        m = runs.pending[idx]
        if not m.any():
            return
        i, rs2, a2 = idx[m], rs[m], a[m]
        prs = i * self.n_s + runs.ps[i]
        pa = runs.pa[i]
        s2 = rs2 - i * self.n_s
        if self.algo == 1:
            target = self.r_w[s2] + self.p[1] * self.q[rs2, a2]
            self.q[prs, pa] += self.p[0] * (target - self.q[prs, pa])
        else:
            self._vector_update(prs, pa, s2, rs2, a2, None)
        runs.pending[i] = False
        self.refresh(prs)

    def _vector_update(
        self,
        rs: IntArray,
        a: IntArray,
        s2: IntArray,
        rs2: IntArray,
        a2: IntArray,
        term: BoolArray | None,
    ) -> None:
        """Every Q_k(rs, a) towards r_k(s2) + γ Q_k(rs2, a2) (no bootstrap where term)."""
        boot = self.p[1] * self.qk[rs2, a2]
        if term is not None:
            boot[term] = 0.0
        target = self.t.reward[s2] + boot
        self.qk[rs, a] += self.p[0] * (target - self.qk[rs, a])

    def learn(
        self, idx: IntArray, rs: IntArray, a: IntArray, s2: IntArray, term: BoolArray, runs: _Runs
    ) -> None:
        p, algo = self.p, self.algo
        rs2 = rs - runs.s[idx] + s2
        if algo == 0:
            boot = p[1] * self.q[rs2].max(axis=1)
            boot[term] = 0.0
            self.q[rs, a] += p[0] * (self.r_w[s2] + boot - self.q[rs, a])
        elif algo == 2:
            a_star = _argmax_ties(self.values(rs2), None, p[3])
            self._vector_update(rs, a, s2, rs2, a_star, term)
        elif algo == 4:
            self._learn_gpfmorl(rs, a, s2, rs2, term)
            return
        else:
            if term.any():
                m = term
                if algo == 1:
                    self.q[rs[m], a[m]] += p[0] * (self.r_w[s2[m]] - self.q[rs[m], a[m]])
                else:
                    self._vector_update(rs[m], a[m], s2[m], rs2[m], a[m], term[m])
            m = ~term
            runs.pending[idx[m]] = True
            runs.ps[idx[m]] = runs.s[idx[m]]
            runs.pa[idx[m]] = a[m]
        self.refresh(rs)

    def _learn_gpfmorl(
        self, rs: IntArray, a: IntArray, s2: IntArray, rs2: IntArray, term: BoolArray
    ) -> None:
        p = self.p
        cont = np.where(term, 0.0, p[4])
        if p[12] == 1.0:
            boot = _dot_rows(_softmax(self.wa[rs2]), self.q[rs2])
            delta = self.r_w[s2] + cont * boot - self.q[rs, a]
        else:
            delta = self.r_w[s2] + cont * self.v[rs2] - self.v[rs]
        mag = np.abs(delta)
        if int(p[10]) == 1:
            mag = np.where(mag < 0.01, mag * 0.01 ** (0.88 - 1.0), mag**0.88)
        u = np.where(delta >= 0.0, mag, -p[7] * mag)
        probs = _softmax(self.wa[rs])
        grad = -probs
        grad[np.arange(len(a)), a] += 1.0
        self.wa[rs] += p[5] * u[:, None] * grad
        if p[12] == 1.0:  # per-action critics; v tracks Σ_j π_j Q_j for exploration
            self.q[rs, a] += p[6] * u
            self.v[rs] = _dot_rows(_softmax(self.wa[rs]), self.q[rs])
        else:
            self.v[rs] += p[6] * u
        self.vk[rs] += p[6] * (self.t.reward[s2] + cont[:, None] * self.vk[rs2] - self.vk[rs])
        self.refresh(rs)

    def arrays(self, run: int) -> dict[str, FloatArray]:
        sl = slice(run * self.n_s, (run + 1) * self.n_s)
        return {
            "q": self.q[sl],
            "qk": self.qk[sl],
            "w": self.wa[sl],
            "v": self.v[sl],
            "vk": self.vk[sl],
        }


def run_batched(
    table: TransitionTable,
    weights: FloatArray,
    spec: LearnerSpec,
    episodes: int,
    rngs: list[np.random.Generator],
    chunk: int = 256,
) -> list[RunResult]:
    """Train ``len(rngs)`` independent runs of one learner together; one result per run."""
    n, n_s, n_k = len(rngs), table.n_states, table.reward.shape[1]
    w = np.ascontiguousarray(weights, dtype=np.float64)
    if w.shape != (n_k,):
        raise ValueError(f"need {n_k} weights for this world, got {w.shape[0]}")
    b = _Batch(table, w, spec, n)
    zeros = np.zeros(n, dtype=np.int64)
    runs = _Runs(
        zeros + table.start,
        zeros.copy(),
        zeros.copy(),
        zeros.astype(np.bool_),
        zeros.copy(),
        zeros.copy(),
    )
    out_steps = np.zeros(n * episodes, dtype=np.int64)
    out_returns = np.zeros((n * episodes, n_k))
    out_greedy = np.zeros((n, episodes, n_s), dtype=np.int8)
    rows = np.empty((n, chunk, ROW_WIDTH))
    cap, t = table.config.step_cap, 0
    idx = np.arange(n)
    sarsa = spec.code in (1, 3)
    while idx.size:
        if t % chunk == 0:
            for r in idx:
                rows[r] = rngs[r].random((chunk, ROW_WIDTH))
        row = rows[idx, t % chunk]
        s = runs.s[idx]
        rs = idx * n_s + s
        a = b.act(rs, row)
        if sarsa:
            b.sarsa_flush(idx, rs, a, runs)
        cum = table.cum_prob[s, a]
        k = (row[:, 0][:, None] >= cum[:, :-1]).sum(axis=1)
        s2 = table.next_state[s, a, k]
        term = table.terminal[s2]
        slot = idx * episodes + runs.ep[idx]
        out_returns[slot] += table.reward[s2]
        b.learn(idx, rs, a, s2, term, runs)
        runs.s[idx] = s2
        steps = runs.steps[idx] + 1
        runs.steps[idx] = steps
        ended = term | (steps >= cap)
        if ended.any():
            e = idx[ended]
            out_steps[slot[ended]] = steps[ended]
            out_greedy[e, runs.ep[e]] = b.greedy_table.reshape(n, n_s)[e]
            runs.ep[e] += 1
            runs.s[e], runs.steps[e], runs.pending[e] = table.start, 0, False
            idx = idx[runs.ep[idx] < episodes]
        t += 1
    steps_2d, returns_3d = out_steps.reshape(n, episodes), out_returns.reshape(n, episodes, n_k)
    return [
        RunResult(steps_2d[r], returns_3d[r], out_greedy[r], agent_arrays(spec, b.arrays(r)))
        for r in range(n)
    ]
