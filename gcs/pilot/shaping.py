"""Stick shaping, pure: dead zone, expo, clamping. Deflections are in [-1, 1]."""

from __future__ import annotations

import math

__all__ = ["clamp_unit", "shape_axis"]


def clamp_unit(x: float) -> float:
    """``x`` clamped to [-1, 1]; NaN (a broken reading) becomes 0 (centred)."""
    if math.isnan(x):
        return 0.0
    return max(-1.0, min(1.0, x))


def shape_axis(x: float, dead_zone: float, expo: float) -> float:
    """Dead zone, then rescale so the output still reaches ±1, then expo.

    ``|x| <= dead_zone`` gives exactly 0; past it the output starts at 0 (no jump).
    ``expo`` in [0, 1] blends linear and cubic: ``(1 - expo) * y + expo * y**3``, which
    softens the centre while keeping full deflection at the ends.
    """
    x = clamp_unit(x)
    magnitude = abs(x)
    if magnitude <= dead_zone:
        return 0.0
    y = math.copysign((magnitude - dead_zone) / (1.0 - dead_zone), x)
    return (1.0 - expo) * y + expo * y * y * y
