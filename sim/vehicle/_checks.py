"""Shared config checks; each raises VehicleModelConfigError naming the field and the fix."""

from __future__ import annotations

import math

from sim.vehicle.errors import VehicleModelConfigError

__all__ = ["require_finite", "require_non_negative", "require_positive"]


def require_finite(config: object, *names: str) -> None:
    for name in names:
        value = getattr(config, name)
        if not math.isfinite(value):
            raise VehicleModelConfigError(f"{name} must be a finite number, got {value}")


def require_positive(config: object, *names: str) -> None:
    for name in names:
        value = getattr(config, name)
        if not (math.isfinite(value) and value > 0.0):
            raise VehicleModelConfigError(f"{name} must be a positive finite number, got {value}")


def require_non_negative(config: object, *names: str) -> None:
    for name in names:
        value = getattr(config, name)
        if not (math.isfinite(value) and value >= 0.0):
            raise VehicleModelConfigError(f"{name} must be a finite number >= 0, got {value}")
