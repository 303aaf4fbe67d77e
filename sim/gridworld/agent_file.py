"""A trained grid-world agent in one policy file: its tables plus how it was trained.

The file (``control.policy_file``) records the algorithm, its hyperparameters, the world
config, the objective weights, the episodes and the seed, so that loading it for another
world, or as another algorithm, fails with a message instead of acting on wrong tables.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from control.gpfmorl import GpfmorlConfig
from control.policy_file import PolicyFileCorrupt, load_policy, save_policy
from control.tabular import TabularConfig, greedy_policy, scalarised
from sim.gridworld.learn import LearnerSpec, family_of
from sim.gridworld.world import GridWorldConfig

__all__ = ["TrainedAgent", "load_agent", "save_agent"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class TrainedAgent:
    spec: LearnerSpec
    world: GridWorldConfig
    weights: tuple[float, ...]
    arrays: dict[str, FloatArray]
    training: dict[str, Any]

    def greedy_policy(self) -> npt.NDArray[np.int64]:
        """The deterministic greedy policy (S,) of this agent's tables."""
        tie = self.spec.tabular.tie_tol
        if "q" in self.arrays:
            return greedy_policy(self.arrays["q"], tie)
        if "qk" in self.arrays:
            w = np.asarray(self.weights)
            sq = np.stack([scalarised(qk_s, w) for qk_s in self.arrays["qk"]])
            return greedy_policy(sq, tie)
        return greedy_policy(self.arrays["w"], self.spec.gpfmorl.tie_tol)


def save_agent(path: Path, agent: TrainedAgent) -> Path:
    meta = {
        "algorithm": agent.spec.algorithm,
        "config": agent.spec.hyperparameters(),
        "world": agent.world.to_dict(),
        "weights": list(agent.weights),
        "objectives": list(agent.world.objective_names),
        "training": agent.training,
    }
    return save_policy(path, agent.arrays, meta)


def _spec(algorithm: str, config: dict[str, Any]) -> LearnerSpec:
    if family_of(algorithm) == "gpfmorl":
        return LearnerSpec(algorithm, gpfmorl=GpfmorlConfig(**config))
    return LearnerSpec(algorithm, tabular=TabularConfig(**config))


def load_agent(path: Path, world: GridWorldConfig | None = None) -> TrainedAgent:
    """Load an agent; with ``world`` given, the file must have been trained for it."""
    require = {"world": world.to_dict()} if world is not None else None
    pf = load_policy(path, require=require)
    meta = pf.meta
    try:
        spec = _spec(meta["algorithm"], dict(meta["config"]))
        trained_for = GridWorldConfig.from_dict(dict(meta["world"]))
        weights = tuple(float(x) for x in meta["weights"])
    except (KeyError, TypeError, ValueError) as exc:
        raise PolicyFileCorrupt(Path(path), f"not a grid-world agent ({exc})") from exc
    arrays = {k: np.array(v, dtype=np.float64) for k, v in pf.arrays.items()}
    n_s = trained_for.n_states
    if any(a.shape[0] != n_s for a in arrays.values()):
        raise PolicyFileCorrupt(Path(path), f"tables do not have {n_s} states")
    return TrainedAgent(spec, trained_for, weights, arrays, dict(meta.get("training", {})))
