"""Wind: steady wind, gusts and stochastic cross-wind lanes.

The air velocity at a point is ``steady + gust + lanes``, all NED, in m/s.

*Gusts* are one of

- ``"gauss_markov"``: per axis a first-order Gauss–Markov process, discretised exactly:
  ``x[k+1] = phi * x[k] + sigma * sqrt(1 - phi**2) * n[k]`` with ``phi = exp(-dt/tau)``,
  ``n[k] ~ N(0, 1)``. Its stationary std is ``sigma`` and its lag-1 autocorrelation ``phi``.
- ``"dryden"``: per axis the Dryden lateral/vertical shape
  ``H(s) ∝ (1 + sqrt(3) tau s) / (1 + tau s)**2`` with ``tau = L / V``, as a two-state
  linear system discretised exactly (transition ``exp(A dt)``, noise covariance
  ``P - F P F^T`` from the stationary covariance ``P``); stationary std ``sigma``.

*Lanes* are the continuous cousins of the windy grid world's cross-wind: an axis-aligned
region where a lateral push switches on and off as a two-state Markov chain. The push is on
a fraction ``on_probability`` of the time, each push lasts ``mean_on_s`` on average, and with
``random_sign`` each push blows one way or the other with equal odds. The chain is also
discretised exactly, so the on-fraction does not depend on the step size.

Randomness: every step consumes exactly :attr:`WindModel.noise_per_step` standard normals
(three for Gauss–Markov, six for Dryden, two per lane, used as thresholds for the lane
switches), so drawing a block of normals for many steps replays the same flight as drawing
them one step at a time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from statistics import NormalDist
from typing import Literal, NamedTuple

import numpy as np

from sim.vehicle._checks import require_finite, require_non_negative
from sim.vehicle.errors import VehicleModelConfigError, VehicleModelError

__all__ = ["CrossWindLane", "GustModel", "WindConfig", "WindModel", "WindState"]

GustModel = Literal["none", "gauss_markov", "dryden"]
_SQRT3 = math.sqrt(3.0)


@dataclass(frozen=True)
class CrossWindLane:
    """A region where a lateral push switches on with a probability."""

    north_min_m: float = -math.inf
    north_max_m: float = math.inf
    east_min_m: float = -math.inf
    east_max_m: float = math.inf
    push_north_m_s: float = 0.0
    push_east_m_s: float = 1.0
    on_probability: float = 0.2
    mean_on_s: float = 2.0
    random_sign: bool = True

    def __post_init__(self) -> None:
        for name in ("north_min_m", "north_max_m", "east_min_m", "east_max_m"):
            if math.isnan(getattr(self, name)):
                raise VehicleModelConfigError(f"lane {name} must be a number (±inf for no bound)")
        if not (self.north_min_m < self.north_max_m and self.east_min_m < self.east_max_m):
            raise VehicleModelConfigError(
                "lane region is empty: set north_min_m < north_max_m and east_min_m < east_max_m"
            )
        require_finite(self, "push_north_m_s", "push_east_m_s")
        if not 0.0 <= self.on_probability <= 1.0:
            raise VehicleModelConfigError(
                f"lane on_probability must be in [0, 1], got {self.on_probability}"
            )
        if not (math.isfinite(self.mean_on_s) and self.mean_on_s > 0.0):
            raise VehicleModelConfigError(
                f"lane mean_on_s must be a positive number of seconds, got {self.mean_on_s}"
            )


@dataclass(frozen=True)
class WindConfig:
    """Steady wind, gusts and cross-wind lanes. The default is calm air."""

    steady_north_m_s: float = 0.0
    steady_east_m_s: float = 0.0
    steady_down_m_s: float = 0.0
    gust_model: GustModel = "none"
    gust_sigma_m_s: float = 0.0
    gust_sigma_down_m_s: float = 0.0
    gust_correlation_s: float = 1.0
    lanes: tuple[CrossWindLane, ...] = ()

    def __post_init__(self) -> None:
        require_finite(self, "steady_north_m_s", "steady_east_m_s", "steady_down_m_s")
        if self.gust_model not in ("none", "gauss_markov", "dryden"):
            raise VehicleModelConfigError(
                f"gust_model must be 'none', 'gauss_markov' or 'dryden', got {self.gust_model!r}"
            )
        require_non_negative(self, "gust_sigma_m_s", "gust_sigma_down_m_s")
        if not (math.isfinite(self.gust_correlation_s) and self.gust_correlation_s > 0.0):
            raise VehicleModelConfigError(
                "gust_correlation_s must be a positive number of seconds (Dryden: L / V), "
                f"got {self.gust_correlation_s}"
            )
        if not all(isinstance(lane, CrossWindLane) for lane in self.lanes):
            raise VehicleModelConfigError("lanes must be a tuple of CrossWindLane")

    @property
    def is_random(self) -> bool:
        """Whether flying in this wind draws random numbers."""
        return self.gust_model != "none" or bool(self.lanes)


class WindState(NamedTuple):
    """Gust filter states (3 for Gauss–Markov, 6 for Dryden) and one sign per lane (0 = off)."""

    gust: tuple[float, ...] = ()
    lanes: tuple[float, ...] = ()


class _Dryden(NamedTuple):
    """Exact discretisation of x1' = -x1/tau + w, x2' = x1 - x2/tau, y = c1 x1 + c2 x2."""

    decay: float  # exp(-dt/tau)
    dt_s: float
    l11: float  # Cholesky factor of the one-step noise covariance P - F P F^T
    l21: float
    l22: float
    c1: float  # output weights, scaled so that a unit sigma gives a unit stationary std
    c2: float
    s11: float  # Cholesky factor of the stationary covariance P (for initial states)
    s21: float
    s22: float


def _dryden(tau_s: float, dt_s: float) -> _Dryden:
    a = 1.0 / tau_s
    p11, p12, p22 = tau_s / 2.0, tau_s**2 / 4.0, tau_s**3 / 4.0
    e = math.exp(-2.0 * a * dt_s)
    # F = exp(-a dt) [[1, 0], [dt, 1]];  Q = P - F P F^T
    q11 = p11 * (1.0 - e)
    q12 = p12 - e * (dt_s * p11 + p12)
    q22 = p22 - e * (dt_s**2 * p11 + 2.0 * dt_s * p12 + p22)
    l11 = math.sqrt(q11)
    l21 = q12 / l11
    l22 = math.sqrt(max(q22 - l21 * l21, 0.0))
    scale = math.sqrt(tau_s)  # the unscaled output variance is 1/tau
    s11 = math.sqrt(p11)
    s21 = p12 / s11
    return _Dryden(
        decay=math.exp(-a * dt_s),
        dt_s=dt_s,
        l11=l11,
        l21=l21,
        l22=l22,
        c1=scale * _SQRT3 * a,
        c2=scale * a * a * (1.0 - _SQRT3),
        s11=s11,
        s21=s21,
        s22=math.sqrt(p22 - s21 * s21),
    )


class _Lane(NamedTuple):
    north_min_m: float
    north_max_m: float
    east_min_m: float
    east_max_m: float
    push_north_m_s: float
    push_east_m_s: float
    z_on: float  # switch on this step if the normal draw is below this quantile
    z_off: float  # switch off this step if the normal draw is below this quantile
    random_sign: bool


def _threshold(probability: float) -> float:
    """The normal quantile z with P(n < z) = probability (±inf at the ends)."""
    if probability <= 0.0:
        return -math.inf
    if probability >= 1.0:
        return math.inf
    return NormalDist().inv_cdf(probability)


def _lane(lane: CrossWindLane, dt_s: float) -> _Lane:
    """Exact one-step switch probabilities of the two-state chain with on-fraction p."""
    p = lane.on_probability
    if p >= 1.0:
        p_on, p_off = 1.0, 0.0
    else:
        rate_sum = 1.0 / lane.mean_on_s / (1.0 - p)  # off->on rate + on->off rate
        settle = -math.expm1(-rate_sum * dt_s)
        p_on, p_off = p * settle, (1.0 - p) * settle
    return _Lane(
        lane.north_min_m,
        lane.north_max_m,
        lane.east_min_m,
        lane.east_max_m,
        lane.push_north_m_s,
        lane.push_east_m_s,
        _threshold(p_on),
        _threshold(p_off),
        lane.random_sign,
    )


_GUST_STATES = {"none": 0, "gauss_markov": 3, "dryden": 6}


class WindModel:
    """A :class:`WindConfig` compiled for one step size."""

    def __init__(self, config: WindConfig, dt_s: float) -> None:
        if not (math.isfinite(dt_s) and dt_s > 0.0):
            raise VehicleModelConfigError(f"dt_s must be a positive number of seconds, got {dt_s}")
        self.config = config
        self.dt_s = dt_s
        self._steady = (config.steady_north_m_s, config.steady_east_m_s, config.steady_down_m_s)
        self._sigmas = (config.gust_sigma_m_s, config.gust_sigma_m_s, config.gust_sigma_down_m_s)
        tau = config.gust_correlation_s
        self._phi = math.exp(-dt_s / tau)
        root = math.sqrt(-math.expm1(-2.0 * dt_s / tau))  # sqrt(1 - phi**2), exact for small dt
        self._gm_gain = tuple(s * root for s in self._sigmas)
        self._dryden = _dryden(tau, dt_s)
        self._lanes = tuple(_lane(lane, dt_s) for lane in config.lanes)
        self._n_gust = _GUST_STATES[config.gust_model]
        self.noise_per_step = self._n_gust + 2 * len(config.lanes)

    def initial_state(self, rng: np.random.Generator | None) -> WindState:
        """Gusts and lanes drawn from their stationary laws; calm and off without an rng."""
        n_lanes = len(self._lanes)
        if rng is None:
            return WindState(gust=(0.0,) * self._n_gust, lanes=(0.0,) * n_lanes)
        z = rng.standard_normal(self._n_gust + 2 * n_lanes).tolist()
        gust: list[float] = []
        if self.config.gust_model == "gauss_markov":
            gust = [s * z[i] for i, s in enumerate(self._sigmas)]
        elif self.config.gust_model == "dryden":
            d = self._dryden
            for i in range(3):
                gust += [d.s11 * z[2 * i], d.s21 * z[2 * i] + d.s22 * z[2 * i + 1]]
        lanes = []
        for i, lane in enumerate(self.config.lanes):
            on = z[self._n_gust + 2 * i] < _threshold(lane.on_probability)
            negative = lane.random_sign and z[self._n_gust + 2 * i + 1] < 0.0
            lanes.append((-1.0 if negative else 1.0) if on else 0.0)
        return WindState(gust=tuple(gust), lanes=tuple(lanes))

    def require_rng(self, rng: np.random.Generator | None) -> None:
        """Raise if this wind needs random numbers and none were given."""
        if rng is None and self.noise_per_step:
            raise VehicleModelError(
                "this wind has gusts or lanes: pass rng=np.random.default_rng(seed)"
            )

    def air_velocity(
        self, north_m: float, east_m: float, gust: list[float], lanes: list[float]
    ) -> tuple[float, float, float]:
        """The air velocity (north, east, down) in m/s at a point, for the current wind state."""
        wn, we, wd = self._steady
        if self._n_gust == 3:
            wn += gust[0]
            we += gust[1]
            wd += gust[2]
        elif self._n_gust == 6:
            c1, c2 = self._dryden.c1, self._dryden.c2
            sn, se, sd = self._sigmas
            wn += sn * (c1 * gust[0] + c2 * gust[1])
            we += se * (c1 * gust[2] + c2 * gust[3])
            wd += sd * (c1 * gust[4] + c2 * gust[5])
        for i, lane in enumerate(self._lanes):
            sign = lanes[i]
            if (
                sign != 0.0
                and lane.north_min_m <= north_m <= lane.north_max_m
                and lane.east_min_m <= east_m <= lane.east_max_m
            ):
                wn += sign * lane.push_north_m_s
                we += sign * lane.push_east_m_s
        return wn, we, wd

    def advance(self, gust: list[float], lanes: list[float], noise: list[float], j: int) -> None:
        """Advance the wind state one step in place, using ``noise[j : j + noise_per_step]``."""
        if self._n_gust == 3:
            phi, (g0, g1, g2) = self._phi, self._gm_gain
            gust[0] = phi * gust[0] + g0 * noise[j]
            gust[1] = phi * gust[1] + g1 * noise[j + 1]
            gust[2] = phi * gust[2] + g2 * noise[j + 2]
            j += 3
        elif self._n_gust == 6:
            d = self._dryden
            for i in (0, 2, 4):
                x1, x2, n1 = gust[i], gust[i + 1], noise[j]
                gust[i] = d.decay * x1 + d.l11 * n1
                gust[i + 1] = d.decay * (d.dt_s * x1 + x2) + d.l21 * n1 + d.l22 * noise[j + 1]
                j += 2
        for i, lane in enumerate(self._lanes):
            if lanes[i] == 0.0:
                if noise[j] < lane.z_on:
                    lanes[i] = -1.0 if (lane.random_sign and noise[j + 1] < 0.0) else 1.0
            elif noise[j] < lane.z_off:
                lanes[i] = 0.0
            j += 2
