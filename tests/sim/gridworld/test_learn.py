"""The learners: equivalences the spec demands, the fast paths against the plain one."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from control.gpfmorl import GpfmorlConfig
from control.tabular import TabularConfig
from sim.gridworld.learn import ALGORITHMS, LearnerSpec, RunResult, run_single, run_threads
from sim.gridworld.solver import solve
from sim.gridworld.world import TransitionTable, build_table, windy_hill

SEEDS = [0, 1, 2, 3, 17]
WEIGHTS = np.array([1.0, 1.0, 0.1])


@pytest.fixture(scope="module")
def table():  # type: ignore[no-untyped-def]
    return build_table(windy_hill(0.2))


def _run(table, algorithm: str, seed: int, episodes: int = 150) -> RunResult:  # type: ignore[no-untyped-def]
    return run_single(table, WEIGHTS, LearnerSpec(algorithm), episodes, np.random.default_rng(seed))


@pytest.mark.parametrize(("multi", "single"), [("moq", "q"), ("mosarsa", "sarsa")])
@pytest.mark.parametrize("seed", SEEDS)
def test_multi_objective_learner_is_its_scalar_twin_on_linear_weights(
    table,
    multi: str,
    single: str,
    seed: int,  # type: ignore[no-untyped-def]
) -> None:
    a, b = _run(table, multi, seed), _run(table, single, seed)
    np.testing.assert_array_equal(a.steps, b.steps)  # same actions, same episodes
    np.testing.assert_array_equal(a.greedy, b.greedy)
    sq = np.einsum("sak,k->sa", a.arrays["qk"], WEIGHTS)
    np.testing.assert_allclose(sq, b.arrays["q"], atol=1e-9)


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_threaded_runs_equal_single_runs(table, algorithm: str) -> None:  # type: ignore[no-untyped-def]
    seeds = np.random.SeedSequence(11).spawn(6)
    spec = LearnerSpec(algorithm)
    singles = [run_single(table, WEIGHTS, spec, 80, np.random.default_rng(s)) for s in seeds]
    threaded = run_threads(table, WEIGHTS, spec, 80, [np.random.default_rng(s) for s in seeds])
    for one, many in zip(singles, threaded, strict=True):
        np.testing.assert_array_equal(one.steps, many.steps)
        np.testing.assert_array_equal(one.greedy, many.greedy)
        np.testing.assert_allclose(one.returns, many.returns, atol=1e-12)
        for key, value in one.arrays.items():
            np.testing.assert_array_equal(value, many.arrays[key])


@pytest.mark.parametrize(
    "gp",
    [
        GpfmorlConfig(exploration="sample"),
        GpfmorlConfig(value_function="power"),
        GpfmorlConfig(structure="per-action", actor_rate=0.003, critic_rate=0.005),
        GpfmorlConfig(loss_aversion=1.0, actor_rate=0.2, critic_rate=0.05, critic_init=1.0),
        GpfmorlConfig(exploration_floor=0.3, floor_visits=20.0),
        GpfmorlConfig(trace_decay=0.7, actor_rate=0.2, critic_rate=0.05),
        GpfmorlConfig(td_target="model", actor_rate=0.2, critic_rate=0.05),
        GpfmorlConfig(actor_entropy=0.1, actor_rate=0.2, critic_rate=0.05),
    ],
)
def test_threaded_gpfmorl_options_equal_single(table, gp: GpfmorlConfig) -> None:  # type: ignore[no-untyped-def]
    spec = LearnerSpec("gpfmorl", gpfmorl=gp)
    seeds = np.random.SeedSequence(5).spawn(4)
    singles = [run_single(table, WEIGHTS, spec, 60, np.random.default_rng(s)) for s in seeds]
    threaded = run_threads(table, WEIGHTS, spec, 60, [np.random.default_rng(s) for s in seeds])
    for one, many in zip(singles, threaded, strict=True):
        np.testing.assert_array_equal(one.steps, many.steps)
        assert one.arrays.keys() == many.arrays.keys()
        for key in one.arrays:
            np.testing.assert_allclose(one.arrays[key], many.arrays[key], atol=1e-9)


_PLAIN = """
import json, sys, numpy as np
from sim.gridworld.learn import LearnerSpec, run_single
from sim.gridworld.world import build_table, windy_hill
t = build_table(windy_hill(0.2))
out = {}
for algo in sys.argv[1:]:
    r = run_single(t, np.array([1.0, 1.0, 0.1]), LearnerSpec(algo), 25, np.random.default_rng(9))
    out[algo] = {"steps": r.steps.tolist(), "arrays": {k: v.tolist() for k, v in r.arrays.items()}}
print(json.dumps(out))
"""


def test_compiled_loop_equals_plain_python() -> None:
    """The same loop with numba switched off (pure Python) gives the same result."""
    algos = ["moq", "sarsa", "gpfmorl", "gpfmorl-dyna", "q-dyna", "sarsa-dyna", "q-lambda",
             "sarsa-lambda"]  # fmt: skip
    runs = {}
    for disable in ("0", "1"):
        env = {**os.environ, "NUMBA_DISABLE_JIT": disable}
        proc = subprocess.run(
            [sys.executable, "-c", _PLAIN, *algos],
            env=env,
            capture_output=True,
            text=True,
            timeout=240,
            check=True,
        )
        runs[disable] = json.loads(proc.stdout)
    for algo in algos:
        assert runs["0"][algo]["steps"] == runs["1"][algo]["steps"]
        for key, value in runs["0"][algo]["arrays"].items():
            np.testing.assert_allclose(value, runs["1"][algo]["arrays"][key], atol=1e-9)


def test_q_learning_converges_to_the_optimal_q(table) -> None:  # type: ignore[no-untyped-def]
    spec = LearnerSpec("q", tabular=TabularConfig(alpha=0.05, epsilon=0.5))
    result = run_single(table, WEIGHTS, spec, 20_000, np.random.default_rng(0))
    sol = solve(table, WEIGHTS)
    visited = np.abs(result.arrays["q"]).sum(axis=1) > 0
    near_path = [s - 1 for s in (12, 13, 22, 23, 33, 43, 44, 45)]
    assert visited[near_path].all()
    q = result.arrays["q"]
    np.testing.assert_allclose(q[near_path].max(axis=1), sol.v[near_path], atol=0.03)
    assert np.abs(q[near_path] - sol.q[near_path]).max() < 0.1  # constant α: noisy off-policy
    np.testing.assert_array_equal(result.greedy[-1][near_path], sol.policy[near_path])


def test_results_are_reproducible_and_seed_dependent(table) -> None:  # type: ignore[no-untyped-def]
    a, b, c = _run(table, "gpfmorl", 4), _run(table, "gpfmorl", 4), _run(table, "gpfmorl", 5)
    np.testing.assert_array_equal(a.arrays["w"], b.arrays["w"])
    assert not np.array_equal(a.steps, c.steps)


def test_wrong_weights_and_unknown_algorithm(table) -> None:  # type: ignore[no-untyped-def]
    with pytest.raises(ValueError, match="3 weights"):
        run_single(table, np.ones(2), LearnerSpec("q"), 1, np.random.default_rng(0))
    with pytest.raises(ValueError, match="unknown algorithm"):
        LearnerSpec("dqn")


def test_exploration_floor_takes_uniform_actions_that_fade_with_visits(table) -> None:  # type: ignore[no-untyped-def]
    from control.tabular import floor_probability

    assert floor_probability(0.3, 50.0, 0.0) == pytest.approx(0.3)
    assert floor_probability(0.3, 50.0, 50.0) == pytest.approx(0.15)  # halved at N visits

    # A floor of 1 that never fades: every action is uniform, so what the actor learns
    # cannot change the trajectory; without the floor it does.
    def steps(rate: float, floor: float) -> list[int]:
        gp = GpfmorlConfig(actor_rate=rate, exploration_floor=floor, floor_visits=1e12)
        spec = LearnerSpec("gpfmorl", gpfmorl=gp)
        return run_single(table, WEIGHTS, spec, 30, np.random.default_rng(2)).steps.tolist()

    assert steps(0.05, 1.0) == steps(0.5, 1.0)
    assert steps(0.05, 0.0) != steps(0.5, 0.0)
    for bad in ({"exploration_floor": 1.5}, {"floor_visits": 0.0}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            GpfmorlConfig(**bad)  # type: ignore[arg-type]


@pytest.mark.parametrize("algorithm", ["gpfmorl-dyna", "q-dyna", "sarsa-dyna"])
def test_planning_learners_find_the_windless_optimum_in_a_few_episodes(algorithm: str) -> None:
    """Without wind every sample is the whole truth about its (s, a): with planning on the
    learned model and optimism for what was never tried, every run's greedy policy reaches
    V* and stays there, within 60 episodes (the plain learners need hundreds)."""
    calm = build_table(windy_hill(0.0))
    v_star = solve(calm, WEIGHTS).value_at_start
    for seed in range(5):
        r = run_single(calm, WEIGHTS, LearnerSpec(algorithm), 60, np.random.default_rng(seed))
        from sim.gridworld.solver import evaluate_policies

        values = evaluate_policies(calm, WEIGHTS, r.greedy.astype(np.int64))[:, calm.start]
        assert values[-20:].min() == pytest.approx(v_star, abs=1e-9), (algorithm, seed)


def test_the_dyna_names_run_their_familys_learner_with_planning() -> None:
    assert LearnerSpec("gpfmorl-dyna").gpfmorl.planning
    assert LearnerSpec("gpfmorl-dyna").code == LearnerSpec("gpfmorl").code
    assert LearnerSpec("q-dyna").tabular.planning and LearnerSpec("q-dyna").family == "q"
    assert not LearnerSpec("gpfmorl").gpfmorl.planning  # the thesis's stays the thesis's
    assert LearnerSpec("gpfmorl-dyna", gpfmorl=GpfmorlConfig()).gpfmorl == GpfmorlConfig()
    with pytest.raises(ValueError, match="planning is for q and sarsa"):
        LearnerSpec("moq", tabular=TabularConfig(planning=True))
    with pytest.raises(ValueError, match="planning needs the canonical structure"):
        GpfmorlConfig(planning=True, structure="per-action")
    with pytest.raises(ValueError, match="sampled_step False needs planning"):
        GpfmorlConfig(sampled_step=False)


@pytest.mark.parametrize("family", ["q", "sarsa"])
@pytest.mark.parametrize("traces", ["replacing", "accumulating"])
def test_the_lambda_learners_with_lambda_zero_are_their_one_step_learners(
    table: TransitionTable, family: str, traces: str
) -> None:
    plain = _run(table, family, 3)
    tab = TabularConfig(trace_decay=0.0, traces=traces)
    zero = run_single(table, WEIGHTS, LearnerSpec(f"{family}-lambda", tabular=tab), 150,
                      np.random.default_rng(3))  # fmt: skip
    np.testing.assert_array_equal(plain.steps, zero.steps)
    np.testing.assert_array_equal(plain.arrays["q"], zero.arrays["q"])
    traced = _run(table, f"{family}-lambda", 3)  # the preset's λ changes what is learned
    assert traced.arrays["q"].shape == plain.arrays["q"].shape
    assert not np.array_equal(traced.arrays["q"], plain.arrays["q"])


def test_the_lambda_names_run_their_familys_learner_with_traces() -> None:
    for family in ("q", "sarsa"):
        spec = LearnerSpec(f"{family}-lambda")
        assert spec.family == family and spec.code == LearnerSpec(family).code
        assert spec.tabular.trace_decay > 0.0 and not spec.tabular.planning
        assert spec.hyperparameters()["trace_decay"] == spec.tabular.trace_decay
    assert LearnerSpec("q").tabular.trace_decay == 0.0  # the plain learners stay plain
    with pytest.raises(ValueError, match="trace_decay is for q and sarsa"):
        LearnerSpec("mosarsa", tabular=TabularConfig(trace_decay=0.5))
