"""Tests for control.fuzzy: membership functions, rule bases, probabilistic rules."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from control.fuzzy import (
    CrispRuleBase,
    Gaussian,
    GaussianShoulder,
    LeftShoulder,
    MembershipFunction,
    ProbabilisticRuleBase,
    RightShoulder,
    RuleBase,
    Trapezoidal,
    Triangular,
    fit_fuzzy_histogram,
    one_hot_beta,
    sugeno,
    uniform_partition,
)

SEED = 20160412

ALL_SETS: list[MembershipFunction] = [
    Triangular(-1.0, 0.5, 2.0),
    Triangular(0.0, 0.0, 1.0),
    Trapezoidal(-2.0, -1.0, 1.0, 3.0),
    LeftShoulder(0.0, 1.0),
    RightShoulder(0.0, 1.0),
    Gaussian(0.3, 0.7),
    GaussianShoulder(0.0, 0.5, "left"),
    GaussianShoulder(0.0, 0.5, "right"),
]

any_floats = st.floats(allow_nan=True, allow_infinity=True)
finite = st.floats(min_value=-1e300, max_value=1e300, allow_nan=False)


# --- membership functions -------------------------------------------------------------


@pytest.mark.parametrize("mf", ALL_SETS, ids=repr)
@given(x=hnp.arrays(np.float64, hnp.array_shapes(min_dims=0, max_dims=3), elements=any_floats))
def test_membership_in_unit_interval_same_shape_never_nan(
    mf: MembershipFunction, x: np.ndarray
) -> None:
    mu = mf(x)
    assert mu.shape == x.shape
    assert mu.dtype == np.float64
    assert np.all((mu >= 0.0) & (mu <= 1.0))
    assert np.all(mu[np.isnan(x)] == 0.0)


def test_scalar_input_gives_0d_array() -> None:
    mu = Triangular(0.0, 1.0, 2.0)(0.5)
    assert mu.shape == ()
    assert float(mu) == pytest.approx(0.5)


def test_triangle_peak_feet_and_slopes() -> None:
    tri = Triangular(1.0, 2.0, 4.0)
    x = np.array([0.0, 1.0, 1.5, 2.0, 3.0, 4.0, 5.0])
    np.testing.assert_allclose(tri(x), [0.0, 0.0, 0.5, 1.0, 0.5, 0.0, 0.0])


def test_triangle_with_vertical_edge() -> None:
    tri = Triangular(0.0, 0.0, 2.0)
    np.testing.assert_allclose(tri(np.array([-0.1, 0.0, 1.0, 2.0])), [0.0, 1.0, 0.5, 0.0])


def test_trapezoid_core_and_flanks() -> None:
    trap = Trapezoidal(0.0, 1.0, 2.0, 4.0)
    x = np.array([-1.0, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0])
    np.testing.assert_allclose(trap(x), [0.0, 0.5, 1.0, 1.0, 1.0, 0.5, 0.0])


def test_shoulders_saturate_to_infinity() -> None:
    x = np.array([-np.inf, -1e300, 0.0, 0.25, 1.0, 1e300, np.inf])
    np.testing.assert_allclose(LeftShoulder(0.0, 1.0)(x), [1, 1, 1, 0.75, 0, 0, 0])
    np.testing.assert_allclose(RightShoulder(0.0, 1.0)(x), [0, 0, 0, 0.25, 1, 1, 1])
    np.testing.assert_allclose(
        GaussianShoulder(0.0, 1.0, "left")(x), [1, 1, 1, np.exp(-0.5 * 0.0625), np.exp(-0.5), 0, 0]
    )
    np.testing.assert_allclose(
        GaussianShoulder(0.0, 1.0, "right")(-x),
        [1, 1, 1, np.exp(-0.5 * 0.0625), np.exp(-0.5), 0, 0],
    )


def test_gaussian_values() -> None:
    g = Gaussian(1.0, 2.0)
    np.testing.assert_allclose(
        g(np.array([1.0, 3.0, -1.0, np.inf])), [1.0, np.exp(-0.5), np.exp(-0.5), 0.0]
    )


@pytest.mark.parametrize(
    ("factory", "match"),
    [
        (lambda: Triangular(1.0, 0.0, 2.0), "a <= b <= c"),
        (lambda: Triangular(1.0, 1.0, 1.0), "non-empty support"),
        (lambda: Triangular(0.0, 1.0, np.inf), "finite"),
        (lambda: Triangular(np.nan, 1.0, 2.0), "finite"),
        (lambda: Trapezoidal(0.0, 2.0, 1.0, 3.0), "a <= b <= c <= d"),
        (lambda: LeftShoulder(1.0, 1.0), "b <= c"),
        (lambda: RightShoulder(2.0, 1.0), "a <= b"),
        (lambda: Gaussian(0.0, 0.0), "sigma > 0"),
        (lambda: Gaussian(np.nan, 1.0), "sigma > 0"),
        (lambda: GaussianShoulder(0.0, -1.0, "left"), "sigma > 0"),
        (lambda: GaussianShoulder(0.0, 1.0, "up"), "'left' or 'right'"),  # type: ignore[arg-type]
    ],
)
def test_membership_validation(factory: object, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        factory()  # type: ignore[operator]


# --- partitions -----------------------------------------------------------------------


@given(x=st.floats(allow_nan=False, allow_infinity=True), n=st.integers(2, 9))
def test_uniform_triangular_partition_is_ruspini(x: float, n: int) -> None:
    part = uniform_partition(-2.0, 3.0, n)
    total = sum(float(mf(x)) for mf in part)
    assert total == pytest.approx(1.0, abs=1e-12)


def test_uniform_partition_structure() -> None:
    tri = uniform_partition(0.0, 1.0, 3)
    assert tri == (LeftShoulder(0.0, 0.5), Triangular(0.0, 0.5, 1.0), RightShoulder(0.5, 1.0))
    gau = uniform_partition(0.0, 1.0, 3, kind="gaussian")
    assert isinstance(gau[0], GaussianShoulder) and gau[0].side == "left"
    assert isinstance(gau[1], Gaussian) and gau[1].mean == 0.5
    assert isinstance(gau[2], GaussianShoulder) and gau[2].side == "right"
    # neighbours cross at 0.5 halfway between peaks; outer shoulders saturate
    assert float(gau[1](0.25)) == pytest.approx(0.5)
    assert float(gau[0](-5.0)) == 1.0 and float(gau[2](5.0)) == 1.0


def test_uniform_partition_peaks_are_one() -> None:
    part = uniform_partition(-1.0, 1.0, 5)
    peaks = np.linspace(-1.0, 1.0, 5)
    grid = np.stack([mf(peaks) for mf in part])
    np.testing.assert_allclose(grid, np.eye(5))


@pytest.mark.parametrize(
    ("args", "match"),
    [
        ((1.0, 0.0, 3), "lo < hi"),
        ((0.0, np.inf, 3), "lo < hi"),
        ((0.0, 1.0, 1), "n >= 2"),
        ((0.0, 1.0, 3, "bell"), "'triangular' or 'gaussian'"),
    ],
)
def test_uniform_partition_validation(args: tuple[object, ...], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        uniform_partition(*args)  # type: ignore[arg-type]


# --- rule bases -----------------------------------------------------------------------


def _two_var_rules(tnorm: str = "product", kind: str = "triangular") -> RuleBase:
    return RuleBase(
        (uniform_partition(0.0, 1.0, 3, kind), uniform_partition(-1.0, 1.0, 2, kind)),  # type: ignore[arg-type]
        tnorm=tnorm,  # type: ignore[arg-type]
    )


def test_rule_base_shape_and_row_major_index() -> None:
    rules = _two_var_rules()
    assert rules.n_vars == 2 and rules.shape == (3, 2) and rules.n_rules == 6
    for i0, i1 in itertools.product(range(3), range(2)):
        x = np.array([0.5 * i0, -1.0 + 2.0 * i1])  # peak of set i0 and set i1
        expected = np.zeros(6)
        expected[i0 * 2 + i1] = 1.0
        np.testing.assert_allclose(rules.firing(x), expected)


def _reference_firing(rules: RuleBase, x: np.ndarray) -> np.ndarray:
    """Plain loop: one rule at a time, product or min of its sets' degrees."""
    out = np.empty((*x.shape[:-1], rules.n_rules))
    for r in range(rules.n_rules):
        idx = np.unravel_index(r, rules.shape)
        degrees = [rules.partitions[k][idx[k]](x[..., k]) for k in range(rules.n_vars)]
        out[..., r] = (
            np.prod(degrees, axis=0) if rules.tnorm == "product" else np.min(degrees, axis=0)
        )
    return out


@pytest.mark.parametrize("tnorm", ["product", "min"])
@pytest.mark.parametrize("kind", ["triangular", "gaussian"])
@given(
    x=hnp.arrays(np.float64, st.tuples(st.integers(0, 4), st.just(2)), elements=st.floats(-3, 3))
)
def test_vectorised_firing_matches_plain_loop(tnorm: str, kind: str, x: np.ndarray) -> None:
    rules = _two_var_rules(tnorm, kind)
    np.testing.assert_allclose(rules.firing(x), _reference_firing(rules, x), rtol=1e-12, atol=0)


def test_product_vs_min_known_values() -> None:
    part = uniform_partition(0.0, 1.0, 2)
    x = np.array([0.25, 0.5])  # var 0: (0.75, 0.25), var 1: (0.5, 0.5)
    np.testing.assert_allclose(RuleBase((part, part)).firing(x), [0.375, 0.375, 0.125, 0.125])
    np.testing.assert_allclose(RuleBase((part, part), "min").firing(x), [0.5, 0.5, 0.25, 0.25])


@pytest.mark.parametrize("tnorm", ["product", "min"])
@pytest.mark.parametrize("kind", ["triangular", "gaussian"])
@given(
    x=hnp.arrays(
        np.float64, st.tuples(st.integers(0, 3), st.integers(0, 3), st.just(2)), elements=any_floats
    )
)
def test_beta_is_a_distribution_for_any_input(tnorm: str, kind: str, x: np.ndarray) -> None:
    beta = _two_var_rules(tnorm, kind).normalised(x)
    assert beta.shape == (*x.shape[:-1], 6)
    assert np.all(beta >= 0.0)
    np.testing.assert_allclose(beta.sum(axis=-1), 1.0, atol=1e-12)


def test_nan_input_gives_uniform_beta_and_zero_coverage() -> None:
    rules = _two_var_rules()
    x = np.array([[np.nan, 0.0], [0.5, 0.0]])
    beta = rules.normalised(x)
    np.testing.assert_allclose(beta[0], np.full(6, 1.0 / 6.0))
    np.testing.assert_allclose(rules.coverage(x), [0.0, 1.0])


def test_far_outside_sets_without_shoulders_gives_uniform_beta() -> None:
    rules = RuleBase(((Gaussian(0.0, 0.1), Gaussian(1.0, 0.1), Triangular(0.0, 1.0, 2.0)),))
    x = np.array([[1e6], [0.0]])
    assert rules.coverage(x)[0] == 0.0 and rules.coverage(x)[1] > 0.0
    np.testing.assert_allclose(rules.normalised(x)[0], np.full(3, 1.0 / 3.0))
    np.testing.assert_allclose(
        rules.normalised(x)[1], [1.0, np.exp(-50.0), 0.0] / (1 + np.exp(-50.0))
    )


def test_single_variable_accepts_scalar_and_rejects_wrong_width() -> None:
    rules = RuleBase((uniform_partition(0.0, 1.0, 3),))
    np.testing.assert_allclose(rules.normalised(0.25), [0.5, 0.5, 0.0])
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 1\)"):
        rules.firing(np.zeros((4, 2)))
    with pytest.raises(ValueError, match=r"shape \(\.\.\., 2\)"):
        _two_var_rules().firing(0.5)


def test_rule_base_validation() -> None:
    with pytest.raises(ValueError, match="at least one variable"):
        RuleBase(())
    with pytest.raises(ValueError, match="one set per variable"):
        RuleBase(((),))
    with pytest.raises(ValueError, match="'product' or 'min'"):
        RuleBase((uniform_partition(0.0, 1.0, 2),), tnorm="max")  # type: ignore[arg-type]


# --- crisp rule base ------------------------------------------------------------------


def test_one_hot_beta_and_crisp_rule_base() -> None:
    np.testing.assert_array_equal(one_hot_beta(2, 4), [0, 0, 1, 0])
    states = np.array([[0, 3], [1, 1]])
    crisp = CrispRuleBase(4)
    beta = crisp.normalised(states)
    assert beta.shape == (2, 2, 4)
    np.testing.assert_array_equal(beta.argmax(axis=-1), states)
    np.testing.assert_array_equal(beta.sum(axis=-1), 1.0)
    np.testing.assert_array_equal(crisp.firing(states), beta)
    np.testing.assert_array_equal(crisp.coverage(states), np.ones((2, 2)))


def test_crisp_matches_fuzzy_rules_at_set_peaks() -> None:
    """A crisp state is the special case of one rule per cell: β at a peak is one-hot."""
    rules = _two_var_rules()
    cells = [(i0, i1) for i0 in range(3) for i1 in range(2)]
    x = np.array([[0.5 * i0, -1.0 + 2.0 * i1] for i0, i1 in cells])
    np.testing.assert_allclose(rules.normalised(x), CrispRuleBase(6).normalised(np.arange(6)))


@pytest.mark.parametrize(
    ("index", "n", "match"),
    [(4, 4, r"0\.\.3"), (-1, 4, r"0\.\.3"), (1.0, 4, "integers"), (0, 0, "n >= 1")],
)
def test_one_hot_validation(index: object, n: int, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        one_hot_beta(index, n)  # type: ignore[arg-type]


def test_crisp_rule_base_validation() -> None:
    with pytest.raises(ValueError, match="n_states >= 1"):
        CrispRuleBase(0)


# --- probabilistic rules --------------------------------------------------------------


def test_distribution_mixes_rule_probabilities() -> None:
    rules = RuleBase((uniform_partition(0.0, 1.0, 2),))
    prb = ProbabilisticRuleBase(rules, np.array([[0.9, 0.1], [0.2, 0.8]]))
    assert prb.n_consequents == 2
    np.testing.assert_allclose(prb.distribution(np.array([0.25])), [0.725, 0.275])
    np.testing.assert_allclose(prb.distribution(np.array([[0.0], [1.0]])), [[0.9, 0.1], [0.2, 0.8]])


@given(
    x=hnp.arrays(np.float64, st.tuples(st.integers(0, 5), st.just(2)), elements=any_floats),
    seed=st.integers(0, 2**32 - 1),
)
def test_distribution_rows_sum_to_one(x: np.ndarray, seed: int) -> None:
    rng = np.random.default_rng(seed)
    probs = rng.dirichlet(np.ones(4), size=6)
    dist = ProbabilisticRuleBase(_two_var_rules(), probs).distribution(x)
    assert dist.shape == (x.shape[0], 4)
    assert np.all(dist >= 0.0)
    np.testing.assert_allclose(dist.sum(axis=-1), 1.0, atol=1e-12)


def test_probabilistic_rule_base_copies_and_freezes_probs() -> None:
    probs = np.array([[0.5, 0.5], [1.0, 0.0]])
    prb = ProbabilisticRuleBase(CrispRuleBase(2), probs)
    probs[0, 0] = 7.0
    assert prb.probs[0, 0] == 0.5
    with pytest.raises(ValueError, match="read-only"):
        prb.probs[0, 0] = 1.0


def test_probabilistic_rule_base_renormalises_rows_within_tolerance() -> None:
    probs = np.array([[0.5, 0.5 + 4e-10], [0.25, 0.75 - 4e-10]])
    prb = ProbabilisticRuleBase(CrispRuleBase(2), probs)
    assert np.all(np.abs(prb.probs.sum(axis=1) - 1.0) <= 2e-16)


@pytest.mark.parametrize(
    ("probs", "match"),
    [
        (np.full((3, 2), 0.5), r"shape \(2, n_consequents\)"),
        (np.ones(2), r"shape \(2, n_consequents\)"),
        (np.array([[0.5, 0.6], [0.5, 0.5]]), "row 0 sums to"),
        (np.array([[1.5, -0.5], [0.5, 0.5]]), "non-negative"),
        (np.array([[np.nan, 1.0], [0.5, 0.5]]), "finite"),
    ],
)
def test_probabilistic_rule_base_validation(probs: np.ndarray, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        ProbabilisticRuleBase(CrispRuleBase(2), probs)


# --- fuzzy histogram ------------------------------------------------------------------


def test_fuzzy_histogram_recovers_crisp_cell_probabilities() -> None:
    print(f"seed={SEED}")
    rng = np.random.default_rng(SEED)
    truth = np.array([[0.2, 0.5, 0.3], [0.7, 0.2, 0.1], [0.0, 0.0, 1.0], [1 / 3, 1 / 3, 1 / 3]])
    states = rng.integers(0, 4, size=20_000)
    labels = np.array([rng.choice(3, p=truth[s]) for s in states])
    fitted = fit_fuzzy_histogram(CrispRuleBase(4), states, labels, n_consequents=3)
    np.testing.assert_allclose(fitted.probs, truth, atol=0.03)


def test_fuzzy_histogram_recovers_x_dependent_label_probability() -> None:
    """x ~ U(0, 1), P(y=1 | x) = x, sets 1-x and x: p_11 = E[x²]/E[x] = 2/3, p_01 = 1/3."""
    print(f"seed={SEED}")
    rng = np.random.default_rng(SEED)
    x = rng.uniform(0.0, 1.0, size=(40_000, 1))
    y = (rng.uniform(size=40_000) < x[:, 0]).astype(np.int64)
    rules = RuleBase((uniform_partition(0.0, 1.0, 2),))
    fitted = fit_fuzzy_histogram(rules, x, y, n_consequents=2)
    np.testing.assert_allclose(fitted.probs, [[2 / 3, 1 / 3], [1 / 3, 2 / 3]], atol=0.015)
    # the fitted classifier orders inputs the right way round
    p_near = fitted.distribution(np.array([[0.1], [0.5], [0.9]]))[:, 1]
    assert np.all(np.diff(p_near) > 0.0)


def test_fuzzy_histogram_exact_on_hand_example() -> None:
    rules = RuleBase((uniform_partition(0.0, 1.0, 2),))  # φ = (1 - x, x)
    X = np.array([[0.0], [0.5], [1.0], [0.25]])
    y = np.array([0, 1, 1, 0])
    # rule 0 mass: class 0 = 1 + 0.75, class 1 = 0.5; rule 1: class 0 = 0.25, class 1 = 1.5
    fitted = fit_fuzzy_histogram(rules, X, y, n_consequents=2)
    np.testing.assert_allclose(fitted.probs, [[1.75 / 2.25, 0.5 / 2.25], [0.25 / 1.75, 1.5 / 1.75]])
    smoothed = fit_fuzzy_histogram(rules, X, y, n_consequents=2, prior_count=1.0)
    np.testing.assert_allclose(
        smoothed.probs, [[2.75 / 4.25, 1.5 / 4.25], [1.25 / 3.75, 2.5 / 3.75]]
    )


def test_fuzzy_histogram_degenerate_single_class_and_unfired_rules() -> None:
    rules = RuleBase((uniform_partition(0.0, 1.0, 3),))
    X = np.linspace(0.0, 0.4, 9)[:, None]  # the right shoulder (peak 1.0, foot 0.5) never fires
    y = np.full(9, 2)
    fitted = fit_fuzzy_histogram(rules, X, y, n_consequents=3)
    np.testing.assert_allclose(
        fitted.probs, [[0.0, 0.0, 1.0], [0.0, 0.0, 1.0], [1 / 3, 1 / 3, 1 / 3]]
    )
    smoothed = fit_fuzzy_histogram(rules, X, y, n_consequents=3, prior_count=0.5)
    assert np.all(smoothed.probs > 0.0)
    np.testing.assert_allclose(smoothed.probs[2], 1 / 3)
    empty = fit_fuzzy_histogram(rules, np.zeros((0, 1)), np.zeros(0, dtype=int), n_consequents=2)
    np.testing.assert_allclose(empty.probs, 0.5)


@pytest.mark.parametrize(
    ("X", "y", "kwargs", "match"),
    [
        (np.zeros((3, 1)), np.array([0, 1]), {}, "y has 2 labels"),
        (np.zeros((3, 2)), np.array([0, 1, 0]), {}, r"shape \(\.\.\., 1\)"),
        (np.zeros((3, 1)), np.array([0.0, 1.0, 0.0]), {}, "integer label"),
        (np.zeros((3, 1)), np.array([[0, 1, 0]]), {}, "1-D integer"),
        (np.zeros((3, 1)), np.array([0, 2, 0]), {}, r"0\.\.1"),
        (np.zeros((3, 1)), np.array([0, -1, 0]), {}, r"0\.\.1"),
        (np.zeros((3, 1)), np.array([0, 1, 0]), {"prior_count": -1.0}, "prior_count"),
        (np.zeros((3, 1)), np.array([0, 1, 0]), {"prior_count": np.nan}, "prior_count"),
        (np.zeros((3, 1)), np.array([0, 0, 0]), {"n_consequents": 0}, "n_consequents"),
    ],
)
def test_fuzzy_histogram_validation(
    X: np.ndarray, y: np.ndarray, kwargs: dict[str, float], match: str
) -> None:
    rules = RuleBase((uniform_partition(0.0, 1.0, 2),))
    args = {"n_consequents": 2, **kwargs}
    with pytest.raises(ValueError, match=match):
        fit_fuzzy_histogram(rules, X, y, **args)  # type: ignore[arg-type]


# --- Sugeno ---------------------------------------------------------------------------


def test_sugeno_interpolates_consequents() -> None:
    rules = RuleBase((uniform_partition(0.0, 1.0, 3),))
    speeds = np.array([0.0, 0.5, 2.0])
    out = sugeno(rules, speeds, np.array([[0.0], [0.25], [0.5], [0.75], [1.0], [7.0]]))
    np.testing.assert_allclose(out, [0.0, 0.25, 0.5, 1.25, 2.0, 2.0])
    assert sugeno(rules, speeds, np.array([0.5])).shape == ()


def test_sugeno_batch_matches_pointwise_and_nan_gives_mean() -> None:
    rules = _two_var_rules(kind="gaussian")
    c = np.arange(6.0)
    x = np.array([[[0.1, -0.3], [0.9, 0.7]], [[0.4, 0.0], [np.nan, 0.0]]])
    batch = sugeno(rules, c, x)
    assert batch.shape == (2, 2)
    for idx in np.ndindex(2, 2):
        assert batch[idx] == pytest.approx(float(rules.normalised(x[idx]) @ c))
    assert batch[1, 1] == pytest.approx(2.5)


def test_sugeno_validation() -> None:
    rules = RuleBase((uniform_partition(0.0, 1.0, 3),))
    with pytest.raises(ValueError, match="3 finite numbers"):
        sugeno(rules, np.zeros(2), np.array([0.5]))
    with pytest.raises(ValueError, match="3 finite numbers"):
        sugeno(rules, np.array([0.0, np.inf, 1.0]), np.array([0.5]))


def test_fuzzy_histogram_ignores_rows_that_fire_no_rule() -> None:
    rules = RuleBase((uniform_partition(0.0, 1.0, 2),))
    X = np.array([[0.0], [np.nan], [np.nan]])
    fitted = fit_fuzzy_histogram(rules, X, np.array([0, 1, 1]), n_consequents=2)
    np.testing.assert_allclose(fitted.probs, [[1.0, 0.0], [0.5, 0.5]])
