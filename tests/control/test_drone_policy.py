"""Tests for control.drone_policy: features, acting, learning, files."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from control.drone_policy import (
    DronePolicy,
    DronePolicyConfig,
    action_directions,
    transition_rewards,
)
from control.fuzzy import RuleBase
from control.fuzzy_control import Partition
from control.gpfmorl import GpfmorlConfig, update_fuzzy
from control.grid import GridConfig, Zone
from control.policy_file import PolicyFileMismatch

SEED = 11


@pytest.mark.parametrize("n", [5, 10])
@given(u=st.floats(-1.0, 1.0), v=st.floats(-1.0, 1.0))
def test_sparse_features_equal_the_dense_rule_base(n: int, u: float, v: float) -> None:
    pol = DronePolicy(DronePolicyConfig(GridConfig(n)))
    idx, beta = pol.features((u, v))
    dense = np.zeros(n * n + 1)
    dense[idx] = beta
    peaks = tuple(-1.0 + (k + 0.5) * 2.0 / n for k in range(n))
    sets = Partition(peaks).sets()
    ref = RuleBase((sets, sets)).normalised(np.array([v, u]))  # rule = row * n + col
    assert dense[:-1] == pytest.approx(ref, abs=1e-12)
    assert len(idx) <= 4


def test_crisp_features_are_the_cell_and_lost_is_its_own_state() -> None:
    pol = DronePolicy(DronePolicyConfig(fuzzy=False))
    idx, beta = pol.features((0.0, 0.0))
    assert list(idx) == [12] and list(beta) == [1.0]
    idx, _ = pol.features(None)
    assert list(idx) == [25]
    idx, _ = pol.features((math.nan, 0.0))
    assert list(idx) == [25]


def test_rewards_vector() -> None:
    assert transition_rewards(Zone.SAFE, Zone.GOAL) == (1.0, 0.0, 0.0)
    assert transition_rewards(Zone.SAFE, Zone.DANGER) == (0.0, -1.0, 0.0)
    assert transition_rewards(Zone.DANGER, Zone.DANGER) == (0.0, 0.0, 0.0)
    assert transition_rewards(Zone.DANGER, Zone.LOST) == (0.0, 0.0, -1.0)


def test_actions() -> None:
    assert action_directions(4) == ((1.0, 0.0), (-1.0, 0.0), (0.0, -1.0), (0.0, 1.0))
    assert all(math.hypot(*d) == pytest.approx(1.0) for d in action_directions(8))
    with pytest.raises(ValueError, match="4 or 8"):
        action_directions(6)


def test_sparse_learning_equals_the_dense_update() -> None:
    rng = np.random.default_rng(SEED)
    print("seed", SEED)
    pol = DronePolicy(DronePolicyConfig(GridConfig(10), n_actions=8))
    pol.w[:] = rng.normal(size=pol.w.shape)
    pol.v[:] = rng.normal(size=pol.v.shape)
    w, v, vk = pol.w.copy(), pol.v.copy(), pol.vk.copy()
    s, s2 = (0.13, -0.42), (0.05, -0.33)

    def dense(state: tuple[float, float]) -> np.ndarray:
        out = np.zeros(101)
        i, b = pol.features(state)
        out[i] = b
        return out

    c = pol.config.learner
    hyper = (c.gamma, c.actor_rate, c.critic_rate, c.loss_aversion, c.value_function_code)
    r = np.array([0.0, -1.0, 0.0])
    ref = update_fuzzy(w, v, vk, pol.weights, dense(s), 3, r, dense(s2), False, *hyper)
    got = pol.learn(s, 3, (0.0, -1.0, 0.0), s2)
    assert got == pytest.approx(ref)
    assert pol.w == pytest.approx(w) and pol.v == pytest.approx(v) and pol.vk == pytest.approx(vk)


def _train(pol: DronePolicy, rng: np.random.Generator, episodes: int) -> None:
    """A toy grid task: actions move the marker one cell; goal = centre."""
    step = 2.0 / pol.config.grid.n
    for _ in range(episodes):
        state: tuple[float, float] | None = (rng.uniform(-0.9, 0.9), rng.uniform(-0.9, 0.9))
        zone = pol.zone(state)
        for _ in range(30):
            assert state is not None
            a = pol.act(state, rng)
            f, r = pol.direction(a)
            # flying forward moves the marker down the image, right moves it left
            nxt = (state[0] - r * step, state[1] + f * step)
            lost = abs(nxt[0]) > 1 or abs(nxt[1]) > 1
            nstate = None if lost else nxt
            nzone = pol.zone(nstate)
            pol.learn(state, a, transition_rewards(zone, nzone), nstate, lost or nzone == Zone.GOAL)
            if lost or nzone == Zone.GOAL:
                break
            state, zone = nstate, nzone


@pytest.mark.parametrize("fuzzy", [True, False])
def test_learning_finds_the_goal(fuzzy: bool) -> None:
    rng = np.random.default_rng(SEED)
    print("seed", SEED)
    pol = DronePolicy(DronePolicyConfig(fuzzy=fuzzy))
    _train(pol, rng, 400)
    # greedy from the marker high in the image (pad ahead): fly forward
    assert pol.direction(pol.act((0.0, -0.6)))[0] > 0
    assert pol.direction(pol.act((0.6, 0.0)))[1] > 0  # marker right: fly right


def test_save_load_round_trip(tmp_path: Path) -> None:
    rng = np.random.default_rng(SEED)
    pol = DronePolicy(DronePolicyConfig(GridConfig(10), n_actions=8, fuzzy=True))
    _train(pol, rng, 20)
    path = tmp_path / "drone.policy"
    pol.save(path, training={"episodes": 20, "seed": SEED, "scenario": {"wind_m_s": 1.0}})
    back, meta = DronePolicy.load(path, grid=10, actions=8)
    assert np.array_equal(back.w, pol.w) and np.array_equal(back.vk, pol.vk)
    assert back.config == pol.config
    assert meta["training"] == {"episodes": 20, "seed": SEED, "scenario": {"wind_m_s": 1.0}}
    assert back.act((0.3, 0.2)) == pol.act((0.3, 0.2))
    back.learn((0.1, 0.1), 0, (1.0, 0.0, 0.0), (0.0, 0.0))  # loaded arrays are writable
    with pytest.raises(PolicyFileMismatch, match="grid"):
        DronePolicy.load(path, grid=5)


def test_validation() -> None:
    with pytest.raises(ValueError, match="shape"):
        DronePolicy(DronePolicyConfig(), w=np.zeros((3, 4)))
    with pytest.raises(ValueError, match="action must be"):
        DronePolicy(DronePolicyConfig()).learn(None, 9, (0.0, 0.0, 0.0), None)
    with pytest.raises(ValueError, match="weights"):
        DronePolicyConfig(weights=(1.0, -1.0, 1.0))
    with pytest.raises(ValueError, match="does not plan"):
        DronePolicyConfig(learner=GpfmorlConfig(planning=True))
