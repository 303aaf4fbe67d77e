"""Gymnasium environments for the grid worlds, with vector rewards (MO-Gymnasium style).

``step`` returns a numpy reward vector (float32, one entry per objective) and the env has
a ``reward_space`` Box, as MO-Gymnasium's environments do, so morl-baselines style code
can consume it; ``LinearReward``-style scalarisation is a dot product with the weights.
Observations are 0-based state indices (``Discrete(N²)``); ``info["state_id"]`` is the
1-based id of the thesis. ``env.unwrapped.table`` is the exact transition table.

Registered ids: ``helipad/RandomWalk-v0`` and ``helipad/WindyHill-v0`` (keyword arguments
override the config fields, e.g. ``gymnasium.make("helipad/WindyHill-v0", wind_prob=0.1)``);
``mo_gymnasium.make`` takes the same ids once ``sim.gridworld`` is imported. As MO-Gymnasium's
environments do, each has ``reward_dim`` and ``pareto_front(gamma)``: here the exact convex
coverage set of the start state (``sim.gridworld.front``), computed from the transition table.
"""

from __future__ import annotations

from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from sim.gridworld.world import (
    ACTION_NAMES,
    GridWorldConfig,
    build_table,
    random_walk,
    sample_outcome,
    windy_hill,
)

__all__ = ["GridWorldEnv", "make_random_walk", "make_windy_hill", "register_envs"]

RewardVector = npt.NDArray[np.float32]


class GridWorldEnv(gym.Env[np.int64, np.int64]):
    """One grid world; the episode ends at the helipad and is truncated at the step cap."""

    metadata: dict[str, Any] = {"render_modes": ["ansi"], "render_fps": 4}  # noqa: RUF012

    def __init__(self, config: GridWorldConfig | None = None, render_mode: str | None = None):
        self.config = config if config is not None else random_walk()
        self.table = build_table(self.config)
        n = self.config.n_states
        self.observation_space = spaces.Discrete(n)
        self.action_space = spaces.Discrete(len(ACTION_NAMES))
        low = np.minimum(self.table.reward.min(axis=0), 0.0).astype(np.float32)
        high = np.maximum(self.table.reward.max(axis=0), 0.0).astype(np.float32)
        self.reward_space = spaces.Box(low=low, high=high, dtype=np.float32)
        self.reward_dim = self.config.n_objectives
        self._fronts: dict[float, list[npt.NDArray[np.float64]]] = {}
        self.render_mode = render_mode
        self._state = self.table.start
        self._steps = 0

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.int64, dict[str, Any]]:
        super().reset(seed=seed)
        self._state, self._steps = self.table.start, 0
        return np.int64(self._state), {"state_id": self._state + 1}

    def step(
        self, action: np.int64 | int
    ) -> tuple[np.int64, RewardVector, bool, bool, dict[str, Any]]:
        a = int(action)
        if not self.action_space.contains(np.int64(a)):
            raise ValueError(f"action must be 0..3 (N, E, S, W), got {action!r}")
        u = float(self.np_random.random())
        s2 = sample_outcome(self.table, self._state, a, u)
        self._state = s2
        self._steps += 1
        reward = self.table.reward[s2].astype(np.float32)
        terminated = bool(self.table.terminal[s2])
        truncated = not terminated and self._steps >= self.config.step_cap
        info = {"state_id": s2 + 1, "boundary": bool(self.table.boundary[s2])}
        return np.int64(s2), reward, terminated, truncated, info

    def pareto_front(self, gamma: float) -> list[npt.NDArray[np.float64]]:
        """The discounted front at ``gamma`` as MO-Gymnasium returns it: a list of vectors.

        It is the exact convex coverage set (every point optimal for some linear weights,
        each Pareto-optimal), not the concave parts of the Pareto front: see
        :mod:`sim.gridworld.front`. Computed once per ``gamma`` (a few seconds with wind).
        """
        from sim.gridworld.front import pareto_front

        key = float(gamma)
        if key not in self._fronts:
            self._fronts[key] = [p.value.copy() for p in pareto_front(self.config, key).points]
        return [v.copy() for v in self._fronts[key]]

    def render(self) -> str | None:
        size, rows = self.config.size, []
        hills = {sid - 1 for sid, _ in self.config.hills}
        for r in range(size):
            cells = []
            for c in range(size):
                s = r * size + c
                mark = (
                    "A"
                    if s == self._state
                    else "H"
                    if s == self.table.goal
                    else "^"
                    if s in hills
                    else "#"
                    if self.table.boundary[s]
                    else "."
                )
                cells.append(mark)
            rows.append(" ".join(cells))
        return "\n".join(rows)


def make_random_walk(**overrides: Any) -> GridWorldEnv:
    render_mode = overrides.pop("render_mode", None)
    return GridWorldEnv(random_walk(**overrides), render_mode=render_mode)


def make_windy_hill(wind_prob: SupportsFloat = 0.2, **overrides: Any) -> GridWorldEnv:
    render_mode = overrides.pop("render_mode", None)
    return GridWorldEnv(windy_hill(float(wind_prob), **overrides), render_mode=render_mode)


def register_envs() -> None:
    """Register the ids with Gymnasium (idempotent)."""
    for env_id, entry in (
        ("helipad/RandomWalk-v0", "sim.gridworld.env:make_random_walk"),
        ("helipad/WindyHill-v0", "sim.gridworld.env:make_windy_hill"),
    ):
        if env_id not in gym.registry:
            # Vector rewards: the passive checker expects a scalar (MO-Gymnasium does the same).
            gym.register(id=env_id, entry_point=entry, disable_env_checker=True)
