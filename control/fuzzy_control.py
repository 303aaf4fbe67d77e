"""Fuzzy controllers of the drone task: translational speed, altitude.

Both are zero-order Sugeno systems over Ruspini partitions (triangular sets, shoulders at
the ends), built with :mod:`control.fuzzy`. Inside the tick they run on a scalar fast path,
:class:`Partition.weights` (at most two sets fire per input, so at most four rules fire),
which a test checks against :func:`control.fuzzy.sugeno` on the reference rule base.

- **Speed**: inputs the marker's image error ‖e‖ (small / medium / large) and P(near)
  (far / near); output the speed magnitude in m/s (the potential field gives the direction).
- **Altitude, multi-modal**: one mode per flight regime: ``cruise`` (search and approach,
  about 1.5 m), ``final`` (final approach, about 1.0 m), ``align`` (over the pad on the
  downward camera) and ``descent`` (down to the touchdown height, gentler). Inputs the
  altitude error (target - altitude; five sets NL NS Z PS PL) and the climb rate (three sets
  N Z P); the rule table is a fuzzy PD: output level = error set shifted one level against
  the climb rate, five climb-rate levels per mode. :func:`altitude_climb` blends modes
  with fuzzy weights (the approach blends cruise and final by P(near)).
"""

from __future__ import annotations

import bisect
import itertools
import math
from dataclasses import dataclass, field

from control.fuzzy import LeftShoulder, MembershipFunction, RightShoulder, RuleBase, Triangular

__all__ = [
    "AltitudeConfig",
    "AltitudeModeConfig",
    "Partition",
    "SpeedConfig",
    "altitude_climb",
    "altitude_consequents",
    "altitude_mode_climb",
    "altitude_rule_base",
    "speed_consequents",
    "speed_m_s",
    "speed_rule_base",
]


@dataclass(frozen=True)
class Partition:
    """A Ruspini partition of one variable: triangular sets peaking at ``peaks``, shoulders
    at both ends (degrees sum to 1 for every real x)."""

    peaks: tuple[float, ...]

    def __post_init__(self) -> None:
        p = tuple(float(x) for x in self.peaks)
        object.__setattr__(self, "peaks", p)
        if len(p) < 2 or not all(math.isfinite(x) for x in p):
            raise ValueError(f"Partition needs >= 2 finite peaks, got {self.peaks!r}")
        if any(b <= a for a, b in itertools.pairwise(p)):
            raise ValueError(f"Partition peaks must be strictly increasing, got {p!r}")

    @property
    def n(self) -> int:
        return len(self.peaks)

    def sets(self) -> tuple[MembershipFunction, ...]:
        """The membership functions (for :class:`control.fuzzy.RuleBase`)."""
        p = self.peaks
        inner = [Triangular(p[k - 1], p[k], p[k + 1]) for k in range(1, len(p) - 1)]
        return (LeftShoulder(p[0], p[1]), *inner, RightShoulder(p[-2], p[-1]))

    def weights(self, x: float) -> tuple[tuple[int, float], ...]:
        """The firing sets at x as ((index, degree), ...), degrees summing to 1.

        NaN fires nothing (an empty tuple); ±inf saturates the outer shoulder.
        """
        p = self.peaks
        if math.isnan(x):
            return ()
        if x <= p[0]:
            return ((0, 1.0),)
        if x >= p[-1]:
            return ((len(p) - 1, 1.0),)
        k = bisect.bisect_right(p, x) - 1
        w = (x - p[k]) / (p[k + 1] - p[k])
        if w <= 0.0:
            return ((k, 1.0),)
        return ((k, 1.0 - w), (k + 1, w))


def _sugeno2(
    a: Partition, b: Partition, table: tuple[tuple[float, ...], ...], x: float, y: float
) -> float | None:
    """Σ β c over the product of two partitions (row-major: a major); None if x or y is NaN."""
    wa, wb = a.weights(x), b.weights(y)
    if not wa or not wb:
        return None
    return sum(da * db * table[i][j] for i, da in wa for j, db in wb)


def _check_table(name: str, table: tuple[tuple[float, ...], ...], rows: int, cols: int) -> None:
    if len(table) != rows or any(len(r) != cols for r in table):
        raise ValueError(f"{name} must be a {rows}x{cols} table, got {table!r}")
    if not all(math.isfinite(c) for r in table for c in r):
        raise ValueError(f"{name} must hold finite numbers, got {table!r}")


@dataclass(frozen=True)
class SpeedConfig:
    """Translational speed rules: speeds_m_s[error set][far, near]."""

    error: Partition = field(default_factory=lambda: Partition((0.0, 0.35, 0.8)))
    near: Partition = field(default_factory=lambda: Partition((0.0, 1.0)))
    speeds_m_s: tuple[tuple[float, ...], ...] = ((0.0, 0.0), (0.7, 0.3), (1.4, 0.55))

    def __post_init__(self) -> None:
        _check_table("SpeedConfig.speeds_m_s", self.speeds_m_s, self.error.n, self.near.n)
        if any(c < 0.0 for r in self.speeds_m_s for c in r):
            raise ValueError("SpeedConfig.speeds_m_s must be speeds >= 0 m/s")


def speed_m_s(config: SpeedConfig, error_norm: float, p_near: float) -> float:
    """Speed magnitude for image error ‖e‖ and P(near); 0 when an input is NaN."""
    out = _sugeno2(config.error, config.near, config.speeds_m_s, error_norm, p_near)
    return 0.0 if out is None else out


def speed_rule_base(config: SpeedConfig) -> RuleBase:
    return RuleBase((config.error.sets(), config.near.sets()))


def speed_consequents(config: SpeedConfig) -> tuple[float, ...]:
    return tuple(c for row in config.speeds_m_s for c in row)


@dataclass(frozen=True)
class AltitudeModeConfig:
    """One altitude mode: its target and its five climb-rate levels (m/s, up positive)."""

    target_m: float
    error_scale_m: float = 0.4  # the NS/PS peaks; NL/PL at twice this
    rate_scale_m_s: float = 0.4  # the N/P climb-rate peaks
    levels_m_s: tuple[float, float, float, float, float] = (-0.5, -0.2, 0.0, 0.2, 0.6)
    # Derived in __post_init__: the error and rate partitions and the rule table
    # table[error set][rate set], level index = error set + 1 - rate set, clipped to 0..4.
    error_partition: Partition = field(init=False, repr=False, compare=False)
    rate_partition: Partition = field(init=False, repr=False, compare=False)
    table: tuple[tuple[float, ...], ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.target_m) and 0.0 <= self.target_m <= 100.0):
            raise ValueError(f"altitude target_m must be in [0, 100], got {self.target_m}")
        for name in ("error_scale_m", "rate_scale_m_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"AltitudeModeConfig.{name} must be > 0, got {value}")
        lv = self.levels_m_s
        if len(lv) != 5 or not all(math.isfinite(x) for x in lv) or list(lv) != sorted(lv):
            raise ValueError(f"levels_m_s must be 5 increasing finite climb rates, got {lv!r}")
        s, r = self.error_scale_m, self.rate_scale_m_s
        table = tuple(tuple(lv[min(max(i + 1 - j, 0), 4)] for j in range(3)) for i in range(5))
        object.__setattr__(self, "error_partition", Partition((-2 * s, -s, 0.0, s, 2 * s)))
        object.__setattr__(self, "rate_partition", Partition((-r, 0.0, r)))
        object.__setattr__(self, "table", table)


@dataclass(frozen=True)
class AltitudeConfig:
    """The altitude modes."""

    cruise: AltitudeModeConfig = AltitudeModeConfig(1.5)
    final: AltitudeModeConfig = AltitudeModeConfig(1.0)
    align: AltitudeModeConfig = AltitudeModeConfig(1.2, levels_m_s=(-0.35, -0.15, 0.0, 0.2, 0.5))
    descent: AltitudeModeConfig = AltitudeModeConfig(
        0.1, error_scale_m=0.3, rate_scale_m_s=0.25, levels_m_s=(-0.3, -0.15, 0.0, 0.1, 0.3)
    )
    # SWITCH over the pad estimate with the pad not in the downward view: climb to see
    # wider (the view's half-width is 0.375 x the height), as an estimate placed from far
    # off by the forward camera can be a metre out
    look: AltitudeModeConfig = AltitudeModeConfig(2.5)

    def __post_init__(self) -> None:
        if not self.descent.target_m < self.align.target_m:
            raise ValueError("AltitudeConfig: descent target must be below the align target")


def altitude_mode_climb(mode: AltitudeModeConfig, altitude_m: float, climb_m_s: float) -> float:
    """Climb-rate command (m/s, up) of one mode; 0 when the altitude is unknown.

    An unknown climb rate (NaN) is taken as 0.
    """
    if not math.isfinite(altitude_m):
        return 0.0
    rate = climb_m_s if math.isfinite(climb_m_s) else 0.0
    error = mode.target_m - altitude_m
    out = _sugeno2(mode.error_partition, mode.rate_partition, mode.table, error, rate)
    return 0.0 if out is None else out


def altitude_climb(
    blend: tuple[tuple[AltitudeModeConfig, float], ...], altitude_m: float, climb_m_s: float
) -> float:
    """Fuzzy blend of modes: Σ w_m climb_m / Σ w_m (weights >= 0; 0 if they sum to 0)."""
    total = sum(max(w, 0.0) for _, w in blend if math.isfinite(w))
    if total <= 0.0:
        return 0.0
    return (
        sum(
            max(w, 0.0) * altitude_mode_climb(m, altitude_m, climb_m_s)
            for m, w in blend
            if math.isfinite(w)
        )
        / total
    )


def altitude_rule_base(mode: AltitudeModeConfig) -> RuleBase:
    return RuleBase((mode.error_partition.sets(), mode.rate_partition.sets()))


def altitude_consequents(mode: AltitudeModeConfig) -> tuple[float, ...]:
    return tuple(c for row in mode.table for c in row)
