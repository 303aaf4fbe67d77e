"""Errors of the vehicle model.

::

    VehicleModelError                         anything the vehicle model refuses
    ├── VehicleModelConfigError (ValueError)  a config value is out of range; says how to fix it
    └── VehicleCommandError (ValueError) a command holds NaN or infinity; it is rejected whole
"""

from __future__ import annotations

__all__ = ["VehicleCommandError", "VehicleModelConfigError", "VehicleModelError"]


class VehicleModelError(Exception):
    """Base class of everything the vehicle model raises."""


class VehicleModelConfigError(VehicleModelError, ValueError):
    """A vehicle, wind, battery or ground configuration value is out of range."""


class VehicleCommandError(VehicleModelError, ValueError):
    """A vehicle command holds a non-finite number (NaN or infinity)."""
