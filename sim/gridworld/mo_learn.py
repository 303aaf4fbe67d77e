"""GPFMORL on any tabular MO-Gymnasium environment, through the standard API only.

The learner sees what every MO-Gymnasium user sees: ``reset(seed=…)``, ``step(a)`` returning
a reward *vector*, ``terminated`` / ``truncated``, and the spaces. A :class:`StateIndex` turns
observations (``Discrete``, or an integer ``Box`` such as deep-sea-treasure's position or
resource-gathering's position-and-flags) into table rows; the update rules are the very
functions of ``control.gpfmorl`` that the compiled grid-world loop uses (plain Python here:
the environment's own ``step`` is Python anyway; the planning of ``gpfmorl-dyna``, a pass
over the whole table after each episode, runs compiled). Every GPFMORL configuration runs:
the thesis's canonical actor-critic, the published per-action structure, either
exploration, and the planning variant.

A truncated episode (time limit) is not a terminal one: its last step bootstraps from the
state it reached. The greedy policy (argmax of the actor's weights) is then measured by
rollouts: the mean discounted return vector ``Σ_t γ^t r_{t+1}`` at the learner's γ, the
quantity ``env.pareto_front(γ)`` lists.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from control import gpfmorl as gp
from control.gpfmorl import GpfmorlConfig
from control.tabular import floor_probability, new_model
from sim.gridworld.learn import KERNELS

__all__ = ["MoRun", "StateIndex", "evaluate_greedy", "train_gpfmorl"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]
_MAX_STATES = 1_000_000
_MAX_PLANNED_STATES = 100_000


class StateIndex:
    """Observation → row index for a finite observation space.

    ``Discrete(n, start)`` maps ``obs - start``; an integer ``Box`` with finite bounds maps
    its cells in row-major order over ``low..high`` (both ends included).
    """

    def __init__(self, space: gym.Space[Any]):
        if isinstance(space, spaces.Discrete):
            self.n = int(space.n)
            self._start = int(space.start)
            self._box = False
            return
        if (
            isinstance(space, spaces.Box)
            and np.issubdtype(space.dtype, np.integer)
            and np.all(np.isfinite(space.low))
            and np.all(np.isfinite(space.high))
        ):
            self._low = np.asarray(space.low, dtype=np.int64).ravel()
            high = np.asarray(space.high, dtype=np.int64).ravel()
            self._dims = tuple(int(x) for x in high - self._low + 1)
            self.n = int(np.prod(self._dims))
            self._box = True
            if self.n > _MAX_STATES:
                raise ValueError(f"{self.n} observation cells is too many for a table")
            return
        raise ValueError(
            f"GPFMORL's tables need a Discrete or integer Box observation space, got {space}"
        )

    def __call__(self, obs: Any) -> int:
        if not self._box:
            return int(obs) - self._start
        cell = np.asarray(obs, dtype=np.int64).ravel() - self._low
        return int(np.ravel_multi_index(tuple(cell), self._dims))


@dataclass(frozen=True)
class MoRun:
    """One training run: per-episode vector returns and the final tables."""

    returns: FloatArray  # (E, K) undiscounted per episode
    steps: IntArray  # (E,)
    w: FloatArray  # actor weights (S, A)
    v: FloatArray  # scalarised critic (S,)
    vk: FloatArray  # per-objective critics (S, K)
    index: StateIndex

    def greedy(self, tie_tol: float = 1e-9) -> IntArray:
        """The deterministic greedy policy over table rows (first of the tied best)."""
        best = self.w.max(axis=1, keepdims=True)
        out: IntArray = np.argmax(self.w >= best - tie_tol, axis=1).astype(np.int64)
        return out


def train_gpfmorl(
    env: gym.Env[Any, Any],
    weights: FloatArray,
    config: GpfmorlConfig,
    episodes: int,
    seed: int,
    start: MoRun | None = None,
    max_steps: int | None = None,
) -> MoRun:
    """Train GPFMORL on ``env`` with linear weights; ``start`` warm-starts from its tables;
    ``max_steps`` ends training once that many environment steps are taken (the episodes
    not reached keep zero returns and steps).

    Randomness: the environment is reset once with ``seed``; the learner's uniforms come
    from ``numpy.random.default_rng(seed)``, one row per step.
    """
    index = start.index if start is not None else StateIndex(env.observation_space)
    if config.td_target != "sample":
        raise ValueError("td_target 'model' is in the compiled grid-world loop only")
    if config.planning and index.n > _MAX_PLANNED_STATES:
        raise ValueError(
            f"planning sweeps every observation cell after each episode: at most "
            f"{_MAX_PLANNED_STATES:,}, this space has {index.n:,}"
        )
    if not isinstance(env.action_space, spaces.Discrete):
        raise ValueError(f"GPFMORL needs a Discrete action space, got {env.action_space}")
    n_a = int(env.action_space.n)
    w_obj = np.ascontiguousarray(weights, dtype=np.float64)
    k = w_obj.shape[0]
    if start is not None:
        w, vk = start.w.copy(), start.vk.copy()
        v = vk @ w_obj  # the critic of the new weights, from the per-objective ones
    else:
        w = np.zeros((index.n, n_a))
        v = np.full(index.n, config.critic_init)
        vk = np.zeros((index.n, k))
    qa = np.zeros((index.n, n_a))  # per-action critics (structure "per-action")
    visits = np.zeros(index.n)  # for the exploration floor
    ev, ew = np.zeros(index.n), np.zeros((index.n, n_a))  # GPFMORL(λ)'s traces
    rng = np.random.default_rng(seed)
    per_action = config.structure == "per-action"
    power = config.value_function_code
    returns = np.zeros((episodes, k))
    steps = np.zeros(episodes, dtype=np.int64)
    n_model = index.n if config.planning else 1  # the learned model (planning only)
    model = new_model(n_model, n_a, k)
    qbuf = np.empty(n_a)

    def plan(state: int) -> None:
        KERNELS.plan_state_into(
            w, v, model, w_obj, state, config.gamma, config.actor_rate, config.loss_aversion,
            power, config.critic_init, config.planning_critic == "greedy", config.actor_decay,
            probs, qbuf,
        )  # fmt: skip

    probs, scores = np.empty(n_a), np.empty(n_a)
    obs, _ = env.reset(seed=seed)
    budget = max_steps if max_steps is not None else -1
    for ep in range(episodes):
        if budget == 0:
            break
        if ep > 0:
            obs, _ = env.reset()
        s = index(obs)
        ev[:], ew[:] = 0.0, 0.0
        while True:
            row = rng.random(3 + n_a + n_a % 2)
            floor = floor_probability(config.exploration_floor, config.floor_visits, visits[s])
            if row[1] < floor:
                a = min(int(row[2] * n_a), n_a - 1)
            else:
                a = gp.act_crisp_into(
                    w, v, s, row[2], row[3:], config.exploration_code,
                    config.score_threshold, config.tie_tol, probs, scores,
                )  # fmt: skip
            visits[s] += 1.0
            obs, reward, terminated, truncated, _ = env.step(a)
            r = np.asarray(reward, dtype=np.float64)
            if r.shape != (k,):
                raise ValueError(f"the env's reward has shape {r.shape}; the weights have {k}")
            s2 = index(obs)
            args = (
                w_obj, s, a, r, s2, bool(terminated), config.gamma,
                config.actor_rate, config.critic_rate, config.loss_aversion, power,
            )  # fmt: skip
            if per_action:
                gp.update_per_action_crisp(w, qa, v, vk, *args)
            elif config.trace_decay > 0.0:
                gp.update_traces_into(w, v, vk, ev, ew, *args, config.trace_decay, probs)
            elif config.sampled_step:
                gp.update_crisp_into(w, v, vk, *args, probs)
                if config.actor_entropy > 0.0:  # probs: π(· | s) from before the update
                    gp.entropy_step(w, s, config.actor_rate * config.actor_entropy, probs)
            else:  # planning carries the critic and actor; the objectives' critics stay
                cont = 0.0 if terminated else config.gamma
                gp.objective_critics_step(vk, s, r, s2, cont, config.critic_rate)
            if config.planning:  # the model learns the transition; s is re-planned
                KERNELS.count_transition(model, s, a, r, s2, bool(terminated))
                plan(s)
            returns[ep] += r
            steps[ep] += 1
            budget -= 1
            s = s2
            if terminated or truncated or budget == 0:
                break
        if config.planning:
            for _ in range(config.planning_sweeps):
                for state in range(n_model):
                    plan(state)
    return MoRun(returns, steps, w, v, vk, index)


def evaluate_greedy(
    make_env: Callable[[], gym.Env[Any, Any]],
    run: MoRun,
    gamma: float,
    episodes: int,
    seed: int,
) -> tuple[FloatArray, FloatArray]:
    """Mean discounted return vector of ``run``'s greedy policy over ``episodes`` rollouts,
    and its standard error per objective (0 for one rollout)."""
    env = make_env()
    policy = run.greedy()
    totals = np.zeros((episodes, run.vk.shape[1]))
    obs, _ = env.reset(seed=seed)
    for ep in range(episodes):
        if ep > 0:
            obs, _ = env.reset()
        discount = 1.0
        while True:
            obs, reward, terminated, truncated, _ = env.step(int(policy[run.index(obs)]))
            totals[ep] += discount * np.asarray(reward, dtype=np.float64)
            discount *= gamma
            if terminated or truncated:
                break
    env.close()
    spread = totals.std(axis=0, ddof=1) / np.sqrt(episodes) if episodes > 1 else totals[0] * 0
    mean: FloatArray = totals.mean(axis=0)
    return mean, spread
