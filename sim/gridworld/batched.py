"""Many training runs stepped together: the learners of ``learn.py`` vectorised over runs.

Every run keeps its own generator and draws the same ``ROW_WIDTH`` uniforms per step as in
``run_single`` (pre-drawn here in chunks, which yields the identical stream), and every
update is the same arithmetic in the same order, so run ``r`` here equals ``run_single``
with ``rngs[r]``: same actions, same episode lengths, same tables (a test checks it).
Runs finish at different global steps; finished runs stop drawing and updating.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from sim.gridworld.learn import ROW_WIDTH, LearnerSpec, RunResult, agent_arrays, init_arrays
from sim.gridworld.world import TransitionTable

__all__ = ["run_batched"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


def _argmax_ties(vals: FloatArray, u: FloatArray, tol: float) -> IntArray:
    """Row-wise ``control.tabular.argmax_ties``: the ⌊u·count⌋-th of the tied best."""
    best = vals.max(axis=1)
    tied = vals >= (best - tol)[:, None]
    count = tied.sum(axis=1)
    pick = np.minimum((u * count).astype(np.int64), count - 1)
    hit = tied & (np.cumsum(tied, axis=1) == (pick + 1)[:, None])
    out: IntArray = np.argmax(hit, axis=1)
    return out


def _scalarise(qk: FloatArray, w: FloatArray) -> FloatArray:
    """Σ_k w_k Q_k summed in the same order as ``control.tabular.scalarised``."""
    acc = np.zeros(qk.shape[:-1])
    for k in range(qk.shape[-1]):
        acc = acc + w[k] * qk[..., k]
    return acc


def _softmax(w: FloatArray) -> FloatArray:
    e = np.exp(w - w.max(axis=-1, keepdims=True))
    total = np.zeros(w.shape[:-1])
    for j in range(w.shape[-1]):
        total = total + e[..., j]
    out: FloatArray = e / total[..., None]
    return out


@dataclass
class _Runs:
    """Mutable per-run cursor of the batched loop."""

    s: IntArray
    steps: IntArray
    ep: IntArray
    pending: npt.NDArray[np.bool_]
    ps: IntArray
    pa: IntArray


class _Batch:
    def __init__(self, table: TransitionTable, w: FloatArray, spec: LearnerSpec, n: int) -> None:
        self.t, self.w, self.spec = table, w, spec
        self.algo = spec.code
        self.p = spec.params()
        n_s, n_a, n_k = table.n_states, table.n_actions, table.reward.shape[1]
        self.tabs = {k: np.repeat(v[None], n, axis=0) for k, v in init_arrays(n_s, n_a, n_k).items()}
        self.r_w = _scalarise(table.reward, w)
        # Greedy action per run and state, refreshed for each state whose values change.
        self.greedy_table = np.zeros((n, n_s), dtype=np.int8)

    def refresh(self, idx: IntArray, s: IntArray) -> None:
        """Recompute the greedy action of state ``s`` in runs ``idx`` (after an update)."""
        vals = self.values(idx, s)
        self.greedy_table[idx, s] = _argmax_ties(vals, np.zeros(len(idx)), self.p[3])

    def values(self, idx: IntArray, s: IntArray) -> FloatArray:
        """What the greedy choice ranks: Q, SQ or the actor weights, per run at state s."""
        if self.algo <= 1:
            return self.tabs["q"][idx, s]
        if self.algo <= 3:
            return _scalarise(self.tabs["qk"][idx, s], self.w)
        return self.tabs["w"][idx, s]

    def act(self, idx: IntArray, s: IntArray, row: FloatArray) -> IntArray:
        p = self.p
        if self.algo <= 3:
            n_a = self.t.n_actions
            greedy = _argmax_ties(self.values(idx, s), row[:, 2], p[3])
            rand = np.minimum((row[:, 2] * n_a).astype(np.int64), n_a - 1)
            out: IntArray = np.where(row[:, 1] < p[2], rand, greedy)
            return out
        return self._act_gpfmorl(idx, s, row)

    def _act_gpfmorl(self, idx: IntArray, s: IntArray, row: FloatArray) -> IntArray:
        p = self.p
        probs = _softmax(self.tabs["w"][idx, s])
        n_a = probs.shape[1]
        if int(p[8]) == 1:  # sample from π
            below = row[:, 2][:, None] < np.cumsum(probs, axis=1)
            return np.where(below.any(axis=1), np.argmax(below, axis=1), n_a - 1)
        x = 2.0 * self.tabs["v"][idx, s]
        sigma = np.where(x > 700.0, 0.0, 1.0 / (1.0 + np.exp(np.minimum(x, 700.0))))
        scores = probs.copy()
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

    def sarsa_flush(self, idx: IntArray, s: IntArray, a: IntArray, runs: _Runs) -> None:
        """Pending SARSA transitions (ps, pa) → s, now that a' = a is known."""
        m = runs.pending[idx]
        if not m.any():
            return
        i, s2, a2 = idx[m], s[m], a[m]
        ps, pa = runs.ps[i], runs.pa[i]
        if self.algo == 1:
            target = self.r_w[s2] + self.p[1] * self.tabs["q"][i, s2, a2]
            q = self.tabs["q"]
            q[i, ps, pa] += self.p[0] * (target - q[i, ps, pa])
        else:
            self._vector_update(i, ps, pa, s2, a2, np.zeros(len(i), dtype=np.bool_))
        runs.pending[i] = False
        self.refresh(i, ps)

    def _vector_update(
        self, i: IntArray, s: IntArray, a: IntArray, s2: IntArray, a2: IntArray,
        term: npt.NDArray[np.bool_],
    ) -> None:  # fmt: skip
        qk, r = self.tabs["qk"], self.t.reward[s2]
        for k in range(qk.shape[3]):
            target = np.where(term, r[:, k], r[:, k] + self.p[1] * qk[i, s2, a2, k])
            qk[i, s, a, k] += self.p[0] * (target - qk[i, s, a, k])

    def learn(
        self, idx: IntArray, s: IntArray, a: IntArray, s2: IntArray,
        term: npt.NDArray[np.bool_], runs: _Runs,
    ) -> None:  # fmt: skip
        p, algo = self.p, self.algo
        if algo == 0:
            q = self.tabs["q"]
            target = np.where(term, self.r_w[s2], self.r_w[s2] + p[1] * q[idx, s2].max(axis=1))
            q[idx, s, a] += p[0] * (target - q[idx, s, a])
        elif algo == 2:
            a_star = _argmax_ties(self.values(idx, s2), np.zeros(len(idx)), p[3])
            self._vector_update(idx, s, a, s2, a_star, term)
        elif algo == 4:
            self._learn_gpfmorl(idx, s, a, s2, term)
        else:
            if term.any():
                m = term
                if algo == 1:
                    q = self.tabs["q"]
                    i, ss, aa = idx[m], s[m], a[m]
                    q[i, ss, aa] += p[0] * (self.r_w[s2[m]] - q[i, ss, aa])
                else:
                    self._vector_update(idx[m], s[m], a[m], s2[m], a[m], term[m])
            m = ~term
            runs.pending[idx[m]] = True
            runs.ps[idx[m]] = s[m]
            runs.pa[idx[m]] = a[m]
        self.refresh(idx, s)

    def _learn_gpfmorl(
        self, idx: IntArray, s: IntArray, a: IntArray, s2: IntArray, term: npt.NDArray[np.bool_]
    ) -> None:
        p = self.p
        w_, v, vk = self.tabs["w"], self.tabs["v"], self.tabs["vk"]
        r = self.t.reward[s2]
        cont = np.where(term, 0.0, p[4])
        delta = self.r_w[s2] + cont * v[idx, s2] - v[idx, s]
        mag = np.abs(delta)
        if int(p[10]) == 1:
            mag = np.where(mag < 0.01, mag * 0.01 ** (0.88 - 1.0), mag**0.88)
        u = np.where(delta >= 0.0, mag, -p[7] * mag)
        probs = _softmax(w_[idx, s])
        grad = (np.arange(probs.shape[1])[None, :] == a[:, None]).astype(np.float64) - probs
        w_[idx, s] += p[5] * u[:, None] * grad
        v[idx, s] += p[6] * u
        for k in range(vk.shape[2]):
            vk[idx, s, k] += p[6] * (r[:, k] + cont * vk[idx, s2, k] - vk[idx, s, k])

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
    runs = _Runs(zeros + table.start, zeros.copy(), zeros.copy(), zeros.astype(np.bool_),
                 zeros.copy(), zeros.copy())  # fmt: skip
    out_steps = np.zeros((n, episodes), dtype=np.int64)
    out_returns = np.zeros((n, episodes, n_k))
    out_greedy = np.zeros((n, episodes, n_s), dtype=np.int8)
    rows = np.empty((n, chunk, ROW_WIDTH))
    cap, t = table.config.step_cap, 0
    idx = np.flatnonzero(runs.ep < episodes)
    while idx.size:
        if t % chunk == 0:
            for r in idx:
                rows[r] = rngs[r].random((chunk, ROW_WIDTH))
        row = rows[idx, t % chunk]
        s = runs.s[idx]
        a = b.act(idx, s, row)
        if spec.code in (1, 3):
            b.sarsa_flush(idx, s, a, runs)
        cum = table.cum_prob[s, a]
        k = (row[:, 0][:, None] >= cum[:, :-1]).sum(axis=1)
        s2 = table.next_state[s, a, k]
        term = table.terminal[s2]
        runs.steps[idx] += 1
        out_returns[idx, runs.ep[idx]] += table.reward[s2]
        b.learn(idx, s, a, s2, term, runs)
        runs.s[idx] = s2
        ended = term | (runs.steps[idx] >= cap)
        if ended.any():
            e = idx[ended]
            out_steps[e, runs.ep[e]] = runs.steps[e]
            out_greedy[e, runs.ep[e]] = b.greedy_table[e]
            runs.ep[e] += 1
            runs.s[e], runs.steps[e], runs.pending[e] = table.start, 0, False
            idx = idx[runs.ep[idx] < episodes]
        t += 1
    results = []
    for r in range(n):
        arrays = agent_arrays(spec.algorithm, {k: v[r] for k, v in b.tabs.items()})
        results.append(RunResult(out_steps[r], out_returns[r], out_greedy[r], arrays))
    return results
