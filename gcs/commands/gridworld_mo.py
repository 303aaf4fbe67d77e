"""``helipad gridworld mo-gym``: GPFMORL on a tabular MO-Gymnasium environment.

    helipad gridworld mo-gym --env deep-sea-treasure-v0 --weights 0.5,0.5 --episodes 1000
    helipad gridworld mo-gym --env resource-gathering-v0 --weights 0.2,0.4,0.4 \\
        --set gpfmorl.structure=per-action
    helipad gridworld mo-gym --env deep-sea-treasure-v0 --learner gpfmorl-dyna

The environment is made with ``mo_gymnasium.make`` and used through the standard API only
(reset, step, vector reward); any registered id with a finite observation space works,
MO-Gymnasium's own or ``helipad/WindyHill-v0``. After training, the greedy policy's mean
discounted return vector (at the learner's γ, ``--set gpfmorl.gamma=…``; default 0.99 here,
as morl-baselines evaluates these environments) is compared with the best the environment's
``pareto_front(γ)`` offers for the same weights.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import time
import warnings
from typing import Any

from gcs.commands.args import positive_int, seed
from gcs.commands.gridworld import parse_settings, parse_weights, set_arg
from gcs.errors import UsageError

__all__ = ["register", "run"]

DEFAULT_GAMMA = 0.99


def register(gsub: Any) -> None:
    p = gsub.add_parser(
        "mo-gym",
        help="train GPFMORL on a tabular MO-Gymnasium environment (deep-sea-treasure, …)",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--env", default="deep-sea-treasure-v0", help="a registered environment id")
    p.add_argument("--weights", default=None, help="linear weights, one per objective")
    p.add_argument("--episodes", type=positive_int, default=1000, help="training episodes")
    p.add_argument("--eval-episodes", type=positive_int, default=50, help="greedy rollouts")
    p.add_argument("--seed", type=seed, default=0, help="random seed (default 0)")
    p.add_argument(
        "--learner",
        choices=("gpfmorl", "gpfmorl-dyna"),
        default="gpfmorl",
        help="the thesis's GPFMORL (default) or its planning variant",
    )
    set_arg(p)
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(handler=_handler)


def run(
    env_id: str,
    weights_text: str | None,
    settings: list[str] | None,
    episodes: int,
    eval_episodes: int,
    seed_value: int,
    learner: str = "gpfmorl",
) -> dict[str, Any]:
    """Train and evaluate; the record ``--json`` prints."""
    import gymnasium as gym
    import numpy as np
    from mo_gymnasium.utils import make as mo_make

    import sim.gridworld  # noqa: F401  (registers the helipad ids)
    from sim.gridworld.learn import LearnerSpec
    from sim.gridworld.mo_learn import evaluate_greedy, train_gpfmorl

    spec = parse_settings(settings).get(learner) or LearnerSpec(learner)
    config = spec.gpfmorl
    if not any(item.startswith(f"{learner}.gamma=") for item in settings or []):
        config = dataclasses.replace(config, gamma=DEFAULT_GAMMA)

    def make() -> gym.Env[Any, Any]:
        with warnings.catch_warnings():  # MO-Gymnasium's float64 bounds on float32 boxes
            warnings.filterwarnings("ignore", message=".*precision lowered by casting")
            return mo_make(env_id)

    try:
        env = make()
    except gym.error.Error as exc:
        raise UsageError(f"--env {env_id!r}: {exc}") from None
    reward_space = getattr(env.unwrapped, "reward_space", None)
    if reward_space is None:
        raise UsageError(f"--env {env_id!r} is not a multi-objective environment")
    pareto_front = getattr(env.unwrapped, "pareto_front", None)
    if not callable(pareto_front):
        raise UsageError(f"--env {env_id!r} has no pareto_front(gamma) to compare with")
    n_obj = int(reward_space.shape[0])
    weights = parse_weights(weights_text, n_obj, env_id)
    w = np.asarray(weights)
    t0 = time.perf_counter()
    try:
        result = train_gpfmorl(env, w, config, episodes, seed_value)
    except ValueError as exc:
        raise UsageError(f"--env {env_id!r}: {exc}") from None
    train_s = time.perf_counter() - t0
    value, stderr = evaluate_greedy(make, result, config.gamma, eval_episodes, 1)
    front = np.array(pareto_front(config.gamma))
    scores = front @ w
    best = int(np.argmax(scores))
    nearest = int(np.argmin(np.abs(front - value).max(axis=1)))
    return {
        "env": env_id,
        "learner": learner,
        "weights": list(weights),
        "gamma": config.gamma,
        "episodes": episodes,
        "seed": seed_value,
        "hyperparameters": dataclasses.asdict(config),
        "train_steps": int(result.steps.sum()),
        "steps_per_s": round(float(result.steps.sum()) / train_s),
        "greedy_value": value.tolist(),
        "greedy_value_stderr": stderr.tolist(),
        "greedy_scalarised": float(value @ w),
        "front_best_scalarised": float(scores[best]),
        "front_best_value": front[best].tolist(),
        "regret": float(scores[best] - value @ w),
        "nearest_front_point": front[nearest].tolist(),
        "on_front": bool(np.abs(front[nearest] - value).max() < 1e-5),  # float32 rewards
    }


def _vec(xs: list[float]) -> str:
    return "(" + ", ".join(f"{x:.3f}" for x in xs) + ")"


def _handler(args: argparse.Namespace) -> int:
    record = run(args.env, args.weights, args.set, args.episodes, args.eval_episodes, args.seed,
                 args.learner)  # fmt: skip
    if args.json:
        print(json.dumps(record))
        return 0
    print(
        f"GPFMORL on {record['env']}, weights {','.join(f'{x:g}' for x in record['weights'])}, "
        f"γ {record['gamma']:g}: {record['episodes']} episodes, "
        f"{record['train_steps']} steps ({record['steps_per_s']:,} steps/s)"
    )
    print(
        f"greedy policy: {_vec(record['greedy_value'])} ± {_vec(record['greedy_value_stderr'])} "
        f"→ {record['greedy_scalarised']:.4f}; "
        f"best on the front {_vec(record['front_best_value'])} → "
        f"{record['front_best_scalarised']:.4f} (regret {record['regret']:.4f}"
        f"{', on the front' if record['on_front'] else ''})"
    )
    return 0
