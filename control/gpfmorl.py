"""GPFMORL: generalised probabilistic fuzzy multi-objective reinforcement learning.

An actor-critic over normalised fuzzy firing strengths β(x):

- actor: weights ``W[i, j]`` per rule i and action j; rule action probabilities
  ``p_ij = softmax_j(W[i, ·])``; policy ``π(j | x) = Σ_i β_i(x) p_ij``;
- critic: ``V(x) = Σ_i β_i(x) v_i`` on the linearly scalarised reward ``r_w = Σ_k w_k r_k``,
  plus one risk-neutral critic ``V_k`` per objective for reporting the vector value;
- TD error ``δ = r_w + γ (1 - terminal) V(x') - V(x)`` passed through the prospect-theory
  value function ``u`` (loss-averse, strictly increasing: ``u(δ) = δ`` for gains and
  ``λ δ`` for losses; the 0.88 power curve, linearised near 0, as an option);
- updates ``v_i += β_c u(δ) β_i(x)`` and ``W[i, j] += α u(δ) ∂ ln π(a | x) / ∂W[i, j]``;
- exploration: GPFRL's stochastic action modifier (Gaussian noise on the action scores with
  ``σ = 1 / (1 + e^{2 V(x)})``, shrinking as the predicted value grows) or sampling from π.

The published GPFRL code keeps one actor-critic learner per action; ``structure =
"per-action"`` offers that layout: a critic ``Q_j`` per action (rule values ``q_ij``) whose TD
error for the action taken is ``δ = r_w + γ (1 - terminal) Σ_j π(j|x') Q_j(x') - Q_a(x)``,
with the same normalised softmax actor (the published unnormalised probabilities and raw
exponentials overflow; this keeps the structure and drops the fragility).

A crisp grid state is the special case of one rule per cell: β is one-hot, and the
``*_crisp`` functions are that case written without the β sums (a test checks they agree).
All functions are plain numpy in the subset numba compiles; randomness arrives as uniforms.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
import numpy.typing as npt

from control.tabular import (
    Model,
    argmax_ties,
    check_floor,
    count_transition,
    dot,
    model_q_into,
    model_target,
)

__all__ = [
    "EXPLORATION_MODES",
    "STRUCTURES",
    "TD_TARGETS",
    "VALUE_FUNCTIONS",
    "GpfmorlConfig",
    "act_crisp",
    "act_crisp_into",
    "act_fuzzy",
    "actor_step",
    "box_muller",
    "entropy_step",
    "exploration_sigma",
    "model_q_into",
    "objective_critics_step",
    "plan_state_into",
    "policy_fuzzy",
    "prospect_value",
    "softmax",
    "softmax_into",
    "update_crisp",
    "update_crisp_into",
    "update_fuzzy",
    "update_model_into",
    "update_per_action_crisp",
    "update_traces_into",
]

FloatArray = npt.NDArray[np.float64]
EXPLORATION_MODES = ("modifier", "sample")
STRUCTURES = ("canonical", "per-action")
TD_TARGETS = ("sample", "model")
VALUE_FUNCTIONS = ("linear", "power")
_POWER = 0.88
_POWER_LINEAR_BELOW = 0.01


@dataclass(frozen=True)
class GpfmorlConfig:
    """GPFMORL hyperparameters; defaults are the thesis's (docs/autonomy.md)."""

    gamma: float = 0.95
    actor_rate: float = 0.05
    critic_rate: float = 0.1
    loss_aversion: float = 2.25
    value_function: Literal["linear", "power"] = "linear"
    exploration: Literal["modifier", "sample"] = "modifier"
    # Below this best score the modifier falls back to a uniform action.
    score_threshold: float = 1e-6
    tie_tol: float = 1e-9
    # "per-action": the published GPFRL layout, one critic per action (see module docs).
    structure: Literal["canonical", "per-action"] = "canonical"
    # Initial critic value: 0 by default; an optimistic value (the largest return, 1 in the
    # grid worlds) makes early TD errors negative for untried routes: directed exploration.
    critic_init: float = 0.0
    # Beyond the thesis (0 = off, the thesis): the probability of a uniform action in a
    # state never visited, decaying with the state's visits n as floor · N / (N + n), N =
    # floor_visits (the visits at which it has halved). Keeps trying what the actor dropped.
    exploration_floor: float = 0.0
    floor_visits: float = 100.0
    # Beyond the thesis (0 = off): λ of replacing eligibility traces for the critic and the
    # actor, so that one TD error updates every recently visited state (decay γλ a step).
    trace_decay: float = 0.0
    # Beyond the thesis: "model" replaces the sampled TD target by its expectation under
    # the learned transition counts of (s, a) (no sampling noise from the wind once learned).
    td_target: Literal["sample", "model"] = "sample"
    # Beyond the thesis (0 = off): weight η of an entropy bonus on the actor, a step of
    # actor_rate · η up the policy entropy's gradient after each update (slows lock-in).
    actor_entropy: float = 0.0
    # Beyond the thesis (False = off): Dyna-style planning on the learned model. After each
    # real step the state just left is re-planned (plan_state_into): Q̂(s, a) under the
    # counted transitions (critic_init for an action never tried), the critic set to the
    # value of s (planning_critic "policy": Σ_a π(a|s) Q̂(s, a), the actor's own; "greedy":
    # max_a Q̂(s, a), the value of acting greedily, which the exploration does not bias),
    # and every action's actor weight moved by actor_rate · u(Q̂(s, a) - V(s)); after each
    # episode, planning_sweeps such passes over every state. sampled_step False leaves out
    # the thesis's own update on the sampled transition (the model carries it).
    planning: bool = False
    planning_sweeps: int = 1
    planning_critic: Literal["policy", "greedy"] = "policy"
    sampled_step: bool = True
    # planning's actor step first shrinks the state's weights by this share, W ← (1 - d) W
    # + α u(A): the preferences follow the model's current advantages (π ∝ exp(α A / d) at
    # rest, an entropy-regularised natural gradient) instead of summing all past ones
    actor_decay: float = 0.0

    def __post_init__(self) -> None:
        if not (0 <= self.planning_sweeps <= 100):
            raise ValueError(f"planning_sweeps must be in [0, 100], got {self.planning_sweeps}")
        if self.planning_critic not in ("policy", "greedy"):
            raise ValueError(f"planning_critic: policy or greedy, not {self.planning_critic!r}")
        if not 0.0 <= self.actor_decay < 1.0:
            raise ValueError(f"actor_decay must be in [0, 1), got {self.actor_decay}")
        if not (self.sampled_step or self.planning):
            raise ValueError("sampled_step False needs planning (nothing would learn)")
        others = self.td_target != "sample" or self.trace_decay > 0.0 or self.actor_entropy
        if self.planning and (self.structure != "canonical" or others):
            raise ValueError(
                "planning needs the canonical structure, the sampled TD target, no traces "
                "and no entropy bonus"
            )
        if not (0.0 <= self.actor_entropy <= 10.0):
            raise ValueError(f"actor_entropy η must be in [0, 10], got {self.actor_entropy}")
        if self.actor_entropy > 0.0 and self.structure != "canonical":
            raise ValueError("actor_entropy needs the canonical structure")
        if self.td_target not in TD_TARGETS:
            raise ValueError(f"td_target must be one of {TD_TARGETS}, got {self.td_target!r}")
        if self.td_target == "model" and (self.trace_decay > 0.0 or self.structure != "canonical"):
            raise ValueError("td_target 'model' needs the canonical structure and no traces")
        if not 0.0 <= self.trace_decay <= 1.0:
            raise ValueError(f"trace_decay λ must be in [0, 1], got {self.trace_decay}")
        if self.trace_decay > 0.0 and self.structure != "canonical":
            raise ValueError("trace_decay needs the canonical structure")
        check_floor(self.exploration_floor, self.floor_visits)
        if not math.isfinite(self.critic_init):
            raise ValueError(f"critic_init must be a finite number, got {self.critic_init}")
        if self.structure not in STRUCTURES:
            raise ValueError(f"structure must be one of {STRUCTURES}, got {self.structure!r}")
        if not 0.0 <= self.gamma < 1.0:
            raise ValueError(f"gamma (discount) must be in [0, 1), got {self.gamma}")
        for name in ("actor_rate", "critic_rate"):
            value = getattr(self, name)
            if not 0.0 < value <= 1.0:
                raise ValueError(f"{name} must be in (0, 1], got {value}")
        if not 1.0 <= self.loss_aversion <= 10.0:
            raise ValueError(
                f"loss_aversion λ must be in [1, 10] (1 turns it off), got {self.loss_aversion}"
            )
        if self.value_function not in VALUE_FUNCTIONS:
            raise ValueError(f"value_function must be one of {VALUE_FUNCTIONS}")
        if self.exploration not in EXPLORATION_MODES:
            raise ValueError(f"exploration must be one of {EXPLORATION_MODES}")

    @property
    def exploration_code(self) -> int:
        return EXPLORATION_MODES.index(self.exploration)

    @property
    def structure_code(self) -> int:
        return STRUCTURES.index(self.structure)

    @property
    def value_function_code(self) -> int:
        return VALUE_FUNCTIONS.index(self.value_function)


def prospect_value(delta: float, loss_aversion: float, power: int) -> float:
    """u(δ): δ for gains, λ δ for losses; ``power == 1`` uses the 0.88 curve, linear near 0."""
    mag = abs(delta)
    if power == 1:
        if mag < _POWER_LINEAR_BELOW:
            mag = mag * _POWER_LINEAR_BELOW ** (_POWER - 1.0)
        else:
            mag = mag**_POWER
    if delta >= 0.0:
        return mag
    return -loss_aversion * mag


def exploration_sigma(value: float) -> float:
    """Noise scale of the stochastic action modifier: 1 / (1 + e^{2V}), overflow-safe."""
    x = 2.0 * value
    if x > 700.0:
        return 0.0
    return 1.0 / (1.0 + math.exp(x))


def softmax_into(w_row: FloatArray, out: FloatArray) -> FloatArray:
    """Numerically stable softmax of one rule's action weights, written into ``out``."""
    n = w_row.shape[0]
    m = w_row[0]
    for j in range(1, n):
        m = max(m, w_row[j])
    total = 0.0
    for j in range(n):
        out[j] = math.exp(w_row[j] - m)
        total += out[j]
    for j in range(n):
        out[j] = out[j] / total
    return out


def softmax(w_row: FloatArray) -> FloatArray:
    """Softmax as a new array."""
    return softmax_into(w_row, np.empty(w_row.shape[0]))


def box_muller(u1: float, u2: float) -> tuple[float, float]:
    """Two independent standard normals from two uniforms in [0, 1)."""
    radius = math.sqrt(-2.0 * math.log(1.0 - u1))
    angle = 2.0 * math.pi * u2
    return radius * math.cos(angle), radius * math.sin(angle)


def _choose(
    probs: FloatArray,
    value: float,
    u_act: float,
    noise_u: FloatArray,
    mode: int,
    threshold: float,
    tie_tol: float,
    scores: FloatArray,
) -> int:
    """Pick an action from policy probabilities: modifier (mode 0) or sampling (mode 1).

    ``scores`` is scratch space of the same length as ``probs``.
    """
    n = int(probs.shape[0])
    if mode == 1:
        acc = 0.0
        for j in range(n):
            acc += probs[j]
            if u_act < acc:
                return j
        return n - 1
    sigma = exploration_sigma(value)
    for j in range(n):
        scores[j] = probs[j]
    for j in range(0, n, 2):
        z0, z1 = box_muller(noise_u[j], noise_u[j + 1])
        scores[j] += sigma * z0
        if j + 1 < n:
            scores[j + 1] += sigma * z1
    if np.max(scores) < threshold:
        return min(int(u_act * n), n - 1)
    return argmax_ties(scores, u_act, tie_tol)


def act_crisp(
    w: FloatArray,
    v: FloatArray,
    s: int,
    u_act: float,
    noise_u: FloatArray,
    mode: int,
    threshold: float,
    tie_tol: float,
) -> int:
    """Behaviour action in crisp state ``s``; ``noise_u`` holds one uniform per action."""
    n_a = w.shape[1]
    return act_crisp_into(
        w, v, s, u_act, noise_u, mode, threshold, tie_tol, np.empty(n_a), np.empty(n_a)
    )


def act_crisp_into(
    w: FloatArray,
    v: FloatArray,
    s: int,
    u_act: float,
    noise_u: FloatArray,
    mode: int,
    threshold: float,
    tie_tol: float,
    probs: FloatArray,
    scores: FloatArray,
) -> int:
    """``act_crisp`` with scratch arrays for the probabilities and scores (no allocation)."""
    softmax_into(w[s], probs)
    return _choose(probs, v[s], u_act, noise_u, mode, threshold, tie_tol, scores)


def update_crisp(
    w: FloatArray,
    v: FloatArray,
    vk: FloatArray,
    weights: FloatArray,
    s: int,
    a: int,
    r: FloatArray,
    s2: int,
    terminal: bool,
    gamma: float,
    actor_rate: float,
    critic_rate: float,
    loss_aversion: float,
    power: int,
) -> float:
    """One GPFMORL step on a crisp state; returns the TD error δ (before u)."""
    return update_crisp_into(
        w,
        v,
        vk,
        weights,
        s,
        a,
        r,
        s2,
        terminal,
        gamma,
        actor_rate,
        critic_rate,
        loss_aversion,
        power,
        np.empty(w.shape[1]),
    )


def update_crisp_into(
    w: FloatArray,
    v: FloatArray,
    vk: FloatArray,
    weights: FloatArray,
    s: int,
    a: int,
    r: FloatArray,
    s2: int,
    terminal: bool,
    gamma: float,
    actor_rate: float,
    critic_rate: float,
    loss_aversion: float,
    power: int,
    probs: FloatArray,
) -> float:
    """``update_crisp`` with a scratch array for the rule probabilities (no allocation)."""
    cont = 0.0 if terminal else gamma
    delta = dot(weights, r) + cont * v[s2] - v[s]
    td_step(w, v, vk, s, a, r, s2, cont, delta, actor_rate, critic_rate, loss_aversion, power,
            probs)  # fmt: skip
    return float(delta)


def update_traces_into(
    w: FloatArray,
    v: FloatArray,
    vk: FloatArray,
    ev: FloatArray,
    ew: FloatArray,
    weights: FloatArray,
    s: int,
    a: int,
    r: FloatArray,
    s2: int,
    terminal: bool,
    gamma: float,
    actor_rate: float,
    critic_rate: float,
    loss_aversion: float,
    power: int,
    lam: float,
    probs: FloatArray,
) -> float:
    """One GPFMORL(λ) step on crisp states with replacing traces; returns δ.

    The traces decay by γλ each step; the visited state's critic trace becomes 1 and its
    actor trace row the policy gradient ``1[j = a] - π_j``; then every state moves by its
    trace times the step: ``v += β_c u(δ) e_v`` and ``W += α u(δ) e_W``. The caller zeroes
    the traces at the start of an episode. With λ = 0 this is :func:`update_crisp_into`.
    """
    cont = 0.0 if terminal else gamma
    delta = dot(weights, r) + cont * v[s2] - v[s]
    u = prospect_value(delta, loss_aversion, power)
    softmax_into(w[s], probs)
    decay = gamma * lam
    n_s, n_a = w.shape
    for i in range(n_s):
        ev[i] *= decay
        for j in range(n_a):
            ew[i, j] *= decay
    ev[s] = 1.0
    for j in range(n_a):
        ew[s, j] = (1.0 if j == a else 0.0) - probs[j]
    for i in range(n_s):
        if ev[i] != 0.0:
            v[i] += critic_rate * u * ev[i]
            for j in range(n_a):
                w[i, j] += actor_rate * u * ew[i, j]
    objective_critics_step(vk, s, r, s2, cont, critic_rate)
    return float(delta)


def update_model_into(
    w: FloatArray,
    v: FloatArray,
    vk: FloatArray,
    model: Model,
    weights: FloatArray,
    s: int,
    a: int,
    r: FloatArray,
    s2: int,
    terminal: bool,
    gamma: float,
    actor_rate: float,
    critic_rate: float,
    loss_aversion: float,
    power: int,
    probs: FloatArray,
) -> float:
    """One GPFMORL step whose TD target is the expectation under the learned model; δ.

    The transition is counted first (:func:`control.tabular.count_transition`); then ``δ =
    Σ_{s'} p̂(s' | s, a) (w · r̄ + γ (1 - ended(s')) V(s')) - V(s)`` drives the same critic
    and actor steps as :func:`update_crisp_into`. After one visit of (s, a) the two are the
    same update.
    """
    count_transition(model, s, a, r, s2, terminal)
    _, target = model_target(v, w, 0, 0.0, model, weights, s, a, gamma)
    delta = target - v[s]
    cont = 0.0 if terminal else gamma
    td_step(w, v, vk, s, a, r, s2, cont, delta, actor_rate, critic_rate, loss_aversion, power,
            probs)  # fmt: skip
    return float(delta)


def plan_state_into(
    w: FloatArray,
    v: FloatArray,
    model: Model,
    weights: FloatArray,
    s: int,
    gamma: float,
    actor_rate: float,
    loss_aversion: float,
    power: int,
    untried: float,
    greedy: bool,
    actor_decay: float,
    probs: FloatArray,
    q: FloatArray,
) -> None:
    """One planning step at crisp state s: Q̂(s, ·) from :func:`model_q_into`; the critic
    set to max_a Q̂(s, a) (``greedy``) or to its expectation under π(· | s); then every
    action's weight W ← (1 - actor_decay) W + α u(Q̂(s, a) - V(s)) (the all-action actor
    step: in a tabular softmax it is the natural gradient). A state never left (no action
    counted) is not planned."""
    if not model_q_into(v, w, 0, 0.0, model, weights, s, gamma, untried, q):
        return
    softmax_into(w[s], probs)
    if greedy:
        best = q[0]
        for a in range(1, q.shape[0]):
            best = max(best, q[a])
        v[s] = best
    else:
        v[s] = dot(probs, q)
    keep = 1.0 - actor_decay
    for a in range(w.shape[1]):
        w[s, a] = keep * w[s, a] + actor_rate * prospect_value(q[a] - v[s], loss_aversion, power)


def td_step(
    w: FloatArray,
    v: FloatArray,
    vk: FloatArray,
    s: int,
    a: int,
    r: FloatArray,
    s2: int,
    cont: float,
    delta: float,
    actor_rate: float,
    critic_rate: float,
    loss_aversion: float,
    power: int,
    probs: FloatArray,
) -> None:
    """What one TD error δ does on a crisp state: u = u(δ) (prospect theory), the actor's
    softmax-gradient step α u, the critic's β_c u, and the per-objective critics' own step
    (``cont``: γ, or 0 after a terminal s'). ``probs`` is scratch for π(· | s)."""
    u = prospect_value(delta, loss_aversion, power)
    actor_step(w, s, a, actor_rate * u, softmax_into(w[s], probs))
    v[s] += critic_rate * u
    objective_critics_step(vk, s, r, s2, cont, critic_rate)


def actor_step(w: FloatArray, s: int, a: int, step: float, probs: FloatArray) -> None:
    """W[s, j] += step · (1[j = a] - π_j): the softmax policy gradient of a crisp state."""
    for j in range(w.shape[1]):
        w[s, j] += step * ((1.0 if j == a else 0.0) - probs[j])


def entropy_step(w: FloatArray, s: int, step: float, probs: FloatArray) -> None:
    """W[s, j] += step · ∂H/∂W[s, j] = -step · π_j (ln π_j + H), H = -Σ π ln π; ``probs``
    is π(· | s) before the step. Zero at the uniform policy; raises H for a small step."""
    n = w.shape[1]
    h = 0.0
    for j in range(n):
        if probs[j] > 0.0:
            h -= probs[j] * math.log(probs[j])
    for j in range(n):
        if probs[j] > 0.0:
            w[s, j] -= step * probs[j] * (math.log(probs[j]) + h)


def objective_critics_step(
    vk: FloatArray, s: int, r: FloatArray, s2: int, cont: float, rate: float
) -> None:
    """The risk-neutral per-objective critics: V_k(s) += rate · (r_k + cont V_k(s') - V_k(s))."""
    for k in range(vk.shape[1]):
        vk[s, k] += rate * (r[k] + cont * vk[s2, k] - vk[s, k])


def update_per_action_crisp(
    w: FloatArray,
    qa: FloatArray,
    v: FloatArray,
    vk: FloatArray,
    weights: FloatArray,
    s: int,
    a: int,
    r: FloatArray,
    s2: int,
    terminal: bool,
    gamma: float,
    actor_rate: float,
    critic_rate: float,
    loss_aversion: float,
    power: int,
) -> float:
    """One step of the per-action structure; keeps ``v[s] = Σ_j π_j Q_j(s)`` for exploration."""
    cont = 0.0 if terminal else gamma
    delta = dot(weights, r) + cont * dot(softmax(w[s2]), qa[s2]) - qa[s, a]
    u = prospect_value(delta, loss_aversion, power)
    actor_step(w, s, a, actor_rate * u, softmax(w[s]))
    qa[s, a] += critic_rate * u
    v[s] = dot(softmax(w[s]), qa[s])
    objective_critics_step(vk, s, r, s2, cont, critic_rate)
    return float(delta)


def policy_fuzzy(w: FloatArray, beta: FloatArray) -> tuple[FloatArray, FloatArray]:
    """π(· | x) = Σ_i β_i p_i· and the rule probabilities p (n_rules, A)."""
    n_rules, n_a = w.shape
    p = np.zeros((n_rules, n_a))
    pi = np.zeros(n_a)
    for i in range(n_rules):
        p[i] = softmax(w[i])
        pi += beta[i] * p[i]
    return pi, p


def act_fuzzy(
    w: FloatArray,
    v: FloatArray,
    beta: FloatArray,
    u_act: float,
    noise_u: FloatArray,
    mode: int,
    threshold: float,
    tie_tol: float,
) -> int:
    """Behaviour action for fuzzy features β(x)."""
    pi, _ = policy_fuzzy(w, beta)
    return _choose(pi, dot(beta, v), u_act, noise_u, mode, threshold, tie_tol, np.empty_like(pi))


def update_fuzzy(
    w: FloatArray,
    v: FloatArray,
    vk: FloatArray,
    weights: FloatArray,
    beta: FloatArray,
    a: int,
    r: FloatArray,
    beta2: FloatArray,
    terminal: bool,
    gamma: float,
    actor_rate: float,
    critic_rate: float,
    loss_aversion: float,
    power: int,
) -> float:
    """One GPFMORL step for fuzzy features β(x) → β(x'); returns δ.

    ∂ ln π(a|x) / ∂W[i, j] = β_i p_ia (1[j = a] - p_ij) / π(a|x).
    """
    r_w = dot(weights, r)
    cont = 0.0 if terminal else gamma
    delta = r_w + cont * dot(beta2, v) - dot(beta, v)
    u = prospect_value(delta, loss_aversion, power)
    pi, p = policy_fuzzy(w, beta)
    pi_a = max(pi[a], 1e-300)
    for i in range(w.shape[0]):
        if beta[i] == 0.0:
            continue
        scale = actor_rate * u * beta[i] * p[i, a] / pi_a
        for j in range(w.shape[1]):
            w[i, j] += scale * ((1.0 if j == a else 0.0) - p[i, j])
    v += critic_rate * u * beta
    for k in range(vk.shape[1]):
        dk = r[k] + cont * dot(beta2, vk[:, k]) - dot(beta, vk[:, k])
        vk[:, k] += critic_rate * dk * beta
    return float(delta)
