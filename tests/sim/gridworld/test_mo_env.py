"""The grid worlds as MO-Gymnasium environments, checked as MO-Gymnasium checks its own."""

from __future__ import annotations

import pickle

import gymnasium as gym
import mo_gymnasium as mo_gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env, data_equivalence

import sim.gridworld  # noqa: F401  (registers the env ids)
from sim.gridworld.front import pareto_front
from sim.gridworld.world import random_walk

IDS = ["helipad/RandomWalk-v0", "helipad/WindyHill-v0"]


class _LinearReward(mo_gym.wrappers.LinearReward):  # type: ignore[misc]
    """MO-Gymnasium's LinearReward puts one shared weight array into every step's info,
    which Gymnasium 1.4's checker rejects (for MO-Gymnasium's own environments too); this
    copy is the only change, so the check below is the one MO-Gymnasium runs."""

    def step(self, action):  # type: ignore[no-untyped-def]
        out = super().step(action)
        out[4]["reward_weights"] = self.w.copy()
        return out


@pytest.mark.filterwarnings("ignore:.*is different from the unwrapped version")
@pytest.mark.parametrize("env_id", [*IDS, "deep-sea-treasure-v0", "resource-gathering-v0"])
def test_mo_gymnasium_make_and_its_api_checks(env_id: str) -> None:
    env = _LinearReward(mo_gym.make(env_id))
    check_env(env, skip_render_check=True)  # scalarised: Gymnasium's checker without warnings
    inner = env.unwrapped
    assert inner.reward_dim == inner.reward_space.shape[0]
    inner.reset(seed=0)
    space = np.random.default_rng(0)
    for _ in range(200):
        _, reward, terminated, truncated, _ = inner.step(int(space.integers(4)))
        assert inner.reward_space.contains(reward)
        if terminated or truncated:
            inner.reset()


@pytest.mark.parametrize("env_id", IDS)
def test_pickled_env_continues_identically(env_id: str) -> None:
    env = mo_gym.wrappers.LinearReward(mo_gym.make(env_id, wind_prob=0.3))
    env.reset(seed=4)
    twin = pickle.loads(pickle.dumps(env))
    data_equivalence(env.reset(), twin.reset())
    for a in (2, 2, 1, 1, 0, 3):
        data_equivalence(env.step(a), twin.step(a))


@pytest.mark.parametrize("env_id", IDS)
def test_same_seed_same_rollout(env_id: str) -> None:
    runs = []
    for _ in range(2):
        env = mo_gym.make(env_id, wind_prob=0.3)
        obs, _ = env.reset(seed=11)
        trace = [int(obs)]
        for t in range(60):
            obs, reward, terminated, truncated, _ = env.step(t % 4)
            trace += [int(obs), *reward.tolist(), terminated, truncated]
            if terminated or truncated:
                env.reset(seed=11)
        runs.append(trace)
    assert runs[0] == runs[1]


def test_linear_reward_is_the_weighted_vector() -> None:
    weights = np.array([1.0, 0.5, 0.1], dtype=np.float32)
    env = mo_gym.wrappers.LinearReward(mo_gym.make("helipad/WindyHill-v0"), weights)
    env.reset(seed=0)
    _, scalar, *_, info = env.step(2)
    assert scalar == pytest.approx(float(info["vector_reward"] @ weights))


def test_pareto_front_method_returns_the_exact_ccs() -> None:
    env = gym.make("helipad/WindyHill-v0", wind_prob=0.0).unwrapped
    front = env.pareto_front(0.95)
    assert isinstance(front, list) and all(v.shape == (3,) for v in front)
    np.testing.assert_allclose(front, pareto_front(env.config, 0.95).values)
    front[0][:] = 0  # the cache hands out copies
    np.testing.assert_allclose(env.pareto_front(0.95)[0], [0.95**6, 0.0, -0.1 * 0.95**3])
    # A larger discount is worth more at the helipad: the front moves with γ.
    assert env.pareto_front(0.99)[0][0] == pytest.approx(0.99**6)
    rw = gym.make("helipad/RandomWalk-v0").unwrapped
    np.testing.assert_allclose(rw.pareto_front(0.9), pareto_front(random_walk(), 0.9).values)
    with pytest.raises(ValueError, match="gamma"):
        rw.pareto_front(1.0)
