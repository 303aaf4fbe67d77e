"""The exact front (convex coverage set) against every deterministic policy of small worlds."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sim.gridworld.front import (
    convex_coverage_set,
    corner_weights,
    non_dominated,
    pareto_front,
)
from sim.gridworld.solver import evaluate_vectors, solve
from sim.gridworld.world import GridWorldConfig, build_table, random_walk, windy_hill

# The study's four settings: (wind, weights).
SETTINGS = ((0.1, (1, 1, 1)), (0.2, (1, 1, 1)), (0.1, (1, 1, 0.1)), (0.2, (1, 1, 0.1)))


def _all_policies(table) -> np.ndarray:  # type: ignore[no-untyped-def]
    """Every deterministic policy (terminal states fixed to action 0): (4^live, S)."""
    live = np.flatnonzero(~table.terminal)
    combos = np.array(list(itertools.product(range(4), repeat=live.shape[0])), dtype=np.int64)
    out = np.zeros((combos.shape[0], table.n_states), dtype=np.int64)
    out[:, live] = combos
    return out


def _simplex(n: int, d: int, seed: int) -> np.ndarray:
    w = np.random.default_rng(seed).dirichlet(np.ones(d), size=n)
    return np.vstack([np.eye(d), np.full((1, d), 1.0 / d), w])


small_worlds = st.builds(
    lambda start, shift, hills, wind, gamma, terminal: GridWorldConfig(
        name="small",
        size=3,
        start=start,
        goal=(start - 1 + shift) % 9 + 1,
        hills=tuple((s, c) for s, c in hills if s != (start - 1 + shift) % 9 + 1),
        wind_mode="cross" if wind > 0 else "none",
        wind_prob=wind,
        boundary_terminal=terminal,
        discount=gamma,
    ),
    start=st.integers(1, 9),
    shift=st.integers(1, 8),
    hills=st.lists(
        st.tuples(st.integers(1, 9), st.sampled_from([-1.0, -0.5, -0.25, -0.1])),
        min_size=1,
        max_size=3,
        unique_by=lambda h: h[0],
    ),
    wind=st.sampled_from([0.0, 0.1, 0.3]),
    gamma=st.sampled_from([0.5, 0.8, 0.95]),
    terminal=st.booleans(),
)


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(cfg=small_worlds)
def test_ccs_is_the_upper_convex_surface_of_every_deterministic_policy(
    cfg: GridWorldConfig,
) -> None:
    table = build_table(cfg)
    front = convex_coverage_set(table)
    everything = evaluate_vectors(table, _all_policies(table))[:, table.start]  # (N, K)
    ccs = front.values
    # 1. Every linear weight's optimum over all policies is attained on the CCS.
    weights = np.vstack([_simplex(300, ccs.shape[1], 1), corner_weights(ccs)])
    np.testing.assert_allclose((ccs @ weights.T).max(0), (everything @ weights.T).max(0), atol=1e-9)
    # 2. Each CCS point is what its own policy achieves, and some deterministic policy has it.
    for p in front.points:
        np.testing.assert_allclose(evaluate_vectors(table, p.policy[None])[0, table.start], p.value)
        assert np.min(np.max(np.abs(everything - p.value), axis=1)) < 1e-9
    # 3. Every CCS point is Pareto-optimal among all policies (not merely weakly).
    for v in ccs:
        geq = np.all(everything >= v - 1e-9, axis=1)
        better = np.any(everything > v + 1e-9, axis=1)
        assert not np.any(geq & better), f"{v} is dominated"
    # 4. No point is redundant: without it the optimum drops at a corner weight of the rest.
    for i in range(ccs.shape[0] if ccs.shape[0] > 1 else 0):
        rest = np.delete(ccs, i, axis=0)
        corners = corner_weights(rest)
        assert np.max(corners @ ccs[i] - (rest @ corners.T).max(0)) > 1e-9


def test_ccs_is_smaller_than_the_pareto_front_where_the_front_is_concave() -> None:
    # A windy 3×3 world with compromises that no linear weight prefers: the full Pareto
    # front of the deterministic policies (10 points) has points the CCS (3) leaves out.
    cfg = GridWorldConfig(
        name="small",
        size=3,
        start=8,
        goal=6,
        hills=((3, -1.0), (4, -1.0)),
        wind_mode="cross",
        wind_prob=0.1,
        discount=0.9,
    )
    table = build_table(cfg)
    everything = evaluate_vectors(table, _all_policies(table))[:, table.start]
    uniq = np.unique(np.round(everything, 12), axis=0)
    pareto = uniq[non_dominated(uniq)]
    ccs = convex_coverage_set(table).values
    assert (len(ccs), len(pareto)) == (3, 10)
    for v in ccs:  # but all of the CCS is on the Pareto front
        assert np.min(np.max(np.abs(pareto - v), axis=1)) < 1e-9


@pytest.fixture(scope="module")
def windy_fronts() -> dict[float, object]:
    return {wind: pareto_front(windy_hill(wind), 0.95) for wind in (0.0, 0.1, 0.2)}


@pytest.mark.slow
@pytest.mark.parametrize(("wind", "weights"), SETTINGS)
def test_windy_hill_front_holds_every_study_optimum(
    windy_fronts: dict[float, object], wind: float, weights: tuple[float, ...]
) -> None:
    front = windy_fronts[wind]
    w = np.asarray(weights, dtype=float)
    best, point = front.best(w)  # type: ignore[attr-defined]
    v_star = solve(build_table(windy_hill(wind)), w).value_at_start
    assert best == pytest.approx(v_star, abs=1e-9)
    assert float(point.value @ w) == pytest.approx(v_star, abs=1e-9)


@pytest.mark.slow
def test_windy_hill_without_wind_has_the_thesis_families(
    windy_fronts: dict[float, object],
) -> None:
    front = windy_fronts[0.0]
    paths = {tuple(p.path) for p in front.points}  # type: ignore[attr-defined]
    # blue: 7 moves over the small hill (43) only; green: 9 moves around both hills
    assert (12, 13, 23, 33, 43, 44, 45, 46) in paths
    assert (12, 13, 14, 15, 16, 17, 27, 37, 47, 46) in paths
    assert len(paths) == 2  # red (7 moves over the tall hill) is dominated by blue here
    values = front.values  # type: ignore[attr-defined]
    np.testing.assert_allclose(values[0], [0.95**6, 0.0, -0.1 * 0.95**3], atol=1e-12)
    np.testing.assert_allclose(values[1], [0.95**8, 0.0, 0.0], atol=1e-12)


@pytest.mark.slow
def test_wind_makes_the_front_rich_and_every_point_non_dominated(
    windy_fronts: dict[float, object],
) -> None:
    for wind in (0.1, 0.2):
        values = windy_fronts[wind].values  # type: ignore[attr-defined]
        assert len(values) > 50  # boundary risk trades against hills and time in many ways
        assert non_dominated(values).all()


def test_random_walk_front_is_one_point_and_gamma_is_checked() -> None:
    front = pareto_front(random_walk(), 0.9)
    assert len(front.points) == 1 and front.gamma == 0.9
    np.testing.assert_allclose(front.values[0], [0.9**6, 0.0])
    for bad in (1.0, -0.1, float("nan")):
        with pytest.raises(ValueError, match="gamma"):
            pareto_front(random_walk(), bad)


def test_corner_weights_of_two_and_three_objectives() -> None:
    # Two objectives: two points cross where w·(1, 0) = w·(0, 1), i.e. w = (½, ½).
    np.testing.assert_allclose(
        corner_weights(np.array([[1.0, 0.0], [0.0, 1.0]])), [[0, 1], [0.5, 0.5], [1, 0]]
    )
    # One point: only the simplex's corners.
    np.testing.assert_allclose(corner_weights(np.array([[0.3, 0.2, 0.1]])), np.eye(3)[::-1])
    # Three unit points: the centre is where all three tie.
    corners = corner_weights(np.eye(3))
    assert any(np.allclose(c, 1 / 3) for c in corners)


@settings(max_examples=60, deadline=None)
@given(
    st.lists(
        st.tuples(*[st.floats(-2, 2, allow_nan=False) for _ in range(3)]),
        min_size=1,
        max_size=12,
    )
)
def test_corner_weights_are_on_the_simplex_and_the_max_is_linear_between_them(
    pts: list[tuple[float, float, float]],
) -> None:
    v = np.array(pts)
    corners = corner_weights(v)
    assert np.all(corners >= 0) and np.allclose(corners.sum(axis=1), 1.0)
    # The points best at some corner weight are the upper envelope of w ↦ max_i w·v_i:
    # every weight's maximum is attained by one of them.
    at_corners = v @ corners.T  # (points, corners)
    top = np.any(at_corners >= at_corners.max(axis=0) - 1e-9, axis=1)
    weights = _simplex(200, 3, 2)
    np.testing.assert_allclose((v[top] @ weights.T).max(0), (v @ weights.T).max(0), atol=1e-9)
    assert all(c.tolist() in corners.tolist() for c in np.eye(3))


def test_non_dominated() -> None:
    v = np.array([[1.0, 0.0], [0.0, 1.0], [0.5, 0.5], [0.4, 0.4], [1.0, 0.0]])
    assert non_dominated(v).tolist() == [True, True, True, False, True]


@settings(max_examples=80, deadline=None)
@given(st.lists(st.tuples(*[st.integers(-3, 3) for _ in range(3)]), min_size=1, max_size=30))
def test_non_dominated_matches_the_definition(pts: list[tuple[int, int, int]]) -> None:
    v = np.array(pts, dtype=float)
    expect = [not any(np.all(u >= x) and np.any(u > x) for u in v) for x in v]
    assert non_dominated(v).tolist() == expect
