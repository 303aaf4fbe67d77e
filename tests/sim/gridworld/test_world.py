"""The grid worlds reproduce the thesis's worlds exactly."""

from __future__ import annotations

import itertools

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import sim.gridworld  # noqa: F401  (registers the env ids)
from sim.gridworld.solver import evaluate_policy, solve
from sim.gridworld.world import (
    GridWorldConfig,
    GridWorldConfigError,
    build_table,
    random_walk,
    sample_outcome,
    windy_hill,
)

N, E, S, W = range(4)
RING = {*range(1, 12), 20, 21, 30, 31, 40, 41, 50, 51, 60, 61, 70, 71, 80, 81, 90, *range(91, 101)}


def test_boundary_ring_is_the_36_outer_states() -> None:
    table = build_table(random_walk())
    assert {s + 1 for s in np.flatnonzero(table.boundary)} == RING
    assert len(RING) == 36


def test_numbering_moves_and_walls() -> None:
    table = build_table(random_walk())
    step = lambda sid, a: int(table.next_state[sid - 1, a, 0]) + 1  # noqa: E731
    assert (step(12, N), step(12, E), step(12, S), step(12, W)) == (2, 13, 22, 11)
    assert step(1, N) == 1 and step(1, W) == 1  # a move into the wall stays put
    assert step(100, S) == 100 and step(100, E) == 100
    assert table.prob[:, :, 0].min() == 1.0  # no wind: deterministic


def test_rewards_are_paid_for_the_state_entered() -> None:
    table = build_table(windy_hill(0.0))
    assert table.reward[46 - 1].tolist() == [1.0, 0.0, 0.0]
    assert table.reward[2 - 1].tolist() == [0.0, -1.0, 0.0]
    costs = {43: -0.1, 53: -0.2, 34: -0.4, 35: -0.6, 36: -0.8}
    for sid, cost in costs.items():
        assert table.reward[sid - 1, 2] == pytest.approx(cost)
    assert table.terminal.sum() == 1 and table.terminal[46 - 1]
    assert not table.terminal[np.flatnonzero(table.boundary)].any()  # boundary is not terminal


def _outcomes(table, sid: int, a: int) -> dict[int, float]:  # type: ignore[no-untyped-def]
    out: dict[int, float] = {}
    for s2, p in zip(table.next_state[sid - 1, a] + 1, table.prob[sid - 1, a], strict=True):
        out[int(s2)] = out.get(int(s2), 0.0) + float(p)
    return out


def test_cross_wind_pushes_perpendicular_after_the_move_even_off_the_helipad() -> None:
    table = build_table(windy_hill(0.2))
    # South from 36 reaches the helipad 46, then the wind may push it to 45 or 47.
    outcomes = _outcomes(table, 36, S)
    assert outcomes[46] == pytest.approx(0.8)
    assert outcomes[45] == pytest.approx(0.1) and outcomes[47] == pytest.approx(0.1)
    # East along the top wall: the push north hits the wall and stays on the moved-to cell.
    outcomes = _outcomes(table, 2, E)
    assert outcomes[3] == pytest.approx(0.9) and outcomes[13] == pytest.approx(0.1)
    live = ~table.terminal
    np.testing.assert_allclose(table.prob.sum(axis=2)[live], 1.0)


def test_sampling_with_one_uniform_follows_the_probabilities() -> None:
    table = build_table(windy_hill(0.2))
    us = np.linspace(0.0, 1.0, 10_000, endpoint=False)
    got = [sample_outcome(table, 36 - 1, S, float(u)) + 1 for u in us]
    assert got.count(46) == 8000 and got.count(45) == 1000 and got.count(47) == 1000


def _shortest_paths(table, start: int, goal: int) -> list[list[int]]:  # type: ignore[no-untyped-def]
    """All shortest paths on the deterministic table (breadth-first layers)."""
    dist = {start: 0}
    frontier = [start]
    while goal not in dist:
        nxt = []
        for s in frontier:
            for a in range(4):
                s2 = int(table.next_state[s, a, 0])
                if s2 not in dist:
                    dist[s2] = dist[s] + 1
                    nxt.append(s2)
        frontier = nxt
    paths = [[start]]
    for _ in range(dist[goal]):
        paths = [
            [*p, s2]
            for p in paths
            for s2 in {int(table.next_state[p[-1], a, 0]) for a in range(4)}
            if dist.get(s2) == dist[p[-1]] + 1
        ]
    return [p for p in paths if p[-1] == goal]


def test_shortest_path_facts_of_the_thesis() -> None:
    table = build_table(windy_hill(0.0))
    paths = _shortest_paths(table, 11, 45)
    assert len(paths) == 35 and all(len(p) == 8 for p in paths)  # 7 moves, C(7,3) = 35 paths
    hill = {sid - 1: c for sid, c in table.config.hills}
    costs = [sum(hill.get(s, 0.0) for s in p) for p in paths]
    assert all(c < 0 for c in costs)  # every 7-move path crosses a hill
    cheapest = [p for p, c in zip(paths, costs, strict=True) if c == max(costs)]
    assert max(costs) == pytest.approx(-0.1)
    assert all({s for s in p if s in hill} == {42} for p in cheapest)  # only state 43


def test_values_of_the_three_thesis_policies() -> None:
    table = build_table(windy_hill(0.0))
    w = np.ones(3)
    sol = solve(table, w)
    assert sol.value_at_start == pytest.approx(0.6634, abs=5e-5)
    assert sol.moves == 9  # green: round the hills via column 7
    assert sol.path == [12, 13, 14, 15, 16, 17, 27, 37, 47, 46]
    assert not set(sol.path) & {43, 53, 34, 35, 36}
    blue = sol.policy.copy()  # 12 → 22 → 32 → 42 → 43 → 44 → 45 → 46
    for sid, a in ((12, S), (22, S), (32, S), (42, E), (43, E), (44, E), (45, E)):
        blue[sid - 1] = a
    assert evaluate_policy(table, w, blue)[11] == pytest.approx(0.6494, abs=5e-5)
    red = sol.policy.copy()  # 12 → 13 → … → 16 → 26 → 36 (tall hill) → 46
    for sid, a in ((12, E), (13, E), (14, E), (15, E), (16, S), (26, S), (36, S)):
        red[sid - 1] = a
    assert evaluate_policy(table, w, red)[11] < evaluate_policy(table, w, blue)[11]


@pytest.mark.parametrize(
    ("wind", "weights", "value", "moves"),
    [
        (0.0, (1, 1, 1), 0.6634, 9),
        (0.1, (1, 1, 1), 0.5158, None),
        (0.2, (1, 1, 1), 0.3970, None),
        (0.0, (1, 1, 0.1), 0.7265, 7),
    ],
)
def test_issue_values(
    wind: float, weights: tuple[float, ...], value: float, moves: int | None
) -> None:
    sol = solve(build_table(windy_hill(wind)), np.asarray(weights, dtype=float))
    assert sol.value_at_start == pytest.approx(value, abs=5e-5)
    if moves is not None:
        assert sol.moves == moves
    if weights[2] == 0.1:
        assert 43 in sol.path  # the thesis's blue policy


def test_random_walk_shortest_is_seven_moves() -> None:
    sol = solve(build_table(random_walk()), np.ones(2))
    assert sol.moves == 7 and sol.value_at_start == pytest.approx(0.95**6)


def test_policy_evaluation_matches_iteration() -> None:
    table = build_table(windy_hill(0.2))
    w = np.array([1.0, 1.0, 0.1])
    policy = np.random.default_rng(7).integers(0, 4, table.n_states)
    v = np.zeros(table.n_states)
    r = table.reward @ w
    for _ in range(2000):
        nxt = table.next_state[np.arange(100), policy]
        cont = np.where(table.terminal[nxt], 0.0, v[nxt])
        v = (table.prob[np.arange(100), policy] * (r[nxt] + 0.95 * cont)).sum(axis=1)
        v[table.terminal] = 0.0
    np.testing.assert_allclose(evaluate_policy(table, w, policy), v, atol=1e-10)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"size": 2}, "size"),
        ({"start": 0}, "start"),
        ({"goal": 101}, "goal"),
        ({"wind_prob": 1.5}, "wind probability"),
        ({"wind_prob": float("nan")}, "wind probability"),
        ({"step_cap": 0}, "step cap"),
        ({"discount": 1.0}, "discount"),
        ({"start": 46}, "different"),
        ({"wind_mode": "column"}, "column"),
    ],
)
def test_config_validation(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(GridWorldConfigError, match=message):
        GridWorldConfig(**kwargs)  # type: ignore[arg-type]


def test_config_round_trips_through_dict() -> None:
    cfg = windy_hill(0.1, step_cap=100)
    assert GridWorldConfig.from_dict(cfg.to_dict()) == cfg


def test_other_wind_modes_and_boundary_terminal() -> None:
    fixed = build_table(random_walk(wind_mode="fixed", wind_prob=1.0, wind_direction=E))
    assert fixed.next_state[12 - 1, S, 0] + 1 == 23  # south to 22, pushed east to 23
    column = build_table(
        random_walk(
            wind_mode="column", wind_prob=1.0, column_strength=(0, 0, 0, 1, 1, 1, 2, 2, 1, 0)
        )
    )
    assert column.next_state[57 - 1, S, 0] + 1 == 47  # south to 67, column 7 pushes north 2
    term = build_table(random_walk(boundary_terminal=True))
    assert term.terminal[np.flatnonzero(term.boundary)].all()


@pytest.mark.parametrize("env_id", ["helipad/RandomWalk-v0", "helipad/WindyHill-v0"])
def test_gymnasium_env_passes_check_env(env_id: str) -> None:
    env = gym.make(env_id)
    with pytest.warns(UserWarning, match="reward returned by `step"):  # vector rewards (MO)
        check_env(env.unwrapped)
    assert env.unwrapped.reward_space.shape == (env.unwrapped.config.n_objectives,)


def test_env_steps_follow_the_table() -> None:
    env = gym.make("helipad/WindyHill-v0", wind_prob=0.2).unwrapped
    counts: dict[int, int] = {}
    env.reset(seed=3)  # seed printed by the assertion message below on failure
    for _ in range(4000):
        env._state = 36 - 1
        _, reward, terminated, truncated, info = env.step(S)
        counts[info["state_id"]] = counts.get(info["state_id"], 0) + 1
        assert terminated == (info["state_id"] == 46)
        assert reward.dtype == np.float32 and reward.shape == (3,)
    assert set(counts) == {45, 46, 47}
    assert 0.77 < counts[46] / 4000 < 0.83, f"seed 3, counts {counts}"
    env.reset(seed=1)
    steps = 0
    for steps in itertools.count(1):  # noqa: B007
        *_, terminated, truncated, _ = env.step(N)  # pushing into the wall forever
        if truncated:
            break
    assert steps == env.config.step_cap and not terminated
    with pytest.raises(ValueError, match="action"):
        env.step(7)
