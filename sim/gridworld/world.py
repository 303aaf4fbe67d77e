"""Grid worlds of the thesis: the 10×10 random walk and Windy Hill World.

States are numbered 1..N² row-major from the top-left (``s = N*(row-1) + col``) at the
edges of the API (config, CLI, paths); arrays inside are 0-based (``index = s - 1``).
Actions are North, East, South, West (0..3). The reward is a vector over objectives
(helipad, boundary[, hills]) for the state *entered*, i.e. the cell where the agent ends
after its move and any wind push.

The world is compiled once into a :class:`TransitionTable`: for each (state, action) up to
``K`` outcomes with probabilities, the next state, and per-state reward vectors and
terminal flags. Planners, the Gymnasium env and the fast learners all step the same table,
so they agree by construction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt

__all__ = [
    "ACTION_NAMES",
    "GridWorldConfig",
    "GridWorldConfigError",
    "TransitionTable",
    "WindMode",
    "build_table",
    "random_walk",
    "sample_outcome",
    "windy_hill",
]

ACTION_NAMES = ("north", "east", "south", "west")
# (d_row, d_col) for North, East, South, West.
_MOVES = ((-1, 0), (0, 1), (1, 0), (0, -1))

WindMode = Literal["none", "cross", "fixed", "column"]

THESIS_HILLS: tuple[tuple[int, float], ...] = (
    (43, -0.1),
    (53, -0.2),
    (34, -0.4),
    (35, -0.6),
    (36, -0.8),
)


class GridWorldConfigError(ValueError):
    """A grid-world configuration value is out of range; the message says how to fix it."""


@dataclass(frozen=True)
class GridWorldConfig:
    """Everything that defines a grid world. Ids are 1-based, as in the thesis."""

    name: str = "random-walk"
    size: int = 10
    start: int = 12
    goal: int = 46
    hills: tuple[tuple[int, float], ...] = ()
    wind_mode: WindMode = "none"
    wind_prob: float = 0.0
    # For wind_mode "fixed": the action index the wind pushes towards (0 N, 1 E, 2 S, 3 W).
    wind_direction: int = 0
    # For wind_mode "column": push north by this many cells in each column (Sutton & Barto).
    column_strength: tuple[int, ...] = ()
    goal_reward: float = 1.0
    boundary_reward: float = -1.0
    boundary_terminal: bool = False
    step_cap: int = 500
    discount: float = 0.95
    objective_names: tuple[str, ...] = field(init=False)

    def __post_init__(self) -> None:
        n_states = self.size * self.size
        if self.size < 3:
            raise GridWorldConfigError(f"size must be at least 3, got {self.size}")
        for label, sid in (("start", self.start), ("goal", self.goal)):
            if not 1 <= sid <= n_states:
                raise GridWorldConfigError(
                    f"{label} must be a state id in 1..{n_states}, got {sid}"
                )
        if self.start == self.goal:
            raise GridWorldConfigError("start and goal must be different states")
        for sid, cost in self.hills:
            if not 1 <= sid <= n_states:
                raise GridWorldConfigError(f"hill state must be in 1..{n_states}, got {sid}")
            if not math.isfinite(cost):
                raise GridWorldConfigError(f"hill cost at state {sid} must be finite, got {cost}")
        if not (0.0 <= self.wind_prob <= 1.0) or math.isnan(self.wind_prob):
            raise GridWorldConfigError(f"wind probability must be in [0, 1], got {self.wind_prob}")
        if self.wind_mode not in ("none", "cross", "fixed", "column"):
            raise GridWorldConfigError(
                f"wind mode must be none, cross, fixed or column, got {self.wind_mode!r}"
            )
        if not 0 <= self.wind_direction <= 3:
            raise GridWorldConfigError("wind direction must be an action index 0..3 (N, E, S, W)")
        if self.wind_mode == "column" and len(self.column_strength) != self.size:
            raise GridWorldConfigError(
                f"column wind needs one strength per column ({self.size}), "
                f"got {len(self.column_strength)}"
            )
        if self.step_cap < 1:
            raise GridWorldConfigError(f"step cap must be positive, got {self.step_cap}")
        if not 0.0 <= self.discount < 1.0:
            raise GridWorldConfigError(f"discount must be in [0, 1), got {self.discount}")
        names = ("helipad", "boundary") + (("hills",) if self.hills else ())
        object.__setattr__(self, "objective_names", names)

    @property
    def n_states(self) -> int:
        return self.size * self.size

    @property
    def n_objectives(self) -> int:
        return len(self.objective_names)

    def to_dict(self) -> dict[str, object]:
        return {
            "name": self.name,
            "size": self.size,
            "start": self.start,
            "goal": self.goal,
            "hills": [list(h) for h in self.hills],
            "wind_mode": self.wind_mode,
            "wind_prob": self.wind_prob,
            "wind_direction": self.wind_direction,
            "column_strength": list(self.column_strength),
            "goal_reward": self.goal_reward,
            "boundary_reward": self.boundary_reward,
            "boundary_terminal": self.boundary_terminal,
            "step_cap": self.step_cap,
            "discount": self.discount,
        }

    @classmethod
    def from_dict(cls, data: dict[str, object]) -> GridWorldConfig:
        d = dict(data)
        d["hills"] = tuple((int(s), float(c)) for s, c in d.get("hills", []))  # type: ignore[attr-defined]
        d["column_strength"] = tuple(int(x) for x in d.get("column_strength", []))  # type: ignore[attr-defined]
        return cls(**d)  # type: ignore[arg-type]


def random_walk(**overrides: object) -> GridWorldConfig:
    """The 10×10 random-walk world: helipad and boundary objectives, no wind."""
    return GridWorldConfig(**{"name": "random-walk", **overrides})  # type: ignore[arg-type]


def windy_hill(wind_prob: float = 0.2, **overrides: object) -> GridWorldConfig:
    """Windy Hill World: the thesis's five hills and stochastic cross-wind."""
    base: dict[str, object] = {
        "name": "windy-hill",
        "hills": THESIS_HILLS,
        "wind_mode": "cross",
        "wind_prob": wind_prob,
    }
    return GridWorldConfig(**{**base, **overrides})  # type: ignore[arg-type]


@dataclass(frozen=True, eq=False)
class TransitionTable:
    """The whole MDP as arrays (0-based states).

    ``next_state[s, a, k]`` and ``prob[s, a, k]`` list up to K outcomes of action ``a`` in
    state ``s`` (padding outcomes have probability 0); ``cum_prob`` is their running sum,
    so one uniform ``u`` picks the first outcome with ``u < cum_prob``. ``reward[s']`` is the
    reward vector for entering ``s'``; ``terminal[s']`` ends the episode. Transitions out of
    a terminal state are self-loops with zero reward (planners treat V(terminal) = 0).
    """

    config: GridWorldConfig
    next_state: npt.NDArray[np.int64]
    prob: npt.NDArray[np.float64]
    cum_prob: npt.NDArray[np.float64]
    reward: npt.NDArray[np.float64]
    terminal: npt.NDArray[np.bool_]
    boundary: npt.NDArray[np.bool_]

    @property
    def n_states(self) -> int:
        return int(self.next_state.shape[0])

    @property
    def n_actions(self) -> int:
        return int(self.next_state.shape[1])

    @property
    def start(self) -> int:
        """0-based start index."""
        return self.config.start - 1

    @property
    def goal(self) -> int:
        return self.config.goal - 1


def _move(size: int, row: int, col: int, action: int) -> tuple[int, int]:
    dr, dc = _MOVES[action]
    r, c = row + dr, col + dc
    if 0 <= r < size and 0 <= c < size:
        return r, c
    return row, col  # a move into the outer wall leaves the agent where it is


def _pushes(cfg: GridWorldConfig, action: int, col: int) -> list[tuple[float, int, int]]:
    """Wind outcomes after a move: (probability, cells, push action)."""
    p = cfg.wind_prob
    if cfg.wind_mode == "none" or p == 0.0:
        return [(1.0, 0, 0)]
    if cfg.wind_mode == "cross":
        left, right = (action - 1) % 4, (action + 1) % 4
        return [(1.0 - p, 0, 0), (p / 2.0, 1, left), (p / 2.0, 1, right)]
    if cfg.wind_mode == "fixed":
        return [(1.0 - p, 0, 0), (p, 1, cfg.wind_direction)]
    strength = cfg.column_strength[col]
    return [(1.0 - p, 0, 0), (p, strength, 0)]


def build_table(cfg: GridWorldConfig) -> TransitionTable:
    """Compile a config into its exact transition table."""
    n, size = cfg.n_states, cfg.size
    k_max = 3
    next_state = np.zeros((n, 4, k_max), dtype=np.int64)
    prob = np.zeros((n, 4, k_max), dtype=np.float64)
    boundary = np.zeros(n, dtype=np.bool_)
    for s in range(n):
        r, c = divmod(s, size)
        boundary[s] = r in (0, size - 1) or c in (0, size - 1)
    goal = cfg.goal - 1
    terminal = np.zeros(n, dtype=np.bool_)
    terminal[goal] = True
    if cfg.boundary_terminal:
        terminal |= boundary
    reward = np.zeros((n, cfg.n_objectives), dtype=np.float64)
    reward[goal, 0] = cfg.goal_reward
    reward[boundary, 1] = cfg.boundary_reward
    for sid, cost in cfg.hills:
        reward[sid - 1, 2] += cost
    for s in range(n):
        for a in range(4):
            if terminal[s]:
                next_state[s, a, 0], prob[s, a, 0] = s, 1.0
                continue
            r0, c0 = _move(size, *divmod(s, size), a)
            outcomes: dict[int, float] = {}
            for p, cells, push in _pushes(cfg, a, c0):
                if p == 0.0:
                    continue
                r1, c1 = r0, c0
                for _ in range(cells):
                    r1, c1 = _move(size, r1, c1, push)
                s1 = r1 * size + c1
                outcomes[s1] = outcomes.get(s1, 0.0) + p
            for k, (s1, p) in enumerate(outcomes.items()):
                next_state[s, a, k], prob[s, a, k] = s1, p
    cum = np.cumsum(prob, axis=2)
    cum[..., -1] = np.where(prob.sum(axis=2) > 0, 1.0 + 1e-12, cum[..., -1])
    # Padding slots after the last real outcome point at the last real next state.
    for k in range(1, k_max):
        pad = prob[..., k] == 0.0
        next_state[..., k] = np.where(pad, next_state[..., k - 1], next_state[..., k])
    return TransitionTable(cfg, next_state, prob, cum, reward, terminal, boundary)


def sample_outcome(table: TransitionTable, s: int, a: int, u: float) -> int:
    """The next state for uniform ``u`` in [0, 1): the first outcome with ``u < cum_prob``."""
    cum = table.cum_prob[s, a]
    k = 0
    while k < cum.shape[0] - 1 and u >= cum[k]:
        k += 1
    return int(table.next_state[s, a, k])
