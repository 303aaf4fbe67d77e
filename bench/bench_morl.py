"""GPFMORL beside morl-baselines' tabular multi-policy learners, in one run.

    python -m venv /tmp/morl && /tmp/morl/bin/pip install -e '.[morl]'   # torch: a separate env
    /tmp/morl/bin/python bench/bench_morl.py [--seeds 3] [--steps 40000] [--weights 11]

On deep-sea-treasure (MO-Gymnasium's) and Windy Hill (``helipad/WindyHill-v0``, wind 0.1):
the same budget of environment steps per learner and seed, then every learned policy
evaluated by rollouts with one shared discount (γ 0.99), and the non-dominated set of those
value vectors scored with morl-baselines' own indicators: hypervolume (deep-sea-treasure:
morl-baselines' reference point (0, -25); Windy Hill: 0.5 below the exact front's worst value
of each objective) and expected utility over 100 equally spaced weights
(``equally_spaced_weights``), beside the same for the environment's exact front.

Learners: GPFMORL (the thesis's, tuned) and GPFMORL-Dyna, each trained on the 11 equally
spaced weights with an equal share of the steps, cold-started (``sim.gridworld.mo_learn``);
morl-baselines' multi-policy MO Q-learning with optimistic linear support (``MPMOQLearning``,
its defaults but γ 0.99 and the same number of weights) and Pareto Q-learning (``PQL``, γ
0.99, ε from 1 to 0.1 over the budget). Steps/s: training steps over training wall time.
Prints a markdown table for docs/gridworld-study.md.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import math
import signal
import time
import warnings
from collections.abc import Callable
from dataclasses import replace
from functools import partial
from typing import Any

import gymnasium as gym
import numpy as np
from mo_gymnasium.utils import make as mo_make

import sim.gridworld  # noqa: F401  (registers helipad/WindyHill-v0)
from sim.gridworld.learn import LearnerSpec
from sim.gridworld.mo_learn import evaluate_greedy, train_gpfmorl

warnings.filterwarnings("ignore")
GAMMA = 0.99
PQL_LIMIT_S = 180  # PQL's Pareto sets grow without bound in a stochastic world
ENVS = {
    "deep-sea-treasure": ("deep-sea-treasure-v0", {}, 1),
    "windy-hill": ("helipad/WindyHill-v0", {"wind_prob": 0.1}, 20),
}  # id, kwargs, evaluation rollouts per policy (deterministic world: 1)


def _make(env_id: str, kwargs: dict[str, Any]) -> Callable[[], gym.Env[Any, Any]]:
    return lambda: mo_make(env_id, **kwargs)


class _ArrayObservation(gym.ObservationWrapper[Any, Any, Any]):
    """A ``Discrete`` observation as a one-element integer array: morl-baselines' MO
    Q-learning keys its table by ``tuple(obs)`` and PQL indexes by ``ravel_multi_index``.
    The world and its rewards are unchanged."""

    def __init__(self, env: gym.Env[Any, Any]) -> None:
        super().__init__(env)
        n = int(env.observation_space.n)  # type: ignore[attr-defined]
        self.observation_space = gym.spaces.Box(0, n - 1, shape=(1,), dtype=np.int64)

    def observation(self, observation: Any) -> Any:
        return np.array([int(observation)], dtype=np.int64)


def _arrays(make: Callable[[], gym.Env[Any, Any]]) -> Callable[[], gym.Env[Any, Any]]:
    def made() -> gym.Env[Any, Any]:
        env = make()
        return (
            _ArrayObservation(env)
            if isinstance(env.observation_space, gym.spaces.Discrete)
            else env
        )

    return made


def _ours(name: str, make: Callable[[], Any], weights: list[np.ndarray], steps: int, *,
          seed: int, rollouts: int) -> tuple[list[np.ndarray], int]:  # fmt: skip
    spec = LearnerSpec(name)
    config = replace(spec.gpfmorl, gamma=GAMMA)
    if name == "gpfmorl":  # the study's tuned point
        config = replace(config, actor_rate=0.2, critic_rate=0.05, loss_aversion=1.0,
                         critic_init=1.0)  # fmt: skip
    values, taken = [], 0
    share = steps // len(weights)
    for i, w in enumerate(weights):
        run = train_gpfmorl(make(), np.asarray(w), config, 10**9, seed * 1000 + i,
                            max_steps=share)  # fmt: skip
        taken += int(run.steps.sum())
        value, _ = evaluate_greedy(make, run, GAMMA, rollouts, seed)
        values.append(value)
    return values, taken


def _mpmoq(make: Callable[[], Any], n_weights: int, steps: int, *, seed: int, rollouts: int,
           ref: np.ndarray) -> tuple[list[np.ndarray], int]:  # fmt: skip
    from morl_baselines.common.evaluation import policy_evaluation_mo  # type: ignore[import-not-found]
    from morl_baselines.multi_policy.multi_policy_moqlearning.mp_mo_q_learning import (  # type: ignore[import-not-found]
        MPMOQLearning,
    )

    make = _arrays(make)
    agent = MPMOQLearning(make(), gamma=GAMMA, weight_selection_algo="ols", epsilon_ols=0.0,
                          seed=seed, log=False)  # fmt: skip
    with contextlib.redirect_stdout(io.StringIO()):  # its linear support prints every step
        agent.train(total_timesteps=steps, eval_env=make(), ref_point=ref,
                    timesteps_per_iteration=steps // n_weights)  # fmt: skip
    env = make()
    values = [policy_evaluation_mo(p, env, p.weights, rep=rollouts)[3] for p in agent.policies]
    return values, int(agent.global_step)


def _pql(make: Callable[[], Any], steps: int, *, seed: int, rollouts: int, ref: np.ndarray
         ) -> tuple[list[np.ndarray], int]:  # fmt: skip
    del rollouts  # PQL tracks each of its vectors once, as morl-baselines evaluates it
    from morl_baselines.multi_policy.pareto_q_learning.pql import PQL  # type: ignore[import-not-found]

    make = _arrays(make)
    agent = PQL(make(), ref, gamma=GAMMA, initial_epsilon=1.0, epsilon_decay_steps=steps,
                final_epsilon=0.1, seed=seed, log=False)  # fmt: skip

    def stop(signum: int, frame: Any) -> None:
        raise TimeoutError

    previous = signal.signal(signal.SIGALRM, stop)
    signal.alarm(PQL_LIMIT_S)
    try:
        agent.train(total_timesteps=steps, eval_env=make(), ref_point=ref)
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    env = make()
    return [agent.track_policy(v, env) for v in agent.get_local_pcs(state=0)], steps


def main() -> None:
    from morl_baselines.common.pareto import filter_pareto_dominated  # type: ignore[import-not-found]
    from morl_baselines.common.performance_indicators import expected_utility, hypervolume  # type: ignore[import-not-found]
    from morl_baselines.common.weights import equally_spaced_weights  # type: ignore[import-not-found]

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--steps", type=int, default=40_000, help="environment steps per run")
    parser.add_argument("--weights", type=int, default=11, help="training weights (ours, OLS)")
    parser.add_argument("--envs", default="deep-sea-treasure,windy-hill")
    args = parser.parse_args()
    rows: list[tuple[Any, ...]] = []
    for env_name in args.envs.split(","):
        env_id, kwargs, rollouts = ENVS[env_name]
        make = _make(env_id, kwargs)
        front = np.array(make().unwrapped.pareto_front(GAMMA), dtype=np.float64)  # type: ignore[attr-defined]
        dim = front.shape[1]
        ref = (np.array([0.0, -25.0]) if env_name == "deep-sea-treasure"
               else front.min(axis=0) - 0.5)  # fmt: skip
        eval_w = equally_spaced_weights(dim, 100)
        train_w = equally_spaced_weights(dim, args.weights)
        rows.append((env_name, "exact front", hypervolume(ref, list(front)),
                     expected_utility(list(front), eval_w), len(front), None, ref))  # fmt: skip
        learners = {
            "GPFMORL (thesis, tuned)": partial(_ours, "gpfmorl", make, train_w, args.steps),
            "GPFMORL-Dyna": partial(_ours, "gpfmorl-dyna", make, train_w, args.steps),
            "MPMOQLearning (OLS)": partial(_mpmoq, make, args.weights, args.steps, ref=ref),
            "PQL": partial(_pql, make, args.steps, ref=ref),
        }
        for label, learn in learners.items():
            hvs, eus, sizes, rates = [], [], [], []
            for seed in range(args.seeds):
                t0 = time.perf_counter()
                try:
                    values, taken = learn(seed=seed, rollouts=rollouts)
                except TimeoutError:
                    print(f"{env_name} {label} seed {seed}: not done in {PQL_LIMIT_S} s",
                          flush=True)  # fmt: skip
                    break
                wall = time.perf_counter() - t0
                found = filter_pareto_dominated(np.array(values, dtype=np.float64))
                hvs.append(hypervolume(ref, list(found)))
                eus.append(expected_utility(list(found), eval_w))
                sizes.append(len(found))
                rates.append(taken / wall)
                print(f"{env_name} {label} seed {seed}: HV {hvs[-1]:.3f} EU {eus[-1]:.4f} "
                      f"points {sizes[-1]} {rates[-1]:.0f} steps/s", flush=True)  # fmt: skip
            if not hvs:
                rows.append((env_name, label, math.nan, math.nan, math.nan, math.nan, ref))
                continue
            rows.append((env_name, label, float(np.mean(hvs)), float(np.mean(eus)),
                         float(np.mean(sizes)), float(np.median(rates)), ref))  # fmt: skip
    print(f"\n{args.seeds} seeds × {args.steps} steps, γ {GAMMA}, {args.weights} weights\n")
    print("| environment | learner | hypervolume | expected utility | points | steps/s |")
    print("|---|---|---|---|---|---|")
    for env_name, label, hv, eu, n, rate, ref in rows:
        if rate is not None and math.isnan(rate):
            print(f"| {env_name} | {label} | not done in {PQL_LIMIT_S} s of training | | | |")
            continue
        speed = "—" if rate is None else f"{rate:,.0f}"
        ref_text = f" (ref {np.round(ref, 3).tolist()})" if rate is None else ""
        print(f"| {env_name}{ref_text} | {label} | {hv:.3f} | {eu:.4f} | {n:g} | {speed} |")


if __name__ == "__main__":
    main()
