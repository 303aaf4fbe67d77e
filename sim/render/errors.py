"""Errors of the renderer.

::

    RenderError                         anything the renderer refuses
    └── RenderConfigError (ValueError)  a world, camera or realism value is out of range;
                                        the message says how to fix it
"""

from __future__ import annotations

import math

__all__ = ["RenderConfigError", "RenderError", "require_positive", "require_unit_interval"]


class RenderError(Exception):
    """Base class of everything the renderer raises."""


class RenderConfigError(RenderError, ValueError):
    """A world, camera or realism configuration value is out of range."""


def require_positive(config: object, *names: str) -> None:
    """Raise naming the field unless every named field is a positive finite number."""
    for name in names:
        value = getattr(config, name)
        if not (isinstance(value, int | float) and math.isfinite(value) and value > 0.0):
            kind = type(config).__name__
            raise RenderConfigError(f"{kind}.{name} must be a positive finite number, got {value}")


def require_unit_interval(config: object, *names: str) -> None:
    """Raise naming the field unless every named field lies in [0, 1]."""
    for name in names:
        value = getattr(config, name)
        if not (isinstance(value, int | float) and 0.0 <= value <= 1.0):
            kind = type(config).__name__
            raise RenderConfigError(f"{kind}.{name} must be in [0, 1], got {value}")
