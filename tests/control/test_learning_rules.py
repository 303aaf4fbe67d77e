"""Unit and property tests of the tabular and GPFMORL update rules (pure numpy)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from control import gpfmorl as gp
from control import tabular as tb
from control.fuzzy import one_hot_beta

finite = st.floats(-50, 50, allow_nan=False)


def test_argmax_ties_picks_uniformly_among_the_tied() -> None:
    values = np.array([1.0, 3.0, 3.0, 3.0 - 1e-12, 0.0])
    picks = [tb.argmax_ties(values, u, 1e-9) for u in np.linspace(0, 1, 300, endpoint=False)]
    assert {p: picks.count(p) for p in set(picks)} == {1: 100, 2: 100, 3: 100}
    assert tb.argmax_ties(values, 0.0, 0.0) == 1  # no tolerance: exact ties only


def test_epsilon_greedy_explores_with_probability_epsilon() -> None:
    values = np.array([0.0, 1.0, 0.0, 0.0])
    rng = np.random.default_rng(1)  # seed fixed
    acts = [tb.epsilon_greedy(values, rng.random(), rng.random(), 0.1, 1e-9) for _ in range(20000)]
    share = np.bincount(acts, minlength=4) / len(acts)
    assert share[1] == pytest.approx(0.9 + 0.1 / 4, abs=0.01)
    assert share[0] == pytest.approx(0.025, abs=0.005)


def test_q_and_sarsa_updates() -> None:
    q = np.zeros((3, 2))
    q[1] = [0.5, 1.0]
    tb.q_update(q, 0, 1, 1.0, 1, False, 0.5, 0.9)
    assert q[0, 1] == pytest.approx(0.5 * (1.0 + 0.9 * 1.0))
    tb.sarsa_update(q, 0, 0, 1.0, 1, 0, False, 0.5, 0.9)
    assert q[0, 0] == pytest.approx(0.5 * (1.0 + 0.9 * 0.5))
    tb.q_update(q, 2, 0, 1.0, 1, True, 1.0, 0.9)  # terminal: no bootstrap
    assert q[2, 0] == 1.0


@given(st.lists(st.tuples(finite, finite, finite), min_size=4, max_size=4),
       st.tuples(st.floats(0, 2), st.floats(0, 2), st.floats(0, 2)))  # fmt: skip
def test_moq_target_scalarises_like_q_learning(
    rows: list[tuple[float, ...]], w: tuple[float, ...]
) -> None:
    qk = np.zeros((2, 4, 3))
    qk[1] = np.array(rows)
    weights = np.array(w)
    r = np.array([1.0, -1.0, -0.2])
    before = tb.scalarised(qk[0], weights)[2]
    q = np.zeros((2, 4))
    q[0, 2] = before
    q[1] = tb.scalarised(qk[1], weights)
    tb.moq_update(qk, weights, 0, 2, r, 1, False, 0.3, 0.95, 1e-9)
    tb.q_update(q, 0, 2, float(r @ weights), 1, False, 0.3, 0.95)
    assert tb.scalarised(qk[0], weights)[2] == pytest.approx(q[0, 2], abs=1e-6)
    best = tb.best_scalarised_action(qk[1], weights, 1e-9)
    assert best == tb.argmax_ties(tb.scalarised(qk[1], weights), 0.0, 1e-9)


@given(finite, st.floats(1.0, 10.0), st.sampled_from([0, 1]))
def test_prospect_value_is_loss_averse_and_increasing(delta: float, lam: float, power: int) -> None:
    u = gp.prospect_value(delta, lam, power)
    assert math.copysign(1.0, u) == math.copysign(1.0, delta) or delta == 0.0
    assert gp.prospect_value(delta + 0.5, lam, power) > u
    if delta > 0:
        assert -gp.prospect_value(-delta, lam, power) == pytest.approx(lam * u)


@given(st.lists(st.floats(-1e6, 1e6), min_size=2, max_size=8))
def test_softmax_is_a_distribution_even_for_huge_weights(w: list[float]) -> None:
    p = gp.softmax(np.array(w))
    assert np.all(np.isfinite(p)) and np.all(p >= 0) and p.sum() == pytest.approx(1.0)


@given(st.floats(-1e6, 1e6))
def test_exploration_sigma_shrinks_with_value(v: float) -> None:
    s = gp.exploration_sigma(v)
    assert 0.0 <= s <= 1.0
    assert gp.exploration_sigma(v + 1.0) <= s


def test_box_muller_gives_standard_normals() -> None:
    rng = np.random.default_rng(3)  # seed fixed
    z = np.array([gp.box_muller(rng.random(), rng.random()) for _ in range(20000)]).ravel()
    assert abs(z.mean()) < 0.03 and abs(z.std() - 1.0) < 0.03


@settings(max_examples=60)
@given(st.integers(0, 7), st.integers(0, 3), st.integers(0, 7), st.booleans(),
       st.lists(st.floats(-1, 1), min_size=3, max_size=3),
       st.sampled_from([0, 1]), st.integers(0, 2**31))  # fmt: skip
def test_crisp_update_is_the_one_hot_case_of_the_fuzzy_update(
    s: int, a: int, s2: int, terminal: bool, r: list[float], power: int, seed: int
) -> None:
    rng = np.random.default_rng(seed)
    w0, v0, vk0 = rng.normal(size=(8, 4)), rng.normal(size=8), rng.normal(size=(8, 3))
    weights, reward = np.array([1.0, 1.0, 0.1]), np.array(r)
    crisp = (w0.copy(), v0.copy(), vk0.copy())
    fuzzy = (w0.copy(), v0.copy(), vk0.copy())
    args = (0.95, 0.05, 0.1, 2.25, power)
    d1 = gp.update_crisp(*crisp, weights, s, a, reward, s2, terminal, *args)
    d2 = gp.update_fuzzy(*fuzzy, weights, one_hot_beta(s, 8), a, reward, one_hot_beta(s2, 8),
                         terminal, *args)  # fmt: skip
    assert d1 == pytest.approx(d2)
    for x, y in zip(crisp, fuzzy, strict=True):
        np.testing.assert_allclose(x, y, atol=1e-12)
    noise = rng.random(4)
    for mode in (0, 1):
        assert gp.act_crisp(w0, v0, s, 0.37, noise, mode, 1e-6, 1e-9) == gp.act_fuzzy(
            w0, v0, one_hot_beta(s, 8), 0.37, noise, mode, 1e-6, 1e-9
        )


def test_actor_learns_the_better_action_in_a_bandit() -> None:
    """Two actions, one rewarded: the policy concentrates on it (seed fixed)."""
    rng = np.random.default_rng(0)
    w, v, vk = np.zeros((1, 2)), np.zeros(1), np.zeros((1, 1))
    for _ in range(2000):
        a = gp.act_crisp(w, v, 0, rng.random(), rng.random(2), 1, 1e-6, 1e-9)
        r = np.array([1.0 if a == 1 else 0.0])
        gp.update_crisp(w, v, vk, np.ones(1), 0, a, r, 0, True, 0.95, 0.1, 0.1, 2.25, 0)
    assert gp.softmax(w[0])[1] > 0.95


def test_config_validation_messages() -> None:
    with pytest.raises(ValueError, match="alpha"):
        tb.TabularConfig(alpha=0.0)
    with pytest.raises(ValueError, match="loss_aversion"):
        gp.GpfmorlConfig(loss_aversion=0.5)
    with pytest.raises(ValueError, match="exploration"):
        gp.GpfmorlConfig(exploration="boltzmann")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="trace_decay"):
        gp.GpfmorlConfig(trace_decay=1.5)
    with pytest.raises(ValueError, match="canonical"):
        gp.GpfmorlConfig(trace_decay=0.5, structure="per-action")


Tables = tuple[np.ndarray, np.ndarray, np.ndarray]


def _two_copies(seed: int) -> tuple[np.random.Generator, Tables, Tables]:
    """Random actor, critic and objective critics of 8 states × 4 actions, twice."""
    rng = np.random.default_rng(seed)
    w0, v0, vk0 = rng.normal(size=(8, 4)), rng.normal(size=8), rng.normal(size=(8, 3))
    return rng, (w0.copy(), v0.copy(), vk0.copy()), (w0.copy(), v0.copy(), vk0.copy())


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 7), st.integers(0, 3), st.integers(0, 7), st.booleans(),
       st.lists(st.floats(-1, 1), min_size=3, max_size=3), st.integers(0, 2**31))  # fmt: skip
def test_traces_with_lambda_zero_are_the_one_step_update(
    s: int, a: int, s2: int, terminal: bool, r: list[float], seed: int
) -> None:
    rng, one, traced = _two_copies(seed)
    weights, reward, args = np.array([1.0, 1.0, 0.1]), np.array(r), (0.95, 0.2, 0.05, 2.25, 0)
    ev, ew = rng.random(8), rng.random((8, 4))  # old traces vanish under λ = 0
    d1 = gp.update_crisp(*one, weights, s, a, reward, s2, terminal, *args)
    d2 = gp.update_traces_into(*traced, ev, ew, weights, s, a, reward, s2, terminal, *args,
                               0.0, np.empty(4))  # fmt: skip
    assert d1 == d2
    for x, y in zip(one, traced, strict=True):
        np.testing.assert_allclose(x, y, atol=1e-12)


def test_a_trace_carries_the_td_error_back_along_the_episode() -> None:
    # A chain 0 → 1 → 2 (terminal reward 1): with λ = 1 the final TD error also moves the
    # critic of state 0 by β_c γ δ, and the actor at state 0 towards the action taken there.
    w, v, vk = np.zeros((3, 2)), np.zeros(3), np.zeros((3, 1))
    ev, ew, probs = np.zeros(3), np.zeros((3, 2)), np.empty(2)
    one = np.ones(1)
    gp.update_traces_into(w, v, vk, ev, ew, one, 0, 1, np.zeros(1), 1, False,
                          0.9, 0.1, 0.5, 1.0, 0, 1.0, probs)  # fmt: skip
    assert v[0] == 0.0 and np.all(w == 0.0)  # nothing to learn yet
    delta = gp.update_traces_into(w, v, vk, ev, ew, one, 1, 1, np.ones(1), 2, True,
                                  0.9, 0.1, 0.5, 1.0, 0, 1.0, probs)  # fmt: skip
    assert delta == 1.0
    assert v[1] == pytest.approx(0.5) and v[0] == pytest.approx(0.5 * 0.9)
    assert w[0, 1] > 0 > w[0, 0] and w[1, 1] > 0 > w[1, 0]


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 7), st.integers(0, 3), st.integers(0, 7), st.booleans(),
       st.lists(st.floats(-1, 1), min_size=3, max_size=3), st.integers(0, 2**31))  # fmt: skip
def test_model_target_after_one_visit_is_the_sampled_update(
    s: int, a: int, s2: int, terminal: bool, r: list[float], seed: int
) -> None:
    _, one, model = _two_copies(seed)
    weights, reward, args = np.array([1.0, 1.0, 0.1]), np.array(r), (0.95, 0.2, 0.05, 2.25, 0)
    learned = tb.new_model(8, 4, 3)
    d1 = gp.update_crisp(*one, weights, s, a, reward, s2, terminal, *args)
    d2 = gp.update_model_into(*model, learned, weights, s, a, reward, s2,
                              terminal, *args, np.empty(4))  # fmt: skip
    assert d2 == pytest.approx(d1, abs=1e-12)
    for x, y in zip(one, model, strict=True):
        np.testing.assert_allclose(x, y, atol=1e-12)
    succ, counts = learned[0], learned[1]
    assert counts.sum() == 1.0 and succ[s, a, 0] == s2 and counts[s, a, 0] == 1.0


def test_model_target_is_the_mean_over_the_outcomes_seen() -> None:
    # (0, a=0) led to state 1 (reward 0) three times and to the terminal state 2 (reward 1)
    # once: the target is ¾ γ V(1) + ¼ · 1, whatever this step's outcome.
    w, v, vk = np.zeros((3, 1)), np.array([0.0, 2.0, 5.0]), np.zeros((3, 1))
    learned = tb.new_model(3, 1, 1)
    for s2, r, end in ((1, 0.0, False), (1, 0.0, False), (2, 1.0, True)):
        tb.count_transition(learned, 0, 0, np.array([r]), s2, end)
    delta = gp.update_model_into(w, v, vk, learned, np.ones(1), 0, 0,
                                 np.zeros(1), 1, False, 0.9, 0.1, 0.5, 1.0, 0,
                                 np.empty(1))  # fmt: skip
    assert delta == pytest.approx(0.75 * 0.9 * 2.0 + 0.25 * 1.0)
    with pytest.raises(ValueError, match="td_target"):
        gp.GpfmorlConfig(td_target="mean")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="canonical"):
        gp.GpfmorlConfig(td_target="model", trace_decay=0.5)


@settings(max_examples=80, deadline=None)
@given(st.lists(st.floats(-4, 4), min_size=4, max_size=4))
def test_entropy_step_raises_the_policy_entropy(row: list[float]) -> None:
    def entropy(x: np.ndarray) -> float:
        p = gp.softmax(x)
        return float(-(p * np.log(p)).sum())

    w = np.array([row])
    before = entropy(w[0])
    gp.entropy_step(w, 0, 1e-3, gp.softmax(w[0].copy()))
    assert entropy(w[0]) >= before - 1e-12
    uniform = np.zeros((1, 4))
    gp.entropy_step(uniform, 0, 0.5, gp.softmax(uniform[0]))
    np.testing.assert_allclose(uniform, 0.0, atol=1e-15)
    with pytest.raises(ValueError, match="actor_entropy"):
        gp.GpfmorlConfig(actor_entropy=-1.0)


def test_model_q_is_the_mean_over_outcomes_with_optimism_for_the_untried() -> None:
    model = tb.new_model(3, 2, 2)
    w = np.array([1.0, 0.5])
    tb.count_transition(model, 0, 0, np.array([1.0, 2.0]), 1, False)
    tb.count_transition(model, 0, 0, np.array([0.0, 0.0]), 2, True)
    tb.count_transition(model, 0, 0, np.array([0.0, 0.0]), 2, True)
    v = np.array([0.0, 0.6, 9.0])  # V of the terminal state 2 is never used
    out = np.zeros(2)
    assert tb.model_q_into(v, np.zeros((3, 2)), 0, 0.0, model, w, 0, 0.9, 0.7, out)
    assert out[0] == pytest.approx((1.0 * 1 + 0.5 * 2 + 0.9 * 0.6) / 3)
    assert out[1] == 0.7  # never tried: worth `untried`
    assert not tb.model_q_into(v, np.zeros((3, 2)), 0, 0.0, model, w, 1, 0.9, 0.7, out)
    small = tb.new_model(3, 2, 2, successors=2)  # a model that keeps two next states
    for s2 in (0, 1):
        tb.count_transition(small, 0, 0, np.zeros(2), s2, False)
    with pytest.raises(ValueError, match="more distinct next states"):
        tb.count_transition(small, 0, 0, np.zeros(2), 2, False)


def test_planning_steps_bootstrap_as_their_learner_does() -> None:
    """Q-learning's plan bootstraps from max Q(s'), SARSA's from the ε-greedy mean; GPFMORL's
    greedy critic is max Q̂(s, ·), its policy critic the mean under π, and its actor
    moves every action by u(Q̂(s, a) - V(s))."""
    model = tb.new_model(3, 2, 2)
    w = np.array([1.0, 0.0])
    tb.count_transition(model, 0, 0, np.array([0.0, 0.0]), 1, False)
    q = np.zeros((3, 2))
    q[1] = [1.0, 0.0]
    out = np.zeros(2)
    tb.plan_q_into(q, model, w, 0, 0.5, -1.0, False, 0.2, out)
    assert q[0].tolist() == [0.5, -1.0]
    tb.plan_q_into(q, model, w, 0, 0.5, -1.0, True, 0.2, out)
    assert q[0, 0] == pytest.approx(0.5 * (0.8 * 1.0 + 0.2 * 0.5))
    for greedy in (True, False):
        actor, v = np.zeros((3, 2)), np.array([0.0, 1.0, 0.0])
        probs, qbuf = np.zeros(2), np.zeros(2)
        gp.plan_state_into(actor, v, model, w, 0, 0.5, 0.1, 1.0, 0, 0.0, greedy, 0.0, probs,
                           qbuf)  # fmt: skip
        assert qbuf.tolist() == [0.5, 0.0]
        assert v[0] == pytest.approx(0.5 if greedy else 0.25)
        assert actor[0, 0] > actor[0, 1] and actor[0, 1] < 0.0  # toward the better action


def test_sarsa_lambda_carries_the_td_error_back_by_its_traces() -> None:
    """A hand-computed episode 0 -a1-> 1 -a0-> end (reward 1), then a revisit of (0, a1),
    α 0.5, γ 0.9, λ 0.8: the trace of (0, a1) is γλ = 0.72 when the reward arrives, so
    Q(0, a1) gets 0.5 · 1 · 0.72; the revisit tells replacing from accumulating traces."""
    results = {}
    for accumulating in (False, True):
        q, e = np.zeros((3, 2)), np.zeros((3, 2))
        tb.sarsa_lambda_update(q, e, 0, 1, 0.0, 1, 0, False, 0.5, 0.9, 0.8, accumulating)
        assert np.all(q == 0.0) and e[0, 1] == pytest.approx(0.72)  # δ 0: nothing yet
        tb.sarsa_lambda_update(q, e, 1, 0, 1.0, 2, 0, True, 0.5, 0.9, 0.8, accumulating)
        assert q[1, 0] == pytest.approx(0.5) and q[0, 1] == pytest.approx(0.36)
        assert e[1, 0] == pytest.approx(0.72) and e[0, 1] == pytest.approx(0.72**2)
        # δ = 0.9 · Q(1, a0) - Q(0, a1) = 0.45 - 0.36 = 0.09; (0, a1)'s trace is 1 or 1.5184
        tb.sarsa_lambda_update(q, e, 0, 1, 0.0, 1, 0, False, 0.5, 0.9, 0.8, accumulating)
        assert q[1, 0] == pytest.approx(0.5 + 0.5 * 0.09 * 0.72)
        results[accumulating] = q[0, 1]
    assert results[False] == pytest.approx(0.36 + 0.5 * 0.09 * 1.0)
    assert results[True] == pytest.approx(0.36 + 0.5 * 0.09 * (1.0 + 0.72**2))


def test_watkins_q_lambda_follows_the_greedy_policy_and_cuts_after_exploring() -> None:
    # 0 -a0-> 1 -a1-> end (reward 1), both actions greedy (ties), α 0.5, γ 0.9, λ 1
    q, e = np.zeros((3, 2)), np.zeros((3, 2))
    tb.q_lambda_update(q, e, 0, 0, 0.0, 1, False, 0.5, 0.9, 1.0, False, 1e-9)
    tb.q_lambda_update(q, e, 1, 1, 1.0, 2, True, 0.5, 0.9, 1.0, False, 1e-9)
    assert q[1, 1] == pytest.approx(0.5) and q[0, 0] == pytest.approx(0.5 * 0.9)
    assert q[0, 1] == 0.0 and q[1, 0] == 0.0
    # An exploratory (non-greedy) action cuts every older trace before its own update;
    # a greedy one keeps them.
    for action, older_moves in ((1, False), (0, True)):
        q, e = np.zeros((3, 2)), np.zeros((3, 2))
        q[0] = [1.0, 0.0]
        e[2, 0] = 0.5
        tb.q_lambda_update(q, e, 0, action, 1.0 + q[0, action], 1, True, 0.5, 0.9, 1.0, False,
                           1e-9)  # fmt: skip  # δ = 1 either way
        assert q[0, action] == pytest.approx([1.5, 0.5][action])
        assert q[2, 0] == (0.25 if older_moves else 0.0)
        assert bool(e[2, 0] > 0.0) is older_moves


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 7), st.integers(0, 3), st.integers(0, 7), st.integers(0, 3),
       st.booleans(), st.floats(-1, 1), st.booleans(), st.integers(0, 2**31))  # fmt: skip
def test_traces_with_lambda_zero_are_the_one_step_q_and_sarsa_updates(
    s: int, a: int, s2: int, a2: int, terminal: bool, r: float, accumulating: bool, seed: int
) -> None:
    """With λ = 0 a trace lives for one step: Q(λ) is Q-learning and SARSA(λ) is SARSA,
    to the last bit, and the traces are empty again afterwards."""
    q0 = np.random.default_rng(seed).normal(size=(8, 4))
    q1, q2, e = q0.copy(), q0.copy(), np.zeros((8, 4))
    tb.q_update(q1, s, a, r, s2, terminal, 0.3, 0.95)
    tb.q_lambda_update(q2, e, s, a, r, s2, terminal, 0.3, 0.95, 0.0, accumulating, 1e-9)
    np.testing.assert_array_equal(q1, q2)
    assert np.all(e == 0.0)
    tb.sarsa_update(q1, s, a, r, s2, a2, terminal, 0.3, 0.95)
    tb.sarsa_lambda_update(q2, e, s, a, r, s2, a2, terminal, 0.3, 0.95, 0.0, accumulating)
    np.testing.assert_array_equal(q1, q2)
    assert np.all(e == 0.0)


def test_trace_settings_are_checked() -> None:
    with pytest.raises(ValueError, match="trace_decay"):
        tb.TabularConfig(trace_decay=1.5)
    with pytest.raises(ValueError, match="traces must be one of replacing, accumulating"):
        tb.TabularConfig(traces="dutch")
