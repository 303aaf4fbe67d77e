"""GPFMORL through the standard MO-Gymnasium API, on MO-Gymnasium's own environments."""

from __future__ import annotations

import itertools
from dataclasses import replace

import gymnasium as gym
import mo_gymnasium as mo_gym
import numpy as np
import pytest
from gymnasium import spaces
from hypothesis import given, settings
from hypothesis import strategies as st

import sim.gridworld  # noqa: F401  (registers the helipad ids)
from control.gpfmorl import GpfmorlConfig
from sim.gridworld.learn import LearnerSpec
from sim.gridworld.mo_learn import StateIndex, evaluate_greedy, train_gpfmorl

TUNED = GpfmorlConfig(
    gamma=0.99, actor_rate=0.2, critic_rate=0.05, loss_aversion=1.0, critic_init=1.0
)

pytestmark = pytest.mark.filterwarnings("ignore:.*precision lowered by casting")


def test_state_index_of_a_discrete_space() -> None:
    index = StateIndex(spaces.Discrete(5, start=2))
    assert index.n == 5 and [index(x) for x in range(2, 7)] == [0, 1, 2, 3, 4]


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.integers(-3, 3), st.integers(0, 3)), min_size=1, max_size=3))
def test_state_index_of_an_integer_box_is_a_bijection(bounds: list[tuple[int, int]]) -> None:
    low = np.array([b[0] for b in bounds])
    high = low + np.array([b[1] for b in bounds])
    index = StateIndex(spaces.Box(low, high, dtype=np.int32))
    cells = itertools.product(*[range(lo, hi + 1) for lo, hi in zip(low, high, strict=True)])
    rows = [index(np.array(c, dtype=np.int32)) for c in cells]
    assert sorted(rows) == list(range(index.n))


def test_state_index_refuses_continuous_spaces() -> None:
    with pytest.raises(ValueError, match="Discrete or integer Box"):
        StateIndex(spaces.Box(0.0, 1.0, shape=(2,)))


def _dst_front_hit(config: GpfmorlConfig, weights: tuple[float, float], seed: int) -> bool:
    env = mo_gym.make("deep-sea-treasure-v0")
    run = train_gpfmorl(env, np.array(weights), config, 400, seed)
    value, spread = evaluate_greedy(lambda: mo_gym.make("deep-sea-treasure-v0"), run, 0.99, 2, 0)
    assert spread.tolist() == [0.0, 0.0]  # deterministic world, deterministic policy
    front = np.array(env.unwrapped.pareto_front(0.99))
    return bool(np.min(np.abs(front - value).max(axis=1)) < 1e-5)  # float32 rewards


def test_gpfmorl_reaches_a_treasure_of_the_front_on_deep_sea_treasure() -> None:
    # Tuned GPFMORL ends on a front point (a treasure by its shortest route), seed 0.
    assert _dst_front_hit(TUNED, (0.5, 0.5), seed=0)
    # The per-action structure runs through the same API.
    per_action = GpfmorlConfig(gamma=0.99, structure="per-action", exploration="sample")
    env = mo_gym.make("deep-sea-treasure-v0")
    run = train_gpfmorl(env, np.array([0.5, 0.5]), per_action, 50, 1)
    assert run.w.shape == (144, 4) and run.returns.shape == (50, 2)
    assert np.all(run.returns[:, 1] <= -1)  # every step costs a unit of time
    # So do the options beyond the thesis; traces change what is learned.
    plain = train_gpfmorl(env, np.array([0.5, 0.5]), TUNED, 40, 2)
    for extra in ({"trace_decay": 0.5}, {"exploration_floor": 0.3}, {"actor_entropy": 0.3}):
        other = train_gpfmorl(env, np.array([0.5, 0.5]), replace(TUNED, **extra), 40, 2)
        assert not np.array_equal(other.w, plain.w)


def test_resource_gathering_runs_and_warm_starting_rescalarises_the_critic() -> None:
    env = mo_gym.make("resource-gathering-v0")
    w1, w2 = np.array([0.2, 0.4, 0.4]), np.array([0.0, 1.0, 0.0])
    first = train_gpfmorl(env, w1, TUNED, 30, 0)
    assert first.w.shape == (6**4, 4) and first.vk.shape == (6**4, 3)
    assert np.all(first.steps <= 100)  # the env's time limit truncates
    second = train_gpfmorl(env, w2, TUNED, 0, 1, start=first)
    np.testing.assert_allclose(second.v, first.vk @ w2)
    np.testing.assert_array_equal(second.w, first.w)


def test_same_seed_same_run_and_reward_shape_is_checked() -> None:
    runs = [
        train_gpfmorl(gym.make("helipad/WindyHill-v0"), np.ones(3), TUNED, 5, 3) for _ in range(2)
    ]
    np.testing.assert_array_equal(runs[0].w, runs[1].w)
    np.testing.assert_array_equal(runs[0].returns, runs[1].returns)
    with pytest.raises(ValueError, match="reward has shape"):
        train_gpfmorl(gym.make("helipad/WindyHill-v0"), np.ones(2), TUNED, 1, 0)


def test_resource_gatherings_own_front_misses_the_safe_route_to_both_resources() -> None:
    """Why GPFMORL's regret on resource-gathering can be negative: MO-Gymnasium 1.3.2's
    hard-coded front has no point for the 18-step route that fetches gold and gem without
    stepping on an enemy, and that route strictly dominates one of its points."""
    env = mo_gym.make("resource-gathering-v0")
    env.reset(seed=0)
    up, down, left, right = range(4)
    route = [up, up, left, up, up, right, left, down, down, right, right, up, right,
             down, down, left, left, down]  # fmt: skip
    total, discount = np.zeros(3), 1.0
    for a in route:
        _, reward, terminated, _, _ = env.step(a)
        total += discount * reward
        discount *= 0.99
    assert terminated
    np.testing.assert_allclose(total, [0.0, 0.99**17, 0.99**17], rtol=1e-6)
    front = np.array(env.unwrapped.pareto_front(0.99))
    assert any(np.all(total >= p) and np.any(total > p) for p in front)


def test_the_planning_variant_runs_through_the_same_api_and_finds_a_far_treasure() -> None:
    """gpfmorl-dyna on deep-sea-treasure, w (0.5, 0.5), 1000 episodes, seed 0: the front's
    best point for these weights (the thesis variant settles on a near treasure, 1.7
    below); its model covers resource-gathering's 1,296 cells too."""
    dyna = replace(LearnerSpec("gpfmorl-dyna").gpfmorl, gamma=0.99)
    env = mo_gym.make("deep-sea-treasure-v0")
    w = np.array([0.5, 0.5])
    run = train_gpfmorl(env, w, dyna, 1000, 0)
    value, _ = evaluate_greedy(lambda: mo_gym.make("deep-sea-treasure-v0"), run, 0.99, 2, 0)
    front = np.array(env.unwrapped.pareto_front(0.99))
    assert np.min(np.abs(front - value).max(axis=1)) < 1e-5
    assert (front @ w).max() - value @ w < 1e-6
    rg = train_gpfmorl(mo_gym.make("resource-gathering-v0"), np.ones(3), dyna, 20, 0)
    assert rg.w.shape == (6**4, 4)
