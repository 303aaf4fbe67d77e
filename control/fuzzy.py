"""Probabilistic fuzzy inference: sets, rule bases, rule probabilities.

Membership functions are frozen dataclasses; calling one on a float or an array of any
shape returns degrees in [0, 1] of the same shape (a 0-d array for a scalar). NaN maps to
0 and ±inf to the saturated value, so no membership is ever NaN.

The outermost sets of a partition are *shoulders*: `LeftShoulder(b, c)` is 1 for x ≤ b
and falls linearly to 0 at c; `RightShoulder(a, b)` rises from 0 at a to 1 at b and stays
1; `GaussianShoulder` is a Gaussian flank that stays 1 beyond its mean on the outer side.

A `RuleBase` is the Cartesian product of one partition per input variable (rule index
row-major over the variables, as `np.ravel_multi_index`). Firing φ is the product (or min)
of the memberships; β = φ / Σφ. Where Σφ = 0 (NaN input, or input outside every set of a
partition without shoulders) β is *uniform*, so every consumer gets a valid convex
combination; check `coverage(x)` = Σφ to detect it. `CrispRuleBase` is the crisp grid:
one rule per state, β one-hot.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np
import numpy.typing as npt

__all__ = [
    "CrispRuleBase",
    "FuzzyFeatures",
    "Gaussian",
    "GaussianShoulder",
    "LeftShoulder",
    "MembershipFunction",
    "ProbabilisticRuleBase",
    "RightShoulder",
    "RuleBase",
    "Trapezoidal",
    "Triangular",
    "fit_fuzzy_histogram",
    "one_hot_beta",
    "sugeno",
    "uniform_partition",
]

FloatArray = npt.NDArray[np.float64]
_PROB_ATOL = 1e-9


class MembershipFunction(Protocol):
    """A fuzzy set: maps x (any shape) to degrees in [0, 1] of the same shape."""

    def __call__(self, x: npt.ArrayLike) -> FloatArray: ...


class FuzzyFeatures(Protocol):
    """What inference needs from a rule base: φ, β and Σφ over a batch of inputs."""

    @property
    def n_rules(self) -> int: ...
    def firing(self, x: npt.ArrayLike) -> FloatArray: ...
    def normalised(self, x: npt.ArrayLike) -> FloatArray: ...
    def coverage(self, x: npt.ArrayLike) -> FloatArray: ...


# --- membership functions -------------------------------------------------------------


def _membership(x: npt.ArrayLike, shape_fn: Callable[[FloatArray], FloatArray]) -> FloatArray:
    """Evaluate `shape_fn` on x as float64, clipped to [0, 1], with NaN mapped to 0."""
    v = np.asarray(x, dtype=np.float64)
    with np.errstate(over="ignore", invalid="ignore"):
        mu = np.clip(shape_fn(v), 0.0, 1.0)
    return np.where(np.isnan(v) | np.isnan(mu), 0.0, mu)


def _rise(v: FloatArray, a: float, b: float) -> FloatArray:
    """0 at a, 1 at b (a step at a when a == b); unclipped."""
    if b > a:
        return (v - a) / (b - a)
    return np.where(v < a, 0.0, 1.0)


def _fall(v: FloatArray, c: float, d: float) -> FloatArray:
    """1 at c, 0 at d (a step at d when c == d); unclipped."""
    if d > c:
        return (d - v) / (d - c)
    return np.where(v > d, 0.0, 1.0)


def _check_corners(kind: str, names: str, values: Sequence[float]) -> None:
    """Corners must be finite, non-decreasing and span a non-empty support."""
    got = ", ".join(f"{n}={v!r}" for n, v in zip(names.split(), values, strict=True))
    if not all(np.isfinite(v) for v in values):
        raise ValueError(f"{kind} corners must be finite, got {got}; use a shoulder set instead")
    ordered = all(lo <= hi for lo, hi in itertools.pairwise(values))
    if not ordered or values[0] >= values[-1]:
        order = " <= ".join(names.split())
        raise ValueError(f"{kind} needs {order} with a non-empty support, got {got}; reorder them")


def _check_gaussian(kind: str, mean: float, sigma: float) -> None:
    if not (np.isfinite(mean) and np.isfinite(sigma) and sigma > 0):
        raise ValueError(f"{kind} needs finite mean and sigma > 0, got {mean!r}, {sigma!r}")


@dataclass(frozen=True)
class Triangular:
    """0 outside [a, c], 1 at the peak b, linear in between (a ≤ b ≤ c, a < c)."""

    a: float
    b: float
    c: float

    def __post_init__(self) -> None:
        _check_corners("Triangular", "a b c", (self.a, self.b, self.c))

    def __call__(self, x: npt.ArrayLike) -> FloatArray:
        return _membership(
            x, lambda v: np.minimum(_rise(v, self.a, self.b), _fall(v, self.b, self.c))
        )


@dataclass(frozen=True)
class Trapezoidal:
    """0 outside [a, d], 1 on the core [b, c], linear flanks (a ≤ b ≤ c ≤ d, a < d)."""

    a: float
    b: float
    c: float
    d: float

    def __post_init__(self) -> None:
        _check_corners("Trapezoidal", "a b c d", (self.a, self.b, self.c, self.d))

    def __call__(self, x: npt.ArrayLike) -> FloatArray:
        return _membership(
            x, lambda v: np.minimum(_rise(v, self.a, self.b), _fall(v, self.c, self.d))
        )


@dataclass(frozen=True)
class LeftShoulder:
    """Saturating left set: 1 for x ≤ b (down to -inf), linear to 0 at c (b < c)."""

    b: float
    c: float

    def __post_init__(self) -> None:
        _check_corners("LeftShoulder", "b c", (self.b, self.c))

    def __call__(self, x: npt.ArrayLike) -> FloatArray:
        return _membership(x, lambda v: _fall(v, self.b, self.c))


@dataclass(frozen=True)
class RightShoulder:
    """Saturating right set: 0 for x ≤ a, linear to 1 at b, 1 beyond (up to +inf; a < b)."""

    a: float
    b: float

    def __post_init__(self) -> None:
        _check_corners("RightShoulder", "a b", (self.a, self.b))

    def __call__(self, x: npt.ArrayLike) -> FloatArray:
        return _membership(x, lambda v: _rise(v, self.a, self.b))


def _bell(v: FloatArray, mean: float, sigma: float) -> FloatArray:
    return np.exp(-0.5 * np.square((v - mean) / sigma))


@dataclass(frozen=True)
class Gaussian:
    """exp(-(x - mean)² / (2 sigma²)); peak 1 at the mean (sigma > 0)."""

    mean: float
    sigma: float

    def __post_init__(self) -> None:
        _check_gaussian("Gaussian", self.mean, self.sigma)

    def __call__(self, x: npt.ArrayLike) -> FloatArray:
        return _membership(x, lambda v: _bell(v, self.mean, self.sigma))


@dataclass(frozen=True)
class GaussianShoulder:
    """Gaussian flank on the inner side, 1 beyond the mean on the outer `side`."""

    mean: float
    sigma: float
    side: Literal["left", "right"]

    def __post_init__(self) -> None:
        _check_gaussian("GaussianShoulder", self.mean, self.sigma)
        if self.side not in ("left", "right"):
            raise ValueError(f"GaussianShoulder side must be 'left' or 'right', got {self.side!r}")

    def __call__(self, x: npt.ArrayLike) -> FloatArray:
        def shape(v: FloatArray) -> FloatArray:
            outer = v <= self.mean if self.side == "left" else v >= self.mean
            return np.where(outer, 1.0, _bell(v, self.mean, self.sigma))

        return _membership(x, shape)


def uniform_partition(
    lo: float, hi: float, n: int, kind: Literal["triangular", "gaussian"] = "triangular"
) -> tuple[MembershipFunction, ...]:
    """n sets with evenly spaced peaks from lo to hi, the outermost two shoulders.

    "triangular" is a Ruspini partition (memberships sum to 1 for every real x);
    "gaussian" uses sigma = spacing / (2√(2 ln 2)), so neighbours cross at 0.5.
    """
    if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
        raise ValueError(f"uniform_partition needs finite lo < hi, got lo={lo!r}, hi={hi!r}")
    if n < 2:
        raise ValueError(f"uniform_partition needs n >= 2 sets, got n={n!r}")
    peaks = [float(p) for p in np.linspace(lo, hi, n)]
    if kind == "triangular":
        inner = [Triangular(*peaks[k - 1 : k + 2]) for k in range(1, n - 1)]
        return (LeftShoulder(peaks[0], peaks[1]), *inner, RightShoulder(peaks[-2], peaks[-1]))
    if kind == "gaussian":
        sigma = (peaks[1] - peaks[0]) / (2.0 * np.sqrt(2.0 * np.log(2.0)))
        middle = [Gaussian(p, sigma) for p in peaks[1:-1]]
        left, right = GaussianShoulder(lo, sigma, "left"), GaussianShoulder(hi, sigma, "right")
        return (left, *middle, right)
    raise ValueError(f"uniform_partition kind must be 'triangular' or 'gaussian', got {kind!r}")


# --- rule bases -------------------------------------------------------------------------


def _beta_from_phi(phi: FloatArray) -> FloatArray:
    """φ / Σφ along the last axis; uniform where Σφ is 0."""
    total = phi.sum(axis=-1, keepdims=True)
    covered = total > 0.0
    uniform = np.full_like(phi, 1.0 / phi.shape[-1])
    return np.where(covered, phi / np.where(covered, total, 1.0), uniform)


@dataclass(frozen=True)
class RuleBase:
    """Rules = Cartesian product of one partition per input variable (row-major index)."""

    partitions: tuple[tuple[MembershipFunction, ...], ...]
    tnorm: Literal["product", "min"] = "product"

    def __post_init__(self) -> None:
        parts = tuple(tuple(p) for p in self.partitions)
        object.__setattr__(self, "partitions", parts)
        if not parts or any(len(p) == 0 for p in parts):
            raise ValueError("RuleBase needs at least one variable and one set per variable")
        if self.tnorm not in ("product", "min"):
            raise ValueError(f"RuleBase tnorm must be 'product' or 'min', got {self.tnorm!r}")

    @property
    def n_vars(self) -> int:
        return len(self.partitions)

    @property
    def shape(self) -> tuple[int, ...]:
        """Sets per variable; `n_rules` is their product."""
        return tuple(len(p) for p in self.partitions)

    @property
    def n_rules(self) -> int:
        return int(np.prod(self.shape))

    def _inputs(self, x: npt.ArrayLike) -> FloatArray:
        v = np.asarray(x, dtype=np.float64)
        if v.ndim == 0 and self.n_vars == 1:
            v = v.reshape(1)
        if v.ndim == 0 or v.shape[-1] != self.n_vars:
            raise ValueError(
                f"RuleBase input must have shape (..., {self.n_vars}), got {v.shape}; "
                "put the variables on the last axis"
            )
        return v

    def memberships(self, x: npt.ArrayLike) -> list[FloatArray]:
        """Per variable k, the degrees of its sets: arrays of shape (..., shape[k])."""
        v = self._inputs(x)
        return [
            np.stack([mf(v[..., k]) for mf in part], axis=-1)
            for k, part in enumerate(self.partitions)
        ]

    def firing(self, x: npt.ArrayLike) -> FloatArray:
        """φ of shape (..., n_rules) for x of shape (..., n_vars)."""
        combine = np.multiply if self.tnorm == "product" else np.minimum
        mus = self.memberships(x)
        phi = mus[0]
        for mu in mus[1:]:
            pairs = combine(phi[..., :, None], mu[..., None, :])
            phi = pairs.reshape(*mu.shape[:-1], phi.shape[-1] * mu.shape[-1])
        return phi

    def normalised(self, x: npt.ArrayLike) -> FloatArray:
        """β = φ / Σφ, shape (..., n_rules); uniform where Σφ = 0 (see `coverage`)."""
        return _beta_from_phi(self.firing(x))

    def coverage(self, x: npt.ArrayLike) -> FloatArray:
        """Σφ, shape (...): 0 means β fell back to uniform and carries no information."""
        total: FloatArray = self.firing(x).sum(axis=-1)
        return total


def one_hot_beta(index: npt.ArrayLike, n: int) -> FloatArray:
    """One-hot β of shape (..., n) for integer states `index` of shape (...) in 0..n-1."""
    idx = np.asarray(index)
    if n < 1:
        raise ValueError(f"one_hot_beta needs n >= 1 states, got n={n!r}")
    if not np.issubdtype(idx.dtype, np.integer):
        raise ValueError(f"crisp states must be integers, got dtype {idx.dtype}; round first")
    if idx.size and (idx.min() < 0 or idx.max() >= n):
        raise ValueError(f"crisp states must lie in 0..{n - 1}, got {idx.min()}..{idx.max()}")
    beta: FloatArray = np.eye(n, dtype=np.float64)[idx]
    return beta


@dataclass(frozen=True)
class CrispRuleBase:
    """The crisp grid as a rule base: one rule per discrete state, β one-hot."""

    n_states: int

    def __post_init__(self) -> None:
        if self.n_states < 1:
            raise ValueError(f"CrispRuleBase needs n_states >= 1, got {self.n_states!r}")

    @property
    def n_rules(self) -> int:
        return self.n_states

    def firing(self, x: npt.ArrayLike) -> FloatArray:
        """φ = β = one-hot of the integer states x (shape (...) → (..., n_states))."""
        return one_hot_beta(x, self.n_states)

    def normalised(self, x: npt.ArrayLike) -> FloatArray:
        return one_hot_beta(x, self.n_states)

    def coverage(self, x: npt.ArrayLike) -> FloatArray:
        """Always 1 for valid states (a crisp state fires exactly one rule)."""
        total: FloatArray = self.firing(x).sum(axis=-1)
        return total


# --- probabilistic rules and estimation -------------------------------------------------


@dataclass(frozen=True, eq=False)
class ProbabilisticRuleBase:
    """IF x is A_i THEN y is c_j with p_ij; probs has shape (n_rules, J), rows sum to 1."""

    rules: FuzzyFeatures
    probs: FloatArray

    def __post_init__(self) -> None:
        p = np.array(self.probs, dtype=np.float64)
        if p.ndim != 2 or p.shape[0] != self.rules.n_rules or p.shape[1] < 1:
            raise ValueError(
                f"probs must have shape ({self.rules.n_rules}, n_consequents), got {p.shape}"
            )
        if not np.all(np.isfinite(p)) or np.any(p < 0.0):
            raise ValueError("probs must be finite and non-negative")
        sums = p.sum(axis=1)
        if not np.allclose(sums, 1.0, rtol=0.0, atol=_PROB_ATOL):
            worst = int(np.argmax(np.abs(sums - 1.0)))
            raise ValueError(f"each probs row must sum to 1; row {worst} sums to {sums[worst]!r}")
        p /= sums[:, None]
        p.setflags(write=False)
        object.__setattr__(self, "probs", p)

    @property
    def n_consequents(self) -> int:
        return int(self.probs.shape[1])

    def distribution(self, x: npt.ArrayLike) -> FloatArray:
        """P(c_j | x) = Σ_i β_i(x) p_ij, shape (..., n_consequents), rows summing to 1."""
        out: FloatArray = self.rules.normalised(x) @ self.probs
        return out


def _check_labels(y: npt.ArrayLike, n_consequents: int) -> npt.NDArray[np.intp]:
    labels = np.asarray(y)
    if labels.ndim != 1 or not np.issubdtype(labels.dtype, np.integer):
        raise ValueError(f"y must be a 1-D integer label array, got {labels.dtype} {labels.shape}")
    if labels.size and (labels.min() < 0 or labels.max() >= n_consequents):
        raise ValueError(
            f"labels must lie in 0..{n_consequents - 1}, got {labels.min()}..{labels.max()}; "
            "raise n_consequents or re-code the labels"
        )
    return labels.astype(np.intp)


def fit_fuzzy_histogram(
    rules: FuzzyFeatures,
    X: npt.ArrayLike,
    y: npt.ArrayLike,
    n_consequents: int,
    prior_count: float = 0.0,
) -> ProbabilisticRuleBase:
    """Estimate p_ij = (Σ_t φ_i(x_t)[y_t = j] + α) / (Σ_t φ_i(x_t) + J α), α = prior_count.

    α is a pseudo-count added to every consequent of every rule (a symmetric Dirichlet
    prior; α = 1 is Laplace smoothing), pulling weakly-fired rules towards uniform. With
    α = 0 a rule that never fires (Σ_t φ_i = 0) gets the uniform row 1/J. Samples that fire
    no rule (NaN inputs) carry no weight.
    """
    if n_consequents < 1:
        raise ValueError(f"n_consequents must be >= 1, got {n_consequents!r}")
    if not (np.isfinite(prior_count) and prior_count >= 0.0):
        raise ValueError(f"prior_count must be a finite pseudo-count >= 0, got {prior_count!r}")
    labels = _check_labels(y, n_consequents)
    phi = rules.firing(X)
    if phi.shape != (labels.size, rules.n_rules):
        raise ValueError(
            f"X gives firing of shape {phi.shape} but y has {labels.size} labels; "
            "pass one input row per label"
        )
    counts = np.zeros((rules.n_rules, n_consequents), dtype=np.float64)
    for j in range(n_consequents):
        counts[:, j] = phi[labels == j].sum(axis=0)
    counts += prior_count
    totals = counts.sum(axis=1, keepdims=True)
    fired = totals > 0.0
    probs = np.where(fired, counts / np.where(fired, totals, 1.0), 1.0 / n_consequents)
    return ProbabilisticRuleBase(rules, probs)


def sugeno(rules: FuzzyFeatures, consequents: npt.ArrayLike, x: npt.ArrayLike) -> FloatArray:
    """Zero-order Sugeno output Σ_i β_i(x) c_i, shape (...) for a batch of inputs.

    Where coverage is 0, β is uniform and the output is the mean consequent; a controller
    that must not act on that should check `rules.coverage(x)`.
    """
    c = np.asarray(consequents, dtype=np.float64)
    if c.shape != (rules.n_rules,) or not np.all(np.isfinite(c)):
        raise ValueError(f"consequents must be {rules.n_rules} finite numbers, got shape {c.shape}")
    out: FloatArray = rules.normalised(x) @ c
    return out
