"""The GPFMORL policy on the drone: image-grid state, translations.

**State.** The marker's image position (u, v) on an N×N grid. Fuzzy (default): one
triangular set per grid column over ``u`` and per grid row over ``v``, peaking at the cell
centres (shoulders at the outer cells), so rule ``row * N + col`` is "the marker is near
cell ``row * N + col + 1``" and at most four rules fire; crisp (``fuzzy=False``): β is the
one-hot cell, the special case. One extra rule, index N², is the *lost* state (no marker).

**Actions** (body-frame unit directions, forward/right): 4 translations forward, back,
left, right, or 8 with the diagonals.

**Objectives** (the reward vector of a transition, on the state entered): goal +1 in the
goal region, danger -1 on entering the outer ring, lost -1 on losing the marker; default
weights (1, 1, 2): losing the marker counts twice.

Updates and actions are :mod:`control.gpfmorl`'s ``update_fuzzy``/``act_fuzzy`` (and the
``*_crisp`` forms) applied to the rules that fire (a sparse slice, written back), so a
10×10 grid costs what a 5×5 one does. Files: :meth:`DronePolicy.save` /
:meth:`DronePolicy.load` through :mod:`control.policy_file`, algorithm
``"gpfmorl-drone"``; the metadata records the grid, actions, camera, weights, learner config
and whatever the trainer passes as ``training`` (episodes, seed, scenario config...).
"""

from __future__ import annotations

import dataclasses
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import numpy.typing as npt

from control.fuzzy_control import Partition
from control.gpfmorl import (
    GpfmorlConfig,
    act_crisp,
    act_fuzzy,
    policy_fuzzy,
    softmax,
    update_crisp,
    update_fuzzy,
)
from control.grid import GridConfig, Zone, cell_of, zone_of
from control.policy_file import PolicyFileCorrupt, load_policy, save_policy
from control.signals import CameraName

__all__ = [
    "ACTION_NAMES_4",
    "ACTION_NAMES_8",
    "ALGORITHM",
    "OBJECTIVES",
    "DronePolicy",
    "DronePolicyConfig",
    "action_directions",
    "transition_rewards",
]

ALGORITHM = "gpfmorl-drone"
OBJECTIVES = ("goal", "danger", "lost")
_D = 1.0 / math.sqrt(2.0)
_DIRECTIONS_8 = (
    (1.0, 0.0),
    (-1.0, 0.0),
    (0.0, -1.0),
    (0.0, 1.0),
    (_D, -_D),
    (_D, _D),
    (-_D, -_D),
    (-_D, _D),
)
ACTION_NAMES_4 = ("forward", "back", "left", "right")
ACTION_NAMES_8 = (*ACTION_NAMES_4, "forward-left", "forward-right", "back-left", "back-right")

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
State = tuple[float, float] | None  # the marker's (u, v), or None when lost


def action_directions(n_actions: int) -> tuple[tuple[float, float], ...]:
    """Unit (forward, right) body directions of the 4 or 8 actions."""
    if n_actions not in (4, 8):
        raise ValueError(f"n_actions must be 4 or 8, got {n_actions!r}")
    return _DIRECTIONS_8[:n_actions]


def transition_rewards(previous: Zone | None, zone: Zone) -> tuple[float, float, float]:
    """(goal, danger, lost) rewards of entering ``zone`` from ``previous``."""
    return (
        1.0 if zone == Zone.GOAL else 0.0,
        -1.0 if zone == Zone.DANGER and previous != Zone.DANGER else 0.0,
        -1.0 if zone == Zone.LOST and previous != Zone.LOST else 0.0,
    )


@dataclass(frozen=True)
class DronePolicyConfig:
    grid: GridConfig = field(default_factory=GridConfig)
    n_actions: int = 4
    fuzzy: bool = True
    camera: CameraName = CameraName.DOWN
    weights: tuple[float, float, float] = (1.0, 1.0, 2.0)
    learner: GpfmorlConfig = field(default_factory=GpfmorlConfig)

    def __post_init__(self) -> None:
        action_directions(self.n_actions)
        if len(self.weights) != 3 or not all(math.isfinite(w) and w >= 0 for w in self.weights):
            raise ValueError(f"weights must be 3 finite numbers >= 0, got {self.weights!r}")
        if self.learner.structure != "canonical":
            raise ValueError("DronePolicy uses the canonical GPFMORL structure")
        if self.learner.planning:
            raise ValueError("DronePolicy's fuzzy GPFMORL does not plan (it needs crisp states)")

    @property
    def n_rules(self) -> int:
        return self.grid.n_cells + 1  # + the lost state


class DronePolicy:
    """Actor and critics over the image grid; act, learn online, save and load."""

    def __init__(
        self,
        config: DronePolicyConfig,
        w: FloatArray | None = None,
        v: FloatArray | None = None,
        vk: FloatArray | None = None,
    ) -> None:
        self.config = config
        n, a = config.n_rules, config.n_actions
        init = config.learner.critic_init
        self.w = _array(w, (n, a), 0.0, "actor w")
        self.v = _array(v, (n,), init, "critic v")
        self.vk = _array(vk, (n, 3), init, "objective critics vk")
        self.weights = np.array(config.weights, dtype=np.float64)
        self.directions = action_directions(a)
        peaks = tuple(-1.0 + (k + 0.5) * 2.0 / config.grid.n for k in range(config.grid.n))
        self._partition = Partition(peaks)

    # --- features ---------------------------------------------------------------------

    def features(self, state: State) -> tuple[IntArray, FloatArray]:
        """(rule indices, β) of the rules that fire for a state (β sums to 1)."""
        lost = self.config.grid.n_cells
        if state is None or not (math.isfinite(state[0]) and math.isfinite(state[1])):
            return np.array([lost], dtype=np.intp), np.ones(1)
        u, v = state
        if not self.config.fuzzy:
            cell = cell_of(self.config.grid, u, v)
            assert cell is not None
            return np.array([cell - 1], dtype=np.intp), np.ones(1)
        n = self.config.grid.n
        pairs = [
            (row * n + col, wr * wc)
            for row, wr in self._partition.weights(v)
            for col, wc in self._partition.weights(u)
        ]
        return np.array([i for i, _ in pairs], dtype=np.intp), np.array([b for _, b in pairs])

    def zone(self, state: State) -> Zone:
        cell = None if state is None else cell_of(self.config.grid, *state)
        return zone_of(self.config.grid, self.config.camera, cell)

    # --- acting -------------------------------------------------------------------------

    def probabilities(self, state: State) -> FloatArray:
        """π(· | state)."""
        idx, beta = self.features(state)
        if len(idx) == 1:
            return softmax(self.w[idx[0]])
        pi, _ = policy_fuzzy(self.w[idx], beta)
        return pi

    def act(self, state: State, rng: np.random.Generator | None = None) -> int:
        """An action: greedy (rng None: argmax π, first of ties) or GPFMORL's exploration."""
        if rng is None:
            return int(np.argmax(self.probabilities(state)))
        c = self.config.learner
        u_act, noise = float(rng.random()), rng.random(self.config.n_actions)
        idx, beta = self.features(state)
        mode = c.exploration_code
        if len(idx) == 1:
            s = int(idx[0])
            return act_crisp(self.w, self.v, s, u_act, noise, mode, c.score_threshold, c.tie_tol)
        return act_fuzzy(
            self.w[idx], self.v[idx], beta, u_act, noise, mode, c.score_threshold, c.tie_tol
        )

    def direction(self, action: int) -> tuple[float, float]:
        return self.directions[action]

    def value(self, state: State) -> float:
        idx, beta = self.features(state)
        return float(beta @ self.v[idx])

    # --- learning -----------------------------------------------------------------------

    def learn(
        self,
        state: State,
        action: int,
        rewards: tuple[float, float, float],
        next_state: State,
        terminal: bool = False,
    ) -> float:
        """One GPFMORL update from a transition; returns the TD error δ."""
        if not 0 <= action < self.config.n_actions:
            raise ValueError(f"action must be in 0..{self.config.n_actions - 1}, got {action}")
        r = np.array(rewards, dtype=np.float64)
        if r.shape != (3,) or not np.all(np.isfinite(r)):
            raise ValueError(f"rewards must be 3 finite numbers, got {rewards!r}")
        c = self.config.learner
        hyper = (c.gamma, c.actor_rate, c.critic_rate, c.loss_aversion, c.value_function_code)
        idx, beta = self.features(state)
        idx2, beta2 = self.features(next_state)
        if len(idx) == 1 and len(idx2) == 1:
            s, s2 = int(idx[0]), int(idx2[0])
            return update_crisp(
                self.w, self.v, self.vk, self.weights, s, action, r, s2, terminal, *hyper
            )
        union = np.union1d(idx, idx2)
        b1, b2 = np.zeros(len(union)), np.zeros(len(union))
        b1[np.searchsorted(union, idx)] = beta
        b2[np.searchsorted(union, idx2)] = beta2
        w, v, vk = self.w[union], self.v[union], self.vk[union]
        delta = update_fuzzy(w, v, vk, self.weights, b1, action, r, b2, terminal, *hyper)
        self.w[union], self.v[union], self.vk[union] = w, v, vk
        return delta

    # --- files --------------------------------------------------------------------------

    def metadata(self, training: Mapping[str, object] | None = None) -> dict[str, object]:
        c = self.config
        return {
            "algorithm": ALGORITHM,
            "grid": c.grid.n,
            "grid_config": dataclasses.asdict(c.grid),
            "actions": c.n_actions,
            "action_names": list(ACTION_NAMES_8[: c.n_actions]),
            "fuzzy": c.fuzzy,
            "camera": str(c.camera),
            "objectives": list(OBJECTIVES),
            "weights": list(c.weights),
            "config": dataclasses.asdict(c.learner),
            "training": dict(training or {}),
        }

    def save(
        self, path: str | os.PathLike[str], training: Mapping[str, object] | None = None
    ) -> None:
        """Write the policy (atomic, self-checking); ``training`` records how it was trained."""
        arrays = {"actor_w": self.w, "critic_v": self.v, "critic_vk": self.vk}
        save_policy(path, arrays, self.metadata(training))

    @classmethod
    def load(
        cls,
        path: str | os.PathLike[str],
        *,
        grid: int | None = None,
        actions: int | None = None,
    ) -> tuple[DronePolicy, dict[str, object]]:
        """Load a policy (optionally requiring a grid size and action count) and its meta."""
        require: dict[str, object] = {}
        if grid is not None:
            require["grid"] = grid
        if actions is not None:
            require["actions"] = actions
        pf = load_policy(path, algorithm=ALGORITHM, require=require)
        meta = pf.meta
        try:
            config = DronePolicyConfig(
                grid=_grid_config(meta["grid_config"]),
                n_actions=int(meta["actions"]),
                fuzzy=bool(meta["fuzzy"]),
                camera=CameraName(meta["camera"]),
                weights=tuple(float(x) for x in meta["weights"]),  # type: ignore[arg-type]
                learner=GpfmorlConfig(**meta["config"]),
            )
            policy = cls(
                config,
                pf.arrays["actor_w"].copy(),
                pf.arrays["critic_v"].copy(),
                pf.arrays["critic_vk"].copy(),
            )
        except (KeyError, TypeError, ValueError) as err:
            raise PolicyFileCorrupt(
                Path(path),
                f"not a usable drone policy ({type(err).__name__}: {err}); retrain it",
            ) from err
        return policy, meta


def _grid_config(d: Mapping[str, object]) -> GridConfig:
    def pair(x: object) -> tuple[float, float]:
        if not isinstance(x, list | tuple) or len(x) != 2:
            raise ValueError(f"expected a pair of numbers, got {x!r}")
        return float(x[0]), float(x[1])

    n, half = d["n"], d["goal_half_width"]
    if not isinstance(n, int) or not isinstance(half, int | float):
        raise ValueError(f"grid_config n/goal_half_width malformed: {n!r}, {half!r}")
    return GridConfig(n, float(half), pair(d["down_goal_uv"]), pair(d["forward_goal_uv"]))


def _array(given: FloatArray | None, shape: tuple[int, ...], fill: float, what: str) -> FloatArray:
    if given is None:
        return np.full(shape, fill, dtype=np.float64)
    out = np.array(given, dtype=np.float64)
    if out.shape != shape or not np.all(np.isfinite(out)):
        raise ValueError(f"{what} must be a finite array of shape {shape}, got {out.shape}")
    return out
