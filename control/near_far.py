"""The probabilistic fuzzy near/far classifier on the landing box's image area (§5.4).

Input ``x = sqrt(area)``, the square root of the box's image area over the image area
(proportional to the inverse of the distance, so the sets can be evenly spaced). One
partition of ``x`` (:class:`control.fuzzy_control.Partition`), one probabilistic rule per set:
"IF x is A_i THEN far with p_i0, near with p_i1". The rule probabilities are fitted from
labelled samples by fuzzy histogram (:func:`control.fuzzy.fit_fuzzy_histogram`):
:func:`fit_near_far`.

:class:`NearFarClassifier` smooths P(near) over time (first-order, time constant
``smoothing_tau_s``) and decides with hysteresis: near once the smoothed P(near) reaches
``near_on``, far again only below ``near_off``; it counts the run of consecutive near frames.

**Default probabilities** (:data:`DEFAULT_NEAR_FAR_PROBS`) are
``fit_near_far(*synthetic_near_far_samples(np.random.default_rng(0), 4000))``: the 0.5 m
pad on the 0.3 m landing box seen by the simulator's forward camera from altitudes
uniform in 0.8-1.7 m and ground distances uniform in 0.5-8 m, its area from the pinhole
model, with a log-normal light/reflection factor (σ 0.25) and 5 % outliers (x0.3-x2);
labelled near when the ground distance is at most ``near_distance_m`` = 2.0 m. A test
checks that the constants are that fit. Refit from labelled rendered frames and pass the
model in :class:`NearFarConfig`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from control.fuzzy import ProbabilisticRuleBase, RuleBase, fit_fuzzy_histogram
from control.fuzzy_control import Partition
from control.geometry import FORWARD_GEOMETRY, CameraGeometry

__all__ = [
    "DEFAULT_NEAR_FAR_PEAKS",
    "DEFAULT_NEAR_FAR_PROBS",
    "NearFarClassifier",
    "NearFarConfig",
    "NearFarModel",
    "fit_near_far",
    "synthetic_near_far_samples",
]

DEFAULT_NEAR_FAR_PEAKS = (0.0, 0.03, 0.06, 0.08, 0.1, 0.12, 0.15, 0.2)
DEFAULT_NEAR_FAR_PROBS: tuple[float, ...] = (
    0.002320,
    0.000586,
    0.003133,
    0.033392,
    0.254555,
    0.707268,
    0.974916,
    0.997701,
)  # P(near) per set; P(far) = 1 - P(near)


@dataclass(frozen=True)
class NearFarModel:
    """The fitted classifier: the partition of sqrt(area) and P(near) per set."""

    peaks: tuple[float, ...] = DEFAULT_NEAR_FAR_PEAKS
    p_near_per_set: tuple[float, ...] = DEFAULT_NEAR_FAR_PROBS
    partition: Partition = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "partition", Partition(self.peaks))
        p = tuple(float(x) for x in self.p_near_per_set)
        object.__setattr__(self, "p_near_per_set", p)
        if len(p) != len(self.peaks) or not all(0.0 <= x <= 1.0 for x in p):
            raise ValueError(
                f"NearFarModel needs one P(near) in [0, 1] per set ({len(self.peaks)}), got {p!r}"
            )

    def p_near(self, area: float) -> float:
        """P(near | area) = Σ_i β_i(sqrt(area)) p_i; NaN for a missing or negative area."""
        if not (math.isfinite(area) and area >= 0.0):
            return math.nan
        return sum(w * self.p_near_per_set[i] for i, w in self.partition.weights(math.sqrt(area)))

    def rule_base(self) -> ProbabilisticRuleBase:
        """The same classifier as a :class:`control.fuzzy.ProbabilisticRuleBase` (far, near)."""
        near = np.array(self.p_near_per_set)
        return ProbabilisticRuleBase(RuleBase((self.partition.sets(),)), np.c_[1.0 - near, near])


def fit_near_far(
    areas: npt.ArrayLike,
    labels: npt.ArrayLike,
    peaks: tuple[float, ...] = DEFAULT_NEAR_FAR_PEAKS,
    prior_count: float = 1.0,
) -> NearFarModel:
    """Fuzzy-histogram fit from labelled frames: areas (>= 0) and labels (1 near, 0 far).

    Non-finite or negative areas are dropped. ``prior_count`` is the Laplace pseudo-count
    of :func:`control.fuzzy.fit_fuzzy_histogram` (sets no sample reaches stay near 0.5).
    """
    a = np.asarray(areas, dtype=np.float64).ravel()
    y = np.asarray(labels).ravel()
    if a.shape != y.shape:
        raise ValueError(f"fit_near_far needs one label per area, got {a.size} and {y.size}")
    if y.size and not np.all((y == 0) | (y == 1)):
        raise ValueError("fit_near_far labels must be 0 (far) or 1 (near)")
    keep = np.isfinite(a) & (a >= 0.0)
    if not np.any(keep):
        raise ValueError("fit_near_far needs at least one finite area >= 0")
    partition = Partition(peaks)
    rules = RuleBase((partition.sets(),))
    fitted = fit_fuzzy_histogram(
        rules, np.sqrt(a[keep])[:, None], y[keep].astype(np.int64), 2, prior_count
    )
    return NearFarModel(partition.peaks, tuple(float(p) for p in fitted.probs[:, 1]))


def synthetic_near_far_samples(
    rng: np.random.Generator,
    n: int,
    near_distance_m: float = 2.0,
    pad_size_m: float = 0.5,
    pad_height_m: float = 0.3,
    camera: CameraGeometry = FORWARD_GEOMETRY,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """Labelled (area, near) samples from the pinhole model (see the module docstring)."""
    altitude = rng.uniform(0.8, 1.7, n)
    distance = rng.uniform(0.5, 8.0, n)
    height = altitude - pad_height_m - camera.position_body_m[2]
    slant_sq = height**2 + distance**2
    sin_depression = height / np.sqrt(slant_sq)
    image_area = 4.0 * camera.tan_half_u * camera.tan_half_v
    area = pad_size_m**2 * sin_depression / slant_sq / image_area
    area *= np.exp(rng.normal(0.0, 0.25, n))
    outlier = rng.random(n) < 0.05
    area[outlier] *= rng.uniform(0.3, 2.0, int(outlier.sum()))
    return area, (distance <= near_distance_m).astype(np.int64)


@dataclass(frozen=True)
class NearFarConfig:
    model: NearFarModel = NearFarModel()
    smoothing_tau_s: float = 0.3
    near_on: float = 0.65
    near_off: float = 0.35

    def __post_init__(self) -> None:
        if not (math.isfinite(self.smoothing_tau_s) and self.smoothing_tau_s >= 0.0):
            raise ValueError(f"smoothing_tau_s must be >= 0 s, got {self.smoothing_tau_s}")
        if not 0.0 <= self.near_off < self.near_on <= 1.0:
            raise ValueError(
                "NearFarConfig needs 0 <= near_off < near_on <= 1 (hysteresis), "
                f"got near_off={self.near_off}, near_on={self.near_on}"
            )


class NearFarClassifier:
    """Smoothed, hysteretic near/far decision with a run count of near frames."""

    def __init__(self, config: NearFarConfig) -> None:
        self.config = config
        self.reset()

    def reset(self) -> None:
        self.p_near = 0.0
        self.near = False
        self.near_run = 0
        self._last_s: float | None = None

    def update(self, area: float, now_s: float) -> bool:
        """Feed one frame's area; returns the hysteretic decision. Bad areas are ignored."""
        p = self.config.model.p_near(area)
        if math.isnan(p) or not math.isfinite(now_s):
            return self.near
        tau = self.config.smoothing_tau_s
        if self._last_s is None or tau == 0.0:
            self.p_near = p
        else:
            dt = min(max(now_s - self._last_s, 0.0), 10.0 * tau)
            self.p_near += (p - self.p_near) * (1.0 - math.exp(-dt / tau))
        self._last_s = now_s
        if self.p_near >= self.config.near_on:
            self.near = True
        elif self.p_near < self.config.near_off:
            self.near = False
        self.near_run = self.near_run + 1 if self.near else 0
        return self.near
